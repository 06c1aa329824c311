"""train and stream: seeding, the two stepping paths, truncation, records."""

import gymnasium as gym
import numpy as np
import pytest

import agents
import envs


def _run(name: str, agent_name: str, seed: int) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    env = envs.make(name)
    agent = agents.make_agent(agent_name, env.observation_space.n, env.action_space.n,
                              alpha=0.5, gamma=0.99, epsilon=0.2)
    result = agents.train(env, agent, 50, seed=seed)
    return result.returns, result.lengths, agent.Q


@pytest.mark.parametrize("agent_name", agents.agent_names())
@pytest.mark.parametrize("env_name", ["cliff", "frozenlake", "maxbias", "windy-stochastic"])
def test_same_seed_same_numbers(env_name: str, agent_name: str) -> None:
    r1, n1, q1 = _run(env_name, agent_name, 5)
    r2, n2, q2 = _run(env_name, agent_name, 5)
    np.testing.assert_array_equal(r1, r2)
    np.testing.assert_array_equal(n1, n2)
    np.testing.assert_array_equal(q1, q2)
    r3, n3, q3 = _run(env_name, agent_name, 6)
    assert not (np.array_equal(n1, n3) and np.array_equal(q1, q3))


class _Identity(gym.Wrapper):
    """A wrapper train() does not know, which forces the env.step path."""


@pytest.mark.parametrize("agent_name", agents.agent_names())
def test_table_path_equals_env_step_path_on_deterministic_envs(agent_name: str) -> None:
    # (fixed start states: Taxi's random start is drawn from another stream on the table path)
    for name, kw in (("cliff", {}), ("frozenlake", {"is_slippery": False}), ("windy", {})):
        env = envs.make(name, **kw)
        n_s, n_a = env.observation_space.n, env.action_space.n
        fast = agents.make_agent(agent_name, n_s, n_a, alpha=0.5, epsilon=0.1)
        slow = agents.make_agent(agent_name, n_s, n_a, alpha=0.5, epsilon=0.1)
        a = agents.train(env, fast, 30, seed=1, max_steps=150)
        b = agents.train(_Identity(env), slow, 30, seed=1, max_steps=150)
        assert a.used_table and not b.used_table
        np.testing.assert_array_equal(a.returns, b.returns)
        np.testing.assert_array_equal(a.lengths, b.lengths)
        np.testing.assert_array_equal(fast.Q, slow.Q)


def test_time_limits_and_max_steps_truncate() -> None:
    env = envs.make("frozenlake8x8", is_slippery=False)
    agent = agents.QLearningAgent(64, 4, epsilon=1.0)
    result = agents.train(env, agent, 40, seed=0)
    assert result.lengths.max() <= 200  # FrozenLake8x8's TimeLimit
    result = agents.train(env, agent, 40, seed=0, max_steps=7)
    assert result.lengths.max() == 7


def test_stream_records_each_step_with_its_update() -> None:
    env = envs.make("cliff")
    agent = agents.QLearningAgent(48, 4, alpha=0.5, gamma=1.0, epsilon=0.1)
    records = list(agents.stream(env, agent, seed=3, n_episodes=3))
    assert [r.episode for r in records][0] == 0 and records[-1].episode == 2
    assert sum(r.done for r in records) == 3
    for r in records:
        (u,) = r.updates
        assert (u.state, u.action) == (r.state, r.action)
        assert u.new_value == pytest.approx(u.old_value + 0.5 * (u.target - u.old_value))
    for a, b in zip(records, records[1:], strict=False):
        if not a.done:
            assert (b.state, b.action, b.t) == (a.next_state, a.next_action, a.t + 1)
    # the same seed streams the same steps
    agent2 = agents.QLearningAgent(48, 4, alpha=0.5, gamma=1.0, epsilon=0.1)
    again = list(agents.stream(envs.make("cliff"), agent2, seed=3, n_episodes=3))
    assert [(r.state, r.action, r.reward) for r in again] == [
        (r.state, r.action, r.reward) for r in records
    ]


def test_stream_and_train_agree() -> None:
    env = envs.make("cliff")
    a = agents.SARSAAgent(48, 4, alpha=0.5, gamma=1.0, epsilon=0.1)
    b = agents.SARSAAgent(48, 4, alpha=0.5, gamma=1.0, epsilon=0.1)
    result = agents.train(env, a, 5, seed=9)
    returns = [r.episode_return for r in agents.stream(env, b, seed=9, n_episodes=5) if r.done]
    np.testing.assert_array_equal(result.returns, returns)
    np.testing.assert_array_equal(a.Q, b.Q)


def test_masks_are_honoured_in_training() -> None:
    env = envs.make("maxbias")
    agent = agents.QLearningAgent(3, 10, epsilon=1.0)
    for record in agents.stream(env, agent, seed=0, n_episodes=200):
        if record.state == 0:
            assert record.action in (0, 1)
    assert (agent.visit_counts[0, 2:] == 0).all()


def test_bad_run_arguments() -> None:
    env = envs.make("cliff")
    agent = agents.QLearningAgent(48, 4)
    with pytest.raises(ValueError, match="n_episodes must be an integer >= 1"):
        agents.train(env, agent, 0)
    with pytest.raises(ValueError, match="max_steps"):
        agents.train(env, agent, 3, max_steps=0)


def test_chapter_style_loop_runs_with_our_classes() -> None:
    """The chapter's training loop, unchanged but for the imports and a seed."""
    env = gym.make("FrozenLake-v1", is_slippery=False)
    agent = agents.QLearningAgent(
        n_states=env.observation_space.n, n_actions=env.action_space.n, alpha=0.1, gamma=0.99,
        epsilon=1.0, epsilon_decay=0.995, epsilon_min=0.01, seed=0,
    )
    rewards = []
    for episode in range(800):
        state, _ = env.reset(seed=0 if episode == 0 else None)
        total = 0.0
        for _ in range(200):
            action = agent.select_action(state)
            next_state, reward, terminated, truncated, _ = env.step(action)
            done = terminated or truncated
            agent.update(state, action, reward, next_state, done)
            total += reward
            if done:
                break
            state = next_state
        agent.decay_epsilon()
        rewards.append(total)
    assert agent.epsilon == pytest.approx(0.995**800)
    assert np.mean(rewards[-100:]) > 0.9
    # the chapter's argmax policy walks the frozen lake to the goal in the shortest 6 steps
    state, _ = env.reset(seed=1)
    path = [state]
    while len(path) <= 16:
        state, reward, terminated, _, _ = env.step(int(np.argmax(agent.Q[state])))
        path.append(state)
        if terminated:
            break
    assert (path[-1], reward, len(path) - 1) == (15, 1.0, 6)
