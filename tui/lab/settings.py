"""Every setting of an experiment, once: its key, its flag, its type, its range, its default.

The app's options, ``train``'s options, agent specs (``--agent sarsa:alpha=0.1``) and
scenario files all read values through :func:`coerce`, so a value is checked in one place
and a bad one is reported the same way wherever it was written. A key is the option's
name without its dashes (``epsilon-min``); the Python field is the same with underscores
(``epsilon_min``, as the agents' constructors name it too). :class:`~tui.lab.config.AgentSettings`
takes its defaults from this table.
"""

from __future__ import annotations

import difflib
import math
import numbers
from collections.abc import Iterable
from dataclasses import dataclass
from typing import Any

from agents.algorithms import BY_NAME, taking
from agents.params import PARAMS, Param
from agents.schedules import SCHEDULES

EPISODE_CAP = 100_000
"""the longest episode train runs and the app fast-forwards, unless told otherwise: an
unlucky agent on an env without a time limit can wander for millions of steps"""


class SettingError(ValueError):
    """A bad value: ``key`` names the setting, ``detail`` says what is wrong. Whoever
    reports it knows where the value was written (a flag, an agent spec, a file and place)
    and puts that in front."""

    def __init__(self, key: str, detail: str, sep: str = " ") -> None:
        super().__init__(f"{key}{sep}{detail}")
        self.key = key
        self.detail = detail
        self.sep = sep

    def named(self, name: str) -> str:
        """The message with ``name`` (a flag, or a key in its place) in front."""
        return f"{name}{self.sep}{self.detail}"


def did_you_mean(word: str, valid: Iterable[str]) -> str:
    """`` (did you mean 'x'?)`` for a near miss, else ''."""
    close = difflib.get_close_matches(word, list(valid), n=1, cutoff=0.6)
    return f" (did you mean {close[0]!r}?)" if close else ""


@dataclass(frozen=True)
class Range:
    """An interval of numbers; ``None`` for an open end at infinity."""

    low: float | None = None
    high: float | None = None
    low_open: bool = False
    high_open: bool = False

    def describe(self) -> str:
        lo = "-inf" if self.low is None else f"{self.low:g}"
        hi = "inf" if self.high is None else f"{self.high:g}"
        left = "(" if self.low_open or self.low is None else "["
        right = ")" if self.high_open or self.high is None else "]"
        return f"{left}{lo}, {hi}{right}"

    def contains(self, x: float) -> bool:
        if math.isnan(x) or (self.low is None and self.high is None and math.isinf(x)):
            return False
        if self.low is not None and not (x > self.low if self.low_open else x >= self.low):
            return False
        return self.high is None or (x < self.high if self.high_open else x <= self.high)


@dataclass(frozen=True)
class Setting:
    """One setting: how it is named, read and checked."""

    key: str
    """the name in agent specs and scenario files (the flag without its dashes)"""
    field: str
    """the attribute on AgentSettings / the argparse dest"""
    kind: str
    """real, int, alpha (a real or 'adaptive'), choice or text"""
    default: Any
    help: str
    range: Range | None = None
    choices: tuple[str, ...] = ()

    @property
    def flag(self) -> str:
        return f"--{self.key}"

    def describe(self) -> str:
        """The valid values, as an error message names them."""
        if self.kind == "alpha":
            return f"a number in {self.range.describe()} or 'adaptive'" if self.range else ""
        if self.kind == "choice":
            return "one of " + ", ".join(self.choices)
        if self.kind == "int":
            low = self.range.low if self.range else None
            high = self.range.high if self.range else None
            if low is not None and high is not None:
                return f"an integer in [{low:g}, {high:g}]"
            return f"an integer >= {low:g}" if low is not None else "an integer"
        if self.kind == "text":
            return "a non-empty string"
        return f"a number in {self.range.describe() if self.range else '(-inf, inf)'}"


def _real(low: float | None = None, high: float | None = None, **kw: bool) -> Range:
    return Range(low, high, **kw)


def _from_param(p: Param) -> Setting:
    """An algorithm's own setting (agents.params), as the table keeps every setting."""
    limits = None if p.kind == "choice" else Range(p.low, p.high, low_open=p.low_open)
    return Setting(p.key, p.field, p.kind, p.default, p.help, limits, p.choices)


