"""The settings an algorithm may take beyond every agent's own (alpha, gamma, exploration,
schedule ...): each declared once, with its range and default, here; an algorithm's entry
(:mod:`agents.algorithms`) names the ones it takes, and everything that reads or shows a
setting (the factory, the command line, scenario files, the settings form, the engine)
takes them from here.

A setting the engine reads inside a step that has no primitive of its own is read with
``steps.setting(ctx, INDEX)``; its index is its place in :data:`ENGINE_ORDER`.
"""

from __future__ import annotations

from dataclasses import dataclass


@dataclass(frozen=True)
class Param:
    """One algorithm setting: how it is written, read and checked."""

    key: str
    """its name on the command line and in files (``planning-steps``)"""
    field: str
    """its name in Python (``planning_steps``; the agents' keyword)"""
    kind: str
    """int, real or choice"""
    default: object
    help: str
    low: float | None = None
    high: float | None = None
    low_open: bool = False
    choices: tuple[str, ...] = ()


PARAMS: dict[str, Param] = {p.key: p for p in (
    Param("n", "n", "int", 3, "n for the n-step methods, at most 100,000", 1, 100_000),
    Param("planning-steps", "planning_steps", "int", 5,
          "Dyna's planning updates per real step (prioritized sweeping's budget: at least 1), "
          "at most 10,000", 0, 10_000),
    Param("theta", "theta", "real", 1e-4,
          "prioritized sweeping queues a pair whose |delta| is above theta, >= 0", 0.0, 1e6),
    Param("lambda", "lam", "real", 0.9, "the traces' decay lambda in [0, 1] (0: one-step)",
          0.0, 1.0),
    Param("trace", "trace", "choice", "replacing",
          "SARSA(lambda), Q(lambda): set the pair's trace to 1, or add 1 to it",
          choices=("replacing", "accumulating")),
    Param("kappa", "kappa", "real", 1e-3,
          "Dyna-Q+'s bonus weight: kappa sqrt(tau) on a recalled reward, >= 0", 0.0, 1e6),
    Param("sigma", "sigma", "real", 0.5,
          "Q(sigma): how much each step samples (1: n-step SARSA) rather than expects "
          "(0: tree backup), in [0, 1]", 0.0, 1.0),
)}

#: the real settings a step reads with steps.setting(ctx, INDEX), in index order
ENGINE_ORDER: tuple[str, ...] = ("sigma",)
SIGMA = ENGINE_ORDER.index("sigma")
