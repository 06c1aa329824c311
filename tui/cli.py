"""The ``tabrl-tui`` command: options, validation, then the app.

Every value is checked before the terminal is touched: a bad one prints a single line
naming the option (or the agent spec, or the scenario file and place) and its valid range,
and exits with status 2. ``tabrl-tui train`` and ``tabrl-tui presets`` are dispatched from
here; the options both commands share live in :mod:`tui.options`.
"""

from __future__ import annotations

import argparse
import sys
from collections.abc import Sequence
from pathlib import Path
from typing import TYPE_CHECKING

from tui.config import ExperimentConfig, ResolvedAgent
from tui.options import PROG, Parser, add_experiment_options, add_run_options, build, fail, read_draft
from tui.options import print_scenario as _print_scenario

if TYPE_CHECKING:
    from tui.simulation import Simulation

APP_RUN_KEYS = ("speed",)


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
    from tui.settings import AGENT_SETTINGS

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
    from tui.labfile import LabFileError, load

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

    envs.make(agent.env, **agent.env_args).close()


def app_config(args: argparse.Namespace) -> tuple[ExperimentConfig, int]:
    """The experiment and the speed the command line (and its scenario) describe."""
    draft = read_draft(args, study=False, run_keys=APP_RUN_KEYS, prog=PROG)
    study = build(draft, study=False, prog=PROG, check_env=check_env)
    return study.configs[0][1], draft.get("speed")


def build_simulation(config: ExperimentConfig) -> Simulation:
    from tui.simulation import Simulation

    return Simulation(config)


def presets_main(argv: Sequence[str]) -> None:
    """``tabrl-tui presets``: every built-in scenario with its one-line description."""
    from tui.scenario import TRAIN_ONLY, presets

    if argv:
        fail(f"presets takes no arguments, got {' '.join(argv)!r}", f"{PROG} presets")
    items = presets()
    width = max(map(len, items))
    for name, description in items.items():
        where = f"[{PROG} train only] " if name in TRAIN_ONLY else ""
        print(f"{name:<{width}}  {where}{description}")
    print(f"\nopen one: {PROG} --preset NAME · run it headless: {PROG} train --preset NAME"
          f" · see its file: {PROG} --preset NAME --print-scenario")


def main(argv: Sequence[str] | None = None) -> None:
    """Entry point of ``tabrl-tui`` (and of ``tabrl-tui train`` and ``presets``)."""
    argv = list(sys.argv[1:] if argv is None else argv)
    if argv[:1] == ["train"]:
        from tui.headless import train_main

        train_main(argv[1:])
        return
    if argv[:1] == ["presets"]:
        presets_main(argv[1:])
        return
    if argv[:1] == ["serve"]:
        from tui.serve import serve_main

        serve_main(argv[1:])
        return
    args = build_parser().parse_args(argv)
    if args.load is not None:
        _open_lab(args)
        return
    if args.run is not None:
        fail("--run needs --load FILE (a Q-table file of tabrl-tui train --save-q)")
    if args.print_scenario:
        draft = read_draft(args, study=False, run_keys=APP_RUN_KEYS, prog=PROG)
        build(draft, study=False, prog=PROG, check_env=check_env)  # refuse what would not run
        _print_scenario(draft)
        return
    config, speed = app_config(args)
    simulation = build_simulation(config)
    from tui.app import TabrlApp

    name = args.preset or (Path(args.scenario).stem if args.scenario else "")
    TabrlApp(simulation, speed=speed, paused=args.paused, name=name).run()


def _open_lab(args: argparse.Namespace) -> None:
    from tui.settings import RUN_BY_KEY, SettingError, coerce

    simulation, app = load_lab(args)
    speed = app.get("speed", RUN_BY_KEY["speed"].default)
    if args.speed is not None:
        try:
            speed = coerce(RUN_BY_KEY["speed"], args.speed, from_text=True)
        except SettingError as exc:
            fail(exc.named("--speed"))
    from tui.app import TabrlApp

    TabrlApp(simulation, speed=int(speed), paused=args.paused or bool(app),
             view=app.get("view"), lab_path=args.load).run()


if __name__ == "__main__":
    main()
