"""The primitives a step calls (:mod:`agents.steps`), as the reference agents provide them:
``ctx`` is the agent, and each primitive asks it (its tables, its random stream, its record
of each update). The engine binds the same names to compiled twins on one run's arrays
(``agents/_kernels.py``); what each must do is said here, and both bindings do exactly
that, drawing the same random numbers in the same order. Also the constants the steps
pass them: which table, and how a target's bootstrap was formed.
"""

from __future__ import annotations

from typing import Any

import numpy as np

from agents.rules import model_before, model_learn, model_recall, queue_pop, queue_push

# how a target's bootstrap was formed (UpdateRecord.kind names them); PLANNED: Dyna's
# update on a pair its model recalled (max Q(s',·), or none where it ended the episode);
# TREE and SIGMA: a return built back from the last step (tree backup's, Q(sigma)'s), whole
# in the record's reward
TERMINAL, MAX, SAMPLE, EXPECTED, DOUBLE, PLANNED, TREE, SIGMA_RETURN = 0, 1, 2, 3, 4, 5, 6, 7
KINDS = ("terminal", "max", "sample", "expected", "double", "planned", "tree", "sigma")

# which table an update writes or a read reads: the one table, or Double Q's Q1 and Q2
ONLY, FIRST, SECOND = 0, 1, 2


# -- the primitives, as the reference agents provide them (ctx: a TDAgent) ------------


def act(ctx: Any, s: int) -> int:
    """The behaviour policy's action in ``s`` (counts the step and the action taken)."""
    return int(ctx._select(s, ctx._next_valid))


def act_known(ctx: Any, s: int, fresh: bool, best: float, ties: int, choice: int) -> int:
    """:func:`act` in ``s``, where ``argmax_ties`` of the row of ``s`` is known (``fresh``:
    nothing was written to that row since). The same numbers drawn, the same action: the
    engine reuses the pass where its strategy can; the reference agent just acts."""
    return int(ctx._select(s, ctx._next_valid))


def row(ctx: Any, table: int, s: int) -> Any:
    """Table ``table``'s values in ``s`` (a copy the caller may keep: later updates do not
    show in it)."""
    return ctx._tables[table][s].tolist()


def value(ctx: Any, table: int, s: int, a: int) -> float:
    """Table ``table``'s value of (s, a)."""
    return ctx._tables[table].item(s, a)


def valid(ctx: Any, s: int) -> Any:
    """The valid actions in ``s``, the state the step moves to (the first
    :func:`n_valid` entries count)."""
    return ctx._next_valid


def n_valid(ctx: Any, s: int) -> int:
    """How many of :func:`valid`'s entries are actions."""
    return len(ctx._next_valid)


def gamma(ctx: Any) -> float:
    """The discount."""
    return ctx.gamma


def stream(ctx: Any) -> Any:
    """The agent's random stream (its rules' draws; the env has a stream of its own)."""
    return ctx._stream


def expected(ctx: Any, s: int) -> float:
    """sum_a pi(a|s) Q(s, a) under the behaviour policy as it would act in ``s`` now (any
    state met: its own valid actions)."""
    return float(ctx._expected(s, ctx._valid_in(s)))


def chance(ctx: Any, s: int, a: int) -> float:
    """pi(a|s): the behaviour policy's probability of ``a`` in ``s``, as it would act now."""
    return float(ctx._chance(s)[a])


def setting(ctx: Any, index: int) -> float:
    """The algorithm's own setting ``index`` (agents.params.ENGINE_ORDER: SIGMA ...)."""
    return float(ctx.engine_settings()[index])


def update(ctx: Any, table: int, s: int, a: int, reward: float, discount: float,
           bootstrap: float, how: int, s2: int, a2: int, steps: int) -> None:
    """Q(s,a) <- Q(s,a) + alpha [reward + discount * bootstrap - Q(s,a)] in ``table``, with
    alpha the agent's step size (counting the update). ``how`` (one of ``KINDS``), ``s2``,
    ``a2`` (-1: none) and ``steps`` say what the target was made of, for the record."""
    ctx._apply(ctx._tables[table], s, a, reward, kind=KINDS[how], discount=discount,
               bootstrap=bootstrap, next_state=None if s2 < 0 else s2,
               next_action=None if a2 < 0 else a2, table_id=table, steps=steps)


def ring(ctx: Any) -> tuple[Any, Any, Any, Any]:
    """n-step SARSA's pending steps: states, actions and rewards in rings of n slots, and
    [head, count] (where the oldest sits, how many are pending), all writable."""
    return ctx._ring_s, ctx._ring_a, ctx._ring_r, ctx._ring_pos


def planning(ctx: Any) -> int:
    """Dyna's planning updates per real step."""
    return int(ctx.planning_steps)


def valid_in(ctx: Any, s: int) -> Any:
    """The valid actions of any state met so far (planning bootstraps on them, the n-step
    methods look back at them); the first :func:`n_valid_in` entries count."""
    return ctx._valid_in(s)


def n_valid_in(ctx: Any, s: int) -> int:
    return len(ctx._valid_in(s))


