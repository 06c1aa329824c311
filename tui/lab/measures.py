"""The book's measures: what an experiment plots, averaged over runs, in its own units.

A measure is named as ``NAME`` or ``NAME:STATE[:ACTION]``:

==================  =====================================================  ==========
name                per run                                                 against
==================  =====================================================  ==========
return              the return of each episode (today's curve)             episode
length              steps per episode (chapter 8's mazes)                  episode
success             1 if the episode ended in a goal, else 0 (as a %)      episode
action-share        the share of ACTION among the actions taken at STATE   episode
                    in each episode, as a % (Figure 6.5: left from A);
                    episodes that never visit STATE are left out
value               max_a Q(STATE, a) at the end of each episode           episode
                    (default STATE: the start; Double Q: the mean table)
episodes            episodes completed by each time step (Example 6.5)     time step
cumulative-reward   the reward of the episodes completed by each time      time step
                    step (chapter 8's blocking and shortcut mazes)
==================  =====================================================  ==========

STATE is a state's number, its name (maxbias: ``A``, ``B``), ``ROW,COL`` on a grid, or
``start``; ACTION a number or a name (``left``, ``up``; maxbias's ``left``/``right``).
Per-episode measures are averaged over runs episode by episode; the time-step measures at
common time steps, up to the step every run reached. Nothing here imports textual.
"""

from __future__ import annotations

import math
import re
from dataclasses import dataclass
from typing import Any

import numpy as np

from agents.records import Episodes
from tui.lab.series import APP_MEASURES, moving_average

Z95 = 1.959963984540054

@dataclass(frozen=True)
class Kind:
    """One kind of measure, once: its name, what one run gives, its axis and unit, and how
    it is read from what was recorded per episode (a batch's :class:`Episodes`, a lane's
    history in the app). ``train``, the app's curves and the claims' checks all ask it."""

    name: str
    gives: str
    """what one run gives, per episode or time step ("return per episode")"""
    x: str = "episode"
    """its axis: episode or time step"""
    share: bool = False
    """a share shown as a % (0 to 100)"""
    curve_label: str = ""
    """what its curve is called where it probes no state"""
    column: str = ""
    """the per-episode record it reads (Episodes' and the lane history's column)"""
    scale: float = 1.0
    least: float = -math.inf
    """what it can never be below (a count of steps or episodes, a share: 0)"""
    log_axis: bool = False
    """a figure of it spanning decades is drawn on a log axis (steps per episode)"""

    @property
    def per_step(self) -> bool:
        return self.x == "time step"

    def per_run(self, runs: Episodes) -> tuple[np.ndarray, np.ndarray | None]:
        """(R, E) per-episode values, and which of them count (None: all)."""
        return getattr(runs, self.column).astype(float) * self.scale, None

    def at_steps(self, runs: Episodes, grid: np.ndarray) -> np.ndarray:
        """(R, len(grid)) its value at each time step of ``grid`` (a time-step measure)."""
        raise ValueError(f"{self.name} is a per-episode measure")

    def points(self, history: Any, width: int) -> tuple[np.ndarray, np.ndarray]:
        """A lane's history in this measure: (each point's value, the trailing average
        over ``width`` points)."""
        y = history.column(self.column) * self.scale
        return y, moving_average(y, width)

    def from_history(self, x: np.ndarray, returns: np.ndarray, lengths: np.ndarray,
                     stride: int) -> tuple[np.ndarray, np.ndarray]:
        """A lane's curve from its history's points (each the mean of ``stride`` episodes,
        centred on episode ``x``): per episode, or against the time step each point's
        last episode ended at."""
        return x, returns if self.column == "returns" else lengths


