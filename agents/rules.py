"""Every update rule, exploration strategy and env draw, once.

These are the only definitions: the reference agents (``steps.py``, ``exploration.py``,
``training.py``) call them as plain Python on lists, and the batch engine (``_kernels.py``)
compiles these same functions with numba and inlines them into its loop, on arrays. So the
two cannot drift: for one seed they give the same numbers (``tests/test_batch.py`` checks
bit-for-bit agreement).

To be both, a function here uses only what numba compiles and what Python lists and numpy
arrays share: scalars, ``math``, indexing, ``range`` loops, tuples, calls to the other
functions in this module. ``valid`` lists the actions allowed in the state (its first
``n_valid`` entries count), ``values`` is indexed by action. Random numbers come from
:func:`uniform`, the one draw: in Python it asks the agent's
:class:`~agents.rng.RandomStream`; compiled, it is the same generator (numpy's SFC64)
stepped inline, so each choice takes the same number in both.

The compiled engine is cached on disk under a digest of this file and ``_kernels.py``
(:mod:`agents._kernel_cache`), so an edit here compiles the kernels afresh.
"""

from __future__ import annotations

import math
from typing import Any

# -- random numbers ------------------------------------------------------------------


def uniform(rng: Any) -> float:
    """The next uniform number in [0, 1) of ``rng`` (compiled: numpy's SFC64, inline)."""
    return float(rng.uniform())


def below(rng: Any, n: int) -> int:
    """A uniform integer in ``range(n)``, from one uniform number."""
    k = int(uniform(rng) * n)
    return k if k < n else n - 1


def normal(rng: Any) -> float:
    """A standard normal number (Box-Muller, from two uniform numbers)."""
    u1 = 1.0 - uniform(rng)  # in (0, 1]: log is finite
    u2 = uniform(rng)
    return math.sqrt(-2.0 * math.log(u1)) * math.cos(2.0 * math.pi * u2)


def sample_index(cum: Any, n: int, rng: Any) -> int:
    """Index of the outcome drawn from cumulative probabilities ``cum`` (its first ``n``
    entries; the last is taken as 1). One outcome costs no random number."""
    if n == 1:
        return 0
    u = uniform(rng)
    k = 0
    while k < n - 1 and u >= cum[k]:
        k += 1
    return k


# -- acting ---------------------------------------------------------------------------


def argmax_ties(values: Any, valid: Any, n_valid: int) -> tuple[float, int, int]:
    """(max value, how many valid actions have it, the first of them)."""
    if n_valid == len(values):  # every action valid: no indirection (the common case)
        best = values[0]
        ties = 1
        choice = 0
        for a in range(1, n_valid):
            v = values[a]
            if v > best:
                best = v
                ties = 1
                choice = a
            elif v == best:
                ties += 1
        return best, ties, choice
    best = values[valid[0]]
    ties = 1
    choice = valid[0]
    for i in range(1, n_valid):
        a = valid[i]
        v = values[a]
        if v > best:
            best = v
            ties = 1
            choice = a
        elif v == best:
            ties += 1
    return best, ties, choice


def greedy_share(values: Any, valid: Any, n_valid: int, action: int) -> tuple[float, float]:
    """Under the greedy policy of ``values`` (tied best actions share its probability):
    (pi(action|s), sum over the other actions b of pi(b|s) values[b])."""
    best, ties, _choice = argmax_ties(values, valid, n_valid)
    if values[action] == best:
        return 1.0 / ties, best * (ties - 1) / ties
    return 0.0, best


def max_value(values: Any, valid: Any, n_valid: int) -> float:
    """max over the valid actions of ``values``."""
    return argmax_ties(values, valid, n_valid)[0]


def break_tie(values: Any, valid: Any, n_valid: int, best: float, ties: int, choice: int,
              rng: Any) -> int:
    """The greedy action from :func:`argmax_ties`' answer: one of the tied, uniformly (one
    number, drawn only if there is a tie)."""
    if ties == 1:
        return choice
    k = below(rng, ties)
    for i in range(n_valid):
        a = valid[i]
        if values[a] == best:
            if k == 0:
                return a
            k -= 1
    return choice


