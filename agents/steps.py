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

import numpy as np

from agents.params import SIGMA
from agents.rules import (
    argmax_ties,
    double_q_bootstrap,
    double_q_pick,
    greedy_share,
    model_before,
    model_learn,
    model_recall,
    n_step_return,
    queue_pop,
    queue_push,
)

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


# -- the algorithms -------------------------------------------------------------------


def q_learning_update(ctx: Any, s: int, a: int, r: float, s2: int,
                      term: bool) -> tuple[float, int, int]:
    """Q(S,A) += alpha [R + gamma max_a Q(S',a) - Q(S,A)] (no bootstrap once terminated);
    returns ``argmax_ties`` of Q(S', ·) (0.0, 0, -1 after termination)."""
    if term:
        update(ctx, ONLY, s, a, reward=r, discount=0.0, bootstrap=0.0, how=TERMINAL, s2=-1,
               a2=-1, steps=1)
        return 0.0, 0, -1
    values = row(ctx, ONLY, s2)
    best, ties, choice = argmax_ties(values, valid(ctx, s2), n_valid(ctx, s2))
    update(ctx, ONLY, s, a, reward=r, discount=gamma(ctx), bootstrap=best, how=MAX, s2=s2,
           a2=-1, steps=1)
    return best, ties, choice


def q_learning(ctx: Any, s: int, a: int, r: float, s2: int, term: bool, trunc: bool) -> int:
    """Q-learning: update on the max, then act (the max's pass reused when s' != s)."""
    best, ties, choice = q_learning_update(ctx, s, a, r, s2, term)
    if term or trunc:
        return -1
    return act_known(ctx, s2, fresh=s2 != s, best=best, ties=ties, choice=choice)


def sarsa_update(ctx: Any, s: int, a: int, r: float, s2: int, a2: int, term: bool) -> None:
    """Q(S,A) += alpha [R + gamma Q(S',A') - Q(S,A)] (no bootstrap once terminated)."""
    if term:
        update(ctx, ONLY, s, a, reward=r, discount=0.0, bootstrap=0.0, how=TERMINAL, s2=-1,
               a2=-1, steps=1)
    else:
        update(ctx, ONLY, s, a, reward=r, discount=gamma(ctx),
               bootstrap=value(ctx, ONLY, s2, a2), how=SAMPLE, s2=s2, a2=a2, steps=1)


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
        update(ctx, ONLY, s, a, reward=r, discount=0.0, bootstrap=0.0, how=TERMINAL, s2=-1,
               a2=-1, steps=1)
    else:
        update(ctx, ONLY, s, a, reward=r, discount=gamma(ctx), bootstrap=expected(ctx, s2),
               how=EXPECTED, s2=s2, a2=-1, steps=1)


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
        update(ctx, upd, s, a, reward=r, discount=0.0, bootstrap=0.0, how=TERMINAL, s2=-1,
               a2=-1, steps=1)
    else:
        best, bootstrap = double_q_bootstrap(row(ctx, upd, s2), row(ctx, other, s2),
                                             valid(ctx, s2), n_valid(ctx, s2), stream(ctx))
        update(ctx, upd, s, a, reward=r, discount=gamma(ctx), bootstrap=bootstrap, how=DOUBLE,
               s2=s2, a2=best, steps=1)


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
            update(ctx, ONLY, ring_s[head], ring_a[head], reward=g, discount=0.0, bootstrap=0.0,
                   how=TERMINAL, s2=-1, a2=-1, steps=steps)
        else:
            update(ctx, ONLY, ring_s[head], ring_a[head], reward=g, discount=discount,
                   bootstrap=value(ctx, ONLY, s2, a2), how=SAMPLE, s2=s2, a2=a2, steps=steps)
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
                update(ctx, ONLY, ps, pa, reward=pr, discount=0.0, bootstrap=0.0, how=PLANNED,
                       s2=-1, a2=-1, steps=1)
            else:
                pbest, _ties, _choice = argmax_ties(row(ctx, ONLY, ps2), valid_in(ctx, ps2),
                                                    n_valid_in(ctx, ps2))
                update(ctx, ONLY, ps, pa, reward=pr, discount=gamma(ctx), bootstrap=pbest,
                       how=PLANNED, s2=ps2, a2=-1, steps=1)
    if term or trunc:
        return -1
    if n == 0:
        return act_known(ctx, s2, fresh=s2 != s, best=best, ties=ties, choice=choice)
    return act(ctx, s2)


