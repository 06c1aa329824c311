"""Every algorithm, once: one entry each, from which everything that names an algorithm is
derived: the factory (:func:`agents.make_agent`), the engine's kernels (each distinct step
one loop, :func:`engine_code`), the settings each takes (the command line, scenario files,
the settings form, their checks), the labels, ``check`` and ``new-agent``, the help.

Adding an algorithm is its step in :mod:`agents.steps` (and a setting of its own, if it
takes one, in :mod:`agents.params`) plus its entry here. An entry names its reference
agent's class, or the class it is made from (:func:`_agent`: the class that keeps what
its step needs, with the step as its rule).
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass
from typing import Any

from agents import steps
from agents.base import TDAgent
from agents.double_q import DoubleQLearningAgent
from agents.dyna import DynaQAgent, DynaQPlusAgent, PrioritizedSweepingAgent
from agents.expected_sarsa import ExpectedSARSAAgent
from agents.nstep_sarsa import NStepSARSAAgent
from agents.params import PARAMS
from agents.qlearning import QLearningAgent
from agents.sarsa import SARSAAgent
from agents.traces import QLambdaAgent, SarsaLambdaAgent, TrueOnlineSarsaAgent


@dataclass(frozen=True)
class Algorithm:
    """One algorithm: its name, its agent (whose ``rule`` is its step), what it takes."""

    name: str
    """what ``--agent`` and files call it (``n-step-sarsa``)"""
    agent: type[TDAgent]
    summary: str
    """what it is, in a line: the help and the docs say it"""
    book: str = ""
    """where Sutton & Barto give it (``7.2``)"""
    aliases: tuple[str, ...] = ()
    params: tuple[str, ...] = ()
    """the settings of :mod:`agents.params` it takes"""
    label_format: str = ""
    """its label from its settings (``{n}-step SARSA``); "" is the agent's label"""
    form: str = "q"
    """the chapter's ``update()`` a learner's class of it has: "q" (state, action, reward,
    next_state, done) or "sarsa" (..., next_action, done)"""
    fixed_alpha: bool = False
    """its step moves many pairs at once: alpha is a number, never 'adaptive'"""
    least_planning: int = 0
    """the fewest planning steps it takes (prioritized sweeping: 1)"""
    # what the engine keeps for it, beside Q
    double: bool = False
    model: bool = False
    traces: bool = False
    queue: bool = False
    pending: bool = False
    """it keeps the last n steps (the n-step methods)"""

    @property
    def label(self) -> str:
        return self.agent.label

    @property
    def step(self) -> Any:
        return self.agent.rule

    def takes(self, key: str) -> bool:
        return key in self.params

    def describe(self, values: Mapping[str, Any]) -> str:
        """Its label with the settings that name it: "3-step SARSA", "Dyna-Q (5 planning)"
        (``values`` by Python name)."""
        if not self.label_format:
            return self.label
        known = {PARAMS[k].field: values.get(PARAMS[k].field, PARAMS[k].default)
                 for k in self.params}
        return self.label_format.format(**known)


def _agent(base: type[TDAgent], name: str, label: str, step: Any,
           params: tuple[str, ...]) -> type[TDAgent]:
    """The reference agent of an algorithm that needs no class of its own: ``base`` (which
    keeps what the step needs: Q, the last n steps ...) with the step as its rule."""
    return type(f"{label.replace(' ', '').replace('-', '').replace('(', '').replace(')', '')}Agent",
                (base,), {"name": name, "label": label, "rule": staticmethod(step),
                          "own_params": params, "__module__": __name__,
                          "__doc__": f"{label}: {base.__name__} with its own step."})


TreeBackupAgent = _agent(NStepSARSAAgent, "tree-backup", "n-step tree backup",
                         steps.tree_backup, ("n",))
QSigmaAgent = _agent(NStepSARSAAgent, "q-sigma", "Q(σ)", steps.q_sigma, ("n", "sigma"))

