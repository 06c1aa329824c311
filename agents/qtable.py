"""The chapter's Q-table: a (states x actions) array of values with visit counts."""

from __future__ import annotations

import numpy as np

from agents import rules
from agents.rng import RandomStream, SeedLike
from agents.validation import check_int, check_number


class QTable:
    """Q(s, a) for every pair, plus how often each entry was set.

    ``get_best_action`` breaks ties uniformly at random (from the table's own seeded
    generator) rather than always taking the first of equal values.
    """

    def __init__(
        self, n_states: int, n_actions: int, init_value: float = 0.0, *, seed: SeedLike = None
    ) -> None:
        self.n_states = check_int("n_states", n_states, 1)
        self.n_actions = check_int("n_actions", n_actions, 1)
        self.table = np.full((n_states, n_actions), check_number("init_value", init_value))
        self.visit_counts = np.zeros((n_states, n_actions), dtype=np.int64)
        self._stream = RandomStream(seed)

    def get_value(self, state: int, action: int) -> float:
        """Q(s, a)."""
        return float(self.table[state, action])

    def set_value(self, state: int, action: int, value: float) -> None:
        """Set Q(s, a) and count the visit."""
        self.table[state, action] = value
        self.visit_counts[state, action] += 1

    def get_best_action(self, state: int) -> int:
        """argmax_a Q(s, a), ties broken at random."""
        return rules.greedy(self.table[state].tolist(), range(self.n_actions), self.n_actions,
                            self._stream)

    def get_max_value(self, state: int) -> float:
        """max_a Q(s, a)."""
        return float(np.max(self.table[state]))

    def get_action_values(self, state: int) -> np.ndarray:
        """Q(s, ·) as a copy."""
        return self.table[state].copy()
