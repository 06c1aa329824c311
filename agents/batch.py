"""The batch engine: R independent runs x E episodes at compiled speed.

Any built-in agent (all five algorithms; epsilon-greedy, Boltzmann and UCB; every
schedule; fixed or adaptive alpha; optimistic initial values; action masks) on any env
that ``envs.transition_model`` describes (stochastic transitions and Gaussian rewards,
start-state distributions, time limits). The compiled loops live in ``_kernels.py`` and
need numba, imported only when a batch first runs (and cached on disk after the first
compile), so nothing else pays for it.

Run r of ``seed`` learns exactly as ``agents.train(env, agent, episodes, seed=(seed, r))``
does, to the last bit (run 0: ``seed=seed``): the same rules (``agents/rules.py``), the
same two streams (the agent's and the env's, numpy SFC64 generators), so a batch needs no
statistical argument to trust, and the same seed gives the same numbers whatever the
number of threads or the chunking.
"""

from __future__ import annotations

import dataclasses
import threading
import time
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np

from agents import codes
from agents.algorithms import BY_AGENT, Algorithm, engine_code
from agents.base import TDAgent
from agents.dyna import MODEL, DynaQAgent
from agents.exploration import BoltzmannExploration, EpsilonGreedy, UCBExploration
from agents.factory import make_agent
from agents.kernel_args import (
    BatchResult,
    Greedy,
    Outputs,
    Settings,
    Tables,
    Work,
    _cached,
    _empty_models,
    model_arrays,
    run_streams,
)
from agents.kernel_args import run_seed as run_seed  # (the library's: agents.run_seed)
from agents.qlearning import QLearningAgent
from agents.records import Episodes
from agents.rng import sfc64_state
from agents.training import GREEDY_LIMIT, split_seed
from agents.validation import check_int

#: each algorithm's agent class and the number of its kernel (agents.algorithms)
_ALGORITHMS: dict[type, int] = {cls: engine_code(entry) for cls, entry in BY_AGENT.items()}
_EXPLORATION: dict[type, int] = {EpsilonGreedy: codes.EPSILON_GREEDY,
                                 BoltzmannExploration: codes.BOLTZMANN, UCBExploration: codes.UCB}


_kernels: Any = None


def _load() -> Any:
    """The module of compiled kernels (numba is imported here, on first use)."""
    global _kernels
    if _kernels is None:
        from agents import _kernels as module

        _kernels = module
    return _kernels


def supports(template: TDAgent) -> bool:
    """Whether the batch engine runs this agent (the built-in agents; not, say, a
    learner's own class behind the agent protocol)."""
    return type(template) in BY_AGENT and type(template.exploration) in _EXPLORATION


def _entry(template: TDAgent) -> Algorithm:
    """The algorithm ``template`` runs (its entry: what the engine keeps for it)."""
    return BY_AGENT[type(template)]


def _pair(template: TDAgent) -> tuple[int, int]:
    entry = BY_AGENT.get(type(template))
    algorithm = None if entry is None else engine_code(entry)
    kind = _EXPLORATION.get(type(template.exploration))
    if algorithm is None or kind is None:
        raise ValueError(f"the batch engine knows the built-in agents only, not {template!r}")
    return algorithm, kind


def _model_of(env_or_model: Any) -> Any:
    if hasattr(env_or_model, "probs"):
        return env_or_model
    from envs.model import transition_model

    return transition_model(env_or_model)


def _template(agent: TDAgent | str, n_states: int, n_actions: int,
              params: dict[str, Any]) -> TDAgent:
    if isinstance(agent, TDAgent):
        if params:
            raise ValueError("pass parameters to the agent, or a name with parameters, not both")
        return agent
    return make_agent(agent, n_states, n_actions, **params)


