"""Double Q-learning (van Hasselt 2010; Sutton & Barto section 6.7).

With probability 1/2:  Q1(S,A) <- Q1(S,A) + alpha [R + gamma Q2(S', argmax_a Q1(S',a)) - Q1(S,A)]
otherwise the same with Q1 and Q2 swapped. The agent acts on Q1 + Q2.
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np

from agents import rules
from agents.base import TDAgent


class DoubleQLearningAgent(TDAgent):
    """Two tables, each evaluating the other's greedy choice: no maximization bias."""

    name = "double-q"
    label = "Double Q"

    def _init_tables(self, init_value: float) -> None:
        self.Q1 = np.full((self.n_states, self.n_actions), float(init_value))
        self.Q2 = np.full((self.n_states, self.n_actions), float(init_value))

    def _table_arrays(self) -> dict[str, np.ndarray]:
        return {"Q1": self.Q1, "Q2": self.Q2}

    @property
    def Q(self) -> np.ndarray:  # type: ignore[override]
        """The mean of the two tables (a fresh array)."""
        return (self.Q1 + self.Q2) / 2.0

    def _values(self, state: int) -> list[float]:
        return (self.Q1[state] + self.Q2[state]).tolist()

    def _double_update(
        self, state: int, action: int, reward: float, next_state: int, terminated: bool,
        valid: Sequence[int],
    ) -> float:
        if rules.double_q_pick(self._stream):
            update, evaluate, table_id = self.Q1, self.Q2, 1
        else:
            update, evaluate, table_id = self.Q2, self.Q1, 2
        if terminated:
            return self._apply(update, state, action, reward, kind="terminal", table_id=table_id)
        best, value = rules.double_q_bootstrap(
            update[next_state].tolist(), evaluate[next_state].tolist(), valid, len(valid),
            self._stream)
        return self._apply(update, state, action, reward, kind="double", discount=self.gamma,
                           bootstrap=value, next_state=next_state, next_action=best,
                           table_id=table_id)

    def _step(
        self, reward: float, next_state: int, terminated: bool, truncated: bool,
        valid: Sequence[int],
    ) -> int | None:
        self._double_update(self._state, self._action, reward, next_state, terminated, valid)
        return self._continue(next_state, None, terminated or truncated, valid)

    def update(
        self, state: int, action: int, reward: float, next_state: int, done: bool
    ) -> float:
        """One-transition update (Q-learning's signature); returns the TD error."""
        return self._double_update(state, action, reward, next_state, done, self._all_actions)
