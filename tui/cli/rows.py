"""What ``tabrl-tui train`` reports: one :class:`Row` per agent and combination of
settings (its sums over runs, merged from its tasks' parts), and the row as a table, JSON,
CSV and a plot."""

from __future__ import annotations

import csv
import math
import sys
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from agents.records import Episodes
from tui.cli.study import (
    TRAIN,
    ci95,
    show_value,
    strict_json,
)
from tui.lab.config import ResolvedAgent
from tui.lab.files import replacing
from tui.lab.measures import (
    Measure,
    Series,
    Stats,
    band,
    series,
    summary,
)

LAST = 100
#: more varied settings than this share one "settings" column in the table
MAX_SETTING_COLUMNS = 3


@dataclass(kw_only=True)
class Row:
    """One agent with one combination of settings, and its results: per episode, sums over
    its runs (merged from the tasks' parts in run order); per run, a few numbers."""

    spec: ResolvedAgent
    env_id: str
    seed: int
    """the batch engine's seed for this row: run_batch(..., seed=seed) gives it again"""
    runs: int
    episodes: int
    stats: dict[str, Stats]
    """per episode: "return", "length", and the measure's own where it is another"""
    last_returns: np.ndarray
    """(R,) each run's mean return over the last (up to) 100 episodes"""
    success_count: int
    """episodes among every run's last 100 that reached a goal"""
    measure_last: np.ndarray
    """(R,) each run's measure over its last 100 episodes (NaN: none counted)"""
    has_goal: bool
    greedy: np.ndarray
    start_value: float
    """the learned value of the start state, max_a Q(s0, a), averaged over runs"""
    start_optimal: float | None
    """V*(s0) by value iteration with the agent's gamma (None where it does not converge)"""
    updates_per_second: float
    varied: dict[str, Any]
    """the settings that differ between rows, by key (None where this row has no use for it)"""
    cut: int
    """episodes that ran into --max-steps (0 where the env's own time limit comes first)"""
    tables: dict[str, np.ndarray] | None = None
    """every run's final tables by name (R, S, A), with --save-q"""
    measure: Measure | None = None
    """the measure reported (--metric), resolved on this row's world"""
    step_runs: Episodes | None = None
    """every run's episodes, kept only for a time-step measure (its grid is every run's)"""
    greedy_runs: Any = None
    """how the greedy episodes after training went (agents.batch.Greedy)"""

    @property
    def agent(self) -> str:
        return self.spec.algorithm

    @property
    def label(self) -> str:
        return self.spec.label

    @property
    def params(self) -> dict[str, Any]:
        return self.spec.settings.relevant(self.spec.algorithm)

    def last(self) -> np.ndarray:
        """Per run: the mean return over the last (up to) 100 episodes."""
        return self.last_returns

    def mean_last(self) -> float:
        return float(self.last().mean())

    def ci_last(self) -> tuple[float, float]:
        return ci95(self.last())

    def success_last(self) -> float | None:
        if not self.has_goal:
            return None
        return self.success_count / (self.runs * min(LAST, self.episodes))

    def measure_label(self) -> str:
        return self.measure.label if self.measure is not None else "return per episode"

    def band(self, name: str) -> tuple[np.ndarray, ...]:
        """Mean, std, low and high per episode of "return", "length" or the measure's."""
        return self.stats[name].band()

    def curve(self) -> Series:
        """The measure's mean curve over runs, with its band."""
        assert self.measure is not None
        if self.measure.per_step:
            assert self.step_runs is not None
            return series(self.measure, self.step_runs)
        return self.stats[self.measure.name].series(self.runs)

    def summary(self) -> tuple[float, float, float, str]:
        """The measure over the last 100 episodes (a time-step one: by the last common
        step): mean, 95% interval, and what it is over."""
        assert self.measure is not None
        if self.measure.per_step:
            assert self.step_runs is not None
            return summary(self.measure, self.step_runs)
        over = f"last {min(LAST, self.episodes)}"
        per = self.measure_last[np.isfinite(self.measure_last)]
        if per.size == 0:
            return math.nan, math.nan, math.nan, over
        mean, _std, low, high = (float(x[0]) for x in band(per[:, None]))
        return mean, low, high, over

    def greedy_text(self) -> str:
        """The greedy episodes after training: where the world has a goal, the mean length
        of those that reach it and how many do ("13.0 · 20/20"), and how many loop to the
        step cap ("loops in 3 of 20"); else the mean greedy return."""
        g = self.greedy_runs
        if g is None or not self.has_goal:
            return _fmt(float(self.greedy.mean()))
        total = int(g.reached.size * g.episodes)
        reached, loops = int(g.reached.sum()), int(g.loops.sum())
        parts = []
        if reached:
            parts.append(f"{g.reached_steps.sum() / reached:.1f} · {reached}/{total}")
        if loops:
            parts.append(f"loops in {loops} of {total}")
        if not parts:
            parts.append(f"0/{total} reach")
        return " · ".join(parts)

    def greedy_json(self) -> dict[str, Any] | None:
        g = self.greedy_runs
        if g is None:
            return None
        reached = int(g.reached.sum())
        return {"episodes": int(g.reached.size * g.episodes), "reached_goal": reached,
                "mean_steps_reaching": float(g.reached_steps.sum() / reached) if reached else None,
                "loops": int(g.loops.sum())}


