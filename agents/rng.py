"""The one source of randomness for agents: a seeded numpy Generator, read in blocks.

Every random choice an agent makes (the epsilon coin, a random action, a tie between
equal values, a Boltzmann draw, Double Q-learning's coin) takes uniform numbers from a
:class:`RandomStream`, through :func:`agents.rules.uniform`. Drawing them from the
generator a block at a time keeps the hot loop in plain Python floats, and because each
choice consumes its numbers in a fixed order, the same seed gives the same choices.

The generator is ``numpy.random.Generator(numpy.random.SFC64(seed))``: a small generator
the compiled batch engine steps inline, bit for bit as numpy does, so a stream can be
handed to it (:meth:`RandomStream.position`) and taken back (:meth:`RandomStream.resume`)
without a number lost or repeated.
"""

from __future__ import annotations

from typing import Any

import numpy as np

SeedLike = int | np.random.SeedSequence | np.random.Generator | None

_BLOCK = 1024


def generator(seed: SeedLike = None) -> np.random.Generator:
    """A seeded generator on SFC64 (a Generator passed in is used as it is)."""
    if isinstance(seed, np.random.Generator):
        return seed
    return np.random.Generator(np.random.SFC64(seed))


def sfc64_state(seed: int | np.random.SeedSequence | None) -> np.ndarray:
    """The four 64-bit words of the SFC64 state ``seed`` starts from (for the engine)."""
    return np.array(np.random.SFC64(seed).state["state"]["state"], dtype=np.uint64)


class RandomStream:
    """Uniform numbers in [0, 1) from an owned ``numpy.random.Generator``."""

    __slots__ = ("generator", "_buffer", "_index", "_block_state")

    def __init__(self, seed: SeedLike = None) -> None:
        self.generator = generator(seed)
        self._buffer: list[float] = []
        self._index = 0
        self._block_state: Any = None

    def uniform(self) -> float:
        """The next uniform number in [0, 1)."""
        i = self._index
        if i >= len(self._buffer):
            self._block_state = self.generator.bit_generator.state
            self._buffer = self.generator.random(_BLOCK).tolist()
            i = 0
        self._index = i + 1
        return self._buffer[i]

    # -- handing the stream to the compiled engine and back -----------------------------
    def position(self) -> np.ndarray:
        """The SFC64 state whose next number is this stream's next number (4 x uint64)."""
        bit_generator = self.generator.bit_generator
        if not isinstance(bit_generator, np.random.SFC64):
            raise ValueError("only an SFC64 stream can be handed to the batch engine")
        if self._index >= len(self._buffer) or self._block_state is None:
            return np.array(bit_generator.state["state"]["state"], dtype=np.uint64)
        replay = np.random.SFC64()
        replay.state = self._block_state
        np.random.Generator(replay).random(self._index)
        return np.array(replay.state["state"]["state"], dtype=np.uint64)

    def resume(self, state: np.ndarray) -> None:
        """Go on from the SFC64 ``state`` the engine left (drops the unread block)."""
        bit_generator = self.generator.bit_generator
        if not isinstance(bit_generator, np.random.SFC64):
            raise ValueError("only an SFC64 stream can be resumed from the batch engine")
        full: Any = dict(bit_generator.state)
        full["state"] = {"state": np.asarray(state, dtype=np.uint64).copy()}
        full["has_uint32"], full["uinteger"] = 0, 0
        bit_generator.state = full
        self._buffer = []
        self._index = 0
        self._block_state = None
