"""Q-learning (off-policy TD control).

Q(S,A) <- Q(S,A) + alpha [R + gamma max_a Q(S',a) - Q(S,A)]

The step is :func:`agents.steps.q_learning`, run here and compiled into the batch engine.
"""

from __future__ import annotations

from agents import steps
from agents.base import TDAgent


class QLearningAgent(TDAgent):
    """Learns Q* whatever the behaviour policy, by bootstrapping on the max."""

    name = "q-learning"
    label = "Q-learning"
    rule = staticmethod(steps.q_learning)

    def update(
        self, state: int, action: int, reward: float, next_state: int, done: bool
    ) -> float:
        """The chapter's one-transition update; ``done`` means no bootstrap. Returns the TD error."""
        self._next_valid = self._all_actions
        steps.q_learning_update(self, int(state), int(action), float(reward), int(next_state),
                                bool(done))
        return self._last_error
