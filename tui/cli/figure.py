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
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from tui.cli.options import Study
from tui.cli.parts import POINT, UNTIL, PointPart, Task, pilot, run_here
from tui.cli.study import (
    TRAIN,
    Progress,
    Worlds,
    ci95,
    make_template,
    ready_engine,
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
    """mean return over every episode of every run (an ``until`` measure: mean updates
    over the runs that got there)"""
    ci: tuple[float, float]
    """95% interval of that mean over runs"""
    seed: int
    """run_batch(..., seed=seed) gives this point again"""
    updates: int
    updates_per_second: float
    cut: int
    """episodes that ran into --max-steps"""
    states: int = 0
    """the states reachable from the world's start"""
    reached: int | None = None
    """an ``until`` measure: how many runs got there within its episodes"""


def run_measures(study: Study, max_steps: int, no_mask: bool, worlds: Worlds,
                 cluster: Any = None) -> list[Point]:
    """Every point's runs, as tasks (tui.cli.parts): here one after another, or on
    ``cluster``; each point is a number per run, merged in run order."""
    from agents.planning import reachable_states

    draft = study.draft
    seed = draft.get("seed")
    jobs = study_jobs(study)
    varied = varied_keys(jobs)
    total = sum(m.runs * m.episodes for m in draft.measures) * len(jobs)
    firsts: list[Task] = []
    for m_index, measure in enumerate(draft.measures):
        for index, job in enumerate(jobs):
            row_seed = int(np.random.SeedSequence([seed, m_index, index]).generate_state(1)[0])
            firsts.append(pilot(Task(
                row=len(firsts), job=job, kind=UNTIL if measure.until else POINT, seed=row_seed,
                lo=0, hi=measure.runs, episodes=measure.episodes, max_steps=max_steps,
                use_mask=not no_mask, within=measure.within, runs=measure.runs)))
    measures = [m for m in draft.measures for _ in jobs]

    def note(task: Task) -> None:
        settings = "".join(f" {k}={used_value(task.job, k)}" for k in varied)
        progress.note(f"{measures[task.row].name}: {task.job.label}{settings}")

    def weight(task: Task) -> int:
        return task.size * task.episodes

    with Progress(total, unit="episodes") as progress:
        if cluster is None:
            ready_engine([make_template(job, worlds) for job in jobs], progress.say)
            parts = run_here(firsts, worlds, progress.update, note, weight)
        else:
            parts = cluster.run(firsts, progress, weight)
    points: list[Point] = []
    for first, measure, mixed in zip(firsts, measures, parts, strict=True):
        job = first.job
        row_parts = [p for p in mixed if isinstance(p, PointPart)]
        per_run = np.concatenate([p.per_run for p in row_parts])
        updates = sum(p.updates for p in row_parts)
        elapsed = sum(p.elapsed for p in row_parts)
        common: dict[str, Any] = {
            "spec": job, "measure": measure, "varied": {k: used_value(job, k) for k in varied},
            "seed": first.seed, "updates": updates,
            "updates_per_second": updates / elapsed if elapsed > 0 else 0.0}
        if first.kind == UNTIL:
            reached = np.concatenate([p.reached for p in row_parts if p.reached is not None])
            got = per_run[reached]
            world = worlds(job)
            points.append(Point(
                mean=float(got.mean()) if got.size else math.nan,
                ci=ci95(got) if got.size else (math.nan, math.nan), cut=0,
                states=reachable_states(world.model, world.start), reached=int(reached.sum()),
                **common))
        else:
            points.append(Point(mean=float(per_run.mean()), ci=ci95(per_run),
                                cut=sum(p.cut for p in row_parts), **common))
    return points


def check_until(study: Study, worlds: Worlds) -> None:
    """ValueError naming the env where an ``until`` measure cannot run: a world without a
    goal, one whose goal the start cannot reach, or one with timed changes."""
    from agents.planning import shortest_steps

    if not any(m.until for m in study.draft.measures):
        return
    for job in study_jobs(study):
        world = worlds(job)
        if world.goal is None:
            raise ValueError(f"{job.env}: until = \"near-optimal\" needs a world with a goal")
        if getattr(world.model, "changes", ()):
            raise ValueError(f"{job.env}: until = \"near-optimal\" needs a world without "
                             f"timed changes (each run's clock would differ)")
        if shortest_steps(world.model, world.start, world.goal) is None:
            raise ValueError(f"{job.env}: no goal can be reached from the start")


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
    from rich.text import Text

    measures = list(dict.fromkeys(p.measure for p in points))
    keys = list(points[0].varied)
    where = "" if "env" in keys else f"{points[0].spec.env} · "
    table = Table(title=Text(where + " · ".join(m.describe() for m in measures)
                             + f" · seed {seed}"))
    table.add_column("agent")
    for key in keys:
        table.add_column(key, justify="right")
    if "env" in keys:
        table.add_column("states", justify="right")
    for m in measures:
        table.add_column(m.name, justify="right")
        table.add_column("95% CI", justify="right")
        if m.until:
            table.add_column("runs there", justify="right")
    by_job: dict[str, dict[str, Point]] = {}
    for p in points:
        by_job.setdefault(repr((p.spec.label, p.varied)), {})[p.measure.name] = p
    for row in by_job.values():
        first = next(iter(row.values()))
        cells = [_base_label(first.spec.label, keys[0]) if len(keys) == 1 else first.spec.label]
        cells += [show_value(first.varied[k]) for k in keys]
        if "env" in keys:
            cells.append(f"{first.states:,}")
        for m in measures:
            point = row.get(m.name)
            if point is None:
                cells += ["—", "—"] + (["—"] if m.until else [])
            elif m.until:
                cells += [_count(point.mean), _interval(point.ci, 0),
                          f"{point.reached}/{m.runs}"]
            else:
                cells += [f"{point.mean:.2f}", _interval(point.ci)]
        table.add_row(*(Text(cell) for cell in cells))  # (labels are plain text: no markup)
    width = None if sys.stdout.isatty() else 120
    Console(width=width).print(table)


def _interval(ci: tuple[float, float], digits: int = 2) -> str:
    lo, hi = ci
    return "—" if math.isnan(lo) else f"{lo:,.{digits}f} .. {hi:,.{digits}f}"


def _count(x: float) -> str:
    return "—" if math.isnan(x) else f"{x:,.0f}"


def plot_points(points: list[Point], stream: Any) -> None:
    import plotext as plt

    from tui.lab.series import PLOT_COLORS

    x_key = _x_key(points)
    if x_key is None and "env" in points[0].varied and points[0].measure.until:
        _plot_sizes(points, stream)  # Example 8.4: updates against the world's size
        return
    if x_key is None:
        stream.write(f"{TRAIN}: no figure: the measures are drawn against one numeric "
                     "studied setting (e.g. alpha = [0.1, 0.2, ...])\n")
        return
    plt.clear_figure()
    plt.theme("clear")
    names = sorted({p.measure.name for p in points})
    unit = "mean return" if not points[0].measure.until else "mean updates"
    plt.title(f"{' and '.join(names)} performance ({unit}) against {x_key}")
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
    draw(plt, stream, 28)
    if below:
        below_text = ", ".join(f"{_base_label(p.spec.label, x_key)} ({p.measure.name}) at {x_key} "
                          f"{show_value(p.varied[x_key])}: {p.mean:.1f}" for p in below)
        stream.write(f"below the figure (drawn at its floor, {floor:.1f}): {below_text}\n")


def _plot_sizes(points: list[Point], stream: Any) -> None:
    """Updates until near-optimal against the number of states, both on log scales (the
    book's Example 8.4 figure), one line per agent."""
    import plotext as plt

    from tui.lab.series import PLOT_COLORS

    plt.clear_figure()
    plt.theme("clear")
    measure = points[0].measure
    plt.title(f"updates until the greedy path is within {measure.within:.0%} of the shortest "
              f"(log) against states (log)")
    plt.xlabel("states")
    lines: dict[str, list[Point]] = {}
    for p in points:
        if p.measure == measure and not math.isnan(p.mean):
            lines.setdefault(p.spec.label.split(" · ")[0], []).append(p)
    for i, (label, line) in enumerate(lines.items()):
        line.sort(key=lambda p: p.states)
        xs = [math.log10(p.states) for p in line]
        ys = [math.log10(max(p.mean, 1.0)) for p in line]
        color = PLOT_COLORS[i % len(PLOT_COLORS)]
        plt.plot(xs, ys, color=color, marker="braille", label=label)
        plt.scatter(xs, ys, color=color, marker="●")
    sizes = sorted({p.states for p in points})
    plt.xticks([math.log10(s) for s in sizes], [f"{s:,}" for s in sizes])
    means = [p.mean for p in points if not math.isnan(p.mean)]
    if means:
        lo, hi = math.floor(math.log10(max(min(means), 1.0))), math.ceil(math.log10(max(means)))
        ticks = list(range(lo, max(hi, lo + 1) + 1))
        plt.yticks(ticks, [f"1e{t}" for t in ticks])
    draw(plt, stream, 24)


def draw(plt: Any, stream: Any, height: int) -> None:
    """The figure built at ``height`` rows, coloured only on a terminal, onto ``stream``."""
    plt.plotsize(min(plt.terminal_width() or 100, 120), height)
    text = plt.build()
    if not getattr(stream, "isatty", lambda: False)():
        text = plt.uncolorize(text)
    stream.write(text + "\n")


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
        until = any(p.measure.until for p in points)
        writer.writerow(["measure", "agent", *keys, "runs", "episodes",
                         "mean" if until else "mean_return", "ci95_low", "ci95_high", "seed",
                         "label"]
                        + (["unit", "runs_there", "states"] if until else []))
        for p in points:
            writer.writerow([p.measure.name, p.spec.algorithm,
                             *(show_value(p.varied[k]) for k in keys), p.measure.runs,
                             p.measure.episodes, f"{p.mean:.6g}", f"{p.ci[0]:.6g}",
                             f"{p.ci[1]:.6g}", p.seed, p.spec.label]
                            + ([p.measure.unit, p.reached, p.states] if until else []))


def point_claims(checks: Any, points: list[Point]) -> list[Any]:
    """The scenario's checks of its [[measure]] points (``measure`` names a table), each
    comparing two agents at every setting the study runs, in the study's order."""
    from tui.lab.checks import evaluate_points

    out = []
    for check in checks:
        if not check.point:
            continue

        def of(label: str, check: Any = check) -> list[tuple[str, float]]:
            return [(_where(p), p.mean) for p in points
                    if p.measure.name == check.measure and p.spec.label == label]

        out.append(evaluate_points(check, of(check.agent), of(check.above)))
    return out


def _where(point: Point) -> str:
    """A point's setting in a few words (its world's states where the world varies)."""
    if "env" in point.varied and point.states:
        return f"{point.states:,} states"
    return ", ".join(f"{k} {show_value(v)}" for k, v in point.varied.items() if v is not None)


def points_json(points: list[Point], seed: int, claims: Any = ()) -> str:
    return strict_json({
        "seed": seed,
        "measures": [{"name": m.name, "runs": m.runs, "episodes": m.episodes,
                      **({"until": m.until, "within": m.within} if m.until else {})}
                     for m in dict.fromkeys(p.measure for p in points)],
        "points": [{
            "measure": p.measure.name, "agent": p.spec.algorithm, "label": p.spec.label,
            "env": p.spec.env, "varied": {k: p.varied[k] for k in p.varied},
            **({"mean_updates": p.mean, "runs_there": p.reached, "states": p.states,
                "within": p.measure.within} if p.measure.until else {"mean_return": p.mean}),
            "ci95": None if math.isnan(p.ci[0]) else list(p.ci), "seed": p.seed,
            "updates": p.updates, "updates_per_second": p.updates_per_second,
            "episodes_cut": p.cut,
        } for p in points],
        **({"claims": [{"holds": c.holds, "text": c.text} for c in claims]} if claims else {}),
    })