class ActionShare(Kind):
    """The probed action's share among the actions taken at the probed state: a ratio of
    sums, over the episodes that visited it."""

    def per_run(self, runs: Episodes) -> tuple[np.ndarray, np.ndarray | None]:
        assert runs.visits is not None and runs.hits is not None
        visited = runs.visits > 0
        with np.errstate(invalid="ignore", divide="ignore"):
            share = np.where(visited, 100.0 * runs.hits / np.maximum(runs.visits, 1), np.nan)
        return share, visited

    def points(self, history: Any, width: int) -> tuple[np.ndarray, np.ndarray]:
        visits, hits = history.column("visits"), history.column("hits")
        with np.errstate(invalid="ignore", divide="ignore"):
            y = np.where(visits > 0, 100.0 * hits / np.maximum(visits, 1e-300), np.nan)
            seen = moving_average(visits, width)
            avg = np.where(seen > 0, 100.0 * moving_average(hits, width)
                           / np.maximum(seen, 1e-300), np.nan)
        return y, avg


class AgainstSteps(Kind):
    """A time-step measure: the episodes completed by each step, or the reward they
    brought (``column``: "" or "returns")."""

    def per_run(self, runs: Episodes) -> tuple[np.ndarray, np.ndarray | None]:
        raise ValueError(f"{self.name} is a time-step measure")

    def at_steps(self, runs: Episodes, grid: np.ndarray) -> np.ndarray:
        ends = np.cumsum(runs.lengths, axis=1)
        out = np.zeros((ends.shape[0], grid.size))
        for r in range(ends.shape[0]):
            done = np.searchsorted(ends[r], grid, side="right")  # episodes ended by step t
            if not self.column:
                out[r] = done
            else:
                out[r] = np.concatenate([[0.0], np.cumsum(runs.returns[r])])[done]
        return out

    def points(self, history: Any, width: int) -> tuple[np.ndarray, np.ndarray]:
        raise ValueError(f"{self.name} is drawn against time steps, not per episode")

    def from_history(self, x: np.ndarray, returns: np.ndarray, lengths: np.ndarray,
                     stride: int) -> tuple[np.ndarray, np.ndarray]:
        steps = np.concatenate([[0.0], np.cumsum(lengths * stride)])  # (from step 0: none yet)
        if not self.column:
            return steps, np.arange(x.size + 1, dtype=float) * stride
        return steps, np.concatenate([[0.0], np.cumsum(returns * stride)])


#: every measure, by name
KINDS: dict[str, Kind] = {k.name: k for k in (
    Kind("return", "return per episode", curve_label="return per episode", column="returns"),
    Kind("length", "steps per episode", curve_label="steps per episode", column="lengths",
         least=0.0, log_axis=True),
    Kind("success", "episodes reaching the goal", share=True, column="successes", scale=100.0,
         curve_label="% of episodes reaching the goal", least=0.0),
    ActionShare("action-share", "share of an action at a state", share=True, least=0.0),
    Kind("value", "max_a Q(s, a) at the episode's end", column="values"),
    AgainstSteps("episodes", "episodes completed", "time step",
                 curve_label="episodes completed", least=0.0),
    AgainstSteps("cumulative-reward", "cumulative reward", "time step",
                 curve_label="cumulative reward", column="returns"),
)}
NAMES = tuple(KINDS)
#: at most this many time steps are sampled for a time-step measure's curve
TIME_POINTS = 1000


class MeasureError(ValueError):
    """A measure that cannot be used (its message is one line, for the user)."""


@dataclass(frozen=True)
class Measure:
    """One measure, resolved against a world: which state and action it probes."""

    name: str
    state: int | None = None
    """the probed state (action-share, value); None: not probed"""
    action: int | None = None
    """the probed action (action-share)"""
    label: str = ""
    """what the curve shows, with the state and action named: "% left from A" """

    @property
    def kind(self) -> Kind:
        return KINDS[self.name]

    @property
    def per_step(self) -> bool:
        """Whether it is plotted against time steps (else against episodes)."""
        return self.kind.per_step

    @property
    def share(self) -> bool:
        return self.kind.share

    @property
    def x_label(self) -> str:
        return self.kind.x

    @property
    def spec(self) -> str:
        """The measure as it is written (``action-share:0:0``)."""
        parts = [self.name]
        if self.state is not None:
            parts.append(str(self.state))
        if self.action is not None:
            parts.append(str(self.action))
        return ":".join(parts)


_WHOLE = re.compile(r"-?[0-9]+")


