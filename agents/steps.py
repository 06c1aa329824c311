"""Each algorithm's step, once: what it does with one transition, in the book's order.

A step is handed the pair just taken, ``(s, a)``, the reward ``r`` and the state ``s2`` it
led to, whether the episode ``term``\\ inated there or was cut (``trunc``: a time limit, or a
stop, which bootstraps as if the episode went on), and returns the next action, or -1 once
the episode is over. It makes its updates and draws its actions through the primitives
of :mod:`agents.primitives` (imported here by name), and reads no table directly, so the
same function runs in two places:

* as Python, in the reference agents (``TDAgent._step``): ``ctx`` is the agent, and the
  primitives ask it (its tables, its random stream, its record of each update);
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

from agents.params import SIGMA
from agents.primitives import (  # (a step names each; so do the files new-step writes)
    DOUBLE,
    EXPECTED,
    FIRST,
    MAX,
    ONLY,
    PLANNED,
    SAMPLE,
    SECOND,
    SIGMA_RETURN,
    TERMINAL,
    TREE,
    act,
    act_known,
    alpha,
    before,
    chance,
    decay,
    dequeue,
    expected,
    gamma,
    lam,
    learn,
    memo,
    n_valid,
    n_valid_in,
    planning,
    predicted,
    queue,
    recall,
    replacing,
    ring,
    row,
    set_trace,
    setting,
    shift,
    stream,
    sweep,
    trace,
    update,
    valid,
    valid_in,
    value,
)
from agents.primitives import KINDS as KINDS  # (the records' names of the kinds)
from agents.primitives import PRIMITIVES as PRIMITIVES
from agents.rules import (
    argmax_ties,
    double_q_bootstrap,
    double_q_pick,
    greedy_share,
    n_step_return,
)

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


def n_step_settle(ctx: Any, g: float, how: int) -> None:
    """The oldest pending pair updated towards the return ``g`` (built whole: ``how`` says
    how), and taken off the pending steps."""
    ring_s, ring_a, _ring_r, pos = ring(ctx)
    head, count = pos[0], pos[1]
    update(ctx, ONLY, ring_s[head], ring_a[head], reward=g, discount=0.0, bootstrap=0.0,
           how=how, s2=-1, a2=-1, steps=count)
    pos[0] = (head + 1) % len(ring_s)
    pos[1] = count - 1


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
    while n_step_ready(ctx, term, trunc):
        n_step_settle(ctx, tree_backup_return(ctx, s2, term), TREE)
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
    while n_step_ready(ctx, term, trunc):
        n_step_settle(ctx, q_sigma_return(ctx, s2, a2, term), SIGMA_RETURN)
        if not (term or trunc):
            break
    return -1 if term or trunc else a2