def greedy(values: Any, valid: Any, n_valid: int, rng: Any) -> int:
    """argmax over the valid actions; a tie is broken uniformly."""
    best, ties, choice = argmax_ties(values, valid, n_valid)
    return break_tie(values, valid, n_valid, best, ties, choice, rng)


def random_action(valid: Any, n_valid: int, rng: Any) -> int:
    """A uniformly random valid action (no number drawn when only one is valid)."""
    if n_valid == 1:
        return valid[0]
    return valid[below(rng, n_valid)]


def epsilon_greedy(values: Any, valid: Any, n_valid: int, epsilon: float, rng: Any) -> int:
    """With probability epsilon a random valid action, else a greedy one."""
    if uniform(rng) < epsilon:
        return random_action(valid, n_valid, rng)
    return greedy(values, valid, n_valid, rng)


def epsilon_greedy_known(values: Any, valid: Any, n_valid: int, epsilon: float, best: float,
                         ties: int, choice: int, rng: Any) -> int:
    """:func:`epsilon_greedy` where :func:`argmax_ties` of ``values`` is already known
    (Q-learning's target just computed it): the same numbers drawn, the same action."""
    if uniform(rng) < epsilon:
        return random_action(valid, n_valid, rng)
    return break_tie(values, valid, n_valid, best, ties, choice, rng)


def boltzmann_weights(values: Any, valid: Any, n_valid: int, temperature: float,
                      weights: Any) -> float:
    """exp((Q(s,a) - max Q) / temperature) into ``weights[i]`` for the i-th valid action;
    returns their sum. Relative to the max, so it never overflows."""
    best = max_value(values, valid, n_valid)
    total = 0.0
    for i in range(n_valid):
        w = math.exp((values[valid[i]] - best) / temperature)
        weights[i] = w
        total += w
    return total


def boltzmann(values: Any, valid: Any, n_valid: int, temperature: float, weights: Any,
              rng: Any) -> int:
    """An action drawn with probability proportional to exp(Q(s,a) / temperature)."""
    total = boltzmann_weights(values, valid, n_valid, temperature, weights)
    threshold = uniform(rng) * total
    acc = 0.0
    for i in range(n_valid):
        acc += weights[i]
        if threshold < acc:
            return valid[i]
    return valid[n_valid - 1]


def untried(counts: Any, valid: Any, n_valid: int) -> int:
    """How many valid actions have never been taken (UCB tries those first)."""
    count = 0
    for i in range(n_valid):
        if counts[valid[i]] == 0:
            count += 1
    return count


def ucb_bonus(log_t: float, count: int, c: float) -> float:
    """UCB's exploration bonus c sqrt(ln t / N(s,a)) of a tried action (``log_t``: ln t)."""
    return c * math.sqrt(log_t / count)


def ucb_scores(values: Any, counts: Any, valid: Any, n_valid: int, total_steps: int, c: float,
               scores: Any) -> None:
    """Q(s,a) + c sqrt(ln t / N(s,a)) into ``scores[a]`` for every valid action (all tried)."""
    log_t = math.log(max(total_steps, 1))
    for i in range(n_valid):
        a = valid[i]
        scores[a] = values[a] + ucb_bonus(log_t, counts[a], c)


def ucb(values: Any, counts: Any, valid: Any, n_valid: int, total_steps: int, c: float,
        scores: Any, rng: Any) -> int:
    """UCB: an untried action if there is one (uniformly), else the best score (ties at
    random). ``scores`` is scratch, one entry per action."""
    fresh = untried(counts, valid, n_valid)
    if fresh > 0:
        k = 0 if fresh == 1 else below(rng, fresh)
        for i in range(n_valid):
            a = valid[i]
            if counts[a] == 0:
                if k == 0:
                    return a
                k -= 1
    ucb_scores(values, counts, valid, n_valid, total_steps, c, scores)
    return greedy(scores, valid, n_valid, rng)


# -- the behaviour policy pi(a|s), and expectations under it ---------------------------


def clear(out: Any) -> None:
    for a in range(len(out)):
        out[a] = 0.0


