"""LaneView: what the grid and the table of one lane share.

The views (``policy``, ``q``, ``visits``), the optimal overlay, the cursor, clicks, and the
redraw: a subclass builds its lines of segments from the lane; only the lines that differ
from the last frame are repainted. A view is handed its lane (and Q* for the overlay) by
the screen; it reads nothing else.
"""

from __future__ import annotations

import numpy as np
from rich.segment import Segment
from textual.geometry import Region
from textual.message import Message
from textual.reactive import reactive
from textual.strip import Strip
from textual.widget import Widget

from tui.lab.greedy import GreedyRun
from tui.lab.simulation import Lane

VIEWS = ("policy", "q", "visits", "traces", "model")
"""the views ``v`` cycles through (traces and model only where an agent has them)"""
VIEW_LABELS = {"policy": "policy over value", "q": "Q-values per action", "visits": "visit counts",
               "traces": "eligibility traces", "model": "the planner's model"}


def model_of(lane: Lane) -> np.ndarray | None:
    """Which pairs a planner's model knows ((S, A) bool), where the agent plans."""
    known = getattr(lane.agent, "model_next", None)
    return known > 0 if isinstance(known, np.ndarray) else None


def queue_head(lane: Lane) -> tuple[int, int, float] | None:
    """Prioritized sweeping's next pair and its priority (None: no queue, or empty)."""
    head = getattr(lane.agent, "head", None)
    return head() if callable(head) else None


def traces_of(lane: Lane) -> np.ndarray | None:
    """The lane's eligibility traces e(s, a), where its agent keeps them."""
    traces = getattr(lane.agent, "E", None)
    return traces if isinstance(traces, np.ndarray) else None

Line = tuple[Segment, ...]


class LaneView(Widget):
    """One lane drawn line by line (``render_line``), repainting only what changed."""

    DEFAULT_CSS = """
    LaneView { height: 1fr; width: 1fr; }
    """

    view: reactive[str] = reactive("policy", layout=False)
    show_optimal: reactive[bool] = reactive(False, layout=False)
    show_cursor: reactive[bool] = reactive(False, layout=False)

    class CellClicked(Message):
        """The user clicked the cell at (row, col) of lane ``index``."""

        def __init__(self, index: int, row: int, col: int) -> None:
            super().__init__()
            self.index, self.row, self.col = index, row, col

    def __init__(self, index: int, lane: Lane, **kwargs: object) -> None:
        super().__init__(**kwargs)  # type: ignore[arg-type]
        self.index = index
        self.lane = lane
        """the lane this view draws (a new lane gets a new view)"""
        self.optimal: np.ndarray | None = None
        """Q* for the overlay, as the screen last handed it (None: not known)"""
        self.cursor = (0, 0)
        self.greedy: GreedyRun | None = None
        """the last greedy check's episode, drawn over the grid until the next (g)"""
        self._lines: list[Line] | None = None
        self._strips: list[Strip] = []

    # -- data ----------------------------------------------------------------------
    def q_star(self) -> np.ndarray | None:
        return self.optimal if self.show_optimal else None

    def cursor_state(self) -> int | None:
        raise NotImplementedError

    def move_cursor(self, d_row: int, d_col: int) -> None:
        raise NotImplementedError

    shared_scale: tuple[float, float] | None = None
    """the colour scale of every panel on this world (None: this view's own)"""

    def caption(self) -> str:
        """A line about what the view shows (Taxi's slice), or ''."""
        return ""

    def lines_wanted(self) -> tuple[int, int]:
        """(rows of cells, each one line or more; the lines beside them)."""
        raise NotImplementedError

    # -- drawing -------------------------------------------------------------------
    def build(self) -> list[Line]:
        """The lines to show, from the lane's numbers as they are now."""
        raise NotImplementedError

    def update_frame(self) -> None:
        """Redraw from the lane's current numbers (read now, while the caller holds them
        still); only the lines that changed are repainted."""
        if not self.size.area:
            self._lines = None
            return
        lines = self.build()
        old, strips = self._lines, self._strips
        self._lines = lines
        width = self.size.width
        if old is None or len(old) != len(lines) or len(strips) != len(lines):
            self._strips = [self._strip(line, width) for line in lines]
            self.refresh()
            return
        changed = [y for y, (a, b) in enumerate(zip(old, lines, strict=True)) if a != b]
        for y in changed:
            strips[y] = self._strip(lines[y], width)
        if changed:
            self.refresh(*(Region(0, y, width, 1) for y in changed))

    @staticmethod
    def _strip(line: Line, width: int) -> Strip:
        return Strip(line).crop_extend(0, width, None)

    def render_line(self, y: int) -> Strip:
        if self._lines is None and self.size.area:
            self._lines = self.build()
            self._strips = [self._strip(line, self.size.width) for line in self._lines]
        if y < len(self._strips):
            return self._strips[y]
        return Strip.blank(self.size.width)

    def watch_view(self) -> None:
        self.update_frame()

    def watch_show_optimal(self) -> None:
        self.update_frame()

    def watch_show_cursor(self) -> None:
        self.update_frame()

    def on_resize(self) -> None:
        self._lines = None
        self.refresh()

    @staticmethod
    def extent(values: np.ndarray, seen: np.ndarray) -> tuple[float, float]:
        """The lowest and highest of the seen, finite values (0, 0 where there are none)."""
        finite = values[seen & np.isfinite(values)]
        if finite.size == 0:
            return 0.0, 0.0
        return float(finite.min()), float(finite.max())

    def heat(self) -> tuple[np.ndarray, np.ndarray]:
        """The values the heatmap colours in the view now, and which of them are seen."""
        raise NotImplementedError

    def own_scale(self) -> tuple[float, float]:
        """The colour scale this view's own values would get."""
        return self.range_of(*self.heat())

    def range_of(self, values: np.ndarray, seen: np.ndarray) -> tuple[float, float]:
        """The colour scale of ``values``: from the lowest seen to the highest."""
        return self.extent(values, seen)

    def scale(self, values: np.ndarray, seen: np.ndarray) -> tuple[float, float, bool, bool]:
        """(low, high, whether values below low and above high are clipped to it): the
        scale shared with the other panels on this world where the screen gives one,
        else this view's own."""
        lo, hi = self.shared_scale or self.range_of(values, seen)
        least, most = self.extent(values, seen)
        return lo, hi, least < lo, most > hi
