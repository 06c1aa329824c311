"""``tabrl-tui check``: a learner's agent class against ours, step by step.

The checker owns every random choice. One stream of episodes is driven by the reference
agent's behaviour policy; after each transition the reference makes its update (its own
step) and the learner's ``update`` is handed the same transition (SARSA style: the same
next action); both tables start from the same random values (not zeros: an update that
bootstraps where an episode ended then shows), and are compared after every update, and the first difference
is reported with the transition, the value before, both results and the reference's update
written out with its numbers. Where the learner's result agrees the reference takes it
over (a result within ``atol`` does not drift apart over later steps).

Double Q-learning flips a coin for the table it updates, and the learner flips its own:
the learner's update is accepted when it is the update of either table (bootstrapping on
any action tied for the max), and the reference's tables follow it. The n-step methods'
pending updates come due at the same steps in both (n steps later, and all of them at the
end). Every algorithm of the table can be checked: a traces method's ``E`` is compared
after every step as its Q is; a planning method draws its planning pairs through
``self.pick(n)``, which the harness hands it, answering with the indices our agent drew
(so each planning update is the same one, and a model that lists its pairs in another
order, or a different number of them, shows); prioritized sweeping's ``queue`` (each
pair's priority) is compared after every step, so a pair queued, taken or left out of
order shows where it happens.

``select_action`` is checked apart: at a state whose values are known and distinct, and at
one with two tied best actions, many calls (``np.random`` seeded) against epsilon-greedy's
probabilities, within four standard errors. Ties broken toward the first action (the
chapter's ``np.argmax``) are a warning, a failure only when strict.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any

import numpy as np

from agents.algorithms import BY_NAME, NEXT_ACTION, PLAIN, Algorithm
from agents.params import PARAMS
from tui.lab.compare import ROUNDING, double_q_miss, sync
from tui.lab.learner import Learner, LearnerClass, LearnerError, seed_globals

#: the algorithms a learner's class is checked against: every one of the table
AGAINST = tuple(BY_NAME)
#: calls of select_action per state checked
POLICY_CALLS = 4000
#: an episode longer than this is cut (and the check goes on from a new episode)
EPISODE_CAP = 100_000

TIES_WARNING = (
    "select_action breaks ties toward the first action (np.argmax): while a state's values "
    "tie (at first, all zeros) it always exploits with the lowest action, and on FrozenLake, "
    "where nothing but the goal pays, whole runs can keep walking the same way and never get "
    "there; break ties at random, e.g. np.random.choice(np.flatnonzero(q == q.max()))")


@dataclass
class Difference:
    """The first update where the two tables part."""

    step: int
    episode: int
    t: int
    transition: str
    table: str
    pair: str
    before: float
    ours: float
    theirs: float
    ours_update: list[str]

    message: str = ""
    """what differs where it is not one value (a planning draw): said instead"""

    def lines(self) -> list[str]:
        if self.message:
            return [f"differs at step {self.step:,} (episode {self.episode + 1}, t {self.t}): "
                    f"{self.transition}", f"  {self.message}",
                    *(f"  ours: {line}" for line in self.ours_update)]
        out = [f"differs at step {self.step:,} (episode {self.episode + 1}, t {self.t}): "
               f"{self.transition}",
               f"  {self.table}{self.pair} before {self.before:.6g}: ours {self.ours:.6g}, "
               f"yours {self.theirs:.6g} (off by {self.theirs - self.ours:.3g})"]
        out += [f"  ours: {line}" for line in self.ours_update]
        return out

    def json(self) -> dict[str, Any]:
        return {"step": self.step, "episode": self.episode + 1, "t": self.t,
                "transition": self.transition, "table": self.table, "pair": self.pair,
                "before": self.before, "ours": self.ours, "yours": self.theirs,
                "our_update": self.ours_update, "message": self.message or None}


@dataclass
class PolicyState:
    state: str
    expected: list[float]
    observed: list[float]
    verdict: str
    """ok, ties-first (the chapter's argmax), or wrong"""


@dataclass
class Report:
    file: str
    against: str
    env: str
    steps: int
    """updates compared"""
    episodes: int = 0
    """episodes ended (by termination) within them"""
    difference: Difference | None = None
    policy: list[PolicyState] = field(default_factory=list)
    warnings: list[str] = field(default_factory=list)
    failures: list[str] = field(default_factory=list)

    @property
    def ok(self) -> bool:
        return self.difference is None and not self.failures


def check_file(target: str, against: str, env_name: str, options: dict[str, Any]) -> Report:
    """:func:`run_check` of the learner's file ``target`` (loaded here) on a fresh
    ``envs.make(env_name)``: what ``tabrl-tui check`` runs in a child process
    (tui.lab.sandbox), so that nothing the learner's code does reaches the harness."""
    import envs
    from tui.lab.learner import load

    return run_check(load(target), against, envs.make(env_name), env_name, **options)


def watched(entry: Algorithm) -> tuple[str, ...]:
    """The learner's arrays compared beside its Q: the traces ``E``, the queue."""
    return (("E",) if entry.traces else ()) + (("queue",) if entry.queue else ())


def run_check(loaded: LearnerClass, against: str, env: Any, env_name: str,
              steps: int = 2000, seed: int = 0, alpha: float = 0.5, gamma: float = 0.9,
              epsilon: float = 0.1, atol: float = ROUNDING, strict: bool = False,
              **own: Any) -> Report:
    """Check ``loaded`` against the algorithm ``against`` on ``env`` (made by the caller,
    as ``envs.make(env_name)``); ``own``: the algorithm's own settings by Python name (n,
    lam, planning_steps ...; the others' defaults otherwise). LearnerError where the
    learner's code cannot be used (an exception in it, a bad answer, a bad table)."""
    import agents
    import envs

    entry = BY_NAME[against]
    base = env.unwrapped  # (no time limit: an episode ends where the world ends it)
    n_states, n_actions = int(env.observation_space.n), int(env.action_space.n)
    layout = envs.layout(env)
    mine = {PARAMS[k].field: own.get(PARAMS[k].field, PARAMS[k].default) for k in entry.params}
    settings = {"alpha": alpha, "gamma": gamma, "epsilon": epsilon, "epsilon_decay": 1.0,
                "epsilon_min": min(0.01, epsilon), **mine}
    report = Report(loaded.where, against, env_name, 0)
    if loaded.style != entry.form:
        want = "(state, action, reward, next_state, next_action, done)" \
            if entry.form == NEXT_ACTION else "(state, action, reward, next_state, done)"
        raise LearnerError(f"{loaded.where}: {against}'s update takes {want}; this class's "
                           f"takes the other form")
    seeds = np.random.SeedSequence(seed).spawn(3)
    seed_globals([seed, 1])
    learner = Learner(loaded, n_states, n_actions, settings)
    ref = agents.make_agent(against, n_states, n_actions, alpha=alpha, gamma=gamma,
                            epsilon=epsilon, seed=seeds[0], **mine)
    if entry.double and not learner.double:
        raise LearnerError(f"{loaded.where}: Double Q keeps two tables: self.Q1 and self.Q2")
    extras = watched(entry)
    learner.check_tables("after __init__", extras)
    # both start from the same values, not zeros: a terminal state's values then count, so
    # an update that bootstraps where the episode ended shows
    start = np.random.default_rng(seeds[2]).uniform(-1.0, 0.0, (2, n_states, n_actions))
    for i, table in enumerate(learner.tables().values()):
        table[...] = start[i]
    sync(ref, learner, entry.double)
    report.steps, report.difference, report.episodes = _updates(
        ref, learner, entry, base, layout, steps, seeds[1], atol)
    report.policy = _policy(learner, n_states, n_actions, epsilon, seeds[2], entry.double)
    for p in report.policy:
        if p.verdict == "ties-first":
            (report.failures if strict else report.warnings).append(
                TIES_WARNING if not strict else f"{p.state}: {TIES_WARNING}")
        elif p.verdict != "ok":
            report.failures.append(f"select_action at {p.state}: {p.verdict}")
    report.warnings = list(dict.fromkeys(report.warnings))
    return report


class Draws:
    """The planning pairs our agent drew in one step, handed to the learner's
    ``self.pick(n)`` in the same order: its index in the model's list of pairs."""

    def __init__(self) -> None:
        self.indices: list[int] = []
        self.known = 0
        """how many pairs our model lists"""
        self.problem = ""

    def give(self, ref: Any, updates: Any) -> None:
        order = np.asarray(ref.model_order).ravel()[:int(ref.model_regs[0])]
        place = {int(code): i for i, code in enumerate(order)}
        self.indices = [place[u.state * ref.n_actions + u.action] for u in updates
                        if u.kind == "planned"]
        self.known = len(order)
        self.problem = ""

    def __call__(self, n: Any) -> int:
        if self.problem:
            return 0
        if isinstance(n, bool) or not isinstance(n, (int, np.integer)) or int(n) != self.known:
            self.problem = (f"your model lists {n!r} pairs to draw from (pick({n!r})); ours lists "
                            f"{self.known} at this step")
            return 0
        if not self.indices:
            self.problem = "your update draws more planning pairs (pick) than ours made " \
                           "planning updates at this step"
            return 0
        return self.indices.pop(0)

    def after(self) -> str:
        """What went wrong with this step's draws ("" if nothing)."""
        if not self.problem and self.indices:
            self.problem = (f"your update drew fewer planning pairs (pick) than ours made "
                            f"planning updates ({len(self.indices)} left undrawn)")
        return self.problem


def _updates(ref: Any, learner: Learner, entry: Algorithm, env: Any, layout: Any, steps: int,
             seed: np.random.SeedSequence, atol: float) -> tuple[int, Difference | None, int]:

    double, extras = entry.double, watched(entry)
    draws = Draws() if entry.model and not entry.queue else None
    if draws is not None:
        learner.agent.pick = draws
    state, info = env.reset(seed=int(seed.generate_state(1)[0]))
    mask = info.get("action_mask") if isinstance(info, dict) else None
    action = ref.begin_episode(int(state), mask)
    episode = t = 0
    for k in range(1, steps + 1):
        s, a = int(state), int(action)
        before = {name: np.array(table, dtype=float) for name, table in
                  {**learner.tables(), **learner.extras(extras)}.items()}
        nxt, reward, term, _trunc, info = env.step(a)
        nxt, reward, term = int(nxt), float(reward), bool(term)
        cut = t + 1 >= EPISODE_CAP and not term
        mask = info.get("action_mask") if isinstance(info, dict) else None
        out = ref.step(reward, nxt, term, cut, mask)
        next_action = out.action
        if next_action is None and not term and out.updates:  # cut: the action bootstrapped on
            next_action = out.updates[-1].next_action
        if draws is not None:
            draws.give(ref, out.updates)
        learner.update(s, a, reward, nxt, None if term else next_action, term)
        learner.check_tables(f"after update at step {k:,}", extras)
        step = (s, a, reward, nxt, term, next_action)  # (worded only where the two part)
        if draws is not None and draws.after():
            transition, lines = _said(layout, learner, entry, out, step)
            return k - 1, Difference(k, episode, t, transition, "planning", "", 0.0, 0.0, 0.0,
                                     lines, message=draws.problem), episode
        if double:
            miss = double_q_miss(ref, learner, before, s, a, reward, nxt, term, atol)
            if miss is not None:
                table, pair, old, ours, theirs, qlines = miss
                transition, _ = _said(layout, learner, entry, out, step)
                return k - 1, Difference(k, episode, t, transition, table,
                                         _pair(layout, *pair), old, ours, theirs,
                                         qlines), episode
        else:
            # (its traces or queue first: where they part, Q parts with them, or later)
            compared = {name: (np.asarray(table, dtype=float), getattr(ref, name))
                        for name, table in learner.extras(extras).items()}
            compared["Q"] = (np.asarray(learner.agent.Q, dtype=float), ref.Q)
            for name, (theirs, ours) in compared.items():
                off = np.abs(theirs - ours) > atol
                if off.any():
                    x, y = (int(v) for v in np.argwhere(off)[0])
                    transition, lines = _said(layout, learner, entry, out, step)
                    return k - 1, Difference(k, episode, t, transition, name,
                                             _pair(layout, x, y), float(before[name][x, y]),
                                             float(ours[x, y]), float(theirs[x, y]),
                                             lines), episode
        sync(ref, learner, double)
        for name, table in learner.extras(extras).items():  # (within atol: theirs kept)
            getattr(ref, name)[...] = table
        t += 1
        if out.action is None:  # the episode is over
            learner.end_episode()
            if cut:  # (an episode the harness cut: its traces end with it, as ours do)
                for table in learner.extras(("E",) if entry.traces else ()).values():
                    table[...] = 0.0
            episode += 1
            t = 0
            state, info = env.reset()
            mask = info.get("action_mask") if isinstance(info, dict) else None
            action = ref.begin_episode(int(state), mask)
        else:
            state, action = nxt, out.action
    return steps, None, episode


def _said(layout: Any, learner: Learner, entry: Algorithm, out: Any,
          step: tuple[int, int, float, int, bool, int | None]) -> tuple[str, list[str]]:
    """The transition (s, a, r, s', done, a') where the two parted, and our updates of it,
    in words (worded only there, not at every step compared)."""
    from tui.lab.words import act, format_update, state_label

    s, a, reward, nxt, term, next_action = step
    transition = (f"s={state_label(layout, s)} a={act(layout, s, a)} r={reward:g} "
                  f"s'={state_label(layout, nxt)}"
                  + ("" if learner.style == PLAIN else
                     f" a'={act(layout, nxt, None if term else next_action)}")
                  + f" done={term}")
    lines = [part for u in out.updates for part in format_update(u, layout) if part] or [
        f"(no update at this step: {entry.label}'s pending steps wait for n rewards)"
        if entry.pending else "(no update at this step)"]
    return transition, lines


def _pair(layout: Any, s: int, a: int) -> str:
    from tui.lab.words import act, state_label

    return f"({state_label(layout, s)},{act(layout, s, a)})"


def _policy(learner: Learner, n_states: int, n_actions: int, epsilon: float,
            seed: np.random.SeedSequence, double: bool) -> list[PolicyState]:
    """select_action's choice frequencies at two states of known values."""
    if n_actions < 2:
        return []
    rng = np.random.default_rng(seed)
    distinct = rng.permutation(n_actions).astype(float)  # one best action, not the first
    if int(np.argmax(distinct)) == 0:
        distinct[[0, 1]] = distinct[[1, 0]]
    tied = np.zeros(n_actions)
    tied[[n_actions - 2, n_actions - 1]] = 1.0  # two best, the last two
    states = [(0, distinct), (1 % n_states, tied)]
    saved = {name: np.array(t) for name, t in learner.tables().items()}
    out = []
    seed_globals([int(seed.generate_state(1)[0]), 2])
    try:
        for state, values in states:
            for table in learner.tables().values():
                table[state] = values  # (Double Q: both tables, the same row)
            counts = np.zeros(n_actions)
            for _ in range(POLICY_CALLS):
                counts[learner.select_action(state)] += 1
            observed = counts / POLICY_CALLS
            best = np.flatnonzero(values == values.max())
            ours = np.full(n_actions, epsilon / n_actions)
            ours[best] += (1.0 - epsilon) / best.size
            first = np.full(n_actions, epsilon / n_actions)
            first[best[0]] += 1.0 - epsilon
            verdict = "ok"
            if not _close(observed, ours):
                if best.size > 1 and _close(observed, first):
                    verdict = "ties-first"
                else:
                    verdict = (f"chose {_fmt(observed)} over {POLICY_CALLS:,} calls; "
                               f"epsilon-greedy with epsilon {epsilon:g} chooses "
                               f"{_fmt(ours)}" + (" (it never explores)" if
                                                  observed.max() == 1.0 else ""))
            out.append(PolicyState(f"state {state} (values {_fmt(values)})", ours.tolist(),
                                   observed.tolist(), verdict))
    finally:
        for name, table in learner.tables().items():
            table[...] = saved[name]
    return out


def _close(observed: np.ndarray, expected: np.ndarray) -> bool:
    """Every action's share within four standard errors of its probability."""
    se = np.sqrt(expected * (1.0 - expected) / POLICY_CALLS)
    return bool((np.abs(observed - expected) <= 4.0 * se + 1.0 / POLICY_CALLS).all())


def _fmt(x: np.ndarray) -> str:
    return "[" + ", ".join(f"{v:.3g}" for v in x) + "]"


def report_json(report: Report, code: int) -> dict[str, Any]:
    return {"file": report.file, "against": report.against, "env": report.env,
            "updates_checked": report.steps, "episodes": report.episodes, "ok": report.ok,
            "exit": code,
            "difference": None if report.difference is None else report.difference.json(),
            "select_action": [{"state": p.state, "expected": p.expected,
                               "observed": p.observed, "verdict": p.verdict}
                              for p in report.policy],
            "warnings": report.warnings, "failures": report.failures}
