"""Painting grid cells: small pure functions over a description of the cell.

A cell is described by a :class:`CellSpec`: its size, its background and the marks drawn
on it, in order (an arrow, a count, the agent, the cursor ...). The ``*_marks`` functions
turn facts about a state into marks; :func:`paint` turns a description into rows of rich
``Segment``s. Descriptions are plain hashable tuples, so :func:`paint` is memoized: a frame
in which one Q value changed repaints one cell, and an unchanged cell costs a dictionary
look-up. No widget, no env and no agent is touched here.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from functools import lru_cache
from typing import NamedTuple

from rich.segment import Segment

from tui.ui import colors

Mark = tuple
"""("put", row, col, text, fg, bg, bold, dim, underline) or
("fill", row, start, end, bg, text, fg, bold)"""
Rows = tuple[tuple[Segment, ...], ...]


def put(row: int, col: int, text: str, fg: str | None = None, bg: str | None = None,
        bold: bool = False, dim: bool = False, underline: bool = False) -> Mark:
    """Text at (row, col); fg None: black or white, whichever reads on the background."""
    return ("put", row, col, text, fg, bg, bold, dim, underline)


def fill(row: int, start: int, end: int, bg: str, text: str = " ", fg: str | None = None,
         bold: bool = False) -> Mark:
    """Columns [start, end) of ``row`` in ``bg``, each holding ``text``."""
    return ("fill", row, start, end, bg, text, fg, bold)


class CellSpec(NamedTuple):
    """Everything that decides how one cell looks."""

    w: int
    h: int
    bg: str
    marks: tuple[Mark, ...]


class _Canvas:
    """One cell being painted: ``h`` rows of ``w`` characters, each with its own style."""

    __slots__ = ("w", "h", "chars", "styles")

    def __init__(self, w: int, h: int, bg: str) -> None:
        self.w, self.h = w, h
        base = colors.style(colors.contrast(bg), bg)
        self.chars = [[" "] * w for _ in range(h)]
        self.styles = [[base] * w for _ in range(h)]

    def put(self, row: int, col: int, text: str, fg: str | None, bg: str | None,
            bold: bool, dim: bool, underline: bool) -> None:
        for i, ch in enumerate(text):
            c = col + i
            if 0 <= row < self.h and 0 <= c < self.w:
                old = self.styles[row][c]
                back = bg or (old.bgcolor.name if old.bgcolor else None)
                fore = fg or (colors.contrast(back) if back else None)
                self.chars[row][c] = ch
                self.styles[row][c] = colors.style(fore, back, bold, dim, underline)

    def fill(self, row: int, start: int, end: int, bg: str, text: str, fg: str | None,
             bold: bool) -> None:
        for c in range(max(start, 0), min(end, self.w)):
            self.chars[row][c] = text
            self.styles[row][c] = colors.style(fg or colors.contrast(bg), bg, bold)

    def segments(self, row: int) -> tuple[Segment, ...]:
        out: list[Segment] = []
        chars, styles = self.chars[row], self.styles[row]
        start = 0
        for c in range(1, self.w + 1):
            if c == self.w or styles[c] is not styles[start]:
                out.append(Segment("".join(chars[start:c]), styles[start]))
                start = c
        return tuple(out)


@lru_cache(maxsize=16384)
def paint(spec: CellSpec) -> Rows:
    """The cell's rows of segments (memoized: the same description is painted once)."""
    canvas = _Canvas(spec.w, spec.h, spec.bg)
    for mark in spec.marks:
        if mark[0] == "put":
            canvas.put(*mark[1:])
        else:
            canvas.fill(*mark[1:])
    return tuple(canvas.segments(row) for row in range(spec.h))


# -- numbers in a few characters -----------------------------------------------------------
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


def fraction(x: float, lo: float, hi: float) -> float:
    """Where ``x`` sits between lo and hi (nan for a value that is not finite)."""
    if not math.isfinite(x):
        return math.nan
    return 0.5 if hi <= lo else (x - lo) / (hi - lo)


def legend(label: str, lo: float, hi: float, below: bool = False, above: bool = False,
           shared: bool = False, width: int = 1000) -> list[Segment]:
    """The heatmap's scale: ``label  lo ████ hi``; ``≤ lo`` where lower values are clipped
    to its colour (``≥ hi`` above); ``shared``: the scale of every panel on the world,
    said where ``width`` leaves room."""
    ramp = [Segment("█", colors.style(colors.heat(i / 11), None)) for i in range(12)]
    low = ("≤ " if below else "") + compact(lo)
    high = ("≥ " if above else "") + compact(hi)
    text = [Segment(f"{label}  {low} ", colors.style("#bbbbbb", None))]
    tail = f" {high}"
    if shared and len(label) + len(low) + len(high) + 30 <= width:
        tail += " (all panels)"
    return text + ramp + [Segment(tail, colors.style("#bbbbbb", None))]


