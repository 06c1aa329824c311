"""Prioritized sweeping (Sutton & Barto section 8.4): a hand-worked sweep, the engine
against the reference agent, the scaled mazes, the "until near-optimal" measure, and
Example 8.4 through ``train --preset sweeping``."""

from __future__ import annotations

import json

import numpy as np
import pytest

import agents
import envs
from agents import PrioritizedSweepingAgent
from agents.batch import run_until
from agents.planning import greedy_within, reachable_states, shortest_steps


def test_a_sweep_worked_by_hand_on_a_chain() -> None:
    # 0 -> 1 -> 2 (terminal, reward 1), one action; alpha 0.5, gamma 0.9, theta 0
    agent = PrioritizedSweepingAgent(3, 1, alpha=0.5, gamma=0.9, epsilon=0.0, planning_steps=2,
                                     theta=0.0, seed=0)
    agent.begin_episode(0)
    out = agent.step(0.0, 1, False)
    # |0 + 0.9 max Q(1,.) - Q(0,0)| = 0 is not above theta: nothing queued, nothing updated
    assert out.updates == () and agent.queued == [(0, 0, 0.0, False)]
    assert agent.model_next[0, 0] == 2 and agent.head() is None
    out = agent.step(1.0, 2, True)
    # (1,0) queued at |1 - 0| = 1; popped: Q(1,0) = 0 + 0.5 (1 - 0) = 0.5 (it ended the
    # episode: no bootstrap); its predecessor (0,0) queued at |0 + 0.9 * 0.5 - 0| = 0.45
    # and popped: Q(0,0) = 0 + 0.5 (0 + 0.9 * 0.5 - 0) = 0.225; state 0 has no predecessor
    first, second = out.updates
    assert (first.kind, first.state, first.new_value, first.next_state) == ("planned", 1, 0.5, None)
    assert (second.kind, second.state, second.target) == ("planned", 0, pytest.approx(0.45))
    assert second.new_value == pytest.approx(0.225)
    assert [(s, a, taken) for s, a, _, taken in agent.queued] == [(1, 0, True), (0, 0, True)]
    assert agent.queued[1][2] == pytest.approx(0.45)
    assert agent.Q[:, 0].tolist() == pytest.approx([0.225, 0.5, 0.0])
    assert agent.head() is None  # the budget of 2 emptied the queue


def test_the_queue_takes_the_highest_priority_first_and_keeps_the_larger_offer() -> None:
    agent = PrioritizedSweepingAgent(4, 2, planning_steps=1, theta=0.1)
    from agents.rules import queue_pop, queue_push

    q = agent.queue
    assert not queue_push(q, 0, 0, 0.1, 0.1)  # not above theta
    assert queue_push(q, 2, 1, 0.5, 0.1) and queue_push(q, 1, 0, 0.7, 0.1)
    assert queue_push(q, 2, 1, 0.3, 0.1) and q[2, 1] == 0.5  # the larger of two offers
    assert queue_push(q, 3, 0, 0.7, 0.1)
    assert agent.head() == (1, 0, 0.7)  # a tie: the first in state order
    assert [queue_pop(q) for _ in range(4)] == [(1, 0), (3, 0), (2, 1), (-1, -1)]


@pytest.mark.parametrize(("env_name", "exploration"), [
    ("dyna-maze", "epsilon"),
    ("blocking-maze", "epsilon"),  # its wall moves at step 1000: the model follows it
    ("taxi", "ucb"),  # masked actions
    ("frozenlake", "boltzmann"),  # slippery: the model keeps the latest outcome
])
def test_the_engine_sweeps_as_the_reference_agent_does(env_name: str, exploration: str) -> None:
    model = envs.transition_model(envs.make(env_name))
    params = {"alpha": 0.5, "gamma": 0.95, "epsilon": 0.1, "exploration": exploration,
              "planning_steps": 7, "theta": 1e-3}
    episodes = 30
    batch = agents.run_batch(model, agents.make_agent("prioritized-sweeping", model.n_states,
                                                      model.n_actions, **params),
                             runs=2, episodes=episodes, seed=5, return_q=True, max_steps=3000)
    for r in range(2):
        agent = agents.make_agent("prioritized-sweeping", model.n_states, model.n_actions,
                                  **params)
        ref = agents.train(envs.make(env_name), agent, episodes, seed=agents.run_seed(5, r),
                           max_steps=3000)
        np.testing.assert_array_equal(batch.lengths[r], ref.lengths)
        assert batch.q is not None
        np.testing.assert_array_equal(batch.q[r], agent.Q)