def sarsa_lambda(ctx: Any, s: int, a: int, r: float, s2: int, term: bool, trunc: bool) -> int:
    """SARSA(lambda): choose A', delta = R + gamma Q(S',A') - Q(S,A), bump e(S,A) (add 1,
    or set it to 1), move every pair by alpha delta e, decay the traces by gamma lambda."""
    a2 = -1 if term else act(ctx, s2)
    discount = 0.0 if term else gamma(ctx)
    bootstrap = 0.0 if term else value(ctx, ONLY, s2, a2)
    delta = r + discount * bootstrap - value(ctx, ONLY, s, a)
    bumped = 1.0 if replacing(ctx) else trace(ctx, s, a) + 1.0
    set_trace(ctx, s, a, bumped)
    how = TERMINAL if term else SAMPLE  # (numba: no conditionals inside a call)
    to = -1 if term else s2
    sweep(ctx, s, a, reward=r, discount=discount, bootstrap=bootstrap, how=how, s2=to, a2=a2,
          step=alpha(ctx) * delta)
    if term or trunc:
        decay(ctx, 0.0)  # (the next episode starts without traces)
        return -1
    decay(ctx, gamma(ctx) * lam(ctx))
    return a2


def q_lambda(ctx: Any, s: int, a: int, r: float, s2: int, term: bool, trunc: bool) -> int:
    """Watkins's Q(lambda): choose A', delta on max Q(S',.), bump e(S,A), move every pair;
    then decay the traces if A' was greedy (it tied for the max before the update), else
    cut them all."""
    best = 0.0
    a2 = -1
    greedy = False
    if not term:
        a2 = act(ctx, s2)
        best, _ties, _choice = argmax_ties(row(ctx, ONLY, s2), valid(ctx, s2), n_valid(ctx, s2))
        greedy = value(ctx, ONLY, s2, a2) == best  # (A' ties for the max, before the update)
    discount = 0.0 if term else gamma(ctx)
    delta = r + discount * best - value(ctx, ONLY, s, a)
    bumped = 1.0 if replacing(ctx) else trace(ctx, s, a) + 1.0
    set_trace(ctx, s, a, bumped)
    how = TERMINAL if term else MAX
    to = -1 if term else s2
    sweep(ctx, s, a, reward=r, discount=discount, bootstrap=best, how=how, s2=to, a2=-1,
          step=alpha(ctx) * delta)
    if term or trunc:
        decay(ctx, 0.0)
        return -1
    factor = gamma(ctx) * lam(ctx) if greedy else 0.0
    decay(ctx, factor)
    return a2


def true_online_sarsa(ctx: Any, s: int, a: int, r: float, s2: int, term: bool,
                      trunc: bool) -> int:
    """True online SARSA(lambda), tabular (section 12.8): with Q = Q(S,A), Q' = Q(S',A'),
    delta = R + gamma Q' - Q; dutch traces e <- gamma lambda e + (1 - alpha gamma lambda
    e(S,A)) at (S,A); every pair moves by alpha (delta + Q - Q_old) e, and (S,A) back by
    alpha (Q - Q_old); Q_old <- Q'."""
    a2 = -1 if term else act(ctx, s2)
    q_here = value(ctx, ONLY, s, a)
    q_next = 0.0 if term else value(ctx, ONLY, s2, a2)
    discount = 0.0 if term else gamma(ctx)
    delta = r + discount * q_next - q_here
    step = alpha(ctx)
    decay_by = gamma(ctx) * lam(ctx)
    before = trace(ctx, s, a)
    decay(ctx, decay_by)
    set_trace(ctx, s, a, trace(ctx, s, a) + 1.0 - step * decay_by * before)
    kept = memo(ctx)
    q_old = kept[0]
    how = TERMINAL if term else SAMPLE
    to = -1 if term else s2
    sweep(ctx, s, a, reward=r, discount=discount, bootstrap=q_next, how=how, s2=to, a2=a2,
          step=step * (delta + q_here - q_old))
    shift(ctx, s, a, -step * (q_here - q_old))
    kept[0] = q_next
    if term or trunc:
        decay(ctx, 0.0)
        kept[0] = 0.0
        return -1
    return a2


