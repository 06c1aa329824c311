"""Plotting helpers the app and ``train`` share (no UI imports)."""

from __future__ import annotations

import numpy as np


def nice_ticks(n: int, count: int = 6) -> list[int]:
    """Round episode numbers from 1 to about ``n``."""
    if n <= 1:
        return [1]
    raw = n / count
    magnitude = 10 ** int(np.floor(np.log10(raw))) if raw >= 1 else 1
    step = next(m * magnitude for m in (1, 2, 5, 10) if m * magnitude >= raw)
    return [1] + list(range(step, n + 1, step))


def average_window(episodes: int, smallest: int = 10, per_curve: int = 100) -> int:
    """The moving average's width for a curve of ``episodes``: ``smallest`` up to a
    thousand episodes, then a round number near one hundredth of them (1, 2 or 5 times a
    power of ten), so that a long run's curve is as smooth as a short one's."""
    raw = episodes / per_curve
    if raw <= smallest:
        return smallest
    magnitude = 10 ** int(np.floor(np.log10(raw)))
    return int(next(m * magnitude for m in (1, 2, 5, 10) if m * magnitude >= raw))
