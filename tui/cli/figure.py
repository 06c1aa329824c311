"""``tabrl-tui train`` with ``[[measure]]`` tables: a parameter study as the book draws it.

Each measure (Figure 6.3's "interim": 50,000 runs of 100 episodes; "asymptotic": 10 runs of
100,000) is run for every agent and every value of the studied setting; each point is the
mean return over all its episodes and runs, with a 95% interval over runs. The points come
back as a table, a plotext figure (performance against the studied setting, one line per
agent and measure), a CSV file and, with ``--json``, JSON.
"""

from __future__ import annotations

import csv
import math
import sys
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from tui.cli.options import Study
from tui.cli.study import (
    TRAIN,
    Progress,
    Worlds,
    ci95,
    count_cut,
    make_template,
    show_value,
    strict_json,
    study_jobs,
    used_value,
    varied_keys,
)
from tui.lab.config import ResolvedAgent
from tui.lab.files import replacing
from tui.lab.scenario import Measure


@dataclass(frozen=True, kw_only=True)
class Point:
    """One agent with one value of the studied setting, under one measure."""

    spec: ResolvedAgent
    measure: Measure
    varied: dict[str, Any]
    mean: float
    """mean return over every episode of every run"""
    ci: tuple[float, float]
    """95% interval of that mean over runs"""
    seed: int
    """run_batch(..., seed=seed) gives this point again"""
    updates: int
    updates_per_second: float
    cut: int
    """episodes that ran into --max-steps"""


