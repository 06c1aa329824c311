"""Each algorithm's step, once: what it does with one transition, in the book's order.

A step is handed the pair just taken, ``(s, a)``, the reward ``r`` and the state ``s2`` it
led to, whether the episode ``term``\\ inated there or was cut (``trunc``: a time limit, or a
stop, which bootstraps as if the episode went on), and returns the next action, or -1 once
the episode is over. It makes its updates and draws its actions through the primitives
below, and reads no table directly, so the same function runs in two places:

* as Python, in the reference agents (``TDAgent._step``): ``ctx`` is the agent, and the
  primitives here ask it (its tables, its random stream, its record of each update);
* compiled, in the batch engine (``_kernels.py``): ``ctx`` is a tuple of one run's arrays,
  and the engine binds these same names to compiled primitives on them.

What a primitive must do is said in its docstring; both bindings do exactly that, drawing
the same random numbers in the same order, so a run of the engine is a run of the agent to
the last bit (``tests/test_batch.py``). The rules themselves (argmax, epsilon-greedy, the
TD update ...) are :mod:`agents.rules`'; the episode protocol around a step (choosing the
first action, the env's outcome, the time limit) is ``training.py``'s and the engine's.

A step uses only what numba compiles and what lists and arrays share (see ``rules.py``),
and names the rules it calls directly (``argmax_ties``, not ``rules.argmax_ties``), so
the engine can bind each name to its compiled twin.
"""

from __future__ import annotations

from typing import Any

from agents.rules import (
    argmax_ties,
    double_q_bootstrap,
    double_q_pick,
    model_learn,
    model_recall,
    n_step_return,
)

# how a target's bootstrap was formed (UpdateRecord.kind names them); PLANNED: Dyna's
# update on a pair its model recalled (max Q(s',·), or none where it ended the episode)
TERMINAL, MAX, SAMPLE, EXPECTED, DOUBLE, PLANNED = 0, 1, 2, 3, 4, 5
KINDS = ("terminal", "max", "sample", "expected", "double", "planned")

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
    """sum_a pi(a|s) Q(s, a) under the behaviour policy as it would act in ``s`` next."""
    return float(ctx._expected(s, ctx._next_valid))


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
    """The valid actions of any state met so far (planning bootstraps on them); the first
    :func:`n_valid_in` entries count."""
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


# -- the algorithms -------------------------------------------------------------------


def q_learning_update(ctx: Any, s: int, a: int, r: float, s2: int,
                      term: bool) -> tuple[float, int, int]:
    """Q(S,A) += alpha [R + gamma max_a Q(S',a) - Q(S,A)] (no bootstrap once terminated);
    returns ``argmax_ties`` of Q(S', ·) (0.0, 0, -1 after termination)."""
    if term:
        update(ctx, ONLY, s, a, r, 0.0, 0.0, TERMINAL, -1, -1, 1)
        return 0.0, 0, -1
    values = row(ctx, ONLY, s2)
    best, ties, choice = argmax_ties(values, valid(ctx, s2), n_valid(ctx, s2))
    update(ctx, ONLY, s, a, r, gamma(ctx), best, MAX, s2, -1, 1)
    return best, ties, choice


def q_learning(ctx: Any, s: int, a: int, r: float, s2: int, term: bool, trunc: bool) -> int:
    """Q-learning: update on the max, then act (the max's pass reused when s' != s)."""
    best, ties, choice = q_learning_update(ctx, s, a, r, s2, term)
    if term or trunc:
        return -1
    return act_known(ctx, s2, s2 != s, best, ties, choice)


def sarsa_update(ctx: Any, s: int, a: int, r: float, s2: int, a2: int, term: bool) -> None:
    """Q(S,A) += alpha [R + gamma Q(S',A') - Q(S,A)] (no bootstrap once terminated)."""
    if term:
        update(ctx, ONLY, s, a, r, 0.0, 0.0, TERMINAL, -1, -1, 1)
    else:
        update(ctx, ONLY, s, a, r, gamma(ctx), value(ctx, ONLY, s2, a2), SAMPLE, s2, a2, 1)


def sarsa(ctx: Any, s: int, a: int, r: float, s2: int, term: bool, trunc: bool) -> int:
    """SARSA: choose A' first, then update on Q(S',A')."""
    if term:
        sarsa_update(ctx, s, a, r, s2, -1, True)
        return -1
    a2 = act(ctx, s2)
    sarsa_update(ctx, s, a, r, s2, a2, False)
    return -1 if trunc else a2


def expected_sarsa_update(ctx: Any, s: int, a: int, r: float, s2: int, term: bool) -> None:
    """Q(S,A) += alpha [R + gamma sum_a pi(a|S') Q(S',a) - Q(S,A)]."""
    if term:
        update(ctx, ONLY, s, a, r, 0.0, 0.0, TERMINAL, -1, -1, 1)
    else:
        update(ctx, ONLY, s, a, r, gamma(ctx), expected(ctx, s2), EXPECTED, s2, -1, 1)


