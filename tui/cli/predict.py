"""``tabrl-tui train`` with ``[[predict]]`` tables: a prediction study (tui.lab.predict).

Every row (a learner with one setting of each swept value) is run on the same episodes of
the walk's random policy; the table gives each row's RMS error after the last episode and
averaged over the episodes (the figures' measure, with a 95% interval over runs), the
claims are checked under it, ``--json`` gives one object per row (``varied``, ``metric``:
``rms``, its curve per episode and its mean), ``--csv`` one line per row and episode, and
``--plot`` the book's figure: against alpha, a line per n or lambda, the error axis clipped
at 0.55 as the book clips it, or, with no sweep, the error per episode.
"""

from __future__ import annotations

import argparse
import csv
import math
import sys
from pathlib import Path
from typing import Any

from tui.cli.figure import draw
from tui.cli.options import fail
from tui.cli.study import TRAIN, strict_json
from tui.lab.files import replacing
from tui.lab.predict import (
    CLIP,
    MAX_EPISODES,
    RMS,
    SNAPSHOTS,
    PredictError,
    Result,
    check,
    panel_row,
    rows_of,
    run_rows,
)


def predict_main(draft: Any, args: argparse.Namespace) -> None:
    """Run the draft's prediction study and report it (one line and exit 2 for a bad one)."""
    import envs
    from tui.cli.outputs import output_path, read_by

    if getattr(args, "save_q", None) is not None:
        fail("--save-q: a prediction study keeps values, not Q-tables; drop --save-q", TRAIN)
    if getattr(args, "ray", None) is not None:
        fail("--ray: a prediction study runs here, all its runs at once; drop --ray", TRAIN)
    mine = [k for k, origin in draft.origin.items() if origin.startswith("--")
            and k not in ("runs", "episodes", "seed")]
    if mine:
        fail(f"{draft.origin[mine[0]]}: a prediction study's settings are its [[predict]] "
             f"tables'; edit them in the scenario ({TRAIN} --print-scenario ...)", TRAIN)
    where = draft.where("env")
    env_names = draft.get("env")
    if len(env_names) != 1:
        fail(f"{where}: a prediction study runs on one world", TRAIN)
    try:
        rows = rows_of(draft.predicts, draft.check_origin or "scenario")
        env = envs.make(env_names[0], **dict(draft.env_args))
    except (PredictError, ValueError) as exc:
        fail(str(exc), TRAIN)
    if not isinstance(env.unwrapped, envs.RandomWalkEnv):
        fail(f"{where}: a prediction study runs on a random walk (random-walk, "
             f"random-walk-19, or tabrl/RandomWalk-v0 with its arguments), not "
             f"{env_names[0]}", TRAIN)
    labels = [row.label for row in rows]
    for i, claim in enumerate(draft.checks, start=1):
        named = [x for x in (claim.agent, claim.above) if x]
        missing = [x for x in named if x not in labels]
        if claim.best_of is None and missing:
            fail(f"{draft.check_origin}: [[check]] {i}: no row {missing[0]!r} here (the rows: "
                 f"{', '.join(labels[:8])}{' ...' if len(labels) > 8 else ''})", TRAIN)
    runs, episodes, seed = draft.get("runs"), draft.get("episodes"), draft.get("seed")
    if runs * episodes > MAX_EPISODES:
        fail(f"{draft.where('runs')}: {runs:,} runs x {episodes:,} episodes: a prediction "
             f"study keeps every step of every episode; at most {MAX_EPISODES:,} in all", TRAIN)
    named = args.csv
    csv_path = None if named is None else output_path(
        named, "--csv", lambda message: fail(message, TRAIN),
        inputs=read_by(args.scenario, env_names, ()))
    sys.stderr.write(f"{TRAIN}: {len(rows):,} settings x {runs:,} runs x {episodes:,} "
                     f"episodes of {env_names[0]}\n")
    try:
        results = run_rows(rows, env, runs, episodes, seed)
    except PredictError as exc:
        fail(f"{where}: {exc}", TRAIN)
    except KeyboardInterrupt:
        sys.stderr.write(f"{TRAIN}: interrupted\n")
        raise SystemExit(130) from None
    claims = [check(c, results) for c in draft.checks]
    if csv_path is not None:
        try:
            write_csv(csv_path, results)
        except OSError as exc:
            fail(f"--csv: cannot write {csv_path}: {exc.strerror or exc}", TRAIN)
    if args.json:
        print(to_json(results, env_names[0], runs, episodes, seed, claims))
    else:
        print_table(results, runs, episodes, seed)
        print_values(results)
        for verdict in claims:
            print(f"{'✓' if verdict.holds else '✗'} {verdict.text}")
    if args.plot:
        plot(results, sys.stderr if args.json else sys.stdout)
    if csv_path is not None:
        sys.stderr.write(f"{TRAIN}: wrote {csv_path}\n")


#: an error above this on a walk whose values lie in [-1, 1] is a learner diverging
DIVERGED = 100.0


