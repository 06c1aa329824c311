"""Scenario files: an experiment written down as TOML, and the presets shipped as such files.

A scenario holds ``env``, ``env-args``, ``seed``, ``speed`` (the app), ``episodes``,
``runs`` and ``max-steps`` (``train``), the shared settings by key, and one ``[[agent]]``
table per agent with the keys of an agent spec (``algorithm`` first). In ``train`` a
shared setting (and ``env``) may be a list: a parameter study over its values. A scenario
for ``train`` alone may also hold ``[[measure]]`` tables (``name``, ``runs``, ``episodes``):
each is a performance measure, the mean return over every episode of every run at that
size, reported for each agent and setting and drawn against the studied setting (the
book's parameter studies, Figure 6.3).

:func:`load` reads a file into a :class:`Draft` (every value checked, every error one line
naming the file and the place); :func:`dump` writes a draft back as TOML.
"""

from __future__ import annotations

import json
import math
import re
import sys
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from tui.lab.checks import Check, CheckError
from tui.lab.config import AgentSpec
from tui.lab.settings import (
    AGENT_SETTINGS,
    BY_KEY,
    RUN_BY_KEY,
    RUN_SETTINGS,
    SPEC_KEYS,
    SettingError,
    coerce,
    did_you_mean,
)

if sys.version_info >= (3, 11):
    import tomllib
else:  # pragma: no cover - Python 3.10
    import tomli as tomllib

PRESET_DIR = Path(__file__).with_name("presets")
#: the presets, in the order `tabrl-tui presets` lists them (the folder's ORDER file)
PRESETS = tuple(line.strip() for line in (PRESET_DIR / "ORDER").read_text("utf-8").splitlines()
                if line.strip() and not line.startswith("#"))
#: presets for `tabrl-tui train` alone (parameter studies over many runs)
TRAIN_ONLY = ("sweeping", "figure-6.3", "random-walk", "batch-walk", "n-step-walk",
              "lambda-return-walk", "lambda-walk", "true-online-walk")
#: keys that may hold a list of values (a study, in train)
STUDY_KEYS = ("env", *(s.key for s in AGENT_SETTINGS))
TOP_KEYS = ("description", "figure-from", "figure-to", "env-args", "agent", "measure", "predict",
            "check", *RUN_BY_KEY, *BY_KEY)
MEASURE_KEYS = ("name", "runs", "episodes", "until", "within")
#: the keys a [[measure]] must have (until and within are optional)
MEASURE_REQUIRED = ("name", "runs", "episodes")
#: what a measure may run until (instead of a fixed number of episodes)
UNTIL = ("near-optimal",)
#: a measure's runs x episodes may not exceed this (the engine keeps every return in memory)
MAX_MEASURE_EPISODES = 10_000_000
AGENT_KEYS = ("algorithm", "file", "step", "env-args", *SPEC_KEYS)


class ScenarioError(ValueError):
    """A scenario that cannot be used; the message is the whole line to show."""


class UntrustedFile(ScenarioError):
    """A scenario read from a data file names a learner's Python file (``target``): it is
    never run from there."""

    def __init__(self, target: str, kind: str = "file") -> None:
        super().__init__(f"this lab names a Python file ({target}); open it with --agent "
                         f"{kind}:{target} if you trust it")
        self.target = target


@dataclass(frozen=True)
class Measure:
    """A performance measure of a parameter study: the mean return over all ``episodes``
    of ``runs`` independent runs (Figure 6.3's interim: 50,000 runs of 100 episodes); or,
    with ``until = "near-optimal"``, the mean number of updates each run made until its
    greedy path from the start was within ``within`` of the shortest (Example 8.4), at
    most ``episodes`` episodes a run."""

    name: str
    runs: int
    episodes: int
    until: str = ""
    within: float = 0.2

    @property
    def unit(self) -> str:
        return "updates" if self.until else "return"

    def describe(self) -> str:
        """What the measure is, in a table's title."""
        if self.until:
            return (f"{self.name}: updates until the greedy path is within "
                    f"{self.within:.0%} of the shortest, over {self.runs:,} runs "
                    f"(at most {self.episodes:,} episodes)")
        return f"{self.name}: mean return over {self.runs:,} runs × {self.episodes:,} episodes"


