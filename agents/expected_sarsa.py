"""Expected SARSA.

Q(S,A) <- Q(S,A) + alpha [R + gamma sum_a pi(a|S') Q(S',a) - Q(S,A)], where pi is the
agent's own behaviour policy (epsilon-greedy, Boltzmann or UCB).

The step is :func:`agents.steps.expected_sarsa`, run here and compiled into the batch engine.
"""

from __future__ import annotations

from collections.abc import Sequence

from agents import steps
from agents.base import TDAgent


class ExpectedSARSAAgent(TDAgent):
    """SARSA with the sampled next value replaced by its expectation under the policy."""

    name = "expected-sarsa"
    label = "Expected SARSA"
    rule = staticmethod(steps.expected_sarsa)

    def expected_value(self, state: int, valid: Sequence[int] | None = None) -> float:
        """sum_a pi(a|state) Q(state, a) under the current behaviour policy."""
        return self._expected(int(state), valid or self._all_actions)

    def update(
        self, state: int, action: int, reward: float, next_state: int, done: bool
    ) -> float:
        """One-transition update (Q-learning's signature); returns the TD error."""
        self._next_valid = self._all_actions
        steps.expected_sarsa_update(self, int(state), int(action), float(reward),
                                    int(next_state), bool(done))
        return self._last_error
