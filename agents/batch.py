"""The batch engine: R independent runs x E episodes at compiled speed.

Any built-in agent (all five algorithms; epsilon-greedy, Boltzmann and UCB; every
schedule; fixed or adaptive alpha; optimistic initial values; action masks) on any env
that ``envs.transition_model`` describes (stochastic transitions and Gaussian rewards,
start-state distributions, time limits). The compiled loops live in ``_kernels.py`` and
need numba, imported only when a batch first runs (and cached on disk after the first
compile), so nothing else pays for it.

Each run has its own generator seeded from ``numpy.random.SeedSequence(seed)``: the same
seed gives the same numbers, whatever the number of threads or the chunking.
"""

from __future__ import annotations

import threading
import time
from collections.abc import Callable
from dataclasses import dataclass
from typing import Any

import numpy as np

from agents.base import TDAgent
from agents.double_q import DoubleQLearningAgent
from agents.expected_sarsa import ExpectedSARSAAgent
from agents.exploration import BoltzmannExploration, EpsilonGreedy, UCBExploration
from agents.factory import make_agent
from agents.nstep_sarsa import NStepSARSAAgent
from agents.qlearning import QLearningAgent
from agents.sarsa import SARSAAgent
from agents.validation import check_int

_ALGORITHMS: dict[type, int] = {
    QLearningAgent: 0, SARSAAgent: 1, ExpectedSARSAAgent: 2, DoubleQLearningAgent: 3,
    NStepSARSAAgent: 4,
}
_EXPLORATION: dict[type, int] = {EpsilonGreedy: 0, BoltzmannExploration: 1, UCBExploration: 2}
_NO_LIMIT_EVAL = 1000


@dataclass(frozen=True)
class BatchResult:
    """Per run and episode: returns, lengths and whether the episode reached a goal."""

    returns: np.ndarray
    """(R, E) undiscounted return of each episode"""
    lengths: np.ndarray
    """(R, E) steps (= updates) of each episode"""
    successes: np.ndarray
    """(R, E) bool: the episode terminated in a goal state"""
    greedy_returns: np.ndarray
    """(R,) return of the greedy policy after training (mean over evaluation episodes)"""
    q: np.ndarray | None
    """(R, S, A) the final tables, when asked for"""
    elapsed: float
    """seconds in the compiled loops"""

    @property
    def updates(self) -> int:
        return int(self.lengths.sum())

    @property
    def updates_per_second(self) -> float:
        return self.updates / self.elapsed if self.elapsed > 0 else 0.0


_kernel: Any = None


def _load() -> Any:
    """The compiled kernel (compiling, or loading from the disk cache, on first use)."""
    global _kernel
    if _kernel is None:
        from agents import _kernels

        _kernel = _kernels.run_batch
    return _kernel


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


@dataclass
class _Tables:
    """What a run starts from and leaves behind: tables, counts, steps taken so far."""

    q1: np.ndarray
    q2: np.ndarray
    updates: np.ndarray
    counts: np.ndarray
    totals: np.ndarray


def _fresh_tables(template: TDAgent, runs: int, n_states: int, n_actions: int) -> _Tables:
    double = isinstance(template, DoubleQLearningAgent)
    q1 = np.full((runs, n_states, n_actions), float(template.init_value))
    adaptive = template.alpha == "adaptive"
    ucb = isinstance(template.exploration, UCBExploration)
    return _Tables(
        q1, q1.copy() if double else np.zeros((runs, 1, 1)),
        np.zeros((runs, n_states, n_actions) if adaptive else (runs, 1, 1), dtype=np.int64),
        np.zeros((runs, n_states, n_actions) if ucb else (runs, 1, 1), dtype=np.int64),
        np.zeros(runs, dtype=np.int64),
    )


