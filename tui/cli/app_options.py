"""The app's options, which the app and ``serve`` both take, and what they build."""

from __future__ import annotations

import argparse
from pathlib import Path
from typing import TYPE_CHECKING

from tui.cli.options import PROG, Parser, add_experiment_options, add_run_options, build, fail, read_draft
from tui.lab.config import ExperimentConfig, ResolvedAgent
from tui.lab.scenario import About

if TYPE_CHECKING:
    from tui.lab.simulation import Simulation

APP_RUN_KEYS = ("speed", "metric", "average")


def build_parser() -> argparse.ArgumentParser:
    from tui import __version__

    parser = Parser(
        prog=PROG,
        description="A terminal lab for tabular reinforcement learning: agents learn side by "
                    "side on a grid world, step by step under the keyboard.",
        epilog="headless experiments: tabrl-tui train --help; the chapter's experiments: "
               "tabrl-tui presets; in web browsers: tabrl-tui serve --help",
    )
    parser.add_argument("--version", action="version", version=f"{PROG} {__version__}")
    add_app_options(parser)
    return parser


def add_app_options(parser: argparse.ArgumentParser) -> None:
    """The app's options (the app and ``serve`` take them)."""
    add_experiment_options(parser)
    run = parser.add_argument_group("app")
    add_run_options(run, APP_RUN_KEYS)
    run.add_argument("--paused", action="store_true", help="open paused")
    lab = parser.add_argument_group("lab files")
    lab.add_argument("--load", metavar="FILE",
                     help="resume a lab saved with ctrl+s (exactly where it was), or open a "
                          "Q-table file of tabrl-tui train --save-q")
    lab.add_argument("--run", metavar="K", help="with a Q-table file: the run to open (default 0)")


def _experiment_flags(args: argparse.Namespace) -> list[str]:
    """The experiment options given on the command line (a lab file brings its own)."""
    from tui.lab.settings import AGENT_SETTINGS

    given = [f"--{name}" for name in ("scenario", "preset", "env", "seed")
             if getattr(args, name, None) is not None]
    given += [s.flag for s in AGENT_SETTINGS if getattr(args, s.field, None) is not None]
    if args.agents:
        given.append("--agent")
    if args.env_args:
        given.append("--env-arg")
    if args.print_scenario:
        given.append("--print-scenario")
    return given


def load_lab(args: argparse.Namespace) -> tuple[Simulation, dict]:
    """The lab file --load names (one line and exit status 2 if it cannot be used)."""
    from tui.lab.labfile import LabFileError, load

    given = _experiment_flags(args)
    if given:
        fail(f"--load: the lab file holds its experiment; drop {', '.join(given)}")
    run = None
    if args.run is not None:
        try:
            run = int(args.run)
            if run < 0:
                raise ValueError
        except ValueError:
            fail(f"--run must be an integer >= 0, got {args.run!r}")
    try:
        return load(args.load, run)
    except LabFileError as exc:
        fail(str(exc))


def check_env(agent: ResolvedAgent) -> None:
    """An agent's env can be made (ValueError with envs' own message if not)."""
    import envs
    from envs.gridmap import unreachable_goal

    env = envs.make(agent.env, **agent.env_args)
    problem = unreachable_goal(env)
    env.close()
    if problem is not None:
        raise ValueError(problem)


def app_config(args: argparse.Namespace) -> tuple[ExperimentConfig, int]:
    """The experiment and the speed the command line (and its scenario) describe."""
    draft = read_draft(args, study=False, run_keys=APP_RUN_KEYS, prog=PROG)
    study = build(draft, study=False, prog=PROG, check_env=check_env)
    return study.configs[0][1], draft.get("speed")


def app_about(args: argparse.Namespace) -> About:
    """What the preset or scenario file the command line names says it is about, and the
    measure its curves open with (``--metric`` over the file's)."""
    import dataclasses

    from tui.lab.measures import MeasureError, check_name
    from tui.lab.scenario import about, preset_path

    found = About()
    if args.preset:
        found = about(preset_path(args.preset), args.preset)
    elif args.scenario:
        found = about(args.scenario, Path(args.scenario).stem, preset=False)
    if args.metric is not None:
        try:
            check_name(args.metric)
        except MeasureError as exc:
            fail(f"--metric: {exc}")
        found = dataclasses.replace(found, metric=args.metric.strip())
    if args.average is not None:
        from tui.lab.settings import RUN_BY_KEY, SettingError, coerce

        try:
            runs = coerce(RUN_BY_KEY["average"], args.average, from_text=True)
        except SettingError as exc:
            fail(exc.named("--average"))
        found = dataclasses.replace(found, average=runs)
    return found


def build_simulation(config: ExperimentConfig, about: About | None = None) -> Simulation:
    """The experiment's simulation; with ``about``, its measure checked on the first
    agent's world (a state or action it does not have: one line, exit 2)."""
    from tui.lab.learner import LearnerError
    from tui.lab.measures import MeasureError
    from tui.lab.simulation import Simulation

    try:
        simulation = Simulation(config)
    except LearnerError as exc:  # a learner's class that cannot be made or used
        fail(f"--agent: {exc}")
    if about is not None and about.metric != "return":
        try:
            simulation.lanes[0].measure(about.metric)
        except MeasureError as exc:
            fail(f"--metric: {exc}")
    where = "" if about is None else (about.path or f"preset {about.name}")
    for i, check in enumerate(about.checks if about is not None else (), start=1):
        try:  # (its state and action named on the world: A, left)
            simulation.lanes[0].measure(check.measure)
        except MeasureError as exc:
            fail(f"{where}: [[check]] {i}: measure: {exc}")
    return simulation