def _fresh_tables(template: TDAgent, runs: int, n_states: int, n_actions: int,
                  seed: int | Sequence[int], probing: bool = False,
                  counting: bool = False, first_run: int = 0) -> Tables:
    double = _entry(template).double
    q1 = np.full((runs, n_states, n_actions), float(template.init_value))
    adaptive = template.alpha == "adaptive" or counting
    counted = isinstance(template.exploration, UCBExploration) or probing  # (action counts)
    agent_rng, env_rng = run_streams(seed, runs, first_run)
    return Tables(
        q1, q1.copy() if double else np.zeros((runs, 1, 1)),
        np.zeros((runs, n_states, n_actions) if adaptive else (runs, 1, 1), dtype=np.int64),
        np.zeros((runs, n_states, n_actions) if counted else (runs, 1, 1), dtype=np.int64),
        np.zeros(runs, dtype=np.int64), agent_rng, env_rng,
        *(_empty_models(runs, n_states, n_actions, _entry(template).model)
          + (np.zeros((runs, n_states, n_actions) if _entry(template).traces
                      else (runs, 1, 1)),
             np.zeros((runs, n_states, n_actions)
                      if _entry(template).queue else (runs, 1, 1)))),
    )


def run_batch(
    env_or_model: Any,
    agent: TDAgent | str,
    *,
    runs: int,
    episodes: int,
    seed: int | Sequence[int] = 0,
    max_steps: int | None = None,
    use_action_mask: bool = True,
    goal_states: np.ndarray | None = None,
    eval_episodes: int | None = None,
    return_q: bool = False,
    chunk_runs: int | None = None,
    progress: Callable[[int], None] | None = None,
    clock: int | None = None,
    probe: tuple[int, int] | None = None,
    first_run: int = 0,
    **params: Any,
) -> BatchResult:
    """Run ``runs`` independent copies of ``agent`` for ``episodes`` episodes each.

    ``agent`` is a template agent (its class, step size, discount, exploration, schedule,
    initial value and n are used; its tables are not touched) or a name for
    :func:`agents.make_agent` with ``params``. Run r learns as ``agents.train(env, agent,
    episodes, seed=run_seed(seed, r))`` would. ``goal_states`` (bool per state) says which
    terminations count as successes. ``progress`` is called with the number of runs
    finished after each chunk of ``chunk_runs`` runs. ``clock``: the env's steps so far,
    for a map's timed changes (default: the model's ``steps_taken``, 0 for a fresh env).
    ``probe=(state, action)`` watches that state through every episode (``result.episodes``:
    its visits, the action's share of them, its value); the numbers learned are the same.
    ``first_run``: the runs are ``first_run`` .. ``first_run + runs - 1`` of ``seed`` (a
    slice of a bigger study, with the very streams the whole study gives them).
    """
    runs = check_int("runs", runs, 1)
    first_run = check_int("first_run", first_run, 0)
    model = _model_of(env_or_model)
    template = _template(agent, model.n_states, model.n_actions, params)
    if probe is not None:
        state, action = check_int("probe state", probe[0], 0), check_int("probe action", probe[1], 0)
        if state >= model.n_states or action >= model.n_actions:
            raise ValueError(f"probe {probe}: the env has {model.n_states} states and "
                             f"{model.n_actions} actions")
        probe = (state, action)
    tables = _fresh_tables(template, runs, model.n_states, model.n_actions, seed,
                           probing=probe is not None, first_run=first_run)
    result = _run(model, template, tables, episodes=episodes, first_episode=0,
                  max_steps=max_steps, use_action_mask=use_action_mask, goal_states=goal_states,
                  eval_episodes=eval_episodes, write_back=False, chunk_runs=chunk_runs,
                  progress=progress, clock=clock, probe=probe)
    if return_q:
        double = _entry(template).double
        q = (tables.q1 + tables.q2) / 2.0 if double else tables.q1
        named = {"Q1": tables.q1, "Q2": tables.q2} if double else {"Q": tables.q1}
        result = dataclasses.replace(result, q=q, tables=named)
    return result


@dataclass(frozen=True)
class UntilResult:
    """Per run, how long it took to pass a test (:func:`run_until`)."""

    updates: np.ndarray
    """(R,) int64 the Q updates made until the test passed (every one, real and planned)"""
    steps: np.ndarray
    """(R,) int64 real steps taken until then"""
    episodes: np.ndarray
    """(R,) int64 episodes run until then"""
    reached: np.ndarray
    """(R,) bool: it passed within the episodes allowed (else the counts are at the end)"""
    elapsed: float


