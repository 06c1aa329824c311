"""Eligibility traces (Sutton & Barto chapter 12), tabular: SARSA(lambda), Watkins's
Q(lambda) and true online SARSA(lambda).

Each keeps a trace e(s, a) per pair. A step computes one TD error and moves every pair
with a trace by alpha delta e(s, a); the traces then decay by gamma lambda. SARSA(lambda)
bumps the pair just taken by 1 (``accumulating``) or sets it to 1 (``replacing``);
Watkins's Q(lambda) bootstraps on the max and cuts every trace to 0 after a non-greedy
action, and only then; true online SARSA(lambda) keeps dutch traces and the Q - Q_old
correction of section 12.8. The traces start at 0 in every episode. Replacing traces are
the default: accumulating ones at the app's alpha 0.5 and gamma 1 diverge on the cliff's
loops (a pair revisited gathers a trace near 1 / (1 - gamma lambda)).

The steps are :func:`agents.steps.sarsa_lambda`, :func:`agents.steps.q_lambda` and
:func:`agents.steps.true_online_sarsa`, run here and compiled into the batch engine; with
lambda 0 SARSA(lambda) is SARSA, to the last bit.
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np

from agents import steps
from agents.base import Alpha, TDAgent
from agents.exploration import ExplorationStrategy
from agents.rng import SeedLike
from agents.schedules import Schedule
from agents.validation import check_number

TRACES = ("accumulating", "replacing")


class SarsaLambdaAgent(TDAgent):
    """SARSA with eligibility traces; lambda 0 is one-step SARSA."""

    name = "sarsa-lambda"
    label = "SARSA(λ)"
    rule = staticmethod(steps.sarsa_lambda)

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
        lam: float = 0.9,
        trace: str = "replacing",
        exploration: ExplorationStrategy | None = None,
        schedule: Schedule | None = None,
        init_value: float = 0.0,
        seed: SeedLike = None,
    ) -> None:
        self.lam = check_number("lambda", lam, 0.0, 1.0)
        if trace not in TRACES:
            raise ValueError(f"trace must be one of {', '.join(TRACES)}, got {trace!r}")
        self.trace = trace
        if alpha == "adaptive":
            raise ValueError(f"{self.name} takes a fixed alpha in (0, 1], not 'adaptive' "
                             f"(its updates move every pair with a trace at once)")
        #: Q(S', A') of the last step (true online SARSA's Q_old), and nothing else
        self._ring_r = [0.0]
        super().__init__(
            n_states, n_actions, alpha, gamma, epsilon, epsilon_decay, epsilon_min,
            exploration=exploration, schedule=schedule, init_value=init_value, seed=seed,
        )

    @property
    def replacing(self) -> bool:
        return self.trace == "replacing"

    def reset(self) -> None:
        super().reset()
        #: e(s, a): each pair's eligibility in the episode under way
        self.E = np.zeros((self.n_states, self.n_actions))
        self._ring_r = [0.0]

    def _begin(self, state: int, valid: Sequence[int]) -> int:
        self.E[...] = 0.0  # (the step clears them as an episode ends: this is for a
        self._ring_r = [0.0]  # run cut short, or an agent restored between episodes)
        return super()._begin(state, valid)

    def _table_arrays(self) -> dict[str, np.ndarray]:
        out = super()._table_arrays()
        out["E"] = self.E
        return out

    def progress(self) -> dict[str, object]:
        out = super().progress()
        out["q_old"] = float(self._ring_r[0])
        return out

    def restore(self, tables: dict[str, np.ndarray], progress: dict[str, object]) -> None:
        if "E" not in tables:  # (an agent without traces carried over: none yet)
            tables = {**tables, "E": np.zeros((self.n_states, self.n_actions))}
        super().restore(tables, progress)
        try:
            self._ring_r = [float(progress.get("q_old", 0.0))]  # type: ignore[arg-type]
        except (TypeError, ValueError) as exc:
            raise ValueError(f"bad trace progress: {exc!r}") from None


class QLambdaAgent(SarsaLambdaAgent):
    """Watkins's Q(lambda): Q-learning's target, traces cut after an exploratory action."""

    name = "q-lambda"
    label = "Q(λ)"
    rule = staticmethod(steps.q_lambda)


class TrueOnlineSarsaAgent(SarsaLambdaAgent):
    """True online SARSA(lambda): dutch traces and the Q - Q_old terms (section 12.8)."""

    name = "true-online-sarsa"
    label = "true online SARSA(λ)"
    rule = staticmethod(steps.true_online_sarsa)

    def __init__(self, n_states: int, n_actions: int, *args: object, **kwargs: object) -> None:
        kwargs.pop("trace", None)  # (dutch traces: no choice to make)
        super().__init__(n_states, n_actions, *args, **kwargs)  # type: ignore[arg-type]
        self.trace = "dutch"
