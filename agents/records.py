"""What every episode records, defined once: :class:`Episodes`.

``agents.train`` writes it for one run (arrays of shape (E,)), the batch engine for many
((R, E)), the lab's lane history keeps its columns, and the measures read it. An episode
records its undiscounted return, its length (= its updates), whether it ended in a goal,
and, when a state is watched, that state's visits, how many of them took the watched
action, and max_a Q(state, a) at the episode's end (Double Q: of the mean of its tables).
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from dataclasses import dataclass
from typing import ClassVar

import numpy as np

#: the record's columns, in order (the lab's history and a lab file keep these)
FIELDS = ("returns", "lengths", "successes", "visits", "hits", "values")
#: the columns only a watched state gives
WATCHED = FIELDS[3:]
_DTYPES = {"returns": float, "lengths": np.int64, "successes": bool, "visits": np.int64,
           "hits": np.int64, "values": float}


@dataclass(frozen=True)
class Episodes:
    """Per episode (shape (E,)) or per run and episode ((R, E)): see the module."""

    returns: np.ndarray
    lengths: np.ndarray
    successes: np.ndarray
    visits: np.ndarray | None = None
    """the actions taken in the watched state during each episode (None: none watched)"""
    hits: np.ndarray | None = None
    """how many of them were the watched action"""
    values: np.ndarray | None = None
    """max over the valid actions of Q(watched state, ·) at each episode's end"""
    state: int = -1
    """the watched state (-1: none)"""
    action: int = 0
    """the watched action"""

    FIELDS: ClassVar[tuple[str, ...]] = FIELDS

    @classmethod
    def empty(cls, shape: int | tuple[int, ...], state: int = -1, action: int = 0) -> Episodes:
        """Zeros of ``shape``; the watched columns too when ``state`` >= 0."""
        made = {name: np.zeros(shape, dtype=_DTYPES[name])
                for name in (FIELDS if state >= 0 else FIELDS[:3])}
        return cls(**made, state=state, action=action)

    @classmethod
    def plain(cls, returns: np.ndarray, lengths: np.ndarray) -> Episodes:
        """Returns and lengths alone (no goal reached, no state watched)."""
        returns = np.asarray(returns, dtype=float)
        return cls(returns, np.asarray(lengths, dtype=np.int64),
                   np.zeros(returns.shape, dtype=bool))

    @property
    def watched(self) -> bool:
        """Whether a state was watched (its columns are there)."""
        return self.visits is not None

    @property
    def updates(self) -> int:
        return int(self.lengths.sum())

    def column(self, name: str) -> np.ndarray | None:
        """One of :data:`FIELDS` by name."""
        if name not in FIELDS:
            raise KeyError(name)
        value: np.ndarray | None = getattr(self, name)
        return value

    def columns(self) -> dict[str, np.ndarray]:
        """The columns that are there, by name."""
        return {name: value for name in FIELDS if (value := self.column(name)) is not None}

    def each(self, change: Callable[[np.ndarray], np.ndarray]) -> Episodes:
        """Every column there changed by ``change`` (a slice, a new axis)."""
        kept = [None if (value := self.column(name)) is None else change(value)
                for name in FIELDS]
        returns, lengths, successes, visits, hits, values = kept
        assert returns is not None and lengths is not None and successes is not None
        return Episodes(returns, lengths, successes, visits, hits, values, self.state,
                        self.action)

    def head(self, n: int) -> Episodes:
        """The first ``n`` episodes (of each run)."""
        return self.each(lambda column: column[..., :n])

    @classmethod
    def joined(cls, parts: Sequence[Episodes], axis: int = -1) -> Episodes:
        """Parts one after another: along the episodes (``axis`` -1, a run's episodes in
        turn) or the runs (``axis`` 0). A column one part lacks is missing from the whole."""
        first = parts[0]
        made: dict[str, np.ndarray | None] = {}
        for name in FIELDS:
            kept = [p.column(name) for p in parts]
            made[name] = None if any(k is None for k in kept) else np.concatenate(
                [k for k in kept if k is not None], axis=axis)
        returns, lengths, successes = made.pop("returns"), made.pop("lengths"), \
            made.pop("successes")
        assert returns is not None and lengths is not None and successes is not None
        return cls(returns, lengths, successes, **made, state=first.state,
                   action=first.action)


class Recorded:
    """A result that holds an :class:`Episodes` record as ``episodes`` (one training run,
    a batch of runs) and reads its columns through it."""

    episodes: Episodes

    @property
    def returns(self) -> np.ndarray:
        """Each episode's undiscounted return (per run, for a batch)."""
        return self.episodes.returns

    @property
    def lengths(self) -> np.ndarray:
        """Each episode's steps (= updates)."""
        return self.episodes.lengths

    @property
    def successes(self) -> np.ndarray:
        """Whether each episode terminated in a goal state (known where goals were given)."""
        return self.episodes.successes

    @property
    def updates(self) -> int:
        return self.episodes.updates
