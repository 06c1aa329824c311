"""Windy Gridworld (Sutton & Barto Example 6.5; Exercises 6.9 and 6.10).

A 7 x 10 grid, start (3, 0), goal (3, 7), (row, column) counted from the top. Each column
blows the agent upward by ``WIND[column]`` cells, taken from the column it is in before it
moves. Every step costs -1, the one into the goal included; moves are clipped at the edges.
"""

from __future__ import annotations

from typing import Any

import gymnasium as gym
import numpy as np
from gymnasium import spaces

from envs.layout import GOAL as GOAL_CELL
from envs.layout import OPEN as OPEN_CELL
from envs.layout import START as START_CELL
from envs.layout import Layout, moves_glyphs
from envs.outcomes import sample_outcome

ROWS, COLS = 7, 10
START = (3, 0)
GOAL = (3, 7)
WIND = (0, 0, 0, 1, 1, 1, 2, 2, 1, 0)

#: (d_row, d_col) per action: up, right, down, left (CliffWalking's order) ...
MOVES = ((-1, 0), (0, 1), (1, 0), (0, -1))
#: ... then up-right, down-right, down-left, up-left with king's moves
KING_MOVES = ((-1, 1), (1, 1), (1, -1), (-1, -1))
STAY = (0, 0)

Transition = tuple[float, int, float, bool]


def action_moves(king_moves: bool, stop_action: bool) -> tuple[tuple[int, int], ...]:
    """The (d_row, d_col) of each action, in action order."""
    moves = MOVES + (KING_MOVES if king_moves else ())
    return moves + ((STAY,) if stop_action else ())


class WindyGridworldEnv(gym.Env[int, int]):
    """The book's Windy Gridworld, with king's moves, a stay action and stochastic wind."""

    metadata = {"render_modes": ["ansi"], "render_fps": 4}

    def __init__(
        self,
        render_mode: str | None = None,
        king_moves: bool = False,
        stop_action: bool = False,
        stochastic_wind: bool = False,
    ) -> None:
        if render_mode is not None and render_mode not in self.metadata["render_modes"]:
            raise ValueError(f"render_mode must be one of {self.metadata['render_modes']}")
        self.render_mode = render_mode
        self.king_moves = bool(king_moves)
        self.stop_action = bool(stop_action)
        self.stochastic_wind = bool(stochastic_wind)
        self.shape = (ROWS, COLS)
        self.wind = WIND
        self.moves = action_moves(self.king_moves, self.stop_action)
        self.nS = ROWS * COLS
        self.nA = len(self.moves)
        self.start_state = START[0] * COLS + START[1]
        self.goal_state = GOAL[0] * COLS + GOAL[1]
        self.observation_space = spaces.Discrete(self.nS)  # type: ignore[assignment]
        self.action_space = spaces.Discrete(self.nA)  # type: ignore[assignment]
        self.initial_state_distrib = np.zeros(self.nS)
        self.initial_state_distrib[self.start_state] = 1.0
        self.P: dict[int, dict[int, list[Transition]]] = {
            s: {a: self._outcomes(s, a) for a in range(self.nA)} for s in range(self.nS)
        }
        self.s = self.start_state
        self.lastaction: int | None = None

    def _outcomes(self, state: int, action: int) -> list[Transition]:
        if state == self.goal_state:
            return [(1.0, state, 0.0, True)]
        row, col = divmod(state, COLS)
        d_row, d_col = self.moves[action]
        strength = self.wind[col]
        if self.stochastic_wind and strength > 0:
            winds = [(strength - 1, 1 / 3), (strength, 1 / 3), (strength + 1, 1 / 3)]
        else:
            winds = [(strength, 1.0)]
        merged: dict[int, float] = {}
        for wind, prob in winds:
            r = min(max(row + d_row - wind, 0), ROWS - 1)
            c = min(max(col + d_col, 0), COLS - 1)
            nxt = r * COLS + c
            merged[nxt] = merged.get(nxt, 0.0) + prob
        return [(p, nxt, -1.0, nxt == self.goal_state) for nxt, p in merged.items()]

    def layout(self) -> Layout:
        """Its geometry: the grid, the start and goal, the wind."""
        rows, cols = self.shape
        cells = [OPEN_CELL] * (rows * cols)
        cells[self.start_state] = START_CELL
        cells[self.goal_state] = GOAL_CELL
        glyphs, names = moves_glyphs(self.moves)
        title = "Windy Gridworld" + (" (king's moves)" if self.king_moves else "")
        return Layout(title, self.nS, self.nA, rows,
                      cols, tuple(cells), glyphs, names, self.moves, wind=self.wind,
                      stochastic_wind=self.stochastic_wind, slippery=self.stochastic_wind)

    def step(self, action: int) -> tuple[int, float, bool, bool, dict[str, Any]]:
        outcomes = self.P[self.s][int(action)]
        prob, nxt, reward, terminated = outcomes[sample_outcome(outcomes, self.np_random)]
        self.s = nxt
        self.lastaction = int(action)
        return nxt, reward, terminated, False, {"prob": prob}

    def reset(
        self, *, seed: int | None = None, options: dict[str, Any] | None = None
    ) -> tuple[int, dict[str, Any]]:
        super().reset(seed=seed)
        self.s = self.start_state
        self.lastaction = None
        return self.s, {"prob": 1.0}

    def render(self) -> str | None:
        if self.render_mode != "ansi":
            return None
        lines = [" ".join(str(w) if w else "." for w in self.wind)]
        for row in range(ROWS):
            cells = []
            for col in range(COLS):
                s = row * COLS + col
                cells.append(
                    "x" if s == self.s else "G" if s == self.goal_state
                    else "S" if s == self.start_state else "o"
                )
            lines.append(" ".join(cells))
        return "\n".join(lines) + "\n"
