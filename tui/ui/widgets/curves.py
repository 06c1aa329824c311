"""LearningCurves: each agent's curve in the chosen measure (return or length per episode
with its moving average, or episodes completed and cumulative reward against time steps),
one colour per agent."""

from __future__ import annotations

import numpy as np
from rich.markup import escape
from textual_plotext import PlotextPlot

from agents.records import Episodes
from tui.lab.measures import KINDS, Measure, Series, episode_curve, history_curve, series
from tui.lab.series import average_window, decimate, nice_ticks, round_ticks
from tui.lab.simulation import Lane
from tui.ui import colors

MAX_POINTS = 240




#: how many episodes the first or the last span shows (h cycles all, first, last)
SPAN_EPISODES = 500
#: ... and how many time steps, for a measure against time steps (Figures 8.4 and 8.5 live
#: in the first 3,000 and 6,000)
SPAN_STEPS = 10_000
SPANS = ("all", "first", "last")


def curves_title(window: int, measure: str = "return", span: str = "all", first: int = 1,
                 last: int = 0, label: str = "") -> str:
    name = measure.split(":", 1)[0]
    kind = KINDS.get(name)
    label = label or (kind.curve_label if kind is not None and kind.curve_label else measure)
    if kind is not None and kind.per_step:
        where = {"all": "", "first": f" · steps 0–{last:,}",
                 "last": f" · steps {first:,}–{last:,}"}[span]
        return f"{label} against time steps{where}"
    where = {"all": "", "first": f" · episodes 1–{last:,}",
             "last": f" · episodes {first:,}–{last:,}"}[span]
    return f"{label} (moving average of {window:,}){where}"


def _tick(value: float, marks: list[float]) -> str:
    """A value axis' label, in as many decimals as its step needs."""
    step = abs(marks[1] - marks[0]) if len(marks) > 1 else abs(value) or 1.0
    decimals = 0
    while decimals < 6 and abs(step * 10 ** decimals - round(step * 10 ** decimals)) > 1e-6:
        decimals += 1
    return f"{value:,.{decimals}f}"


def _y(values: np.ndarray, log: bool) -> np.ndarray:
    """Values as the axis draws them: as they are, or their log10 on a log axis (a value
    at or below 0 goes to the axis' floor)."""
    if not log:
        return values
    with np.errstate(divide="ignore", invalid="ignore"):
        return np.where(values > 0, np.log10(np.maximum(values, 1e-300)), -np.inf)


