"""Map files: parsing and every error, the shipped maps against the book and gymnasium,
timed changes in every loop (env.step, train's table, the batch engine)."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

import agents
import envs
from agents.batch import run_batch, run_seed
from envs.gridmap import MAP_DIR, GridMapEnv, MapError, as_map, goal_reachable, paint, parse


def _error(text: str) -> str:
    with pytest.raises(MapError) as caught:
        parse(text, "maze.toml")
    message = str(caught.value)
    assert "\n" not in message
    return message


@pytest.mark.parametrize(
    ("text", "message"),
    [
        ("grid = '''\nS..\n.X.\n'''\n", "maze.toml:3:2: unknown cell 'X'; valid: . open S start"),
        ("grid = '''\nS..\n..\n'''\n", "maze.toml:3:3: ragged grid: this row has 2 cells, the "
                                       "first has 3"),
        ("name = 'x'\ngrid = '''\n...\n..G\n'''\n", "maze.toml:2: grid has no start (S)"),
        ("grid = '''\nS.G\n'''\nwind = [1, 2]\n",
         "maze.toml:4: wind has 2 values; the grid has 3 columns"),
        ("grid = '''\nS.G\n'''\nwind = [1, -2, 0]\n",
         "maze.toml:4: wind must be a list of whole numbers >= 0"),
        ("grid = '''\nS.G\n'''\nslip = 2\n", "maze.toml:4: slip must be a number in [0, 1], got 2"),
        ("grid = '''\nS.G\n'''\nstep-reward = 'a'\n", "maze.toml:4: step-reward must be a number"),
        ("grid = '''\nS.G\n'''\nking-moves = 1\n", "maze.toml:4: king-moves must be true or false"),
        ("grid = '''\nS.G\n'''\ntime-limit = 0\n", "maze.toml:4: time-limit must be a whole number"),
        ("grid = '''\nS.G\n'''\nwindd = [0, 0, 0]\n",
         "maze.toml:4: unknown key 'windd'; valid: name, grid"),
        ("grid = '''\nS.G\n'''\nwindd = [0, 0, 0]\n", "(did you mean 'wind'?)"),
        ("step-reward = 0\n", "maze.toml: no grid"),
        ("grid = [1\n", "maze.toml: not valid TOML"),
        ("grid = '''\nS.G\n'''\n[[change]]\nat-step = 0\ngrid = '''\nS.G\n'''\n",
         "maze.toml:5: [[change]] 1: at-step must be a whole number >= 1"),
        ("grid = '''\nS.G\n'''\n[[change]]\nat-step = 5\ngrid = '''\nS.\n'''\n",
         "[[change]] 1's grid is 1 x 2; the map is 1 x 3"),
        ("grid = '''\nS.G\n'''\n[[change]]\nat-step = 5\ngrid = '''\n..G\n'''\n",
         "[[change]] 1's grid has no start (S)"),
    ],
)
def test_bad_maps_name_the_file_line_and_column(text: str, message: str) -> None:
    assert message in _error(text)


def test_a_bad_map_on_the_command_line_is_one_line_and_status_2(tmp_path: Path) -> None:
    import subprocess
    import sys

    path = tmp_path / "maze.toml"
    path.write_text("grid = '''\nS.#\n.Q.\n'''\n")
    out = subprocess.run([sys.executable, "-m", "tui", "--env", f"map:{path}", "--paused"],
                         capture_output=True, text=True, timeout=60, stdin=subprocess.DEVNULL)
    assert out.returncode == 2
    assert out.stderr.strip().splitlines() == [
        f"tabrl-tui: error: --env: {path}:3:2: unknown cell 'Q'; valid: . open S start G goal "
        "# wall C cliff H hole"]


def _merged(outcomes: list) -> list:
    """Outcomes as a distribution: equal outcomes summed (FrozenLake lists them apart)."""
    merged: dict = {}
    for p, n, r, d in outcomes:
        key = (int(n), float(r), bool(d))
        merged[key] = merged.get(key, 0.0) + p
    return sorted((round(p, 12), *key) for key, p in merged.items())


def _rows(env: object, skip: set[int]) -> dict:
    table = env.unwrapped.P  # type: ignore[attr-defined]
    return {(s, a): _merged(table[s][a]) for s in table for a in table[s] if s not in skip}


def test_the_shipped_cliff_and_windy_maps_are_the_chapters_worlds() -> None:
    # every state an episode can be in (CliffWalking's P also lists moves out of the goal
    # and the cliff cells, which no episode reaches; our map makes the goal absorbing)
    cliff = envs.make(f"map:{MAP_DIR / 'cliff.toml'}")
    assert _rows(cliff, set(range(37, 48))) == _rows(envs.make("cliff"), set(range(37, 48)))
    windy = envs.make(f"map:{MAP_DIR / 'windy.toml'}")
    assert _rows(windy, set()) == _rows(envs.make("windy"), set())
    assert envs.layout(windy).wind == (0, 0, 0, 1, 1, 1, 2, 2, 1, 0)


def test_other_worlds_written_as_maps_keep_their_dynamics() -> None:
    for name, skip in (("frozenlake", {5, 7, 11, 12, 15}), ("windy-kings", set()),
                       ("windy-stochastic", set()), ("cliff-slippery", set(range(37, 48)))):
        original = envs.make(name)
        world = as_map(original)
        again = GridMapEnv(world.to_toml())
        if name == "frozenlake":  # FrozenLake orders its actions left, down, right, up
            order = (3, 2, 1, 0)
            table = original.unwrapped.P  # type: ignore[attr-defined]
            want = {(s, a): _merged(table[s][order[a]])
                    for s in table for a in range(4) if s not in skip}
            assert _rows(again, skip) == want, name
        else:
            assert _rows(again, skip) == _rows(original, skip), name


def test_the_dyna_maze_is_figure_8_2() -> None:
    env = envs.make("dyna-maze")
    model = envs.transition_model(env)
    assert (model.n_states, model.n_actions) == (54, 4)
    assert "".join(env.unwrapped.current.grid).count("#") == 7  # 47 states an agent can be in
    q, v = agents.value_iteration(model, 0.95)
    path = agents.greedy_path(q, model)
    assert len(path) - 1 == 14  # the book: the shortest path is 14 steps
    assert v[18] == pytest.approx(0.95 ** 13)  # reward 1 on the 14th step
    assert envs.layout(env).title == "Dyna maze" and envs.layout(env).cell_kind(0, 7) == "wall"


def test_a_timed_change_moves_the_wall_at_its_step() -> None:
    env = envs.make("blocking-maze")
    u = env.unwrapped
    env.reset(seed=0)
    before = envs.transition_model(env)
    assert len(before.changes) == 1 and before.changes[0][0] == 1000
    gap_right = u.P[3 * 9 + 8 + 9][0]  # up from (4, 8): through the gap
    assert gap_right[0][1] == 3 * 9 + 8
    for _ in range(999):
        _, _, done, _, _ = env.step(0)
        if done:
            env.reset()
    assert u.phase == 0
    env.step(0)  # the 1000th step still on the old grid
    assert u.phase == 0 and u.total_steps == 1000
    env.step(0)  # the change comes with the 1001st
    assert u.phase == 1 and u.current.grid[3] == ".########"
    assert u.P[3 * 9 + 8 + 9][0][0][1] == 4 * 9 + 8  # (4, 8) up: a wall now, it stays


@pytest.mark.parametrize("algorithm", ["q-learning", "sarsa"])
def test_timed_changes_agree_exactly_between_train_and_the_engine(algorithm: str) -> None:
    model = envs.transition_model(envs.make("blocking-maze"))
    batch = run_batch(model, algorithm, runs=3, episodes=40, seed=4, alpha=0.5, gamma=0.95,
                      epsilon=0.1, return_q=True)
    assert (batch.lengths.sum(axis=1) > 1000).all()  # every run lives through the change
    for r in range(3):
        env = envs.make("blocking-maze")
        agent = agents.make_agent(algorithm, 54, 4, alpha=0.5, gamma=0.95, epsilon=0.1)
        result = agents.train(env, agent, 40, seed=run_seed(4, r))
        assert result.used_table
        np.testing.assert_array_equal(result.lengths, batch.lengths[r])
        np.testing.assert_array_equal(agent.Q, batch.q[r])
        assert env.unwrapped.total_steps == result.updates and env.unwrapped.phase == 1


def test_the_blocking_maze_reward_rate_dips_after_step_1000_and_recovers() -> None:
    """Figure 8.4's shape: the cumulative reward flattens when the gap moves at step 1000,
    then climbs again once the long way round is found. Reward 1 per goal, so the goals
    reached in a window of steps are the reward gained in it. Q-learning with optimistic
    initial values (1, the most a return can be) so that it learns the short way within
    the first 1000 steps; 200 runs, alpha 1, gamma 0.95, epsilon 0.1."""
    model = envs.transition_model(envs.make("blocking-maze"))
    result = run_batch(model, "q-learning", runs=200, episodes=300, seed=1, alpha=1.0,
                       gamma=0.95, epsilon=0.1, init_value=1.0)
    assert (result.lengths.sum(axis=1) > 3000).all()

    def goals(lo: int, hi: int) -> float:
        ends = np.cumsum(result.lengths, axis=1)
        return float(((ends >= lo) & (ends < hi)).sum(axis=1).mean())

    before, dip, after = goals(500, 1000), goals(1000, 1500), goals(2500, 3000)
    # the short way: about 10 steps, so ~ 500 / 10 x (1 - exploration) goals per 500 steps
    assert 15 < before < 40
    assert dip < 0.25 * before  # blocked: the agents wander until they find the left gap
    assert after > 0.8 * before  # the long way (16 steps) found


def test_paint_and_reachability() -> None:
    env = envs.make("dyna-maze")
    u = env.unwrapped
    assert goal_reachable(env)
    with pytest.raises(MapError, match="only start"):
        paint(u.current.grid, 2, 0, "#")
    walled = paint(paint(u.current.grid, 0, 8, "G"), 1, 8, "#")
    walled = paint(walled, 3, 8, "#")
    walled = paint(walled, 3, 7, "#")
    u.set_grid(walled)
    assert not goal_reachable(env)  # the goal's corner is sealed off
    assert u.P[8][2][0][1] == 8  # down from the goal's... absorbing: the goal stays put
    u.set_wind((0,) * 8 + (1,))
    assert envs.layout(env).wind == (0,) * 8 + (1,)


def test_envs_registers_the_map_id() -> None:
    import gymnasium as gym

    env = gym.make(envs.GRIDMAP_ID, map_text=(MAP_DIR / "dyna-maze.toml").read_text())
    assert env.observation_space.n == 54  # type: ignore[attr-defined]
    assert {"dyna-maze", "blocking-maze", "shortcut-maze"} <= set(envs.available())


def test_the_shortcut_maze_opens_a_shorter_way_at_step_3000() -> None:
    env = envs.make("shortcut-maze")
    model = envs.transition_model(env)
    (at, later), = model.changes
    assert at == 3000
    start = int(np.flatnonzero(model.start)[0])
    _, v_before = agents.value_iteration(model, 0.95)
    _, v_after = agents.value_iteration(later, 0.95)
    # the way round the left end: 16 steps; through the new gap on the right: 10
    assert v_before[start] == pytest.approx(0.95 ** 15)
    assert v_after[start] == pytest.approx(0.95 ** 9)


def test_the_model_of_a_timed_change_keeps_a_drawn_wind() -> None:
    """A timed change replaces the grid alone, in env.step and in the model the table loop
    and the engine sample (which once took the file's wind instead of the drawn one)."""
    env = envs.make("blocking-maze")
    u = env.unwrapped
    u.set_wind((0, 0, 0, 1, 1, 0, 0, 0, 0))
    (at, later), = envs.transition_model(env).changes
    u.total_steps = at
    u.sync()  # the change, as env.step applies it
    now = envs.transition_model(env)
    np.testing.assert_array_equal(later.next_states, now.next_states)
    np.testing.assert_array_equal(later.probs, now.probs)
    np.testing.assert_array_equal(later.start, now.start)
    assert envs.layout(env).wind == (0, 0, 0, 1, 1, 0, 0, 0, 0)
