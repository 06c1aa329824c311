"""A study cut into tasks, and what each task sends back.

A task is one batch call on a slice of a row's runs, with the very seeds the whole study
gives those runs (``run_batch(..., first_run=lo)``). It sends back sums per episode
(:class:`tui.lab.measures.Stats`) and a few numbers per run, never its runs' episodes (but
for a time-step measure, whose grid every run sets, and the tables ``--save-q`` asks for).
The slices are the same wherever the tasks run: a row's run 0 first (the pilot), then
slices sized from the pilot's steps, so that each is about :data:`TASK_STEPS` engine
steps. The parts are merged in run order. ``train`` runs the tasks one after another in
its own process, or on a Ray cluster (:mod:`tui.cli.cluster`): the same tasks and the same
merge, so the same bits. Nothing here imports textual or ray.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass, replace
from typing import Any

import numpy as np

from agents.records import Episodes
from tui.cli.study import World, Worlds, count_cut, python_runs
from tui.lab.config import ResolvedAgent
from tui.lab.measures import Stats, per_run, per_run_kept

#: the engine steps (real steps times one plus the planning steps) a task aims at: about
#: a second on one core of this machine for the one-step methods
TASK_STEPS = 20_000_000
LAST = 100

ROW, POINT, UNTIL = "row", "point", "until"


@dataclass(frozen=True)
class Task:
    """Runs ``lo`` .. ``hi - 1`` of one row of a study (a row of ``train``'s table, or one
    point of a ``[[measure]]`` table)."""

    row: int
    job: ResolvedAgent
    kind: str
    seed: int
    lo: int
    hi: int
    episodes: int
    max_steps: int
    use_mask: bool
    metric: str = "return"
    save_q: bool = False
    within: float = 0.0
    runs: int = 0
    """the row's runs (all of them, not only this slice's)"""
    keep_runs: bool = False
    """send every run's episodes back (the study's claims are checked on them)"""
    watch: str | None = None
    """a measure whose state the engine watches where the metric watches none (a claim's
    ``value:start``; the numbers learned do not change)"""

    @property
    def size(self) -> int:
        return self.hi - self.lo

    def describe(self) -> str:
        """Which runs of which row, for a message."""
        runs = f"run {self.lo + 1}" if self.size == 1 else f"runs {self.lo + 1}..{self.hi}"
        return f"{self.job.label}: {runs} of {self.runs}"


@dataclass
class RowPart:
    """What a task of a train row sends back."""

    lo: int
    hi: int
    stats: dict[str, Stats]
    """per episode: "return", "length" and the measure's own where it is another one"""
    last: np.ndarray
    """(r,) each run's mean return over the last 100 episodes"""
    success_last: int
    """episodes among those last ones that reached a goal"""
    measure_last: np.ndarray
    """(r,) each run's measure over its last 100 episodes (NaN: the run has none)"""
    greedy: np.ndarray
    """(r,) the greedy return after training"""
    start: np.ndarray
    """(r,) each run's max_a Q(s0, a), weighted by the start distribution"""
    greedy_episodes: int
    reached: np.ndarray
    reached_steps: np.ndarray
    loops: np.ndarray
    cut: int
    updates: int
    cost: int
    """real steps times one plus the planning steps: what sizes the next tasks"""
    elapsed: float
    runs: Episodes | None = None
    """the runs' episodes, only for a time-step measure (its grid is every run's)"""
    tables: dict[str, np.ndarray] | None = None


@dataclass
class PointPart:
    """What a task of a ``[[measure]]`` point sends back: a number per run."""

    lo: int
    hi: int
    per_run: np.ndarray
    """(r,) the mean return over each run's episodes (``until``: its updates until there)"""
    reached: np.ndarray | None
    """``until``: (r,) whether the run got there"""
    cut: int
    updates: int
    cost: int
    elapsed: float


Part = RowPart | PointPart

def _cost(job: ResolvedAgent, steps: int) -> int:
    from agents.algorithms import BY_NAME

    entry = BY_NAME.get(job.algorithm)
    planning = job.settings.planning_steps if entry is not None and entry.model else 0
    return int(steps) * (1 + int(planning))


def run_task(task: Task, world: World, progress: Callable[[int], None] | None = None) -> Part:
    """Run one task on ``world`` (the row's, as train made it) here: in a worker, or in
    train's own process; ``progress`` is called with the runs of this task finished."""
    if task.kind == ROW:
        return _row_part(task, world, progress)
    return _point_part(task, world, progress)


