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
from dataclasses import dataclass, replace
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

#: the two forms of a learner's ``update()``: without the action taken next (Q-learning's)
#: and with it (SARSA's)
PLAIN = "plain"
NEXT_ACTION = "next-action"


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
    form: str = "plain"
    """the chapter's ``update()`` a learner's class of it has: :data:`PLAIN` (state,
    action, reward, next_state, done) or :data:`NEXT_ACTION` (..., next_action, done)"""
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
    teach: str = ""
    """its update in words, for a learner writing it (``new-agent``'s docstring of
    ``update``): what to compute, in the order the lab's step computes it"""
    opens: bool = False
    """one of the agents the lab opens with when none is named"""

    @property
    def label(self) -> str:
        return self.agent.label

    @property
    def step(self) -> Any:
        return self.agent.rule

    @property
    def builtin(self) -> bool:
        """One of the table's (not a learner's own step, :func:`learner_step`)."""
        return self.name in BY_NAME and BY_NAME[self.name] is self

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
              "on the best next action", "6.5", ("q", "qlearning"),
              teach=("Q(s,a) <- Q(s,a) + alpha [r + gamma max_a' Q(s',a') - Q(s,a)];\n"
                     'no bootstrap when done (the episode terminated).'), opens=True),
    Algorithm("sarsa", SARSAAgent, "on-policy TD control: the target bootstraps on the "
              "action taken next", "6.4", form=NEXT_ACTION,
              teach=("Q(s,a) <- Q(s,a) + alpha [r + gamma Q(s',a') - Q(s,a)];\n"
                     'next_action is None and there is no bootstrap when done.'), opens=True),
    Algorithm("expected-sarsa", ExpectedSARSAAgent, "the next value as its expectation under "
              "the behaviour policy", "6.6", ("expected", "expectedsarsa"),
              teach=("Q(s,a) <- Q(s,a) + alpha [r + gamma sum_a' pi(a'|s') Q(s',a') - Q(s,a)],\n"
                     'pi epsilon-greedy (every action epsilon / n_actions, the greedy\n'
                     'ones sharing 1 - epsilon); no bootstrap when done.')),
    Algorithm("double-q", DoubleQLearningAgent, "two tables, each valuing the other's greedy "
              "choice: no maximization bias", "6.7", ("double", "doubleq", "double-q-learning"),
              double=True,
              teach=('With probability 1/2 update Q1:\n'
                     "Q1(s,a) <- Q1(s,a) + alpha [r + gamma Q2(s', argmax_a Q1(s',a)) - Q1(s,a)],\n"
                     'otherwise Q2 the same way with the tables swapped; no bootstrap when\n'
                     'done. (select_action acts on Q1 + Q2.)')),
    Algorithm("n-step-sarsa", NStepSARSAAgent, "n rewards, then Q(S_n, A_n)", "7.2",
              ("nstep", "n-step", "nstep-sarsa"), ("n",), "{n}-step SARSA", form=NEXT_ACTION,
              pending=True,
              teach=('Called after every step. Keep the last n (state, action, reward);\n'
                     'once n are pending update the oldest towards\n'
                     'G = r_1 + gamma r_2 + ... + gamma^(n-1) r_n\n'
                     '    + gamma^n Q(next_state, next_action);\n'
                     'when done, update every pending one with the rewards it has (no\n'
                     'bootstrap) and start the next episode with none pending.')),
    Algorithm("dyna-q", DynaQAgent, "Q-learning plus planning updates from a learned model",
              "8.2", ("dyna", "dynaq"), ("planning-steps",), "Dyna-Q ({planning_steps} planning)",
              model=True,
              teach=("Q-learning's update on the real transition; then, if planning_steps\n"
                     '> 0, the model learns it (model[(s,a)] = (reward, next_state, done),\n'
                     'the latest outcome; a pair new to the model is appended to\n'
                     'self.pairs, the list planning draws from) and planning_steps times:\n'
                     '    k = self.pick(len(self.pairs))   # the lab hands you pick(n),\n'
                     '    s_, a_ = self.pairs[k]           # a uniform index in [0, n)\n'
                     '    r_, s2_, done_ = model[(s_, a_)]\n'
                     '    Q(s_,a_) <- Q(s_,a_) + alpha [r_ + gamma max Q(s2_,.) - Q(s_,a_)]\n'
                     '(no bootstrap where done_).')),
    Algorithm("dyna-q-plus", DynaQPlusAgent, "Dyna-Q with a bonus for pairs not tried for "
              "long", "8.3", ("dyna-q+", "dynaq+", "dynaqplus"), ("planning-steps", "kappa"),
              "Dyna-Q+ ({planning_steps} planning)", model=True,
              teach=('Dyna-Q (see new-agent dyna-q) with two changes. Count real steps\n'
                     '(self.steps += 1 as the model learns each one) and note\n'
                     'tried[(s,a)] = self.steps. When the model first meets a state, every\n'
                     'action of it joins self.pairs (in action order) as a stay in that state\n'
                     "with reward 0 and tried 0, before the real pair's outcome is written.\n"
                     'A planning update adds kappa sqrt(self.steps - tried[(s_,a_)]) to the\n'
                     'recalled reward.')),
    Algorithm("prioritized-sweeping", PrioritizedSweepingAgent, "planning updates where values "
              "would change most, predecessors first", "8.4",
              ("prioritized", "sweeping", "prioritised-sweeping", "ps"),
              ("planning-steps", "theta"), "prioritized sweeping ({planning_steps} planning)",
              least_planning=1, model=True, queue=True,
              teach=('The model learns the real transition (no update of Q yet); its pair\n'
                     "is queued at P = |r + gamma max Q(s',.) - Q(s,a)| (0 where done) if P > theta.\n"
                     'self.queue is an n_states x n_actions array of priorities (0: not\n'
                     'queued; a pair queued again keeps the larger). Then up to\n'
                     'planning_steps times: take the pair of the highest priority (the first\n'
                     'in state, then action order among equals) off the queue (set it to 0),\n'
                     'update it from the model as Q-learning does, and for every pair (x,b),\n'
                     'in state then action order, that the model says leads to its state,\n'
                     'queue it at |r_xb + gamma max Q(state,.) - Q(x,b)| if above theta.')),
    Algorithm("sarsa-lambda", SarsaLambdaAgent, "SARSA with eligibility traces", "12.7",
              ("sarsa(lambda)", "sarsalambda"), ("lambda", "trace"),
              "SARSA(λ {lam:g}, {trace})", form=NEXT_ACTION, fixed_alpha=True, traces=True,
              teach=("delta = r + gamma Q(s',a') - Q(s,a) (r - Q(s,a) when done);\n"
                     'E(s,a) <- 1 (replacing traces) or E(s,a) + 1 (accumulating);\n'
                     'every pair: Q <- Q + alpha delta E; then E <- gamma lambda E, or\n'
                     "E <- 0 when done. self.E is compared with the lab's after every step.")),
    Algorithm("q-lambda", QLambdaAgent, "Watkins's Q(λ): traces cut after a non-greedy "
              "action", "12.10", ("qlambda", "q(lambda)", "watkins"), ("lambda", "trace"),
              "Q(λ {lam:g}, {trace})", form=NEXT_ACTION, fixed_alpha=True, traces=True,
              teach=("Watkins's Q(lambda): delta = r + gamma max_b Q(s',b) - Q(s,a)\n"
                     '(r - Q(s,a) when done); E(s,a) <- 1 (replacing) or E(s,a) + 1;\n'
                     "every pair: Q <- Q + alpha delta E; then, if Q(s',a') ties the max\n"
                     "(a' greedy), E <- gamma lambda E, else E <- 0 (and E <- 0 when done).\n"
                     "self.E is compared with the lab's after every step.")),
    Algorithm("true-online-sarsa", TrueOnlineSarsaAgent, "true online SARSA(λ): dutch traces",
              "12.8", ("true-online", "trueonlinesarsa"), ("lambda",),
              "true online SARSA(λ {lam:g})", form=NEXT_ACTION, fixed_alpha=True, traces=True,
              teach=('True online SARSA(lambda), tabular (S&B 12.8): q = Q(s,a),\n'
                     "q' = Q(s',a') (0 when done), delta = r + gamma q' - q;\n"
                     'e0 = E(s,a); E <- gamma lambda E; E(s,a) += 1 - alpha gamma lambda e0;\n'
                     'every pair: Q <- Q + alpha (delta + q - q_old) E;\n'
                     "Q(s,a) <- Q(s,a) - alpha (q - q_old); q_old <- q'.\n"
                     'When done: E <- 0, q_old <- 0. (self.q_old starts at 0.)')),
    Algorithm("tree-backup", TreeBackupAgent, "off-policy n-step control without importance "
              "sampling: each step's target weighs the actions not taken by the greedy "
              "policy", "7.5", ("treebackup", "n-step-tree-backup", "tb"), ("n",),
              "{n}-step tree backup", pending=True,
              teach=('n-step tree backup (S&B 7.5): keep the last n (state, action, reward);\n'
                     'once n are pending update the oldest towards its return, built from\n'
                     'the newest step back: G = r_n + gamma max Q(next_state,.) (r_n when\n'
                     'done); then for each earlier pending step k (state s_k, its action a_k,\n'
                     'the reward r before it): G <- r + gamma [sum_{b != a_k} pi(b|s_k)\n'
                     'Q(s_k,b) + pi(a_k|s_k) G], pi greedy in Q (tied best actions share\n'
                     'it). Q(s,a) <- Q(s,a) + alpha [G - Q(s,a)]. When done, every pending one.')),
    Algorithm("q-sigma", QSigmaAgent, "n-step Q(σ): each step samples (σ 1, SARSA) or expects "
              "(σ 0, tree backup) its action's value, or mixes the two", "7.6",
              ("qsigma", "q(sigma)", "n-step-q-sigma"), ("n", "sigma"),
              "{n}-step Q(σ {sigma:g})", form=NEXT_ACTION, pending=True,
              teach=('n-step Q(sigma) (S&B 7.6), the target policy the epsilon-greedy one:\n'
                     'keep the last n (state, action, reward); once n are pending update\n'
                     'the oldest towards G, built from the back: G = Q(next_state,\n'
                     'next_action) (or, when done, G = r_n and start one step earlier); then\n'
                     'for each step (s_k, a_k) after the oldest, r the reward before it:\n'
                     'G <- r + gamma [(sigma + (1 - sigma) pi(a_k|s_k)) (G - Q(s_k,a_k))\n'
                     '        + sum_b pi(b|s_k) Q(s_k,b)].\n'
                     'Q(s,a) <- Q(s,a) + alpha [G - Q(s,a)]. When done, every pending one.')),
)

