"""Q-learning (off-policy TD control).

Q(S,A) <- Q(S,A) + alpha [R + gamma max_a Q(S',a) - Q(S,A)]
"""

from __future__ import annotations

from collections.abc import Sequence

from agents.base import TDAgent


class QLearningAgent(TDAgent):
    """Learns Q* whatever the behaviour policy, by bootstrapping on the max."""

    name = "q-learning"
    label = "Q-learning"

    def _step(
        self, reward: float, next_state: int, terminated: bool, truncated: bool,
        valid: Sequence[int],
    ) -> int | None:
        s, a = self._state, self._action
        if terminated:
            self._apply(self.Q, s, a, reward, kind="terminal")
        else:
            best = self._max_value(self.Q, next_state, valid)
            self._apply(self.Q, s, a, reward, kind="max", discount=self.gamma, bootstrap=best,
                        next_state=next_state)
        return self._continue(next_state, None, terminated or truncated, valid)

    def update(
        self, state: int, action: int, reward: float, next_state: int, done: bool
    ) -> float:
        """The chapter's one-transition update; ``done`` means no bootstrap. Returns the TD error."""
        if done:
            return self._apply(self.Q, state, action, reward, kind="terminal")
        best = self._max_value(self.Q, next_state, self._all_actions)
        return self._apply(self.Q, state, action, reward, kind="max", discount=self.gamma,
                           bootstrap=best, next_state=next_state)
