"""What an experiment is made of: the env, the agents and each one's settings, the seed.

Shared by the app and ``train``. The shared settings are every agent's defaults; an agent
spec overrides some of them for that agent alone (``--agent sarsa:alpha=0.1``), and may
put the agent on its own env. Everything is checked on construction, through the one
table in :mod:`tui.lab.settings`, so a bad value is reported before any screen is drawn.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field, make_dataclass, replace
from typing import TYPE_CHECKING, Any

import agents
from agents.algorithms import ALGORITHMS, BY_NAME, Algorithm
from agents.base import TDAgent
from agents.params import PARAMS
from agents.schedules import Schedule, make_schedule
from tui.lab.settings import (
    AGENT_SETTINGS,
    BY_KEY,
    RUN_BY_KEY,
    SPEC_KEYS,
    SettingError,
    coerce,
    default,
    did_you_mean,
    format_value,
    normal_key,
)

DEFAULT_AGENTS = tuple(a.name for a in ALGORITHMS if a.opens)
APP_MAX_AGENTS = 4


@dataclass(frozen=True)
class _Settings:
    """The learning settings of one agent (every field checked in ``__post_init__``; the
    defaults are the settings table's). :class:`AgentSettings` adds a field for every
    algorithm's own setting of agents.params (n, planning_steps, lam ...), made from that
    table: a setting declared there is a setting here."""

    alpha: float | str = default("alpha")
    """step size in (0, 1], or 'adaptive' for 1 / (1 + N(s, a))"""
    gamma: float = default("gamma")
    """discount factor in [0, 1]"""
    epsilon: float = default("epsilon")
    """epsilon-greedy's epsilon in [0, 1] (the start value of its schedule)"""
    exploration: str = default("exploration")
    """epsilon, boltzmann or ucb"""
    temperature: float = default("temperature")
    """Boltzmann temperature, > 0 (the start value of its schedule)"""
    c: float = default("c")
    """UCB's exploration weight, >= 0"""
    schedule: str = default("schedule")
    """how epsilon (or the temperature) changes per episode"""
    epsilon_min: float = default("epsilon_min")
    """the floor of a decaying schedule"""
    decay: float = default("decay")
    """exponential schedule's factor per episode"""
    rate: float = default("rate")
    """linear schedule's decrease per episode"""
    k: float = default("k")
    """step schedule's k in start / (1 + t / k)"""
    init_value: float = default("init_value")
    """initial Q values (optimistic when above the returns)"""

    if TYPE_CHECKING:  # (the algorithms' own settings, fields of AgentSettings)
        def __getattr__(self, name: str) -> Any: ...

    def __post_init__(self) -> None:
        for setting in AGENT_SETTINGS:
            object.__setattr__(self, setting.field, coerce(setting, getattr(self, setting.field)))
        strength, start = self.schedule_start()
        if self.schedule != "constant" and self.exploration != "ucb" and self.epsilon_min > start:
            raise SettingError("epsilon-min", f"{format_value(self.epsilon_min)} is above the "
                               f"schedule's start ({strength} {format_value(start)}): a "
                               f"decaying schedule's floor is at most its start")

    @classmethod
    def from_keys(cls, values: Mapping[str, Any], base: _Settings | None = None) -> AgentSettings:
        """``base`` (or the defaults) with the settings named by key (``epsilon-min``)."""
        changes = {BY_KEY[key].field: value for key, value in values.items() if key in BY_KEY}
        return replace(base or AgentSettings(), **changes)

    def by_key(self) -> dict[str, Any]:
        """Every setting, by key, in the table's order."""
        return {s.key: getattr(self, s.field) for s in AGENT_SETTINGS}

    def by_field(self) -> dict[str, Any]:
        """Every setting, by Python name."""
        return {s.field: getattr(self, s.field) for s in AGENT_SETTINGS}

    def relevant(self, algorithm: str) -> dict[str, Any]:
        """The settings this algorithm actually uses, by field name (as ``train`` has
        always reported them): epsilon only for epsilon-greedy, rate only for a linear
        schedule, n only for the algorithms that take it, init_value only when it is not
        0."""
        p: dict[str, Any] = {"alpha": self.alpha, "gamma": self.gamma,
                             "exploration": self.exploration, "schedule": self.schedule}
        strength = {"epsilon": "epsilon", "boltzmann": "temperature", "ucb": "c"}[self.exploration]
        p[strength] = getattr(self, strength)
        if self.schedule != "constant":
            p["epsilon_min"] = self.epsilon_min
            shape = {"exponential": "decay", "linear": "rate", "step": "k"}[self.schedule]
            p[shape] = getattr(self, shape)
        entry = BY_NAME.get(algorithm)
        for key in entry.params if entry is not None else ():
            p[PARAMS[key].field] = getattr(self, PARAMS[key].field)
        if self.init_value:
            p["init_value"] = self.init_value
        return p

    def schedule_start(self) -> tuple[str, float]:
        """The setting a schedule moves (the temperature for Boltzmann, else epsilon) and its
        start value."""
        name = "temperature" if self.exploration == "boltzmann" else "epsilon"
        return name, float(getattr(self, name))

    def schedule_for(self) -> Schedule:
        _, start = self.schedule_start()
        if self.schedule == "constant":
            return make_schedule("constant", start)
        return make_schedule(self.schedule, start, minimum=self.epsilon_min, rate=self.rate,
                             decay=self.decay, k=self.k)

    def make_agent(self, algorithm: str | Algorithm, n_states: int, n_actions: int) -> TDAgent:
        own = {p.field: getattr(self, p.field) for p in PARAMS.values()}
        return agents.make_agent(
            algorithm, n_states, n_actions, alpha=self.alpha, gamma=self.gamma,
            epsilon=self.epsilon, exploration=self.exploration, temperature=self.temperature,
            c=self.c, schedule=self.schedule_for(), init_value=self.init_value, **own)


if TYPE_CHECKING:
    AgentSettings = _Settings
else:
    AgentSettings = make_dataclass(
        "AgentSettings", [(p.field, Any, field(default=p.default)) for p in PARAMS.values()],
        bases=(_Settings,), frozen=True,
        namespace={"__module__": __name__, "__doc__": _Settings.__doc__})


@dataclass(frozen=True)
class AgentSpec:
    """One agent as written: its algorithm and the keys it sets (by key, checked)."""

    algorithm: str
    overrides: Mapping[str, Any] = field(default_factory=dict)
    """learning settings by key (``epsilon-min``), plus ``label`` and ``env``"""
    env_args: Mapping[str, Any] | None = None
    """constructor arguments for this agent's own env (scenario files only)"""
    file: str | None = None
    """a learner's own agent: ``PATH[:Class]`` of its Python file (the algorithm is then
    ``file``); loaded, and checked, when the spec is made"""
    step: str | None = None
    """a learner's own step: ``PATH[:name]`` of its Python file (the algorithm is then the
    one it is based on); loaded, and checked, when the spec is made"""

    def __post_init__(self) -> None:
        if self.step is not None:
            from tui.lab.own_step import load_step
            from tui.lab.sandbox import LearnerError

            try:
                object.__setattr__(self, "algorithm", load_step(self.step).based_on)
            except LearnerError as exc:
                raise SettingError("step", str(exc), sep=": ") from None
        if self.file is not None:
            from tui.lab.learner import LearnerError, info

            object.__setattr__(self, "algorithm", FILE)
            try:
                info(self.file)  # (loaded in a child process: nothing it does reaches here)
            except LearnerError as exc:
                raise SettingError("file", str(exc), sep=": ") from None
        try:
            name = FILE if self.file is not None else agents.resolve_agent_name(self.algorithm)
        except ValueError:
            raise SettingError("algorithm", f"{self.algorithm!r} is not an algorithm; valid: "
                               f"{', '.join(agents.agent_names())}"
                               + did_you_mean(self.algorithm, agents.agent_names()),
                               sep=": ") from None
        object.__setattr__(self, "algorithm", name)
        checked = {}
        for raw_key, value in self.overrides.items():
            key = normal_key(raw_key)
            if key not in SPEC_KEYS:
                raise SettingError(key, "is not a setting; valid: " + ", ".join(SPEC_KEYS)
                                   + did_you_mean(key, SPEC_KEYS), sep=" ")
            checked[key] = coerce(SPEC_KEYS[key], value)
        object.__setattr__(self, "overrides", checked)
        if self.env_args is not None and "env" not in checked:
            raise SettingError("env-args", "needs env: the shared env takes the shared env-args")


@dataclass(frozen=True)
class ResolvedAgent:
    """What one lane (app) or row (train) runs: an agent spec over the shared settings."""

    algorithm: str
    label: str
    env: str
    env_args: Mapping[str, Any]
    settings: AgentSettings
    file: str | None = None
    """a learner's own agent's ``PATH[:Class]`` (algorithm ``file``)"""
    compare: str | None = None
    """the algorithm a learner's agent is compared with, step by step (the first agent
    beside it of the chapter's algorithms whose update has its form)"""
    step: str | None = None
    """a learner's own step's ``PATH[:name]`` (algorithm: the one it is based on)"""

    def __post_init__(self) -> None:
        if self.algorithm == FILE and self.settings.alpha == "adaptive":
            raise SettingError("alpha", "your own agent takes a fixed alpha in (0, 1], not "
                               "'adaptive' (it is handed alpha as a number)", sep=": ")
        entry = BY_NAME.get(self.algorithm)
        if entry is not None and entry.fixed_alpha and self.settings.alpha == "adaptive":
            raise SettingError("alpha", f"{self.algorithm} takes a fixed alpha in (0, 1], not "
                               f"'adaptive' (a trace update moves every pair at once)",
                               sep=": ")
        if entry is not None and self.settings.planning_steps < entry.least_planning:
            raise SettingError("planning-steps", f"{self.algorithm} takes planning_steps of "
                               f"at least {entry.least_planning} (its real steps update "
                               f"nothing: every update is a planning one)", sep=": ")

    def make_agent(self, n_states: int, n_actions: int) -> TDAgent:
        if self.file is not None:
            from tui.lab.learner import learner_agent

            s = self.settings
            reference = None if self.compare is None else \
                s.make_agent(self.compare, n_states, n_actions)
            return learner_agent(self.file, n_states, n_actions, float(s.alpha), s.gamma,
                                 s.epsilon, n=s.n, compare_with=reference)
        if self.step is not None:
            from tui.lab.own_step import load_step

            return self.settings.make_agent(load_step(self.step).entry, n_states, n_actions)
        return self.settings.make_agent(self.algorithm, n_states, n_actions)

    def spec(self) -> dict[str, Any]:
        """Every setting by key, algorithm, label and env included: one [[agent]] table
        (or one JSON row) that reruns this agent on its own."""
        out: dict[str, Any] = {"algorithm": self.algorithm, "label": self.label, "env": self.env}
        if self.file is not None:
            out = {"file": self.file, "label": self.label, "env": self.env}
        if self.step is not None:
            out = {"step": self.step, "label": self.label, "env": self.env}
        if self.env_args:
            out["env-args"] = dict(self.env_args)
        out.update(self.settings.by_key())
        return out


#: the algorithm of a learner's own agent (``--agent file:PATH``)
FILE = "file"


def file_label(target: str) -> str:
    """A learner's agent's label: its class's name, and whose it is."""
    from tui.lab.learner import info

    return f"{info(target).name} (yours)"


def base_label(algorithm: str, settings: AgentSettings) -> str:
    """The algorithm's own name, with the settings its entry names it by (3-step SARSA,
    Dyna-Q (5 planning))."""
    return BY_NAME[algorithm].describe(settings.by_field())


def _named_by(algorithm: str) -> set[str]:
    """The keys the algorithm's label names (n in "3-step SARSA")."""
    entry = BY_NAME.get(algorithm)
    if entry is None:
        return set()
    return {key for key in entry.params if "{" + PARAMS[key].field in entry.label_format}


@dataclass(frozen=True)
class ExperimentConfig:
    """One experiment: the shared env and settings, and one spec per agent."""

    env: str = "cliff"
    """a name envs.make accepts (every agent's, unless its spec names its own)"""
    agents: tuple[AgentSpec, ...] = tuple(AgentSpec(a) for a in DEFAULT_AGENTS)
    shared: AgentSettings = field(default_factory=AgentSettings)
    """every agent's settings unless its spec says otherwise"""
    seed: int = 0
    """the one seed everything random is drawn from"""
    env_kwargs: Mapping[str, Any] = field(default_factory=dict)
    max_agents: int | None = APP_MAX_AGENTS
    """the app shows four at most; train takes any number (None)"""

    def __post_init__(self) -> None:
        specs = tuple(a if isinstance(a, AgentSpec) else AgentSpec(a) for a in self.agents)
        object.__setattr__(self, "agents", specs)
        if not specs:
            raise SettingError("agent", "no agent: give at least one", sep=": ")
        if self.max_agents is not None and len(specs) > self.max_agents:
            raise SettingError("agent", f"the app shows 1 to {self.max_agents} agents, "
                               f"got {len(specs)}", sep=": ")
        object.__setattr__(self, "seed", coerce(RUN_BY_KEY["seed"], self.seed))
        object.__setattr__(self, "env", coerce(RUN_BY_KEY["env"], self.env))
        self.resolved()  # (what no agent can run is refused here: traces with adaptive alpha)

    @property
    def algorithms(self) -> tuple[str, ...]:
        return tuple(a.algorithm for a in self.agents)

    def resolved(self) -> tuple[ResolvedAgent, ...]:
        """Each agent's complete settings, and a label no other agent has."""
        out = []
        for spec in self.agents:
            settings = AgentSettings.from_keys(spec.overrides, self.shared)
            env = spec.overrides.get("env", self.env)
            env_args = dict(spec.env_args or {}) if "env" in spec.overrides else dict(self.env_kwargs)
            label = spec.overrides.get("label") or self._default_label(spec, settings, env)
            out.append(ResolvedAgent(spec.algorithm, label, env, env_args, settings,
                                     spec.file, self._compare(spec), spec.step))
        return tuple(_unique_labels(out))

    def _compare(self, spec: AgentSpec) -> str | None:
        """For a learner's agent: the first agent beside it of the chapter's algorithms
        whose update() has its form (its steps are then checked against that one's)."""
        if spec.file is None:
            return None
        from tui.lab.learner import info

        style = info(spec.file).style
        return next((a.algorithm for a in self.agents if a.file is None and a.step is None
                     and _comparable(BY_NAME[a.algorithm]) and BY_NAME[a.algorithm].form == style),
                    None)

    def _default_label(self, spec: AgentSpec, settings: AgentSettings, env: str) -> str:
        """The algorithm's name plus what differs from the shared options."""
        shared = self.shared.by_key()
        mine = settings.by_key()
        named = _named_by(spec.algorithm)
        differs = [f"{key}={format_value(mine[key])}" for key in spec.overrides
                   if key in shared and mine[key] != shared[key] and key not in named]
        if env != self.env or spec.env_args:
            differs.append(f"env={env}")
        if spec.step is not None:
            from tui.lab.own_step import load_step

            name = load_step(spec.step).label
        else:
            name = file_label(spec.file) if spec.file is not None else \
                base_label(spec.algorithm, settings)
        return name + (" · " + ", ".join(differs) if differs else "")


def _comparable(entry: Algorithm) -> bool:
    """Whether the app can set our agent of ``entry`` beside a learner's and compare each
    update (its tables are all it keeps between steps, or its pending steps): not a traces
    or a planning method (``tabrl-tui check`` compares those, traces and model included)."""
    return not (entry.traces or entry.model)


def _unique_labels(resolved: Sequence[ResolvedAgent]) -> list[ResolvedAgent]:
    seen: dict[str, int] = {}
    out = []
    for agent in resolved:
        count = seen.get(agent.label, 0) + 1
        seen[agent.label] = count
        out.append(agent if count == 1 else replace(agent, label=f"{agent.label} #{count}"))
    return out

