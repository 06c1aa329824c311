"""Each update rule equals its formula, on numbers worked by hand."""

import numpy as np
import pytest

import agents
from agents import (
    DoubleQLearningAgent,
    EpsilonGreedy,
    ExpectedSARSAAgent,
    NStepSARSAAgent,
    QLearningAgent,
    SARSAAgent,
)


def test_q_learning_update() -> None:
    agent = QLearningAgent(3, 2, alpha=0.5, gamma=0.9, seed=0)
    agent.Q[1] = [2.0, 5.0]
    td = agent.update(0, 1, -1.0, 1, False)
    # target = -1 + 0.9 * max(2, 5) = 3.5; Q = 0 + 0.5 * 3.5
    assert td == pytest.approx(3.5)
    assert agent.Q[0, 1] == pytest.approx(1.75)
    agent.update(0, 1, 10.0, 1, True)  # terminal: target is the reward alone
    assert agent.Q[0, 1] == pytest.approx(1.75 + 0.5 * (10.0 - 1.75))


def test_sarsa_update_uses_the_next_action() -> None:
    agent = SARSAAgent(3, 2, alpha=0.5, gamma=0.9, seed=0)
    agent.Q[1] = [2.0, 5.0]
    agent.update(0, 1, -1.0, 1, 0, False)
    # target = -1 + 0.9 * Q(1, 0) = 0.8
    assert agent.Q[0, 1] == pytest.approx(0.4)


def test_expected_sarsa_matches_the_chapter_example() -> None:
    agent = ExpectedSARSAAgent(2, 4, alpha=1.0, gamma=1.0, epsilon=0.1, seed=0)
    agent.Q[:] = [[1.0, 2.0, 1.5, 0.5], [0.8, 1.2, 0.9, 1.5]]
    # (0.1 / 4) * 4.4 + 0.9 * 1.5 = 0.11 + 1.35
    assert agent.expected_value(1) == pytest.approx(1.46)
    agent.update(0, 0, 1.0, 1, False)
    assert agent.Q[0, 0] == pytest.approx(2.46)


def test_expected_sarsa_with_boltzmann_averages_the_softmax() -> None:
    strategy = agents.BoltzmannExploration(temperature=1.0)
    agent = ExpectedSARSAAgent(2, 2, alpha=1.0, gamma=1.0, exploration=strategy, seed=0)
    agent.Q[1] = [0.0, np.log(3.0)]  # softmax weights 1 : 3
    assert agent.expected_value(1) == pytest.approx(0.75 * np.log(3.0))


def test_double_q_updates_one_table_with_the_others_value() -> None:
    seen = set()
    for seed in range(20):
        agent = DoubleQLearningAgent(2, 2, alpha=0.5, gamma=1.0, seed=seed)
        agent.Q1[1] = [1.0, 3.0]
        agent.Q2[1] = [4.0, 2.0]
        agent.record_updates = True
        agent.update(0, 0, 0.0, 1, False)
        (record,) = agent.last_updates
        seen.add(record.table)
        if record.table == 1:
            # Q1's argmax at s'=1 is action 1; Q2 values it at 2
            assert (record.next_action, record.bootstrap) == (1, 2.0)
            assert agent.Q1[0, 0] == pytest.approx(1.0) and agent.Q2[0, 0] == 0.0
        else:
            # Q2's argmax is action 0; Q1 values it at 1
            assert (record.next_action, record.bootstrap) == (0, 1.0)
            assert agent.Q2[0, 0] == pytest.approx(0.5) and agent.Q1[0, 0] == 0.0
        np.testing.assert_allclose(agent.Q, (agent.Q1 + agent.Q2) / 2)
    assert seen == {1, 2}


def _greedy_agent(cls: type, **kwargs: object) -> agents.TDAgent:
    return cls(4, 2, alpha=1.0, gamma=0.5, epsilon=0.0, seed=0, **kwargs)


