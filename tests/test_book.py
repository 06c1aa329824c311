"""Sutton & Barto chapter 6 and the chapter's own claims, averaged over seeds."""

import numpy as np

import agents
import envs

SEEDS = range(20)


def _cliff_run(name: str) -> tuple[list[float], list[list[int]]]:
    env = envs.make("cliff")
    model = envs.transition_model(env)
    finals, paths = [], []
    for seed in SEEDS:
        agent = agents.make_agent(name, 48, 4, alpha=0.5, gamma=1.0, epsilon=0.1)
        result = agents.train(env, agent, 500, seed=seed)
        finals.append(float(result.returns[-100:].mean()))
        paths.append(agents.greedy_path(agent.Q, model))
    return finals, paths


def test_example_6_6_cliff_walking() -> None:
    q_finals, q_paths = _cliff_run("q-learning")
    s_finals, s_paths = _cliff_run("sarsa")
    # the book's figure: SARSA about -25, Q-learning about -50 (it falls off while exploring)
    assert -30 < np.mean(s_finals) < -20
    assert -60 < np.mean(q_finals) < -42
    # Q-learning's greedy path is the 13-step walk along the cliff edge ...
    edge = [36, 24, 25, 26, 27, 28, 29, 30, 31, 32, 33, 34, 35, 47]
    assert sum(path == edge for path in q_paths) == len(SEEDS)
    # ... SARSA's greedy path (where it reaches the goal) is longer and keeps away from the
    # cells right above the cliff (25..34)
    reaching = [p for p in s_paths if p[-1] == 47]
    assert len(reaching) >= 0.75 * len(SEEDS)
    assert all(len(p) - 1 > 13 for p in reaching)
    assert np.mean([not set(p) & set(range(25, 35)) for p in reaching]) >= 0.75


def test_example_6_5_windy_gridworld_episode_rate() -> None:
    env = envs.make("windy")
    completed = []
    for seed in SEEDS:
        agent = agents.SARSAAgent(70, 4, alpha=0.5, gamma=1.0, epsilon=0.1)
        lengths = agents.train(env, agent, 400, seed=seed).lengths
        completed.append(int(np.searchsorted(np.cumsum(lengths), 8000, side="right")))
    # the book's figure: about 170 episodes in the first 8000 time steps
    assert 150 <= np.mean(completed) <= 180


def test_exercise_6_9_kings_moves_learn_a_short_path() -> None:
    env = envs.make("windy-kings")
    model = envs.transition_model(env)
    lengths = []
    for seed in range(10):
        agent = agents.SARSAAgent(70, 8, alpha=0.5, gamma=1.0, epsilon=0.1)
        agents.train(env, agent, 500, seed=seed)
        path = agents.greedy_path(agent.Q, model)
        assert path[-1] == 37
        lengths.append(len(path) - 1)
    # the optimum is 7; SARSA's epsilon-aware path is at most a few steps longer
    assert min(lengths) == 7 and np.mean(lengths) <= 9


def test_exercise_6_10_stochastic_wind_is_harder_but_learnable() -> None:
    env = envs.make("windy-stochastic")
    finals = []
    for seed in range(10):
        agent = agents.SARSAAgent(70, 8, alpha=0.5, gamma=1.0, epsilon=0.1)
        finals.append(agents.train(env, agent, 600, seed=seed).lengths[-100:].mean())
    q_star, v_star = agents.value_iteration(env, 1.0)
    assert -v_star[30] > 7  # the wind's noise costs steps even for the optimal policy
    assert -v_star[30] + 1 < np.mean(finals) < 40


def _left_from_a(name: str, runs: int = 300, episodes: int = 300) -> np.ndarray:
    env = envs.make("maxbias")
    left = np.zeros(episodes)
    for seed in range(runs):
        agent = agents.make_agent(name, 3, 10, alpha=0.1, gamma=1.0, epsilon=0.1)
        left += agents.train(env, agent, episodes, seed=seed).lengths == 2  # A -> B -> end
    return left / runs


def test_example_6_7_maximization_bias() -> None:
    q = _left_from_a("q-learning")
    double = _left_from_a("double-q")
    # early on Q-learning goes left most of the time; Double Q-learning far less often
    assert q[:50].mean() > 0.6
    assert q[:50].mean() - double[:50].mean() > 0.3
    # both head for the epsilon-greedy optimum of 5%; Double Q-learning is there by the end
    assert 0.03 < double[-100:].mean() < 0.09
    assert double[-100:].mean() < q[-100:].mean()


def test_random_tie_breaking_learns_frozenlake_with_the_chapters_settings() -> None:
    env = envs.make("frozenlake", is_slippery=False)
    model = envs.transition_model(env)
    reached = 0
    for seed in SEEDS:
        agent = agents.QLearningAgent(
            16, 4, alpha=0.1, gamma=0.99, epsilon=1.0, epsilon_decay=0.995, epsilon_min=0.01
        )
        agents.train(env, agent, 800, seed=seed)
        reached += agents.greedy_path(agent.Q, model)[-1] == 15
    assert reached == len(SEEDS)


def test_exercise_4_adaptive_alpha_on_taxi() -> None:
    """alpha = 1/(1+N) learns faster at first, then its steps shrink too soon for TD targets
    that keep moving: fixed alpha = 0.1 ends ahead."""
    env = envs.make("taxi")
    early, late = {}, {}
    for alpha in ("adaptive", 0.1):
        runs = [
            agents.train(env, agents.QLearningAgent(500, 6, alpha=alpha, gamma=0.99, epsilon=0.1),
                         2000, seed=seed).returns
            for seed in range(3)
        ]
        early[alpha] = np.mean([r[:200].mean() for r in runs])
        late[alpha] = np.mean([r[-100:].mean() for r in runs])
    assert early["adaptive"] > early[0.1] + 20
    assert late[0.1] > late["adaptive"] + 5
    assert late[0.1] > 0 and late["adaptive"] > -30  # both far above the -200 of wandering