@dataclass
class Draft:
    """An experiment as written, before it is built: values by key, with where each came
    from, so that an error names the flag or the file (and the ``[[agent]]``) to fix."""

    values: dict[str, Any] = field(default_factory=dict)
    """run settings and shared settings by key; study keys hold lists"""
    origin: dict[str, str] = field(default_factory=dict)
    """key -> the flag (``--alpha``) or the file it was set by"""
    env_args: dict[str, Any] = field(default_factory=dict)
    """constructor arguments of the shared env (a bad one is reported at ``env``)"""
    agents: list[AgentSpec] | None = None
    agent_origin: list[str] = field(default_factory=list)
    """per agent: ``--agent 'sarsa:alpha=0.1'`` or ``FILE: [[agent]] 2``"""
    description: str = ""
    measures: list[Measure] = field(default_factory=list)
    """the ``[[measure]]`` tables (train alone)"""
    name: str = ""
    """the preset's name or the scenario file's stem ("" when neither was given)"""
    checks: tuple[Check, ...] = ()
    """the ``[[check]]`` tables: the claim, as the app checks it"""
    check_origin: str = ""
    """the file the checks came from (their errors name it)"""
    comment: str = ""
    """the file's opening comment (what it is about, what to watch for, its claim)"""
    figure_from: int = 1
    """the first episode the averaged figure shows (Figure 8.2: 2)"""
    figure_to: int = 0
    """the last episode (or time step) it shows (0: all of them)"""
    predicts: list[dict[str, Any]] = field(default_factory=list)
    """the ``[[predict]]`` tables (a prediction study, train alone: tui.lab.predict)"""

    def set(self, key: str, value: Any, origin: str) -> None:
        self.values[key] = value
        self.origin[key] = origin

    def get(self, key: str) -> Any:
        """A run or shared setting as written, else its default from the settings table
        (a one-value list for the keys a study may list)."""
        if key in self.values:
            return self.values[key]
        default = (RUN_BY_KEY.get(key) or BY_KEY[key]).default
        return [default] if key in STUDY_KEYS else default

    def where(self, key: str) -> str:
        """Where a shared value was written: its flag when nobody wrote it."""
        return self.origin.get(key, f"--{key}")


def preset_path(name: str) -> Path:
    """The file of a built-in preset, or ScenarioError naming the valid ones."""
    if name not in PRESETS:
        raise ScenarioError(f"--preset: unknown preset {name!r}; valid: {', '.join(PRESETS)}"
                            + did_you_mean(name, PRESETS))
    return PRESET_DIR / f"{name}.toml"


def presets() -> dict[str, str]:
    """Each preset's one-line description."""
    out = {}
    for name in PRESETS:
        data = tomllib.loads(preset_path(name).read_text(encoding="utf-8"))
        out[name] = str(data.get("description", ""))
    return out


@dataclass(frozen=True)
class About:
    """What an experiment is about, as its file's opening comment and description say."""

    name: str = ""
    """the preset's name, or the scenario file's stem"""
    description: str = ""
    story: str = ""
    """the opening comment, before its "Watch for:" and "Claim" paragraphs"""
    watch: str = ""
    claim: str = ""
    metric: str = "return"
    """the measure it is about (its ``metric``)"""
    episodes: int = 500
    """how many episodes its averaged curves cover (the file's ``episodes``)"""
    average: int = 0
    """how many runs the app averages (the file's ``average``; 0: none)"""
    checks: tuple[Check, ...] = ()
    """the claim, as the app checks it on its average (the file's [[check]] tables)"""
    path: str = ""
    """the scenario file it came from ("" for a preset, or nothing)"""
    figure_from: int = 1
    """the first episode its averaged figure shows (the file's ``figure-from``)"""
    figure_to: int = 0
    """the last episode or time step it shows (``figure-to``; 0: all)"""

    @property
    def opened_with(self) -> str:
        """The options that open it again: ``--preset NAME`` or ``--scenario PATH``."""
        if self.path:
            return f"--scenario {self.path}"
        return f"--preset {self.name}" if self.name else ""

    @property
    def title(self) -> str:
        """The description without its settings ("Example 6.5: SARSA on the Windy
        Gridworld"), cut at a word to at most TITLE_WIDTH characters."""
        text = re.split(r",\s*(?:alpha|gamma|epsilon)\b", self.description)[0].strip()
        if len(text) <= TITLE_WIDTH:
            return text
        return text[:TITLE_WIDTH - 1].rsplit(" ", 1)[0].rstrip(",;:") + "…"


