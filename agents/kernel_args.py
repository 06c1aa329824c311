"""The batch kernel's arguments and what a batch gives back (:class:`BatchResult`). The
arguments: the env (:class:`Model`, from a transition model by
:func:`model_arrays`, made once per model), the settings, the tables each run learns,
the work space and the outputs, each a named tuple numba reads field by field (a new rule
adds a field, not a position in long argument lists)."""

from __future__ import annotations

from collections.abc import Callable, Sequence
from dataclasses import dataclass
from typing import Any, NamedTuple

import numpy as np

from agents.records import Episodes, Recorded
from agents.rng import sfc64_state
from agents.training import cumulative, split_seed


@dataclass(frozen=True)
class Greedy:
    """The greedy episodes after training, per run (``eval_episodes`` of them each)."""

    episodes: int
    reached: np.ndarray
    """(R,) int64: episodes that ended in a goal state"""
    reached_steps: np.ndarray
    """(R,) int64: the steps those took, summed"""
    loops: np.ndarray
    """(R,) int64: episodes that never ended (the evaluation's step cap)"""


@dataclass(frozen=True)
class BatchResult(Recorded):
    """What each run's episodes recorded (:class:`agents.records.Episodes`, (R, E)), and
    the greedy evaluation and final tables after training."""

    episodes: Episodes
    """(R, E) per run and episode; the probed state's columns with ``probe``"""
    greedy_returns: np.ndarray
    """(R,) return of the greedy policy after training (mean over evaluation episodes)"""
    q: np.ndarray | None
    """(R, S, A) the final tables, when asked for"""
    elapsed: float
    """seconds in the compiled loops"""
    tables: dict[str, np.ndarray] | None = None
    """(R, S, A) each final table by name (Q, or Q1 and Q2), when ``q`` was asked for"""
    greedy: Greedy | None = None
    """how the greedy evaluation after training went, per run"""

    @property
    def updates_per_second(self) -> float:
        return self.updates / self.elapsed if self.elapsed > 0 else 0.0


def run_seed(seed: int | Sequence[int], run: int) -> list[int]:
    """The seed of run ``run``: ``[*seed, run]``. numpy's SeedSequence pads entropy with
    zeros, so run 0 of seed s is seed s itself (for a seed of up to three numbers)."""
    base = [int(seed)] if isinstance(seed, (int, np.integer)) else [int(x) for x in seed]
    return [*base, run]


def run_streams(seed: int | Sequence[int], runs: int,
                first: int = 0) -> tuple[np.ndarray, np.ndarray]:
    """The (agent, env) SFC64 states of runs ``first`` .. ``first + runs - 1``: those
    ``agents.train(..., seed=run_seed(seed, r))`` starts from."""
    agent_rng = np.zeros((runs, 4), dtype=np.uint64)
    env_rng = np.zeros((runs, 4), dtype=np.uint64)
    for i in range(runs):
        env_seed, agent_seed = split_seed(run_seed(seed, first + i))
        env_rng[i] = sfc64_state(env_seed)
        agent_rng[i] = sfc64_state(agent_seed)
    return agent_rng, env_rng


# The kernel's arguments, in four groups (numba reads named tuples field by field), so a
# new rule adds a field, not a position in three long argument lists.


class Model(NamedTuple):
    """The env, as the kernel samples it: one layer per phase (a map's timed changes; one
    layer for every other env), the kernel switching layers on the env's step clock."""

    cum: np.ndarray  # (P, S, A, K) cumulative outcome probabilities, the last real one 1
    next_states: np.ndarray  # (P, S, A, K) int64
    rewards: np.ndarray  # (P, S, A, K) float (the means where rewards are Gaussian)
    reward_std: np.ndarray  # (P, S, A, K) float, or (1, 1, 1, 1) when not noisy
    noisy: bool
    terminals: np.ndarray  # (P, S, A, K) bool
    n_outcomes: np.ndarray  # (P, S, A) int64
    start_states: np.ndarray  # (P, N) int64
    start_cum: np.ndarray  # (P, N) cumulative start probabilities
    n_starts: np.ndarray  # (P,) int64: how many of the N are real
    change_at: np.ndarray  # (P,) int64: the clock at which layer p + 1 begins; -1 at the end
    valid: np.ndarray  # (S, A) int64: the valid actions of s first, n_valid[s] of them
    n_valid: np.ndarray  # (S,) int64
    goal: np.ndarray  # (S,) bool: terminations that count as successes


