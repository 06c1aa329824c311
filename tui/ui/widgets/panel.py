"""AgentPanel: a bordered box with one agent's grid and its numbers."""

from __future__ import annotations

import numpy as np
from rich.text import Text
from textual.app import ComposeResult
from textual.containers import Vertical
from textual.message import Message

from tui.lab.simulation import Lane
from tui.ui import colors
from tui.ui import format as fmt
from tui.ui.widgets.lane_view import LaneView
from tui.ui.widgets.textbox import TextBox


class AgentPanel(Vertical):
    """The grid of one lane, a caption and a line of statistics."""

    DEFAULT_CSS = """
    AgentPanel { border: round $secondary; height: 1fr; width: 1fr; padding: 0 1; }
    AgentPanel.focused { border: round $accent; }
    AgentPanel > .caption { height: auto; color: $text-muted; }
    AgentPanel > .stats { height: 1; color: $text; }
    """

    class Resized(Message):
        """The panel's size changed: the screen redraws it when the simulation is free."""

        def __init__(self, panel: AgentPanel) -> None:
            super().__init__()
            self.panel = panel

        @property
        def control(self) -> AgentPanel:
            return self.panel

    def __init__(self, index: int, view: type[LaneView], lane: Lane) -> None:
        super().__init__(id=f"panel-{index}")
        self.index = index
        self.lane = lane
        """the lane this panel draws (the screen makes new panels when the lanes change)"""
        self.grid = view(index, lane, id=f"grid-{index}")
        self._caption = TextBox("", classes="caption")
        self._stats = TextBox("", classes="stats")
        self._title: Text | None = None

    def compose(self) -> ComposeResult:
        yield self.grid
        yield self._caption
        yield self._stats

    def on_mount(self) -> None:
        self._caption.display = self._has_caption()

    def _has_caption(self) -> bool:
        layout = self.lane.layout
        return layout.taxi is not None or (layout.slippery and layout.is_grid)

    def lines_wanted(self) -> tuple[int, int]:
        """(the view's rows of cells, the lines around them: the wind and legend lines,
        the caption, the stats line, the border)."""
        rows, extra = self.grid.lines_wanted()
        return rows, extra + (1 if self._has_caption() else 0) + 1 + 2

    def on_resize(self) -> None:
        self.post_message(self.Resized(self))

    def stats_width(self) -> int:
        """The room for the stats line (beside the |Q−Q*| the overlay adds)."""
        extra = 12 if self.grid.show_optimal else 0
        return (self.content_size.width or 80) - extra

    def update_frame(self, optimal: np.ndarray | None = None, error: float | None = None,
                     short: bool | None = None) -> None:
        """Redraw from the lane as it is now (the caller holds it still); ``optimal``: Q*
        for the overlay, ``error``: max |Q − Q*|, where the overlay is on and they are known;
        ``short``: the stats line's form (the screen keeps every panel's alike)."""
        if not self._stats.is_mounted:  # a timer can fire before the panel is complete
            return
        lane = self.lane
        color = colors.AGENT_COLORS[self.index % len(colors.AGENT_COLORS)]
        title = Text(fmt.lane_title(lane, (self.outer_size.width or 80) - 6))
        title.stylize(f"bold {color}", 0, len(lane.label))
        if title != self._title:  # a new title repaints the whole panel: only when it changed
            self.border_title = self._title = title
        subtitle = "focus" if self.has_class("focused") else ""
        if subtitle != self.border_subtitle:
            self.border_subtitle = subtitle
        caption = [text for text in (self.grid.caption(), fmt.format_move(lane)) if text]
        self._caption.show("  ·  ".join(caption))
        extra = f" · |Q−Q*| {error:.1f}" if self.grid.show_optimal and error is not None else ""
        self.grid.optimal = optimal
        self._stats.show(
            fmt.lane_stats(lane, (self.content_size.width or 80) - len(extra), short) + extra)
        self.grid.update_frame()