#: the learning settings every agent has (shared defaults, overridden per agent)
AGENT_SETTINGS: tuple[Setting, ...] = (
    Setting("alpha", "alpha", "alpha", 0.5, "step size in (0, 1], or 'adaptive' for 1/(1+N(s,a))",
            _real(0.0, 1.0, low_open=True)),
    Setting("gamma", "gamma", "real", 1.0, "discount in [0, 1]", _real(0.0, 1.0)),
    Setting("epsilon", "epsilon", "real", 0.1,
            "epsilon-greedy's epsilon in [0, 1] (its schedule's start)", _real(0.0, 1.0)),
    Setting("exploration", "exploration", "choice", "epsilon", "how actions are chosen",
            choices=("epsilon", "boltzmann", "ucb")),
    Setting("temperature", "temperature", "real", 1.0,
            "Boltzmann temperature > 0 (its schedule's start)", _real(0.0, None, low_open=True)),
    Setting("c", "c", "real", 2.0, "UCB's exploration weight >= 0", _real(0.0, None)),
    Setting("schedule", "schedule", "choice", "constant",
            "how epsilon (or the temperature) changes per episode", choices=SCHEDULES),
    Setting("epsilon-min", "epsilon_min", "real", 0.01, "the floor of a decaying schedule",
            _real(0.0, 1.0)),
    Setting("decay", "decay", "real", 0.995, "exponential schedule: factor per episode",
            _real(0.0, 1.0, low_open=True)),
    Setting("rate", "rate", "real", 0.001, "linear schedule: decrease per episode",
            _real(0.0, None)),
    Setting("k", "k", "real", 100.0, "step schedule: start / (1 + t / k), k > 0",
            _real(0.0, None, low_open=True)),
    *(_from_param(p) for p in PARAMS.values()),  # (the algorithms' own: agents.params)
    Setting("init-value", "init_value", "real", 0.0,
            "initial Q values (optimistic if high), |value| <= 1e12", _real(-1e12, 1e12)),
)

#: the settings of the experiment as a whole
RUN_SETTINGS: tuple[Setting, ...] = (
    Setting("env", "env", "text", "cliff", "the env: a short name or a Discrete gymnasium id"),
    Setting("seed", "seed", "int", 0, "the one seed everything random is drawn from", Range(0.0)),
    Setting("speed", "speed", "int", 20, "app: steps per second, 1 to 1000", Range(1.0, 1000.0)),
    Setting("episodes", "episodes", "int", 500, "train: episodes per run", Range(1.0)),
    Setting("runs", "runs", "int", 100, "train: independent runs per agent", Range(1.0)),
    Setting("max-steps", "max_steps", "int", EPISODE_CAP,
            "train: cut episodes longer than this (as the app's fast-forward does)", Range(1.0)),
    Setting("average", "average", "int", 0,
            "app: runs of each agent averaged in the background, drawn with a 95% band "
            "beside the live curves (0: none; A toggles)", Range(0.0, 100_000.0)),
    Setting("metric", "metric", "text", "return",
            "the measure the curves show: return, length, episodes, cumulative-reward (the "
            "app's m cycles these); train also takes success, action-share:STATE:ACTION, "
            "value:STATE"),
)

#: keys of an agent spec beyond the learning settings
SPEC_ONLY: tuple[Setting, ...] = (
    Setting("label", "label", "text", None, "the name shown on panels, curves and rows"),
    Setting("env", "env", "text", None, "this agent's own env"),
)

BY_KEY: dict[str, Setting] = {s.key: s for s in AGENT_SETTINGS}
RUN_BY_KEY: dict[str, Setting] = {s.key: s for s in RUN_SETTINGS}
SPEC_KEYS: dict[str, Setting] = {**BY_KEY, **{s.key: s for s in SPEC_ONLY}}
FIELD_TO_KEY: dict[str, str] = {s.field: s.key for s in AGENT_SETTINGS}
BY_FIELD: dict[str, Setting] = {s.field: s for s in AGENT_SETTINGS}


