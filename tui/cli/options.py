"""The options the app and ``train`` share, read once: flags, agent specs, scenario files,
presets. Everything is layered into a :class:`~tui.lab.scenario.Draft` (a preset or a scenario
file first, then the command line over it) and built into experiments; any bad value
ends the program with one line naming the flag, the agent spec or the file and place.
"""

from __future__ import annotations

import argparse
import itertools
import re
import sys
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any, NoReturn

from agents.algorithms import BY_NAME
from agents.params import PARAMS
from tui.lab.config import DEFAULT_AGENTS, AgentSettings, AgentSpec, ExperimentConfig, ResolvedAgent
from tui.lab.scenario import STUDY_KEYS, Draft, ScenarioError, load, preset_path
from tui.lab.settings import (
    AGENT_SETTINGS,
    RUN_BY_KEY,
    SPEC_KEYS,
    SettingError,
    coerce,
    did_you_mean,
    normal_key,
)

PROG = "tabrl-tui"


_NEGATIVE = re.compile(r"^-(\d|\.\d|inf\b|nan\b)", re.IGNORECASE)


class Parser(argparse.ArgumentParser):
    """argparse, with its errors as one line and status 2, and negative numbers read as
    values: ``--init-value -1e3`` and ``--alpha -0.1,0.5`` reach the range check (argparse
    took ``-1e3`` for an option and said "expected one argument")."""

    def error(self, message: str) -> NoReturn:
        fail(message, self.prog)

    def parse_known_args(self, args: Sequence[str] | None = None,  # type: ignore[override]
                         namespace: argparse.Namespace | None = None,
                         ) -> tuple[argparse.Namespace, list[str]]:
        given = list(sys.argv[1:] if args is None else args)
        actions = getattr(self, "_option_string_actions", {})
        joined: list[str] = []
        i = 0
        while i < len(given):
            token = given[i]
            action = actions.get(token)
            if action is not None and action.nargs is None and i + 1 < len(given) \
                    and _NEGATIVE.match(given[i + 1]):
                joined.append(f"{token}={given[i + 1]}")
                i += 2
                continue
            joined.append(token)
            i += 1
        return super().parse_known_args(joined, namespace)


def fail(message: str, prog: str = PROG) -> NoReturn:
    """One line naming what is wrong, and exit status 2."""
    sys.stderr.write(f"{prog}: error: {message}\n")
    raise SystemExit(2)


def _env_arg(text: str) -> tuple[str, object]:
    """KEY=VALUE for the env's constructor; VALUE is read as a bool, int, float or string."""
    key, sep, raw = text.partition("=")
    if not sep or not key.strip() or not key.strip().isidentifier():
        raise argparse.ArgumentTypeError(f"must be KEY=VALUE, got {text!r}")
    value: object = raw
    if raw.lower() in ("true", "false"):  # (yes/no, on/off: the env's boolean arguments
        value = raw.lower() == "true"     #  are read by envs.make, which knows which they are)
    else:
        for kind in (int, float):
            try:
                value = kind(raw)
                break
            except ValueError:
                continue
    return key.strip(), value


