"""The environments: the book's geometry, gymnasium's API, names, layouts, models."""

import warnings

import gymnasium as gym
import numpy as np
import pytest
from gymnasium.utils.env_checker import check_env

import agents
import envs
from envs import EnvRenamedWarning, UnknownEnvError


def test_windy_is_the_books_grid() -> None:
    env = envs.make("windy")
    u = env.unwrapped
    assert (env.observation_space.n, env.action_space.n) == (70, 4)
    assert u.wind == (0, 0, 0, 1, 1, 1, 2, 2, 1, 0)
    assert (u.start_state, u.goal_state) == (30, 37)
    assert envs.time_limit_of(env) is None


def test_windy_shortest_path_is_15_steps() -> None:
    env = envs.make("windy")
    state, _ = env.reset(seed=0)
    rewards = []
    for action in [1] * 9 + [2] * 4 + [3] * 2:  # right x9, down x4, left x2
        state, reward, terminated, truncated, _ = env.step(action)
        rewards.append(reward)
    assert state == 37 and terminated and not truncated
    assert rewards == [-1.0] * 15


def test_wind_comes_from_the_column_left_and_moves_clip() -> None:
    P = envs.make("windy").unwrapped.P
    # from (3, 6) (wind 2) moving right lands at (1, 7)
    assert P[36][1] == [(1.0, 17, -1.0, False)]
    # from (0, 6) moving up stays in row 0; from (6, 0) moving left stays put
    assert P[6][0] == [(1.0, 6, -1.0, False)]
    assert P[60][3] == [(1.0, 60, -1.0, False)]
    # wind 1 at column 3 from (3, 3) moving down: net zero
    assert P[33][2] == [(1.0, 33, -1.0, False)]


def test_kings_moves_stay_and_stochastic_wind() -> None:
    kings = envs.make("windy-kings")
    assert kings.action_space.n == 8
    stay = gym.make("tabrl/WindyGridworld-v0", king_moves=True, stop_action=True)
    assert stay.action_space.n == 9
    assert stay.unwrapped.P[0][8] == [(1.0, 0, -1.0, False)]
    P = envs.make("windy-stochastic").unwrapped.P
    # column 4 (wind 1), row 3, stay-free move right: wind 0, 1 or 2 each 1/3
    outcomes = sorted((nxt, round(p, 6)) for p, nxt, _, _ in P[34][1])
    assert outcomes == [(15, 0.333333), (25, 0.333333), (35, 0.333333)]
    # no wind in column 0: deterministic
    assert len(P[30][1]) == 1


@pytest.mark.parametrize(
    ("name", "kwargs", "steps"),
    [("windy", {}, 15), ("windy-kings", {}, 7), ("windy-kings", {"stop_action": True}, 7)],
)
def test_value_iteration_gives_the_books_shortest_paths(name: str, kwargs: dict, steps: int) -> None:
    env = envs.make(name, **kwargs)
    q_star, v_star = agents.value_iteration(env, 1.0)
    assert v_star[30] == pytest.approx(-steps)
    path = agents.greedy_path(q_star, envs.transition_model(env))
    assert len(path) - 1 == steps and path[-1] == 37


@pytest.mark.parametrize("name", ["windy", "windy-kings", "windy-stochastic", "maxbias"])
def test_check_env_passes(name: str) -> None:
    env = envs.make(name)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        check_env(env.unwrapped)


@pytest.mark.parametrize("name", ["windy-stochastic", "maxbias", "cliff-slippery", "frozenlake"])
def test_same_seed_same_rollout(name: str) -> None:
    def rollout(seed: int) -> list:
        env = envs.make(name)
        actions = np.random.default_rng(123).integers(env.action_space.n, size=60)
        out, (state, _) = [], env.reset(seed=seed)
        for a in actions:
            state, reward, terminated, truncated, _ = env.step(int(a))
            out.append((state, reward, terminated))
            if terminated or truncated:
                state, _ = env.reset()
        return out

    assert rollout(7) == rollout(7)
    assert rollout(7) != rollout(8)


def test_step_agrees_with_P() -> None:
    env = envs.make("windy-stochastic")
    P = env.unwrapped.P
    rng = np.random.default_rng(0)
    state, _ = env.reset(seed=3)
    for _ in range(300):
        action = int(rng.integers(8))
        nxt, reward, terminated, _, info = env.step(action)
        match = [o for o in P[state][action] if o[1] == nxt]
        assert len(match) == 1 and match[0][2] == reward and match[0][3] == terminated
        assert info["prob"] == match[0][0]
        state = env.reset()[0] if terminated else nxt