def _measured(row: Row) -> bool:
    """Whether the row reports a measure besides the return."""
    return row.measure is not None and row.measure.name != "return"


def report_cuts(rows: list[Row], max_steps: int) -> None:
    """One line on stderr naming the agents whose episodes --max-steps cut."""
    cut = [f"{row.label} {row.cut}" for row in rows if row.cut]
    if cut:
        sys.stderr.write(f"{TRAIN}: episodes cut at {max_steps:,} steps (--max-steps): "
                         f"{', '.join(cut)}\n")


def _fmt(x: float | None, digits: int = 2) -> str:
    return "—" if x is None or not math.isfinite(x) else f"{x:.{digits}f}"


def _title(rows: list[Row], runs: int, episodes: int, seed: int) -> str:
    envs_ = list(dict.fromkeys(row.env_id for row in rows))
    where = envs_[0] if len(envs_) == 1 else f"{len(envs_)} envs"
    return f"{where} · {runs} runs × {episodes} episodes · seed {seed}"


def print_table(rows: list[Row], runs: int, episodes: int, seed: int) -> None:
    from rich.console import Console
    from rich.table import Table
    from rich.text import Text

    table = Table(title=Text(_title(rows, runs, episodes, seed)))
    table.add_column("agent")
    varied = list(rows[0].varied) if rows else []
    together = len(varied) > MAX_SETTING_COLUMNS
    if together:
        table.add_column("settings")
    else:
        for name in varied:
            table.add_column(name, justify="right")
    table.add_column(f"return, last {min(LAST, episodes)}", justify="right")
    table.add_column("95% CI", justify="right")
    extra = rows[0].measure if rows and _measured(rows[0]) else None
    if extra is not None:
        over = rows[0].summary()[3]
        short = {"length": "steps", "success": "success", "cumulative-reward": "reward"}
        name = short.get(extra.name, extra.label if extra.state is not None else extra.name)
        table.add_column(f"{name} {over}" if extra.per_step else f"{name}, {over}",
                         justify="right")
    table.add_column("success", justify="right")
    table.add_column("greedy: steps · reached" if any(r.has_goal for r in rows) else "greedy",
                     justify="right")
    table.add_column("V(s₀) / V*", justify="right")
    table.add_column("updates/s", justify="right")
    for row in rows:
        lo, hi = row.ci_last()
        success = row.success_last()
        half = "—" if not math.isfinite(lo) else f"± {(hi - lo) / 2:.2f}"
        if together:
            settings = [", ".join(f"{k}={show_value(v)}" for k, v in row.varied.items() if v is not None)]
        else:
            settings = [show_value(row.varied[n]) for n in varied]
        measured = []
        if extra is not None:
            measured = [_measure_cell(row)]
        cells = [row.label, *settings, _fmt(row.mean_last()), half, *measured,
                 "—" if success is None else f"{success:.1%}", row.greedy_text(),
                 f"{_fmt(row.start_value)} / {_fmt(row.start_optimal)}",
                 f"{row.updates_per_second:.3g}"]
        table.add_row(*(Text(cell) for cell in cells))  # (labels are plain text: no markup)
    # a pipe or a file gets 120 columns, not rich's 80: the table stays one line a row
    Console(width=None if sys.stdout.isatty() else 120).print(table)


def _measure_cell(row: Row) -> str:
    assert row.measure is not None
    mean, low, high, _ = row.summary()
    unit = "%" if row.measure.share else ""
    if not math.isfinite(mean):
        return "—"
    half = f" ± {(high - low) / 2:.2f}" if math.isfinite(low) else ""
    return f"{mean:.2f}{unit}{half}"


def _measure_json(row: Row) -> dict[str, Any] | None:
    if row.measure is None:
        return None
    m = row.measure
    curve = row.curve()
    mean, low, high, over = row.summary()
    out: dict[str, Any] = {"name": m.name, "spec": m.spec, "label": row.measure_label(),
                           "x": m.x_label, "over": over, "mean": mean,
                           "ci95": [low, high] if math.isfinite(low) else None,
                           "curve": curve.mean.tolist()}
    if m.per_step:
        out["steps"] = curve.x.astype(int).tolist()
    return out


