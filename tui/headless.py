"""``tabrl-tui train``: the book's averaged experiments from the command line.

Every agent (and every value of a listed parameter) is run R times for E episodes by the
batch engine; the results come back as a rich table, JSON, a CSV file or plotext curves.
"""

from __future__ import annotations

import argparse
import contextlib
import csv
import itertools
import json
import math
import os
import sys
import tempfile
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any, NoReturn

import numpy as np

from tui.cli import PROG, SWEEPABLE, _Parser, add_experiment_options, experiment_config
from tui.cli import _fail as fail

LAST = 100
Z95 = 1.959963984540054


def _fail(message: str) -> NoReturn:
    fail(message, f"{PROG} train")


def build_parser() -> argparse.ArgumentParser:
    parser = _Parser(
        prog=f"{PROG} train",
        description="Run agents R times for E episodes each at compiled speed and report "
                    "averaged results. A comma-separated list for a numeric parameter "
                    "(--alpha 0.1,0.2,0.5) runs a parameter study over it.",
    )
    add_experiment_options(parser, sweep=True)
    run = parser.add_argument_group("experiment size and output")
    run.add_argument("--episodes", type=int, default=500, help="episodes per run (500)")
    run.add_argument("--runs", type=int, default=100, help="independent runs per agent (100)")
    run.add_argument("--max-steps", type=int, default=None, help="truncate longer episodes")
    run.add_argument("--no-mask", action="store_true", help="ignore the env's action mask")
    out = run.add_mutually_exclusive_group()
    out.add_argument("--json", action="store_true", help="one JSON object on stdout")
    run.add_argument("--csv", metavar="PATH", help="per-episode means, std and 95%% CI")
    run.add_argument("--plot", action="store_true", help="averaged learning curves (plotext)")
    return parser


@dataclass
class Row:
    """One agent with one set of parameter values, and its results."""

    agent: str
    label: str
    params: dict[str, Any]
    swept: dict[str, Any]
    returns: np.ndarray
    lengths: np.ndarray
    successes: np.ndarray
    greedy: np.ndarray
    updates_per_second: float

    def last(self) -> np.ndarray:
        """Per run: the mean return over the last (up to) 100 episodes."""
        return self.returns[:, -LAST:].mean(axis=1)

    def mean_last(self) -> float:
        return float(self.last().mean())

    def ci_last(self) -> tuple[float, float]:
        return _ci(self.last())


def _ci(values: np.ndarray) -> tuple[float, float]:
    """Normal-approximation 95% interval of the mean (nan for a single run)."""
    mean = float(values.mean())
    if values.size < 2:
        return math.nan, math.nan
    half = Z95 * float(values.std(ddof=1)) / math.sqrt(values.size)
    return mean - half, mean + half


def _check_csv(path: str) -> Path:
    target = Path(path)
    folder = target.parent if str(target.parent) else Path(".")
    if target.is_dir():
        _fail(f"--csv: {path} is a directory")
    if not folder.is_dir():
        _fail(f"--csv: folder {folder} does not exist")
    if not os.access(folder, os.W_OK) or (target.exists() and not os.access(target, os.W_OK)):
        _fail(f"--csv: {path} is not writable")
    return target


def _combinations(args: argparse.Namespace) -> list[dict[str, Any]]:
    """Every combination of the listed parameter values, as scalar option values."""
    lists = {name: getattr(args, name) for name in SWEEPABLE}
    names = list(lists)
    return [dict(zip(names, values, strict=True))
            for values in itertools.product(*(lists[n] for n in names))]


def _params(config: Any, name: str) -> dict[str, Any]:
    p = {"alpha": config.alpha, "gamma": config.gamma, "exploration": config.exploration,
         "schedule": config.schedule}
    if config.exploration == "epsilon":
        p["epsilon"] = config.epsilon
    elif config.exploration == "boltzmann":
        p["temperature"] = config.temperature
    else:
        p["c"] = config.c
    if config.schedule != "constant":
        p["schedule_min"] = config.schedule_min
        shape = {"exponential": "decay", "linear": "rate", "step": "k"}[config.schedule]
        p[shape] = getattr(config, shape)
    if name == "n-step-sarsa":
        p["n"] = config.n
    if config.init_value:
        p["init_value"] = config.init_value
    return p