def prioritized_sweeping(ctx: Any, s: int, a: int, r: float, s2: int, term: bool,
                         trunc: bool) -> int:
    """Prioritized sweeping (section 8.4): the model learns the transition, which is queued
    at |delta| if above theta; then up to ``planning`` times, the pair of highest priority
    is updated from the model, and every pair the model says leads to its state is queued
    at its own |delta|; then act. The real step updates nothing itself."""
    learn(ctx, s, a, r, s2, term)
    best, ties, choice = 0.0, 0, -1
    if not term:
        best, ties, choice = argmax_ties(row(ctx, ONLY, s2), valid(ctx, s2), n_valid(ctx, s2))
    discount = 0.0 if term else gamma(ctx)
    queue(ctx, s, a, abs(r + discount * best - value(ctx, ONLY, s, a)))
    fresh = True  # (whether the row of s2 is as it was: then its pass serves the action)
    for _ in range(planning(ctx)):
        ps, pa = dequeue(ctx)
        if ps < 0:
            break
        fresh = fresh and ps != s2
        pr, ps2, pend = predicted(ctx, ps, pa)
        if pend:
            update(ctx, ONLY, ps, pa, reward=pr, discount=0.0, bootstrap=0.0, how=PLANNED,
                   s2=-1, a2=-1, steps=1)
        else:
            pbest, _ties, _choice = argmax_ties(row(ctx, ONLY, ps2), valid_in(ctx, ps2),
                                                n_valid_in(ctx, ps2))
            update(ctx, ONLY, ps, pa, reward=pr, discount=gamma(ctx), bootstrap=pbest,
                   how=PLANNED, s2=ps2, a2=-1, steps=1)
        here, _ties, _choice = argmax_ties(row(ctx, ONLY, ps), valid_in(ctx, ps),
                                           n_valid_in(ctx, ps))
        bs, ba = before(ctx, ps, 0, -1)
        while bs >= 0:
            br, _to, bend = predicted(ctx, bs, ba)
            target = br if bend else br + gamma(ctx) * here
            queue(ctx, bs, ba, abs(target - value(ctx, ONLY, bs, ba)))
            bs, ba = before(ctx, ps, bs, ba)
    if term or trunc:
        return -1
    return act_known(ctx, s2, fresh=fresh, best=best, ties=ties, choice=choice)


def n_step_ready(ctx: Any, term: bool, trunc: bool) -> bool:
    """Whether the oldest pending step is due: n are pending, or the episode ended."""
    ring_s, _ring_a, _ring_r, pos = ring(ctx)
    return pos[1] > 0 and (pos[1] == len(ring_s) or term or trunc)


def tree_backup_return(ctx: Any, s2: int, term: bool) -> float:
    """The n-step tree-backup return of the oldest pending pair (S&B 7.5), from the last
    step back: R_T where the episode terminated there, else R + gamma sum_a pi(a|S')
    Q(S', a); then at each earlier step k, G <- R_k + gamma [sum_{a != A_k} pi(a|S_k)
    Q(S_k, a) + pi(A_k|S_k) G], pi greedy in Q (ties share its probability)."""
    ring_s, ring_a, ring_r, pos = ring(ctx)
    size = len(ring_s)
    head, count = pos[0], pos[1]
    last = (head + count - 1) % size
    g = ring_r[last]
    if not term:
        best, _ties, _choice = argmax_ties(row(ctx, ONLY, s2), valid(ctx, s2), n_valid(ctx, s2))
        g += gamma(ctx) * best
    for j in range(count - 1, 0, -1):
        k = (head + j) % size
        sk = ring_s[k]
        taken, rest = greedy_share(row(ctx, ONLY, sk), valid_in(ctx, sk), n_valid_in(ctx, sk),
                                   ring_a[k])
        g = ring_r[(head + j - 1) % size] + gamma(ctx) * (rest + taken * g)
    return g


