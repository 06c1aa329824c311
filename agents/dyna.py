"""Dyna-Q and Dyna-Q+ (Sutton & Barto sections 8.2 and 8.3): planning with a learned model.

Each real step makes Q-learning's update, teaches the model the transition (the latest
outcome of each pair: the book's mazes are deterministic), then makes ``planning_steps``
more Q-learning updates on pairs the model recalls, drawn uniformly from those it knows.
Dyna-Q+ adds kappa sqrt(tau) to a recalled reward, tau the real steps since the pair was
last tried, and lets planning try what was never tried: a state first visited brings every
one of its actions into the model, the untried ones as a stay with reward 0.

The step is :func:`agents.steps.dyna_q`, run here and compiled into the batch engine; the
model is five (states x actions) arrays (:meth:`DynaQAgent.tables`) and two counters.
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np

from agents import steps
from agents.base import Alpha, TDAgent
from agents.exploration import ExplorationStrategy
from agents.rng import SeedLike
from agents.schedules import Schedule
from agents.validation import check_int, check_number

#: the model's arrays, by the names tables() and the lab file give them
MODEL = ("model_next", "model_reward", "model_end", "model_tried", "model_order")


class DynaQAgent(TDAgent):
    """Q-learning plus ``planning_steps`` updates from a learned model per real step;
    with 0 it is Q-learning, to the last bit."""

    name = "dyna-q"
    label = "Dyna-Q"
    rule = staticmethod(steps.dyna_q)
    every_action = False
    """Dyna-Q+: a visited state's untried actions join the model (as a stay, reward 0)"""

    def __init__(
        self,
        n_states: int,
        n_actions: int,
        alpha: Alpha = 0.1,
        gamma: float = 0.95,
        epsilon: float = 0.1,
        epsilon_decay: float = 1.0,
        epsilon_min: float = 0.01,
        *,
        planning_steps: int = 5,
        kappa: float = 0.0,
        exploration: ExplorationStrategy | None = None,
        schedule: Schedule | None = None,
        init_value: float = 0.0,
        seed: SeedLike = None,
    ) -> None:
        self.planning_steps = check_int("planning_steps", planning_steps, 0)
        self.kappa = check_number("kappa", kappa, 0.0)
        super().__init__(
            n_states, n_actions, alpha, gamma, epsilon, epsilon_decay, epsilon_min,
            exploration=exploration, schedule=schedule, init_value=init_value, seed=seed,
        )

    def reset(self) -> None:
        super().reset()
        shape = (self.n_states, self.n_actions)
        #: s' + 1 of each pair the model knows (0: not in it)
        self.model_next = np.zeros(shape, dtype=np.int64)
        self.model_reward = np.zeros(shape)
        #: 1 where the pair's outcome ended the episode
        self.model_end = np.zeros(shape, dtype=np.int64)
        #: the real step at which each pair was last tried (0: never)
        self.model_tried = np.zeros(shape, dtype=np.int64)
        #: the pairs the model knows (s * A + a), in the order they joined, read flat
        self.model_order = np.zeros(shape, dtype=np.int64)
        #: [pairs known, real steps so far]
        self.model_regs = np.zeros(2, dtype=np.int64)

    def learn_valid(self, model: object, use_action_mask: bool = True) -> None:
        """Every state's valid actions from an env's model (the batch engine trained this
        agent on it: the states it met there are known here too)."""
        mask = getattr(model, "action_mask", None)
        if use_action_mask and mask is not None and not mask.all():
            for s in range(self.n_states):
                if mask[s].any():
                    self._valid_of[s] = np.flatnonzero(mask[s]).tolist()

    # -- the lab file ------------------------------------------------------------------
    def _table_arrays(self) -> dict[str, np.ndarray]:
        out = super()._table_arrays()
        out.update({name: getattr(self, name) for name in MODEL})
        return out

    def progress(self) -> dict[str, object]:
        out = super().progress()
        out["model"] = [int(x) for x in self.model_regs]
        return out

    def restore(self, tables: dict[str, np.ndarray], progress: dict[str, object]) -> None:
        super().restore(tables, progress)
        try:
            regs = [int(x) for x in progress.get("model", (0, 0))]  # type: ignore[attr-defined]
        except (KeyError, TypeError, ValueError) as exc:
            raise ValueError(f"bad Dyna model: {exc!r}") from None
        if len(regs) != 2 or not 0 <= regs[0] <= self.n_states * self.n_actions or regs[1] < 0:
            raise ValueError("bad Dyna model: its counters do not fit the tables")
        self.model_regs[:] = regs


class DynaQPlusAgent(DynaQAgent):
    """Dyna-Q with the exploration bonus kappa sqrt(tau) in planning (section 8.3)."""

    name = "dyna-q-plus"
    label = "Dyna-Q+"
    every_action = True

    def __init__(self, n_states: int, n_actions: int, *args: object, kappa: float = 1e-3,
                 **kwargs: object) -> None:
        super().__init__(n_states, n_actions, *args, kappa=kappa, **kwargs)  # type: ignore[arg-type]


class PrioritizedSweepingAgent(DynaQAgent):
    """Prioritized sweeping (section 8.4, deterministic model): planning updates go to
    the pairs whose values would change most, predecessors of a changed state first.

    A real step only teaches the model and queues its pair at |delta| (if above
    ``theta``); up to ``planning_steps`` pairs are then taken off the queue, highest
    priority first, each updated from the model, and every pair the model says leads to
    its state queued at its own |delta|. Nothing is learnt until a reward is met."""

    name = "prioritized-sweeping"
    label = "prioritized sweeping"
    rule = staticmethod(steps.prioritized_sweeping)

    def __init__(self, n_states: int, n_actions: int, *args: object, theta: float = 1e-4,
                 **kwargs: object) -> None:
        self.theta = check_number("theta", theta, 0.0)
        kwargs.pop("kappa", None)
        super().__init__(n_states, n_actions, *args, **kwargs)  # type: ignore[arg-type]
        if self.planning_steps < 1:
            raise ValueError("prioritized-sweeping takes planning_steps of at least 1 (its "
                             "real steps update nothing: every update is a planning one)")

    def reset(self) -> None:
        super().reset()
        #: each pair's priority in the queue (0: not queued)
        self.queue = np.zeros((self.n_states, self.n_actions))
        #: the offers to the queue in the last step: (s, a, priority, taken), the real
        #: transition's first
        self.queued: list[tuple[int, int, float, bool]] = []

    def _step(self, reward: float, next_state: int, terminated: bool, truncated: bool,
              valid: Sequence[int]) -> int | None:
        self.queued = []
        return super()._step(reward, next_state, terminated, truncated, valid)

    def head(self) -> tuple[int, int, float] | None:
        """The queue's next pair and its priority (None when it is empty)."""
        s, a = divmod(int(np.argmax(self.queue)), self.n_actions)  # (the order queue_pop takes)
        top = float(self.queue[s, a])
        return None if top <= 0.0 else (s, a, top)

    def _table_arrays(self) -> dict[str, np.ndarray]:
        out = super()._table_arrays()
        out["queue"] = self.queue
        return out

    def restore(self, tables: dict[str, np.ndarray], progress: dict[str, object]) -> None:
        if "queue" not in tables:
            tables = {**tables, "queue": np.zeros((self.n_states, self.n_actions))}
        super().restore(tables, progress)