def add_experiment_options(parser: argparse.ArgumentParser, *, study: bool = False) -> None:
    """The options both commands take; with ``study`` every setting (and ``--env``) takes a
    comma-separated list. Defaults are None here: what nobody set comes from the scenario
    file, then from the settings table."""
    import agents
    import envs

    lists = " (a comma-separated list runs a study)" if study else ""
    g = parser.add_argument_group("experiment")
    g.add_argument("--scenario", metavar="FILE", help="a scenario TOML file (options given "
                   "here override it)")
    g.add_argument("--preset", metavar="NAME", help="a built-in scenario: tabrl-tui presets")
    g.add_argument("--print-scenario", action="store_true",
                   help="print the scenario this command line describes, as TOML, and exit")
    g.add_argument("--env", metavar="NAME",
                   help=f"an env: {', '.join(envs.ENVS)} or a Discrete gymnasium id "
                        f"(default: cliff){lists}")
    g.add_argument("--env-arg", action="append", type=_env_arg, metavar="KEY=VALUE",
                   dest="env_args", default=[],
                   help="repeatable: passed to the env, e.g. is_slippery=false")
    g.add_argument("--agent", action="append", metavar="NAME[:KEY=VALUE,...]", dest="agents",
                   help=f"repeatable: {', '.join(agents.agent_names())}, each with its own "
                        "settings (sarsa:alpha=0.1,label=slow); or your own class: "
                        "file:PATH[:Class][,KEY=VALUE...] (tabrl-tui new-agent starts one); "
                        "step:PATH[:name][,KEY=VALUE...], your own step, compiled "
                        "(tabrl-tui new-step starts one); "
                        "default: q-learning and sarsa")
    for setting in AGENT_SETTINGS:
        default = setting.default
        shown = f" (default {default})" if default not in (None, "") else ""
        g.add_argument(setting.flag, dest=setting.field, metavar=setting.key.upper().replace("-", "_"),
                       help=f"{setting.help}{shown}{lists}")
    g.add_argument("--seed", help="the one seed (default 0)")


def add_run_options(parser: argparse._ActionsContainer, keys: Sequence[str]) -> None:
    """The run settings one command takes (speed for the app; episodes ... for train)."""
    for key in keys:
        setting = RUN_BY_KEY[key]
        default = f" (default {setting.default})" if setting.default is not None else ""
        parser.add_argument(setting.flag, dest=setting.field,
                            metavar="NAME" if setting.kind == "text" else "N",
                            help=f"{setting.help.split(': ', 1)[-1]}{default}".replace("%", "%%"))


# -- from the command line to a draft -------------------------------------------------------
def read_draft(args: argparse.Namespace, *, study: bool, run_keys: Sequence[str],
               prog: str) -> Draft:
    """The preset or scenario file, then the command line over it."""
    if args.preset and args.scenario:
        fail("--preset and --scenario: give one of them", prog)
    try:
        if args.preset:
            draft = load(preset_path(args.preset), label=f"preset {args.preset}")
        elif args.scenario:
            draft = load(args.scenario)
        else:
            draft = Draft()
    except ScenarioError as exc:
        fail(str(exc), prog)
    draft.name = args.preset or (Path(args.scenario).stem if args.scenario else "")
    if draft.measures and not study:
        where = f"--preset {args.preset}" if args.preset else f"--scenario {args.scenario}"
        fail(f"{where}: its [[measure]] tables are for {PROG} train (a parameter study over "
             f"many runs), not the app: {PROG} train {where}", prog)
    if draft.predicts and not study:
        where = f"--preset {args.preset}" if args.preset else f"--scenario {args.scenario}"
        fail(f"{where}: its [[predict]] tables (a prediction study) run in {PROG} train; the "
             f"app shows control agents: {PROG} train {where}", prog)
    for setting in (RUN_BY_KEY["env"], *AGENT_SETTINGS):
        text = getattr(args, setting.field, None)
        if text is None:
            continue
        if not study and "," in text:
            fail(f"{setting.flag}: a comma-separated list runs a study, in {PROG} train", prog)
        try:
            values = [coerce(setting, t, from_text=True) for t in _split(text, study)]
        except SettingError as exc:
            fail(exc.named(setting.flag), prog)
        draft.set(setting.key, values, setting.flag)
    for key in ("seed", *run_keys):
        setting = RUN_BY_KEY[key]
        text = getattr(args, setting.field, None)
        if text is not None:
            try:
                draft.set(key, coerce(setting, text, from_text=True), setting.flag)
            except SettingError as exc:
                fail(exc.named(setting.flag), prog)
    if args.env_args:
        draft.env_args = {**draft.env_args, **dict(args.env_args)}
    if args.agents:
        draft.agents = [parse_agent(text, prog) for text in args.agents]
        draft.agent_origin = [f"--agent {text!r}" for text in args.agents]
    if draft.agents is None:
        draft.agents = [AgentSpec(name) for name in DEFAULT_AGENTS]
        draft.agent_origin = ["--agent"] * len(DEFAULT_AGENTS)
    return draft