def to_json(rows: list[Row], env: str, runs: int, episodes: int, seed: int,
            claims: Sequence[Any] = ()) -> str:
    results = []
    for row in rows:
        lo, hi = row.ci_last()
        results.append({
            "agent": row.agent,
            "label": row.label,
            "env": row.env_id,
            "settings": row.spec.spec(),
            "params": row.params,
            "varied": row.varied,
            "seed": row.seed,
            "mean_return_last_100": row.mean_last(),
            "ci95_last_100": [lo, hi] if math.isfinite(lo) else None,
            "success_rate_last_100": row.success_last(),
            "returns_mean": row.band("return")[0].tolist(),
            "lengths_mean": row.band("length")[0].tolist(),
            "greedy_return": float(row.greedy.mean()),
            "greedy": row.greedy_json(),
            "metric": _measure_json(row),
            "start_value": row.start_value,
            "start_value_optimal": row.start_optimal,
            "episodes_cut": row.cut,
            "updates_per_second": row.updates_per_second,
        })
    envs_ = list(dict.fromkeys(row.env_id for row in rows))
    out = {"env": envs_[0] if len(envs_) == 1 else env, "episodes": episodes, "runs": runs,
           "seed": seed, "results": results}
    if claims:  # (the scenario's [[check]] tables, checked on these runs)
        out["claims"] = [{"holds": c.holds, "text": c.text} for c in claims]
    return strict_json(out)


def _stat_names(name: str) -> list[str]:
    name = name.replace("-", "_")
    return [f"{name}_mean", f"{name}_std", f"{name}_ci95_low", f"{name}_ci95_high"]


def write_csv(path: Path, rows: list[Row]) -> None:
    """Per episode and agent: mean, std and 95% interval of return and length (and of the
    measure, where --metric names another per-episode one); for a time-step measure
    (episodes, cumulative-reward), per sampled time step instead: that measure's. Written
    to a temporary file beside ``path`` and renamed into place."""
    measure = rows[0].measure if rows and _measured(rows[0]) else None
    with replacing(path, "w", newline="") as handle:
        writer = csv.writer(handle)
        varied = list(rows[0].varied) if rows else []
        if measure is not None and measure.per_step:
            writer.writerow(["agent", *varied, "step", *_stat_names(measure.name), "label"])
            for row in rows:
                curve = row.curve()
                for i, step in enumerate(curve.x):
                    values = [f"{col[i]:.6g}" for col in (curve.mean, curve.std, curve.low,
                                                          curve.high)]
                    writer.writerow([row.agent, *(show_value(row.varied[n]) for n in varied),
                                     int(step), *values, row.label])
            return
        extra = _stat_names(measure.name) if measure is not None else []
        writer.writerow(["agent", *varied, "episode", *_stat_names("return"),
                         *_stat_names("length"), *extra, "label"])
        for row in rows:
            stats = [row.band("return"), row.band("length")]
            if measure is not None:
                curve = row.curve()
                stats.append((curve.mean, curve.std, curve.low, curve.high))
            for e in range(row.episodes):
                values = [f"{col[e]:.6g}" for block in stats for col in block]
                writer.writerow([row.agent, *(show_value(row.varied[n]) for n in varied), e + 1,
                                 *values, row.label])


def plot(rows: list[Row], stream: Any) -> None:
    import plotext as plt

    from tui.lab.series import PLOT_COLORS, moving_average, nice_ticks

    measure = rows[0].measure if rows and _measured(rows[0]) else None
    plt.clear_figure()
    plt.theme("clear")
    what = "mean return per episode" if measure is None else f"mean {rows[0].measure_label()}"
    plt.title(f"{what}, with its 95% confidence band")
    plt.xlabel("episode" if measure is None else measure.x_label)
    for i, row in enumerate(rows):
        if measure is None:
            mean, _, lo, hi = row.band("return")
            x = list(range(1, mean.size + 1))
        else:
            curve = row.curve()
            mean, lo, hi = curve.mean, curve.low, curve.high
            x = curve.x.tolist()
        color = PLOT_COLORS[i % len(PLOT_COLORS)]
        window = max(1, mean.size // 50)
        label = row.label + "".join(f" {k}={show_value(v)}" for k, v in row.varied.items()
                                    if v is not None and f"{k}=" not in row.label)
        if row.runs > 1:
            plt.plot(x, moving_average(lo, window).tolist(), color=color, marker="dot")
            plt.plot(x, moving_average(hi, window).tolist(), color=color, marker="dot")
        plt.plot(x, moving_average(mean, window).tolist(), color=color, marker="braille",
                 label=label)
    span = rows[0].episodes if rows else 1
    if measure is not None and measure.per_step:
        span = int(max(row.curve().x[-1] for row in rows)) or 1
    ticks = nice_ticks(span)
    plt.xticks([float(t) for t in ticks], [str(t) for t in ticks])
    plt.plotsize(min(plt.terminal_width() or 100, 120), 25)
    text = plt.build()
    if not getattr(stream, "isatty", lambda: False)():
        text = plt.uncolorize(text)
    stream.write(text + "\n")
