"""Eligibility traces (Sutton & Barto chapter 12): updates worked by hand on tiny chains
for accumulating, replacing and dutch traces and for Watkins's cut, lambda 0 as one-step
SARSA to the bit, and the engine against the reference agents."""

from __future__ import annotations

import numpy as np
import pytest

import agents
import envs
from agents import QLambdaAgent, SarsaLambdaAgent, TrueOnlineSarsaAgent


def test_sarsa_lambda_passes_the_error_back_along_the_trace() -> None:
    # 0 -> 1 -> 2 (terminal, reward 1), one action; alpha 0.5, gamma 1, lambda 0.5
    agent = SarsaLambdaAgent(3, 1, alpha=0.5, gamma=1.0, lam=0.5, seed=0)
    agent.begin_episode(0)
    first = agent.step(0.0, 1, False).updates[0]
    assert first.td_error == 0.0 and agent.E[0, 0] == 0.5  # bumped to 1, decayed by 0.5
    last = agent.step(1.0, 2, True).updates[0]
    # delta = 1 - Q(1) = 1: Q(1) += 0.5 * 1 * 1, Q(0) += 0.5 * 1 * 0.5
    assert agent.Q[:, 0].tolist() == [0.25, 0.5, 0.0]
    assert (last.td_error, last.moved, last.largest) == (1.0, 2, 0.5)
    assert not agent.E.any()  # cleared as the episode ends


@pytest.mark.parametrize(("trace", "expected"), [("accumulating", 0.75), ("replacing", 0.5)])
def test_a_revisited_pair_accumulates_or_replaces_its_trace(trace: str, expected: float) -> None:
    # 0 -> 0 -> 1 (terminal, reward 1): the pair (0,0) taken twice
    agent = SarsaLambdaAgent(2, 1, alpha=0.5, gamma=1.0, lam=0.5, trace=trace, seed=0)
    agent.begin_episode(0)
    agent.step(0.0, 0, False)  # delta 0; e(0,0) = 1, decayed to 0.5
    agent.step(1.0, 1, True)  # e(0,0) = 0.5 + 1 (accumulating) or 1 (replacing); delta 1
    assert agent.Q[0, 0] == expected  # 0.5 * 1 * 1.5, or 0.5 * 1 * 1


def test_true_online_sarsa_keeps_dutch_traces_and_the_q_old_terms() -> None:
    agent = TrueOnlineSarsaAgent(2, 1, alpha=0.5, gamma=1.0, lam=0.5, seed=0)
    agent.begin_episode(0)
    agent.step(0.0, 0, False)  # delta 0, e(0,0) = 1
    agent.step(1.0, 1, True)
    # e <- 0.5 e = 0.5, then e(0,0) += 1 - alpha gamma lambda e_before = 1 - 0.25: 1.25;
    # delta = 1, Q - Q_old = 0: Q(0,0) = 0.5 * 1 * 1.25
    assert agent.Q[0, 0] == 0.625
    # a second episode on the chain 0 -> 1 -> 2 from Q = (0.25, 0.5): by hand, step one
    # delta 0.25, Q(0) += 0.5 (0.25 + 0.25 - 0) then -= 0.5 (0.25 - 0): 0.375, Q_old 0.5;
    # step two delta 0.5, e = (0.5, 1), alpha (0.5 + 0.5 - 0.5) = 0.25: (0.5, 0.75)
    chain = TrueOnlineSarsaAgent(3, 1, alpha=0.5, gamma=1.0, lam=0.5, seed=0)
    chain.Q[:2, 0] = [0.25, 0.5]
    chain.begin_episode(0)
    chain.step(0.0, 1, False)
    assert chain.Q[0, 0] == 0.375
    chain.step(1.0, 2, True)
    assert chain.Q[:2, 0].tolist() == [0.5, 0.75]


