"""Per-episode schedules for epsilon (or a Boltzmann temperature).

``schedule.value(t)`` is the parameter's value for episode ``t`` (0 for the first),
never below ``minimum`` (Exercise 1 of the chapter).
"""

from __future__ import annotations

from dataclasses import dataclass

from agents.validation import check_number


@dataclass(frozen=True)
class Schedule:
    """Base: a value per episode index, floored at ``minimum``."""

    start: float
    """the value in the first episode"""
    minimum: float = 0.0
    """the floor no episode goes below"""

    def __post_init__(self) -> None:
        check_number("start", self.start, 0.0, None)
        check_number("minimum", self.minimum, 0.0, None)

    def raw(self, t: int) -> float:
        raise NotImplementedError

    def value(self, t: int) -> float:
        """The value for episode ``t`` (0-based)."""
        return max(self.minimum, self.raw(t))

    def describe(self) -> str:
        raise NotImplementedError


@dataclass(frozen=True)
class ConstantSchedule(Schedule):
    """The same value every episode (the floor does not apply)."""

    def raw(self, t: int) -> float:
        return self.start

    def value(self, t: int) -> float:
        return self.start

    def describe(self) -> str:
        return "constant"


@dataclass(frozen=True)
class LinearSchedule(Schedule):
    """``start - t * rate``."""

    rate: float = 0.001
    """how much the value falls per episode"""

    def __post_init__(self) -> None:
        super().__post_init__()
        check_number("rate", self.rate, 0.0, None)

    def raw(self, t: int) -> float:
        return self.start - t * self.rate

    def describe(self) -> str:
        return f"linear -{self.rate:g}/ep"


@dataclass(frozen=True)
class ExponentialSchedule(Schedule):
    """``start * decay ** t`` (the chapter's ``epsilon_decay``)."""

    decay: float = 0.995
    """the factor per episode, in (0, 1]"""

    def __post_init__(self) -> None:
        super().__post_init__()
        check_number("decay", self.decay, 0.0, 1.0, low_open=True)

    def raw(self, t: int) -> float:
        return self.start * self.decay**t

    def describe(self) -> str:
        return f"exp ×{self.decay:g}/ep"


@dataclass(frozen=True)
class StepSchedule(Schedule):
    """``start / (1 + t / k)``."""

    k: float = 100.0
    """the episode count that halves the value"""

    def __post_init__(self) -> None:
        super().__post_init__()
        check_number("k", self.k, 0.0, None, low_open=True)

    def raw(self, t: int) -> float:
        return self.start / (1.0 + t / self.k)

    def describe(self) -> str:
        return f"step k={self.k:g}"


SCHEDULES = ("constant", "linear", "exponential", "step")


def make_schedule(
    kind: str,
    start: float,
    *,
    minimum: float = 0.0,
    rate: float = 0.001,
    decay: float = 0.995,
    k: float = 100.0,
) -> Schedule:
    """A schedule by name: constant, linear, exponential or step."""
    key = kind.lower()
    if key == "constant":
        return ConstantSchedule(start, minimum)
    if key == "linear":
        return LinearSchedule(start, minimum, rate)
    if key in ("exponential", "exp"):
        return ExponentialSchedule(start, minimum, decay)
    if key == "step":
        return StepSchedule(start, minimum, k)
    raise ValueError(f"unknown schedule {kind!r}; valid: {', '.join(SCHEDULES)}")