def _split(text: str, study: bool) -> list[str]:
    parts = [p.strip() for p in text.split(",")] if study else [text]
    if not all(parts):
        raise SettingError("", f"has an empty value in {text!r}")
    return parts


def parse_agent(text: str, prog: str = PROG) -> AgentSpec:
    """``NAME[:KEY=VALUE[,KEY=VALUE...]]`` as an AgentSpec; a bad one ends the program with
    a line naming the spec, the key and what it takes."""
    where = f"--agent {text!r}"
    if text.startswith("file:"):  # a learner's own agent: file:PATH[:Class][,KEY=VALUE...]
        return _file_agent(text, where, prog)
    step = None
    if text.startswith("step:"):  # a learner's own step: step:PATH[:name][,KEY=VALUE...]
        step, comma, rest = text[len("step:"):].partition(",")
        if not step.strip():
            fail(f"{where}: step: needs a path, as in step:my_step.py[:name]", prog)
        text = "step:" + rest if comma else "step"
    name, colon, rest = text.partition(":")
    if colon and not rest.strip():
        fail(f"{where}: nothing after ':'; write NAME:KEY=VALUE", prog)
    overrides: dict[str, Any] = {}
    for item in (p.strip() for p in rest.split(",") if p.strip()):
        key, sep, value = item.partition("=")
        if not sep:
            fail(f"{where}: {item!r} is not KEY=VALUE (a list of values goes in the shared "
                 f"option, e.g. --alpha 0.1,0.5)", prog)
        key = normal_key(key)
        if key not in SPEC_KEYS:
            fail(f"{where}: unknown key {key!r}; valid: {', '.join(SPEC_KEYS)}"
                 + did_you_mean(key, SPEC_KEYS), prog)
        if key in overrides:
            fail(f"{where}: {key} is given twice; give it once", prog)
        try:
            overrides[key] = coerce(SPEC_KEYS[key], value, from_text=True)
        except SettingError as exc:
            fail(f"{where}: {exc}", prog)
    try:
        spec = AgentSpec(name.strip(), overrides, step=None if step is None else step.strip())
    except SettingError as exc:
        fail(f"{where}: {exc.detail if exc.key in ('algorithm', 'step') else exc}", prog)
    # (scenario files and lab files may name any setting for any agent: a lab file writes
    # every setting of every agent, and n waits there for a change of algorithm)
    entry = BY_NAME.get(spec.algorithm)
    for key in overrides:
        if key in PARAMS and entry is not None and not entry.takes(key):
            fail(f"{where}: {key} is {takers(key)}; {spec.algorithm} does not take it", prog)
    return spec


def takers(key: str) -> str:
    """Whose setting ``key`` is, as a refusal says it: "n-step SARSA's", "for sarsa-lambda,
    q-lambda and true-online-sarsa"."""
    from agents.algorithms import taking

    names = [a.name for a in taking(key)]
    if len(names) == 1:
        return f"{BY_NAME[names[0]].label}'s"
    return "for " + ", ".join(names[:-1]) + " and " + names[-1]


def _file_agent(text: str, where: str, prog: str) -> AgentSpec:
    target, _, rest = text[len("file:"):].partition(",")
    if not target.strip():
        fail(f"{where}: file: needs a path, as in file:my_agent.py[:Class]", prog)
    overrides: dict[str, Any] = {}
    for item in (p.strip() for p in rest.split(",") if p.strip()):
        key, sep, value = item.partition("=")
        key = normal_key(key)
        if not sep or key not in SPEC_KEYS:
            fail(f"{where}: {item!r} is not KEY=VALUE of a setting; valid keys: "
                 f"{', '.join(SPEC_KEYS)}", prog)
        try:
            overrides[key] = coerce(SPEC_KEYS[key], value, from_text=True)
        except SettingError as exc:
            fail(f"{where}: {exc}", prog)
    try:
        return AgentSpec("file", overrides, file=target.strip())
    except SettingError as exc:
        fail(f"{where}: {exc.detail}", prog)