def test_watkins_cuts_the_traces_after_an_exploratory_action_and_only_then() -> None:
    seen = set()
    for seed in range(40):
        agent = QLambdaAgent(3, 2, alpha=0.5, gamma=1.0, lam=0.5, epsilon=1.0, seed=seed)
        agent.Q[1] = [1.0, -1.0]  # action 0 greedy in state 1
        a = agent.begin_episode(0)
        a2 = agent.step(0.0, 1, False).action
        # delta = 0 + max Q(1,.) - 0 = 1: Q(0,a) = 0.5; e(0,a) decays to 0.5, or is cut
        assert agent.Q[0, a] == 0.5
        assert agent.E[0, a] == (0.5 if a2 == 0 else 0.0)
        agent.step(0.0, 2, True)
        if a2 == 0:  # greedy: delta = 0 - 1, and (0,a) still has its trace
            assert agent.Q[1, 0] == 0.5 and agent.Q[0, a] == 0.25
        else:  # exploratory: delta = 0 - (-1), the earlier pair's trace was cut
            assert agent.Q[1, 1] == -0.5 and agent.Q[0, a] == 0.5
        seen.add(a2)
    assert seen == {0, 1}


def test_watkins_asks_whether_the_next_action_is_greedy_before_the_update_moves_it() -> None:
    # a step from state 1 back to itself: A' = 0 ties for the max of Q(1,.) = [1, -1] when
    # it is chosen; the update then moves Q(1,0) (its own trace is 1) to 1.5. A' was
    # greedy, so the trace decays by gamma lambda = 0.5 (asked after the update, Q(1,0)
    # 1.5 is no longer the max found before it, and the trace was cut)
    agent = QLambdaAgent(3, 2, alpha=0.5, gamma=1.0, lam=0.5, epsilon=0.0, seed=0)
    agent.Q[1] = [1.0, -1.0]
    assert agent.begin_episode(1) == 0
    out = agent.step(1.0, 1, False)  # delta = 1 + 1 - 1 = 1: Q(1,0) = 1 + 0.5 * 1 * 1
    assert out.action == 0 and agent.Q[1, 0] == 1.5
    assert agent.E[1, 0] == 0.5


@pytest.mark.parametrize("exploration", ["epsilon", "boltzmann", "ucb"])
def test_lambda_0_is_one_step_sarsa_to_the_bit(exploration: str) -> None:
    env = envs.make("cliff")
    params = {"alpha": 0.5, "gamma": 1.0, "epsilon": 0.1, "exploration": exploration}
    ours = agents.make_agent("sarsa-lambda", 48, 4, lam=0.0, **params)
    ref = agents.make_agent("sarsa", 48, 4, **params)
    a, b = agents.train(env, ours, 40, seed=2), agents.train(env, ref, 40, seed=2)
    np.testing.assert_array_equal(a.returns, b.returns)
    np.testing.assert_array_equal(ours.Q, ref.Q)
    model = envs.transition_model(env)
    batch = agents.run_batch(model, "sarsa-lambda", runs=3, episodes=40, seed=2, lam=0.0,
                             **params)
    sarsa = agents.run_batch(model, "sarsa", runs=3, episodes=40, seed=2, **params)
    np.testing.assert_array_equal(batch.returns, sarsa.returns)


@pytest.mark.parametrize(("name", "trace", "env_name"), [
    ("sarsa-lambda", "accumulating", "cliff"),
    ("sarsa-lambda", "replacing", "windy"),
    ("q-lambda", "accumulating", "taxi"),  # masked actions: the max over the valid ones
    ("q-lambda", "replacing", "frozenlake"),
    ("true-online-sarsa", "accumulating", "cliff"),
])
def test_the_engine_runs_the_traces_as_the_reference_agent(name: str, trace: str,
                                                           env_name: str) -> None:
    env = envs.make(env_name)
    model = envs.transition_model(env)
    params = {"alpha": 0.3, "gamma": 0.95, "epsilon": 0.1, "lam": 0.8, "trace": trace}
    batch = agents.run_batch(model, name, runs=2, episodes=30, seed=7, return_q=True,
                             max_steps=3000, **params)
    for r in range(2):
        agent = agents.make_agent(name, model.n_states, model.n_actions, **params)
        ref = agents.train(envs.make(env_name), agent, 30, seed=agents.run_seed(7, r),
                           max_steps=3000)
        np.testing.assert_array_equal(batch.returns[r], ref.returns)
        assert batch.q is not None
        np.testing.assert_array_equal(batch.q[r], agent.Q)


def test_traces_refuse_adaptive_alpha_and_a_bad_lambda() -> None:
    with pytest.raises(ValueError, match="fixed alpha"):
        SarsaLambdaAgent(3, 2, alpha="adaptive")
    with pytest.raises(ValueError, match="lambda"):
        SarsaLambdaAgent(3, 2, lam=1.5)
    with pytest.raises(ValueError, match="trace"):
        QLambdaAgent(3, 2, trace="dutch")
