"""What every tabular TD agent shares: tables, step sizes, exploration, the episode protocol.

An algorithm file (``qlearning.py``, ``sarsa.py`` ...) names its step, a function of
:mod:`agents.steps` (the same function the batch engine compiles), and the chapter's call
forms; acting, step sizes, schedules, masks and the record of each update live here, and
are what the step's primitives ask of the agent.

The episode protocol drives any agent one step at a time::

    action = agent.begin_episode(state)
    while True:
        state, reward, terminated, truncated, info = env.step(action)
        outcome = agent.step(reward, state, terminated, truncated)
        if outcome.action is None:   # the episode is over
            break
        action = outcome.action

Truncation by a time limit bootstraps from the next state; termination does not.
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from dataclasses import dataclass
from typing import ClassVar

import numpy as np

from agents import rules
from agents.exploration import EpsilonGreedy, ExplorationStrategy, greedy_actions
from agents.rng import RandomStream, SeedLike
from agents.schedules import ConstantSchedule, ExponentialSchedule, Schedule
from agents.validation import check_int, check_number

Alpha = float | str


@dataclass(frozen=True, slots=True, kw_only=True)
class UpdateRecord:
    """One change to one table entry, with every number that went into it.

    ``target = reward + discount * bootstrap`` and
    ``new_value = old_value + alpha * (target - old_value)``.
    """

    state: int
    action: int
    reward: float
    """the reward (n-step: the discounted sum of the n rewards)"""
    discount: float
    """gamma (n-step: gamma ** steps); 0 when the episode terminated"""
    kind: str
    """how the bootstrap was formed: max, sample, expected, double or terminal"""
    next_state: int | None
    next_action: int | None
    """the action whose value was used (sample, double), else None"""
    bootstrap: float
    target: float
    old_value: float
    new_value: float
    alpha: float
    td_error: float
    table: int = 0
    """Double Q-learning: the table updated (1 or 2); 0 otherwise"""
    steps: int = 1
    """how many rewards the target sums (n-step SARSA)"""
    moved: int = 0
    """trace agents: how many pairs the update moved (those with a trace)"""
    largest: float = 0.0
    """trace agents: the largest change it made to any pair"""


@dataclass(frozen=True, slots=True)
class StepOutcome:
    """What :meth:`TDAgent.step` did: the next action (None once the episode is over)
    and the updates it made, oldest first (n-step SARSA may make none, or several)."""

    action: int | None
    updates: tuple[UpdateRecord, ...]


def _check_alpha(alpha: Alpha) -> Alpha:
    if isinstance(alpha, str):
        if alpha != "adaptive":
            raise ValueError(f"alpha must be in (0, 1] or 'adaptive', got {alpha!r}")
        return alpha
    try:
        return check_number("alpha", alpha, 0.0, 1.0, low_open=True)
    except ValueError:
        raise ValueError(f"alpha must be in (0, 1] or 'adaptive', got {alpha!r}") from None


class TDAgent:
    """Base class of the tabular TD control agents."""

    #: the name :func:`agents.make_agent` knows the algorithm by
    name: ClassVar[str] = ""
    #: the label the app shows
    label: ClassVar[str] = ""
    #: the algorithm's step (a function of agents.steps, run with the agent as its ctx)
    rule: ClassVar[Callable[..., int]]
    #: settings of agents.params the class takes as keywords without naming them (its
    #: algorithm's entry gives them; kept as attributes by their Python names)
    own_params: ClassVar[tuple[str, ...]] = ()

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
        exploration: ExplorationStrategy | None = None,
        schedule: Schedule | None = None,
        init_value: float = 0.0,
        seed: SeedLike = None,
        **params: object,
    ) -> None:
        self._take_params(params)
        self.n_states = check_int("n_states", n_states, 1)
        self.n_actions = check_int("n_actions", n_actions, 1)
        self.alpha = alpha
        self.gamma = check_number("gamma", gamma, 0.0, 1.0)
        check_number("epsilon", epsilon, 0.0, 1.0)
        self.epsilon_decay = check_number("epsilon_decay", epsilon_decay, 0.0, 1.0, low_open=True)
        self.epsilon_min = check_number("epsilon_min", epsilon_min, 0.0, 1.0)
        self.init_value = check_number("init_value", init_value)
        self.exploration = exploration if exploration is not None else EpsilonGreedy(epsilon)
        if schedule is None:
            start = self._exploration_value()
            if start is None or self.epsilon_decay == 1.0:
                schedule = ConstantSchedule(start or 0.0)
            else:
                schedule = ExponentialSchedule(start, self.epsilon_min, self.epsilon_decay)
        self.schedule = schedule
        self._stream = RandomStream(seed)
        self._all_actions = list(range(self.n_actions))
        #: the valid actions of each state met where the env masks some (steps that look
        #: back at states met before, and planning, read them: steps.valid_in)
        self._valid_of: dict[int, Sequence[int]] = {}
        #: the valid actions where the step under way leads (steps.valid asks for them)
        self._next_valid: Sequence[int] = self._all_actions
        #: whether step() keeps UpdateRecords (train() switches this off for speed)
        self.record_updates = True
        self.last_updates: list[UpdateRecord] = []
        self._last_error = 0.0
        self.reset()

    def _take_params(self, params: dict[str, object]) -> None:
        """The class's own settings (:attr:`own_params`), checked against their ranges in
        agents.params; TypeError for a keyword nobody takes."""
        from agents.params import PARAMS
        from agents.validation import check_int as whole

        for key in type(self).own_params:
            p = PARAMS[key]
            if hasattr(self, p.field) and p.field not in params:
                continue  # (the class set it itself)
            value = params.pop(p.field, p.default)
            if p.kind == "int":
                value = whole(p.field, value, int(p.low or 0))
                if p.high is not None and value > p.high:
                    raise ValueError(f"{p.field} must be at most {p.high:g}, got {value}")
            elif p.kind == "real":
                value = check_number(p.key, value, p.low, p.high, low_open=p.low_open)
            elif value not in p.choices:
                raise ValueError(f"{p.key} must be one of {', '.join(p.choices)}, got {value!r}")
            setattr(self, p.field, value)
        if params:
            raise TypeError(f"unexpected keyword {next(iter(params))!r}")

    def engine_settings(self) -> list[float]:
        """The settings its step reads with steps.setting(ctx, INDEX), in
        agents.params.ENGINE_ORDER (0.0 where it has none)."""
        from agents.params import ENGINE_ORDER, PARAMS

        return [float(getattr(self, PARAMS[k].field, 0.0)) for k in ENGINE_ORDER]

    @property
    def alpha(self) -> Alpha:
        """The step size: a number in (0, 1], or "adaptive" (1 / (1 + N(s, a)))."""
        return self._alpha_setting

    @alpha.setter
    def alpha(self, value: Alpha) -> None:
        self._alpha_setting = _check_alpha(value)
        self._adaptive = self._alpha_setting == "adaptive"
        self._alpha = 1.0 if self._adaptive else float(self._alpha_setting)

    # -- tables -----------------------------------------------------------------------
    def reset(self) -> None:
        """Fresh tables, counts and schedule; the random stream goes on."""
        self._init_tables(self.init_value)
        #: N(s, a): how many updates each entry has had (adaptive alpha counts these)
        self.visit_counts = np.zeros((self.n_states, self.n_actions), dtype=np.int64)
        #: how often each action was chosen in each state (UCB counts these)
        self.action_counts = np.zeros((self.n_states, self.n_actions), dtype=np.int64)
        self.total_steps = 0
        self.episodes_done = 0
        self._schedule_t = 0
        self._set_exploration_value(self.schedule.value(0))
        self._state = -1
        self._action = -1
        self._t = 0
        self.last_updates = []

    def reseed(self, seed: SeedLike) -> None:
        """Restart the agent's random stream from ``seed``."""
        self._stream = RandomStream(seed)

    def _init_tables(self, init_value: float) -> None:
        self.Q = np.full((self.n_states, self.n_actions), float(init_value))
        #: the tables by the steps' numbers (steps.ONLY, FIRST, SECOND)
        self._tables: tuple[np.ndarray, ...] = (self.Q, self.Q, self.Q)

    def _values(self, state: int) -> list[float]:
        """The values the behaviour policy acts on in ``state``."""
        return self.Q[state].tolist()

    def greedy_actions(self, state: int, action_mask: object = None) -> list[int]:
        """Every greedy action in ``state`` (more than one where values tie)."""
        return greedy_actions(self._values(state), self._valid(action_mask))

    # -- exploration ------------------------------------------------------------------
    def _exploration_value(self) -> float | None:
        name = self.exploration.param_name
        return None if name is None else float(getattr(self.exploration, name))

    def _set_exploration_value(self, value: float) -> None:
        name = self.exploration.param_name
        if name is not None:
            setattr(self.exploration, name, value)

    @property
    def exploration_param(self) -> tuple[str, float] | None:
        """The scheduled exploration parameter, as (name, value), or None (UCB)."""
        name = self.exploration.param_name
        return None if name is None else (name, float(getattr(self.exploration, name)))

    @property
    def epsilon(self) -> float:
        """The current epsilon of an epsilon-greedy agent."""
        if not isinstance(self.exploration, EpsilonGreedy):
            raise AttributeError(f"{type(self).__name__} explores with {self.exploration.describe()}")
        return self.exploration.epsilon

    @epsilon.setter
    def epsilon(self, value: float) -> None:
        if not isinstance(self.exploration, EpsilonGreedy):
            raise AttributeError(f"{type(self).__name__} explores with {self.exploration.describe()}")
        self.exploration.epsilon = check_number("epsilon", value, 0.0, 1.0)

    def decay_epsilon(self) -> None:
        """Move the exploration schedule on by one episode (the chapter's call)."""
        self.advance_schedule(1)

    def advance_schedule(self, episodes: int) -> None:
        """Move the exploration schedule on by ``episodes`` episodes at once."""
        self._schedule_t += episodes
        self._set_exploration_value(self.schedule.value(self._schedule_t))

    def _valid(self, action_mask: object) -> list[int]:
        if action_mask is None:
            return self._all_actions
        valid: list[int] = np.flatnonzero(np.asarray(action_mask)).tolist()
        return valid if valid else self._all_actions

    def _select(self, state: int, valid: Sequence[int]) -> int:
        strategy = self.exploration
        self.total_steps += 1
        if strategy.uses_counts:
            counts = self.action_counts[state].tolist()
            action = strategy.choose(self._values(state), valid, self._stream, counts,
                                     self.total_steps)
        else:
            action = strategy.choose(self._values(state), valid, self._stream)
        counts_table = self.action_counts
        counts_table[state, action] = counts_table.item(state, action) + 1
        return action

    def select_action(self, state: int, action_mask: object = None) -> int:
        """An action for ``state`` from the behaviour policy."""
        return self._select(int(state), self._valid(action_mask))

    def policy(self, state: int, action_mask: object = None) -> np.ndarray:
        """pi(·|state) of the behaviour policy."""
        strategy = self.exploration
        counts = self.action_counts[state].tolist() if strategy.uses_counts else None
        probs = strategy.policy(
            self._values(state), self._valid(action_mask), counts, self.total_steps + 1
        )
        return np.asarray(probs)

    # -- the update -------------------------------------------------------------------
    def _valid_in(self, state: int) -> Sequence[int]:
        """The valid actions of a state met (every action where none was masked)."""
        return self._valid_of.get(state, self._all_actions)

    def _chance(self, state: int) -> list[float]:
        """pi(·|state) of the behaviour policy, as it would act in ``state`` now."""
        strategy = self.exploration
        valid = self._valid_in(state)
        counts = self.action_counts[state].tolist() if strategy.uses_counts else None
        return list(strategy.policy(self._values(state), valid, counts, self.total_steps + 1))

    def _expected(self, state: int, valid: Sequence[int]) -> float:
        """sum_a pi(a|state) Q(state, a) under the behaviour policy as it would act next."""
        strategy = self.exploration
        values = self._values(state)
        if isinstance(strategy, EpsilonGreedy):  # one pass, no probabilities filled in
            return rules.epsilon_greedy_expectation(values, valid, len(valid), strategy.epsilon)
        counts = self.action_counts[state].tolist() if strategy.uses_counts else None
        probs = strategy.policy(values, valid, counts, self.total_steps + 1)
        return rules.expectation(values, probs, valid, len(valid))

    def _apply(
        self,
        table: np.ndarray,
        state: int,
        action: int,
        reward: float,
        *,
        kind: str,
        discount: float = 0.0,
        bootstrap: float = 0.0,
        next_state: int | None = None,
        next_action: int | None = None,
        table_id: int = 0,
        steps: int = 1,
    ) -> float:
        """Q(s,a) <- Q(s,a) + alpha [reward + discount * bootstrap - Q(s,a)]; returns the TD
        error. ``kind`` says how the bootstrap was formed (``terminal``: none, the default
        discount 0); the rest is recorded for the inspector."""
        old = table.item(state, action)
        n = self.visit_counts.item(state, action)
        alpha = rules.step_size(self._alpha, self._adaptive, n)
        target = rules.td_target(reward, discount, bootstrap)
        td_error = self._last_error = target - old
        new = rules.td_update(old, target, alpha)
        table[state, action] = new
        self.visit_counts[state, action] = n + 1
        if self.record_updates:
            self.last_updates.append(UpdateRecord(
                state=state, action=action, reward=reward, discount=discount, kind=kind,
                next_state=next_state, next_action=next_action, bootstrap=bootstrap,
                target=target, old_value=old, new_value=new, alpha=alpha, td_error=td_error,
                table=table_id, steps=steps))
        return td_error

    # -- the episode protocol ---------------------------------------------------------
    def begin_episode(self, state: int, action_mask: object = None) -> int:
        """Start an episode in ``state``; returns the first action."""
        self.last_updates = []
        return self._begin(int(state), self._valid(action_mask))

    def _begin(self, state: int, valid: Sequence[int]) -> int:
        if valid is not self._all_actions:
            self._valid_of[state] = valid
        self._t = 0
        self._state = state
        self._action = self._select(state, valid)
        return self._action

    def step(
        self,
        reward: float,
        next_state: int,
        terminated: bool,
        truncated: bool = False,
        action_mask: object = None,
    ) -> StepOutcome:
        """Learn from one transition; returns the next action and the updates made."""
        self.last_updates = []
        action = self._step(
            float(reward), int(next_state), bool(terminated), bool(truncated),
            self._valid(action_mask),
        )
        return StepOutcome(action, tuple(self.last_updates))

    def _step(
        self, reward: float, next_state: int, terminated: bool, truncated: bool,
        valid: Sequence[int],
    ) -> int | None:
        """The algorithm's step (:attr:`rule`) on the transition from the pair under way;
        the next action, or None once the episode is over."""
        self._next_valid = valid
        if valid is not self._all_actions:
            self._valid_of[next_state] = valid
        action = type(self).rule(self, self._state, self._action, reward, next_state,
                                 terminated, truncated)
        self._t += 1
        if action < 0:
            self._end_episode()
            return None
        self._state = next_state
        self._action = action
        return action

    def _end_episode(self) -> None:
        self.episodes_done += 1
        self.decay_epsilon()

    # -- the agent's whole state, for the lab file -------------------------------------
    def tables(self) -> dict[str, np.ndarray]:
        """Every array the agent learns into, by name (Q, or Q1 and Q2; the counts)."""
        out = self._table_arrays()
        out["visit_counts"] = self.visit_counts
        out["action_counts"] = self.action_counts
        return out

    def _table_arrays(self) -> dict[str, np.ndarray]:
        return {"Q": self.Q}

    def progress(self) -> dict[str, object]:
        """Where the agent is, as JSON-ready values: its counters, its place in the episode
        and the position of its random stream (with :meth:`tables`, all it holds)."""
        return {"total_steps": self.total_steps, "episodes_done": self.episodes_done,
                "schedule_t": self._schedule_t, "state": self._state, "action": self._action,
                "t": self._t, "stream": [int(x) for x in self._stream.position()],
                "valid": {str(s): list(v) for s, v in self._valid_of.items()
                          if list(v) != self._all_actions}}

    def restore(self, tables: dict[str, np.ndarray], progress: dict[str, object]) -> None:
        """Put back what :meth:`tables` and :meth:`progress` gave (of an agent with the
        same settings): it then goes on exactly as that agent would have. ValueError for
        arrays of the wrong shape or missing values."""
        shape = (self.n_states, self.n_actions)
        own = self.tables()
        for name, array in own.items():
            if name not in tables:
                raise ValueError(f"{name} missing")
            value = np.asarray(tables[name])
            if value.shape != shape:
                raise ValueError(f"{name} has shape {value.shape}, the env needs {shape}")
            if not np.issubdtype(value.dtype, np.number):
                raise ValueError(f"{name} is not numeric")
            if not np.isfinite(value).all():
                raise ValueError(f"{name} holds NaN or infinity")
            if np.issubdtype(array.dtype, np.integer) and \
                    ((value < 0).any() or (value != np.round(value)).any()):
                raise ValueError(f"{name} must hold whole numbers >= 0")
            array[...] = value
        try:
            self.total_steps = int(progress["total_steps"])  # type: ignore[call-overload]
            self.episodes_done = int(progress["episodes_done"])  # type: ignore[call-overload]
            self._schedule_t = int(progress["schedule_t"])  # type: ignore[call-overload]
            self._state = int(progress["state"])  # type: ignore[call-overload]
            self._action = int(progress["action"])  # type: ignore[call-overload]
            self._t = int(progress["t"])  # type: ignore[call-overload]
            stream = np.array(progress["stream"], dtype=np.uint64)
            valid = {int(s): [int(a) for a in v]
                     for s, v in dict(progress.get("valid", {})).items()}  # type: ignore[call-overload]
        except (KeyError, TypeError, ValueError, OverflowError) as exc:
            raise ValueError(f"bad agent progress: {exc}") from None
        if any(not 0 <= s < self.n_states or not v or any(not 0 <= a < self.n_actions for a in v)
               for s, v in valid.items()):
            raise ValueError("bad agent progress: a state's valid actions out of range")
        self._valid_of = dict(valid)
        if stream.shape != (4,):
            raise ValueError("bad agent progress: the stream needs 4 words")
        if min(self.total_steps, self.episodes_done, self._schedule_t, self._t) < 0:
            raise ValueError("bad agent progress: a negative count")
        self._set_exploration_value(self.schedule.value(self._schedule_t))
        self._stream.resume(stream)
        self.last_updates = []

    def describe(self) -> str:
        alpha = "adaptive" if self.alpha == "adaptive" else f"{self.alpha:.2f}"
        return f"{self.label}  α {alpha} γ {self.gamma:.2f} {self.exploration.describe()}"