@pytest.mark.parametrize(("planning", "theta"), [(1, 1e-4), (3, 0.0)])
def test_the_engine_pops_ties_as_the_reference_agent_does(planning: int, theta: float) -> None:
    # the cliff at gamma 1: every -1 keeps most pairs queued, at a handful of equal
    # priorities (1, 0.5, ...): the engine's blocks of 16 pairs must give up the first of
    # equals in pair order, across blocks, as the reference's scan does
    model = envs.transition_model(envs.make("cliff"))
    params = {"alpha": 0.5, "gamma": 1.0, "epsilon": 0.1, "planning_steps": planning,
              "theta": theta}
    template = agents.make_agent("prioritized-sweeping", 48, 4, **params)
    batch = agents.run_batch(model, template, runs=3, episodes=40, seed=5, return_q=True)
    for r in range(3):
        agent = agents.make_agent("prioritized-sweeping", 48, 4, **params)
        ref = agents.train(envs.make("cliff"), agent, 40, seed=agents.run_seed(5, r))
        np.testing.assert_array_equal(batch.lengths[r], ref.lengths)
        assert batch.q is not None
        np.testing.assert_array_equal(batch.q[r], agent.Q)
        assert ref.lengths[:5].sum() > 200  # (long first episodes: a full queue, many ties)


def test_advance_keeps_the_queue_and_a_lab_file_restores_it() -> None:
    from agents.batch import advance
    from agents.training import split_seed

    env = envs.make("dyna-maze")
    params = {"alpha": 0.5, "gamma": 0.95, "epsilon": 0.1, "planning_steps": 3}
    ours = agents.make_agent("prioritized-sweeping", 54, 4, **params)
    ours.reseed(split_seed(2)[1])
    advance(env, ours, 6, seed=2)
    assert ours.Q.max() > 0 and ours.head() is not None  # a backlog left for later steps
    copy = agents.make_agent("prioritized-sweeping", 54, 4, **params)
    copy.restore({k: v.copy() for k, v in ours.tables().items()}, ours.progress())
    np.testing.assert_array_equal(copy.queue, ours.queue)
    a = advance(env, ours, 4, seed=3)
    b = advance(env, copy, 4, seed=3)
    np.testing.assert_array_equal(a.lengths, b.lengths)
    np.testing.assert_array_equal(ours.Q, copy.Q)


def test_prioritized_sweeping_needs_a_budget_and_a_threshold() -> None:
    with pytest.raises(ValueError, match="planning_steps of at least 1"):
        PrioritizedSweepingAgent(3, 2, planning_steps=0)
    with pytest.raises(ValueError, match="theta"):
        PrioritizedSweepingAgent(3, 2, theta=-1.0)
    from tui.lab.config import AgentSettings, base_label

    assert base_label("prioritized-sweeping", AgentSettings(planning_steps=5)) == \
        "prioritized sweeping (5 planning)"


# -- the scaled mazes --------------------------------------------------------------------
def test_a_map_scaled_k_times_keeps_one_start_and_grows_walls_and_goal_into_blocks() -> None:
    one = envs.make("dyna-maze").unwrapped
    two = envs.make("dyna-maze-2x").unwrapped
    assert two.shape == (12, 18) and two.world.name == "Dyna maze (2x)"
    grid = two.world.grid
    assert "".join(grid).count("S") == 1 and grid[4][0] == "S"  # (2,0) -> (4,0)
    assert "".join(grid).count("G") == 4 and grid[0][16:] == "GG" and grid[1][16:] == "GG"
    assert "".join(grid).count("#") == 4 * "".join(one.world.grid).count("#")
    same = envs.make("dyna-maze", scale=2).unwrapped
    assert same.world.grid == grid
    blocking = envs.make("blocking-maze-3x").unwrapped  # a timed change grows too
    assert len(blocking.world.changes[0][1]) == 18
    for k, states, shortest in ((1, 47, 14), (2, 186, 27), (5, 1155, 66)):
        env = envs.make(f"dyna-maze-{k}x")
        model = envs.transition_model(env)
        start = int(np.argmax(model.start))
        assert reachable_states(model, start) == states  # (a goal block's inner cells: never)
        assert shortest_steps(model, start, envs.goal_states(env)) == shortest


@pytest.mark.parametrize(("name", "kwargs", "message"), [
    ("dyna-maze-11x", {}, "scale must be a whole number from 1 to 10"),
    ("dyna-maze", {"scale": "two"}, "scale is a whole number"),
    ("dyna-maze-2x", {"scale": 2}, "its name sets the scale"),
    ("dyna-maze", {"size": 2}, "not size"),
])
def test_a_bad_scale_is_one_clear_error(name: str, kwargs: dict, message: str) -> None:
    with pytest.raises(envs.UnknownEnvError, match=message):
        envs.make(name, **kwargs)


