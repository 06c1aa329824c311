"""``make_agent``: every algorithm by name, with validated parameters."""

from __future__ import annotations

from typing import Any

from agents.base import TDAgent
from agents.double_q import DoubleQLearningAgent
from agents.dyna import DynaQAgent, DynaQPlusAgent, PrioritizedSweepingAgent
from agents.expected_sarsa import ExpectedSARSAAgent
from agents.exploration import ExplorationStrategy, make_exploration
from agents.nstep_sarsa import NStepSARSAAgent
from agents.qlearning import QLearningAgent
from agents.sarsa import SARSAAgent
from agents.traces import QLambdaAgent, SarsaLambdaAgent, TrueOnlineSarsaAgent

AGENTS: dict[str, type[TDAgent]] = {
    cls.name: cls
    for cls in (QLearningAgent, SARSAAgent, ExpectedSARSAAgent, DoubleQLearningAgent, NStepSARSAAgent,
                DynaQAgent, DynaQPlusAgent, PrioritizedSweepingAgent, SarsaLambdaAgent, QLambdaAgent,
                TrueOnlineSarsaAgent)
}

_ALIASES = {
    "q": "q-learning", "qlearning": "q-learning", "sarsa": "sarsa",
    "expected": "expected-sarsa", "expectedsarsa": "expected-sarsa",
    "double": "double-q", "doubleq": "double-q", "double-q-learning": "double-q",
    "nstep": "n-step-sarsa", "n-step": "n-step-sarsa", "nstep-sarsa": "n-step-sarsa",
    "dyna": "dyna-q", "dynaq": "dyna-q", "dyna-q+": "dyna-q-plus", "dynaq+": "dyna-q-plus",
    "dynaqplus": "dyna-q-plus", "sarsa(lambda)": "sarsa-lambda", "sarsalambda": "sarsa-lambda",
    "qlambda": "q-lambda", "q(lambda)": "q-lambda", "watkins": "q-lambda",
    "true-online": "true-online-sarsa", "trueonlinesarsa": "true-online-sarsa",
    "prioritized": "prioritized-sweeping", "sweeping": "prioritized-sweeping",
    "prioritised-sweeping": "prioritized-sweeping", "ps": "prioritized-sweeping",
}


def agent_names() -> list[str]:
    """The names :func:`make_agent` accepts."""
    return list(AGENTS)


def resolve_agent_name(name: str) -> str:
    """The canonical name for ``name`` (case and ``_`` ignored), or ValueError."""
    key = name.strip().lower().replace("_", "-")
    key = _ALIASES.get(key, _ALIASES.get(key.replace("-", ""), key))
    if key not in AGENTS:
        raise ValueError(f"unknown agent {name!r}; valid: {', '.join(AGENTS)}")
    return key


def make_agent(name: str, n_states: int, n_actions: int, **params: Any) -> TDAgent:
    """Build an agent by name.

    ``params`` are the agent's own (alpha, gamma, epsilon, epsilon_decay, epsilon_min,
    schedule, init_value, seed; n for n-step SARSA; planning_steps for Dyna-Q and Dyna-Q+,
    kappa for Dyna-Q+; theta for prioritized sweeping) plus ``exploration`` as a strategy
    object or a name (``epsilon``, ``boltzmann``, ``ucb``) with ``temperature`` / ``c``.
    """
    cls = AGENTS[resolve_agent_name(name)]
    exploration = params.pop("exploration", None)
    temperature = params.pop("temperature", 1.0)
    c = params.pop("c", 2.0)
    if isinstance(exploration, str):
        exploration = make_exploration(
            exploration, epsilon=params.get("epsilon", 0.1), temperature=temperature, c=c
        )
    if exploration is not None and not isinstance(exploration, ExplorationStrategy):
        raise ValueError(f"exploration must be a strategy or a name, got {exploration!r}")
    n = params.pop("n", None)
    if cls is NStepSARSAAgent:
        params["n"] = 3 if n is None else n
    planning_steps, kappa = params.pop("planning_steps", None), params.pop("kappa", None)
    theta = params.pop("theta", None)
    if issubclass(cls, DynaQAgent):
        if planning_steps is not None:
            params["planning_steps"] = planning_steps
        if kappa is not None and cls is DynaQPlusAgent:
            params["kappa"] = kappa
        if theta is not None and cls is PrioritizedSweepingAgent:
            params["theta"] = theta
    lam, trace = params.pop("lam", None), params.pop("trace", None)
    if issubclass(cls, SarsaLambdaAgent):
        if lam is not None:
            params["lam"] = lam
        if trace is not None and cls is not TrueOnlineSarsaAgent:
            params["trace"] = trace
    try:
        return cls(n_states, n_actions, exploration=exploration, **params)
    except TypeError as exc:
        raise ValueError(f"bad parameter for {cls.name}: {exc}") from None
