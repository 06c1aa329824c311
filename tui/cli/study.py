"""What ``train`` and the figure runner share: the study's jobs and worlds, intervals,
the progress bar, how values are shown. Public, so neither reaches into the other."""

from __future__ import annotations

import json
import math
import sys
import threading
import time
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from tui.cli.options import PROG, Study
from tui.lab.config import ResolvedAgent
from tui.lab.measures import Z95, Measure, resolve_on
from tui.lab.settings import AGENT_SETTINGS, FIELD_TO_KEY, format_value

TRAIN = f"{PROG} train"


def strict_json(data: Any) -> str:
    """JSON that any parser reads: a number that is not finite (a mean over no episode, a
    band over one run) is null, never NaN or Infinity."""

    def clean(value: Any) -> Any:
        if isinstance(value, float):
            return value if math.isfinite(value) else None
        if isinstance(value, dict):
            return {k: clean(v) for k, v in value.items()}
        if isinstance(value, (list, tuple)):
            return [clean(v) for v in value]
        return value

    return json.dumps(clean(data), allow_nan=False)


def ci95(values: np.ndarray) -> tuple[float, float]:
    """Normal-approximation 95% interval of the mean (nan for a single run)."""
    mean = float(values.mean())
    if values.size < 2:
        return math.nan, math.nan
    half = Z95 * float(values.std(ddof=1)) / math.sqrt(values.size)
    return mean - half, mean + half


@dataclass
class World:
    """One env as the batch engine needs it, made once per (env, env-args)."""

    env_id: str
    model: Any
    goal: np.ndarray | None
    optimal: dict[float, float | None]
    layout: Any = None
    """how the world is drawn and named (its states' and actions' names)"""
    said: set[str] = field(default_factory=set)
    """what has been said of it on stderr (once a world)"""

    @property
    def start(self) -> int:
        """The most likely start state."""
        return int(np.argmax(self.model.start))

    def measure(self, text: str) -> Measure:
        """The measure ``text`` names, on this world (MeasureError if it cannot be)."""
        return resolve_on(text, self.layout, self.model, self.goal is not None)


def make_world(agent: ResolvedAgent) -> World:
    """The env's transition model (ValueError where it has none the engine can run)."""
    import envs
    from envs.gridmap import unreachable_goal

    env = envs.make(agent.env, **agent.env_args)
    problem = unreachable_goal(env)
    if problem is not None:
        raise ValueError(problem)
    model = envs.transition_model(env)
    if not model.exact:
        raise ValueError(f"the batch engine needs a full transition model: {model.note}")
    env_id = env.spec.id if env.spec is not None else agent.env
    return World(env_id, model, envs.goal_states(env), {}, envs.layout(env))


class Worlds:
    """Each (env, env-args) made once: checked while the study is built, run afterwards."""

    def __init__(self) -> None:
        self._made: dict[str, World] = {}

    def __call__(self, agent: ResolvedAgent) -> World:
        key = repr((agent.env, sorted(agent.env_args.items())))
        if key not in self._made:
            self._made[key] = make_world(agent)
        return self._made[key]


def study_jobs(study: Study) -> list[ResolvedAgent]:
    """Every agent of every combination, each distinct one once (an agent that sets a
    studied setting itself would otherwise run once per value)."""
    out: list[ResolvedAgent] = []
    seen: set[str] = set()
    for _, config in study.configs:
        for agent in config.resolved():
            key = repr((agent.algorithm, agent.env, sorted(agent.env_args.items()),
                        agent.settings, agent.label))
            if key not in seen:
                seen.add(key)
                out.append(agent)
    return out


def varied_keys(jobs: Sequence[ResolvedAgent]) -> list[str]:
    """The keys whose used values differ between jobs (env first)."""
    keys = ["env"] + [s.key for s in AGENT_SETTINGS]
    return [k for k in keys if len({repr(used_value(job, k)) for job in jobs}) > 1]


