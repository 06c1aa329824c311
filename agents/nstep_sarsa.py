"""n-step SARSA (Sutton & Barto section 7.2).

G = R_{t+1} + gamma R_{t+2} + ... + gamma^{n-1} R_{t+n} + gamma^n Q(S_{t+n}, A_{t+n})
Q(S_t,A_t) <- Q(S_t,A_t) + alpha [G - Q(S_t,A_t)]

Updates lag n steps behind; the pending ones are flushed when the episode ends (without a
bootstrap on termination, with one on truncation). The step is
:func:`agents.steps.n_step_sarsa`, run here and compiled into the batch engine.
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np

from agents import steps
from agents.base import Alpha, TDAgent
from agents.exploration import ExplorationStrategy
from agents.rng import SeedLike
from agents.schedules import Schedule
from agents.validation import check_int


class NStepSARSAAgent(TDAgent):
    """SARSA with n-step returns; n=1 is plain SARSA."""

    name = "n-step-sarsa"
    label = "n-step SARSA"
    rule = staticmethod(steps.n_step_sarsa)

    def __init__(
        self,
        n_states: int,
        n_actions: int,
        alpha: Alpha = 0.1,
        gamma: float = 0.99,
        epsilon: float = 0.1,
        epsilon_decay: float = 1.0,
        epsilon_min: float = 0.01,
        *,
        n: int = 3,
        exploration: ExplorationStrategy | None = None,
        schedule: Schedule | None = None,
        init_value: float = 0.0,
        seed: SeedLike = None,
        **params: object,
    ) -> None:
        self.n = check_int("n", n, 1)
        # the pending (S, A, R) of the last n steps: a ring of n slots from _head
        self._ring_s = [0] * self.n
        self._ring_a = [0] * self.n
        self._ring_r = [0.0] * self.n
        self._ring_pos = [0, 0]  # where the oldest sits, how many are pending
        super().__init__(
            n_states, n_actions, alpha, gamma, epsilon, epsilon_decay, epsilon_min,
            exploration=exploration, schedule=schedule, init_value=init_value, seed=seed,
            **params,
        )

    def reset(self) -> None:
        super().reset()
        self._ring_pos = [0, 0]

    def _begin(self, state: int, valid: Sequence[int]) -> int:
        self._ring_pos = [0, 0]
        return super()._begin(state, valid)

    def progress(self) -> dict[str, object]:
        out = super().progress()
        out["ring"] = {"s": list(self._ring_s), "a": list(self._ring_a), "r": list(self._ring_r),
                       "head": self._ring_pos[0], "count": self._ring_pos[1]}
        return out

    def restore(self, tables: dict[str, np.ndarray], progress: dict[str, object]) -> None:
        super().restore(tables, progress)
        ring = progress.get("ring")
        try:
            assert isinstance(ring, dict)
            s, a, r = [int(x) for x in ring["s"]], [int(x) for x in ring["a"]], \
                [float(x) for x in ring["r"]]
            head, count = int(ring["head"]), int(ring["count"])
        except (AssertionError, KeyError, TypeError, ValueError) as exc:
            raise ValueError(f"bad n-step progress: {exc!r}") from None
        if not (len(s) == len(a) == len(r) == self.n and 0 <= head < self.n
                and 0 <= count <= self.n):
            raise ValueError(f"bad n-step progress: a ring of {self.n} slots expected")
        self._ring_s, self._ring_a, self._ring_r = s, a, r
        self._ring_pos = [head, count]

    def update(
        self,
        state: int,
        action: int,
        reward: float,
        next_state: int,
        next_action: int | None,
        done: bool,
    ) -> None:
        """SARSA's call form, fed transition by transition within an episode."""
        self._next_valid = self._all_actions
        over = bool(done) or next_action is None
        steps.n_step_push(self, int(state), int(action), float(reward))
        steps.n_step_flush(self, int(next_state), -1 if next_action is None else int(next_action),
                           over, False)