def test_maxbias_dynamics_and_mask() -> None:
    env = envs.make("maxbias")
    assert (env.observation_space.n, env.action_space.n) == (3, 10)
    state, info = env.reset(seed=0)
    assert state == 0 and info["action_mask"].tolist() == [1, 1] + [0] * 8
    state, reward, terminated, _, info = env.step(1)  # right: ends, reward 0
    assert (state, reward, terminated) == (2, 0.0, True)
    env.reset()
    state, reward, terminated, _, info = env.step(0)  # left: to B
    assert (state, reward, terminated) == (1, 0.0, False)
    assert info["action_mask"].tolist() == [1] * 10
    rewards = []
    for _ in range(4000):
        env.reset()
        env.step(0)
        rewards.append(env.step(3)[1])
    assert np.mean(rewards) == pytest.approx(-0.1, abs=0.05)
    assert np.std(rewards) == pytest.approx(1.0, abs=0.05)
    small = envs.make("maxbias", n_actions_b=1)
    assert small.action_space.n == 2
    model = envs.transition_model(env)
    assert model.exact and model.reward_std is not None
    assert model.rewards[1, 3, 0] == -0.1 and model.reward_std[1, 3, 0] == 1.0
    assert model.reward_std[0].sum() == 0.0


def test_make_names_and_pass_through_kwargs() -> None:
    assert set(envs.available()) >= {
        "frozenlake", "frozenlake8x8", "cliff", "cliff-slippery", "taxi", "windy", "windy-kings",
        "windy-stochastic", "maxbias",
    }
    assert len(envs.make("frozenlake", is_slippery=False).unwrapped.P[0][1]) == 1
    assert len(envs.make("frozenlake").unwrapped.P[0][1]) == 3
    assert not envs.layout(envs.make("frozenlake", is_slippery=False)).slippery
    assert envs.layout(envs.make("frozenlake")).slippery
    assert envs.make("frozenlake8x8").observation_space.n == 64
    assert envs.make("cliff-slippery").unwrapped.is_slippery
    assert envs.make("taxi").observation_space.n == 500
    assert envs.make("CliffWalking-v1").spec.id == "CliffWalking-v1"
    assert envs.time_limit_of(envs.make("taxi")) == 200


def test_chapter_ids_resolve_with_a_notice() -> None:
    for old, new in (("CliffWalking-v0", "CliffWalking-v1"), ("Taxi-v3", "Taxi-v4")):
        with pytest.warns(EnvRenamedWarning, match=f"{old} is gone from gymnasium .*; using {new}"):
            env = envs.make(old)
        assert env.spec.id == new


def test_unknown_and_non_discrete_envs_are_refused() -> None:
    with pytest.raises(UnknownEnvError, match="unknown env 'nope'; valid: frozenlake"):
        envs.make("nope")
    with pytest.raises(ValueError, match="CartPole-v1.*Discrete.*valid: frozenlake"):
        envs.make("CartPole-v1")


def test_layouts_know_each_envs_action_order() -> None:
    lake = envs.layout(envs.make("frozenlake"))
    assert lake.action_glyphs == ("←", "↓", "→", "↑")
    assert (lake.rows, lake.cols) == (4, 4)
    assert lake.cell_kind(0, 0) == "start" and lake.cell_kind(1, 1) == "hole"
    assert lake.cell_kind(3, 3) == "goal"
    cliff = envs.layout(envs.make("cliff"))
    assert cliff.action_glyphs == ("↑", "→", "↓", "←")
    assert [cliff.cell_kind(3, c) for c in (0, 1, 10, 11)] == ["start", "cliff", "cliff", "goal"]
    assert cliff.position(36) == (3, 0)
    windy = envs.layout(envs.make("windy-kings"))
    assert windy.action_glyphs == ("↑", "→", "↓", "←", "↗", "↘", "↙", "↖")
    assert windy.wind == (0, 0, 0, 1, 1, 1, 2, 2, 1, 0)
    taxi = envs.layout(envs.make("taxi"))
    assert taxi.action_names == ("south", "north", "east", "west", "pickup", "dropoff")
    assert taxi.taxi is not None
    assert taxi.taxi.depots == ((0, 0), (0, 4), (4, 0), (4, 3))
    assert taxi.taxi.walls_east == {(0, 1), (1, 1), (3, 0), (3, 2), (4, 0), (4, 2)}
    taxi_env = envs.make("taxi").unwrapped
    for s in (0, 123, 499):
        assert taxi.taxi.decode(s) == tuple(taxi_env.decode(s))
        assert taxi.taxi.encode(*taxi.taxi.decode(s)) == s
    bias = envs.layout(envs.make("maxbias"))
    assert not bias.is_grid and bias.state_names == ("A", "B", "end")
    assert bias.position(0) is None


def test_transition_model_is_dense_and_padded() -> None:
    model = envs.transition_model(envs.make("frozenlake"))
    assert model.probs.shape == (16, 4, 3)
    np.testing.assert_allclose(model.probs.sum(axis=2), 1.0)
    assert model.start[0] == 1.0 and model.time_limit == 100 and model.exact
    cliff = envs.transition_model(envs.make("cliff"))
    assert cliff.probs.shape == (48, 4, 1) and cliff.time_limit is None
    assert cliff.rewards[25, 2, 0] == -100 and cliff.next_states[25, 2, 0] == 36
    taxi = envs.transition_model(envs.make("taxi"))
    assert taxi.action_mask.shape == (500, 6) and not taxi.action_mask.all()
    assert not envs.transition_model(envs.make("taxi", fickle_passenger=True)).exact
    with pytest.raises(ValueError, match="no transition table"):
        envs.transition_model(gym.make("Blackjack-v1"))