def to_json(results: list[Result], env: str, runs: int, episodes: int, seed: int,
            claims: list[Any]) -> str:
    out: dict[str, Any] = {"env": env, "runs": runs, "episodes": episodes, "seed": seed,
                           "results": []}
    for r in results:
        s = r.row.settings
        lo, hi = r.ci()
        out["results"].append({
            "label": r.row.label, "method": s.method, "varied": r.row.varied,
            "settings": {"alpha": s.alpha, "gamma": s.gamma, "n": s.n, "lambda": s.lam,
                         "trace": s.trace, "initial": s.initial},
            "metric": {"name": RMS, "x": "episode",
                       "curve": r.curve.tolist(),  # (strict_json: not finite is null)
                       "mean": r.mean,
                       "ci95": None if not (math.isfinite(lo) and math.isfinite(hi))
                       else [lo, hi]},
        })
    shown = panel_row(results)
    if shown is not None and shown.first_run is not None and shown.truth is not None:
        after = [e for e in SNAPSHOTS if e < shown.first_run.shape[0]]
        inner = slice(1, shown.first_run.shape[1] - 1)
        out["values"] = {"label": shown.row.label, "run": 1,
                         "true": shown.truth[inner].tolist(),
                         "after": {str(e): shown.first_run[e, inner].tolist() for e in after}}
    if claims:
        out["claims"] = [{"holds": c.holds, "text": c.text} for c in claims]
    return strict_json(out)


def write_csv(path: Path, results: list[Result]) -> None:
    """One line per row and episode; written to a temporary name, then renamed."""
    with replacing(path, "w", newline="", encoding="utf-8") as f:
        writer = csv.writer(f)
        writer.writerow(["label", "method", "alpha", "n", "lambda", "episode", "rms"])
        for r in results:
            s = r.row.settings
            for episode, value in enumerate(r.curve):
                writer.writerow([r.row.label, s.method, s.alpha, s.n, s.lam, episode,
                                 f"{value:.6g}"])


def print_table(results: list[Result], runs: int, episodes: int, seed: int) -> None:
    from rich.console import Console
    from rich.table import Table

    varied = list(dict.fromkeys(k for r in results for k in r.row.varied))
    table = Table(title=f"RMS error against the true values, {runs:,} runs x {episodes:,} "
                        f"episodes · seed {seed}")
    table.add_column("row")
    for key in varied:
        table.add_column(key, justify="right")
    table.add_column(f"after episode {episodes:,}", justify="right")
    table.add_column(f"mean, episodes 1-{episodes:,}", justify="right")
    table.add_column("95% CI", justify="right")
    for r in results:
        lo, hi = r.ci()
        last = float(r.curve[-1])
        wild = not math.isfinite(r.mean) or r.mean > DIVERGED
        table.add_row(r.row.label, *(f"{r.row.varied[k]:g}" if k in r.row.varied else "—"
                                     for k in varied),
                      f"{last:.3f}" if math.isfinite(last) and last <= DIVERGED else "diverges",
                      "diverges" if wild else f"{r.mean:.3f}",
                      "—" if wild or not math.isfinite(hi - lo) else f"± {(hi - lo) / 2:.3f}")
    Console(width=max(100, min(160, Console().width))).print(table)


def print_values(results: list[Result]) -> None:
    """Example 6.2's left panel in numbers: the first run's values of TD(0) (alpha 0.1)
    after 0, 1, 10 and 100 episodes, beside the true values (none without a TD(0) row)."""
    shown = panel_row(results)
    if shown is None or shown.first_run is None or shown.truth is None:
        return
    import envs

    names = envs.random_walk.letters(shown.first_run.shape[1] - 2)
    after = [e for e in SNAPSHOTS if e < shown.first_run.shape[0]]
    if len(names) > 26 or len(after) < 2:
        return
    print(f"the values of {shown.row.label}'s first run after " + ", ".join(map(str, after))
          + " episodes, and the true ones")
    print("  state  " + "".join(f"{n:>7}" for n in names))
    for e in after:
        print(f"  {e:>5}  " + "".join(f"{v:7.3f}" for v in shown.first_run[e, 1:-1]))
    print("   true  " + "".join(f"{v:7.3f}" for v in shown.truth[1:-1]))


def plot(results: list[Result], stream: Any) -> None:
    """The book's figure: a sweep over alpha against alpha, a line per n or lambda (the
    error clipped at 0.55); no sweep: the error per episode, a line per row."""
    import plotext as plt

    from tui.lab.series import PLOT_COLORS

    plt.clear_figure()
    plt.theme("clear")
    sweep = [r for r in results if "alpha" in r.row.varied]
    if sweep:
        other = next((k for k in ("n", "lambda") if any(k in r.row.varied for r in sweep)), None)
        lines: dict[str, list[Result]] = {}
        for r in sweep:
            name = f"{other} {r.row.varied[other]:g}" if other else r.row.label.split(" α ")[0]
            lines.setdefault(name, []).append(r)
        plt.title(f"RMS error, averaged over episodes 1-{results[0].errors.shape[1] - 1} and "
                  f"the runs, against alpha (clipped at {CLIP})")
        plt.xlabel("alpha")
        for i, (name, line) in enumerate(lines.items()):
            xs = [float(r.row.varied["alpha"]) for r in line]
            ys = [min(r.mean, CLIP) if math.isfinite(r.mean) else CLIP for r in line]
            color = PLOT_COLORS[i % len(PLOT_COLORS)]
            plt.plot(xs, ys, color=color, marker="braille", label=name)
        lowest = min((min(r.mean for r in line) for line in lines.values()), default=0.25)
        plt.ylim(min(0.25, math.floor(lowest * 20) / 20), CLIP)  # (0.25-0.55 in the book)
    else:
        plt.title("RMS error against the true values, averaged over runs, per episode")
        plt.xlabel("episode")
        for i, r in enumerate(results):
            color = PLOT_COLORS[i % len(PLOT_COLORS)]
            ys = [float(x) for x in r.curve]
            plt.plot(list(range(len(ys))), ys, color=color, marker="braille", label=r.row.label)
    draw(plt, stream, 28)