def tree_backup(ctx: Any, s: int, a: int, r: float, s2: int, term: bool, trunc: bool) -> int:
    """n-step tree backup (S&B 7.5): the step joins the pending ones, A' is chosen by the
    behaviour policy, and once n are pending the oldest is updated towards its tree-backup
    return (every pending one as the episode ends): off-policy, learning the greedy
    policy's values, with no importance sampling."""
    n_step_push(ctx, s, a, r)
    a2 = -1 if term else act(ctx, s2)
    ring_s, ring_a, _ring_r, pos = ring(ctx)
    while n_step_ready(ctx, term, trunc):
        head, count = pos[0], pos[1]
        g = tree_backup_return(ctx, s2, term)
        update(ctx, ONLY, ring_s[head], ring_a[head], reward=g, discount=0.0, bootstrap=0.0,
               how=TREE, s2=-1, a2=-1, steps=count)
        pos[0] = (head + 1) % len(ring_s)
        pos[1] = count - 1
        if not (term or trunc):
            break
    return -1 if term or trunc else a2


def q_sigma_return(ctx: Any, s2: int, a2: int, term: bool) -> float:
    """The n-step Q(sigma) return of the oldest pending pair (S&B 7.6, equation 7.17, on
    policy: the target policy is the behaviour policy, rho 1): from the last step back,
    R_T where the episode terminated there, else G = Q(S', A'); then at each step k (its
    state, action and the reward before it), G <- R + gamma (sigma + (1 - sigma)
    pi(A_k|S_k)) (G - Q(S_k, A_k)) + gamma sum_a pi(a|S_k) Q(S_k, a)."""
    ring_s, ring_a, ring_r, pos = ring(ctx)
    size = len(ring_s)
    head, count = pos[0], pos[1]
    sigma = setting(ctx, SIGMA)
    last = (head + count - 1) % size
    if term:
        g = ring_r[last]
        top = count - 1
    else:
        g = value(ctx, ONLY, s2, a2)
        top = count
    for j in range(top - 1, -1, -1):
        if j == count - 1:  # (the step after the newest pending one: S', A')
            sk, ak = s2, a2
        else:
            k = (head + j + 1) % size
            sk, ak = ring_s[k], ring_a[k]
        weight = sigma + (1.0 - sigma) * chance(ctx, sk, ak)
        g = ring_r[(head + j) % size] + gamma(ctx) * (
            weight * (g - value(ctx, ONLY, sk, ak)) + expected(ctx, sk))
    return g


def q_sigma(ctx: Any, s: int, a: int, r: float, s2: int, term: bool, trunc: bool) -> int:
    """n-step Q(sigma) (S&B 7.6): the step joins the pending ones, A' is chosen, and once
    n are pending the oldest is updated towards its Q(sigma) return (every pending one as
    the episode ends). sigma 1 samples each step's action value (an n-step SARSA, with the
    expected value as a control variate), sigma 0 takes its expectation (tree backup under
    the behaviour policy)."""
    n_step_push(ctx, s, a, r)
    a2 = -1 if term else act(ctx, s2)
    ring_s, ring_a, _ring_r, pos = ring(ctx)
    while n_step_ready(ctx, term, trunc):
        head, count = pos[0], pos[1]
        g = q_sigma_return(ctx, s2, a2, term)
        update(ctx, ONLY, ring_s[head], ring_a[head], reward=g, discount=0.0, bootstrap=0.0,
               how=SIGMA_RETURN, s2=-1, a2=-1, steps=count)
        pos[0] = (head + 1) % len(ring_s)
        pos[1] = count - 1
        if not (term or trunc):
            break
    return -1 if term or trunc else a2


#: the primitives a step may call: the engine defines each of these names too
PRIMITIVES = ("act", "act_known", "row", "value", "valid", "n_valid", "gamma", "stream",
              "expected", "chance", "setting", "update", "ring", "planning", "valid_in",
              "n_valid_in", "learn", "recall", "alpha", "lam", "replacing", "trace",
              "set_trace", "decay", "sweep", "shift", "memo", "queue", "dequeue", "predicted",
              "before")
