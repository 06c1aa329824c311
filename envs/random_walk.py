"""The random walk of Sutton & Barto Example 6.2 (and the 19-state walk of chapters 7 and
12): a row of states between two terminal ends.

``n_states`` non-terminal states in a row (A-E for 5), the start in the middle. Two
actions, left and right, each moving one state; stepping off either end terminates the
episode with ``left_reward`` or ``right_reward`` (0 and +1 in Example 6.2, -1 and +1 for
the 19-state walk), every other step pays 0. The walk of the book is this env under the
policy that takes each action with probability 1/2: :meth:`RandomWalkEnv.true_values`
gives that policy's values, from the exact model.

States: 0 is the left end, 1 .. n the row, n + 1 the right end (both terminal).
"""

from __future__ import annotations

from typing import Any

import gymnasium as gym
import numpy as np
from gymnasium import spaces

from envs.layout import GOAL, HOLE, OPEN, START, Layout

LEFT, RIGHT = 0, 1
MAX_STATES = 1000
"""the longest row this env makes"""

Transition = tuple[float, int, float, bool]


def letters(n_states: int) -> tuple[str, ...]:
    """The states' names: A, B, C ... for up to 26 of them, else 1, 2, 3 ..."""
    if n_states <= 26:
        return tuple(chr(ord("A") + i) for i in range(n_states))
    return tuple(str(i + 1) for i in range(n_states))


class RandomWalkEnv(gym.Env[int, int]):
    """A row of states; left or right one at a time; the ends are terminal."""

    metadata = {"render_modes": ["ansi"], "render_fps": 4}

    def __init__(self, render_mode: str | None = None, n_states: int = 5,
                 left_reward: float = 0.0, right_reward: float = 1.0) -> None:
        if render_mode is not None and render_mode not in self.metadata["render_modes"]:
            raise ValueError(f"render_mode must be one of {self.metadata['render_modes']}")
        if isinstance(n_states, bool) or not isinstance(n_states, int) or \
                not 1 <= n_states <= MAX_STATES:
            raise ValueError(f"n_states must be an integer in [1, {MAX_STATES:,}], "
                             f"got {n_states!r}")
        rewards = []
        for name, value in (("left_reward", left_reward), ("right_reward", right_reward)):
            if isinstance(value, bool) or not isinstance(value, (int, float)) or \
                    not np.isfinite(value):
                raise ValueError(f"{name} must be a number, got {value!r}")
            rewards.append(float(value))
        self.render_mode = render_mode
        self.n_walk = n_states
        self.left_reward, self.right_reward = rewards
        self.nS = n_states + 2
        self.nA = 2
        self.observation_space = spaces.Discrete(self.nS)  # type: ignore[assignment]
        self.action_space = spaces.Discrete(self.nA)  # type: ignore[assignment]
        self.start_state = (n_states + 1) // 2  # the middle (C of A-E)
        self.initial_state_distrib = np.zeros(self.nS)
        self.initial_state_distrib[self.start_state] = 1.0
        self.P: dict[int, dict[int, list[Transition]]] = {}
        end = self.nS - 1
        for s in range(self.nS):
            self.P[s] = {}
            for a, step in ((LEFT, -1), (RIGHT, 1)):
                if s in (0, end):  # a terminal state: nothing moves
                    self.P[s][a] = [(1.0, s, 0.0, True)]
                    continue
                nxt = s + step
                reward = self.left_reward if nxt == 0 else self.right_reward if nxt == end \
                    else 0.0
                self.P[s][a] = [(1.0, nxt, reward, nxt in (0, end))]
        self.s = self.start_state

    @property
    def terminal_states(self) -> tuple[int, int]:
        return 0, self.nS - 1

    def true_values(self, gamma: float = 1.0, right: float = 0.5) -> np.ndarray:
        """v_pi of the policy that goes right with probability ``right`` (the walk: 1/2),
        from the exact model: (I - gamma P_pi) v = r_pi over the row, 0 at both ends."""
        n = self.n_walk
        p = np.zeros((n, n))
        r = np.zeros(n)
        for i in range(n):
            s = i + 1
            for a, share in ((LEFT, 1.0 - right), (RIGHT, right)):
                _, nxt, reward, done = self.P[s][a][0]
                r[i] += share * reward
                if not done:
                    p[i, nxt - 1] += share
        values = np.zeros(self.nS)
        values[1:-1] = np.linalg.solve(np.eye(n) - gamma * p, r)
        return values

    def layout(self) -> Layout:
        """One row of cells: the left end, the walk (its start in the middle), the right
        end (the goal where it pays more than the left end)."""
        cells = [OPEN] * self.nS
        cells[self.start_state] = START
        goal_right = self.right_reward >= self.left_reward
        cells[0], cells[-1] = (HOLE, GOAL) if goal_right else (GOAL, HOLE)
        names = ("left end",) + letters(self.n_walk) + ("right end",)
        title = f"Random walk ({self.n_walk} states)"
        return Layout(title, self.nS, self.nA, 1, self.nS, tuple(cells), ("←", "→"),
                      ("left", "right"), ((0, -1), (0, 1)), state_names=names)

    def step(self, action: int) -> tuple[int, float, bool, bool, dict[str, Any]]:
        _, nxt, reward, terminated = self.P[self.s][int(action)][0]
        self.s = nxt
        return nxt, reward, terminated, False, {"prob": 1.0}

    def reset(
        self, *, seed: int | None = None, options: dict[str, Any] | None = None
    ) -> tuple[int, dict[str, Any]]:
        super().reset(seed=seed)
        self.s = self.start_state
        return self.s, {"prob": 1.0}

    def render(self) -> str | None:
        if self.render_mode != "ansi":
            return None
        names = ("|",) + letters(self.n_walk) + ("|",)
        return " ".join(f"[{n}]" if i == self.s else f" {n} " for i, n in enumerate(names)) + "\n"