def run_batch(
    env_or_model: Any,
    agent: TDAgent | str,
    *,
    runs: int,
    episodes: int,
    seed: int = 0,
    max_steps: int | None = None,
    use_action_mask: bool = True,
    goal_states: np.ndarray | None = None,
    eval_episodes: int | None = None,
    return_q: bool = False,
    chunk_runs: int | None = None,
    progress: Callable[[int], None] | None = None,
    **params: Any,
) -> BatchResult:
    """Run ``runs`` independent copies of ``agent`` for ``episodes`` episodes each.

    ``agent`` is a template agent (its class, step size, discount, exploration, schedule,
    initial value and n are used; its tables are not touched) or a name for
    :func:`agents.make_agent` with ``params``. ``goal_states`` (bool per state) says which
    terminations count as successes. ``progress`` is called with the number of runs
    finished after each chunk of ``chunk_runs`` runs.
    """
    runs = check_int("runs", runs, 1)
    model = _model_of(env_or_model)
    template = _template(agent, model.n_states, model.n_actions, params)
    tables = _fresh_tables(template, runs, model.n_states, model.n_actions)
    result = _run(model, template, tables, episodes=episodes, seed=seed, first_episode=0,
                  max_steps=max_steps, use_action_mask=use_action_mask, goal_states=goal_states,
                  eval_episodes=eval_episodes, count_updates=False, chunk_runs=chunk_runs,
                  progress=progress)
    if return_q:
        q = (tables.q1 + tables.q2) / 2.0 if isinstance(template, DoubleQLearningAgent) \
            else tables.q1
        result = BatchResult(result.returns, result.lengths, result.successes,
                             result.greedy_returns, q, result.elapsed)
    return result


def advance(
    env_or_model: Any,
    agent: TDAgent,
    episodes: int,
    *,
    seed: int = 0,
    max_steps: int | None = None,
    use_action_mask: bool = True,
) -> BatchResult:
    """Train ``agent`` itself for ``episodes`` more episodes at compiled speed.

    Its tables, visit counts, step count and place in its exploration schedule carry on
    from where they are (the agent must be between episodes) and are written back. The
    random choices come from the engine's generator seeded by ``seed``, not the agent's.
    """
    model = _model_of(env_or_model)
    double = isinstance(agent, DoubleQLearningAgent)
    ucb = isinstance(agent.exploration, UCBExploration)
    tables = _Tables(
        (agent.Q1 if double else agent.Q)[None].copy(),  # type: ignore[attr-defined]
        agent.Q2[None].copy() if double else np.zeros((1, 1, 1)),  # type: ignore[attr-defined]
        agent.visit_counts[None].copy(),
        agent.action_counts[None].copy() if ucb else np.zeros((1, 1, 1), dtype=np.int64),
        np.array([agent.total_steps], dtype=np.int64),
    )
    result = _run(model, agent, tables, episodes=episodes, seed=seed,
                  first_episode=agent._schedule_t, max_steps=max_steps,
                  use_action_mask=use_action_mask, goal_states=None, eval_episodes=0,
                  count_updates=True)
    if double:
        agent.Q1[...] = tables.q1[0]  # type: ignore[attr-defined]
        agent.Q2[...] = tables.q2[0]  # type: ignore[attr-defined]
    else:
        agent.Q[...] = tables.q1[0]
    agent.visit_counts[...] = tables.updates[0]
    if ucb:
        agent.action_counts[...] = tables.counts[0]
    agent.total_steps = int(tables.totals[0])
    agent.episodes_done += episodes
    for _ in range(episodes):
        agent.decay_epsilon()
    return result


