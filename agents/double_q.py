"""Double Q-learning (van Hasselt 2010; Sutton & Barto section 6.7).

With probability 1/2:  Q1(S,A) <- Q1(S,A) + alpha [R + gamma Q2(S', argmax_a Q1(S',a)) - Q1(S,A)]
otherwise the same with Q1 and Q2 swapped. The agent acts on Q1 + Q2.

The step is :func:`agents.steps.double_q`, run here and compiled into the batch engine.
"""

from __future__ import annotations

import numpy as np

from agents import steps
from agents.base import TDAgent


class DoubleQLearningAgent(TDAgent):
    """Two tables, each evaluating the other's greedy choice: no maximization bias."""

    name = "double-q"
    label = "Double Q"
    rule = staticmethod(steps.double_q)

    def _init_tables(self, init_value: float) -> None:
        self.Q1 = np.full((self.n_states, self.n_actions), float(init_value))
        self.Q2 = np.full((self.n_states, self.n_actions), float(init_value))
        self._tables = (self.Q1, self.Q1, self.Q2)

    def _table_arrays(self) -> dict[str, np.ndarray]:
        return {"Q1": self.Q1, "Q2": self.Q2}

    @property
    def Q(self) -> np.ndarray:  # type: ignore[override]
        """The mean of the two tables (a fresh array)."""
        return (self.Q1 + self.Q2) / 2.0

    def _values(self, state: int) -> list[float]:
        return (self.Q1[state] + self.Q2[state]).tolist()

    def update(
        self, state: int, action: int, reward: float, next_state: int, done: bool
    ) -> float:
        """One-transition update (Q-learning's signature); returns the TD error."""
        self._next_valid = self._all_actions
        steps.double_q_update(self, int(state), int(action), float(reward), int(next_state),
                              bool(done))
        return self._last_error
