"""Prediction: learning the values of a fixed policy (Sutton & Barto chapters 6, 7 and 12).

A fixed policy's episodes do not depend on what is learnt from them, so they are drawn
first (:func:`walks`, one seeded generator per run) and every learner then reads the same
episodes: TD(0), constant-alpha Monte Carlo (every visit, eq. 6.1), n-step TD, TD(lambda)
with accumulating or replacing traces, the offline lambda-return, true online TD(lambda),
and batch TD(0) and batch Monte Carlo (Figure 6.2). Each learner runs all the runs at once
(numpy over the runs axis) and gives the values after every episode, so that the root-mean
-square error against the true values (:func:`rms`) can be read per episode, as the book's
figures plot it.

How each one updates (V of a terminal state is 0 throughout):

- ``td-0``: V(S_t) += alpha [R_{t+1} + gamma V(S_{t+1}) - V(S_t)] after each step.
- ``mc``: at the episode's end, for t = 0 .. T-1 in order, V(S_t) += alpha [G_t - V(S_t)]
  (every visit; a state met twice is moved twice).
- ``n-step-td``: V(S_tau) += alpha [G_{tau:tau+n} - V(S_tau)] as soon as R_{tau+n} is known
  (eq. 7.2), bootstrapping on V(S_{tau+n}) as it is then.
- ``td-lambda``: after each step the traces decay by gamma lambda, S_t's trace is raised by
  1 (accumulating) or set to 1 (replacing), and every state moves by alpha delta_t e(s).
- ``lambda-return``: at the episode's end, the lambda-returns of every step computed from
  the values at the episode's start, G^l_t = R_{t+1} + gamma [(1 - l) V(S_{t+1}) + l
  G^l_{t+1}], then applied in order, V(S_t) += alpha [G^l_t - V(S_t)].
- ``true-online-td``: the true online TD(lambda) of section 12.5, with dutch traces.
- ``batch-td`` / ``batch-mc``: after each episode, the values to which the updates repeated
  over all the episodes so far converge (for a small enough alpha): batch TD(0)'s is the
  certainty-equivalence estimate (the values of the model the episodes so far make),
  batch Monte Carlo's the mean of the returns that followed each visit. States never met
  keep their initial value.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np

#: the prediction learners, by name
METHODS = ("td-0", "mc", "n-step-td", "td-lambda", "lambda-return", "true-online-td",
           "batch-td", "batch-mc")
TRACES = ("accumulating", "replacing")
#: the longest episode drawn (a policy that never ends is cut here, truncated)
MAX_STEPS = 100_000
#: the most steps a set of walks keeps, and the most cells its padded arrays may have
MAX_TOTAL_STEPS = 20_000_000
MAX_CELLS = 60_000_000


@dataclass(frozen=True)
class Walks:
    """Episodes of one fixed policy, per run and episode, padded to the longest: the states
    S_0 .. S_T (then the last state again), the rewards R_1 .. R_T (then 0), and T."""

    states: np.ndarray
    """(R, E, L + 1) int64"""
    rewards: np.ndarray
    """(R, E, L) float"""
    lengths: np.ndarray
    """(R, E) int64: T, the steps of each episode"""
    n_states: int

    @property
    def runs(self) -> int:
        return int(self.states.shape[0])

    @property
    def episodes(self) -> int:
        return int(self.states.shape[1])


def walks(model: Any, policy: np.ndarray, runs: int, episodes: int, seed: int,
          max_steps: int = MAX_STEPS) -> Walks:
    """``episodes`` episodes of ``policy`` ((S, A) probabilities) on a transition model
    (``envs.transition_model``), for each of ``runs`` runs: run r draws every action and
    outcome from ``numpy.random.default_rng([seed, r])``, so a run's episodes are the same
    whatever the number of runs."""
    policy = np.asarray(policy, dtype=float)
    n_states = int(model.n_states)
    if policy.shape != (n_states, int(model.n_actions)):
        raise ValueError(f"the policy must be {n_states} x {model.n_actions}, got "
                         f"{policy.shape}")
    policy_cum = np.cumsum(policy, axis=1)
    outcome_cum = np.cumsum(model.probs, axis=2)
    start_cum = np.cumsum(model.start)
    drawn: list[list[tuple[list[int], list[float]]]] = []
    longest = total = 0
    for run in range(runs):
        rng = np.random.default_rng([seed, run])
        mine = []
        for _ in range(episodes):
            s = int(np.searchsorted(start_cum, rng.random() * start_cum[-1], side="right"))
            states, rewards = [s], []
            for _ in range(max_steps):
                a = int(np.searchsorted(policy_cum[s], rng.random() * policy_cum[s, -1],
                                        side="right"))
                k = int(np.searchsorted(outcome_cum[s, a], rng.random() * outcome_cum[s, a, -1],
                                        side="right"))
                k = min(k, int(model.n_outcomes[s, a]) - 1)
                rewards.append(float(model.rewards[s, a, k]))
                done = bool(model.terminals[s, a, k])
                s = int(model.next_states[s, a, k])
                states.append(s)
                if done:
                    break
            mine.append((states, rewards))
            longest = max(longest, len(rewards))
            total += len(rewards)
            if total > MAX_TOTAL_STEPS:
                raise ValueError(f"the episodes drawn passed {MAX_TOTAL_STEPS:,} steps in all: "
                                 f"fewer runs or episodes")
        drawn.append(mine)
    if runs * episodes * (longest + 1) > MAX_CELLS:
        raise ValueError(f"{runs:,} runs x {episodes:,} episodes of up to {longest:,} steps "
                         f"are too many to keep side by side: fewer runs or episodes")
    states_out = np.zeros((runs, episodes, longest + 1), dtype=np.int64)
    rewards_out = np.zeros((runs, episodes, longest))
    lengths = np.zeros((runs, episodes), dtype=np.int64)
    for r, mine in enumerate(drawn):
        for e, (states, rewards) in enumerate(mine):
            t = len(rewards)
            states_out[r, e, : t + 1] = states
            states_out[r, e, t + 1:] = states[-1]
            rewards_out[r, e, :t] = rewards
            lengths[r, e] = t
    return Walks(states_out, rewards_out, lengths, n_states)


def random_walk_policy(n_states: int, right: float = 0.5) -> np.ndarray:
    """The random walk's policy on :class:`envs.RandomWalkEnv`: left and right alike."""
    policy = np.zeros((n_states, 2))
    policy[:, 0], policy[:, 1] = 1.0 - right, right
    return policy


