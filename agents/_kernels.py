"""Compiled loops for the batch engine (numba; imported only when a batch runs).

One run is one agent learning from scratch on the transition model; ``run_batch`` runs R
of them in parallel (numba's prange over runs). Each run draws from its own xorshift64*
generator, seeded from a numpy SeedSequence by the caller, so the same seeds give the
same numbers whatever the thread count. The update rules are the ones in qlearning.py,
sarsa.py, expected_sarsa.py, double_q.py and nstep_sarsa.py, written again for speed:
tests/test_batch.py checks them against those reference agents.
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit, prange

Q_LEARNING, SARSA, EXPECTED_SARSA, DOUBLE_Q, N_STEP_SARSA = 0, 1, 2, 3, 4
EPSILON_GREEDY, BOLTZMANN, UCB = 0, 1, 2

_MULT = np.uint64(2685821657736338717)
_TO_UNIT = 1.0 / 9007199254740992.0  # 2**-53


@njit(inline="always")
def _uniform(rng: np.ndarray) -> float:
    """xorshift64*: the next number in [0, 1)."""
    x = rng[0]
    x ^= x >> np.uint64(12)
    x ^= x << np.uint64(25)
    x ^= x >> np.uint64(27)
    rng[0] = x
    return float((x * _MULT) >> np.uint64(11)) * _TO_UNIT


@njit(inline="always")
def _below(rng: np.ndarray, n: int) -> int:
    k = int(_uniform(rng) * n)
    return k if k < n else n - 1


@njit(inline="always")
def _normal(rng: np.ndarray) -> float:
    u1 = 1.0 - _uniform(rng)
    u2 = _uniform(rng)
    return math.sqrt(-2.0 * math.log(u1)) * math.cos(2.0 * math.pi * u2)


@njit(inline="always")
def _value(q1: np.ndarray, q2: np.ndarray, double: bool, s: int, a: int) -> float:
    return q1[s, a] + q2[s, a] if double else q1[s, a]


@njit(inline="always")
def _greedy(q1: np.ndarray, q2: np.ndarray, double: bool, valid: np.ndarray, s: int,
            rng: np.ndarray) -> int:
    """argmax over valid actions, ties broken uniformly."""
    n_actions = q1.shape[1]
    best = -np.inf
    count = 0
    choice = 0
    for a in range(n_actions):
        if valid[s, a]:
            v = _value(q1, q2, double, s, a)
            if v > best:
                best = v
                count = 1
                choice = a
            elif v == best:
                count += 1
    if count > 1:
        k = _below(rng, count)
        for a in range(n_actions):
            if valid[s, a] and _value(q1, q2, double, s, a) == best:
                if k == 0:
                    return a
                k -= 1
    return choice


@njit(inline="always")
def _max_valid(q: np.ndarray, valid: np.ndarray, s: int) -> float:
    best = -np.inf
    for a in range(q.shape[1]):
        if valid[s, a] and q[s, a] > best:
            best = q[s, a]
    return best


@njit(inline="always")
def _random_valid(valid: np.ndarray, n_valid: np.ndarray, s: int, rng: np.ndarray) -> int:
    k = _below(rng, n_valid[s])
    for a in range(valid.shape[1]):
        if valid[s, a]:
            if k == 0:
                return a
            k -= 1
    return 0


@njit
def _ucb_scores(q1: np.ndarray, q2: np.ndarray, double: bool, valid: np.ndarray, s: int,
                counts: np.ndarray, total: int, c: float, scores: np.ndarray) -> int:
    """Fill ``scores`` (−inf where not a candidate); returns how many actions are untried."""
    n_actions = q1.shape[1]
    untried = 0
    for a in range(n_actions):
        if valid[s, a] and counts[s, a] == 0:
            untried += 1
    log_t = math.log(max(total, 1))
    for a in range(n_actions):
        if not valid[s, a]:
            scores[a] = -np.inf
        elif untried > 0:
            scores[a] = 0.0 if counts[s, a] == 0 else -np.inf
        else:
            scores[a] = _value(q1, q2, double, s, a) + c * math.sqrt(log_t / counts[s, a])
    return untried


@njit
def _pick_best(scores: np.ndarray, rng: np.ndarray) -> int:
    best = -np.inf
    count = 0
    choice = 0
    for a in range(scores.shape[0]):
        if scores[a] > best:
            best = scores[a]
            count = 1
            choice = a
        elif scores[a] == best:
            count += 1
    if count > 1:
        k = _below(rng, count)
        for a in range(scores.shape[0]):
            if scores[a] == best:
                if k == 0:
                    return a
                k -= 1
    return choice


@njit(inline="always")
def _select(q1: np.ndarray, q2: np.ndarray, double: bool, valid: np.ndarray,
            n_valid: np.ndarray, s: int, kind: int, param: float, c: float,
            counts: np.ndarray, total: int, scores: np.ndarray, rng: np.ndarray) -> int:
    """The behaviour policy: epsilon-greedy, Boltzmann or UCB."""
    if kind == EPSILON_GREEDY:
        if _uniform(rng) < param:
            return _random_valid(valid, n_valid, s, rng)
        return _greedy(q1, q2, double, valid, s, rng)
    if kind == BOLTZMANN:
        best = -np.inf
        for a in range(q1.shape[1]):
            if valid[s, a]:
                best = max(best, _value(q1, q2, double, s, a))
        total_w = 0.0
        for a in range(q1.shape[1]):
            if valid[s, a]:
                scores[a] = math.exp((_value(q1, q2, double, s, a) - best) / param)
                total_w += scores[a]
            else:
                scores[a] = 0.0
        threshold = _uniform(rng) * total_w
        acc = 0.0
        last = 0
        for a in range(q1.shape[1]):
            if valid[s, a]:
                acc += scores[a]
                last = a
                if threshold < acc:
                    return a
        return last
    _ucb_scores(q1, q2, double, valid, s, counts, total, c, scores)
    return _pick_best(scores, rng)


@njit
def _expected(q: np.ndarray, valid: np.ndarray, n_valid: np.ndarray, s: int, kind: int,
              param: float, c: float, counts: np.ndarray, total: int,
              scores: np.ndarray) -> float:
    """sum_a pi(a|s) Q(s, a) under the behaviour policy."""
    n_actions = q.shape[1]
    if kind == EPSILON_GREEDY:
        best = -np.inf
        acc = 0.0
        for a in range(n_actions):
            if valid[s, a]:
                acc += q[s, a]
                best = max(best, q[s, a])
        return param / n_valid[s] * acc + (1.0 - param) * best
    if kind == BOLTZMANN:
        best = _max_valid(q, valid, s)
        num = 0.0
        den = 0.0
        for a in range(n_actions):
            if valid[s, a]:
                w = math.exp((q[s, a] - best) / param)
                num += w * q[s, a]
                den += w
        return num / den
    _ucb_scores(q, q, False, valid, s, counts, total, c, scores)
    best = -np.inf
    for a in range(n_actions):
        best = max(best, scores[a])
    acc = 0.0
    count = 0
    for a in range(n_actions):
        if scores[a] == best:
            acc += q[s, a]
            count += 1
    return acc / count


@njit(inline="always")
def _apply(q: np.ndarray, updates: np.ndarray, counting: bool, adaptive: bool, alpha: float,
           s: int, a: int, target: float) -> None:
    step = 1.0 / (1.0 + updates[s, a]) if adaptive else alpha
    q[s, a] += step * (target - q[s, a])
    if counting:
        updates[s, a] += 1


@njit
def _start(start_states: np.ndarray, start_cum: np.ndarray, rng: np.ndarray) -> int:
    if start_states.shape[0] == 1:
        return start_states[0]
    u = _uniform(rng)
    for i in range(start_cum.shape[0]):
        if u < start_cum[i]:
            return start_states[i]
    return start_states[start_states.shape[0] - 1]


@njit
def _run_one(run: int, algorithm: int, kind: int, params: np.ndarray, c: float, alpha: float,
             adaptive: bool, gamma: float, n: int, cum: np.ndarray, next_states: np.ndarray,
             rewards: np.ndarray, reward_std: np.ndarray, noisy: bool, terminals: np.ndarray,
             n_outcomes: np.ndarray, start_states: np.ndarray, start_cum: np.ndarray,
             limit: int, valid: np.ndarray, n_valid: np.ndarray, seeds: np.ndarray,
             q1_all: np.ndarray, q2_all: np.ndarray, updates_all: np.ndarray,
             counts_all: np.ndarray, totals: np.ndarray, count_updates: bool,
             returns: np.ndarray, lengths: np.ndarray, successes: np.ndarray, goal: np.ndarray,
             greedy: np.ndarray, eval_episodes: int, eval_limit: int, stop: np.ndarray) -> None:
    n_actions = q1_all.shape[2]
    double = algorithm == DOUBLE_Q
    ucb = kind == UCB
    q1 = q1_all[run]
    q2 = q2_all[run] if double else q1_all[run]
    rng = np.empty(1, dtype=np.uint64)
    rng[0] = seeds[run]
    counting = adaptive or count_updates
    updates = updates_all[run]
    counts = counts_all[run]
    scores = np.zeros(n_actions)
    buf_s = np.zeros(max(n, 1), dtype=np.int64)
    buf_a = np.zeros(max(n, 1), dtype=np.int64)
    buf_r = np.zeros(max(n, 1))
    total = totals[run]
    for episode in range(params.shape[0]):
        if stop[0]:
            return
        param = params[episode]
        s = _start(start_states, start_cum, rng)
        total += 1
        a = _select(q1, q2, double, valid, n_valid, s, kind, param, c, counts, total, scores, rng)
        if ucb:
            counts[s, a] += 1
        g = 0.0
        t = 0
        head = 0
        pending = 0
        s2 = s
        term = False
        while True:
            k = 0
            m = n_outcomes[s, a]
            if m > 1:
                u = _uniform(rng)
                while k < m - 1 and u >= cum[s, a, k]:
                    k += 1
            s2 = next_states[s, a, k]
            r = rewards[s, a, k]
            if noisy and reward_std[s, a, k] > 0.0:
                r += reward_std[s, a, k] * _normal(rng)
            term = terminals[s, a, k]
            t += 1
            g += r
            trunc = limit > 0 and t >= limit
            a2 = -1
            if algorithm == Q_LEARNING:
                if term:
                    _apply(q1, updates, counting, adaptive, alpha, s, a, r)
                else:
                    # one pass over Q(s', ·) gives the max for the target and, when s' != s
                    # and nothing ties, the greedy action the next selection would find
                    best = -np.inf
                    ties = 0
                    choice = 0
                    for b in range(n_actions):
                        if valid[s2, b]:
                            v = q1[s2, b]
                            if v > best:
                                best = v
                                ties = 1
                                choice = b
                            elif v == best:
                                ties += 1
                    _apply(q1, updates, counting, adaptive, alpha, s, a, r + gamma * best)
                    if kind == EPSILON_GREEDY and ties == 1 and s2 != s and not (term or trunc):
                        total += 1
                        a2 = _random_valid(valid, n_valid, s2, rng) if _uniform(rng) < param \
                            else choice
            elif algorithm == SARSA:
                if term:
                    _apply(q1, updates, counting, adaptive, alpha, s, a, r)
                else:
                    total += 1
                    a2 = _select(q1, q2, False, valid, n_valid, s2, kind, param, c, counts,
                                 total, scores, rng)
                    if ucb:
                        counts[s2, a2] += 1
                    _apply(q1, updates, counting, adaptive, alpha, s, a, r + gamma * q1[s2, a2])
            elif algorithm == EXPECTED_SARSA:
                if term:
                    target = r
                else:
                    target = r + gamma * _expected(q1, valid, n_valid, s2, kind, param, c,
                                                   counts, total + 1, scores)
                _apply(q1, updates, counting, adaptive, alpha, s, a, target)
            elif algorithm == DOUBLE_Q:
                if _uniform(rng) < 0.5:
                    upd, ev = q1, q2
                else:
                    upd, ev = q2, q1
                if term:
                    target = r
                else:
                    best = _greedy(upd, upd, False, valid, s2, rng)
                    target = r + gamma * ev[s2, best]
                _apply(upd, updates, counting, adaptive, alpha, s, a, target)
            else:  # n-step SARSA
                slot = (head + pending) % n
                buf_s[slot] = s
                buf_a[slot] = a
                buf_r[slot] = r
                pending += 1
                if not term:
                    total += 1
                    a2 = _select(q1, q2, False, valid, n_valid, s2, kind, param, c, counts,
                                 total, scores, rng)
                    if ucb:
                        counts[s2, a2] += 1
                while pending > 0 and (pending == n or term or trunc):
                    ret = 0.0
                    disc = 1.0
                    for i in range(pending):
                        ret += disc * buf_r[(head + i) % n]
                        disc *= gamma
                    if not term:
                        ret += disc * q1[s2, a2]
                    _apply(q1, updates, counting, adaptive, alpha, buf_s[head], buf_a[head], ret)
                    head = (head + 1) % n
                    pending -= 1
                    if not (term or trunc):
                        break
            if term or trunc:
                break
            if (t & 1023) == 0 and stop[0]:  # asked to stop (Ctrl-C), even mid-episode
                return
            if a2 < 0:
                total += 1
                a2 = _select(q1, q2, double, valid, n_valid, s2, kind, param, c, counts,
                             total, scores, rng)
                if ucb:
                    counts[s2, a2] += 1
            s = s2
            a = a2
        returns[run, episode] = g
        lengths[run, episode] = t
        successes[run, episode] = term and goal[s2]
    totals[run] = total
    # the greedy policy's return after training
    acc = 0.0
    for _ in range(eval_episodes):
        s = _start(start_states, start_cum, rng)
        g = 0.0
        for _t in range(eval_limit):
            a = _greedy(q1, q2, double, valid, s, rng)
            k = 0
            m = n_outcomes[s, a]
            if m > 1:
                u = _uniform(rng)
                while k < m - 1 and u >= cum[s, a, k]:
                    k += 1
            r = rewards[s, a, k]
            if noisy and reward_std[s, a, k] > 0.0:
                r += reward_std[s, a, k] * _normal(rng)
            g += r
            if terminals[s, a, k]:
                break
            s = next_states[s, a, k]
        acc += g
    greedy[run] = acc / max(eval_episodes, 1)


@njit(parallel=True, cache=True, nogil=True)
def run_batch(algorithm: int, kind: int, params: np.ndarray, c: float, alpha: float,
              adaptive: bool, gamma: float, n: int, cum: np.ndarray, next_states: np.ndarray,
              rewards: np.ndarray, reward_std: np.ndarray, noisy: bool, terminals: np.ndarray,
              n_outcomes: np.ndarray, start_states: np.ndarray, start_cum: np.ndarray,
              limit: int, valid: np.ndarray, n_valid: np.ndarray, seeds: np.ndarray,
              q1_all: np.ndarray, q2_all: np.ndarray, updates_all: np.ndarray,
              counts_all: np.ndarray, totals: np.ndarray, count_updates: bool,
              returns: np.ndarray, lengths: np.ndarray, successes: np.ndarray, goal: np.ndarray,
              greedy: np.ndarray, eval_episodes: int, eval_limit: int, stop: np.ndarray) -> None:
    """R runs in parallel, each from the tables, counts and step total passed in (which it
    leaves as it finishes them); results go into the arrays passed in. Releases the GIL.
    Setting ``stop[0]`` ends every run within about a thousand steps (results incomplete)."""
    for run in prange(seeds.shape[0]):
        _run_one(run, algorithm, kind, params, c, alpha, adaptive, gamma, n, cum, next_states,
                 rewards, reward_std, noisy, terminals, n_outcomes, start_states, start_cum,
                 limit, valid, n_valid, seeds, q1_all, q2_all, updates_all, counts_all, totals,
                 count_updates, returns, lengths, successes, goal, greedy, eval_episodes,
                 eval_limit, stop)