# -- from a draft to experiments --------------------------------------------------------------
@dataclass(frozen=True)
class Study:
    """The experiments a draft describes: one per combination of listed values."""

    configs: list[tuple[dict[str, Any], ExperimentConfig]]
    """(the values of this combination by key, the experiment)"""
    varied: list[str]
    """the keys with more than one value"""
    draft: Draft


def build(draft: Draft, *, study: bool, prog: str,
          check_env: Callable[[ResolvedAgent], object] | None = None) -> Study:
    """Every combination of the draft's lists as an ExperimentConfig (one unless ``study``);
    ``check_env`` is called once per distinct env, its ValueError reported where that env
    was written."""
    lists = {key: draft.get(key) for key in STUDY_KEYS}
    varied = [key for key in STUDY_KEYS if len(lists[key]) > 1]
    if varied and not study:
        key = varied[0]
        fail(f"{draft.where(key)}: {key} has {len(lists[key])} values; a list runs a study, "
             f"in tabrl-tui train", prog)
    configs = []
    checked: set[tuple[str, str]] = set()
    for values in itertools.product(*(lists[k] for k in STUDY_KEYS)):
        combo = dict(zip(STUDY_KEYS, values, strict=True))
        shared = {k: v for k, v in combo.items() if k != "env"}
        _check_agents(draft, shared, prog)
        try:
            config = ExperimentConfig(
                env=combo["env"], agents=tuple(draft.agents or ()),
                shared=AgentSettings.from_keys(shared), seed=draft.get("seed"),
                env_kwargs=dict(draft.env_args), max_agents=None if study else 4)
        except SettingError as exc:
            where = draft.where(exc.key) if exc.key != "agent" else _agents_where(draft)
            fail(f"{where}: {exc.detail}" if exc.sep == ": " else exc.named(where), prog)
        if check_env is not None:
            for index, agent in enumerate(config.resolved()):
                made = (agent.env, repr(sorted(agent.env_args.items())))
                if made in checked:
                    continue
                checked.add(made)
                try:
                    check_env(agent)
                except ValueError as exc:
                    own = "env" in config.agents[index].overrides
                    where = draft.agent_origin[index] if own else draft.where("env")
                    fail(f"{where}: {exc}", prog)
        configs.append((combo, config))
    if not draft.predicts:  # (a prediction study's claims name its rows: tui.cli.predict)
        _check_claims(draft, configs, prog)
        _check_shared_flags(draft, configs, prog)
    return Study(configs, varied, draft)


def _check_shared_flags(draft: Draft, configs: list[tuple[dict[str, Any], ExperimentConfig]],
                        prog: str) -> None:
    """A shared setting given on the command line that no agent uses is refused (say
    ``--exploration ucb`` beside agents that are all your own classes, which choose their
    own actions): it would change nothing, and the row would not say so."""
    from tui.lab.settings import relevant

    for setting in AGENT_SETTINGS:
        flag = draft.origin.get(setting.key, "")
        if not flag.startswith("--"):
            continue
        users = [a for _, config in configs for spec, a in zip(config.agents, config.resolved(),
                                                              strict=True)
                 if setting.key not in spec.overrides]
        if not users:  # (every agent sets it itself)
            continue
        if not any(relevant(setting.key, a.algorithm, a.settings.exploration, a.settings.schedule)
                   for a in users):
            names = ", ".join(dict.fromkeys(a.label for a in users))
            fail(f"{flag}: no agent here uses {setting.key} ({names}): drop it", prog)


#: what a setting is for, as a refusal says it (the settings an exploration strategy or a
#: schedule uses); the algorithms' own settings are refused in parse_agent
_FOR = {"epsilon": "epsilon-greedy's (exploration=epsilon)",
        "temperature": "Boltzmann's (exploration=boltzmann)", "c": "UCB's (exploration=ucb)",
        "schedule": "for epsilon-greedy and Boltzmann (UCB has no schedule)",
        "epsilon-min": "a decaying schedule's floor (linear, exponential, step)",
        "decay": "the exponential schedule's", "rate": "the linear schedule's",
        "k": "the step schedule's"}


