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


def round_ticks(low: float, high: float, count: int = 5) -> list[float]:
    """About ``count`` round values (1, 2, 2.5 or 5 times a power of ten apart) in
    [``low``, ``high``], for a value axis (-100, -75, -50, -25; 0, 0.05, 0.1)."""
    if not high > low:
        return [low]
    raw = (high - low) / max(count - 1, 1)
    magnitude = 10.0 ** np.floor(np.log10(raw))
    steps = [m * magnitude for m in (0.5, 1, 2, 2.5, 5, 10)]

    def ticks_of(step: float) -> int:
        return int(np.floor(high / step + 1e-9) - np.ceil(low / step - 1e-9)) + 1

    step = min(steps, key=lambda s: (abs(ticks_of(s) - count), s))  # (a tie: more ticks)
    first = np.ceil(low / step - 1e-9) * step
    ticks = np.arange(first, high + step * 1e-9, step)
    return [0.0 if abs(t) < step * 1e-9 else float(round(t, 10)) for t in ticks]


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


#: the measures the app's curves draw from every lane's history; :func:`app_measures`
#: adds success (on a world with a goal), value and action-share at the watched state
APP_MEASURES = ("return", "length", "episodes", "cumulative-reward")


def state_measure(metric: str, checks: tuple[str, ...] = ()) -> str | None:
    """The experiment's own measure where it names a state (action-share:A:left), else the
    first check's that does; None where none does."""
    for text in (metric, *checks):
        if text.split(":", 1)[0] in ("action-share", "value"):
            return text
    return None


def watched_spec(metric: str, checks: tuple[str, ...] = ()) -> str:
    """The measure whose state every lane's episode records watch: :func:`state_measure`,
    else the value at the start."""
    return state_measure(metric, checks) or "value:start"


def app_measures(watching: str, has_goal: bool) -> tuple[str, ...]:
    """What ``m`` cycles through: the four every history gives, success where the world
    has a goal, the value at the watched state and the watched action's share there."""
    name, _, rest = watching.partition(":")
    state = rest.split(":", 1)[0] if rest else "start"
    out = list(APP_MEASURES) + (["success"] if has_goal else [])
    out.append(f"value:{state}")
    if name == "action-share":
        out.append(watching)
    return tuple(out)