@dataclass(frozen=True)
class Settings:
    """What a prediction learner is run with."""

    method: str
    alpha: float = 0.1
    gamma: float = 1.0
    n: int = 1
    """n-step TD's n"""
    lam: float = 0.0
    """lambda, for td-lambda, lambda-return and true-online-td"""
    trace: str = "accumulating"
    initial: float = 0.0
    """V of every non-terminal state before the first episode (Example 6.2: 0.5)"""

    def __post_init__(self) -> None:
        if self.method not in METHODS:
            raise ValueError(f"unknown prediction method {self.method!r}; valid: "
                             f"{', '.join(METHODS)}")
        if not 0.0 <= self.alpha <= 1.0 or not 0.0 <= self.gamma <= 1.0:
            raise ValueError(f"alpha and gamma must be in [0, 1], got {self.alpha}, {self.gamma}")
        if not 0.0 <= self.lam <= 1.0:
            raise ValueError(f"lambda must be in [0, 1], got {self.lam}")
        if isinstance(self.n, bool) or not isinstance(self.n, int) or self.n < 1:
            raise ValueError(f"n must be an integer >= 1, got {self.n!r}")
        if self.trace not in TRACES:
            raise ValueError(f"trace must be one of {', '.join(TRACES)}, got {self.trace!r}")


def learn(walks_: Walks, settings: Settings, terminal: Sequence[int] | np.ndarray = ()
          ) -> np.ndarray:
    """(R, E + 1, S): every run's values before the first episode and after each one.
    ``terminal``: the terminal states (their value stays 0)."""
    runs, episodes, n_states = walks_.runs, walks_.episodes, walks_.n_states
    ends = np.zeros(n_states, dtype=bool)
    ends[list(terminal)] = True
    values = np.full((runs, n_states), float(settings.initial))
    values[:, ends] = 0.0
    out = np.zeros((runs, episodes + 1, n_states))
    out[:, 0] = values
    step = _EPISODE[settings.method]
    history: dict[str, Any] = {}
    with np.errstate(over="ignore", invalid="ignore"):  # (TD(lambda) at a high alpha
        for e in range(episodes):                      # diverges: its values say so)
            step(values, walks_, e, settings, ends, history)
            out[:, e + 1] = values
    return out