def run_measures(study: Study, max_steps: int, no_mask: bool,
                 worlds: Worlds) -> list[Point]:
    from agents.batch import run_batch, warm_up

    draft = study.draft
    seed = draft.get("seed")
    jobs = study_jobs(study)
    varied = varied_keys(jobs)
    total = sum(m.runs * m.episodes for m in draft.measures) * len(jobs)
    points: list[Point] = []
    with Progress(total, unit="episodes") as progress:
        progress.note("compiling the batch engine (once per algorithm; cached afterwards)")
        warm_up(*(make_template(job, worlds) for job in jobs))
        done = 0
        for m_index, measure in enumerate(draft.measures):
            # chunks of at least two runs keep both cores busy; about 20 updates a job
            chunk = max(2, measure.runs // 20)
            for index, job in enumerate(jobs):
                world = worlds(job)
                template = job.make_agent(world.model.n_states, world.model.n_actions)
                settings = "".join(f" {k}={used_value(job, k)}" for k in varied)
                progress.note(f"{measure.name}: {job.label}{settings}")
                row_seed = int(np.random.SeedSequence([seed, m_index, index]).generate_state(1)[0])
                report = _report(progress, done, measure.episodes)
                result = run_batch(
                    world.model, template, runs=measure.runs, episodes=measure.episodes,
                    seed=row_seed, max_steps=max_steps, use_action_mask=not no_mask,
                    goal_states=world.goal, eval_episodes=0, chunk_runs=chunk,
                    progress=report,
                )
                per_run = result.returns.mean(axis=1)
                cut = count_cut(result.lengths, max_steps, world.model.time_limit)
                points.append(Point(
                    spec=job, measure=measure, varied={k: used_value(job, k) for k in varied},
                    mean=float(per_run.mean()), ci=ci95(per_run), seed=row_seed,
                    updates=result.updates, updates_per_second=result.updates_per_second,
                    cut=cut))
                done += measure.runs * measure.episodes
                progress.update(done)
    return points


def _report(progress: Progress, done: int, episodes: int) -> Callable[[int], None]:
    return lambda runs: progress.update(done + runs * episodes)


def _x_key(points: list[Point]) -> str | None:
    """The studied setting the figure runs along: the one varied numeric key."""
    keys = [k for k in (points[0].varied if points else {}) if k != "env"]
    if len(keys) != 1:
        return None
    values = [p.varied[keys[0]] for p in points]
    numeric = all(isinstance(v, int | float) and not isinstance(v, bool) for v in values)
    return keys[0] if numeric else None


def _lines(points: list[Point], x_key: str | None) -> dict[str, list[Point]]:
    """The points of each (measure, agent) line, in the order of the studied values."""
    lines: dict[str, list[Point]] = {}
    for p in points:
        name = f"{p.spec.algorithm} ({p.measure.name})"
        label = p.spec.label if x_key is None else _base_label(p.spec.label, x_key)
        lines.setdefault(f"{label} ({p.measure.name})" if label else name, []).append(p)
    return lines


def _base_label(label: str, key: str) -> str:
    """The agent's label without the studied setting (which the x axis shows)."""
    return " ".join(w for w in label.split() if not w.startswith(f"{key}="))


def print_points(points: list[Point], seed: int) -> None:
    from rich.console import Console
    from rich.table import Table

    measures = list(dict.fromkeys(p.measure for p in points))
    table = Table(title=f"{points[0].spec.env} · " + " · ".join(
        f"{m.name}: mean return over {m.runs:,} runs × {m.episodes:,} episodes"
        for m in measures) + f" · seed {seed}")
    table.add_column("agent")
    keys = list(points[0].varied)
    for key in keys:
        table.add_column(key, justify="right")
    for m in measures:
        table.add_column(m.name, justify="right")
        table.add_column("95% CI", justify="right")
    by_job: dict[str, dict[str, Point]] = {}
    for p in points:
        by_job.setdefault(repr((p.spec.label, p.varied)), {})[p.measure.name] = p
    for row in by_job.values():
        first = next(iter(row.values()))
        cells = [_base_label(first.spec.label, keys[0]) if len(keys) == 1 else first.spec.label]
        cells += [show_value(first.varied[k]) for k in keys]
        for m in measures:
            point = row.get(m.name)
            cells += ["—", "—"] if point is None else [f"{point.mean:.2f}", _interval(point.ci)]
        table.add_row(*cells)
    width = None if sys.stdout.isatty() else 120
    Console(width=width).print(table)


def _interval(ci: tuple[float, float]) -> str:
    lo, hi = ci
    return "—" if math.isnan(lo) else f"{lo:.2f} .. {hi:.2f}"


def plot_points(points: list[Point], stream: Any) -> None:
    import plotext as plt

    from tui.lab.series import PLOT_COLORS

    x_key = _x_key(points)
    if x_key is None:
        stream.write(f"{TRAIN}: no figure: the measures are drawn against one numeric "
                     "studied setting (e.g. alpha = [0.1, 0.2, ...])\n")
        return
    plt.clear_figure()
    plt.theme("clear")
    names = sorted({p.measure.name for p in points})
    plt.title(f"{' and '.join(names)} performance (mean return) against {x_key}")
    plt.xlabel(x_key)
    floor = _floor([p.mean for p in points])
    below = [p for p in points if p.mean < floor]
    for i, (label, line) in enumerate(_lines(points, x_key).items()):
        color = PLOT_COLORS[i % len(PLOT_COLORS)]
        marker = "braille" if line[0].measure == points[0].measure else "dot"
        xs = [float(p.varied[x_key]) for p in line]
        ys = [max(p.mean, floor) for p in line]
        plt.plot(xs, ys, color=color, marker=marker, label=label)
        plt.scatter(xs, ys, color=color, marker="●")
    xs = sorted({float(p.varied[x_key]) for p in points})
    plt.xticks(xs, [f"{x:g}" for x in xs])
    plt.plotsize(min(plt.terminal_width() or 100, 120), 28)
    text = plt.build()
    if not getattr(stream, "isatty", lambda: False)():
        text = plt.uncolorize(text)
    stream.write(text + "\n")
    if below:
        below_text = ", ".join(f"{_base_label(p.spec.label, x_key)} ({p.measure.name}) at {x_key} "
                          f"{show_value(p.varied[x_key])}: {p.mean:.1f}" for p in below)
        stream.write(f"below the figure (drawn at its floor, {floor:.1f}): {below_text}\n")


def _floor(values: list[float]) -> float:
    """The figure's lowest value: the lowest that is not far out (3 interquartile ranges
    below the lower quartile), so one diverging point does not flatten every other line."""
    q1, q3 = np.percentile(values, [25, 75])
    inside = [v for v in values if v >= q1 - 3 * (q3 - q1)]
    return min(inside) if inside else min(values)


def write_points_csv(path: Path, points: list[Point]) -> None:
    """One line per point; written to a temporary name, then renamed."""
    keys = list(points[0].varied) if points else []
    with replacing(path, "w", newline="", encoding="utf-8") as f:
        writer = csv.writer(f)
        writer.writerow(["measure", "agent", *keys, "runs", "episodes", "mean_return",
                         "ci95_low", "ci95_high", "seed", "label"])
        for p in points:
            writer.writerow([p.measure.name, p.spec.algorithm,
                             *(show_value(p.varied[k]) for k in keys), p.measure.runs,
                             p.measure.episodes, f"{p.mean:.6g}", f"{p.ci[0]:.6g}",
                             f"{p.ci[1]:.6g}", p.seed, p.spec.label])


def points_json(points: list[Point], seed: int) -> str:
    return strict_json({
        "seed": seed,
        "measures": [{"name": m.name, "runs": m.runs, "episodes": m.episodes}
                     for m in dict.fromkeys(p.measure for p in points)],
        "points": [{
            "measure": p.measure.name, "agent": p.spec.algorithm, "label": p.spec.label,
            "env": p.spec.env, "varied": {k: p.varied[k] for k in p.varied},
            "mean_return": p.mean,
            "ci95": None if math.isnan(p.ci[0]) else list(p.ci), "seed": p.seed,
            "updates": p.updates, "updates_per_second": p.updates_per_second,
            "episodes_cut": p.cut,
        } for p in points],
    })