def used_value(job: ResolvedAgent, key: str) -> Any:
    if key == "env":
        return job.env + (f" {dict(job.env_args)}" if job.env_args else "")
    used = {FIELD_TO_KEY[f]: v for f, v in job.settings.relevant(job.algorithm).items()}
    return used.get(key)


def make_template(job: ResolvedAgent, world_of: Worlds) -> Any:
    model = world_of(job).model
    return job.make_agent(model.n_states, model.n_actions)


def ready_engine(templates: list[Any], say: Callable[[str], None]) -> None:
    """The engine's kernels for ``templates`` ready in this process: loaded from the cache,
    or compiled (each said first, with how long it takes here, about: a first use on a new
    machine is seconds of silence otherwise); several at once in child processes, one per
    CPU. Ctrl-C stops a compile at once."""
    from agents import _kernel_cache
    from agents.algorithms import of_code
    from agents.batch import warm_up
    from agents.compiling import compile_many, estimate, kernel_of, load, loaded, on_disk

    kernels = list(dict.fromkeys(k for k in map(kernel_of, templates) if k is not None))
    missing = [k for k in kernels if not loaded(k) and not on_disk(k)]
    for kernel in missing:
        first = "first use on this machine" if of_code(kernel.algorithm).builtin else \
            "a learner's step: compiled in each run"
        say(f"compiling the engine for {kernel.describe()} ({first}, about "
            f"{estimate(kernel):.0f} s)")
    # (the table's in child processes, each CPU one at a time; a learner's step here: it is
    # never cached, and only this process has loaded its file)
    ahead = [k for k in missing if of_code(k.algorithm).builtin]
    if len(ahead) > 1 and _kernel_cache.cacheable():
        compile_many(ahead, lambda kernel, seconds: None)
    from agents._kernels import StepCompileError

    try:
        for kernel in kernels:
            load(kernel)
        warm_up(*templates)
    except StepCompileError as exc:  # (a learner's step: one line, its file and line)
        sys.stderr.write(f"{PROG} train: error: {exc}\n")
        raise SystemExit(2) from None


def count_cut(lengths: np.ndarray, max_steps: int, time_limit: int | None) -> int:
    """How many episodes --max-steps cut (an episode that ended on its last allowed step
    is counted too: the lengths cannot tell the two apart)."""
    if time_limit is not None and time_limit <= max_steps:
        return 0
    return int((lengths >= max_steps).sum())


class Progress:
    """A rich progress bar on stderr when stderr is a terminal; off a terminal (``| tee``,
    ``2>log``, CI) once the work has lasted PROGRESS_EVERY seconds, a line at each new phase
    (the first compile, each agent at work) and every PROGRESS_EVERY seconds: the phase, the
    runs done and the time to go. Work shorter than that says nothing."""

    def __init__(self, total: int, unit: str = "runs") -> None:
        self.total = total
        self.unit = unit
        self._bar: Any = None
        self._phase = ""
        self._done = 0
        self._started = time.monotonic()
        self._stop = threading.Event()
        self._thread: threading.Thread | None = None

    def __enter__(self) -> Progress:
        self._started = time.monotonic()
        if sys.stderr.isatty():
            from rich.console import Console
            from rich.progress import (
                BarColumn,
                MofNCompleteColumn,
                Progress,
                TextColumn,
                TimeElapsedColumn,
                TimeRemainingColumn,
            )

            self._bar = Progress(TextColumn("{task.description}", markup=False), BarColumn(),
                                 MofNCompleteColumn(), TextColumn(self.unit),
                                 TimeElapsedColumn(), TextColumn("ETA"), TimeRemainingColumn(),
                                 console=Console(stderr=True), transient=True)
            self._bar.__enter__()
            self._task = self._bar.add_task(self.unit, total=self.total)
        else:
            self._thread = threading.Thread(target=self._lines, name="tabrl-progress",
                                            daemon=True)
            self._thread.start()
        return self

    def _lines(self) -> None:
        while not self._stop.wait(PROGRESS_EVERY):
            sys.stderr.write(self.line() + "\n")
            sys.stderr.flush()

    def line(self) -> str:
        """Where the work is, as the off-terminal line says it."""
        elapsed = time.monotonic() - self._started
        done, total = self._done, max(self.total, 1)
        text = f"{TRAIN}: {self._phase or 'working'} · {done:,}/{self.total:,} {self.unit}"
        text += f" ({100 * done / total:.0f}%) · {elapsed:.0f} s"
        if 0 < done < total:
            text += f", about {elapsed * (total - done) / done:.0f} s to go"
        return text

    def note(self, text: str) -> None:
        self._phase = text
        if self._bar is not None:
            self._bar.update(self._task, description=text)
        elif self._thread is not None and time.monotonic() - self._started >= PROGRESS_EVERY:
            sys.stderr.write(self.line() + "\n")
            sys.stderr.flush()

    def say(self, text: str) -> None:
        """A line said now, on a terminal or off it (above the bar where there is one)."""
        if self._bar is not None:
            self._bar.console.print(f"{TRAIN}: {text}", markup=False, highlight=False)
        else:
            sys.stderr.write(f"{TRAIN}: {text}\n")
            sys.stderr.flush()

    def update(self, completed: int) -> None:
        self._done = completed
        if self._bar is not None:
            self._bar.update(self._task, completed=completed)

    def __exit__(self, *exc: object) -> None:
        self._stop.set()
        if self._bar is not None:
            self._bar.__exit__(*exc)