def _run(
    model: Any, template: TDAgent, tables: _Tables, *, episodes: int, seed: int,
    first_episode: int, max_steps: int | None, use_action_mask: bool,
    goal_states: np.ndarray | None, eval_episodes: int | None, count_updates: bool,
    chunk_runs: int | None = None, progress: Callable[[int], None] | None = None,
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
    algorithm = _ALGORITHMS.get(type(template))
    kind = _EXPLORATION.get(type(template.exploration))
    if algorithm is None or kind is None:
        raise ValueError(f"the batch engine knows the built-in agents only, not {template!r}")
    schedule = template.schedule
    exploration_params = np.array(
        [schedule.value(first_episode + t) for t in range(episodes)], dtype=float)
    c = float(getattr(template.exploration, "c", 0.0))
    adaptive = template.alpha == "adaptive"
    alpha = 1.0 if adaptive else float(template.alpha)
    n = int(getattr(template, "n", 1))

    cum = np.cumsum(model.probs, axis=2)
    last = np.maximum(model.n_outcomes - 1, 0)
    np.put_along_axis(cum, last[..., None], 1.0, axis=2)
    valid = np.ones((n_states, n_actions), dtype=bool)
    if use_action_mask:
        valid = np.asarray(model.action_mask, dtype=bool).copy()
        valid[~valid.any(axis=1)] = True
    n_valid = valid.sum(axis=1).astype(np.int64)
    start_states = np.flatnonzero(model.start).astype(np.int64)
    start_cum = np.cumsum(model.start[start_states])
    start_cum[-1] = 1.0
    limits = [x for x in (model.time_limit, max_steps) if x is not None]
    limit = min(limits) if limits else -1
    noisy = model.reward_std is not None
    reward_std = model.reward_std if noisy else np.zeros((1, 1, 1))
    goal = np.zeros(n_states, dtype=bool) if goal_states is None else np.asarray(
        goal_states, dtype=bool)
    if eval_episodes is None:
        stochastic = bool((model.n_outcomes > 1).any()) or noisy or len(start_states) > 1
        eval_episodes = 20 if stochastic else 1
    eval_limit = limit if limit > 0 else _NO_LIMIT_EVAL

    runs = tables.q1.shape[0]
    seeds = np.random.SeedSequence(seed).generate_state(runs, np.uint64) | np.uint64(1)
    returns = np.zeros((runs, episodes))
    lengths = np.zeros((runs, episodes), dtype=np.int64)
    successes = np.zeros((runs, episodes), dtype=bool)
    greedy = np.zeros(runs)
    next_states = model.next_states.astype(np.int64)
    rewards = model.rewards.astype(float)
    terminals = model.terminals.astype(bool)
    n_outcomes = model.n_outcomes.astype(np.int64)

    kernel = _load()
    chunk = runs if chunk_runs is None else max(1, int(chunk_runs))
    elapsed = 0.0
    for lo in range(0, runs, chunk):
        hi = min(lo + chunk, runs)
        started = time.perf_counter()
        _interruptible(
            kernel, algorithm, kind, exploration_params, c, alpha, adaptive,
            float(template.gamma), n, cum, next_states, rewards, reward_std, noisy, terminals,
            n_outcomes, start_states, start_cum, int(limit), valid, n_valid, seeds[lo:hi], tables.q1[lo:hi],
            tables.q2[lo:hi], tables.updates[lo:hi], tables.counts[lo:hi],
            tables.totals[lo:hi], count_updates, returns[lo:hi], lengths[lo:hi],
            successes[lo:hi], goal, greedy[lo:hi], int(eval_episodes), int(eval_limit),
        )
        elapsed += time.perf_counter() - started
        if progress is not None:
            progress(hi)
    return BatchResult(returns, lengths, successes, greedy, None, elapsed)


def _interruptible(kernel: Any, *args: Any) -> None:
    """Run the kernel (which releases the GIL) in a thread while this one waits in short
    joins, so that Ctrl-C lands here at once; it then sets the kernel's stop flag, waits
    the few microseconds the kernel needs to notice, and raises KeyboardInterrupt.

    Off the main thread (the app's fast-forward worker) no Ctrl-C can arrive, and a thread
    per call would cost more than the app's short chunks: the kernel is called directly."""
    stop = np.zeros(1, dtype=np.bool_)
    if threading.current_thread() is not threading.main_thread():
        kernel(*args, stop)
        return
    failure: list[BaseException] = []

    def call() -> None:
        try:
            kernel(*args, stop)
        except BaseException as exc:  # re-raised in the caller's thread
            failure.append(exc)

    thread = threading.Thread(target=call, name="tabrl-batch", daemon=True)
    thread.start()
    try:
        while thread.is_alive():
            thread.join(0.05)
    except KeyboardInterrupt:
        stop[0] = True
        thread.join()
        raise
    if failure:
        raise failure[0]


def ready() -> bool:
    """Whether the compiled kernel is loaded (after :func:`warm_up`)."""
    return _kernel is not None


def warm_up() -> None:
    """Compile (or load) the kernel now, so that timings exclude it."""
    from types import SimpleNamespace

    from agents.schedules import ConstantSchedule

    one = np.ones((1, 1, 1))
    tiny = SimpleNamespace(  # one state, one action, over at once
        probs=one, next_states=np.zeros((1, 1, 1), dtype=np.int64), rewards=np.zeros_like(one),
        terminals=one.astype(bool), n_outcomes=np.ones((1, 1), dtype=np.int64), start=np.ones(1),
        action_mask=np.ones((1, 1), dtype=bool), time_limit=None, exact=True, reward_std=None,
        note="", n_states=1, n_actions=1,
    )
    run_batch(tiny, QLearningAgent(1, 1, schedule=ConstantSchedule(0.1)), runs=1, episodes=1)