def rms(values: np.ndarray, truth: np.ndarray, states: Sequence[int] | np.ndarray) -> np.ndarray:
    """The root-mean-square error over ``states`` of each set of values (the last axis)
    against ``truth``: (R, E + 1, S) values give (R, E + 1)."""
    picked = list(states)
    with np.errstate(over="ignore", invalid="ignore"):
        return np.sqrt(np.mean((values[..., picked] - truth[picked]) ** 2, axis=-1))


# -- the learners, one episode at a time, every run at once ----------------------------
def _episode(walks_: Walks, e: int) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    runs = np.arange(walks_.runs)
    return runs, walks_.states[:, e], walks_.rewards[:, e], walks_.lengths[:, e]


def _td0(values: np.ndarray, walks_: Walks, e: int, s: Settings, ends: np.ndarray,
         _history: dict[str, Any]) -> None:
    runs, states, rewards, lengths = _episode(walks_, e)
    for t in range(rewards.shape[1]):
        here, there = states[:, t], states[:, t + 1]
        active = t < lengths
        delta = rewards[:, t] + s.gamma * values[runs, there] - values[runs, here]
        values[runs, here] += s.alpha * delta * active


def _returns(rewards: np.ndarray, lengths: np.ndarray, gamma: float) -> np.ndarray:
    """(R, L) G_t of every step (0 past the end)."""
    out = np.zeros(rewards.shape)
    following = np.zeros(rewards.shape[0])
    for t in range(rewards.shape[1] - 1, -1, -1):
        following = np.where(t < lengths, rewards[:, t] + gamma * following, 0.0)
        out[:, t] = following
    return out


def _mc(values: np.ndarray, walks_: Walks, e: int, s: Settings, ends: np.ndarray,
        _history: dict[str, Any]) -> None:
    runs, states, rewards, lengths = _episode(walks_, e)
    _in_order(values, runs, states, lengths, _returns(rewards, lengths, s.gamma), s.alpha)


def _in_order(values: np.ndarray, runs: np.ndarray, states: np.ndarray, lengths: np.ndarray,
              targets: np.ndarray, alpha: float) -> None:
    """At an episode's end: V(S_t) += alpha [target_t - V(S_t)] for t = 0 .. T-1 in order
    (a state met twice moves twice, the second time from where the first left it)."""
    for t in range(targets.shape[1]):
        here = states[:, t]
        values[runs, here] += alpha * (targets[:, t] - values[runs, here]) * (t < lengths)


def _n_step(values: np.ndarray, walks_: Walks, e: int, s: Settings, ends: np.ndarray,
            _history: dict[str, Any]) -> None:
    runs, states, rewards, lengths = _episode(walks_, e)
    steps = rewards.shape[1]
    exact = s.gamma == 1.0
    if exact:  # the rewards summed from the start: G_{tau:k} = D_k - D_tau
        summed = np.concatenate([np.zeros((rewards.shape[0], 1)),
                                 np.cumsum(rewards, axis=1)], axis=1)
    for tau in range(steps):
        active = tau < lengths
        end = np.minimum(tau + s.n, lengths)
        if exact:
            partial = summed[runs, end] - summed[:, tau]
        else:  # (no division by a vanishing gamma^tau: the n rewards summed as they are)
            partial = np.zeros(rewards.shape[0])
            for i in range(min(s.n, steps - tau)):
                partial += np.where(tau + i < end, s.gamma ** i * rewards[:, tau + i], 0.0)
        bootstrap = tau + s.n < lengths
        ahead = states[runs, np.minimum(tau + s.n, steps)]
        target = partial + np.where(bootstrap, s.gamma ** s.n * values[runs, ahead], 0.0)
        here = states[:, tau]
        values[runs, here] += s.alpha * (target - values[runs, here]) * active


def _td_lambda(values: np.ndarray, walks_: Walks, e: int, s: Settings, ends: np.ndarray,
               _history: dict[str, Any]) -> None:
    runs, states, rewards, lengths = _episode(walks_, e)
    traces = np.zeros(values.shape)
    for t in range(rewards.shape[1]):
        here, there = states[:, t], states[:, t + 1]
        active = t < lengths
        traces *= s.gamma * s.lam
        if s.trace == "replacing":
            traces[runs, here] = np.where(active, 1.0, traces[runs, here])
        else:
            traces[runs, here] += active
        delta = (rewards[:, t] + s.gamma * values[runs, there] - values[runs, here]) * active
        values += s.alpha * delta[:, None] * traces
        values[:, ends] = 0.0