PROGRESS_EVERY = 10.0
"""seconds between two progress lines off a terminal"""


def show_value(value: Any) -> str:
    return "—" if value is None else format_value(value)



def python_runs(world: World, job: ResolvedAgent, runs: int, episodes: int, seed: int,
                max_steps: int, use_action_mask: bool, probe: tuple[int, int] | None,
                progress: Callable[[int], None] | None = None) -> Any:
    """``runs`` runs of an agent the engine cannot run (a learner's own class), each
    ``agents.train(..., seed=run_seed(seed, r))`` in Python, as a BatchResult: the same
    rows, tables and measures as the engine's (its greedy episode: one, ties at random)."""
    import envs
    from agents.batch import BatchResult, Greedy, run_seed
    from agents.planning import greedy_path
    from agents.records import Episodes
    from agents.training import Watch, train

    record = Episodes.empty((runs, episodes), *((-1, 0) if probe is None else probe))
    greedy = np.zeros(runs)
    reached, reached_steps, loops = (np.zeros(runs, dtype=np.int64) for _ in range(3))
    q = np.zeros((runs, world.model.n_states, world.model.n_actions))
    elapsed = 0.0
    watch = Watch(-1 if probe is None else probe[0], 0 if probe is None else probe[1],
                  world.goal)
    for r in range(runs):
        env = envs.make(job.env, **job.env_args)
        agent = job.make_agent(world.model.n_states, world.model.n_actions)
        started = time.perf_counter()
        result = train(env, agent, episodes, seed=run_seed(seed, r), max_steps=max_steps,
                       use_action_mask=use_action_mask, greedy_episodes=1, watch=watch)
        elapsed += time.perf_counter() - started
        done = len(result.returns)
        for name, column in result.episodes.columns().items():
            record.columns()[name][r, :done] = column
        greedy[r] = result.greedy_return or 0.0
        q[r] = agent.Q
        if world.goal is not None:  # the greedy path (first of tied actions, likeliest moves)
            path = greedy_path(q[r], world.model, world.start, GREEDY_STEPS)
            if world.goal[path[-1]]:
                reached[r], reached_steps[r] = 1, len(path) - 1
            else:
                loops[r] = 1
        if progress is not None:
            progress(r + 1)
    return BatchResult(record, greedy, q, elapsed, tables={"Q": q},
                       greedy=None if world.goal is None else Greedy(1, reached, reached_steps,
                                                                     loops))


GREEDY_STEPS = 1000
"""a greedy path longer than this counts as one that loops"""