TITLE_WIDTH = 60


WATCH, CLAIM = "Watch for:", "Claim"


def about(path: str | Path, name: str = "", *, preset: bool = True) -> About:
    """The opening comment of a scenario file, in its parts; an empty About for a file that
    cannot be read (loading it reports that). ``preset``: ``name`` is a preset's (else
    the file is a person's scenario, opened again with ``--scenario PATH``)."""
    try:
        text = Path(path).read_text(encoding="utf-8-sig")
        data = parse_toml(text, str(path))
        description = str(data.get("description", ""))
        metric = str(data.get("metric", "return"))
        episodes = data.get("episodes", About.episodes)
        average = data.get("average", 0)
        if not isinstance(episodes, int) or not isinstance(average, int):
            episodes, average = About.episodes, 0  # (loading the file says what is wrong)
        checks = _checks(data.get("check", []), str(path), _point_names(data))
        figure_from, figure_to = data.get("figure-from", 1), data.get("figure-to", 0)
        if not isinstance(figure_from, int) or isinstance(figure_from, bool):
            figure_from = 1
        if not isinstance(figure_to, int) or isinstance(figure_to, bool):
            figure_to = 0
    except (OSError, UnicodeDecodeError, ScenarioError):
        return About(name)
    lines = []
    for line in text.splitlines():
        if not line.startswith("#"):
            break
        lines.append(line[1:].strip())
    parts: dict[str, list[str]] = {"story": [], "watch": [], "claim": []}
    part = "story"
    for line in lines:
        if line.startswith(WATCH):
            part, line = "watch", line[len(WATCH):].strip()
        elif line.startswith(CLAIM):
            part, line = "claim", line.split(":", 1)[-1].strip()
        parts[part].append(line)
    joined = {key: " ".join(x for x in value if x) for key, value in parts.items()}
    return About(name, description, joined["story"], joined["watch"], joined["claim"], metric,
                 episodes, average, checks, "" if preset else str(path), figure_from,
                 figure_to)


def load(path: str | Path, draft: Draft | None = None, *, label: str | None = None) -> Draft:
    """Read a scenario file into ``draft`` (a new one by default); ScenarioError on any
    problem, naming the file (``label``, if given, instead of its path)."""
    path = Path(path)
    name = label or str(path)
    if path.exists() and not path.is_dir() and not path.is_file():
        raise ScenarioError(f"--scenario: {name} is not a regular file")  # (a FIFO would block)
    try:
        text = path.read_text(encoding="utf-8-sig")  # (a byte-order mark is read, not parsed)
    except FileNotFoundError:
        raise ScenarioError(f"--scenario: {name}: no such file") from None
    except IsADirectoryError:
        raise ScenarioError(f"--scenario: {name} is a directory") from None
    except (OSError, UnicodeDecodeError) as exc:
        raise ScenarioError(f"--scenario: cannot read {name}: {exc}") from None
    draft = from_mapping(parse_toml(text, name), name, draft, folder=path.parent)
    draft.comment = opening_comment(text)
    return draft


def opening_comment(text: str) -> str:
    """A TOML file's opening comment lines, as written (without the ``#``'s)."""
    lines = []
    for line in text.splitlines():
        if not line.startswith("#"):
            break
        lines.append(line[1:].removeprefix(" "))
    return "\n".join(lines)


def parse_toml(text: str, name: str) -> dict[str, Any]:
    """TOML text as a table; ScenarioError naming ``name`` for text that is not TOML, or is
    nested deeper than Python's parser goes (a crafted file, thousands of brackets deep)."""
    try:
        return tomllib.loads(text)
    except tomllib.TOMLDecodeError as exc:
        raise ScenarioError(f"{name}: not valid TOML: {exc}") from None
    except RecursionError:
        raise ScenarioError(f"{name}: not valid TOML here: nested too deep to read") from None