# -- until near-optimal --------------------------------------------------------------------
def test_run_until_counts_what_the_reference_agent_does_episode_by_episode() -> None:
    env = envs.make("dyna-maze")
    model = envs.transition_model(env)
    goal = envs.goal_states(env)
    start = int(np.argmax(model.start))
    limit = int(14 * 1.2)

    def test(q: np.ndarray) -> bool:
        return greedy_within(q, model, start, goal, limit)

    params = {"alpha": 0.5, "gamma": 0.95, "epsilon": 0.1, "planning_steps": 5}
    for name in ("prioritized-sweeping", "dyna-q"):
        template = agents.make_agent(name, model.n_states, model.n_actions, **params)
        result = run_until(model, template, test, runs=3, max_episodes=200, seed=7)
        assert result.reached.all()
        for r in range(3):
            agent = agents.make_agent(name, model.n_states, model.n_actions, **params)
            seen = [0]

            def stop(agent: agents.TDAgent = agent, seen: list[int] = seen) -> bool:
                # asked between episodes (and every 1,024 steps): the test at each episode's end
                if agent.episodes_done == seen[0]:
                    return False
                seen[0] = agent.episodes_done
                return test(agent.Q)

            ref = agents.train(envs.make("dyna-maze"), agent, 200, seed=agents.run_seed(7, r),
                               stop=stop)
            episodes, steps = len(ref.lengths), int(ref.lengths.sum())
            assert (result.episodes[r], result.steps[r]) == (episodes, steps)
            assert result.updates[r] == int(agent.visit_counts.sum())


def test_example_8_4_prioritized_sweeping_needs_fewer_updates_at_every_size(
        capsys: pytest.CaptureFixture[str], tmp_path) -> None:
    from tui.cli import main

    main(["train", "--preset", "sweeping", "--json", "--csv", str(tmp_path / "p.csv")])
    data = json.loads(capsys.readouterr().out)
    by = {(p["env"], p["agent"]): p for p in data["points"]}
    sizes = ["dyna-maze"] + [f"dyna-maze-{k}x" for k in range(2, 6)]
    excess = []
    for env_name in sizes:
        ps, dyna = by[(env_name, "prioritized-sweeping")], by[(env_name, "dyna-q")]
        assert ps["runs_there"] >= 8 and dyna["runs_there"] == 10
        assert ps["mean_updates"] < dyna["mean_updates"] / 1.5, env_name  # at every size
        assert ps["ci95"][1] < dyna["ci95"][0], env_name  # and not by chance
        excess.append(dyna["mean_updates"] - ps["mean_updates"])
    # the gap grows with the maze: Dyna-Q's excess at 5x is over ten times that at 1x
    assert excess[0] < excess[2] < excess[4] and excess[4] > 10 * excess[0]
    assert [by[(e, "dyna-q")]["states"] for e in sizes] == [47, 186, 417, 740, 1155]
    text = (tmp_path / "p.csv").read_text()
    assert text.splitlines()[0].endswith("unit,runs_there,states")
    # the preset's own claim, checked by train on the points: the same verdict
    (claim,) = data["claims"]
    assert claim["holds"] and claim["text"].startswith(
        "Dyna-Q (5 planning) above prioritized sweeping (5 planning) at every point, by "
        f"{excess[0]:,.0f}, ")
    assert claim["text"].endswith("(more than 0 each; more at the last than at the first) "
                                  "(updates; 47 states to 1,155 states)")


@pytest.mark.parametrize(("env_name", "message"), [
    ("blocking-maze", "needs a world without timed changes"),
    ("maxbias", "needs a world with a goal"),
])
def test_until_near_optimal_where_it_cannot_run_is_one_line(tmp_path, env_name: str,
                                                            message: str) -> None:
    import subprocess
    import sys

    path = tmp_path / "s.toml"
    path.write_text(f'env = "{env_name}"\n[[agent]]\nalgorithm = "dyna-q"\n[[measure]]\n'
                    'name = "u"\nruns = 2\nepisodes = 5\nuntil = "near-optimal"\n')
    out = subprocess.run([sys.executable, "-m", "tui", "train", "--scenario", str(path)],
                         capture_output=True, text=True, cwd=tmp_path, timeout=120)
    assert out.returncode == 2 and out.stdout == ""
    lines = out.stderr.strip().splitlines()
    assert len(lines) == 1 and message in lines[0] and str(path) in lines[0], out.stderr
    assert not list(tmp_path.glob("*.csv"))  # nothing written
