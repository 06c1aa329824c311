"""The ``tabrl-tui`` command: options, validation, then the app.

Every value is checked before the terminal is touched: a bad one prints a single line
naming the option and its valid range and exits with status 2.
"""

from __future__ import annotations

import argparse
import sys
from collections.abc import Callable, Sequence
from typing import TYPE_CHECKING, NoReturn

from agents.validation import check_int, check_number
from tui.config import ExperimentConfig

if TYPE_CHECKING:
    from tui.simulation import Simulation

PROG = "tabrl-tui"


class _Parser(argparse.ArgumentParser):
    def error(self, message: str) -> NoReturn:
        sys.stderr.write(f"{self.prog}: error: {message}\n")
        raise SystemExit(2)


def _fail(message: str, prog: str = PROG) -> NoReturn:
    """One line naming what is wrong, and exit status 2."""
    sys.stderr.write(f"{prog}: error: {message}\n")
    raise SystemExit(2)


def _alpha(text: str) -> float | str:
    if text == "adaptive":
        return text
    try:
        return float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(
            f"must be a number in (0, 1] or 'adaptive', got {text!r}"
        ) from None


def _listed(parse: Callable[[str], object]) -> Callable[[str], list[object]]:
    """A type for options that take a comma-separated list (a parameter study)."""

    def convert(text: str) -> list[object]:
        parts = [p.strip() for p in text.split(",")]
        if not all(parts):
            raise argparse.ArgumentTypeError(f"empty value in {text!r}")
        return [parse(p) for p in parts]

    return convert


def _env_arg(text: str) -> tuple[str, object]:
    """KEY=VALUE for the env's constructor; VALUE is read as a bool, int, float or string."""
    key, sep, raw = text.partition("=")
    if not sep or not key.strip() or not key.strip().isidentifier():
        raise argparse.ArgumentTypeError(f"must be KEY=VALUE, got {text!r}")
    value: object = raw
    if raw.lower() in ("true", "false"):
        value = raw.lower() == "true"
    else:
        for kind in (int, float):
            try:
                value = kind(raw)
                break
            except ValueError:
                continue
    return key.strip(), value


def _number(kind: type) -> Callable[[str], object]:
    def convert(text: str) -> object:
        try:
            return kind(text)
        except ValueError:
            raise argparse.ArgumentTypeError(
                f"must be {'an integer' if kind is int else 'a number'}, got {text!r}"
            ) from None

    return convert


SWEEPABLE = ("alpha", "gamma", "epsilon", "temperature", "c", "schedule_min", "decay", "rate",
             "k", "n", "init_value")


def add_experiment_options(parser: argparse.ArgumentParser, *, sweep: bool = False) -> None:
    """The options the app and the headless command share; with ``sweep`` the numeric ones
    take comma-separated lists."""
    import agents
    import envs

    def typed(parse: Callable[[str], object]) -> Callable[[str], object]:
        return _listed(parse) if sweep else parse

    g = parser.add_argument_group("experiment")
    g.add_argument("--env", default="cliff", metavar="NAME",
                   help=f"an env: {', '.join(envs.ENVS)} or a Discrete gymnasium id "
                        "(default: cliff)")
    g.add_argument("--env-arg", action="append", type=_env_arg, metavar="KEY=VALUE",
                   dest="env_args", default=[],
                   help="repeatable: passed to the env, e.g. is_slippery=false")
    g.add_argument("--agent", action="append", metavar="NAME", dest="agents",
                   help=f"repeatable, 1 to 4: {', '.join(agents.agent_names())} "
                        "(default: q-learning and sarsa)")
    real, whole = typed(_number(float)), typed(_number(int))
    lists = " (a comma-separated list runs a study over it)" if sweep else ""

    def default(value: object) -> object:
        return [value] if sweep else value

    g.add_argument("--alpha", type=typed(_alpha), default=default(0.5),
                   help=f"step size in (0, 1] or 'adaptive'{lists}")
    g.add_argument("--gamma", type=real, default=default(1.0), help="discount in [0, 1] (default 1)")
    g.add_argument("--epsilon", type=real, default=default(0.1), help="epsilon in [0, 1] (0.1)")
    g.add_argument("--exploration", choices=("epsilon", "boltzmann", "ucb"), default="epsilon")
    g.add_argument("--temperature", type=real, default=default(1.0),
                   help="Boltzmann temperature > 0")
    g.add_argument("--c", type=real, default=default(2.0), help="UCB weight >= 0")
    g.add_argument("--schedule", choices=agents.SCHEDULES, default="constant",
                   help="epsilon (or temperature) per episode")
    g.add_argument("--epsilon-min", type=real, default=default(0.01), dest="schedule_min",
                   help="floor of a decaying schedule")
    g.add_argument("--decay", type=real, default=default(0.995),
                   help="exponential: factor in (0, 1]")
    g.add_argument("--rate", type=real, default=default(0.001), help="linear: decrease per episode")
    g.add_argument("--k", type=real, default=default(100.0), help="step: start / (1 + t / k), k > 0")
    g.add_argument("--n", type=whole, default=default(3), help="n for n-step SARSA (>= 1)")
    g.add_argument("--init-value", type=real, default=default(0.0), help="initial Q values")
    g.add_argument("--seed", type=int, default=0, help="the one seed (default 0)")