def from_mapping(data: dict[str, Any], name: str, draft: Draft | None = None, *,
                 trusted: bool = True, folder: Path | None = None) -> Draft:
    """A parsed scenario into ``draft``, every key and value checked. ``trusted``: the
    person at the machine named it (``--scenario``, a preset); a scenario that came inside
    a data file (a lab file's) is not, and an agent of a learner's Python file in it is
    refused before anything of that file is read: loading data never runs code.
    ``folder``: the scenario file's, where the maps (``map:PATH``) and learners' files it
    names are found (None: where the command runs)."""
    draft = draft if draft is not None else Draft()
    for key, value in data.items():
        if key not in TOP_KEYS:
            kind = "table" if isinstance(value, dict) else "key"
            shown = f"[{key}]" if kind == "table" else repr(key)
            raise ScenarioError(f"{name}: unknown {kind} {shown}" + did_you_mean(key, TOP_KEYS))
        if key == "description":
            if not isinstance(value, str):
                raise ScenarioError(f"{name}: description must be a string, got {value!r}")
            draft.description = value
        elif key in ("figure-from", "figure-to"):
            if isinstance(value, bool) or not isinstance(value, int) or value < 1:
                raise ScenarioError(f"{name}: {key} must be an episode (or time step) "
                                    f"number >= 1, got {value!r}")
            setattr(draft, key.replace("-", "_"), value)
        elif key == "env-args":
            draft.env_args = {**draft.env_args, **_env_args(value, name)}
        elif key == "agent":
            draft.agents, draft.agent_origin = _agents(value, name, trusted, folder)
        elif key == "measure":
            draft.measures = _measures(value, name)
        elif key == "predict":
            from tui.lab.predict import PredictError, rows_of

            try:
                rows_of(value, name)
            except PredictError as exc:
                raise ScenarioError(str(exc)) from None
            draft.predicts = [dict(table) for table in value]
        elif key == "check":  # (the app checks them on its average: see about())
            draft.checks, draft.check_origin = _checks(value, name, _point_names(data)), name
        else:
            value = _value(key, value, name)
            if key == "env":
                value = [beside(env, folder) for env in value]
            draft.set(key, value, name)
    return draft


def beside(env: str, folder: Path | None) -> str:
    """A map a scenario names (``map:PATH``), found beside the scenario file: a relative
    PATH is the scenario's folder's. Any other env as it is."""
    if folder is None or not env.startswith("map:"):
        return env
    path = Path(env[len("map:"):])
    return env if path.is_absolute() or not str(path) else f"map:{folder / path}"


def _point_names(data: dict[str, Any]) -> tuple[str, ...]:
    """The names of a file's [[measure]] tables (a check naming one checks its points)."""
    if "predict" in data:  # (a prediction study's checks read its rms: tui.lab.predict)
        return ()
    tables = data.get("measure", [])
    return tuple(t["name"].strip() for t in tables if isinstance(t, dict)
                 and isinstance(t.get("name"), str)) if isinstance(tables, list) else ()


def _checks(value: Any, name: str, points: tuple[str, ...] = ()) -> tuple[Check, ...]:
    """The [[check]] tables (ScenarioError naming the table for a bad one)."""
    tables = value if isinstance(value, list) else [value]
    try:
        return tuple(Check.of(table, f"{name}: [[check]] {i}", points) for i, table in
                     enumerate(tables, 1))
    except CheckError as exc:
        raise ScenarioError(str(exc)) from None


def _value(key: str, value: Any, name: str) -> Any:
    setting = RUN_BY_KEY.get(key) or BY_KEY[key]
    try:
        if key in STUDY_KEYS:
            items = value if isinstance(value, list) else [value]
            if not items:
                raise SettingError(key, "is an empty list")
            return [coerce(setting, v) for v in items]
        return coerce(setting, value)
    except SettingError as exc:
        raise ScenarioError(f"{name}: {exc}") from None


def _env_args(value: Any, where: str) -> dict[str, Any]:
    if not isinstance(value, dict):
        raise ScenarioError(f"{where}: env-args must be a table of constructor arguments, "
                            f"got {value!r}")
    for k, v in value.items():
        if isinstance(v, dict | list):
            raise ScenarioError(f"{where}: env-args.{k} must be a number, string or boolean")
    return dict(value)


