"""GridView: one agent's table drawn as coloured cells, for envs with a grid.

Three views: ``policy`` (greedy arrows over a value heatmap), ``q`` (every action's value
in its own slot of the cell), ``visits`` (how often each state was updated). This widget
sizes the cells, hit-tests clicks and gathers the facts of each cell from the lane and the
env's layout; :mod:`tui.ui.paint` turns them into characters. Nothing here changes the lane.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from rich.segment import Segment
from textual import events

from agents.planning import optimal_actions
from envs.layout import Layout
from tui.lab.simulation import Lane
from tui.ui import colors
from tui.ui import paint as p
from tui.ui.paint import compact, fit_count  # noqa: F401  (part of this module's interface)
from tui.ui.widgets.lane_view import (
    VIEW_LABELS,
    VIEWS,
    LaneView,
    Line,
    model_of,
    queue_head,
    traces_of,
)

__all__ = ["VIEWS", "VIEW_LABELS", "GridView", "Geometry", "compact", "fit_count"]

WIND_GLYPHS = {0: "·", 1: "↑", 2: "⇈"}


@dataclass
class Geometry:
    cell_w: int
    cell_h: int
    top: int
    """rows above the grid (the wind row)"""
    left: int
    row0: int = 0
    """the first row in view (a grid taller than its panel scrolls)"""
    col0: int = 0
    rows: int = 0
    """how many rows are in view"""
    cols: int = 0

    def scrolled(self, layout: Layout) -> bool:
        return (self.rows, self.cols) != (layout.rows, layout.cols)

    def in_view(self, layout: Layout) -> str:
        """Which rows and columns are in view, where not all are ("rows 4–9 of 20")."""
        parts = []
        if self.rows != layout.rows:
            parts.append(f"rows {self.row0 + 1}–{self.row0 + self.rows}/{layout.rows}")
        if self.cols != layout.cols:
            parts.append(f"cols {self.col0 + 1}–{self.col0 + self.cols}/{layout.cols}")
        return " ".join(parts)


#: the narrowest cell: an arrow and the agent's mark
MIN_CELL_W = 2


def _window(start: int, size: int, total: int, focus: int | None) -> int:
    """The first of ``size`` items in view out of ``total``, moved as little as keeps
    ``focus`` in view."""
    start = min(max(start, 0), max(total - size, 0))
    if focus is not None:
        if focus < start:
            start = focus
        elif focus >= start + size:
            start = focus - size + 1
    return start


def _places(layout: Layout) -> tuple[tuple[int, int] | None, ...]:
    """Where each action's value sits in a three-row cell: (row, column -1/0/1). Moves by
    their direction; the actions that are not moves (Taxi's pickup, dropoff) in the bottom
    corners, left then right."""
    corners = dict(zip(layout.other_actions, ((2, -1), (2, 1)), strict=False))
    return tuple((move[0] + 1, move[1]) if move is not None else corners.get(a)
                 for a, move in enumerate(layout.action_moves))


class GridView(LaneView):
    """The grid of one lane."""

    def __init__(self, index: int, lane: Lane, **kwargs: object) -> None:
        super().__init__(index, lane, **kwargs)
        self._geometry: Geometry | None = None
        self._origin = (0, 0)  # the first row and column in view, kept between frames
        self._last_slice = (4, 0)  # Taxi: passenger in the taxi, bound for R
        self._greedy_path: frozenset[int] = frozenset()
        self._queue_head = -1  # prioritized sweeping: the state its queue takes next

    @property
    def geometry(self) -> Geometry | None:
        """Where the cells are drawn (None before the first frame)."""
        return self._geometry

    # -- the cursor and Taxi's slice ------------------------------------------------
    def cursor_state(self) -> int | None:
        return self.lane.layout.states_at(*self.cursor, *self.taxi_slice())

    def move_cursor(self, d_row: int, d_col: int) -> None:
        layout = self.lane.layout
        assert layout.rows is not None and layout.cols is not None
        r = min(max(self.cursor[0] + d_row, 0), layout.rows - 1)
        c = min(max(self.cursor[1] + d_col, 0), layout.cols - 1)
        self.cursor = (r, c)
        self.update_frame()

    def taxi_slice(self) -> tuple[int, int]:
        """Taxi: (passenger place, destination) of the states shown: the agent's own."""
        layout = self.lane.layout
        if layout.taxi is None:
            return 0, 0
        state = self.lane.position
        if state is None:  # between fast-forward chunks: keep the slice last shown
            return self._last_slice
        _, _, passenger, dest = layout.taxi.decode(state)
        self._last_slice = (passenger, dest)
        return passenger, dest

    def caption(self) -> str:
        return self.lane.layout.slice_caption(*self.taxi_slice())

    def lines_wanted(self) -> tuple[int, int]:
        layout = self.lane.layout
        assert layout.rows is not None
        return layout.rows, (1 if layout.wind else 0) + 1  # + the legend

    # -- geometry ------------------------------------------------------------------
    def _fit(self, layout: Layout) -> Geometry:
        """Cells as large as fit (3 to 9 columns, 1 to 3 lines), narrower where the grid
        is wide (down to MIN_CELL_W); where even that does not fit, the rows and columns
        in view follow the cursor (or the agent)."""
        width, height = self.size.width, self.size.height
        top = 1 if layout.wind else 0
        assert layout.rows is not None and layout.cols is not None
        avail = max(height - top - 1, 1)  # one line for the legend
        cell_w = min(max(width // layout.cols, MIN_CELL_W), 9)
        cell_h = min(max(avail // layout.rows, 1), 3)
        if self.view == "q" and cell_h < 3 and avail >= layout.rows * 3:
            cell_h = 3
        rows = min(layout.rows, max(avail // cell_h, 1))
        cols = min(layout.cols, max(width // cell_w, 1))
        focus = self.cursor if self.show_cursor else \
            (None if self.lane.position is None else layout.position(self.lane.position))
        row0 = _window(self._origin[0], rows, layout.rows, None if focus is None else focus[0])
        col0 = _window(self._origin[1], cols, layout.cols, None if focus is None else focus[1])
        self._origin = (row0, col0)
        left = max((width - cell_w * cols) // 2, 0)
        return Geometry(cell_w, cell_h, top, left, row0, col0, rows, cols)

    def on_click(self, event: events.Click) -> None:
        layout = self.lane.layout
        if self._geometry is not None:
            g = self._geometry
            row = (event.y - g.top) // g.cell_h
            col = (event.x - g.left) // g.cell_w
            assert layout.rows is not None and layout.cols is not None
            if 0 <= row < g.rows and 0 <= col < g.cols:
                row, col = row + g.row0, col + g.col0
                self.cursor = (row, col)
                self.post_message(self.CellClicked(self.index, row, col))
        self.update_frame()

    # -- drawing -------------------------------------------------------------------
    def build(self) -> list[Line]:
        layout = self.lane.layout
        if self.size.width <= 0 or self.size.height <= 0:
            return []
        lane, agent = self.lane, self.lane.agent
        assert layout.rows is not None and layout.cols is not None
        g = self._geometry = self._fit(layout)
        q = agent.Q
        visits = agent.visit_counts.sum(axis=1)
        passenger, dest = self.taxi_slice()
        q_star = self.q_star()
        states = [[layout.states_at(r, c, passenger, dest) for c in range(layout.cols)]
                  for r in range(layout.rows)]
        lo, hi, below, above = self.scale(*self.heat())
        label = {"visits": "visits", "q": "Q(s,a)", "traces": "trace e",
                 "model": "actions known"}.get(self.view, "value")
        if self.view == "traces" and traces_of(lane) is None:
            label = "no traces:"
        if self.view == "model" and model_of(lane) is None:
            label = "no model:"
        counts = self.view == "visits"  # (coloured by log visits, labelled in visits)
        view = g.in_view(layout)  # nothing cut silently: which part is in view
        legend = p.legend(label, float(np.expm1(lo)) if counts else lo,
                          float(np.expm1(hi)) if counts else hi, below, above,
                          self.shared_scale is not None,
                          self.size.width - g.left - (len(view) + 2 if view else 0))
        if label in ("no traces:", "no model:"):  # (the agents without them)
            legend = [Segment(f"{label} this agent learns without one" if label == "no model:"
                              else f"{label} this agent learns without them",
                              colors.style("#bbbbbb", None))]
        elif self.view == "model":
            legend.insert(0, Segment("◇ planned  ", colors.style("#bbbbbb", None)))
        head = queue_head(lane) if self.view == "model" else None
        self._queue_head = -1 if head is None else head[0]
        if head is not None:  # prioritized sweeping: where its next planning update goes
            legend.insert(0, Segment("★ next  ", colors.style("#bbbbbb", None)))
        trail = set(lane.trail)
        self._greedy_path = frozenset(self.greedy.path) if self.greedy is not None else frozenset()
        lines: list[Line] = []
        pad: tuple[Segment, ...] = (Segment(" " * g.left),) if g.left else ()
        in_rows = range(g.row0, g.row0 + g.rows)
        in_cols = range(g.col0, g.col0 + g.cols)
        if layout.wind:
            wind = list(pad)
            for c in in_cols:
                glyph = WIND_GLYPHS.get(layout.wind[c], str(layout.wind[c]))
                if layout.stochastic_wind and layout.wind[c]:
                    glyph += "~"
                wind.append(Segment(glyph.center(g.cell_w), colors.style("#8ecae6", None)))
            lines.append(tuple(wind))
        places = _places(layout) if self.view == "q" else ()
        for r in in_rows:
            cells = [p.paint(self._spec(layout, g, states[r][c], r, c, q, visits, lo, hi,
                                        trail, q_star, passenger, dest, places))
                     for c in in_cols]
            for row in range(g.cell_h):
                lines.append(pad + tuple(seg for cell in cells for seg in cell[row]))
        hint = (Segment(f"{view}  ", colors.style("#ffd166", None)),) if view else ()
        lines.append(pad + hint + tuple(legend))
        return lines

    def _shown_states(self) -> np.ndarray:
        layout = self.lane.layout
        assert layout.rows is not None and layout.cols is not None
        passenger, dest = self.taxi_slice()
        return np.array([layout.states_at(r, c, passenger, dest) for r in range(layout.rows)
                         for c in range(layout.cols)])

    def heat(self) -> tuple[np.ndarray, np.ndarray]:
        lane = self.lane
        q = lane.agent.Q
        visits = lane.agent.visit_counts.sum(axis=1)
        flat = self._shown_states()
        if self.view == "visits":
            return np.log1p(visits.astype(float))[flat], np.ones(flat.size, dtype=bool)
        if self.view == "model":  # how many of each state's actions the model knows
            known = model_of(lane)
            counts = np.zeros(lane.agent.n_states) if known is None else \
                known.sum(axis=1).astype(float)
            return counts[flat], (counts > 0)[flat]
        if self.view == "traces":  # the largest trace of each state's actions
            traces = traces_of(lane)
            e = np.zeros(lane.agent.n_states) if traces is None else traces.max(axis=1)
            return e[flat], (e > 0)[flat]
        if self.view == "q":
            valid = np.isfinite(q) & (visits > 0)[:, None]
            if lane.action_mask is not None:
                valid &= lane.action_mask
            return q[flat], valid[flat]
        return q.max(axis=1)[flat], (visits > 0)[flat]

    def range_of(self, values: np.ndarray, seen: np.ndarray) -> tuple[float, float]:
        lo, hi = self.extent(values, seen)
        picked = values[seen & np.isfinite(values)]
        if self.view == "q" and picked.size > 10:  # a few disastrous moves (the cliff)
            lo = float(np.percentile(picked, 10))  # would flatten the rest
        return lo, hi

    def _background(self, kind: str, s: int, q: np.ndarray, visits: np.ndarray,
                    lo: float, hi: float) -> str:
        if kind in colors.KIND_BG:
            return colors.KIND_BG[kind]
        if self.view == "traces":
            traces = traces_of(self.lane)
            e = 0.0 if traces is None else float(traces[s].max())
            return colors.heat(p.fraction(e, lo, hi)) if e > 0 else colors.UNSEEN
        if self.view == "model":
            known = model_of(self.lane)
            n = 0.0 if known is None else float(known[s].sum())
            return colors.heat(p.fraction(n, 0.0, float(self.lane.agent.n_actions))) if n > 0 \
                else colors.UNSEEN
        if visits[s] <= 0 or self.view == "q":
            return colors.UNSEEN
        if self.view == "visits":
            return colors.heat(p.fraction(math.log1p(visits[s]), lo, hi))
        return colors.heat(p.fraction(float(q[s].max()), lo, hi))

    def _spec(self, layout: Layout, g: Geometry, s: int, r: int, c: int, q: np.ndarray,
              visits: np.ndarray, lo: float, hi: float, trail: set[int],
              q_star: np.ndarray | None, passenger: int, dest: int,
              places: tuple[tuple[int, int] | None, ...]) -> p.CellSpec:
        """The description of cell (r, c), showing state ``s``."""
        w, h = g.cell_w, g.cell_h
        kind = layout.cell_kind(r, c)
        fixed = kind in colors.KIND_BG
        seen = visits[s] > 0
        bg = self._background(kind, s, q, visits, lo, hi)
        marks: list[p.Mark] = []
        slot = w - 1  # where the agent or its trail is marked
        if fixed:
            marks += p.kind_marks(kind, w, h, bg)
        elif self.view == "q":
            best = frozenset(self.lane.greedy(s)) if seen else frozenset()
            backgrounds = [colors.heat(p.fraction(float(v), lo, hi)) if seen else colors.UNSEEN
                           for v in q[s]]
            marks += p.q_slot_marks(q[s].tolist(), backgrounds, best, bool(seen),
                                    layout.action_glyphs, places, w, h)
        elif self.view == "visits":
            if seen:
                marks += p.count_marks(float(visits[s]), w, h, kind == "start")
        else:
            arrows, after = self._arrows(layout, s, bool(seen), q_star, w, h)
            marks += arrows
            slot = min(after, w - 1)
        if kind == "start" and self.view in ("policy", "traces", "model"):
            marks.append(p.put(h // 2, 0, "S", bold=True))
        elif kind == "start" and self.view == "q":
            marks.append(p.put(h // 2, w // 2, "S", bold=True))  # the centre, between ← and →
        taxi = layout.taxi
        if taxi is not None:
            if (r, c) in taxi.depots:
                i = taxi.depots.index((r, c))
                marks += p.depot_marks(i, taxi.depot_letter(i), i == dest, i == passenger, h)
            if (r, c) in taxi.walls_east:
                marks += p.wall_marks(w, h)
        carrying = taxi is not None and taxi.carrying(passenger)
        here = self.lane.position == s
        if s in self._greedy_path and not here and not fixed:  # the greedy check's path
            marks.append(p.put(h // 2, slot, "◆", colors.GREEDY_PATH, bold=True))
        elif self.view == "model" and s == self._queue_head and not here:
            marks.append(p.put(h // 2, slot, "★", colors.GREEDY_PATH, bold=True))
        elif self.view == "model" and s in self.lane.planned_states and not here:
            marks.append(p.put(h // 2, slot, "◇", colors.GREEDY_PATH, bold=True))
        else:
            marks += p.agent_marks(here, s in trail and not fixed, carrying, slot, h)
        if self.show_cursor and self.cursor == (r, c):
            marks += p.cursor_marks(w, h)
        return p.CellSpec(w, h, bg, tuple(marks))

    def _arrows(self, layout: Layout, s: int, seen: bool, q_star: np.ndarray | None,
                w: int, h: int) -> tuple[tuple[p.Mark, ...], int]:
        """The greedy action(s) of ``s``, checked against the optimal ones with the overlay."""
        if not seen:
            return p.arrow_marks("", False, False, None, w, h)
        best = self.lane.greedy(s)
        mask = self.lane.action_mask
        n_valid = layout.n_actions if mask is None else int(mask[s].sum())
        optimal = optimal_actions(q_star, s) if q_star is not None else None
        wrong = optimal is not None and not set(best) & set(optimal)
        return p.arrow_marks("".join(layout.action_glyphs[a] for a in best),
                             len(best) >= n_valid, wrong,
                             layout.action_glyphs[optimal[0]] if optimal else None, w, h)