def run_until(
    env_or_model: Any,
    agent: TDAgent,
    test: Callable[[np.ndarray], bool],
    *,
    runs: int,
    max_episodes: int,
    seed: int | Sequence[int] = 0,
    max_steps: int | None = None,
    use_action_mask: bool = True,
    progress: Callable[[int], None] | None = None,
    first_run: int = 0,
) -> UntilResult:
    """Run ``runs`` copies of ``agent`` (a template) episode by episode until ``test`` of a
    run's Q table (after an episode) is true, or ``max_episodes`` have run, counting the
    updates each made: Example 8.4's "updates until the greedy path is near the shortest".
    Run r learns as ``agents.train(..., seed=run_seed(seed, r))`` would, episode for episode
    (the engine is called one episode at a time; its streams carry on). ``progress`` is
    called with the number of runs finished. A world with timed changes is refused (its
    clock would differ from run to run). ``first_run`` as :func:`run_batch`'s."""
    runs = check_int("runs", runs, 1)
    first_run = check_int("first_run", first_run, 0)
    max_episodes = check_int("max_episodes", max_episodes, 1)
    model = _model_of(env_or_model)
    if getattr(model, "changes", ()):
        raise ValueError("run_until needs a world without timed changes")
    template = _template(agent, model.n_states, model.n_actions, {})
    tables = _fresh_tables(template, runs, model.n_states, model.n_actions, seed,
                           counting=True, first_run=first_run)
    double = _entry(template).double
    steps = np.zeros(runs, dtype=np.int64)
    episodes = np.zeros(runs, dtype=np.int64)
    reached = np.zeros(runs, dtype=bool)
    active = np.arange(runs)
    elapsed = 0.0
    for episode in range(max_episodes):
        part = Tables(*(np.ascontiguousarray(x[active]) for x in tables))
        result = _run(model, template, part, episodes=1, first_episode=episode,
                      max_steps=max_steps, use_action_mask=use_action_mask, goal_states=None,
                      eval_episodes=0, write_back=False, count_updates=True)
        elapsed += result.elapsed
        for full, new in zip(tables, part, strict=True):
            full[active] = new
        steps[active] += result.lengths[:, 0]
        episodes[active] += 1
        for i, r in enumerate(active):
            q = (part.q1[i] + part.q2[i]) / 2.0 if double else part.q1[i]
            reached[r] = bool(test(q))
        before = active.size
        active = active[~reached[active]]
        if progress is not None and active.size < before:
            progress(runs - active.size)
        if not active.size:
            break
    updates = tables.updates.reshape(runs, -1).sum(axis=1)
    return UntilResult(updates, steps, episodes, reached, elapsed)


def advance(
    env_or_model: Any,
    agent: TDAgent,
    episodes: int,
    *,
    seed: int | Sequence[int] = 0,
    max_steps: int | None = None,
    use_action_mask: bool = True,
    record_last: bool = False,
    clock: int | None = None,
    watch: Any = None,
) -> BatchResult:
    """Train ``agent`` itself for ``episodes`` more episodes at compiled speed.

    Its tables, visit and action counts, step count, place in its exploration schedule and
    its own random stream carry on from where they are (the agent must be between
    episodes) and are written back: the agent's choices continue its stream exactly. The
    env's outcomes are drawn from a stream seeded by ``seed``. ``record_last`` runs the
    last episode through the reference loop instead (the same rules, the same two streams
    handed over: the same numbers), leaving its UpdateRecords in ``agent.last_updates``.
    ``clock``: the env's steps so far (a map's timed changes; see :func:`run_batch`).
    ``watch`` (an :class:`agents.training.Watch`): its goals give ``successes``, and its
    state (if any) is probed (``result.episodes``), as :func:`agents.train` watches them.
    """
    model = _model_of(env_or_model)
    env_state = sfc64_state(split_seed(seed)[0])
    start = int(getattr(model, "steps_taken", 0) if clock is None else clock)
    if record_last:
        return _advance_recording(model, agent, episodes, env_state, max_steps, use_action_mask,
                                  start, watch)
    return _advance(model, agent, episodes, env_state, max_steps, use_action_mask, start,
                    watch)[0]