def run(args: argparse.Namespace) -> tuple[str, list[Row]]:
    import agents
    import envs
    from agents.batch import run_batch, warm_up

    for option, value in (("--episodes", args.episodes), ("--runs", args.runs)):
        if value < 1:
            _fail(f"{option} must be an integer >= 1, got {value}")
    if args.max_steps is not None and args.max_steps < 1:
        _fail(f"--max-steps must be an integer >= 1, got {args.max_steps}")
    combos = _combinations(args)
    configs = []
    for combo in combos:
        scalar = argparse.Namespace(**{**vars(args), **combo})
        configs.append((combo, experiment_config(scalar, f"{PROG} train")))
    try:
        env = envs.make(args.env, **dict(args.env_args))
    except ValueError as exc:
        _fail(f"--env: {exc}")
    try:
        model = envs.transition_model(env)
    except ValueError as exc:
        _fail(f"--env: {exc}")
    if not model.exact:
        _fail(f"--env: the batch engine needs a full transition model: {model.note}")
    goal = envs.goal_states(env)
    env_id = env.spec.id if env.spec is not None else args.env
    swept = [n for n in SWEEPABLE if len(getattr(args, n)) > 1]
    names = configs[0][1].agents
    jobs = [(name, combo, config) for combo, config in configs for name in names]
    total = len(jobs) * args.runs
    rows: list[Row] = []
    with _Progress(total) as progress:
        progress.note("compiling the batch engine (once; cached afterwards)")
        warm_up()
        for index, (name, combo, config) in enumerate(jobs):
            template = config.make_agent(name, model.n_states, model.n_actions)
            label = template.label + (f" n={config.n}" if name == "n-step-sarsa" else "")
            progress.note(f"{label} {' '.join(f'{k}={combo[k]}' for k in swept)}")
            seed = int(np.random.SeedSequence([args.seed, index]).generate_state(1)[0])
            done = len(rows) * args.runs
            result = run_batch(
                model, template, runs=args.runs, episodes=args.episodes, seed=seed,
                max_steps=args.max_steps, use_action_mask=not args.no_mask, goal_states=goal,
                chunk_runs=max(1, args.runs // 20),
                progress=_offset(progress, done),
            )
            rows.append(Row(
                agents.resolve_agent_name(name), label, _params(config, name),
                {k: combo[k] for k in swept}, result.returns, result.lengths,
                result.successes, result.greedy_returns, result.updates_per_second,
            ))
    return env_id, rows


def _offset(progress: _Progress, done: int) -> Callable[[int], None]:
    return lambda k: progress.update(done + k)


class _Progress:
    """A rich progress bar on stderr, only when stderr is a terminal."""

    def __init__(self, total: int) -> None:
        self.total = total
        self._bar: Any = None

    def __enter__(self) -> _Progress:
        if sys.stderr.isatty():
            from rich.console import Console
            from rich.progress import BarColumn, MofNCompleteColumn, Progress, TextColumn, TimeElapsedColumn

            self._bar = Progress(TextColumn("{task.description}"), BarColumn(),
                                 MofNCompleteColumn(), TimeElapsedColumn(),
                                 console=Console(stderr=True), transient=True)
            self._bar.__enter__()
            self._task = self._bar.add_task("runs", total=self.total)
        return self

    def note(self, text: str) -> None:
        if self._bar is not None:
            self._bar.update(self._task, description=text)

    def update(self, completed: int) -> None:
        if self._bar is not None:
            self._bar.update(self._task, completed=completed)

    def __exit__(self, *exc: object) -> None:
        if self._bar is not None:
            self._bar.__exit__(*exc)


def _fmt(x: float, digits: int = 2) -> str:
    return "—" if not math.isfinite(x) else f"{x:.{digits}f}"


def print_table(env_id: str, args: argparse.Namespace, rows: list[Row], has_goal: bool) -> None:
    from rich.console import Console
    from rich.table import Table

    table = Table(title=f"{env_id} · {args.runs} runs × {args.episodes} episodes · seed {args.seed}")
    table.add_column("agent")
    swept = list(rows[0].swept) if rows else []
    for name in swept:
        table.add_column(name, justify="right")
    table.add_column(f"return, last {min(LAST, args.episodes)}", justify="right")
    table.add_column("95% CI", justify="right")
    table.add_column("success", justify="right")
    table.add_column("greedy", justify="right")
    table.add_column("updates/s", justify="right")
    for row in rows:
        lo, hi = row.ci_last()
        success = f"{row.successes[:, -LAST:].mean():.1%}" if has_goal else "—"
        half = "—" if not math.isfinite(lo) else f"± {(hi - lo) / 2:.2f}"
        table.add_row(row.label, *(str(row.swept[n]) for n in swept), _fmt(row.mean_last()),
                      half, success, _fmt(float(row.greedy.mean())),
                      f"{row.updates_per_second:.3g}")
    Console().print(table)


def to_json(env_id: str, args: argparse.Namespace, rows: list[Row], has_goal: bool) -> str:
    results = []
    for row in rows:
        lo, hi = row.ci_last()
        results.append({
            "agent": row.agent,
            "params": row.params,
            "mean_return_last_100": row.mean_last(),
            "ci95_last_100": [lo, hi] if math.isfinite(lo) else None,
            "success_rate_last_100": float(row.successes[:, -LAST:].mean()) if has_goal else None,
            "returns_mean": row.returns.mean(axis=0).tolist(),
            "lengths_mean": row.lengths.mean(axis=0).tolist(),
            "greedy_return": float(row.greedy.mean()),
            "updates_per_second": row.updates_per_second,
        })
    return json.dumps({"env": env_id, "episodes": args.episodes, "runs": args.runs,
                       "seed": args.seed, "results": results})


def write_csv(path: Path, rows: list[Row]) -> None:
    """Per episode and agent: mean, std and 95% interval of return and length. Written to a
    temporary file beside ``path`` and renamed into place."""
    fd, tmp = tempfile.mkstemp(prefix=f".{path.name}.", suffix=".tmp", dir=path.parent or ".")
    try:
        with os.fdopen(fd, "w", newline="") as handle:
            writer = csv.writer(handle)
            swept = list(rows[0].swept) if rows else []
            writer.writerow(["agent", *swept, "episode",
                             "return_mean", "return_std", "return_ci95_low", "return_ci95_high",
                             "length_mean", "length_std", "length_ci95_low", "length_ci95_high"])
            for row in rows:
                stats = [_columns(row.returns), _columns(row.lengths.astype(float))]
                for e in range(row.returns.shape[1]):
                    values = [f"{col[e]:.6g}" for block in stats for col in block]
                    writer.writerow([row.agent, *(row.swept[n] for n in swept), e + 1, *values])
        os.replace(tmp, path)
    except BaseException:
        with contextlib.suppress(OSError):
            os.unlink(tmp)
        raise


def _columns(values: np.ndarray) -> tuple[np.ndarray, ...]:
    runs = values.shape[0]
    mean = values.mean(axis=0)
    std = values.std(axis=0, ddof=1) if runs > 1 else np.full(values.shape[1], np.nan)
    half = Z95 * std / math.sqrt(runs)
    return mean, std, mean - half, mean + half


def plot(rows: list[Row], stream: Any) -> None:
    import plotext as plt

    from tui.colors import PLOT_COLORS
    from tui.simulation import moving_average
    from tui.widgets.curves import nice_ticks

    plt.clear_figure()
    plt.theme("clear")
    plt.title("mean return per episode, with its 95% confidence band")
    plt.xlabel("episode")
    for i, row in enumerate(rows):
        mean, _, lo, hi = _columns(row.returns)
        x = list(range(1, mean.size + 1))
        color = PLOT_COLORS[i % len(PLOT_COLORS)]
        window = max(1, mean.size // 50)
        label = row.label + "".join(f" {k}={v}" for k, v in row.swept.items())
        if row.returns.shape[0] > 1:
            plt.plot(x, moving_average(lo, window).tolist(), color=color, marker="dot")
            plt.plot(x, moving_average(hi, window).tolist(), color=color, marker="dot")
        plt.plot(x, moving_average(mean, window).tolist(), color=color, marker="braille",
                 label=label)
    episodes = rows[0].returns.shape[1] if rows else 1
    ticks = nice_ticks(episodes)
    plt.xticks([float(t) for t in ticks], [str(t) for t in ticks])
    plt.plotsize(min(plt.terminal_width() or 100, 120), 25)
    text = plt.build()
    if not getattr(stream, "isatty", lambda: False)():
        text = plt.uncolorize(text)
    stream.write(text + "\n")


def train_main(argv: Sequence[str]) -> None:
    args = build_parser().parse_args(list(argv))
    csv_path = _check_csv(args.csv) if args.csv else None
    try:
        env_id, rows = run(args)
        import envs

        has_goal = envs.goal_states(envs.make(args.env, **dict(args.env_args))) is not None
        if args.json:
            print(to_json(env_id, args, rows, has_goal))
        else:
            print_table(env_id, args, rows, has_goal)
        if args.plot:
            plot(rows, sys.stderr if args.json else sys.stdout)
        if csv_path is not None:
            write_csv(csv_path, rows)
    except KeyboardInterrupt:
        sys.stderr.write(f"{PROG} train: interrupted\n")
        raise SystemExit(130) from None
