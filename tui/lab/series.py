"""Series helpers the app and ``train`` share (no UI imports): episode ticks, moving
averages, decimation, and the colour each agent is plotted in."""

from __future__ import annotations

import numpy as np

#: one colour per agent, as (r, g, b), in the curves of the app and of ``train --plot``
PLOT_COLORS = ((255, 159, 28), (76, 201, 240), (247, 37, 133), (128, 237, 153))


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


def moving_average(values: np.ndarray, window: int) -> np.ndarray:
    """Trailing mean over up to ``window`` values (shorter at the start)."""
    if values.size == 0:
        return values.astype(float)
    cumulative = np.cumsum(np.insert(values.astype(float), 0, 0.0))
    idx = np.arange(1, values.size + 1)
    lo = np.maximum(idx - window, 0)
    return (cumulative[idx] - cumulative[lo]) / (idx - lo)


def decimate(x: np.ndarray, y: np.ndarray, max_points: int) -> tuple[np.ndarray, np.ndarray]:
    """At most ``max_points`` points: means over equal bins of ``x``."""
    if x.size <= max_points:
        return x, y
    edges = np.linspace(0, x.size, max_points + 1).astype(int)
    xs = np.array([x[a:b].mean() for a, b in zip(edges[:-1], edges[1:], strict=True)])
    ys = np.array([y[a:b].mean() for a, b in zip(edges[:-1], edges[1:], strict=True)])
    return xs, ys


#: the measures the app's curves draw from each lane's history (train --metric has more)
APP_MEASURES = ("return", "length", "episodes", "cumulative-reward")


def history_curve(x: np.ndarray, returns: np.ndarray, lengths: np.ndarray, stride: int,
                  measure: str) -> tuple[np.ndarray, np.ndarray]:
    """A lane's curve in ``measure`` from its history's points (each the mean of
    ``stride`` episodes, centred on episode ``x``): per episode (return, length), or
    against the time step each point's last episode ended at (episodes completed,
    cumulative reward)."""
    if measure == "return":
        return x, returns
    if measure == "length":
        return x, lengths
    steps = np.concatenate([[0.0], np.cumsum(lengths * stride)])  # (from step 0: none yet)
    if measure == "episodes":
        return steps, np.arange(x.size + 1, dtype=float) * stride
    if measure == "cumulative-reward":
        return steps, np.concatenate([[0.0], np.cumsum(returns * stride)])
    raise ValueError(f"the app's curves draw {', '.join(APP_MEASURES)}, not {measure!r}")