def experiment_config(args: argparse.Namespace, prog: str = PROG) -> ExperimentConfig:
    """An ExperimentConfig from parsed options, checked option by option (a bad one ends
    the program with a line from ``prog``)."""
    checks: list[Callable[[], object]] = [
        lambda: check_number("--gamma", args.gamma, 0.0, 1.0),
        lambda: check_number("--epsilon", args.epsilon, 0.0, 1.0),
        lambda: check_number("--temperature", args.temperature, 0.0, None, low_open=True),
        lambda: check_number("--c", args.c, 0.0, None),
        lambda: check_number("--epsilon-min", args.schedule_min, 0.0, 1.0),
        lambda: check_number("--decay", args.decay, 0.0, 1.0, low_open=True),
        lambda: check_number("--rate", args.rate, 0.0, None),
        lambda: check_number("--k", args.k, 0.0, None, low_open=True),
        lambda: check_int("--n", args.n, 1),
        lambda: check_number("--init-value", args.init_value),
    ]
    if args.alpha != "adaptive":
        checks.insert(0, lambda: _check_alpha(args.alpha))
    for check in checks:
        try:
            check()
        except ValueError as exc:
            _fail(str(exc), prog)
    names = tuple(args.agents or ("q-learning", "sarsa"))
    if not 1 <= len(names) <= 4:
        _fail(f"--agent takes 1 to 4 agents, got {len(names)}", prog)
    import agents

    for name in names:
        try:
            agents.resolve_agent_name(name)
        except ValueError as exc:
            _fail(f"--agent: {exc}", prog)
    return ExperimentConfig(
        env=args.env, env_kwargs=dict(args.env_args), agents=names, alpha=args.alpha,
        gamma=args.gamma, epsilon=args.epsilon,
        exploration=args.exploration, temperature=args.temperature, c=args.c,
        schedule=args.schedule, schedule_min=args.schedule_min, decay=args.decay,
        rate=args.rate, k=args.k, n=args.n, init_value=args.init_value, seed=args.seed,
    )


def _check_alpha(alpha: float) -> float:
    try:
        return check_number("--alpha", alpha, 0.0, 1.0, low_open=True)
    except ValueError:
        raise ValueError(f"--alpha must be in (0, 1] or 'adaptive', got {alpha!r}") from None


def build_parser() -> argparse.ArgumentParser:
    from tui import __version__

    parser = _Parser(
        prog=PROG,
        description="A terminal lab for tabular reinforcement learning: agents learn side by "
                    "side on a grid world, step by step under the keyboard.",
        epilog="headless experiments: tabrl-tui train --help",
    )
    parser.add_argument("--version", action="version", version=f"{PROG} {__version__}")
    add_experiment_options(parser)
    run = parser.add_argument_group("app")
    run.add_argument("--speed", type=int, default=20, help="steps per second, 1 to 1000")
    run.add_argument("--paused", action="store_true", help="open paused")
    return parser


def build_simulation(config: ExperimentConfig) -> Simulation:
    """The Simulation, with env and agent errors reported as one line."""
    from tui.simulation import Simulation

    try:
        return Simulation(config)
    except ValueError as exc:
        text = str(exc)
        option = "--env" if "env" in text or "Discrete" in text else "--agent"
        _fail(f"{option}: {text}")


def main(argv: Sequence[str] | None = None) -> None:
    """Entry point of ``tabrl-tui`` (and of ``tabrl-tui train``)."""
    argv = list(sys.argv[1:] if argv is None else argv)
    if argv[:1] == ["train"]:
        from tui.headless import train_main

        train_main(argv[1:])
        return
    args = build_parser().parse_args(argv)
    config = experiment_config(args)
    try:
        check_int("--speed", args.speed, 1)
        check_number("--speed", args.speed, 1, 1000)
    except ValueError:
        _fail(f"--speed must be an integer in [1, 1000], got {args.speed}")
    simulation = build_simulation(config)
    from tui.app import TabrlApp

    TabrlApp(simulation, speed=args.speed, paused=args.paused).run()


if __name__ == "__main__":
    main()
