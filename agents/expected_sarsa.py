"""Expected SARSA.

Q(S,A) <- Q(S,A) + alpha [R + gamma sum_a pi(a|S') Q(S',a) - Q(S,A)], where pi is the
agent's own behaviour policy (epsilon-greedy, Boltzmann or UCB).
"""

from __future__ import annotations

from collections.abc import Sequence

from agents import rules
from agents.base import TDAgent
from agents.exploration import EpsilonGreedy


class ExpectedSARSAAgent(TDAgent):
    """SARSA with the sampled next value replaced by its expectation under the policy."""

    name = "expected-sarsa"
    label = "Expected SARSA"

    def expected_value(self, state: int, valid: Sequence[int] | None = None) -> float:
        """sum_a pi(a|state) Q(state, a) under the current behaviour policy."""
        strategy = self.exploration
        valid = valid or self._all_actions
        values = self.Q[state].tolist()
        if isinstance(strategy, EpsilonGreedy):  # one pass, no probabilities filled in
            return rules.epsilon_greedy_expectation(values, valid, len(valid), strategy.epsilon)
        counts = self.action_counts[state].tolist() if strategy.uses_counts else None
        probs = strategy.policy(values, valid, counts, self.total_steps + 1)
        return rules.expectation(values, probs, valid, len(valid))

    def _step(
        self, reward: float, next_state: int, terminated: bool, truncated: bool,
        valid: Sequence[int],
    ) -> int | None:
        s, a = self._state, self._action
        if terminated:
            self._apply(self.Q, s, a, reward, kind="terminal")
        else:
            value = self.expected_value(next_state, valid)
            self._apply(self.Q, s, a, reward, kind="expected", discount=self.gamma,
                        bootstrap=value, next_state=next_state)
        return self._continue(next_state, None, terminated or truncated, valid)

    def update(
        self, state: int, action: int, reward: float, next_state: int, done: bool
    ) -> float:
        """One-transition update (Q-learning's signature); returns the TD error."""
        if done:
            return self._apply(self.Q, state, action, reward, kind="terminal")
        value = self.expected_value(next_state)
        return self._apply(self.Q, state, action, reward, kind="expected", discount=self.gamma,
                           bootstrap=value, next_state=next_state)
