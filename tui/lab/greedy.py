"""The greedy check (``g``): one episode of the greedy policy (epsilon 0) from the start,
learning nothing, to see where the policy leads and whether it gets there.

Ties go to the first of the tied actions (as ``np.argmax`` breaks them), so the policy
checked is one deterministic policy. On a deterministic world a state met twice means the
policy loops for ever, and that is said at once ("loops after 24 steps at (2,5)"); on a
stochastic one the outcomes are drawn from a generator seeded by the lab's seed, the lane
and how many checks came before, and the episode ends at the goal, at a terminal state or
at the step cap. Nothing here imports textual.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

import envs
from agents.training import GREEDY_LIMIT
from tui.lab.measures import state_name
from tui.lab.simulation import Lane


@dataclass(frozen=True)
class GreedyRun:
    """Where one greedy episode went."""

    path: tuple[int, ...]
    """the states visited, the start first"""
    steps: int
    reward: float
    outcome: str
    """goal, terminal (ended, not at a goal), loop (a state met again, deterministic
    world), cap (still going at the step cap)"""
    where: str = ""
    """the loop's state, by its name or (row,col)"""

    def describe(self) -> str:
        """One line for the status bar."""
        if self.outcome == "goal":
            return f"greedy: {self.steps} steps to the goal, return {self.reward:g}"
        if self.outcome == "terminal":
            return f"greedy: ends after {self.steps} steps, not at a goal (return {self.reward:g})"
        if self.outcome == "loop":
            return f"greedy: loops after {self.steps} steps at {self.where}"
        return f"greedy: no end in {self.steps:,} steps"


def greedy_run(lane: Lane, seed: int, limit: int | None = None) -> GreedyRun:
    """One greedy episode of ``lane``'s agent on its env's model, from its most likely
    start state (outcomes drawn with ``seed`` where the world is stochastic)."""
    model = lane.model()
    if model is None:
        raise ValueError(f"{lane.layout.title} has no transition table to play the greedy "
                         f"policy on")
    if limit is None:
        limit = model.time_limit or GREEDY_LIMIT
    rng = np.random.default_rng(seed)
    q = lane.agent.Q
    mask = model.action_mask
    goal = envs.goal_states(lane.env)  # type: ignore[arg-type]
    deterministic = bool((model.n_outcomes <= 1).all())
    s = int(rng.choice(model.n_states, p=model.start)) if not deterministic \
        else int(np.argmax(model.start))
    path, seen = [s], {s}
    reward = 0.0
    for t in range(1, limit + 1):
        values = np.where(mask[s], q[s], -np.inf) if mask[s].any() else q[s]
        a = int(np.argmax(values))
        n = int(model.n_outcomes[s, a])
        if n <= 1:
            k = 0
        else:
            probs = model.probs[s, a, :n]
            k = int(rng.choice(n, p=probs / probs.sum()))
        reward += float(model.rewards[s, a, k])
        terminal = bool(model.terminals[s, a, k])
        s = int(model.next_states[s, a, k])
        path.append(s)
        if terminal:
            reached = goal is not None and bool(goal[s])
            return GreedyRun(tuple(path), t, reward, "goal" if reached else "terminal")
        if deterministic and s in seen:
            return GreedyRun(tuple(path), t, reward, "loop", state_name(lane.layout, s))
        seen.add(s)
    return GreedyRun(tuple(path), limit, reward, "cap")