def _state(text: str, layout: object, start: int, n_states: int) -> int:
    names = list(getattr(layout, "state_names", ()) or ())
    if text in ("start", "s0"):
        return start
    if _WHOLE.fullmatch(text):  # (ASCII digits: "①" is a digit to str.isdigit, not to int)
        s = int(text)
        if not 0 <= s < n_states:
            raise MeasureError(f"state {s} is not one of the world's {n_states} states")
        return s
    if text in names:
        return names.index(text)
    if "," in text and getattr(layout, "cols", None):
        try:
            row, col = (int(x) for x in text.split(","))
        except ValueError:
            raise MeasureError(f"state {text!r}: ROW,COL needs two numbers") from None
        rows, cols = getattr(layout, "rows", 0) or 0, getattr(layout, "cols", 0) or 0
        if not (0 <= row < rows and 0 <= col < cols):
            raise MeasureError(f"state {text}: the grid has {rows} rows and {cols} columns")
        return row * cols + col
    known = ", ".join(names[:6]) if names else "a number, ROW,COL"
    raise MeasureError(f"unknown state {text!r} (use start, {known})")


def _action(text: str, layout: object, n_actions: int) -> int:
    names = [str(n) for n in getattr(layout, "action_names", ()) or ()]
    if _WHOLE.fullmatch(text) and not text.startswith("-"):
        a = int(text)
        if not 0 <= a < n_actions:
            raise MeasureError(f"action {a} is not one of the world's {n_actions} actions")
        return a
    for i, name in enumerate(names):  # the name, or its first word ("left (A) / b1")
        if text == name or text == name.split(" ")[0]:
            return i
    for named in getattr(layout, "state_actions", ()) or ():  # a state's own (maxbias: b3)
        if text in named:
            return named.index(text)
    shown = ", ".join(n.split(" ")[0] for n in names[:8])
    raise MeasureError(f"unknown action {text!r} (the world's actions: {shown})")


def state_name(layout: object, state: int) -> str:
    """A state as a person names it: its name (maxbias's ``A``), its (row,col) on a grid
    (Taxi's too: where the taxi is), else its number."""
    names = getattr(layout, "state_names", ()) or ()
    if state < len(names) and names[state]:
        return str(names[state])
    position = getattr(layout, "position", None)
    where = position(state) if callable(position) else None
    if where is not None:
        return f"({where[0]},{where[1]})"
    return str(state)


def action_name(layout: object, action: int) -> str:
    names = getattr(layout, "action_names", ()) or ()
    return str(names[action]).split(" ")[0] if action < len(names) else str(action)


def check_name(text: str) -> str:
    """``text``'s measure name, checked (MeasureError names the known ones)."""
    name = text.split(":", 1)[0].strip()
    if name not in KINDS:
        raise MeasureError(f"unknown measure {name!r}; known: {', '.join(NAMES)}")
    return name


def resolve(text: str, layout: object, start: int, n_states: int, n_actions: int,
            has_goal: bool = True) -> Measure:
    """The measure ``text`` names, on a world of that layout and start state."""
    name = check_name(text)
    parts = [p.strip() for p in text.split(":")[1:]]
    if name == "action-share":
        if len(parts) > 2:
            raise MeasureError(f"{text}: action-share takes STATE:ACTION")
        state = _state(parts[0], layout, start, n_states) if parts and parts[0] else start
        action = _action(parts[1], layout, n_actions) if len(parts) > 1 else 0
        label = f"% {action_name(layout, action)} from {state_name(layout, state)}"
        return Measure(name, state, action, label)
    if name == "value":
        if len(parts) > 1:
            raise MeasureError(f"{text}: value takes one STATE")
        state = _state(parts[0], layout, start, n_states) if parts and parts[0] else start
        return Measure(name, state, None, f"max Q({state_name(layout, state)}, ·)")
    if parts:
        raise MeasureError(f"{text}: {name} takes no state or action")
    if name == "success" and not has_goal:
        raise MeasureError("success: this world has no goal (use return, or action-share)")
    return Measure(name, None, None, KINDS[name].curve_label)


def resolve_on(text: str, layout: object, model: Any, has_goal: bool) -> Measure:
    """:func:`resolve` on a world given by its layout and transition model (its start:
    the most likely start state)."""
    return resolve(text, layout, int(np.argmax(model.start)), model.n_states, model.n_actions,
                   has_goal=has_goal)


