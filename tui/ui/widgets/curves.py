"""LearningCurves: each agent's curve in the chosen measure (return or length per episode
with its moving average, or episodes completed and cumulative reward against time steps),
one colour per agent."""

from __future__ import annotations

import numpy as np
from textual_plotext import PlotextPlot

from tui.lab.series import average_window, decimate, history_curve, moving_average, nice_ticks
from tui.lab.simulation import Lane
from tui.ui import colors

MAX_POINTS = 240


LABELS = {"return": "return per episode", "length": "steps per episode",
          "episodes": "episodes completed", "cumulative-reward": "cumulative reward"}
PER_STEP = ("episodes", "cumulative-reward")


def curves_title(window: int, measure: str = "return") -> str:
    if measure in PER_STEP:
        return f"{LABELS[measure]} against time steps"
    return f"{LABELS[measure]} (moving average of {window:,})"


class LearningCurves(PlotextPlot):
    """Drawn with plotext through textual-plotext; redrawn only when asked."""

    DEFAULT_CSS = """
    LearningCurves { height: 1fr; min-height: 6; border: round $secondary; }
    """

    #: how many episodes each agent's curve holds, as last drawn
    points: dict[str, int]

    def on_mount(self) -> None:
        self.points = {}
        self.border_title = curves_title(average_window(0))

    def redraw(self, lanes: list[Lane], measure: str = "return") -> None:
        plt = self.plt
        plt.clear_data()
        plt.clear_figure()
        per_step = measure in PER_STEP
        plt.xlabel("time step" if per_step else "episode")
        drawn = False
        self.points = {lane.label: len(lane.history) for lane in lanes}
        # the window follows the episodes shown (10 up to a thousand, then about 1%)
        episodes = max((len(lane.history) for lane in lanes), default=0)
        window = average_window(episodes)
        title = curves_title(window, measure)
        if self.border_title != title:
            self.border_title = title
        series = []
        for lane in lanes:
            x, returns, lengths = lane.history.series()
            series.append(history_curve(x, returns, lengths, lane.history.stride, measure))
        everything = np.concatenate([y for _, y in series]) if series else np.zeros(0)
        bottom = None
        floor, ceiling = -np.inf, np.inf
        if everything.size:
            # the first random episodes can be a hundred times worse than the rest: keep the
            # scale for the part of the curve worth reading
            low = 0 if per_step else 5  # (a time-step curve starts at 0 and only climbs)
            lo, hi = float(np.percentile(everything, low)), float(everything.max())
            if hi > lo:
                margin = 0.05 * (hi - lo)
                floor, ceiling = (lo if per_step else lo - margin), hi + margin
                plt.ylim(floor, ceiling)
                bottom = lo
            span = max((float(x[-1]) for x, _ in series if x.size), default=1.0) \
                if per_step else max(len(lane.history) for lane in lanes)
            ticks = nice_ticks(int(span))
            if per_step:  # time steps count from 0
                ticks[0] = 0
            plt.xticks([float(t) for t in ticks], [f"{t:,}" for t in ticks])
        for lane, (x, y) in zip(lanes, series, strict=True):
            if not y.size:
                continue
            color = colors.PLOT_COLORS[lane.index % len(colors.PLOT_COLORS)]
            if per_step:  # a line that only climbs: no scatter, no average
                xa, ya = decimate(x, np.clip(y, floor, ceiling), MAX_POINTS)
                plt.plot(xa.tolist(), ya.tolist(), color=color, marker="braille",
                         label=lane.label)
                drawn = True
                continue
            # outliers sit on the floor of the scale: plotext drops points outside it, and
            # a labelled series with no point left breaks its legend
            xr, yr = decimate(x, np.clip(y, floor, ceiling), MAX_POINTS)
            plt.scatter(xr.tolist(), yr.tolist(), color=color, marker="dot")
            # a point may stand for several episodes (see EpisodeHistory)
            points = max(1, window // lane.history.stride)
            xa, ya = decimate(x, np.clip(moving_average(y, points), floor, ceiling), MAX_POINTS)
            plt.plot(xa.tolist(), ya.tolist(), color=color, marker="braille",
                     label=lane.label)
            drawn = True
        for lane in lanes if not per_step else ():  # where an agent's settings changed
            color = colors.PLOT_COLORS[lane.index % len(colors.PLOT_COLORS)]
            for episode, what in lane.markers:
                if episode <= 0 or not len(lane.history):
                    continue
                plt.vline(float(episode), color)
                if bottom is not None:  # at the foot of the line: the legend is at the top
                    plt.text(what, x=float(episode), y=bottom, color=color, alignment="left")
        if not drawn:
            plt.title("no episode finished yet")
        self.refresh()

    def render(self):  # type: ignore[no-untyped-def]
        """The plot; a plotting error is shown in its place (the lab goes on) rather than
        ending the app."""
        from rich.text import Text

        try:
            return super().render()
        except (IndexError, ValueError, ZeroDivisionError) as exc:
            return Text(f"(the curves cannot be drawn at this size: {type(exc).__name__})",
                        style="italic")
