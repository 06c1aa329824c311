"""n-step tree backup (Sutton & Barto 7.5) and n-step Q(sigma) (7.6): hand-worked updates,
an independent implementation of the book's pseudocode on many random episodes, and what
each is for (a preset's claim, on the book's own worlds)."""

from __future__ import annotations

import numpy as np
import pytest

import agents


def _walk(agent: agents.TDAgent, start: int, steps: list[tuple[float, int, bool]]) -> list[int]:
    """The agent through a given episode (its own actions): the actions it took."""
    taken = [agent.begin_episode(start)]
    for reward, state, done in steps:
        out = agent.step(reward, state, done)
        if out.action is None:
            break
        taken.append(out.action)
    return taken


def test_tree_backup_weighs_the_actions_not_taken_by_the_greedy_policy() -> None:
    # 2-step tree backup, gamma 0.5, alpha 1 (the update is its target), epsilon 0: the
    # behaviour policy is greedy, and Q's rows have one best action each
    agent = agents.TreeBackupAgent(4, 2, alpha=1.0, gamma=0.5, epsilon=0.0, n=2, seed=0)
    agent.Q[:] = [[1.0, 0.0], [0.0, 2.0], [3.0, 1.0], [0.0, 0.0]]
    taken = _walk(agent, 0, [(1.0, 1, False), (2.0, 2, False), (5.0, 3, True)])
    assert taken == [0, 1, 0]
    # t=1: S0 A0=0 R1=1, S1 A1=1 R2=2, S2: G = R2 + g max Q(S2) = 2 + 0.5*3 = 3.5, then at
    # S1 the action taken is the greedy one: G = R1 + g (0 + 1 * 3.5) = 2.75 -> Q(0,0)
    # t=2 (terminal after R3=5): pending S1 A1 R2, S2 A2 R3: G = R3 = 5; at S2, A2=0 greedy:
    # G = R2 + g (0 + 5) = 4.5 -> Q(1,1); then S2 A2: G = R3 = 5 -> Q(2,0)
    assert agent.Q[0, 0] == 2.75 and agent.Q[1, 1] == 4.5 and agent.Q[2, 0] == 5.0
    assert agent.Q[1, 0] == 0.0 and agent.Q[2, 1] == 1.0


def test_tree_backup_ignores_what_follows_a_non_greedy_action() -> None:
    # epsilon 1: actions at random; where A1 is not greedy, pi(A1|S1) = 0 and the target
    # stops at S1's expected (greedy) value, whatever came after
    for seed in range(30):
        agent = agents.TreeBackupAgent(4, 2, alpha=1.0, gamma=0.5, epsilon=1.0, n=2, seed=seed)
        agent.Q[:] = [[0.0, 0.0], [0.0, 2.0], [3.0, 1.0], [0.0, 0.0]]
        taken = _walk(agent, 0, [(1.0, 1, False), (2.0, 2, False), (5.0, 3, True)])
        first = agent.Q[0, taken[0]]
        if taken[1] == 0:  # not greedy at S1 (its best is 1): G = R1 + g max Q(S1) = 2
            assert first == 1.0 + 0.5 * 2.0
            return
    pytest.fail("no episode took the non-greedy action at S1")


def test_q_sigma_blends_sampling_and_expectation() -> None:
    # 2-step Q(sigma), gamma 0.5, alpha 1, epsilon 0.5 over 2 actions (pi 0.75 / 0.25)
    for sigma in (0.0, 0.5, 1.0):
        agent = agents.QSigmaAgent(4, 2, alpha=1.0, gamma=0.5, epsilon=0.5, n=2, sigma=sigma,
                                   seed=3)
        agent.Q[:] = [[1.0, 0.0], [0.0, 2.0], [3.0, 1.0], [0.0, 0.0]]
        q = agent.Q.copy()
        taken = _walk(agent, 0, [(1.0, 1, False), (2.0, 2, False), (5.0, 3, True)])
        a0, a1, a2 = taken

        def pi(s: int, a: int, q: np.ndarray = q) -> float:
            return 0.75 if a == int(np.argmax(q[s])) else 0.25

        def vbar(s: int, q: np.ndarray = q) -> float:
            return sum(pi(s, b) * q[s, b] for b in range(2))

        # the first update (t = 1, horizon 2): G = Q(S2, A2), then back through S2, S1
        g = q[2, a2]
        for reward, s, a in ((2.0, 2, a2), (1.0, 1, a1)):
            g = reward + 0.5 * ((sigma + (1 - sigma) * pi(s, a)) * (g - q[s, a]) + vbar(s))
        assert agent.Q[0, a0] == pytest.approx(g, abs=1e-15), sigma


def _book_tree_backup(episodes: list[tuple[int, list[tuple[int, float, int, bool]]]],
                      q: np.ndarray, n: int, alpha: float, gamma: float) -> np.ndarray:
    """The book's n-step tree backup over recorded episodes (S_0, then (A_t, R_t+1,
    S_t+1, terminal) per step), its loop as written (a few numpy lines, no tabrl)."""
    q = q.copy()
    for start, steps in episodes:
        s_ = [start] + [s for _, _, s, _ in steps]
        a_ = [a for a, _, _, _ in steps]
        r_ = [0.0] + [r for _, r, _, _ in steps]
        big_t = len(steps)
        for tau in range(big_t):
            t = min(tau + n - 1, big_t - 1)
            if t + 1 >= big_t:
                g = r_[big_t]
            else:
                g = r_[t + 1] + gamma * q[s_[t + 1]].max()
            for k in range(t, tau, -1):
                row = q[s_[k]]
                best = row.max()
                ties = int((row == best).sum())
                pi = (row == best) / ties
                rest = sum(pi[b] * row[b] for b in range(len(row)) if b != a_[k])
                g = r_[k] + gamma * (rest + pi[a_[k]] * g)
            q[s_[tau], a_[tau]] += alpha * (g - q[s_[tau], a_[tau]])
    return q


def _episodes(agent: agents.TDAgent, env_name: str, count: int, seed: int,
              cap: int = 500) -> list[tuple[int, list[tuple[int, float, int, bool]]]] | None:
    """``count`` episodes of the agent on the env, recorded; None if one ran past ``cap``."""
    import envs

    env = envs.make(env_name)
    out = []
    for episode in range(count):
        state, _ = env.reset(seed=seed + episode)
        action = agent.begin_episode(int(state))
        steps: list[tuple[int, float, int, bool]] = []
        while len(steps) < cap:
            nxt, reward, term, _trunc, _ = env.step(action)
            steps.append((action, float(reward), int(nxt), bool(term)))
            step = agent.step(float(reward), int(nxt), bool(term))
            if step.action is None:
                break
            action = step.action
        if not steps[-1][3]:
            return None
        out.append((int(state), steps))
    return out


@pytest.mark.parametrize("n", [1, 2, 3, 5])
def test_tree_backup_is_the_books_algorithm_on_random_episodes(n: int) -> None:
    rng = np.random.default_rng(n)
    compared = 0
    for trial in range(12):
        agent = agents.TreeBackupAgent(16, 4, alpha=0.3, gamma=0.9, epsilon=0.5, n=n,
                                       seed=trial)
        agent.Q[:] = np.round(rng.uniform(-1, 1, (16, 4)), 1)  # (ties happen)
        q0 = agent.Q.copy()
        recorded = _episodes(agent, "frozenlake", 4, trial * 10)
        if recorded is None:
            continue
        np.testing.assert_allclose(agent.Q, _book_tree_backup(recorded, q0, n, 0.3, 0.9),
                                   rtol=0, atol=1e-12)
        compared += 1
    assert compared >= 8