def _lambda_return(values: np.ndarray, walks_: Walks, e: int, s: Settings, ends: np.ndarray,
                   _history: dict[str, Any]) -> None:
    runs, states, rewards, lengths = _episode(walks_, e)
    start = values.copy()  # (the targets: from the values at the episode's start)
    steps = rewards.shape[1]
    targets = np.zeros(rewards.shape)
    following = np.zeros(rewards.shape[0])
    for t in range(steps - 1, -1, -1):
        there = states[:, t + 1]
        last = t + 1 >= lengths  # S_{t+1} ends the episode: G^l_t = R_T
        blended = (1.0 - s.lam) * start[runs, there] + s.lam * following
        following = np.where(t < lengths,
                             rewards[:, t] + s.gamma * np.where(last, 0.0, blended), 0.0)
        targets[:, t] = following
    _in_order(values, runs, states, lengths, targets, s.alpha)


def _true_online(values: np.ndarray, walks_: Walks, e: int, s: Settings, ends: np.ndarray,
                 _history: dict[str, Any]) -> None:
    runs, states, rewards, lengths = _episode(walks_, e)
    traces = np.zeros(values.shape)
    old = np.zeros(values.shape[0])
    decay = s.gamma * s.lam
    for t in range(rewards.shape[1]):
        here, there = states[:, t], states[:, t + 1]
        active = t < lengths
        v_here, v_there = values[runs, here], values[runs, there]
        delta = rewards[:, t] + s.gamma * v_there - v_here
        on = traces[runs, here]
        traces *= decay
        traces[runs, here] += (1.0 - s.alpha * decay * on)
        change = np.where(active, s.alpha * (delta + v_here - old), 0.0)
        values += change[:, None] * traces
        values[runs, here] -= np.where(active, s.alpha * (v_here - old), 0.0)
        values[:, ends] = 0.0
        old = np.where(active, v_there, old)
        traces[~active] = 0.0  # (a run whose episode is over keeps its values)


def _batch(values: np.ndarray, walks_: Walks, e: int, s: Settings, ends: np.ndarray,
           history: dict[str, Any]) -> None:
    """Batch TD(0) or batch MC: the values the repeated updates converge to, from the
    episodes so far (counted as they come)."""
    runs, states, rewards, lengths = _episode(walks_, e)
    n = walks_.n_states
    if "visits" not in history:
        history["visits"] = np.zeros((walks_.runs, n))
        history["returns"] = np.zeros((walks_.runs, n))
        history["moves"] = np.zeros((walks_.runs, n, n))
        history["paid"] = np.zeros((walks_.runs, n))
        history["initial"] = values.copy()
    visits, moves, paid = history["visits"], history["moves"], history["paid"]
    returns = _returns(rewards, lengths, s.gamma)
    for t in range(rewards.shape[1]):
        active = t < lengths
        here, there = states[:, t], states[:, t + 1]
        visits[runs, here] += active
        history["returns"][runs, here] += returns[:, t] * active
        moves[runs, here, there] += active
        paid[runs, here] += rewards[:, t] * active
    seen = visits > 0
    if s.method == "batch-mc":
        mean = np.divide(history["returns"], visits, out=np.zeros(visits.shape), where=seen)
        values[...] = np.where(seen, mean, history["initial"])
        return
    for r in range(walks_.runs):  # certainty equivalence: the empirical model's values
        mine = np.flatnonzero(seen[r] & ~ends)
        if not mine.size:
            continue
        p = moves[r][np.ix_(mine, mine)] / visits[r, mine, None]
        reward = paid[r, mine] / visits[r, mine]
        solved = np.linalg.lstsq(np.eye(mine.size) - s.gamma * p, reward, rcond=None)[0]
        values[r, mine] = solved


_EPISODE = {"td-0": _td0, "mc": _mc, "n-step-td": _n_step, "td-lambda": _td_lambda,
            "lambda-return": _lambda_return, "true-online-td": _true_online,
            "batch-td": _batch, "batch-mc": _batch}
