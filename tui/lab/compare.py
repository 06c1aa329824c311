"""A learner's update against ours on the same transition: what ``check`` and the app's
"differs at step N" both ask (no import of the learner's module: ``learner`` and ``check``
both import this)."""

from __future__ import annotations

from typing import Any

import numpy as np

#: the default tolerance: the same sums in another order may differ in their last bits
ROUNDING = 1e-12


def sync(ref: Any, learner: Any, double: bool) -> None:
    """The reference's tables set to the learner's (they start equal; after an update that
    agrees, the reference takes the learner's result)."""
    if double:
        ref.Q1[...] = learner.agent.Q1
        ref.Q2[...] = learner.agent.Q2
    else:
        ref.Q[...] = learner.agent.Q


def double_q_matches(ref: Any, learner: Any, before: dict[str, np.ndarray], s: int, a: int,
                     r: float, s2: int, term: bool, atol: float) -> bool:
    """Whether the learner's tables are Double Q's update of one of its tables."""
    return double_q_miss(ref, learner, before, s, a, r, s2, term, atol) is None


def double_q_miss(ref: Any, learner: Any, before: dict[str, np.ndarray], s: int, a: int,
              r: float, s2: int, term: bool, atol: float) -> Any:
    """None if the learner's tables are Double Q's update of one of its two tables (on any
    action tied for the max), else what to report."""
    from agents.rules import td_target, td_update

    theirs = {name: np.asarray(t, dtype=float) for name, t in learner.tables().items()}
    gamma, alpha = float(ref.gamma), float(ref.alpha)
    candidates = []
    for upd, other in (("Q1", "Q2"), ("Q2", "Q1")):
        old = float(before[upd][s, a])
        choices: list[tuple[int | None, float]]
        if term:
            choices = [(None, td_update(old, td_target(r, 0.0, 0.0), alpha))]
        else:
            row = before[upd][s2]
            tied = np.flatnonzero(row == row.max())
            choices = [(int(b), td_update(old, td_target(r, gamma, float(before[other][s2, b])),
                                          alpha)) for b in tied]
        for b, value in choices:
            expect = {upd: before[upd].copy(), other: before[other]}
            expect[upd][s, a] = value
            if all(np.abs(theirs[k] - expect[k]).max() <= atol for k in ("Q1", "Q2")):
                return None
            candidates.append((upd, other, b, old, value))
    changed = [k for k in ("Q1", "Q2") if (np.abs(theirs[k] - before[k]) > atol).any()]
    table = changed[0] if changed else "Q1"
    off = np.argwhere(np.abs(theirs[table] - before[table]) > atol)
    x, y = (int(v) for v in off[0]) if off.size else (s, a)
    upd, other, b, old, value = next((c for c in candidates if c[0] == table), candidates[0])
    lines = [f"{c[0]}(s,a) ← {c[3]:.6g} + {alpha:g} × ({r:g}"
             + ("" if term else f" + {gamma:g} × {c[1]}(s',{c[2]}) = "
                f"{float(before[c[1]][s2, c[2]]):.6g}") + f" − {c[3]:.6g}) = {c[4]:.6g}"
             + ("  (terminal: no bootstrap)" if term else
                "  (the other table values argmax of the one updated)")
             for c in candidates if c[0] == table][:2]
    ours = value if (x, y) == (s, a) else float(before[table][x, y])
    return table, (x, y), float(before[table][x, y]), ours, float(theirs[table][x, y]), lines


