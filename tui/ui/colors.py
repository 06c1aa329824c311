"""Colours: the heatmap palette, fixed cell kinds, and one colour per agent."""

from __future__ import annotations

import math
from functools import lru_cache

from rich.style import Style

from tui.lab.series import PLOT_COLORS  # noqa: F401  (the curves' colours, shared with train)

#: low -> high, a viridis-like ramp that stays readable in 256-colour terminals too
PALETTE = ((0x44, 0x01, 0x54), (0x3B, 0x52, 0x8B), (0x21, 0x91, 0x8C),
           (0x5E, 0xC9, 0x62), (0xFD, 0xE7, 0x25))
UNSEEN = "#2a2a32"
KIND_BG = {"cliff": "#5a1717", "hole": "#0d1b33", "goal": "#1e6b33", "wall": "#4a4a4a"}
KIND_FG = {"cliff": "#c0392b", "hole": "#7fa7d9", "goal": "#ffffff", "wall": "#8a8a8a"}
DEPOT_COLORS = ("#e74c3c", "#2ecc71", "#f1c40f", "#3498db")  # R G Y B
AGENT_MARK = "#ff9f1c"
TRAIL = "#d0d0d0"
GREEDY_PATH = "#4cc9f0"
OPTIMAL = "#ff4fd8"
CURSOR = "#ffffff"
AGENT_COLORS = ("#ff9f1c", "#4cc9f0", "#f72585", "#80ed99")


def band(rgb: tuple[int, int, int], share: float = 0.45) -> tuple[int, int, int]:
    """An agent's colour as its band's shade: ``share`` of it over the dark background, so
    the band reads as an area behind the agent's mean (a lighter weight of its colour)."""
    base = (0x16, 0x1c, 0x24)
    r, g, b = (round(base[k] + (rgb[k] - base[k]) * share) for k in range(3))
    return r, g, b


def hex_of(rgb: tuple[int, int, int]) -> str:
    return "#{:02x}{:02x}{:02x}".format(*rgb)


def heat(fraction: float) -> str:
    """The palette colour at ``fraction`` in [0, 1], as #rrggbb."""
    if math.isnan(fraction):
        return UNSEEN
    x = min(max(fraction, 0.0), 1.0) * (len(PALETTE) - 1)
    i = min(int(x), len(PALETTE) - 2)
    t = x - i
    a, b = PALETTE[i], PALETTE[i + 1]
    r, g, bl = (round(a[k] + (b[k] - a[k]) * t) for k in range(3))
    return f"#{r:02x}{g:02x}{bl:02x}"


def contrast(background: str) -> str:
    """Black or white, whichever reads better on ``background``."""
    r, g, b = (int(background[i:i + 2], 16) for i in (1, 3, 5))
    return "#000000" if 0.299 * r + 0.587 * g + 0.114 * b > 150 else "#ffffff"


@lru_cache(maxsize=4096)
def style(fg: str | None, bg: str | None, bold: bool = False, dim: bool = False,
          underline: bool = False) -> Style:
    return Style(color=fg, bgcolor=bg, bold=bold, dim=dim, underline=underline)