def _advance_recording(model: Any, agent: TDAgent, episodes: int, env_state: np.ndarray,
                       max_steps: int | None, use_action_mask: bool,
                       clock: int, watch: Any = None) -> BatchResult:
    from agents.rng import RandomStream
    from agents.training import EnvTable, _run_table

    parts = []
    if episodes > 1:
        first, env_state = _advance(model, agent, episodes - 1, env_state, max_steps,
                                    use_action_mask, clock, watch)
        parts.append(first)
        clock += first.updates
    env_stream = RandomStream(0)
    env_stream.resume(env_state)
    last = Episodes.empty(1, *((-1, 0) if watch is None else (watch.state, watch.action)))
    recording = agent.record_updates
    started = time.perf_counter()
    try:
        table = _cached(("table", use_action_mask), model, None,
                        lambda: EnvTable.of(model, use_action_mask))
        _run_table(table, agent, last.returns, last.lengths, max_steps, env_stream, record_last=True,
                   clock=clock, watch=None if watch is None else (watch, last))
    finally:
        agent.record_updates = recording
    elapsed = time.perf_counter() - started

    own = last.each(lambda column: column[None])
    return BatchResult(Episodes.joined([p.episodes for p in parts] + [own]), np.zeros(1), None,
                       sum(p.elapsed for p in parts) + elapsed)


def _advance(model: Any, agent: TDAgent, episodes: int, env_state: np.ndarray,
             max_steps: int | None, use_action_mask: bool,
             clock: int = 0, watch: Any = None) -> tuple[BatchResult, np.ndarray]:
    double = _entry(agent).double
    planner = _entry(agent).model
    models: tuple[np.ndarray, ...] = (
        tuple(getattr(agent, name)[None].copy() for name in MODEL + ("model_regs",))
        if planner else _empty_models(1, 1, 1, False))
    tables = Tables(
        (agent.Q1 if double else agent.Q)[None].copy(),  # type: ignore[attr-defined]
        agent.Q2[None].copy() if double else np.zeros((1, 1, 1)),  # type: ignore[attr-defined]
        agent.visit_counts[None].copy(),
        agent.action_counts[None].copy(),
        np.array([agent.total_steps], dtype=np.int64),
        agent._stream.position()[None].copy(),
        np.asarray(env_state, dtype=np.uint64)[None].copy(),
        *(models + (np.zeros((1, agent.n_states, agent.n_actions)  # (0 between episodes)
                             if _entry(agent).traces else (1, 1, 1)),
                    agent.queue[None].copy()  # type: ignore[attr-defined]
                    if _entry(agent).queue
                    else np.zeros((1, 1, 1)))),
    )
    result = _run(model, agent, tables, episodes=episodes, first_episode=agent._schedule_t,
                  max_steps=max_steps, use_action_mask=use_action_mask,
                  goal_states=None if watch is None else watch.goal,
                  eval_episodes=0, write_back=True, clock=clock,
                  probe=None if watch is None or watch.state < 0 else (watch.state, watch.action))
    if double:
        agent.Q1[...] = tables.q1[0]  # type: ignore[attr-defined]
        agent.Q2[...] = tables.q2[0]  # type: ignore[attr-defined]
    else:
        agent.Q[...] = tables.q1[0]
    agent.visit_counts[...] = tables.updates[0]
    agent.action_counts[...] = tables.counts[0]
    if planner:
        assert isinstance(agent, DynaQAgent)
        for name, array in zip(MODEL, (tables.m_next, tables.m_reward, tables.m_end,
                                       tables.m_tried, tables.m_order), strict=True):
            getattr(agent, name)[...] = array[0]
        agent.model_regs[...] = tables.m_regs[0]
        agent.learn_valid(model, use_action_mask)
        if _entry(agent).queue:
            agent.queue[...] = tables.pq[0]  # type: ignore[attr-defined]
    agent.total_steps = int(tables.totals[0])
    agent._stream.resume(tables.agent_rng[0])
    agent.episodes_done += episodes
    agent.advance_schedule(episodes)
    return result, tables.env_rng[0].copy()