def _measures(value: Any, name: str) -> list[Measure]:
    if not isinstance(value, list) or not value or not all(isinstance(t, dict) for t in value):
        raise ScenarioError(f"{name}: measure must be an array of tables: write [[measure]]")
    out: list[Measure] = []
    for i, table in enumerate(value, start=1):
        where = f"{name}: [[measure]] {i}"
        for key in table:
            if key not in MEASURE_KEYS:
                raise ScenarioError(f"{where}: unknown key {key!r}"
                                    + did_you_mean(key, MEASURE_KEYS))
        for key in MEASURE_REQUIRED:
            if key not in table:
                raise ScenarioError(f"{where}: {key} is missing")
        label = table["name"]
        if not isinstance(label, str) or not label.strip():
            raise ScenarioError(f"{where}: name must be a non-empty string, got {label!r}")
        sizes = []
        for key in ("runs", "episodes"):
            v = table[key]
            if isinstance(v, bool) or not isinstance(v, int) or v < 1:
                raise ScenarioError(f"{where}: {key} must be an integer >= 1, got {v!r}")
            sizes.append(v)
        if sizes[0] * sizes[1] > MAX_MEASURE_EPISODES:
            raise ScenarioError(f"{where}: runs x episodes must be at most "
                                f"{MAX_MEASURE_EPISODES:,}, got {sizes[0] * sizes[1]:,}")
        if any(m.name == label for m in out):
            raise ScenarioError(f"{where}: a second measure named {label!r}")
        until = table.get("until", "")
        if until and until not in UNTIL:
            raise ScenarioError(f"{where}: until takes {', '.join(UNTIL)}, got {until!r}")
        within = table.get("within", 0.2)
        if "within" in table and not until:
            raise ScenarioError(f"{where}: within belongs to a measure with until")
        if isinstance(within, bool) or not isinstance(within, int | float) \
                or not 0 <= within <= 10:
            raise ScenarioError(f"{where}: within must be a number from 0 to 10 (0.2: 20% "
                                f"above the shortest path), got {within!r}")
        out.append(Measure(label.strip(), sizes[0], sizes[1], str(until), float(within)))
    return out


def _agents(value: Any, name: str, trusted: bool = True,
            folder: Path | None = None) -> tuple[list[AgentSpec], list[str]]:
    if not isinstance(value, list) or not all(isinstance(t, dict) for t in value):
        raise ScenarioError(f"{name}: agent must be an array of tables: write [[agent]]")
    if not value:
        raise ScenarioError(f"{name}: no agent: write at least one [[agent]] table")
    specs, origins = [], []
    for i, table in enumerate(value, start=1):
        where = f"{name}: [[agent]] {i}"
        table = dict(table)
        for key in table:
            if key not in AGENT_KEYS:
                raise ScenarioError(f"{where}: unknown key {key!r}" + did_you_mean(key, AGENT_KEYS))
        file = table.pop("file", None)
        if file is not None:  # a learner's own agent (the scenario's reader named the file)
            if "algorithm" in table:
                raise ScenarioError(f"{where}: give algorithm or file, not both")
            if not isinstance(file, str) or not file.strip():
                raise ScenarioError(f"{where}: file must be a path, as in \"my_agent.py\" or "
                                    f"\"my_agent.py:MyAgent\"")
            if not trusted:
                raise UntrustedFile(file.strip())
            file = _relative_to(file.strip(), folder)
            table["algorithm"] = "file"
        step = table.pop("step", None)
        if step is not None:  # a learner's own step (the scenario's reader named the file)
            if "algorithm" in table or file is not None:
                raise ScenarioError(f"{where}: give algorithm, file or step, one of them")
            if not isinstance(step, str) or not step.strip():
                raise ScenarioError(f"{where}: step must be a path, as in \"my_step.py\" or "
                                    f"\"my_step.py:my_step\"")
            if not trusted:
                raise UntrustedFile(step.strip(), "step")
            step = _relative_to(step.strip(), folder)
            table["algorithm"] = "step"
        if "algorithm" not in table:
            raise ScenarioError(f"{where}: algorithm is missing (q-learning, sarsa, ...)")
        algorithm = table.pop("algorithm")
        env_args = _env_args(table.pop("env-args"), where) if "env-args" in table else None
        if isinstance(table.get("env"), str):
            table["env"] = beside(table["env"], folder)
        for key, v in table.items():
            if isinstance(v, list):
                raise ScenarioError(f"{where}: {key} must be one value; a list runs a study "
                                    f"in the shared settings")
        try:
            specs.append(AgentSpec(str(algorithm), table, env_args, file=file, step=step))
        except SettingError as exc:
            detail = exc.detail if exc.key in ("algorithm", "file", "step") else str(exc)
            raise ScenarioError(f"{where}: {detail}") from None
        origins.append(where)
    return specs, origins