def epsilon_greedy_policy(values: Any, valid: Any, n_valid: int, epsilon: float,
                          out: Any) -> None:
    """pi(a|s) into ``out``: epsilon / |valid| each, plus (1 - epsilon) shared by the tied best."""
    clear(out)
    best, ties, _choice = argmax_ties(values, valid, n_valid)
    explore = epsilon / n_valid
    share = (1.0 - epsilon) / ties
    for i in range(n_valid):
        a = valid[i]
        out[a] = explore + share if values[a] == best else explore


def boltzmann_policy(values: Any, valid: Any, n_valid: int, temperature: float,
                     out: Any) -> None:
    """pi(a|s) into ``out``: the softmax of Q(s, ·) / temperature over the valid actions."""
    clear(out)
    total = boltzmann_weights(values, valid, n_valid, temperature, out)
    # weights sit at out[0 .. n_valid): move each to its action's place, highest index first
    for i in range(n_valid - 1, -1, -1):
        w = out[i]
        out[i] = 0.0
        out[valid[i]] = w / total


def ucb_policy(values: Any, counts: Any, valid: Any, n_valid: int, total_steps: int, c: float,
               out: Any) -> None:
    """pi(a|s) into ``out``: uniform over the actions :func:`ucb` may pick."""
    clear(out)
    fresh = untried(counts, valid, n_valid)
    if fresh > 0:
        for i in range(n_valid):
            if counts[valid[i]] == 0:
                out[valid[i]] = 1.0 / fresh
        return
    for a in range(len(out)):
        out[a] = -math.inf  # invalid actions stay below every score
    ucb_scores(values, counts, valid, n_valid, total_steps, c, out)
    best, ties, _choice = argmax_ties(out, valid, n_valid)
    for a in range(len(out)):
        out[a] = 1.0 / ties if out[a] == best else 0.0


def epsilon_greedy_expectation(values: Any, valid: Any, n_valid: int, epsilon: float) -> float:
    """sum_a pi(a|s) Q(s, a) under epsilon-greedy, in one pass after the max (the same
    probabilities as :func:`epsilon_greedy_policy`, without filling them in)."""
    best, ties, _choice = argmax_ties(values, valid, n_valid)
    explore = epsilon / n_valid
    greedy_p = explore + (1.0 - epsilon) / ties
    acc = 0.0
    for i in range(n_valid):
        v = values[valid[i]]
        p = greedy_p if v == best else explore
        if p != 0.0:
            acc += p * v
    return acc


def expectation(values: Any, probs: Any, valid: Any, n_valid: int) -> float:
    """sum_a pi(a|s) Q(s, a) over the valid actions (Expected SARSA's bootstrap)."""
    acc = 0.0
    for i in range(n_valid):
        a = valid[i]
        if probs[a] != 0.0:
            acc += probs[a] * values[a]
    return acc


# -- the updates ---------------------------------------------------------------------


def step_size(alpha: float, adaptive: bool, updates_so_far: int) -> float:
    """alpha, or 1 / (1 + N(s,a)) when adaptive (the sample average)."""
    return 1.0 / (1.0 + updates_so_far) if adaptive else alpha


def td_update(old: float, target: float, alpha: float) -> float:
    """Q(s,a) + alpha [target - Q(s,a)]: the one update every rule makes."""
    return old + alpha * (target - old)


def td_target(reward: float, discount: float, bootstrap: float) -> float:
    """reward + discount * bootstrap (discount 0 once the episode terminated)."""
    return reward + discount * bootstrap


def double_q_pick(rng: Any) -> bool:
    """Double Q-learning's coin: True updates Q1 (evaluated by Q2), False the reverse."""
    return uniform(rng) < 0.5


def double_q_bootstrap(update_next: Any, evaluate_next: Any, valid: Any, n_valid: int,
                       rng: Any) -> tuple[int, float]:
    """Double Q-learning: A* = argmax_a Q_update(S', a) (ties at random), valued by the
    other table: returns (A*, Q_evaluate(S', A*))."""
    best = greedy(update_next, valid, n_valid, rng)
    return best, evaluate_next[best]