class Settings(NamedTuple):
    """The agent's settings, and what the kernel is asked to keep."""

    algorithm: int
    kind: int  # exploration: 0 epsilon-greedy, 1 Boltzmann, 2 UCB
    alpha: float  # 1.0 when adaptive
    adaptive: bool
    gamma: float
    n: int
    c: float
    limit: int  # steps an episode may last, -1 for no limit
    params: np.ndarray  # (E,) epsilon or temperature for each episode
    counting: bool  # keep N(s, a) (adaptive alpha, or an agent to write back)
    track_counts: bool  # keep the action counts (UCB, or an agent to write back)
    eval_episodes: int
    eval_limit: int
    clock: int  # the env's steps so far, on which a map's timed changes come
    probe_state: int  # the state watched each episode (-1: none)
    probe_action: int
    planning: int  # Dyna's planning updates per real step
    kappa: float  # Dyna-Q+'s bonus weight (0: none)
    every_action: bool  # Dyna-Q+: a visited state's untried actions join the model
    lam: float  # the traces' lambda
    replacing: bool  # replacing traces (else accumulating)
    theta: float  # prioritized sweeping's threshold
    extra: np.ndarray  # the algorithm's own settings a step reads (agents.params.ENGINE_ORDER)


class Tables(NamedTuple):
    """What each run starts from and leaves behind."""

    q1: np.ndarray  # (R, S, A)
    q2: np.ndarray  # (R, S, A) for Double Q, else (R, 1, 1)
    updates: np.ndarray  # (R, S, A) int64 N(s, a) when counting, else (R, 1, 1)
    counts: np.ndarray  # (R, S, A) int64 action counts when tracked, else (R, 1, 1)
    totals: np.ndarray  # (R,) int64 actions chosen so far (UCB's t)
    agent_rng: np.ndarray  # (R, 4) uint64 SFC64 states of the agents' streams
    env_rng: np.ndarray  # (R, 4) uint64 SFC64 states of the envs' streams
    # Dyna's model (agents.dyna.MODEL): (R, S, A) for a planner, else (R, 1, 1)
    m_next: np.ndarray  # int64 s' + 1 (0: not in the model)
    m_reward: np.ndarray
    m_end: np.ndarray  # int64 1 where the pair ended the episode
    m_tried: np.ndarray  # int64 the real step it was last tried at
    m_order: np.ndarray  # int64 the pairs known, in order, read flat
    m_regs: np.ndarray  # (R, 2) int64 [pairs known, real steps]
    e: np.ndarray  # (R, S, A) eligibility traces for a trace agent, else (R, 1, 1)
    pq: np.ndarray  # (R, S, A) prioritized sweeping's queue (priorities), else (R, 1, 1)

    def chunk(self, lo: int, hi: int) -> Tables:
        return Tables(*(x[lo:hi] for x in self))


def _empty_models(runs: int, n_states: int, n_actions: int, planner: bool) -> tuple[np.ndarray, ...]:
    shape = (runs, n_states, n_actions) if planner else (runs, 1, 1)
    return (np.zeros(shape, dtype=np.int64), np.zeros(shape), np.zeros(shape, dtype=np.int64),
            np.zeros(shape, dtype=np.int64), np.zeros(shape, dtype=np.int64),
            np.zeros((runs, 2), dtype=np.int64))