def _row_part(task: Task, world: World, progress: Callable[[int], None] | None) -> RowPart:
    from agents.batch import run_batch

    job = task.job
    measure = world.measure(task.metric)
    watched = measure if measure.state is not None or task.watch is None else \
        world.measure(task.watch)
    probe = None if watched.state is None else (watched.state, watched.action or 0)
    model = world.model
    if job.file is not None:  # a learner's own class: its Python, uncompiled, all runs here
        result = python_runs(world, job, task.size, task.episodes, task.seed, task.max_steps,
                             task.use_mask, probe, progress)
    else:
        template = job.make_agent(model.n_states, model.n_actions)
        result = run_batch(model, template, runs=task.size, episodes=task.episodes,
                           seed=task.seed, first_run=task.lo, max_steps=task.max_steps,
                           use_action_mask=task.use_mask, goal_states=world.goal,
                           progress=progress,
                           return_q=True, probe=probe)
    assert result.q is not None and result.greedy is not None
    runs = result.episodes
    stats = {"return": Stats.of(result.returns),
             "length": Stats.of(result.lengths.astype(float))}
    if not measure.per_step and measure.name not in stats:
        values, counted = per_run(measure, runs)
        stats[measure.name] = Stats.of(values, counted)
    if measure.per_step:
        measure_last = np.zeros(0)
    else:
        measure_last = per_run_kept(measure, runs, slice(-LAST, None))
    g = result.greedy
    return RowPart(
        lo=task.lo, hi=task.hi, stats=stats,
        last=result.returns[:, -LAST:].mean(axis=1),
        success_last=int(result.successes[:, -LAST:].sum()),
        measure_last=measure_last, greedy=result.greedy_returns,
        start=start_values(result.q, model), greedy_episodes=g.episodes,
        reached=g.reached, reached_steps=g.reached_steps, loops=g.loops,
        cut=count_cut(result.lengths, task.max_steps, model.time_limit),
        updates=result.updates, cost=_cost(job, result.updates), elapsed=result.elapsed,
        runs=runs if measure.per_step or task.keep_runs else None,
        tables=result.tables if task.save_q else None)


def start_values(q: np.ndarray, model: Any) -> np.ndarray:
    """Per run: sum_s start(s) max_a Q(s, a) over the valid actions (a row's sum is its
    own, whatever other runs the call holds)."""
    masked = np.where(model.action_mask[None], q, -np.inf)
    best = masked.max(axis=2)
    best[~np.isfinite(best)] = 0.0
    return (best * model.start[None, :]).sum(axis=1)


def _point_part(task: Task, world: World, progress: Callable[[int], None] | None) -> PointPart:
    from agents.batch import run_batch, run_until

    job, model = task.job, world.model
    template = job.make_agent(model.n_states, model.n_actions)
    if task.kind == UNTIL:
        import math

        from agents.planning import greedy_within, shortest_steps

        assert world.goal is not None
        start, goal = world.start, world.goal
        shortest = shortest_steps(model, start, goal)
        assert shortest is not None
        limit = int(math.floor(shortest * (1.0 + task.within) + 1e-9))
        until = run_until(model, template, lambda q: greedy_within(q, model, start, goal, limit),
                          runs=task.size, max_episodes=task.episodes, seed=task.seed,
                          first_run=task.lo, max_steps=task.max_steps,
                          use_action_mask=task.use_mask, progress=progress)
        return PointPart(task.lo, task.hi, until.updates.astype(float), until.reached, 0,
                         int(until.updates.sum()), int(until.updates.sum()), until.elapsed)
    result = run_batch(model, template, runs=task.size, episodes=task.episodes, seed=task.seed,
                       first_run=task.lo, max_steps=task.max_steps,
                       use_action_mask=task.use_mask, goal_states=world.goal, eval_episodes=0,
                       progress=progress)
    return PointPart(task.lo, task.hi, result.returns.mean(axis=1), None,
                     count_cut(result.lengths, task.max_steps, model.time_limit),
                     result.updates, _cost(job, result.updates), result.elapsed)


def pilot(task: Task) -> Task:
    """The first task of a row: its run 0 alone (its steps size the others)."""
    return _slice(task, 0, 1)


def _slice(task: Task, lo: int, hi: int) -> Task:
    return replace(task, lo=lo, hi=hi)


def rest(first: Task, part: Part) -> list[Task]:
    """The row's other tasks, sized from its pilot's cost: each about TASK_STEPS (at least
    one run)."""
    if first.hi >= first.runs:
        return []
    per_run = max(1, part.cost // max(1, part.hi - part.lo))
    size = max(1, TASK_STEPS // per_run)
    return [_slice(first, lo, min(lo + size, first.runs)) for lo in range(first.hi, first.runs, size)]


def whole(task: Task) -> bool:
    """Whether the row runs as one task of all its runs (a learner's class: in Python)."""
    return task.job.file is not None


def opening(first: Task) -> Task:
    """The row's first task to run: its pilot, or every run where the row is whole."""
    return _slice(first, 0, first.runs) if whole(first) else first


def run_here(firsts: list[Task], worlds: Worlds,
             progress: Callable[[int], None] | None = None,
             note: Callable[[Task], None] | None = None,
             weight: Callable[[Task], int] = lambda t: t.size,
             limit: float | None = None) -> list[list[Part]]:
    """Every row's tasks one after another here (pilot, then the rest); a learner's row in
    a child process (tui.lab.sandbox), each call into its code at most ``limit`` seconds
    (default: the sandbox's)."""
    out: list[list[Part]] = []
    done = 0
    for first in firsts:
        if note is not None:
            note(first)
        parts: list[Part] = []
        tasks_left = [opening(first)]
        while tasks_left:
            task = tasks_left.pop(0)
            unit = weight(task) // max(1, task.size)
            report = None if progress is None else \
                (lambda k, base=done, u=unit: progress(base + k * u))
            if whole(task):  # a learner's own class: its code where it cannot reach ours
                from tui.lab.learner import split_target
                from tui.lab.sandbox import TIME_LIMIT
                from tui.lab.sandbox import run as in_child

                assert task.job.file is not None
                part = in_child(run_task, task, worlds(task.job),
                                what=str(split_target(task.job.file)[0]),
                                limit=TIME_LIMIT if limit is None else limit, progress=report)
            else:
                part = run_task(task, worlds(task.job), report)
            parts.append(part)
            done += weight(task)
            if progress is not None:
                progress(done)
            if task is first:
                tasks_left = rest(first, part)
        out.append(parts)
    return out