def default(field: str) -> Any:
    """The default of the learning setting whose field is ``field``."""
    return BY_FIELD[field].default


def normal_key(key: str) -> str:
    """``epsilon_min`` and ``Epsilon-Min`` are ``epsilon-min``."""
    return key.strip().lower().replace("_", "-")


def coerce(setting: Setting, value: Any, *, from_text: bool = False) -> Any:
    """``value`` checked (and, from the command line, parsed) for ``setting``.

    Raises SettingError(key, 'must be ..., got ...')."""
    key, kind = setting.key, setting.kind
    if from_text:
        value = _parse(setting, str(value))
    if kind == "choice":
        if not isinstance(value, str):
            raise SettingError(key, f"must be {setting.describe()}, got {value!r}")
        word = value.strip().lower()
        if word not in setting.choices:
            raise SettingError(key, f"must be {setting.describe()}, got {value!r}"
                                    + did_you_mean(word, setting.choices))
        return word
    if kind == "text":
        if not isinstance(value, str) or not value.strip():
            raise SettingError(key, f"must be {setting.describe()}, got {value!r}")
        return value.strip()
    if kind == "alpha" and isinstance(value, str):
        if value.strip().lower() == "adaptive":
            return "adaptive"
        raise SettingError(key, f"must be {setting.describe()}, got {value!r}")
    if kind == "int":
        if isinstance(value, bool) or not isinstance(value, numbers.Integral):
            raise SettingError(key, f"must be {setting.describe()}, got {value!r}")
        rng = setting.range
        if rng is not None and not rng.contains(float(value)):
            what = f"an integer in {rng.describe()}" if rng.high is not None else setting.describe()
            raise SettingError(key, f"must be {what}, got {value!r}")
        return int(value)
    if isinstance(value, bool) or not isinstance(value, numbers.Real):
        raise SettingError(key, f"must be {setting.describe()}, got {value!r}")
    x = float(value)
    rng = setting.range or Range()
    if not rng.contains(x):
        extra = " or 'adaptive'" if kind == "alpha" else ""
        raise SettingError(key, f"must be in {rng.describe()}{extra}, got {value!r}")
    return x


def _parse(setting: Setting, text: str) -> Any:
    """A command-line string as the setting's type (checked afterwards by coerce)."""
    text = text.strip()
    if setting.kind in ("choice", "text"):
        return text
    if setting.kind == "alpha" and text.lower() == "adaptive":
        return "adaptive"
    try:
        return int(text) if setting.kind == "int" else float(text)
    except ValueError:
        raise SettingError(setting.key, f"must be {setting.describe()}, got {text!r}") from None


def format_value(value: Any) -> str:
    """A setting's value as a person writes it: 0.5, 1, linear, adaptive."""
    if isinstance(value, float):
        return f"{value:g}"
    return str(value)


def relevant(key: str, algorithm: str, exploration: str, schedule: str) -> bool:
    """Whether setting ``key`` does anything for an agent of that algorithm, exploration
    strategy and schedule (the settings form shows only those; the others keep their
    values, unused)."""
    if algorithm == "file":  # a learner's own class is handed these, and only these
        return key in ("alpha", "gamma", "epsilon", "n")
    if key == "epsilon":
        return exploration == "epsilon"
    if key == "temperature":
        return exploration == "boltzmann"
    if key == "c":
        return exploration == "ucb"
    if key == "schedule":
        return exploration != "ucb"
    if key in ("epsilon-min", "decay", "rate", "k"):
        wanted = {"epsilon-min": ("linear", "exponential", "step"), "decay": ("exponential",),
                  "rate": ("linear",), "k": ("step",)}[key]
        return exploration != "ucb" and schedule in wanted
    if key in PARAMS:  # an algorithm's own setting: its entry says whether it takes it
        return algorithm in BY_NAME and BY_NAME[algorithm].takes(key)
    return True


#: the agents that plan with a learned model (planning-steps)
PLANNERS = tuple(a.name for a in taking("planning-steps"))
#: the agents with eligibility traces (lambda)
TRACE_AGENTS = tuple(a.name for a in taking("lambda"))
