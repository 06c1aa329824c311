"""Drawing one outcome of a transition, the one way every world here does it: one uniform
number u from the env's generator (none when there is one outcome), and the first outcome
whose cumulative probability exceeds u, as gymnasium's toy_text ``categorical_sample``
does (and the engine's ``agents.rules.sample_index``, on its own stream, to the bit)."""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any


def sample_outcome(outcomes: Sequence[tuple[float, Any, Any, Any]], rng: Any) -> int:
    """The index of the outcome drawn from ``outcomes`` ((probability, ...) each, as a
    toy_text ``P[s][a]`` holds them) with the generator ``rng``."""
    if len(outcomes) == 1:
        return 0
    u = rng.random()
    acc = 0.0
    for i, outcome in enumerate(outcomes):
        acc += outcome[0]
        if u < acc:
            return i
    return len(outcomes) - 1
