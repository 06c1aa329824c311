"""The batch engine agrees with the reference agents, and is reproducible."""

from __future__ import annotations

import numpy as np
import pytest

import agents
import envs
from agents.batch import run_batch

RUNS = 100


def _reference(env_name: str, name: str, episodes: int, env_kwargs: dict | None = None,
               **params: object) -> np.ndarray:
    env = envs.make(env_name, **(env_kwargs or {}))
    n_s, n_a = env.observation_space.n, env.action_space.n
    out = []
    for seed in range(RUNS):
        agent = agents.make_agent(name, n_s, n_a, **params)
        out.append(agents.train(env, agent, episodes, seed=1000 + seed).returns)
    return np.array(out)


def _batch(env_name: str, name: str, episodes: int, env_kwargs: dict | None = None,
           **params: object) -> np.ndarray:
    env = envs.make(env_name, **(env_kwargs or {}))
    return run_batch(env, name, runs=RUNS, episodes=episodes, seed=7, **params).returns


def _agree(a: np.ndarray, b: np.ndarray, blocks: int) -> None:
    """Block means of the two curves agree within their (4 sigma) confidence intervals."""
    for ra, rb in zip(np.array_split(a, blocks, axis=1), np.array_split(b, blocks, axis=1),
                      strict=True):
        ma, mb = ra.mean(axis=1), rb.mean(axis=1)  # per run
        se = np.sqrt(ma.var(ddof=1) / len(ma) + mb.var(ddof=1) / len(mb))
        assert abs(ma.mean() - mb.mean()) <= 4 * se + 1e-9, (ma.mean(), mb.mean(), se)


@pytest.mark.parametrize("name", agents.agent_names())
def test_cliff_curves_agree_with_the_reference_agents(name: str) -> None:
    params = {"alpha": 0.5, "gamma": 1.0, "epsilon": 0.1}
    _agree(_reference("cliff", name, 60, **params), _batch("cliff", name, 60, **params), 6)


@pytest.mark.parametrize(
    ("env_name", "env_kwargs", "name", "params", "episodes"),
    [
        # stochastic transitions, a time limit, Boltzmann with a decaying temperature
        ("frozenlake", {}, "q-learning",
         {"alpha": 0.2, "gamma": 0.95, "exploration": "boltzmann", "temperature": 0.5,
          "schedule": agents.ExponentialSchedule(0.5, 0.05, 0.99)}, 300),
        # UCB and Expected SARSA's expectation under it
        ("frozenlake", {"is_slippery": False}, "expected-sarsa",
         {"alpha": 0.5, "gamma": 0.9, "exploration": "ucb", "c": 0.5}, 100),
        ("cliff", {}, "sarsa", {"alpha": 0.5, "gamma": 1.0, "exploration": "ucb", "c": 1.0}, 40),
        # adaptive alpha and n-step returns on the windy grid
        ("windy", {}, "sarsa", {"alpha": "adaptive", "gamma": 1.0, "epsilon": 0.1}, 60),
        ("windy-stochastic", {}, "n-step-sarsa", {"alpha": 0.3, "gamma": 1.0, "n": 3}, 60),
        # optimistic initial values and a linear epsilon schedule
        ("cliff", {}, "q-learning",
         {"alpha": 0.5, "gamma": 1.0, "init_value": 5.0,
          "schedule": agents.LinearSchedule(0.3, 0.0, 0.005)}, 60),
        # masks, Gaussian rewards, Double Q-learning
        ("maxbias", {}, "double-q", {"alpha": 0.1, "gamma": 1.0, "epsilon": 0.1}, 100),
        ("maxbias", {}, "q-learning", {"alpha": 0.1, "gamma": 1.0, "epsilon": 0.1}, 100),
        # Taxi: 500 states, a random start, its action mask
        ("taxi", {}, "q-learning", {"alpha": 0.5, "gamma": 0.99, "epsilon": 0.1}, 60),
    ],
)
def test_features_agree_with_the_reference(env_name: str, env_kwargs: dict, name: str,
                                           params: dict, episodes: int) -> None:
    ref = _reference(env_name, name, episodes, env_kwargs, **params)
    bat = _batch(env_name, name, episodes, env_kwargs, **params)
    _agree(ref, bat, 5)


def test_maxbias_left_fraction_matches_between_engines() -> None:
    env = envs.make("maxbias")
    for name in ("q-learning", "double-q"):
        result = run_batch(env, name, runs=2000, episodes=100, seed=1, alpha=0.1, gamma=1.0,
                           epsilon=0.1)
        left = (result.lengths == 2).mean(axis=0)
        ref = []
        for seed in range(300):
            agent = agents.make_agent(name, 3, 10, alpha=0.1, gamma=1.0, epsilon=0.1)
            ref.append(agents.train(env, agent, 100, seed=seed).lengths == 2)
        ref_left = np.mean(ref, axis=0)
        assert abs(left[:30].mean() - ref_left[:30].mean()) < 0.05
        assert abs(left[-30:].mean() - ref_left[-30:].mean()) < 0.05