BY_NAME: dict[str, Algorithm] = {a.name: a for a in ALGORITHMS}
BY_AGENT: dict[type, Algorithm] = {a.agent: a for a in ALGORITHMS}
#: each distinct step, in the order of the table: an engine kernel each (Dyna-Q and Dyna-Q+
#: share theirs)
ENGINE_STEPS: tuple[Any, ...] = tuple(dict.fromkeys(a.step for a in ALGORITHMS))


#: learners' own steps (``--agent step:PATH``), each run as the algorithm it is based on
#: runs (its tables, model, settings), with its own step; their kernels follow the table's
LEARNER_STEPS: list[Algorithm] = []


def learner_step(function: Any, based_on: Algorithm, label: str) -> Algorithm:
    """The entry of a learner's step ``function``: ``based_on``'s, its agent running
    ``function`` as its rule (and the engine compiling it as a kernel of its own). The
    same function twice is the same entry."""
    for entry in LEARNER_STEPS:
        if entry.step is function:
            return entry
    agent = _agent(based_on.agent, based_on.name, label, function, based_on.params)
    entry = replace(based_on, agent=agent, summary=f"{label}: a learner's step, run as "
                    f"{based_on.name} runs", aliases=(), label_format="")
    LEARNER_STEPS.append(entry)
    BY_AGENT[agent] = entry
    return entry


def engine_code(algorithm: Algorithm) -> int:
    """The number of the algorithm's kernel (its step's place in :data:`ENGINE_STEPS`; a
    learner's step's after them)."""
    if algorithm.step in ENGINE_STEPS:
        return ENGINE_STEPS.index(algorithm.step)
    return len(ENGINE_STEPS) + LEARNER_STEPS.index(algorithm)


def of_code(code: int) -> Algorithm:
    """The first algorithm whose kernel is ``code``."""
    if code >= len(ENGINE_STEPS):
        return LEARNER_STEPS[code - len(ENGINE_STEPS)]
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