def _relative_to(target: str, folder: Path | None) -> str:
    """A learner's file named in a scenario, found beside the scenario file."""
    from tui.lab.learner import split_target

    path, cls = split_target(target)
    if not path.is_absolute() and folder is not None:
        path = folder / path
    return str(path) + ("" if cls is None else f":{cls}")


# -- writing ------------------------------------------------------------------------------
def toml_value(value: Any) -> str:
    """One value as TOML (strings, numbers, booleans, lists and inline tables)."""
    if isinstance(value, bool):
        return "true" if value else "false"
    if isinstance(value, int):
        return str(value)
    if isinstance(value, float):
        if math.isnan(value):
            return "nan"
        if math.isinf(value):
            return "inf" if value > 0 else "-inf"
        return repr(value)
    if isinstance(value, str):
        return json.dumps(value, ensure_ascii=False)
    if isinstance(value, list | tuple):
        return "[" + ", ".join(toml_value(v) for v in value) + "]"
    if isinstance(value, dict):
        return "{ " + ", ".join(f"{_toml_key(k)} = {toml_value(v)}" for k, v in value.items()) + " }"
    raise TypeError(f"cannot write {value!r} as TOML")


def _toml_key(key: str) -> str:
    bare = key.replace("-", "").replace("_", "").isalnum() and key.isascii()
    return key if bare else json.dumps(key)


def dump(draft: Draft) -> str:
    """The draft as a scenario file: every run and shared setting, then the agents."""
    lines = [f"# {line}".rstrip() for line in draft.comment.splitlines()]
    if lines:  # (the opening comment is what the experiment says of itself: about())
        lines.append("")
    lines += ["# A tabrl scenario: tabrl-tui --scenario FILE, or tabrl-tui train --scenario FILE.",
              "# Options on the command line override what is written here."]
    if draft.description:
        lines.append(f"description = {toml_value(draft.description)}")
    if draft.figure_from != 1:
        lines.append(f"figure-from = {draft.figure_from}")
    if draft.figure_to:
        lines.append(f"figure-to = {draft.figure_to}")
    for setting in RUN_SETTINGS:
        value = draft.get(setting.key)
        if value is None or (draft.measures and setting.key in ("runs", "episodes")):
            continue  # [[measure]] tables set their own runs and episodes
        lines.append(f"{setting.key} = {toml_value(_scalar(setting.key, value))}")
    lines.append("")
    lines.append("# the shared settings: every agent's, unless its [[agent]] table says otherwise")
    for setting in AGENT_SETTINGS:
        value = draft.get(setting.key)
        lines.append(f"{setting.key} = {toml_value(_scalar(setting.key, value))}")
    if draft.env_args:
        lines += ["", "[env-args]"]
        lines += [f"{_toml_key(k)} = {toml_value(v)}" for k, v in draft.env_args.items()]
    for spec in draft.agents or []:
        lines += ["", "[[agent]]", f"file = {toml_value(spec.file)}" if spec.file is not None
                  else f"step = {toml_value(spec.step)}" if spec.step is not None
                  else f"algorithm = {toml_value(spec.algorithm)}"]
        lines += [f"{k} = {toml_value(v)}" for k, v in spec.overrides.items()]
        if spec.env_args is not None:
            lines.append(f"env-args = {toml_value(dict(spec.env_args))}")
    for table in draft.predicts:
        lines += ["", "[[predict]]"] + [f"{k} = {toml_value(v)}" for k, v in table.items()]
    for measure in draft.measures:
        lines += ["", "[[measure]]", f"name = {toml_value(measure.name)}",
                  f"runs = {measure.runs}", f"episodes = {measure.episodes}"]
        if measure.until:
            lines += [f"until = {toml_value(measure.until)}", f"within = {measure.within!r}"]
    if draft.checks:
        lines += ["", "# the claim, as the app checks it on its averaged curves (A)"]
    for check in draft.checks:
        lines += ["", "[[check]]"]
        lines += [f"{k} = {toml_value(v)}" for k, v in check.table().items()]
    return "\n".join(lines) + "\n"


def _scalar(key: str, value: Any) -> Any:
    """A one-value list is written as the value itself."""
    if key in STUDY_KEYS and isinstance(value, list) and len(value) == 1:
        return value[0]
    return value
