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