def queue_blocks(n_pairs: int) -> tuple[int, int]:
    """How the engine cuts prioritized sweeping's queue of ``n_pairs`` pairs: blocks of
    2^shift consecutive pairs, 2^shift at least sqrt(n_pairs); (shift, how many blocks)."""
    shift = 0
    while 4 ** shift < n_pairs:
        shift += 1
    return shift, -(-n_pairs // 2 ** shift)


class Work(NamedTuple):
    """Each run's scratch space (allocated here: the kernel's arrays own no memory)."""

    scratch: np.ndarray  # (R, A) policy, weights or scores
    both: np.ndarray  # (R, A) Q1 + Q2 of one state
    ring_s: np.ndarray  # (R, n) n-step SARSA's pending states
    ring_a: np.ndarray  # (R, n) ... actions
    ring_r: np.ndarray  # (R, n) ... rewards
    ring_pos: np.ndarray  # (R, 2) int64 ... where the oldest sits, how many are pending
    regs: np.ndarray  # (R, 1) int64 the actions chosen so far, as the run goes
    e_pairs: np.ndarray  # (R, S A + 1) int64 the pairs with a trace (how many first)
    pw: np.ndarray  # (R, 3 S A + S + 1) int64 prioritized sweeping's predecessor lists
    bmax: np.ndarray  # (R, blocks) ... its queue's largest priority in each block of pairs

    @classmethod
    def of(cls, runs: int, n_actions: int, n: int, traced_pairs: int = 0,
           sweeping_pairs: int = 0, n_states: int = 0) -> Work:
        ring = max(n, 1)
        sweeping = 3 * sweeping_pairs + n_states + 1 if sweeping_pairs else 0
        shift, blocks = queue_blocks(sweeping_pairs) if sweeping_pairs else (0, 1)
        pw = np.zeros((runs, sweeping if sweeping else 1), dtype=np.int64)
        pw[:, 0] = shift
        return cls(np.zeros((runs, n_actions)), np.zeros((runs, n_actions)),
                   np.zeros((runs, ring), dtype=np.int64), np.zeros((runs, ring), dtype=np.int64),
                   np.zeros((runs, ring)), np.zeros((runs, 2), dtype=np.int64),
                   np.zeros((runs, 1), dtype=np.int64),
                   np.zeros((runs, traced_pairs + 1), dtype=np.int64),
                   pw, np.zeros((runs, blocks)))

    def chunk(self, lo: int, hi: int) -> Work:
        return Work(*(x[lo:hi] for x in self))


class Outputs(NamedTuple):
    """The kernel's output buffers: the columns of :class:`Episodes` (numba reads a named
    tuple, not the record; :meth:`episodes` makes the record of them) and the greedy
    evaluation's."""

    returns: np.ndarray  # (R, E)
    lengths: np.ndarray  # (R, E) int64
    successes: np.ndarray  # (R, E) bool
    greedy: np.ndarray  # (R,)
    greedy_reached: np.ndarray  # (R,) int64
    greedy_steps: np.ndarray  # (R,) int64
    greedy_loops: np.ndarray  # (R,) int64
    visits: np.ndarray  # (R, E) int64 when probing, else (R, 1)
    hits: np.ndarray  # (R, E) int64 when probing, else (R, 1)
    values: np.ndarray  # (R, E) when probing, else (R, 1)

    @classmethod
    def of(cls, runs: int, episodes: int, probing: bool) -> Outputs:
        probed = episodes if probing else 1
        return cls(np.zeros((runs, episodes)), np.zeros((runs, episodes), dtype=np.int64),
                   np.zeros((runs, episodes), dtype=bool), np.zeros(runs),
                   np.zeros(runs, dtype=np.int64), np.zeros(runs, dtype=np.int64),
                   np.zeros(runs, dtype=np.int64), np.zeros((runs, probed), dtype=np.int64),
                   np.zeros((runs, probed), dtype=np.int64), np.zeros((runs, probed)))

    def chunk(self, lo: int, hi: int) -> Outputs:
        return Outputs(*(x[lo:hi] for x in self))

    def episodes(self, probe: tuple[int, int] | None) -> Episodes:
        """What the kernel wrote, as the one per-episode record."""
        if probe is None:
            return Episodes(self.returns, self.lengths, self.successes)
        return Episodes(self.returns, self.lengths, self.successes, self.visits, self.hits,
                        self.values, state=probe[0], action=probe[1])


_CACHE: dict[tuple[Any, ...], tuple[Any, Any]] = {}
_CACHE_SIZE = 16


def _cached(key: tuple[Any, ...], model: Any, goal_states: Any, build: Callable[[], Any]) -> Any:
    """What ``build`` makes of ``model``, made once per model (the app's fast-forward calls
    the engine ten times a second on the same model). Keyed by identity; the entry holds
    the model, so an id is never reused while its entry lives."""
    full = (*key, id(model), None if goal_states is None else id(goal_states))
    hit = _CACHE.get(full)
    if hit is not None and hit[0] is model:
        return hit[1]
    if len(_CACHE) >= _CACHE_SIZE:
        _CACHE.pop(next(iter(_CACHE)))
    value = build()
    _CACHE[full] = (model, value)
    return value


def model_arrays(model: Any, *, use_action_mask: bool = True,
                 goal_states: np.ndarray | None = None) -> Model:
    """The kernel's view of a transition model (and of its timed changes, one layer each)."""
    n_states, n_actions = model.n_states, model.n_actions
    phases = [model] + [later for _, later in getattr(model, "changes", ())]
    k = max(m.probs.shape[2] for m in phases)
    starts = [cumulative(m) for m in phases]
    n = max(len(st) for _, st, _ in starts)
    shape = (len(phases), n_states, n_actions, k)
    cum, rewards = np.ones(shape), np.zeros(shape)
    next_states, terminals = np.zeros(shape, dtype=np.int64), np.zeros(shape, dtype=bool)
    noisy = model.reward_std is not None
    std = np.zeros(shape if noisy else (1, 1, 1, 1))
    n_outcomes = np.zeros(shape[:3], dtype=np.int64)
    start_states = np.zeros((len(phases), n), dtype=np.int64)
    start_cum = np.ones((len(phases), n))
    n_starts = np.zeros(len(phases), dtype=np.int64)
    for p, (m, (layer_cum, st, sc)) in enumerate(zip(phases, starts, strict=True)):
        kk = m.probs.shape[2]
        cum[p, :, :, :kk] = layer_cum
        next_states[p, :, :, :kk] = m.next_states
        next_states[p, :, :, kk:] = m.next_states[:, :, -1:]  # padding: the last real one
        rewards[p, :, :, :kk] = m.rewards
        terminals[p, :, :, :kk] = m.terminals
        if noisy and m.reward_std is not None:
            std[p, :, :, :kk] = m.reward_std
        n_outcomes[p] = m.n_outcomes
        start_states[p, : len(st)] = st
        start_cum[p, : len(sc)] = sc
        n_starts[p] = len(st)
    change_at = np.array([at for at, _ in getattr(model, "changes", ())] + [-1], dtype=np.int64)
    mask = np.ones((n_states, n_actions), dtype=bool)
    if use_action_mask:
        mask = np.asarray(model.action_mask, dtype=bool).copy()
        mask[~mask.any(axis=1)] = True
    n_valid = mask.sum(axis=1).astype(np.int64)
    valid = np.zeros((n_states, n_actions), dtype=np.int64)
    for s in range(n_states):
        actions = np.flatnonzero(mask[s])
        valid[s, : len(actions)] = actions
    goal = np.zeros(n_states, dtype=bool) if goal_states is None else np.asarray(
        goal_states, dtype=bool)
    c = np.ascontiguousarray  # the kernel reads every array as C-contiguous memory
    return Model(c(cum), c(next_states), c(rewards), c(std), noisy, c(terminals),
                 c(n_outcomes), c(start_states), c(start_cum), n_starts, change_at, c(valid),
                 c(n_valid), c(goal))
