"""n-step SARSA (Sutton & Barto section 7.2).

G = R_{t+1} + gamma R_{t+2} + ... + gamma^{n-1} R_{t+n} + gamma^n Q(S_{t+n}, A_{t+n})
Q(S_t,A_t) <- Q(S_t,A_t) + alpha [G - Q(S_t,A_t)]

Updates lag n steps behind; the pending ones are flushed when the episode ends (without a
bootstrap on termination, with one on truncation).
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np

from agents import rules
from agents.base import Alpha, TDAgent
from agents.exploration import ExplorationStrategy
from agents.rng import SeedLike
from agents.schedules import Schedule
from agents.validation import check_int


class NStepSARSAAgent(TDAgent):
    """SARSA with n-step returns; n=1 is plain SARSA."""

    name = "n-step-sarsa"
    label = "n-step SARSA"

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
    ) -> None:
        self.n = check_int("n", n, 1)
        # the pending (S, A, R) of the last n steps: a ring of n slots from _head
        self._ring_s = [0] * self.n
        self._ring_a = [0] * self.n
        self._ring_r = [0.0] * self.n
        self._head = 0
        self._count = 0
        super().__init__(
            n_states, n_actions, alpha, gamma, epsilon, epsilon_decay, epsilon_min,
            exploration=exploration, schedule=schedule, init_value=init_value, seed=seed,
        )

    def reset(self) -> None:
        super().reset()
        self._head = self._count = 0

    def _begin(self, state: int, valid: Sequence[int]) -> int:
        self._head = self._count = 0
        return super()._begin(state, valid)

    def progress(self) -> dict[str, object]:
        out = super().progress()
        out["ring"] = {"s": list(self._ring_s), "a": list(self._ring_a), "r": list(self._ring_r),
                       "head": self._head, "count": self._count}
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
        self._head, self._count = head, count

    def _push(self, state: int, action: int, reward: float) -> None:
        slot = (self._head + self._count) % self.n
        self._ring_s[slot], self._ring_a[slot], self._ring_r[slot] = state, action, reward
        self._count += 1

    def _update_oldest(self, next_state: int | None, next_action: int | None) -> None:
        """Update the oldest pending pair from the rewards after it (and Q(S', A') if given)."""
        head, steps = self._head, self._count
        s, a = self._ring_s[head], self._ring_a[head]
        g, discount = rules.n_step_return(self._ring_r, head, steps, self.gamma)
        if next_state is None or next_action is None:
            self._apply(self.Q, s, a, g, kind="terminal", steps=steps)
        else:
            value = self.Q.item(next_state, next_action)
            self._apply(self.Q, s, a, g, kind="sample", discount=discount, bootstrap=value,
                        next_state=next_state, next_action=next_action, steps=steps)
        self._head = (head + 1) % self.n
        self._count -= 1

    def _step(
        self, reward: float, next_state: int, terminated: bool, truncated: bool,
        valid: Sequence[int],
    ) -> int | None:
        self._push(self._state, self._action, reward)
        if terminated:
            while self._count:
                self._update_oldest(None, None)
            return self._continue(next_state, None, True, valid)
        next_action = self._select(next_state, valid)
        if self._count == self.n:
            self._update_oldest(next_state, next_action)
        if truncated:
            while self._count:
                self._update_oldest(next_state, next_action)
        return self._continue(next_state, next_action, truncated, valid)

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
        self._push(state, action, float(reward))
        if done or next_action is None:
            while self._count:
                self._update_oldest(None, None)
        elif self._count == self.n:
            self._update_oldest(next_state, next_action)