def n_step_return(rewards: Any, head: int, count: int, gamma: float) -> tuple[float, float]:
    """sum_{i<count} gamma^i R_i over the ring buffer ``rewards`` from ``head``, and
    gamma^count (the discount of the bootstrap): n-step SARSA's G before Q(S_n, A_n)."""
    size = len(rewards)
    g = 0.0
    discount = 1.0
    for i in range(count):
        g += discount * rewards[(head + i) % size]
        discount *= gamma
    return g, discount


def model_learn(nexts: Any, rewards: Any, ends: Any, tried: Any, order: Any, regs: Any,
                s: int, a: int, r: float, s2: int, term: bool, valid: Any, n_valid: int,
                every_action: bool) -> None:
    """Dyna's model learns that (s, a) led to (r, s2, term) (the latest outcome: the
    book's mazes are deterministic). A pair new to it joins ``order``, the list planning
    draws from; with ``every_action`` (Dyna-Q+) a state new to it brings every valid action
    along, the untried ones as a stay with reward 0. ``regs``: [pairs listed, real steps];
    ``tried``: the real step each pair was last tried at."""
    n_actions = nexts.shape[1]
    if nexts[s, a] == 0:  # (s' + 1 is kept: 0 means not in the model)
        if every_action:
            for i in range(n_valid):
                b = valid[i]
                k = regs[0]
                order[k // n_actions, k % n_actions] = s * n_actions + b
                regs[0] = k + 1
                nexts[s, b] = s + 1
        else:
            k = regs[0]
            order[k // n_actions, k % n_actions] = s * n_actions + a
            regs[0] = k + 1
    nexts[s, a] = s2 + 1
    rewards[s, a] = r
    ends[s, a] = 1 if term else 0
    regs[1] += 1
    tried[s, a] = regs[1]


def model_recall(nexts: Any, rewards: Any, ends: Any, tried: Any, order: Any, regs: Any,
                 kappa: float, rng: Any) -> tuple[int, int, float, int, bool]:
    """A pair for planning, uniformly from those the model lists, with its remembered
    outcome: (s, a, r, s2, term); Dyna-Q+'s ``kappa`` adds kappa sqrt(tau) to r, tau the
    real steps since the pair was last tried (all of them, for one never tried)."""
    n_actions = nexts.shape[1]
    k = below(rng, regs[0])
    pair = order[k // n_actions, k % n_actions]
    s = pair // n_actions
    a = pair % n_actions
    r = rewards[s, a]
    if kappa > 0.0:
        r += kappa * math.sqrt(float(regs[1] - tried[s, a]))
    return int(s), int(a), float(r), int(nexts[s, a] - 1), bool(ends[s, a] == 1)



def queue_push(queue: Any, s: int, a: int, priority: float, theta: float) -> bool:
    """Prioritized sweeping's queue takes (s, a) at ``priority`` if it is above ``theta``
    (a pair already queued keeps the larger of its two priorities); returns whether it
    did. ``queue`` holds each pair's priority, 0 where it is not queued."""
    if not priority > theta:
        return False
    if priority > queue[s, a]:
        queue[s, a] = priority
    return True


def queue_pop(queue: Any) -> tuple[int, int]:
    """The queued pair of the highest priority (the first in state, then action order
    among equals), taken off the queue; (-1, -1) when it is empty."""
    best_s = -1
    best_a = -1
    top = 0.0
    for x in range(queue.shape[0]):
        for y in range(queue.shape[1]):
            if queue[x, y] > top:
                top = queue[x, y]
                best_s = x
                best_a = y
    if best_s >= 0:
        queue[best_s, best_a] = 0.0
    return best_s, best_a


def model_before(nexts: Any, s: int, after_s: int, after_a: int) -> tuple[int, int]:
    """The next pair after (after_s, after_a), in state then action order, that the model
    says leads to ``s`` ((-1, -1) when there is none; start from (0, -1))."""
    x = after_s
    y = after_a + 1
    while x < nexts.shape[0]:
        while y < nexts.shape[1]:
            if nexts[x, y] == s + 1:
                return x, y
            y += 1
        y = 0
        x += 1
    return -1, -1