def _run(
    model: Any, template: TDAgent, tables: Tables, *, episodes: int, first_episode: int,
    max_steps: int | None, use_action_mask: bool, goal_states: np.ndarray | None,
    eval_episodes: int | None, write_back: bool, chunk_runs: int | None = None,
    progress: Callable[[int], None] | None = None, clock: int | None = None,
    probe: tuple[int, int] | None = None, count_updates: bool = False,
) -> BatchResult:
    episodes = check_int("episodes", episodes, 1)
    if max_steps is not None:
        check_int("max_steps", max_steps, 1)
    if not model.exact:
        raise ValueError(f"the batch engine needs a full transition model: {model.note}")
    n_states, n_actions = model.n_states, model.n_actions
    if (template.n_states, template.n_actions) != (n_states, n_actions):
        raise ValueError(
            f"agent has {template.n_states} states and {template.n_actions} actions; "
            f"the env has {n_states} and {n_actions}"
        )
    algorithm, kind = _pair(template)
    arrays = _cached(("arrays", use_action_mask), model, goal_states,
                     lambda: model_arrays(model, use_action_mask=use_action_mask,
                                          goal_states=goal_states))
    limits = [x for x in (model.time_limit, max_steps) if x is not None]
    limit = min(limits) if limits else -1
    if eval_episodes is None:
        stochastic = bool((arrays.n_outcomes > 1).any()) or arrays.noisy \
            or bool((arrays.n_starts > 1).any())
        eval_episodes = 20 if stochastic else 1
    schedule = template.schedule
    settings = Settings(
        algorithm=algorithm, kind=kind,
        alpha=1.0 if template.alpha == "adaptive" else float(template.alpha),
        adaptive=template.alpha == "adaptive", gamma=float(template.gamma),
        n=int(getattr(template, "n", 1)), c=float(getattr(template.exploration, "c", 0.0)),
        limit=int(limit),
        params=np.array([schedule.value(first_episode + t) for t in range(episodes)], dtype=float),
        counting=template.alpha == "adaptive" or write_back or count_updates,
        track_counts=write_back or probe is not None,
        eval_episodes=int(eval_episodes), eval_limit=int(limit if limit > 0 else GREEDY_LIMIT),
        clock=int(getattr(model, "steps_taken", 0) if clock is None else clock),
        probe_state=-1 if probe is None else int(probe[0]),
        probe_action=0 if probe is None else int(probe[1]),
        planning=int(getattr(template, "planning_steps", 0)),
        kappa=float(getattr(template, "kappa", 0.0)),
        every_action=bool(getattr(template, "every_action", False)),
        lam=float(getattr(template, "lam", 0.0)),
        replacing=bool(getattr(template, "replacing", False)),
        theta=float(getattr(template, "theta", 0.0)),
        extra=np.array(template.engine_settings() or [0.0], dtype=float),
    )
    runs = tables.q1.shape[0]
    out = Outputs.of(runs, episodes, probe is not None)
    work = Work.of(runs, n_actions, settings.n,
                   n_states * n_actions if _entry(template).traces else 0,
                   n_states * n_actions if _entry(template).queue else 0,
                   n_states)
    for group in (arrays, tables, work, out):
        for x in group:
            if isinstance(x, np.ndarray) and not x.flags.c_contiguous:
                raise ValueError("the batch engine needs C-contiguous arrays")
    kernel = _load().kernel(algorithm, kind)
    chunk = runs if chunk_runs is None else max(1, int(chunk_runs))
    elapsed = 0.0
    for lo in range(0, runs, chunk):
        hi = min(lo + chunk, runs)
        started = time.perf_counter()
        _interruptible(kernel, arrays, settings, tables.chunk(lo, hi), work.chunk(lo, hi),
                       out.chunk(lo, hi))
        elapsed += time.perf_counter() - started
        if progress is not None:
            progress(hi)
    greedy = Greedy(int(eval_episodes), out.greedy_reached, out.greedy_steps, out.greedy_loops)
    return BatchResult(out.episodes(probe), out.greedy, None, elapsed, greedy=greedy)


def engine_threads() -> int:
    """Threads the engine shares a batch's runs among: ``NUMBA_NUM_THREADS`` where it is
    set (a Ray worker sets 1), else the CPUs this process may use."""
    import os

    given = os.environ.get("NUMBA_NUM_THREADS", "").strip()
    if given.isdigit() and int(given) > 0:
        return int(given)
    try:
        return max(1, len(os.sched_getaffinity(0)))
    except (AttributeError, OSError):  # pragma: no cover - not Linux
        return max(1, os.cpu_count() or 1)