@dataclass(frozen=True)
class Series:
    """A measure's curve over runs: x, the mean, and its 95% band (NaN where one run)."""

    x: np.ndarray
    mean: np.ndarray
    low: np.ndarray
    high: np.ndarray
    std: np.ndarray
    runs: int


def band(values: np.ndarray, counted: np.ndarray | None = None) -> tuple[np.ndarray, ...]:
    """Mean, std, low, high over axis 0 (only where ``counted``, when given)."""
    if counted is None:
        counted = np.ones(values.shape, dtype=bool)
    n = counted.sum(axis=0)
    with np.errstate(invalid="ignore", divide="ignore"):
        total = np.where(counted, values, 0.0).sum(axis=0)
        mean = np.where(n > 0, total / np.maximum(n, 1), np.nan)
        dev = np.where(counted, values - mean, 0.0)
        var = np.where(n > 1, (dev ** 2).sum(axis=0) / np.maximum(n - 1, 1), np.nan)
        std = np.sqrt(var)
        half = Z95 * std / np.sqrt(np.maximum(n, 1))
    return mean, std, mean - half, mean + half


@dataclass(frozen=True)
class Stats:
    """A per-episode quantity over some runs, as sums that merge: per episode the runs
    counted, their total, and the sum of squared deviations from their own mean. A study
    cut into slices of runs merges its slices' Stats in run order (Chan's update), so the
    same slices give the same bits wherever they ran."""

    n: np.ndarray
    """(E,) int64 runs counted"""
    total: np.ndarray
    """(E,) their sum"""
    m2: np.ndarray
    """(E,) sum of (value - their mean) squared"""

    @classmethod
    def of(cls, values: np.ndarray, counted: np.ndarray | None = None) -> Stats:
        """The Stats of (R, E) ``values`` (only where ``counted``, when given)."""
        if counted is None:
            counted = np.ones(values.shape, dtype=bool)
        n = counted.sum(axis=0).astype(np.int64)
        with np.errstate(invalid="ignore", divide="ignore"):
            total = np.where(counted, values, 0.0).sum(axis=0)
            mean = np.where(n > 0, total / np.maximum(n, 1), 0.0)
            m2 = (np.where(counted, values - mean, 0.0) ** 2).sum(axis=0)
        return cls(n, total, m2)

    def merge(self, later: Stats) -> Stats:
        """These runs and ``later``'s (the runs after them)."""
        n = self.n + later.n
        with np.errstate(invalid="ignore", divide="ignore"):
            delta = later.total / np.maximum(later.n, 1) - self.total / np.maximum(self.n, 1)
            both = (self.n > 0) & (later.n > 0)
            cross = np.where(both, delta ** 2 * (self.n * later.n / np.maximum(n, 1)), 0.0)
        return Stats(n, self.total + later.total, self.m2 + later.m2 + cross)

    def band(self) -> tuple[np.ndarray, ...]:
        """Mean, std, low, high per episode (NaN where no run, or one, counted)."""
        n = self.n
        with np.errstate(invalid="ignore", divide="ignore"):
            mean = np.where(n > 0, self.total / np.maximum(n, 1), np.nan)
            var = np.where(n > 1, self.m2 / np.maximum(n - 1, 1), np.nan)
            std = np.sqrt(var)
            half = Z95 * std / np.sqrt(np.maximum(n, 1))
        return mean, std, mean - half, mean + half

    def series(self, runs: int) -> Series:
        mean, std, low, high = self.band()
        return Series(np.arange(1, mean.size + 1, dtype=float), mean, low, high, std, runs)


def merged(parts: list[Stats]) -> Stats:
    """Slices' Stats merged in the order given (run order)."""
    out = parts[0]
    for part in parts[1:]:
        out = out.merge(part)
    return out


def per_run(measure: Measure, runs: Episodes) -> tuple[np.ndarray, np.ndarray | None]:
    """(R, E) per-episode values of a per-episode measure, and which count (None: all)."""
    return measure.kind.per_run(runs)