ALGORITHMS: tuple[Algorithm, ...] = (
    Algorithm("q-learning", QLearningAgent, "off-policy TD control: the target bootstraps "
              "on the best next action", "6.5", ("q", "qlearning")),
    Algorithm("sarsa", SARSAAgent, "on-policy TD control: the target bootstraps on the "
              "action taken next", "6.4", form="sarsa"),
    Algorithm("expected-sarsa", ExpectedSARSAAgent, "the next value as its expectation under "
              "the behaviour policy", "6.6", ("expected", "expectedsarsa")),
    Algorithm("double-q", DoubleQLearningAgent, "two tables, each valuing the other's greedy "
              "choice: no maximization bias", "6.7", ("double", "doubleq", "double-q-learning"),
              double=True),
    Algorithm("n-step-sarsa", NStepSARSAAgent, "n rewards, then Q(S_n, A_n)", "7.2",
              ("nstep", "n-step", "nstep-sarsa"), ("n",), "{n}-step SARSA", form="sarsa",
              pending=True),
    Algorithm("dyna-q", DynaQAgent, "Q-learning plus planning updates from a learned model",
              "8.2", ("dyna", "dynaq"), ("planning-steps",), "Dyna-Q ({planning_steps} planning)",
              model=True),
    Algorithm("dyna-q-plus", DynaQPlusAgent, "Dyna-Q with a bonus for pairs not tried for "
              "long", "8.3", ("dyna-q+", "dynaq+", "dynaqplus"), ("planning-steps", "kappa"),
              "Dyna-Q+ ({planning_steps} planning)", model=True),
    Algorithm("prioritized-sweeping", PrioritizedSweepingAgent, "planning updates where values "
              "would change most, predecessors first", "8.4",
              ("prioritized", "sweeping", "prioritised-sweeping", "ps"),
              ("planning-steps", "theta"), "prioritized sweeping ({planning_steps} planning)",
              least_planning=1, model=True, queue=True),
    Algorithm("sarsa-lambda", SarsaLambdaAgent, "SARSA with eligibility traces", "12.7",
              ("sarsa(lambda)", "sarsalambda"), ("lambda", "trace"),
              "SARSA(λ {lam:g}, {trace})", form="sarsa", fixed_alpha=True, traces=True),
    Algorithm("q-lambda", QLambdaAgent, "Watkins's Q(λ): traces cut after a non-greedy "
              "action", "12.10", ("qlambda", "q(lambda)", "watkins"), ("lambda", "trace"),
              "Q(λ {lam:g}, {trace})", form="sarsa", fixed_alpha=True, traces=True),
    Algorithm("true-online-sarsa", TrueOnlineSarsaAgent, "true online SARSA(λ): dutch traces",
              "12.8", ("true-online", "trueonlinesarsa"), ("lambda",),
              "true online SARSA(λ {lam:g})", form="sarsa", fixed_alpha=True, traces=True),
    Algorithm("tree-backup", TreeBackupAgent, "off-policy n-step control without importance "
              "sampling: each step's target weighs the actions not taken by the greedy "
              "policy", "7.5", ("treebackup", "n-step-tree-backup", "tb"), ("n",),
              "{n}-step tree backup", pending=True),
    Algorithm("q-sigma", QSigmaAgent, "n-step Q(σ): each step samples (σ 1, SARSA) or expects "
              "(σ 0, tree backup) its action's value, or mixes the two", "7.6",
              ("qsigma", "q(sigma)", "n-step-q-sigma"), ("n", "sigma"),
              "{n}-step Q(σ {sigma:g})", form="sarsa", pending=True),
)

BY_NAME: dict[str, Algorithm] = {a.name: a for a in ALGORITHMS}
BY_AGENT: dict[type, Algorithm] = {a.agent: a for a in ALGORITHMS}
#: each distinct step, in the order of the table: an engine kernel each (Dyna-Q and Dyna-Q+
#: share theirs)
ENGINE_STEPS: tuple[Any, ...] = tuple(dict.fromkeys(a.step for a in ALGORITHMS))


def engine_code(algorithm: Algorithm) -> int:
    """The number of the algorithm's kernel (its step's place in :data:`ENGINE_STEPS`)."""
    return ENGINE_STEPS.index(algorithm.step)


def of_code(code: int) -> Algorithm:
    """The first algorithm whose kernel is ``code``."""
    step = ENGINE_STEPS[code]
    return next(a for a in ALGORITHMS if a.step is step)


def resolve(name: str) -> Algorithm:
    """The algorithm ``name`` means (case, ``_`` and an alias ignored); ValueError naming
    the valid ones."""
    key = name.strip().lower().replace("_", "-")
    for algorithm in ALGORITHMS:
        words = {algorithm.name, algorithm.name.replace("-", ""), *algorithm.aliases}
        if key in words or key.replace("-", "") in words:
            return algorithm
    raise ValueError(f"unknown agent {name!r}; valid: {', '.join(BY_NAME)}")


def taking(key: str) -> list[Algorithm]:
    """The algorithms that take setting ``key``."""
    return [a for a in ALGORITHMS if key in a.params]