def _call(kernel: Any, args: tuple[Any, ...], stop: np.ndarray) -> None:
    """The kernel over ``args``' runs, shared among :func:`engine_threads` threads, each a
    slice of the runs (a run's numbers do not depend on which thread runs it)."""
    model, settings, tables, work, out = args
    runs = tables.q1.shape[0]
    n = min(engine_threads(), runs)
    if n <= 1:
        kernel(model, settings, tables, work, out, stop)
        return
    bounds = [runs * i // n for i in range(n + 1)]
    failure: list[BaseException] = []

    def part(lo: int, hi: int) -> None:
        try:
            kernel(model, settings, tables.chunk(lo, hi), work.chunk(lo, hi), out.chunk(lo, hi),
                   stop)
        except BaseException as exc:  # (re-raised in the caller's thread)
            failure.append(exc)
            stop[0] = True

    threads = [threading.Thread(target=part, args=(lo, hi), name="tabrl-runs", daemon=True)
               for lo, hi in zip(bounds, bounds[1:], strict=False)]
    for thread in threads:
        thread.start()
    for thread in threads:
        thread.join()
    if failure:
        raise failure[0]


def _interruptible(kernel: Any, *args: Any) -> None:
    """Compile (or load) the kernel for ``args``, then run it, in threads while this one
    waits in short joins, so that Ctrl-C lands here at once: it then sets the kernel's
    stop flag, waits the few microseconds the kernel needs to notice, and raises
    KeyboardInterrupt. Ctrl-C during a compile leaves at once (the compile, in a daemon
    thread, ends with the process; nothing half-made reaches the disk cache: numba writes
    a kernel there whole, once compiled).

    Off the main thread (the app's workers) no Ctrl-C can arrive: the work is done
    there."""
    stop = np.zeros(1, dtype=np.bool_)
    if threading.current_thread() is not threading.main_thread():
        _load().prepare(kernel, (*args, stop))
        _call(kernel, args, stop)
        return
    failure: list[BaseException] = []
    compiling = threading.Event()

    def call() -> None:
        try:
            compiling.set()
            _load().prepare(kernel, (*args, stop))
            compiling.clear()
            _call(kernel, args, stop)
        except BaseException as exc:  # re-raised in the caller's thread
            failure.append(exc)

    thread = threading.Thread(target=call, name="tabrl-batch", daemon=True)
    thread.start()
    try:
        while thread.is_alive():
            thread.join(0.05)
    except KeyboardInterrupt:
        stop[0] = True
        if not compiling.is_set():
            thread.join()
        raise
    if failure:
        raise failure[0]


def ready(template: TDAgent | None = None) -> bool:
    """Whether the compiled kernel for ``template`` (its algorithm and exploration; by
    default Q-learning with epsilon-greedy) is loaded in this process."""
    if _kernels is None or (template is not None and not supports(template)):
        return False
    algorithm, kind = (0, codes.EPSILON_GREEDY) if template is None \
        else _pair(template)
    return bool(_kernels.compiled(algorithm, kind))


def warm_up(*templates: TDAgent) -> None:
    """Compile (or load from numba's disk cache) the kernels these agents need (by
    default Q-learning with epsilon-greedy), so that timings exclude it."""
    from types import SimpleNamespace

    from agents.schedules import ConstantSchedule

    one = np.ones((1, 1, 1))
    tiny = SimpleNamespace(  # one state, one action, over at once
        probs=one, next_states=np.zeros((1, 1, 1), dtype=np.int64), rewards=np.zeros_like(one),
        terminals=one.astype(bool), n_outcomes=np.ones((1, 1), dtype=np.int64), start=np.ones(1),
        action_mask=np.ones((1, 1), dtype=bool), time_limit=None, exact=True, reward_std=None,
        note="", n_states=1, n_actions=1,
    )
    if not templates:
        templates = (QLearningAgent(1, 1, schedule=ConstantSchedule(0.1)),)
    done = set()
    for template in templates:
        if not supports(template):
            continue  # (it runs in Python)
        pair = _pair(template)
        if pair in done or ready(template):
            continue
        done.add(pair)
        exploration = type(template.exploration)()
        agent = type(template)(1, 1, exploration=exploration)
        run_batch(tiny, agent, runs=1, episodes=1)