def time_grid(lengths: np.ndarray, points: int = TIME_POINTS) -> np.ndarray:
    """Time steps 0 .. T for a time-step measure: T the steps the shortest run took."""
    end = int(lengths.sum(axis=1).min()) if lengths.size else 0
    if end <= points:
        return np.arange(end + 1, dtype=np.int64)
    return np.unique(np.linspace(0, end, points + 1).round().astype(np.int64))


def per_step(measure: Measure, runs: Episodes, grid: np.ndarray) -> np.ndarray:
    """(R, len(grid)) a time-step measure at each time step of ``grid``: the episodes
    completed by then, or the reward those episodes brought."""
    return measure.kind.at_steps(runs, grid)


def series(measure: Measure, runs: Episodes) -> Series:
    """The measure's mean curve over runs, with its 95% band."""
    count = runs.returns.shape[0]
    if measure.per_step:
        grid = time_grid(runs.lengths)
        mean, std, low, high = band(per_step(measure, runs, grid))
        return Series(grid.astype(float), mean, low, high, std, count)
    values, counted = per_run(measure, runs)
    mean, std, low, high = band(values, counted)
    x = np.arange(1, values.shape[1] + 1, dtype=float)
    return Series(x, mean, low, high, std, count)


def per_run_kept(measure: Measure, runs: Episodes, part: slice) -> np.ndarray:
    """Each run's mean of a per-episode measure over the episodes ``part`` picks (for
    action-share, over the episodes that visited its state; NaN for a run with none)."""
    values, counted = per_run(measure, runs)
    window = values[:, part]
    if counted is None:
        return window.mean(axis=1)
    seen = counted[:, part]
    with np.errstate(invalid="ignore", divide="ignore"):
        return np.where(seen.any(axis=1),
                        np.where(seen, window, 0.0).sum(axis=1) / np.maximum(seen.sum(axis=1), 1),
                        np.nan)


def per_run_over(measure: Measure, runs: Episodes, part: slice) -> np.ndarray:
    """:func:`per_run_kept`, a run without a counted episode left out."""
    per = per_run_kept(measure, runs, part)
    return per[np.isfinite(per)]


def summary(measure: Measure, runs: Episodes, last: int = 100) -> tuple[float, float, float, str]:
    """(mean, ci low, ci high, what it is): the last ``last`` episodes' mean per run,
    averaged (a time-step measure: its value at the last common step)."""
    if measure.per_step:
        grid = time_grid(runs.lengths)
        final = per_step(measure, runs, grid[-1:])[:, 0]
        mean, _std, low, high = (float(x[0]) for x in band(final[:, None]))
        return mean, low, high, f"by step {int(grid[-1]):,}"
    values, _counted = per_run(measure, runs)
    per = per_run_over(measure, runs, slice(-last, None))
    if per.size == 0:
        return math.nan, math.nan, math.nan, f"last {min(last, values.shape[1])}"
    mean, _std, low, high = (float(x[0]) for x in band(per[:, None]))
    return mean, low, high, f"last {min(last, values.shape[1])}"


def episode_curve(history: Any, name: str, window: int) -> tuple[np.ndarray, ...]:
    """A lane's per-episode curve in measure ``name`` from its history (a
    :class:`tui.lab.lane.EpisodeHistory`): (x, each point's value, its trailing moving
    average over about ``window`` episodes), as the measure reads it."""
    kind = KINDS.get(name)
    if kind is None:
        raise ValueError(f"{name} is not a per-episode measure of the app's curves")
    x = history.x()
    y, avg = kind.points(history, max(1, window // history.stride))
    return x, y, avg


def history_curve(x: np.ndarray, returns: np.ndarray, lengths: np.ndarray, stride: int,
                  measure: str) -> tuple[np.ndarray, np.ndarray]:
    """A lane's curve in ``measure`` from its history's points (each the mean of
    ``stride`` episodes, centred on episode ``x``): per episode (return, length), or
    against the time step each point's last episode ended at (episodes completed,
    cumulative reward)."""
    if measure not in APP_MEASURES:
        raise ValueError(f"history_curve draws {', '.join(APP_MEASURES)}, not {measure!r}")
    return KINDS[measure].from_history(x, returns, lengths, stride)
