"""The one source of randomness for agents: a seeded numpy Generator, read in blocks.

Every random choice an agent makes (the epsilon coin, a random action, a tie between
equal values, a Boltzmann draw, Double Q-learning's coin) takes one uniform number from
a :class:`RandomStream`. Drawing them from the generator a block at a time keeps the hot
loop in plain Python floats, and because each choice consumes exactly one number in a
fixed order, the same seed always gives the same sequence of choices.
"""

from __future__ import annotations

import numpy as np

SeedLike = int | np.random.SeedSequence | np.random.Generator | None

_BLOCK = 1024


class RandomStream:
    """Uniform numbers in [0, 1) from an owned ``numpy.random.Generator``."""

    __slots__ = ("generator", "_buffer", "_index")

    def __init__(self, seed: SeedLike = None) -> None:
        self.generator = seed if isinstance(seed, np.random.Generator) else np.random.default_rng(seed)
        self._buffer: list[float] = []
        self._index = 0

    def uniform(self) -> float:
        """The next uniform number in [0, 1)."""
        i = self._index
        if i >= len(self._buffer):
            self._buffer = self.generator.random(_BLOCK).tolist()
            i = 0
        self._index = i + 1
        return self._buffer[i]

    def below(self, n: int) -> int:
        """A uniform integer in ``range(n)`` (one uniform number)."""
        k = int(self.uniform() * n)
        return k if k < n else n - 1

    def pick(self, items: list[int]) -> int:
        """One of ``items``, uniformly; a single item costs no random number."""
        if len(items) == 1:
            return items[0]
        return items[self.below(len(items))]