def expected_sarsa(ctx: Any, s: int, a: int, r: float, s2: int, term: bool,
                   trunc: bool) -> int:
    """Expected SARSA: update on the policy's expectation, then act."""
    expected_sarsa_update(ctx, s, a, r, s2, term)
    return -1 if term or trunc else act(ctx, s2)


def double_q_update(ctx: Any, s: int, a: int, r: float, s2: int, term: bool) -> None:
    """A coin picks the table to update; its argmax at S' is valued by the other table."""
    if double_q_pick(stream(ctx)):
        upd, other = FIRST, SECOND
    else:
        upd, other = SECOND, FIRST
    if term:
        update(ctx, upd, s, a, r, 0.0, 0.0, TERMINAL, -1, -1, 1)
    else:
        best, bootstrap = double_q_bootstrap(row(ctx, upd, s2), row(ctx, other, s2),
                                             valid(ctx, s2), n_valid(ctx, s2), stream(ctx))
        update(ctx, upd, s, a, r, gamma(ctx), bootstrap, DOUBLE, s2, best, 1)


def double_q(ctx: Any, s: int, a: int, r: float, s2: int, term: bool, trunc: bool) -> int:
    """Double Q-learning: update one table, then act on Q1 + Q2."""
    double_q_update(ctx, s, a, r, s2, term)
    return -1 if term or trunc else act(ctx, s2)


def n_step_push(ctx: Any, s: int, a: int, r: float) -> None:
    """Add (S, A, R) to the pending steps."""
    ring_s, ring_a, ring_r, pos = ring(ctx)
    slot = (pos[0] + pos[1]) % len(ring_s)
    ring_s[slot] = s
    ring_a[slot] = a
    ring_r[slot] = r
    pos[1] += 1


def n_step_flush(ctx: Any, s2: int, a2: int, term: bool, trunc: bool) -> None:
    """Update the oldest pending pair once n steps are pending; every pending pair once the
    episode ends (bootstrapping on Q(S',A') if it was cut, not if it terminated)."""
    ring_s, ring_a, ring_r, pos = ring(ctx)
    n = len(ring_s)
    while pos[1] > 0 and (pos[1] == n or term or trunc):
        head = pos[0]
        steps = pos[1]
        g, discount = n_step_return(ring_r, head, steps, gamma(ctx))
        if term:
            update(ctx, ONLY, ring_s[head], ring_a[head], g, 0.0, 0.0, TERMINAL, -1, -1, steps)
        else:
            update(ctx, ONLY, ring_s[head], ring_a[head], g, discount,
                   value(ctx, ONLY, s2, a2), SAMPLE, s2, a2, steps)
        pos[0] = (head + 1) % n
        pos[1] = steps - 1
        if not (term or trunc):
            break


def n_step_sarsa(ctx: Any, s: int, a: int, r: float, s2: int, term: bool, trunc: bool) -> int:
    """n-step SARSA: the step joins the pending ones, A' is chosen, the oldest is updated
    from G = R + ... + gamma^(n-1) R' + gamma^n Q(S_n, A_n) once n are pending."""
    n_step_push(ctx, s, a, r)
    a2 = -1 if term else act(ctx, s2)
    n_step_flush(ctx, s2, a2, term, trunc)
    return -1 if term or trunc else a2


def dyna_q(ctx: Any, s: int, a: int, r: float, s2: int, term: bool, trunc: bool) -> int:
    """Dyna-Q (and Dyna-Q+): Q-learning's update on the real transition, the model learns
    it, then ``planning`` Q-learning updates on pairs the model recalls; then act. With no
    planning it is :func:`q_learning`, number for number."""
    best, ties, choice = q_learning_update(ctx, s, a, r, s2, term)
    n = planning(ctx)
    if n > 0:
        learn(ctx, s, a, r, s2, term)
        for _ in range(n):
            ps, pa, pr, ps2, pend = recall(ctx)
            if pend:
                update(ctx, ONLY, ps, pa, pr, 0.0, 0.0, PLANNED, -1, -1, 1)
            else:
                pbest, _ties, _choice = argmax_ties(row(ctx, ONLY, ps2), valid_in(ctx, ps2),
                                                    n_valid_in(ctx, ps2))
                update(ctx, ONLY, ps, pa, pr, gamma(ctx), pbest, PLANNED, ps2, -1, 1)
    if term or trunc:
        return -1
    if n == 0:
        return act_known(ctx, s2, s2 != s, best, ties, choice)
    return act(ctx, s2)


#: the primitives a step may call: the engine defines each of these names too
PRIMITIVES = ("act", "act_known", "row", "value", "valid", "n_valid", "gamma", "stream",
              "expected", "update", "ring", "planning", "valid_in", "n_valid_in", "learn",
              "recall")

#: each algorithm's step by its engine code (agents.codes)
STEPS = (q_learning, sarsa, expected_sarsa, double_q, n_step_sarsa, dyna_q)