def test_same_seed_same_numbers_whatever_the_chunking_and_threads() -> None:
    import numba

    env = envs.make("windy-stochastic")
    kwargs = {"runs": 40, "episodes": 30, "alpha": 0.5, "gamma": 1.0, "epsilon": 0.1}
    a = run_batch(env, "sarsa", seed=3, **kwargs)
    b = run_batch(env, "sarsa", seed=3, chunk_runs=7, **kwargs)
    threads = numba.get_num_threads()
    numba.set_num_threads(1)
    try:
        c = run_batch(env, "sarsa", seed=3, **kwargs)
    finally:
        numba.set_num_threads(threads)
    for other in (b, c):
        np.testing.assert_array_equal(a.returns, other.returns)
        np.testing.assert_array_equal(a.lengths, other.lengths)
        np.testing.assert_array_equal(a.greedy_returns, other.greedy_returns)
    d = run_batch(env, "sarsa", seed=4, **kwargs)
    assert not np.array_equal(a.returns, d.returns)


def test_results_shapes_tables_successes_and_greedy_returns() -> None:
    env = envs.make("cliff")
    goal = np.zeros(48, dtype=bool)
    goal[47] = True
    result = run_batch(env, "q-learning", runs=20, episodes=300, seed=0, alpha=0.5,
                       gamma=1.0, epsilon=0.1, return_q=True, goal_states=goal)
    assert result.returns.shape == result.lengths.shape == (20, 300)
    assert result.q is not None and result.q.shape == (20, 48, 4)
    assert result.successes.all()  # every Cliff Walking episode ends at the goal
    np.testing.assert_array_equal(result.greedy_returns, -13.0)  # the cliff edge path
    q_star, _ = agents.value_iteration(env, 1.0)
    assert np.abs(result.q[:, 36, 0] - q_star[36, 0]).max() < 0.5  # Q(start, up) heads for Q*
    progress = []
    run_batch(env, "sarsa", runs=10, episodes=5, chunk_runs=4, progress=progress.append)
    assert progress == [4, 8, 10]


def test_batch_refuses_what_it_cannot_run() -> None:
    with pytest.raises(ValueError, match="full transition model"):
        run_batch(envs.make("taxi", fickle_passenger=True), "q-learning", runs=2, episodes=2)
    with pytest.raises(ValueError, match="runs must be an integer >= 1"):
        run_batch(envs.make("cliff"), "q-learning", runs=0, episodes=2)
    with pytest.raises(ValueError, match="states"):
        run_batch(envs.make("cliff"), agents.QLearningAgent(16, 4), runs=2, episodes=2)


@pytest.mark.parametrize("name", agents.agent_names())
def test_advance_trains_the_agent_itself_like_the_reference(name: str) -> None:
    from agents.batch import advance

    env = envs.make("cliff")
    params = {"alpha": 0.5, "gamma": 1.0, "epsilon": 0.1}
    ref = _reference("cliff", name, 60, **params)
    ours = []
    for seed in range(RUNS):
        agent = agents.make_agent(name, 48, 4, **params)
        first = advance(env, agent, 20, seed=seed)  # in two calls: the state carries on
        second = advance(env, agent, 40, seed=10_000 + seed)
        ours.append(np.concatenate([first.returns[0], second.returns[0]]))
        assert agent.episodes_done == 60
        assert agent.visit_counts.sum() == first.updates + second.updates
    _agree(ref, np.array(ours), 6)


def test_advance_carries_schedules_counts_and_double_tables() -> None:
    from agents.batch import advance

    env = envs.make("cliff")
    agent = agents.DoubleQLearningAgent(48, 4, alpha=0.5, gamma=1.0, epsilon=1.0,
                                        epsilon_decay=0.99, epsilon_min=0.05)
    advance(env, agent, 300, seed=0)
    assert agent.epsilon == pytest.approx(max(0.05, 0.99**300))
    assert agent.Q1.any() and agent.Q2.any() and not np.array_equal(agent.Q1, agent.Q2)
    assert agents.greedy_path(agent.Q, envs.transition_model(env))[-1] == 47
    ucb = agents.SARSAAgent(48, 4, alpha=0.5, gamma=1.0, exploration=agents.UCBExploration(1.0))
    result = advance(env, ucb, 30, seed=1)
    # SARSA chooses once at the start and once after every step but the last of an episode
    assert ucb.action_counts.sum() == ucb.total_steps == result.updates
    # the reference agent goes on stepping from where the engine left it
    more = agents.train(env, ucb, 5, seed=2)
    assert ucb.episodes_done == 35 and more.returns.shape == (5,)
