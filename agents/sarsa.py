"""SARSA (on-policy TD control).

Q(S,A) <- Q(S,A) + alpha [R + gamma Q(S',A') - Q(S,A)], with A' chosen by the same policy
before the update is made.

The step is :func:`agents.steps.sarsa`, run here and compiled into the batch engine.
"""

from __future__ import annotations

from agents import steps
from agents.base import TDAgent


class SARSAAgent(TDAgent):
    """Learns the value of the epsilon-greedy policy it follows."""

    name = "sarsa"
    label = "SARSA"
    rule = staticmethod(steps.sarsa)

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
        over = bool(done) or next_action is None
        steps.sarsa_update(self, int(state), int(action), float(reward), int(next_state),
                           -1 if next_action is None else int(next_action), over)
        return self._last_error
