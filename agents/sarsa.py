"""SARSA (on-policy TD control).

Q(S,A) <- Q(S,A) + alpha [R + gamma Q(S',A') - Q(S,A)], with A' chosen by the same policy
before the update is made.
"""

from __future__ import annotations

from collections.abc import Sequence

from agents.base import TDAgent


class SARSAAgent(TDAgent):
    """Learns the value of the epsilon-greedy policy it follows."""

    name = "sarsa"
    label = "SARSA"

    def _step(
        self, reward: float, next_state: int, terminated: bool, truncated: bool,
        valid: Sequence[int],
    ) -> int | None:
        s, a = self._state, self._action
        if terminated:
            self._apply(self.Q, s, a, reward, kind="terminal")
            return self._continue(next_state, None, True, valid)
        next_action = self._select(next_state, valid)
        value = self.Q.item(next_state, next_action)
        self._apply(self.Q, s, a, reward, kind="sample", discount=self.gamma, bootstrap=value,
                    next_state=next_state, next_action=next_action)
        return self._continue(next_state, next_action, truncated, valid)

    def update(
        self,
        state: int,
        action: int,
        reward: float,
        next_state: int,
        next_action: int | None,
        done: bool,
    ) -> float:
        """The chapter's update from (S, A, R, S', A'); returns the TD error."""
        if done or next_action is None:
            return self._apply(self.Q, state, action, reward, kind="terminal")
        value = self.Q.item(next_state, next_action)
        return self._apply(self.Q, state, action, reward, kind="sample", discount=self.gamma,
                           bootstrap=value, next_state=next_state, next_action=next_action)
