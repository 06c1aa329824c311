"""The maximization-bias MDP of Sutton & Barto Example 6.7.

Two non-terminal states, A (the start) and B. In A, action 0 (left) moves to B and action 1
(right) ends the episode, both with reward 0. In B, each of ``n_actions_b`` actions ends the
episode with a reward drawn from N(-0.1, 1). Going left is a mistake on average, but the
max over B's noisy estimates makes it look attractive to Q-learning.
"""

from __future__ import annotations

from typing import Any

import gymnasium as gym
import numpy as np
from gymnasium import spaces

from envs.layout import Layout

A, B, TERMINAL = 0, 1, 2
LEFT, RIGHT = 0, 1
MEAN_B, STD_B = -0.1, 1.0

Transition = tuple[float, int, float, bool]


MAX_ACTIONS_B = 10_000
"""B's actions at most: the tables hold three states times this many actions per run, and
the book uses 10 (100,000,000 asked for 5.8 GB, then failed)"""


class MaximizationBiasEnv(gym.Env[int, int]):
    """A -> B -> end, or A -> end; B's rewards are N(-0.1, 1)."""

    metadata = {"render_modes": ["ansi"], "render_fps": 4}

    def __init__(self, render_mode: str | None = None, n_actions_b: int = 10) -> None:
        if render_mode is not None and render_mode not in self.metadata["render_modes"]:
            raise ValueError(f"render_mode must be one of {self.metadata['render_modes']}")
        if isinstance(n_actions_b, bool) or not isinstance(n_actions_b, int) or \
                not 1 <= n_actions_b <= MAX_ACTIONS_B:
            raise ValueError(f"n_actions_b must be an integer in [1, {MAX_ACTIONS_B:,}], "
                             f"got {n_actions_b!r}")
        self.render_mode = render_mode
        self.n_actions_b = n_actions_b
        self.nS = 3
        self.nA = max(2, n_actions_b)
        self.observation_space = spaces.Discrete(self.nS)  # type: ignore[assignment]
        self.action_space = spaces.Discrete(self.nA)  # type: ignore[assignment]
        self.initial_state_distrib = np.array([1.0, 0.0, 0.0])
        # P holds B's mean reward: the rewards themselves are random (see transition_model).
        self.P: dict[int, dict[int, list[Transition]]] = {s: {} for s in range(self.nS)}
        for a in range(self.nA):
            if a == LEFT:
                self.P[A][a] = [(1.0, B, 0.0, False)]
            elif a == RIGHT:
                self.P[A][a] = [(1.0, TERMINAL, 0.0, True)]
            else:  # not a valid action in A (masked): a no-op
                self.P[A][a] = [(1.0, A, 0.0, False)]
            if a < n_actions_b:
                self.P[B][a] = [(1.0, TERMINAL, MEAN_B, True)]
            else:
                self.P[B][a] = [(1.0, B, 0.0, False)]
            self.P[TERMINAL][a] = [(1.0, TERMINAL, 0.0, True)]
        self.s = A

    def action_mask(self, state: int) -> np.ndarray:
        """Which actions are valid in ``state`` (gymnasium's Taxi convention)."""
        mask = np.zeros(self.nA, dtype=np.int8)
        if state == A:
            mask[[LEFT, RIGHT]] = 1
        elif state == B:
            mask[: self.n_actions_b] = 1
        else:
            mask[:] = 1
        return mask

    def layout(self) -> Layout:
        """No grid: the states A, B and the end, and each one's actions."""
        n_actions = self.nA
        glyphs = tuple(str(a) for a in range(n_actions))
        names = ("left (A) / b1", "right (A) / b2") + tuple(f"b{a + 1}" for a in range(2, n_actions))
        in_b = tuple(f"b{a + 1}" for a in range(self.n_actions_b))
        return Layout("Maximization bias", self.nS, n_actions, None,
                      None, (), glyphs, names[:n_actions], (None,) * n_actions,
                      state_names=("A", "B", "end"), state_actions=(("left", "right"), in_b, ()))

    def step(self, action: int) -> tuple[int, float, bool, bool, dict[str, Any]]:
        action = int(action)
        _, nxt, reward, terminated = self.P[self.s][action][0]
        if self.s == B and action < self.n_actions_b:
            reward = float(self.np_random.normal(MEAN_B, STD_B))
        self.s = nxt
        return nxt, reward, terminated, False, {"action_mask": self.action_mask(nxt)}

    def reset(
        self, *, seed: int | None = None, options: dict[str, Any] | None = None
    ) -> tuple[int, dict[str, Any]]:
        super().reset(seed=seed)
        self.s = A
        return self.s, {"action_mask": self.action_mask(A)}

    def render(self) -> str | None:
        if self.render_mode != "ansi":
            return None
        names = ["A", "B", "end"]
        return "  ".join(f"[{n}]" if i == self.s else f" {n} " for i, n in enumerate(names)) + "\n"