def test_n_step_sarsa_sums_n_rewards_and_flushes_at_the_end() -> None:
    agent = _greedy_agent(NStepSARSAAgent, n=2)
    # make action 0 the unique greedy choice everywhere, with Q(2, 0) = 4
    agent.Q[:, 1] = -10.0
    agent.Q[2, 0] = 4.0
    assert agent.begin_episode(0) == 0
    first = agent.step(1.0, 1, False)
    assert first.action == 0 and first.updates == ()  # still waiting for n rewards
    second = agent.step(2.0, 2, False)
    (u,) = second.updates
    # G = 1 + 0.5 * 2 + 0.5**2 * Q(2, 0) = 3
    assert (u.state, u.reward, u.discount, u.bootstrap) == (0, 2.0, 0.25, 4.0)
    assert agent.Q[0, 0] == pytest.approx(3.0)
    last = agent.step(3.0, 3, True)
    assert last.action is None
    assert [x.state for x in last.updates] == [1, 2]
    assert agent.Q[1, 0] == pytest.approx(2.0 + 0.5 * 3.0)  # no bootstrap on termination
    assert agent.Q[2, 0] == pytest.approx(3.0)


def test_truncation_bootstraps_and_termination_does_not() -> None:
    for truncated, expected in ((True, -1.0 + 0.9 * 5.0), (False, -1.0)):
        agent = _greedy_agent(QLearningAgent)
        agent.gamma = 0.9
        agent.Q[1] = [5.0, 0.0]
        agent.begin_episode(0)
        out = agent.step(-1.0, 1, terminated=not truncated, truncated=truncated)
        assert out.action is None
        (u,) = out.updates
        assert u.target == pytest.approx(expected)


def test_adaptive_alpha_averages_the_samples() -> None:
    agent = QLearningAgent(1, 1, alpha="adaptive", seed=0)
    for reward in (3.0, 6.0, 9.0):
        agent.update(0, 0, reward, 0, True)
    # alpha = 1, 1/2, 1/3: the running mean of 3, 6, 9
    assert agent.Q[0, 0] == pytest.approx(6.0)
    assert agent.visit_counts[0, 0] == 3


def test_update_record_carries_the_arithmetic() -> None:
    agent = QLearningAgent(48, 4, alpha=0.5, gamma=1.0, epsilon=0.0, seed=0)
    agent.Q[24] = [-12.3, -14.0, -15.0, -13.0]
    agent.Q[36] = [-1.0, -2.0, -3.0, -4.0]
    agent.begin_episode(36)
    (u,) = agent.step(-1.0, 24, False).updates
    assert (u.state, u.action, u.kind, u.next_state) == (36, 0, "max", 24)
    assert u.bootstrap == pytest.approx(-12.3)
    assert u.target == pytest.approx(-13.3)
    assert u.td_error == pytest.approx(-12.3)
    assert u.new_value == pytest.approx(-1.0 + 0.5 * -12.3)


def test_n_step_with_n_1_is_sarsa() -> None:
    import envs

    env = envs.make("cliff")
    for seed in range(3):
        sarsa = SARSAAgent(48, 4, alpha=0.5, gamma=1.0, epsilon=0.1)
        nstep = NStepSARSAAgent(48, 4, alpha=0.5, gamma=1.0, epsilon=0.1, n=1)
        a = agents.train(env, sarsa, 60, seed=seed)
        b = agents.train(env, nstep, 60, seed=seed)
        np.testing.assert_array_equal(sarsa.Q, nstep.Q)
        np.testing.assert_array_equal(a.returns, b.returns)


def test_masked_actions_never_chosen_nor_maxed() -> None:
    agent = QLearningAgent(2, 3, alpha=1.0, gamma=1.0, epsilon=1.0, seed=0)
    agent.Q[1] = [0.0, 1.0, 100.0]
    mask = np.array([1, 1, 0])
    for _ in range(200):
        assert agent.select_action(0, mask) != 2
    agent.begin_episode(0, mask)
    (u,) = agent.step(0.0, 1, False, action_mask=mask).updates
    assert u.bootstrap == 1.0


def test_epsilon_greedy_decays_per_episode_with_the_chapter_arguments() -> None:
    agent = QLearningAgent(4, 2, epsilon=1.0, epsilon_decay=0.5, epsilon_min=0.2, seed=0)
    values = []
    for _ in range(4):
        agent.decay_epsilon()
        values.append(agent.epsilon)
    assert values == pytest.approx([0.5, 0.25, 0.2, 0.2])
    assert isinstance(agent.exploration, EpsilonGreedy)