def learn(ctx: Any, s: int, a: int, r: float, s2: int, term: bool) -> None:
    """Dyna's model learns the transition (:func:`agents.rules.model_learn`)."""
    here = ctx._valid_in(s)
    model_learn(ctx.model_next, ctx.model_reward, ctx.model_end, ctx.model_tried,
                ctx.model_order, ctx.model_regs, s, a, r, s2, term, here, len(here),
                ctx.every_action)


def recall(ctx: Any) -> tuple[int, int, float, int, bool]:
    """A pair the model knows, drawn with the agent's stream, and its outcome
    (:func:`agents.rules.model_recall`)."""
    return model_recall(ctx.model_next, ctx.model_reward, ctx.model_end, ctx.model_tried,
                        ctx.model_order, ctx.model_regs, ctx.kappa, ctx._stream)


def alpha(ctx: Any) -> float:
    """The (fixed) step size of the trace agents."""
    return float(ctx._alpha)


def lam(ctx: Any) -> float:
    """The trace decay lambda."""
    return float(ctx.lam)


def replacing(ctx: Any) -> bool:
    """Whether the pair just taken has its trace set to 1 (else 1 is added)."""
    return bool(ctx.replacing)


def trace(ctx: Any, s: int, a: int) -> float:
    """e(s, a)."""
    return ctx.E.item(s, a)


def set_trace(ctx: Any, s: int, a: int, e: float) -> None:
    """e(s, a) <- ``e``."""
    ctx.E[s, a] = e


def decay(ctx: Any, factor: float) -> None:
    """Every trace times ``factor`` (0 clears them)."""
    if factor == 0.0:
        ctx.E[...] = 0.0
    else:
        ctx.E *= factor


def sweep(ctx: Any, s: int, a: int, reward: float, discount: float, bootstrap: float,
          how: int, s2: int, a2: int, step: float) -> None:
    """Q(x) <- Q(x) + ``step`` e(x) for every pair x with a trace (counting one update of (s, a), whose
    target ``reward + discount * bootstrap`` the record keeps with how many pairs moved)."""
    q, e = ctx.Q, ctx.E
    old = q.item(s, a)
    moved = e != 0.0
    change = step * e
    q[moved] += change[moved]
    ctx.visit_counts[s, a] += 1
    target = reward + discount * bootstrap
    ctx._last_error = target - old
    if ctx.record_updates:
        from agents.base import UpdateRecord

        ctx.last_updates.append(UpdateRecord(
            state=s, action=a, reward=reward, discount=discount, kind=KINDS[how],
            next_state=None if s2 < 0 else s2, next_action=None if a2 < 0 else a2,
            bootstrap=bootstrap, target=target, old_value=old, new_value=q.item(s, a),
            alpha=ctx._alpha, td_error=target - old, moved=int(moved.sum()),
            largest=float(np.abs(change).max()) if moved.any() else 0.0))


def shift(ctx: Any, s: int, a: int, amount: float) -> None:
    """Q(s, a) <- Q(s, a) + ``amount`` (true online SARSA's correction; the step's record
    then holds the value after it)."""
    ctx.Q[s, a] += amount
    if ctx.record_updates and ctx.last_updates:
        import dataclasses

        ctx.last_updates[-1] = dataclasses.replace(ctx.last_updates[-1],
                                                   new_value=ctx.Q.item(s, a))


def memo(ctx: Any) -> Any:
    """One writable number kept from step to step (true online SARSA's Q_old)."""
    return ctx._ring_r


def queue(ctx: Any, s: int, a: int, priority: float) -> bool:
    """The queue takes (s, a) at ``priority`` if above the agent's theta
    (:func:`agents.rules.queue_push`; the agent lists each offer for the inspector)."""
    taken = queue_push(ctx.queue, s, a, priority, ctx.theta)
    if ctx.record_updates:
        ctx.queued.append((s, a, priority, taken))
    return taken


def dequeue(ctx: Any) -> tuple[int, int]:
    """The pair of the highest priority, off the queue ((-1, -1): it is empty)."""
    return queue_pop(ctx.queue)


def predicted(ctx: Any, s: int, a: int) -> tuple[float, int, bool]:
    """What the model says (s, a) leads to: (reward, s', whether it ended the episode)."""
    return (ctx.model_reward.item(s, a), int(ctx.model_next.item(s, a)) - 1,
            bool(ctx.model_end.item(s, a) == 1))


def before(ctx: Any, s: int, after_s: int, after_a: int) -> tuple[int, int]:
    """The next pair after (after_s, after_a) the model says leads to ``s``
    (:func:`agents.rules.model_before`)."""
    return model_before(ctx.model_next, s, after_s, after_a)


#: the primitives a step may call: the engine defines each of these names too
PRIMITIVES = ("act", "act_known", "row", "value", "valid", "n_valid", "gamma", "stream",
              "expected", "chance", "setting", "update", "ring", "planning", "valid_in",
              "n_valid_in", "learn", "recall", "alpha", "lam", "replacing", "trace",
              "set_trace", "decay", "sweep", "shift", "memo", "queue", "dequeue", "predicted",
              "before")
