"""GridView: one agent's table drawn as coloured cells, line by line.

Three views: ``policy`` (greedy arrows over a value heatmap), ``q`` (every action's value
in its own slot of the cell), ``visits`` (how often each state was updated). Envs without
a grid (maxbias) get a table of Q(s, a) coloured the same way. Everything drawn comes from
the lane's agent and the env's layout; nothing here changes them.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from rich.segment import Segment
from textual import events
from textual.message import Message
from textual.reactive import reactive
from textual.strip import Strip
from textual.widget import Widget

from agents.planning import optimal_actions
from envs.layout import Layout
from tui import colors
from tui.simulation import Lane

VIEWS = ("policy", "q", "visits")
VIEW_LABELS = {"policy": "policy over value", "q": "Q-values per action", "visits": "visit counts"}
WIND_GLYPHS = {0: "·", 1: "↑", 2: "⇈"}


def compact(x: float) -> str:
    """A number in at most 5 characters."""
    if not math.isfinite(x):
        return "—"
    ax = abs(x)
    if ax >= 10_000:
        return f"{x / 1000:.0f}k"
    if ax >= 1000:
        return f"{x / 1000:.1f}k"
    if ax >= 100 or x == int(x):
        return f"{x:.0f}"
    if ax >= 10:
        return f"{x:.1f}"
    return f"{x:.2f}"


def fit_count(x: float, width: int) -> str:
    """A count in at most ``width`` characters, rounded (12345 -> '12k'), never cut."""
    n = int(round(x))
    for text in (str(n), f"{n / 1e3:.1f}k", f"{n / 1e3:.0f}k", f"{n / 1e6:.1f}M",
                 f"{n / 1e6:.0f}M", f"{n / 1e9:.0f}G"):
        if len(text) <= width and not (text.startswith("0") and n >= 1000):
            return text
    return "+" * max(width, 1)


@dataclass
class Geometry:
    cell_w: int
    cell_h: int
    top: int
    """rows above the grid (the wind row)"""
    left: int


class Cell:
    """One cell being drawn: ``h`` rows of ``w`` characters, each with its own style."""

    __slots__ = ("w", "h", "chars", "styles")

    def __init__(self, w: int, h: int, bg: str) -> None:
        self.w, self.h = w, h
        base = colors.style(colors.contrast(bg), bg)
        self.chars = [[" "] * w for _ in range(h)]
        self.styles = [[base] * w for _ in range(h)]

    def put(self, row: int, col: int, text: str, fg: str | None = None, bg: str | None = None,
            bold: bool = False, dim: bool = False, underline: bool = False) -> None:
        for i, ch in enumerate(text):
            c = col + i
            if 0 <= row < self.h and 0 <= c < self.w:
                old = self.styles[row][c]
                back = bg or (old.bgcolor.name if old.bgcolor else None)
                fore = fg or (colors.contrast(back) if back else None)
                self.chars[row][c] = ch
                self.styles[row][c] = colors.style(fore, back, bold, dim, underline)

    def fill(self, row: int, start: int, end: int, bg: str, text: str = " ",
             fg: str | None = None, bold: bool = False) -> None:
        for c in range(max(start, 0), min(end, self.w)):
            self.chars[row][c] = text
            self.styles[row][c] = colors.style(fg or colors.contrast(bg), bg, bold)

    def segments(self, row: int) -> list[Segment]:
        out: list[Segment] = []
        chars, styles = self.chars[row], self.styles[row]
        start = 0
        for c in range(1, self.w + 1):
            if c == self.w or styles[c] is not styles[start]:
                out.append(Segment("".join(chars[start:c]), styles[start]))
                start = c
        return out


class GridView(Widget):
    """The grid (or table) of one lane."""

    DEFAULT_CSS = """
    GridView { height: 1fr; width: 1fr; }
    """

    view: reactive[str] = reactive("policy", layout=False)
    show_optimal: reactive[bool] = reactive(False, layout=False)
    show_cursor: reactive[bool] = reactive(False, layout=False)

    class CellClicked(Message):
        """The user clicked the cell at (row, col) of lane ``index``."""

        def __init__(self, index: int, row: int, col: int) -> None:
            super().__init__()
            self.index, self.row, self.col = index, row, col

    def __init__(self, index: int, **kwargs: object) -> None:
        super().__init__(**kwargs)  # type: ignore[arg-type]
        self.index = index
        self.cursor = (0, 0)
        self._lines: list[Strip] | None = None
        self._geometry: Geometry | None = None
        self._last_slice = (4, 0)  # Taxi: passenger in the taxi, bound for R

    # -- data ----------------------------------------------------------------------
    @property
    def lane(self) -> Lane:
        return self.app.simulation.lanes[self.index]  # type: ignore[attr-defined]

    def q_star(self) -> np.ndarray | None:
        if not self.show_optimal:
            return None
        return self.app.simulation.optimal_q(self.lane)  # type: ignore[attr-defined]

    def update_frame(self) -> None:
        """Redraw from the lane's current numbers (read now, while the caller holds them still)."""
        self._lines = self._build() if self.size.area else None
        self.refresh()

    def watch_view(self) -> None:
        self.update_frame()

    def watch_show_optimal(self) -> None:
        self.update_frame()

    def watch_show_cursor(self) -> None:
        self.update_frame()

    def on_resize(self) -> None:
        self._lines = None

    def cursor_state(self) -> int | None:
        layout = self.lane.layout
        if not layout.is_grid:
            row = self.cursor[0]
            return row if row < layout.n_states else None
        return layout.states_at(*self.cursor, *self._taxi_slice())

    def move_cursor(self, d_row: int, d_col: int) -> None:
        layout = self.lane.layout
        rows = layout.rows if layout.is_grid else layout.n_states
        cols = layout.cols if layout.is_grid else 1
        assert rows is not None and cols is not None
        r = min(max(self.cursor[0] + d_row, 0), rows - 1)
        c = min(max(self.cursor[1] + d_col, 0), cols - 1)
        self.cursor = (r, c)
        self.update_frame()

    def _taxi_slice(self) -> tuple[int, int]:
        layout = self.lane.layout
        if layout.taxi is None:
            return 0, 0
        state = self.lane.position
        if state is None:  # between fast-forward chunks: keep the slice last shown
            return self._last_slice
        _, _, passenger, dest = layout.taxi.decode(state)
        self._last_slice = (passenger, dest)
        return passenger, dest

    # -- geometry ------------------------------------------------------------------
    def _fit(self, layout: Layout) -> Geometry:
        width, height = self.size.width, self.size.height
        top = 1 if layout.wind else 0
        assert layout.rows is not None and layout.cols is not None
        avail = max(height - top - 1, 1)  # one line for the legend
        cell_w = min(max(width // layout.cols, 3), 9)
        cell_h = min(max(avail // layout.rows, 1), 3)
        if self.view == "q" and cell_h < 3 and avail >= layout.rows * 3:
            cell_h = 3
        left = max((width - cell_w * layout.cols) // 2, 0)
        return Geometry(cell_w, cell_h, top, left)

    def on_click(self, event: events.Click) -> None:
        layout = self.lane.layout
        if layout.is_grid and self._geometry is not None:
            g = self._geometry
            row = (event.y - g.top) // g.cell_h
            col = (event.x - g.left) // g.cell_w
            assert layout.rows is not None and layout.cols is not None
            if 0 <= row < layout.rows and 0 <= col < layout.cols:
                self.cursor = (row, col)
                self.post_message(self.CellClicked(self.index, row, col))
        elif not layout.is_grid and 1 <= event.y <= layout.n_states:
            self.cursor = (event.y - 1, 0)
            self.post_message(self.CellClicked(self.index, event.y - 1, 0))
        self.update_frame()

    # -- drawing -------------------------------------------------------------------
    def render_line(self, y: int) -> Strip:
        if self._lines is None:
            self._lines = self._build()
        if y < len(self._lines):
            return self._lines[y]
        return Strip.blank(self.size.width)

    def _scale(self, values: np.ndarray, seen: np.ndarray) -> tuple[float, float]:
        finite = values[seen & np.isfinite(values)]
        if finite.size == 0:
            return 0.0, 0.0
        return float(finite.min()), float(finite.max())

    @staticmethod
    def _fraction(x: float, lo: float, hi: float) -> float:
        if not math.isfinite(x):
            return math.nan
        return 0.5 if hi <= lo else (x - lo) / (hi - lo)

    def _build(self) -> list[Strip]:
        layout = self.lane.layout
        width = self.size.width
        if width <= 0 or self.size.height <= 0:
            return []
        lines = self._build_grid(layout) if layout.is_grid else self._build_table(layout)
        return [Strip(line).crop_extend(0, width, None) for line in lines]

    def _legend(self, label: str, lo: float, hi: float) -> list[Segment]:
        ramp = [Segment("█", colors.style(colors.heat(i / 11), None)) for i in range(12)]
        text = [Segment(f"{label}  {compact(lo)} ", colors.style("#bbbbbb", None))]
        text += ramp + [Segment(f" {compact(hi)}", colors.style("#bbbbbb", None))]
        return text

    def _build_grid(self, layout: Layout) -> list[list[Segment]]:
        lane, agent = self.lane, self.lane.agent
        assert layout.rows is not None and layout.cols is not None
        g = self._geometry = self._fit(layout)
        q = agent.Q
        visits = agent.visit_counts.sum(axis=1)
        seen_state = visits > 0
        passenger, dest = self._taxi_slice()
        q_star = self.q_star()
        states = [[layout.states_at(r, c, passenger, dest) for c in range(layout.cols)]
                  for r in range(layout.rows)]
        flat = np.array(states).ravel()
        if self.view == "visits":
            values = np.log1p(visits.astype(float))
            lo, hi = self._scale(values[flat], np.ones(flat.size, dtype=bool))
            legend = self._legend("visits", float(np.expm1(lo)), float(np.expm1(hi)))
        elif self.view == "q":
            valid = np.isfinite(q) & seen_state[:, None]
            if self.lane.action_mask is not None:
                valid &= self.lane.action_mask
            lo, hi = self._scale(q[flat], valid[flat])
            picked = q[flat][valid[flat]]
            if picked.size > 10:  # a few disastrous moves (the cliff) would flatten the rest
                lo = float(np.percentile(picked, 10))
            legend = self._legend("Q(s,a)", lo, hi)
        else:
            values = q.max(axis=1)
            lo, hi = self._scale(values[flat], seen_state[flat])
            legend = self._legend("value", lo, hi)
        trail = set(lane.trail)
        lines: list[list[Segment]] = []
        pad = [Segment(" " * g.left)] if g.left else []
        if layout.wind:
            wind = pad[:]
            for c in range(layout.cols):
                glyph = WIND_GLYPHS.get(layout.wind[c], str(layout.wind[c]))
                if layout.stochastic_wind and layout.wind[c]:
                    glyph += "~"
                wind.append(Segment(glyph.center(g.cell_w), colors.style("#8ecae6", None)))
            lines.append(wind)
        for r in range(layout.rows):
            cells = []
            for c in range(layout.cols):
                s = states[r][c]
                kind = layout.cell_kind(r, c)
                cell = self._cell(layout, g, s, kind, r, c, q, visits, lo, hi,
                                  trail, q_star, passenger, dest)
                cells.append(cell)
            for row in range(g.cell_h):
                line = pad[:]
                for cell in cells:
                    line.extend(cell.segments(row))
                lines.append(line)
        lines.append(pad + legend)
        return lines

    def _cell(self, layout: Layout, g: Geometry, s: int, kind: str, r: int, c: int,
              q: np.ndarray, visits: np.ndarray, lo: float, hi: float,
              trail: set[int], q_star: np.ndarray | None, passenger: int, dest: int) -> Cell:
        w, h = g.cell_w, g.cell_h
        mid = h // 2
        centre = w // 2
        seen = visits[s] > 0
        fixed = kind in ("cliff", "hole", "goal")
        if fixed:
            bg = colors.KIND_BG[kind]
        elif self.view == "visits":
            bg = colors.heat(self._fraction(math.log1p(visits[s]), lo, hi)) if seen else colors.UNSEEN
        elif self.view == "policy":
            bg = colors.heat(self._fraction(float(q[s].max()), lo, hi)) if seen else colors.UNSEEN
        else:
            bg = colors.UNSEEN
        cell = Cell(w, h, bg)
        slot = w - 1  # where the agent or its trail is marked
        if kind == "cliff":
            for row in range(h):
                cell.fill(row, 0, w - 1 if w > 3 else w, bg, "▒", colors.KIND_FG["cliff"])
        elif kind == "hole":
            cell.put(mid, centre, "○", colors.KIND_FG["hole"], bold=True)
        elif kind == "goal":
            cell.put(mid, centre, "G", colors.KIND_FG["goal"], bold=True)
        elif self.view == "q":
            self._q_slots(cell, layout, s, q, lo, hi, seen)
        elif self.view == "visits":
            if seen:
                room = max(w - 1, 1)  # the last column is the agent's
                text = fit_count(float(visits[s]), room)
                # the start is marked by underlining its count: an S would hide a digit
                cell.put(mid, max((room - len(text) + 1) // 2, 0), text,
                         bold=kind == "start", underline=kind == "start")
        else:
            slot = min(self._arrows(cell, layout, s, seen, q_star, mid, centre), w - 1)
        if kind == "start" and self.view == "policy":
            cell.put(mid, 0, "S", bold=True)
        elif kind == "start" and self.view == "q":
            cell.put(mid, w // 2, "S", bold=True)  # the centre mark, between left and right
        if layout.taxi is not None:
            self._taxi_marks(cell, layout, r, c, passenger, dest, mid, centre)
        lane = self.lane
        if lane.position == s:
            glyph = "◉" if layout.taxi is not None and passenger == 4 else "●"
            cell.put(mid, slot, glyph, colors.AGENT_MARK, bold=True)
        elif s in trail and not fixed:
            cell.put(mid, slot, "∙", colors.TRAIL)
        if self.show_cursor and self.cursor == (r, c) and w >= 3:
            cell.put(mid, 0, "[", colors.CURSOR, bold=True)
            cell.put(mid, w - 1, "]", colors.CURSOR, bold=True)
        return cell

    def _arrows(self, cell: Cell, layout: Layout, s: int, seen: bool,
                q_star: np.ndarray | None, mid: int, centre: int) -> int:
        """Draw the greedy action(s) of ``s``; returns the first column after them."""
        if not seen:
            return centre
        best = self.lane.greedy(s)
        n_valid = layout.n_actions if self.lane.action_mask is None else int(
            self.lane.action_mask[s].sum())
        if len(best) >= n_valid:
            return centre  # every action ties: no preference to show
        text = "".join(layout.action_glyphs[a] for a in best)
        if len(text) > min(2, max(cell.w - 2, 1)):
            text = "✱"  # a tie of three or more
        wrong = q_star is not None and not set(best) & set(optimal_actions(q_star, s))
        start = centre - len(text) // 2
        cell.put(mid, start, text, colors.OPTIMAL if wrong else None, bold=True)
        if wrong and q_star is not None and cell.w >= 6:
            glyph = layout.action_glyphs[optimal_actions(q_star, s)[0]]
            cell.put(mid, cell.w - 1, glyph, colors.OPTIMAL)
        return start + len(text)

    def _q_slots(self, cell: Cell, layout: Layout, s: int, q: np.ndarray, lo: float, hi: float,
                 seen: bool) -> None:
        w, h = cell.w, cell.h
        row_q = q[s]
        best = set(self.lane.greedy(s)) if seen else set()
        side = max((w - 1) // 3, 1)
        regions = {-1: (0, side), 0: (side, w - side), 1: (w - side, w)}
        if h < 3:  # one row: the actions side by side, in action order
            n = layout.n_actions
            part = max(w // n, 1)
            for a in range(n):
                bg = colors.heat(self._fraction(float(row_q[a]), lo, hi)) if seen else colors.UNSEEN
                cell.fill(h // 2, a * part, (a + 1) * part, bg,
                          "▲" if a in best and len(best) < n else " ", bold=True)
            return
        taxi_extra = {4: (2, -1), 5: (2, 1)}  # pickup, dropoff: bottom corners
        for a, move in enumerate(layout.action_moves):
            if move is None:
                if a not in taxi_extra:
                    continue
                row, col_key = taxi_extra[a]
            else:
                row, col_key = move[0] + 1, move[1]
            start, end = regions[col_key]
            bg = colors.heat(self._fraction(float(row_q[a]), lo, hi)) if seen else colors.UNSEEN
            label = " "
            width = end - start
            if seen and a in best and len(best) < layout.n_actions:
                label = layout.action_glyphs[a]
            elif seen and width >= 4:
                label = compact(float(row_q[a]))[:width]
            cell.fill(row, start, end, bg)
            cell.put(row, start + max((width - len(label)) // 2, 0), label,
                     bold=a in best)

    def _taxi_marks(self, cell: Cell, layout: Layout, r: int, c: int, passenger: int,
                    dest: int, mid: int, centre: int) -> None:
        taxi = layout.taxi
        assert taxi is not None
        if (r, c) in taxi.depots:
            i = taxi.depots.index((r, c))
            letter = "RGYB"[i]
            cell.put(mid if cell.h == 1 else 0, 0, letter, colors.DEPOT_COLORS[i], bold=True)
            if i == dest:
                cell.put(mid if cell.h == 1 else 0, 1, "◎", colors.DEPOT_COLORS[i], bold=True)
            if i == passenger:
                cell.put(cell.h - 1, 1 if cell.h > 1 else 2, "☺", colors.DEPOT_COLORS[i],
                         bold=True)
        if (r, c) in taxi.walls_east:
            for row in range(cell.h):
                cell.put(row, cell.w - 1, "┃", "#ffffff", bold=True)

    def _terminal_states(self) -> set[int]:
        """States whose every action ends the episode where it stands (maxbias's end)."""
        table = getattr(self.lane.env.unwrapped, "P", None)  # type: ignore[attr-defined]
        if not isinstance(table, dict):
            return set()
        return {s for s, row in table.items()
                if all(len(o) == 1 and o[0][1] == s and o[0][3] for o in row.values())}

    def _build_table(self, layout: Layout) -> list[list[Segment]]:
        agent = self.lane.agent
        q = agent.Q
        visits = agent.visit_counts
        names = layout.state_names or tuple(str(s) for s in range(layout.n_states))
        n_show = min(layout.n_states, max(self.size.height - 2, 1))
        valid = np.ones_like(q, dtype=bool)
        if self.lane.action_mask is not None:
            valid = self.lane.action_mask
        if self.view == "visits":
            values = np.log1p(visits.astype(float))
        else:
            values = q
        seen = (visits > 0) & valid
        lo, hi = self._scale(values, seen)
        col_w = max(min((self.size.width - 8) // max(layout.n_actions, 1), 8), 4)
        digits = 2 if col_w >= 6 else 1
        terminal = self._terminal_states()
        head = [Segment("state ".rjust(7), colors.style("#bbbbbb", None))]
        for a in range(layout.n_actions):
            head.append(Segment(layout.action_glyphs[a].center(col_w), colors.style("#bbbbbb", None)))
        lines = [head]
        for s in range(n_show):
            here = self.lane.position == s
            mark = "●" if here else " "
            cursor = self.show_cursor and self.cursor[0] == s
            label = ("[" if cursor else " ") + names[s][:4].rjust(4) + mark + ("]" if cursor else " ")
            line = [Segment(label, colors.style(colors.AGENT_MARK if here else "#dddddd", None))]
            if s in terminal:
                line.append(Segment("terminal".center(col_w), colors.style("#777777", None)))
                lines.append(line)
                continue
            best = set(agent.greedy_actions(s, valid[s])) if seen[s].any() else set()
            for a in range(layout.n_actions):
                if not valid[s, a]:
                    line.append(Segment("—".center(col_w), colors.style("#555555", None)))
                    continue
                v = float(values[s, a])
                bg = colors.heat(self._fraction(v, lo, hi)) if seen[s, a] else colors.UNSEEN
                shown = float(visits[s, a]) if self.view == "visits" else float(q[s, a])
                text = (compact(shown) if self.view == "visits" else f"{shown:.{digits}f}")
                text = text[:col_w].center(col_w)
                line.append(Segment(text, colors.style(colors.contrast(bg), bg, a in best)))
            lines.append(line)
        label = "visits" if self.view == "visits" else "Q(s,a)"
        if self.view == "visits":
            lo, hi = float(np.expm1(lo)), float(np.expm1(hi))
        lines.append(self._legend(label, lo, hi))
        return lines
