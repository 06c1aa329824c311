"""Exploration strategies: how an agent turns Q(s, ·) into an action.

Each strategy answers two questions about one state's action values:

* ``select_action``: which action to take (one draw from a random stream);
* ``probabilities``: the behaviour policy pi(·|s), which Expected SARSA averages over.

Greedy choices break ties uniformly at random; a masked (invalid) action is never chosen
and never enters a max. The chapter's call form ``strategy.select_action(q_values)`` works
on its own, drawing from the strategy's own seeded generator; inside an agent the agent
passes its stream, so one seed fixes every choice. The rules themselves are functions in
:mod:`agents.rules`, shared with the compiled batch engine.
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import ClassVar

import numpy as np

from agents import rules
from agents.rng import RandomStream, SeedLike
from agents.validation import check_number

Values = Sequence[float]


def greedy_actions(values: Values, valid: Sequence[int]) -> list[int]:
    """The valid actions whose value is the largest (all of them, for tie-breaking)."""
    if len(valid) == len(values):  # no mask: the common, faster case
        best = max(values)
        return [a for a, v in enumerate(values) if v == best]
    best = max([values[a] for a in valid])
    return [a for a in valid if values[a] == best]


def _valid_from_mask(n: int, action_mask: object) -> list[int]:
    if action_mask is None:
        return list(range(n))
    valid = np.flatnonzero(np.asarray(action_mask)).tolist()
    return valid if valid else list(range(n))


class ExplorationStrategy:
    """Base class: subclasses implement :meth:`choose` and :meth:`policy`."""

    #: the attribute an epsilon/temperature schedule drives, or None
    param_name: ClassVar[str | None] = None
    #: whether the strategy needs per-action visit counts
    uses_counts: ClassVar[bool] = False

    def __init__(self, seed: SeedLike = None) -> None:
        self._stream = RandomStream(seed)

    # -- the fast interface agents use -------------------------------------------------
    def choose(
        self,
        values: Values,
        valid: Sequence[int],
        stream: RandomStream,
        counts: Sequence[int] | None = None,
        total_steps: int = 1,
    ) -> int:
        raise NotImplementedError

    def policy(
        self,
        values: Values,
        valid: Sequence[int],
        counts: Sequence[int] | None = None,
        total_steps: int = 1,
    ) -> list[float]:
        raise NotImplementedError

    # -- the chapter's interface ------------------------------------------------------
    def select_action(
        self,
        q_values: Values | np.ndarray,
        *,
        action_mask: object = None,
        visit_counts: Sequence[int] | np.ndarray | None = None,
        total_steps: int = 1,
        rng: RandomStream | None = None,
        **_: object,
    ) -> int:
        """Choose an action for one state's ``q_values``."""
        values = np.asarray(q_values, dtype=float).tolist()
        valid = _valid_from_mask(len(values), action_mask)
        counts = None if visit_counts is None else np.asarray(visit_counts).tolist()
        return self.choose(values, valid, rng or self._stream, counts, total_steps)

    def probabilities(
        self,
        q_values: Values | np.ndarray,
        *,
        action_mask: object = None,
        visit_counts: Sequence[int] | np.ndarray | None = None,
        total_steps: int = 1,
        **_: object,
    ) -> np.ndarray:
        """pi(a|s) for every action (zero for masked ones)."""
        values = np.asarray(q_values, dtype=float).tolist()
        valid = _valid_from_mask(len(values), action_mask)
        counts = None if visit_counts is None else np.asarray(visit_counts).tolist()
        return np.asarray(self.policy(values, valid, counts, total_steps))

    def describe(self) -> str:
        raise NotImplementedError


class EpsilonGreedy(ExplorationStrategy):
    """With probability epsilon a uniformly random valid action, else a greedy one."""

    param_name = "epsilon"

    def __init__(self, epsilon: float = 0.1, *, seed: SeedLike = None) -> None:
        super().__init__(seed)
        self.epsilon = check_number("epsilon", epsilon, 0.0, 1.0)

    def choose(
        self,
        values: Values,
        valid: Sequence[int],
        stream: RandomStream,
        counts: Sequence[int] | None = None,
        total_steps: int = 1,
    ) -> int:
        return rules.epsilon_greedy(values, valid, len(valid), self.epsilon, stream)

    def policy(
        self,
        values: Values,
        valid: Sequence[int],
        counts: Sequence[int] | None = None,
        total_steps: int = 1,
    ) -> list[float]:
        probs = [0.0] * len(values)
        rules.epsilon_greedy_policy(values, valid, len(valid), self.epsilon, probs)
        return probs

    def describe(self) -> str:
        return f"ε-greedy ε={self.epsilon:.3g}"


class BoltzmannExploration(ExplorationStrategy):
    """Softmax over Q(s, ·) / temperature, computed relative to the max (never overflows)."""

    param_name = "temperature"

    def __init__(self, temperature: float = 1.0, *, seed: SeedLike = None) -> None:
        super().__init__(seed)
        self.temperature = check_number("temperature", temperature, 0.0, None, low_open=True)

    def choose(
        self,
        values: Values,
        valid: Sequence[int],
        stream: RandomStream,
        counts: Sequence[int] | None = None,
        total_steps: int = 1,
    ) -> int:
        weights = [0.0] * len(valid)
        return rules.boltzmann(values, valid, len(valid), self.temperature, weights, stream)

    def policy(
        self,
        values: Values,
        valid: Sequence[int],
        counts: Sequence[int] | None = None,
        total_steps: int = 1,
    ) -> list[float]:
        probs = [0.0] * len(values)
        rules.boltzmann_policy(values, valid, len(valid), self.temperature, probs)
        return probs

    def describe(self) -> str:
        return f"Boltzmann τ={self.temperature:.3g}"


class UCBExploration(ExplorationStrategy):
    """argmax_a Q(s,a) + c sqrt(ln t / N(s,a)); an untried action is taken first."""

    uses_counts = True

    def __init__(self, c: float = 2.0, *, seed: SeedLike = None) -> None:
        super().__init__(seed)
        self.c = check_number("c", c, 0.0, None)

    def choose(
        self,
        values: Values,
        valid: Sequence[int],
        stream: RandomStream,
        counts: Sequence[int] | None = None,
        total_steps: int = 1,
    ) -> int:
        if counts is None:  # nothing known of the visits: every valid action is a candidate
            return rules.random_action(valid, len(valid), stream)
        scores = [0.0] * len(values)
        return rules.ucb(values, counts, valid, len(valid), total_steps, self.c, scores, stream)

    def policy(
        self,
        values: Values,
        valid: Sequence[int],
        counts: Sequence[int] | None = None,
        total_steps: int = 1,
    ) -> list[float]:
        probs = [0.0] * len(values)
        if counts is None:
            for a in valid:
                probs[a] = 1.0 / len(valid)
        else:
            rules.ucb_policy(values, counts, valid, len(valid), total_steps, self.c, probs)
        return probs

    def describe(self) -> str:
        return f"UCB c={self.c:.3g}"


def make_exploration(
    name: str, *, epsilon: float = 0.1, temperature: float = 1.0, c: float = 2.0
) -> ExplorationStrategy:
    """A strategy by name: ``epsilon``, ``boltzmann`` or ``ucb``."""
    key = name.lower().replace("_", "-")
    if key in ("epsilon", "epsilon-greedy", "egreedy"):
        return EpsilonGreedy(epsilon)
    if key in ("boltzmann", "softmax"):
        return BoltzmannExploration(temperature)
    if key == "ucb":
        return UCBExploration(c)
    raise ValueError(f"unknown exploration {name!r}; valid: epsilon, boltzmann, ucb")