# -- marks for what a cell shows -------------------------------------------------------------
def kind_marks(kind: str, w: int, h: int, bg: str) -> tuple[Mark, ...]:
    """The fixed drawing of a cliff, a hole, a wall or the goal."""
    mid, centre = h // 2, w // 2
    if kind == "wall":
        return tuple(fill(row, 0, w, bg, "▓", colors.KIND_FG["wall"]) for row in range(h))
    if kind == "cliff":
        return tuple(fill(row, 0, w - 1 if w > 3 else w, bg, "▒", colors.KIND_FG["cliff"])
                     for row in range(h))
    if kind == "hole":
        return (put(mid, centre, "○", colors.KIND_FG["hole"], bold=True),)
    if kind == "goal":
        return (put(mid, centre, "G", colors.KIND_FG["goal"], bold=True),)
    return ()


def arrow_marks(glyphs: str, all_tie: bool, wrong: bool, optimal: str | None,
                w: int, h: int) -> tuple[tuple[Mark, ...], int]:
    """The greedy action(s) as arrows (✱ for a tie of three or more; nothing when every
    action ties), in magenta where no greedy action is optimal, the optimal one at the
    right edge. Returns the marks and the first column after the arrows."""
    mid, centre = h // 2, w // 2
    if not glyphs or all_tie:
        return (), centre
    text = glyphs if len(glyphs) <= min(2, max(w - 2, 1)) else "✱"
    start = centre - len(text) // 2
    marks = [put(mid, start, text, colors.OPTIMAL if wrong else None, bold=True)]
    if wrong and optimal is not None and w >= 6:
        marks.append(put(mid, w - 1, optimal, colors.OPTIMAL))
    return tuple(marks), start + len(text)


def count_marks(count: float, w: int, h: int, start: bool) -> tuple[Mark, ...]:
    """A visit count, centred in all but the last column (the agent's); the start's
    underlined, since an S would hide a digit."""
    room = max(w - 1, 1)
    text = fit_count(count, room)
    return (put(h // 2, max((room - len(text) + 1) // 2, 0), text, bold=start, underline=start),)


def q_slot_marks(values: Sequence[float], backgrounds: Sequence[str], best: frozenset[int],
                 seen: bool, glyphs: Sequence[str], places: Sequence[tuple[int, int] | None],
                 w: int, h: int) -> tuple[Mark, ...]:
    """Every action's value in its own place in the cell: the up move's above, down below,
    left and right beside the centre (``places`` gives (row, -1/0/1) per action, None for
    an action with no place); with one row, the actions side by side in action order."""
    n = len(values)
    some_best = bool(best) and len(best) < n
    if h < 3:
        part = max(w // n, 1)
        return tuple(fill(h // 2, a * part, (a + 1) * part, backgrounds[a],
                          "▲" if a in best and some_best else " ", bold=True) for a in range(n))
    side = max((w - 1) // 3, 1)
    regions = {-1: (0, side), 0: (side, w - side), 1: (w - side, w)}
    marks: list[Mark] = []
    for a, place in enumerate(places):
        if place is None:
            continue
        row, col_key = place
        start, end = regions[col_key]
        width = end - start
        label = " "
        if seen and a in best and some_best:
            label = glyphs[a]
        elif seen and width >= 4:
            label = compact(float(values[a]))[:width]
        marks.append(fill(row, start, end, backgrounds[a]))
        marks.append(put(row, start + max((width - len(label)) // 2, 0), label, bold=a in best))
    return tuple(marks)


def depot_marks(depot: int, letter: str, destination: bool, waiting: bool,
                h: int) -> tuple[Mark, ...]:
    """Taxi: a depot's letter, ◎ where the passenger is bound, ☺ where one waits."""
    color = colors.DEPOT_COLORS[depot]
    row = h // 2 if h == 1 else 0
    marks = [put(row, 0, letter, color, bold=True)]
    if destination:
        marks.append(put(row, 1, "◎", color, bold=True))
    if waiting:
        marks.append(put(h - 1, 1 if h > 1 else 2, "☺", color, bold=True))
    return tuple(marks)


def wall_marks(w: int, h: int) -> tuple[Mark, ...]:
    """Taxi: a wall on the cell's east side."""
    return tuple(put(row, w - 1, "┃", "#ffffff", bold=True) for row in range(h))


def agent_marks(here: bool, on_trail: bool, carrying: bool, slot: int, h: int) -> tuple[Mark, ...]:
    """The agent (◉ when the taxi carries its passenger), or its trail this episode."""
    if here:
        return (put(h // 2, slot, "◉" if carrying else "●", colors.AGENT_MARK, bold=True),)
    if on_trail:
        return (put(h // 2, slot, "∙", colors.TRAIL),)
    return ()


def cursor_marks(w: int, h: int) -> tuple[Mark, ...]:
    """Brackets at the cell's edges."""
    if w < 3:  # (a narrow cell: its left edge only)
        return (put(h // 2, 0, "[", colors.CURSOR, bold=True),)
    return (put(h // 2, 0, "[", colors.CURSOR, bold=True),
            put(h // 2, w - 1, "]", colors.CURSOR, bold=True))