def fitted_labels(labels: list[str], room: int) -> list[str]:
    """The labels within ``room`` columns in all: as they are, else without the leading
    words every one of them shares ("Dyna-Q (0 planning)" … "0 planning"), else without the
    trailing ones too ("0", "5", "50"), else each cut to whole words with "…" (its first and
    last, its last, or its first), a short label keeping all it needs."""
    if sum(len(x) for x in labels) <= room:
        return labels
    words = [label.split(" ") for label in labels]
    shared = 0
    while len(labels) > 1 and all(len(w) > shared + 1 for w in words) and \
            len({w[shared] for w in words}) == 1:
        shared += 1
    out = [_balanced(" ".join(w[shared:])) for w in words]
    if sum(len(x) for x in out) <= room:
        return out
    # ... and the trailing words they share ("(0 planning)" … "0")
    words = [w[shared:] for w in words]
    end = 0
    while len(labels) > 1 and all(len(w) > end + 1 for w in words) and \
            len({w[-1 - end] for w in words}) == 1:
        end += 1
    if end:
        out = [_balanced(" ".join(w[:len(w) - end])) or " ".join(w) for w in words]
        if sum(len(x) for x in out) <= room:
            return out
    # what room there is, shared: a short label keeps all it needs, the rest share the rest
    budget = [0] * len(out)
    left = room
    for k, i in enumerate(sorted(range(len(out)), key=lambda i: len(out[i]))):
        budget[i] = max(min(len(out[i]), left // (len(out) - k)), 4)
        left -= budget[i]
    return [_balanced(_cut(label, each)) for label, each in zip(out, budget, strict=True)]


def _balanced(text: str) -> str:
    """``text`` without a bracket its cut left open or closed ("…replacing)": "…replacing")."""
    text = text.strip(", ")
    for opening, closing in ("()", "[]"):
        if text.endswith(closing) and opening not in text:
            text = text[:-1]
        if text.startswith(opening) and closing not in text:
            text = text[1:]
        if text.endswith(opening):
            text = text[:-1]
    return text.strip(", ")


def _cut(label: str, room: int) -> str:
    """``label`` within ``room`` columns, in whole words: its first and last with "…"
    between (where the differences are: "SARSA(λ … replacing)"), its last, or its first."""
    if len(label) <= room:
        return label
    words = label.split(" ")
    for kept in (f"{words[0]} … {words[-1]}", f"…{words[-1]}", f"{words[0]}…"):
        if len(kept) <= room and len(words) > 1:
            return kept
    return words[0] + "…"


#: the glyph a band's area is drawn with, a cell at a time
BAND_GLYPH = "░"


def band_area(x: np.ndarray, low: np.ndarray, high: np.ndarray, span: tuple[float, float],
              scale: tuple[float, float], cells: tuple[int, int]) -> tuple[list[float], list[float]]:
    """The points that fill the area between ``low`` and ``high`` (already on the axis'
    scale, clipped to it): about one per character cell of a plot ``cells`` (columns, rows)
    big over x in ``span`` and y in ``scale``."""
    ok = np.isfinite(low) & np.isfinite(high)
    if ok.sum() < 1 or not span[1] > span[0] or not scale[1] > scale[0]:
        return [], []
    x, low, high = x[ok], low[ok], high[ok]
    columns, rows = max(cells[0], 2), max(cells[1], 2)
    lo_x, hi_x = max(span[0], float(x[0])), min(span[1], float(x[-1]))
    if not hi_x >= lo_x:
        return [], []
    grid_x = np.linspace(lo_x, hi_x, max(2, int(columns * (hi_x - lo_x) / (span[1] - span[0]))
                                         + 1))
    bottom, top = np.interp(grid_x, x, low), np.interp(grid_x, x, high)
    dy = (scale[1] - scale[0]) / rows
    xs: list[float] = []
    ys: list[float] = []
    for gx, b, t in zip(grid_x.tolist(), bottom.tolist(), top.tolist(), strict=True):
        b, t = max(min(b, t), scale[0]), min(max(b, t), scale[1])
        heights = np.arange(b, t + dy * 0.5, dy) if t > b else np.array([b])
        xs.extend([gx] * heights.size)
        ys.extend(heights.tolist())
    return xs, ys


class LearningCurves(PlotextPlot):
    """Drawn with plotext through textual-plotext; redrawn only when asked."""

    DEFAULT_CSS = """
    LearningCurves { height: 1fr; min-height: 6; border: round $secondary; }
    """

    #: how many episodes each agent's curve holds, as last drawn
    points: dict[str, int]

    def _mean(self, runs: Episodes, measure: str) -> Series:
        """An average's curve in ``measure``, computed once (its runs may be many)."""
        key = (id(runs), measure)
        if key not in self._means or self._means[key][0] is not runs:
            if len(self._means) > 16:
                self._means.clear()
            self._means[key] = (runs, series(Measure(measure), runs))
        return self._means[key][1]

    def on_mount(self) -> None:
        self._means: dict[tuple[int, str], tuple[Episodes, Series]] = {}
        self._legend: tuple[list[Lane], list[int]] = ([], [])
        self._generation = 0
        """how many times the plot's data was set (redraw): what its built picture is of"""
        self._built: tuple[tuple[object, ...], object] | None = None
        self.points = {}
        self.border_title = curves_title(average_window(0))

    def redraw(self, lanes: list[Lane], measure: str = "return", span: str = "all",
               averages: dict[int, Episodes] | None = None, note: str = "",
               label: str = "", figure: tuple[int, int] = (1, 0)) -> None:
        """Each lane's curve in ``measure`` (``action-share:A:left``: the lanes watch
        that state; ``label`` names it on the world); ``span``: all its episodes, the
        first or the last SPAN_EPISODES of them (per-episode measures; a time-step one
        shows all); ``averages``: by lane index, runs averaged beside it (their mean, and a
        95% band); ``note``: what the average is doing, for the title; ``figure``: the
        first episode the averaged figure shows (Figure 8.2 starts at 2) and its last episode
        or time step (0: all of them)."""
        figure_from, figure_to = figure
        averages = averages or {}
        self._generation += 1
        plt = self.plt
        plt.clear_data()
        plt.clear_figure()
        name = measure.split(":", 1)[0]
        kind = KINDS.get(name)
        per_step = kind is not None and kind.per_step
        if not self.has_class("short"):  # (a short screen: the title says what x is)
            plt.xlabel("time step" if per_step else "episode")
        drawn = False
        self.points = {lane.label: len(lane.history) for lane in lanes}
        mean_curves = {i: self._mean(runs, name) for i, runs in averages.items()}
        episodes = max([len(lane.history) for lane in lanes]
                       + [c.x.size for c in mean_curves.values() if not per_step], default=0)
        first, last = 1.0, float(max(episodes, 1))  # the episodes in view
        # the figure mode: while an average is shown (span all), the curves are its figure:
        # the experiment's own episodes or steps on x, its means and bands setting y, the
        # live run clipped to them (h shows the live run whole)
        in_figure = bool(mean_curves) and span == "all" and any(
            c.x.size for c in mean_curves.values())
        if in_figure and not per_step:
            last = float(max(c.x.size for c in mean_curves.values()))
            if figure_to:
                last = float(min(last, max(figure_to, 2)))
            first = float(min(max(figure_from, 1), max(last - 1, 1)))
        if not per_step and span == "first":
            last = float(min(episodes, SPAN_EPISODES))
        elif not per_step and span == "last":
            first = float(max(episodes - SPAN_EPISODES + 1, 1))
        # the moving average follows the episodes in view (10 up to a thousand, then 1%)
        window = average_window(int(last - first + 1))
        steps_in_view = (0.0, np.inf)  # a time-step measure's window (h: first, last)
        if in_figure and per_step:
            end = max(float(c.x[-1]) for c in mean_curves.values() if c.x.size)
            steps_in_view = (0.0, min(end, float(figure_to)) if figure_to else end)
        if per_step and span != "all":
            end = max([float(lane.history.steps) for lane in lanes]
                      + [float(c.x[-1]) for c in mean_curves.values() if c.x.size], default=0.0)
            steps_in_view = (0.0, min(end, SPAN_STEPS)) if span == "first" else \
                (max(end - SPAN_STEPS, 0.0), end)
            first, last = steps_in_view
        title = curves_title(window, measure, span, int(first), int(last), label)
        if note:
            title += f" · {note}"
        if self.border_title != title:
            self.border_title = title
        shown = []
        for lane in lanes:
            if per_step:
                x, returns, lengths = lane.history.series()
                x, y = history_curve(x, returns, lengths, lane.history.stride, name)
                avg = y
            else:
                # the average over the whole curve, then cut: the first points in view
                # average the episodes before them too
                x, y, avg = episode_curve(lane.history, name, window)
            keep = (x >= steps_in_view[0]) & (x <= steps_in_view[1]) if per_step else \
                (x >= first - 1) & (x <= last + 1)
            shown.append((x[keep], y[keep], avg[keep]))
        means = {}
        for i, curve in mean_curves.items():
            keep = (curve.x >= steps_in_view[0]) & (curve.x <= steps_in_view[1]) if per_step \
                else (curve.x >= first) & (curve.x <= last)
            means[i] = (curve.x[keep], curve.mean[keep], curve.low[keep], curve.high[keep])
        if in_figure:  # (y: the average's means and bands alone)
            parts = [v[np.isfinite(v)] for _x, mean, band_low, band_high in means.values()
                     for v in (mean, band_low, band_high)]
        else:
            parts = [y[np.isfinite(y)] for _, y, _ in shown] \
                + [m[np.isfinite(m)] for _, m, _, _ in means.values()]
        everything = np.concatenate(parts) if parts else np.zeros(0)
        # what the measure can never be below: no negative steps, episodes or shares
        least = kind.least if kind is not None else -np.inf
        bottom = None
        floor, ceiling = -np.inf, np.inf
        log = False  # (a log axis: every y drawn as its log10)
        if everything.size:
            # the first random episodes can be a hundred times worse than the rest: keep the
            # scale for the part of the curve worth reading
            # (a time-step curve only climbs; a figure's means leave out their first few
            # episodes' values, which can be tenfold the rest: the book's figures clip so)
            low = 0 if per_step else 2 if in_figure else 5
            lo, hi = float(np.percentile(everything, low)), float(everything.max())
            if not hi > lo:  # (one point, or a flat curve: an axis around it, upright)
                lo, hi = lo - max(abs(lo) * 0.1, 0.5), hi + max(abs(hi) * 0.1, 0.5)
            # the axis spans the data (no legend inside): a small margin, and none that
            # would take a return of -13 above 0
            margin = 0.02 * (hi - lo)
            floor = max(lo if per_step else lo - margin, least)
            ceiling = hi + min(margin, 0.1 * abs(hi) + 0.5)
            if kind is not None and kind.share:  # a share: 0 to 100 %
                floor, ceiling = 0.0, 100.0
            # steps per episode spanning decades (a maze's first episodes against its last):
            # the figure on a log axis, labelled in steps
            positive = everything[everything > 0]
            if in_figure and kind is not None and kind.log_axis and positive.size and \
                    float(positive.max()) >= 20 * float(positive.min()):
                log = True
                floor, ceiling = float(np.log10(positive.min() * 0.9)), \
                    float(np.log10(positive.max() * 1.1))  # (the whole range: decades)
                marks = [m * 10 ** k for k in range(int(floor) - 1, int(ceiling) + 2)
                         for m in (1, 2, 5) if floor <= np.log10(m * 10 ** k) <= ceiling]
                plt.yticks([float(np.log10(m)) for m in marks], [f"{m:,g}" for m in marks])
            plt.ylim(floor, ceiling)
            if not log:  # (round values on the value axis, as the book labels it)
                marks = round_ticks(floor, ceiling, max(3, min(6, self.size.height // 3)))
                plt.yticks(marks, [_tick(m, marks) for m in marks])
            bottom = max(lo, floor) if not log else floor
            if per_step:
                end = max([float(x[-1]) for x, _, _ in shown if x.size]
                          + [float(m[0][-1]) for m in means.values() if m[0].size], default=1.0)
                ticks = nice_ticks(int(end))
                ticks[0] = 0  # time steps count from 0
                if in_figure:  # (the average's steps)
                    end = steps_in_view[1]
                    ticks = nice_ticks(int(end))
                    ticks[0] = 0
                    plt.xlim(0.0, max(float(end), 1.0))
                if span == "last":  # (the window's own start, then round steps in it)
                    start = int(steps_in_view[0])
                    ticks = [start] + [start + t for t in nice_ticks(int(end) - start)[1:]]
                    plt.xlim(float(start), max(float(end), start + 1.0))
            else:
                ticks = [int(first)] + [t for t in nice_ticks(int(last))[1:] if t > first]
                if span != "all" or in_figure:
                    plt.xlim(first, max(last, first + 1))
            plt.xticks([float(t) for t in ticks], [f"{t:,}" for t in ticks])
        plot_cells = (max(self.size.width - 12, 10), max(self.size.height - 5, 3))
        for lane in lanes:  # the averages' bands first, behind everything: shaded areas
            if lane.index not in means or not np.isfinite(floor) or not np.isfinite(ceiling):
                continue
            mx, mean, band_low, band_high = means[lane.index]
            if mx.size == 0:
                continue
            shade = colors.band(colors.PLOT_COLORS[lane.index % len(colors.PLOT_COLORS)])
            span_x = (float(steps_in_view[0]), float(min(steps_in_view[1], mx[-1]))) \
                if per_step else (first, last)
            xb, yb = band_area(mx, np.clip(_y(band_low, log), floor, ceiling),
                               np.clip(_y(band_high, log), floor, ceiling), span_x,
                               (floor, ceiling), plot_cells)
            if xb:
                plt.scatter(xb, yb, color=shade, marker=BAND_GLYPH)
        for lane, (x, y, avg) in zip(lanes, shown, strict=True):
            if not y.size:
                continue
            color = colors.PLOT_COLORS[lane.index % len(colors.PLOT_COLORS)]
            if per_step:  # a line that only climbs: no scatter, no average
                xa, ya = decimate(x, np.clip(_y(y, log), floor, ceiling), MAX_POINTS)
                plt.plot(xa.tolist(), ya.tolist(), color=color, marker="braille")
                drawn = True
                continue
            # outliers sit on the floor of the scale (plotext drops points outside it)
            ok = np.isfinite(y)  # (an action's share where its state was not visited)
            xr, yr = decimate(x[ok], np.clip(_y(y[ok], log), floor, ceiling), MAX_POINTS)
            plt.scatter(xr.tolist(), yr.tolist(), color=color, marker="dot")
            ok = np.isfinite(avg)
            xa, ya = decimate(x[ok], np.clip(_y(avg[ok], log), floor, ceiling), MAX_POINTS)
            plt.plot(xa.tolist(), ya.tolist(), color=color, marker="braille")
            drawn = True
        for lane in lanes:  # the average beside the live run: its mean, over its band
            if lane.index not in means:
                continue
            color = colors.PLOT_COLORS[lane.index % len(colors.PLOT_COLORS)]
            mx, mean, _band_low, _band_high = means[lane.index]
            if mx.size == 0:
                continue
            ok = np.isfinite(mean)
            xm, ym = decimate(mx[ok], np.clip(_y(mean[ok], log), floor, ceiling), MAX_POINTS)
            plt.plot(xm.tolist(), ym.tolist(), color=color, marker="hd")
            drawn = True
        for lane in lanes if not per_step else ():  # where an agent's settings changed
            color = colors.PLOT_COLORS[lane.index % len(colors.PLOT_COLORS)]
            for episode, what in lane.markers:
                if episode <= 0 or not len(lane.history) or not first <= episode <= last:
                    continue
                plt.vline(float(episode), color)
                if bottom is not None:  # at the foot of the line: the legend is at the top
                    plt.text(what, x=float(episode), y=bottom, color=color, alignment="left")
        if not drawn:
            plt.title("no episode finished yet")
        self._legend = (lanes, [lane.index for lane in lanes if lane.index in means])
        self._show_legend()
        self.refresh()

    def _show_legend(self) -> None:
        """The legend within the widget's width as it is now (again at each resize: a
        legend fitted before the layout had its width was cut short)."""
        if not self._legend[0] or not self.size.width:
            return
        legend = self.legend(*self._legend, max(self.size.width - 6, 20))
        if self.border_subtitle != legend:
            self.border_subtitle = legend

    def on_resize(self) -> None:
        self._show_legend()

    @staticmethod
    def legend(lanes: list[Lane], averaged: list[int] | None = None, width: int = 1000) -> str:
        """Which colour is which agent, under the plot (a legend inside it covered points
        and stretched the axis); with an average, its mean (▀, in each agent's colour) and
        its 95% band (░, the colour's shade). Within ``width`` columns: the labels lose
        the words they share, then their last words (never a word cut)."""
        tail = ""
        if averaged:
            tones = [colors.PLOT_COLORS[i % len(colors.PLOT_COLORS)] for i in averaged]
            means = "".join(f"[{colors.hex_of(t)}]▀[/]" for t in tones)
            bands = "".join(f"[{colors.hex_of(colors.band(t))}]{BAND_GLYPH}[/]" for t in tones)
            tail = f"{means} mean · {bands} 95% band"
            tail_width = 2 * len(tones) + len(" mean ·  95% band")
        else:
            tail_width = 0
        names = [lane.label for lane in lanes]
        room = width - tail_width - (2 if tail else 0) - 5 * len(lanes)
        if tail and sum(len(x) for x in names) > room:  # (the band's words first)
            tail, tail_width = f"{means} mean {bands} band", 2 * len(tones) + 10
            room = width - tail_width - 2 - 5 * len(lanes)
        labels = fitted_labels(names, room)
        items = []
        for lane, label in zip(lanes, labels, strict=True):
            rgb = colors.PLOT_COLORS[lane.index % len(colors.PLOT_COLORS)]
            items.append(f"[{colors.hex_of(rgb)}]━━[/] {escape(label)}")
        return "  ".join(items + ([tail] if tail else []))

    def render(self):  # type: ignore[no-untyped-def]
        """The plot; a plotting error is shown in its place (the lab goes on) rather than
        ending the app."""
        from rich.text import Text

        # (the plot is built again only when its data or size changed: a new title or
        # legend repaints the widget, and building the plot took 70 ms of a key's 100)
        key = (self._generation, self.size.width, self.size.height, self.app.theme)
        if self._built is not None and self._built[0] == key:
            return self._built[1]
        try:
            built = super().render()
        except (IndexError, ValueError, ZeroDivisionError) as exc:
            return Text(f"(the curves cannot be drawn at this size: {type(exc).__name__})",
                        style="italic")
        self._built = (key, built)
        return built
