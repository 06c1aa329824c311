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
        self.solo = 0
        """on a small screen, shown alone: how many panels there are (0: not alone)"""
        self.tight = False
        """a small screen: the caption and the stats line in the bottom of the frame, not
        lines of their own"""

    def compose(self) -> ComposeResult:
        yield self.grid
        yield self._caption
        yield self._stats

    def on_mount(self) -> None:
        self._caption.display = self._has_caption()

    def _has_caption(self) -> bool:
        layout = self.lane.layout
        return layout.taxi is not None or (layout.slippery and layout.is_grid)

    def lines_wanted(self, tight: bool | None = None) -> tuple[int, int]:
        """(the view's rows of cells, the lines around them: the wind and legend lines,
        the caption, the stats line, the border); ``tight``: with the stats in the frame
        (default: as the panel is now)."""
        rows, extra = self.grid.lines_wanted()
        tight = self.tight if tight is None else tight
        return rows, extra + (0 if tight else (1 if self._has_caption() else 0) + 1) + 2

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
        which = f"{self.index + 1}/{self.solo} tab · " if self.solo else ""
        title = Text(which + fmt.lane_title(lane, (self.outer_size.width or 80) - 6 - len(which)))
        title.stylize(f"bold {color}", len(which), len(which) + len(lane.label))
        if title != self._title:  # a new title repaints the whole panel: only when it changed
            self.border_title = self._title = title
        caption = [text for text in (self.grid.caption(), fmt.format_move(lane)) if text]
        self._caption.show("  ·  ".join(caption))
        subtitle = "" if self.solo else "focus" if self.has_class("focused") else ""
        if self.tight:
            said = " · ".join(caption)
            room = (self.outer_size.width or 80) - 8 - (len(said) + 3 if said else 0)
            subtitle = " · ".join(x for x in (said, fmt.lane_stats(lane, room, True)) if x)
        if subtitle != self.border_subtitle:
            self.border_subtitle = subtitle
        self._stats.display = not self.tight
        self._caption.display = self._has_caption() and not self.tight
        extra = f" · |Q−Q*| {error:.1f}" if self.grid.show_optimal and error is not None else ""
        self.grid.optimal = optimal
        self._stats.show(
            fmt.lane_stats(lane, (self.content_size.width or 80) - len(extra), short) + extra)
        self.grid.update_frame()
