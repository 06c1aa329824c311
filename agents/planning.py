"""Value iteration over a transition model: the Q* the learners are compared with."""

from __future__ import annotations

from typing import Any

import numpy as np

from agents.validation import check_number

#: value iteration is left out of the tools above this many states (it takes a second or
#: two at 50,000 here, an open 300 x 300 map 4.8 s, a 1000 x 1000 one minutes)
OPTIMAL_STATES = 50_000


class TooLarge(ValueError):
    """A model with more states than value iteration is asked to take (its message says
    how many)."""


def value_iteration(
    env_or_model: Any, gamma: float, tol: float = 1e-10, max_iterations: int = 100_000,
    max_states: int | None = None,
) -> tuple[np.ndarray, np.ndarray]:
    """(Q*, V*) by value iteration.

    ``env_or_model`` is an env with a transition table or an ``envs.TransitionModel``.
    Masked actions get Q* = -inf. Time limits are ignored (the infinite-horizon answer).
    ``max_states``: a larger model raises :class:`TooLarge` before any work is done (the
    tools pass :data:`OPTIMAL_STATES`).
    """
    gamma = check_number("gamma", gamma, 0.0, 1.0)
    model = env_or_model
    if not hasattr(model, "probs"):
        from envs.model import transition_model  # an env: envs knows how to read it

        model = transition_model(env_or_model)
    if max_states is not None and model.probs.shape[0] > max_states:
        raise TooLarge(f"value iteration over {model.probs.shape[0]:,} states would take "
                       f"minutes here (it is left out above {max_states:,})")
    probs, rewards = model.probs, model.rewards
    next_states, continuing = model.next_states, ~model.terminals
    mask = np.asarray(model.action_mask, dtype=bool).copy()
    mask[~mask.any(axis=1)] = True
    expected_reward = (probs * rewards).sum(axis=2)
    v = np.zeros(probs.shape[0])
    q = expected_reward.copy()
    for _ in range(max_iterations):
        q = expected_reward + gamma * (probs * continuing * v[next_states]).sum(axis=2)
        q[~mask] = -np.inf
        v_new = q.max(axis=1)
        delta = float(np.max(np.abs(v_new - v)))
        v = v_new
        if delta < tol:
            break
    else:
        raise RuntimeError(f"value iteration did not converge in {max_iterations} iterations")
    return q, v


def greedy_path(
    q: np.ndarray, model: Any, start: int | None = None, max_steps: int = 1000
) -> list[int]:
    """States visited by the greedy policy of ``q`` from ``start`` under the model's most likely
    outcomes, until termination (or ``max_steps``, or a repeated state)."""
    state = int(np.argmax(model.start)) if start is None else start
    path, seen = [state], {state}
    for _ in range(max_steps):
        row = q[state]
        action = int(np.flatnonzero(row == row.max())[0])
        k = int(np.argmax(model.probs[state, action]))
        nxt = int(model.next_states[state, action, k])
        path.append(nxt)
        if model.terminals[state, action, k] or nxt in seen:
            break
        seen.add(nxt)
        state = nxt
    return path


def q_error(q: np.ndarray, q_star: np.ndarray, where: np.ndarray | None = None) -> float:
    """max |Q - Q*| over the finite entries of Q* (and ``where``, if given); 0 if none."""
    ok = np.isfinite(q_star)
    if where is not None:
        ok &= where
    if not ok.any():
        return 0.0
    return float(np.max(np.abs(q[ok] - q_star[ok])))


def optimal_actions(q_star: np.ndarray, state: int, tol: float = 1e-9) -> list[int]:
    """The actions within ``tol`` of the best in ``state``."""
    row = q_star[state]
    return [int(a) for a in np.flatnonzero(row >= row.max() - tol)]


def shortest_steps(model: Any, start: int, goal: np.ndarray) -> int | None:
    """The fewest steps from ``start`` to a goal state (``goal``: bool per state) on any
    outcome the model allows (breadth first); None if no goal can be reached."""
    nexts = model.next_states
    possible = model.probs > 0
    mask = np.asarray(model.action_mask, dtype=bool)
    seen = {start}
    frontier = [start]
    depth = 0
    while frontier:
        depth += 1
        following = []
        for s in frontier:
            for a in np.flatnonzero(mask[s]) if mask[s].any() else range(nexts.shape[1]):
                for k in np.flatnonzero(possible[s, a]):
                    s2 = int(nexts[s, a, k])
                    if goal[s2] and model.terminals[s, a, k]:
                        return depth
                    if s2 not in seen and not model.terminals[s, a, k]:
                        seen.add(s2)
                        following.append(s2)
        frontier = following
    return None


def greedy_within(q: np.ndarray, model: Any, start: int, goal: np.ndarray, limit: int) -> bool:
    """Whether the greedy policy of ``q`` (the first of tied actions) walks from ``start``
    to a goal in at most ``limit`` steps, each move its most likely outcome."""
    state = start
    for _ in range(limit):
        row = q[state]
        action = int(np.argmax(row))
        k = int(np.argmax(model.probs[state, action]))
        nxt = int(model.next_states[state, action, k])
        if model.terminals[state, action, k]:
            return bool(goal[nxt])
        state = nxt
    return False


def reachable_states(model: Any, start: int) -> int:
    """How many states can be reached from ``start`` (itself included; a maze's walls are
    states of the env that no move enters)."""
    nexts = model.next_states
    possible = model.probs > 0
    seen = {start}
    frontier = [start]
    while frontier:
        following = []
        for s in frontier:
            for a in range(nexts.shape[1]):
                for k in np.flatnonzero(possible[s, a]):
                    s2 = int(nexts[s, a, k])
                    if s2 not in seen:
                        seen.add(s2)
                        if not model.terminals[s, a, k]:
                            following.append(s2)
        frontier = following
    return len(seen)
