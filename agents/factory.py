"""``make_agent``: every algorithm by name, with validated parameters (the names, aliases
and the settings each takes are its entry's: :mod:`agents.algorithms`)."""

from __future__ import annotations

from typing import Any

from agents.algorithms import ALGORITHMS, Algorithm, resolve
from agents.base import TDAgent
from agents.exploration import ExplorationStrategy, make_exploration
from agents.params import PARAMS

AGENTS: dict[str, type[TDAgent]] = {a.name: a.agent for a in ALGORITHMS}


def agent_names() -> list[str]:
    """The names :func:`make_agent` accepts."""
    return list(AGENTS)


def resolve_agent_name(name: str) -> str:
    """The canonical name for ``name`` (case, ``_`` and aliases ignored), or ValueError."""
    return resolve(name).name


def make_agent(name: str | Algorithm, n_states: int, n_actions: int, **params: Any) -> TDAgent:
    """Build an agent by name.

    ``params`` are the agent's own (alpha, gamma, epsilon, epsilon_decay, epsilon_min,
    schedule, init_value, seed) plus ``exploration`` as a strategy object or a name
    (``epsilon``, ``boltzmann``, ``ucb``) with ``temperature`` / ``c``, plus the settings
    of :mod:`agents.params` the algorithm takes (n, planning_steps, kappa, theta, lam,
    trace, sigma, by their Python names); the others are ignored.
    """
    algorithm = name if isinstance(name, Algorithm) else resolve(name)
    exploration = params.pop("exploration", None)
    temperature = params.pop("temperature", 1.0)
    c = params.pop("c", 2.0)
    if isinstance(exploration, str):
        exploration = make_exploration(
            exploration, epsilon=params.get("epsilon", 0.1), temperature=temperature, c=c
        )
    if exploration is not None and not isinstance(exploration, ExplorationStrategy):
        raise ValueError(f"exploration must be a strategy or a name, got {exploration!r}")
    own = {PARAMS[key].field for key in algorithm.params}
    for p in PARAMS.values():  # (a setting of another algorithm's is left out)
        value = params.pop(p.field, None)
        if p.field in own and value is not None:
            params[p.field] = value
    try:
        return algorithm.agent(n_states, n_actions, exploration=exploration, **params)
    except TypeError as exc:
        raise ValueError(f"bad parameter for {algorithm.name}: {exc}") from None