def _check_agents(draft: Draft, shared: dict[str, Any], prog: str) -> None:
    """Each agent over the shared settings, an error named where it was written: the agent
    spec for a setting it gives itself, else the shared flag or file. A setting an agent
    spec on the command line gives that the agent would not use is refused (a scenario or
    lab file lists every setting of an agent, used or not: it waits there for a change of
    algorithm); a learner's class is handed only what its constructor takes."""
    from tui.lab.config import FILE
    from tui.lab.settings import relevant

    try:
        base = AgentSettings.from_keys(shared)
    except SettingError:
        return  # (the shared settings' own error: build() reports it where it was written)
    for i, spec in enumerate(draft.agents or ()):
        origin = draft.agent_origin[i] if i < len(draft.agent_origin) else "--agent"
        try:
            settings = AgentSettings.from_keys(spec.overrides, base)
            ResolvedAgent(spec.algorithm, spec.algorithm, draft.get("env")[0], {}, settings,
                          spec.file)
        except SettingError as exc:
            own = exc.key in spec.overrides
            where = origin if own else draft.where(exc.key)
            fail(f"{where}: {exc.detail}" if exc.sep == ": " else exc.named(where), prog)
        if not origin.startswith("--agent"):
            continue
        if spec.algorithm == FILE:
            _check_learner_keys(spec, origin, prog)
            continue
        for key in spec.overrides:
            if key in _FOR and not relevant(key, spec.algorithm, settings.exploration,
                                            settings.schedule):
                how = f"explores with {settings.exploration}" if key in (
                    "epsilon", "temperature", "c", "schedule") else \
                    f"has the {settings.schedule} schedule"
                fail(f"{origin}: {key} is {_FOR[key]}; this agent {how}: drop {key}", prog)


def _check_learner_keys(spec: AgentSpec, origin: str, prog: str) -> None:
    """A learner's class is handed alpha, gamma, epsilon and n, each only if its
    constructor takes it."""
    from tui.lab.learner import PARAMS, info

    assert spec.file is not None
    loaded = info(spec.file)
    parameters, takes_any = loaded.params, loaded.takes_any
    handed = [k for k in ("alpha", "gamma", "epsilon", "n") if k in PARAMS]
    for key in spec.overrides:
        if key in ("label", "env"):
            continue
        if key not in handed:
            fail(f"{origin}: {key}: your class is handed {', '.join(handed[:-1])} and "
                 f"{handed[-1]} (what its constructor takes), not {key}: drop it", prog)
        if not takes_any and key not in parameters:
            fail(f"{origin}: {key}: {loaded.name}'s constructor takes no {key}: add it to "
                 f"__init__, or drop it", prog)


def _check_claims(draft: Draft, configs: list[tuple[dict[str, Any], ExperimentConfig]],
                  prog: str) -> None:
    """The [[check]] tables against the experiment: the agents they name are here, their
    windows fit in the episodes the file runs (given on the command line instead: not
    checked, the claim is the file's)."""
    from tui.lab.checks import PREDICTION_MEASURES, CheckError

    for i, check in enumerate(draft.checks, start=1):
        if check.measure in PREDICTION_MEASURES:
            fail(f"{draft.check_origin}: [[check]] {i}: measure {check.measure!r} is a "
                 f"prediction study's ([[predict]] tables); this experiment has none", prog)
    given = draft.origin.get("episodes", "")
    episodes = None if given.startswith("--") else draft.get("episodes")
    for _, config in configs[:1]:
        labels = [agent.label for agent in config.resolved()]
        for i, check in enumerate(draft.checks, start=1):
            try:
                check.against(labels, episodes, f"{draft.check_origin}: [[check]] {i}")
            except CheckError as exc:
                fail(str(exc), prog)


def _agents_where(draft: Draft) -> str:
    """The flag or the file the agents came from."""
    first = draft.agent_origin[0] if draft.agent_origin else "--agent"
    return "--agent" if first.startswith("--agent") else first.split(": [[agent]]")[0]


def print_scenario(draft: Draft) -> None:
    from tui.lab.scenario import dump

    sys.stdout.write(dump(draft))
