"""Dyna-Q and Dyna-Q+ (Sutton & Barto sections 8.2 and 8.3): hand-worked updates, the
equivalences (no planning is Q-learning), the engine against the reference agent, and the
book's Figures 8.2, 8.4 and 8.5 over averaged runs."""

from __future__ import annotations

import json
import math

import numpy as np
import pytest

import agents
import envs
from agents import DynaQAgent, DynaQPlusAgent


def _drive(agent: DynaQAgent, start: int, moves: list[tuple[float, int, bool]]) -> None:
    """Begin in ``start``, then feed (reward, next state, terminated) steps."""
    agent.begin_episode(start)
    for reward, state, done in moves:
        agent.step(reward, state, done)


def test_dyna_q_plans_on_the_pair_it_has_seen_with_the_numbers_worked_by_hand() -> None:
    agent = DynaQAgent(3, 1, alpha=0.5, gamma=0.9, epsilon=0.0, planning_steps=1, seed=0)
    agent.begin_episode(0)
    out = agent.step(1.0, 1, False)
    real, planned = out.updates
    # the real update: Q(0,0) = 0 + 0.5 (1 + 0.9 max Q(1,.) - 0) = 0.5; the model knows
    # (0,0) -> (1, r 1) only, so planning replays it: 0.5 + 0.5 (1 + 0.9 * 0 - 0.5) = 0.75
    assert (real.kind, real.new_value) == ("max", 0.5)
    assert (planned.kind, planned.state, planned.reward, planned.old_value) == ("planned", 0, 1.0, 0.5)
    assert planned.new_value == 0.75 and agent.Q[0, 0] == 0.75
    # the episode ends from 1: Q(1,0) = 0.5 (2 - 0) = 1.0 (terminal: no bootstrap); the
    # planning update then replays one of the two pairs the model holds
    out = agent.step(2.0, 2, True)
    real, planned = out.updates
    assert (real.kind, real.state, real.new_value) == ("terminal", 1, 1.0)
    if planned.state == 0:  # 0.75 + 0.5 (1 + 0.9 * 1.0 - 0.75) = 1.325
        assert planned.new_value == pytest.approx(1.325) and planned.next_state == 1
    else:  # (1,0) again: 1.0 + 0.5 (2 - 1.0) = 1.5, no bootstrap: it ended the episode
        assert planned.new_value == 1.5 and planned.next_state is None
    assert agent.model_regs.tolist() == [2, 2]  # two pairs known, two real steps
    assert agent.model_next[0, 0] == 2 and agent.model_next[1, 0] == 3  # s' + 1
    assert agent.model_end[1, 0] == 1 and agent.model_reward[1, 0] == 2.0


def test_dyna_q_plus_adds_kappa_sqrt_tau_and_tries_what_was_never_tried() -> None:
    kappa = 0.01
    seen = set()
    for seed in range(30):
        agent = DynaQPlusAgent(2, 2, alpha=1.0, gamma=1.0, epsilon=0.0, planning_steps=1,
                               kappa=kappa, seed=seed)
        a = agent.begin_episode(0)
        b = 1 - a
        agent.step(-1.0, 1, False)  # 0 -a-> 1: the model lists (0,a) and the untried (0,b)
        planned = agent.last_updates[-1]
        assert planned.kind == "planned" and planned.state == 0
        if planned.action == b:
            # never tried: a stay in 0 with reward 0, tau = 1 real step: r = 0.01 sqrt(1);
            # target = 0.01 + max Q(0,.) = 0.01 + max(-1, 0) = 0.01 (alpha 1)
            assert (planned.reward, planned.next_state) == (kappa, 0)
            assert planned.new_value == pytest.approx(kappa)
        else:
            # tried at step 1, now step 1: tau = 0, the reward as it was
            assert (planned.reward, planned.next_state) == (-1.0, 1)
        seen.add(planned.action == b)
    assert seen == {True, False}
    agent = DynaQPlusAgent(2, 2, planning_steps=0, kappa=kappa)
    assert agent.every_action and agent.kappa == kappa


@pytest.mark.parametrize("exploration", ["epsilon", "boltzmann", "ucb"])
def test_without_planning_dyna_q_is_q_learning_to_the_bit(exploration: str) -> None:
    env = envs.make("dyna-maze")
    model = envs.transition_model(env)
    params = {"alpha": 0.1, "gamma": 0.95, "epsilon": 0.1, "exploration": exploration}
    dyna = agents.make_agent("dyna-q", model.n_states, model.n_actions, planning_steps=0, **params)
    plain = agents.make_agent("q-learning", model.n_states, model.n_actions, **params)
    a, b = agents.train(env, dyna, 30, seed=4), agents.train(env, plain, 30, seed=4)
    np.testing.assert_array_equal(a.lengths, b.lengths)
    np.testing.assert_array_equal(dyna.Q, plain.Q)
    assert dyna.progress()["stream"] == plain.progress()["stream"]
    batch = agents.run_batch(model, agents.make_agent("dyna-q", model.n_states, model.n_actions,
                                                      planning_steps=0, **params),
                             runs=3, episodes=30, seed=4)
    reference = agents.run_batch(model, "q-learning", runs=3, episodes=30, seed=4, **params)
    np.testing.assert_array_equal(batch.lengths, reference.lengths)


@pytest.mark.parametrize(("env_name", "name", "exploration"), [
    ("dyna-maze", "dyna-q", "epsilon"),
    ("blocking-maze", "dyna-q-plus", "epsilon"),  # its wall moves at step 1000
    ("taxi", "dyna-q-plus", "ucb"),  # masked actions: untried ones are the valid ones only
    ("frozenlake", "dyna-q", "boltzmann"),  # slippery: the model keeps the latest outcome
])
def test_the_engine_plans_as_the_reference_agent_does(env_name: str, name: str,
                                                       exploration: str) -> None:
    env = envs.make(env_name)
    model = envs.transition_model(env)
    params = {"alpha": 0.5, "gamma": 0.95, "epsilon": 0.1, "exploration": exploration,
              "planning_steps": 7}
    if name == "dyna-q-plus":
        params["kappa"] = 1e-3
    episodes = 40
    batch = agents.run_batch(model, agents.make_agent(name, model.n_states, model.n_actions,
                                                      **params),
                             runs=2, episodes=episodes, seed=9, return_q=True, max_steps=5000)
    for r in range(2):
        agent = agents.make_agent(name, model.n_states, model.n_actions, **params)
        ref = agents.train(envs.make(env_name), agent, episodes, seed=agents.run_seed(9, r),
                           max_steps=5000)
        np.testing.assert_array_equal(batch.lengths[r], ref.lengths)
        np.testing.assert_array_equal(batch.returns[r], ref.returns)
        assert batch.q is not None
        np.testing.assert_array_equal(batch.q[r], agent.Q)


def test_advance_keeps_the_model_between_calls_as_one_long_run() -> None:
    from agents.batch import advance
    from agents.training import split_seed

    env = envs.make("dyna-maze")
    params = {"alpha": 0.1, "gamma": 0.95, "epsilon": 0.1, "planning_steps": 10}
    ours = agents.make_agent("dyna-q-plus", 54, 4, **params)
    ours.reseed(split_seed(3)[1])
    advance(env, ours, 15, seed=3)
    assert ours.model_regs[0] > 0 and ours.model_regs[1] == ours.total_steps
    first = ours.Q.copy()
    advance(env, ours, 15, seed=4)  # the model of the first 15 episodes plans on
    assert not np.array_equal(first, ours.Q)
    assert ours.model_regs[1] == ours.total_steps
    # the lab file's view of it: tables and progress put back give the same agent
    copy = agents.make_agent("dyna-q-plus", 54, 4, **params)
    copy.restore({k: v.copy() for k, v in ours.tables().items()}, ours.progress())
    for name in ("model_next", "model_reward", "model_end", "model_tried", "model_order"):
        np.testing.assert_array_equal(getattr(copy, name), getattr(ours, name))
    a = advance(env, ours, 5, seed=5)
    b = advance(env, copy, 5, seed=5)
    np.testing.assert_array_equal(a.lengths, b.lengths)
    np.testing.assert_array_equal(ours.Q, copy.Q)


# -- the book's figures, averaged over runs -----------------------------------------------
def _train(capsys: pytest.CaptureFixture[str], name: str) -> dict[str, dict]:
    from tui.cli import main

    main(["train", "--preset", name, "--json"])
    out = json.loads(capsys.readouterr().out)
    return {row["label"]: row for row in out["results"]}


def _at(metric: dict, step: int) -> float:
    steps = metric["steps"]
    i = int(np.searchsorted(steps, step))
    return float(metric["curve"][min(i, len(steps) - 1)])


def test_figure_8_2_planning_finds_the_path_in_a_few_episodes(
        capsys: pytest.CaptureFixture[str]) -> None:
    rows = _train(capsys, "dyna-maze")  # 30 runs, as the book averages them
    none, five, fifty = (rows[f"Dyna-Q ({n} planning)"]["lengths_mean"] for n in (0, 5, 50))
    # the optimal path is 14 steps; epsilon 0.1 adds a few
    assert 14 <= fifty[2] <= 20 and max(fifty[3:]) <= 20  # episode 3 on: near the optimum
    assert five[1] > fifty[1] * 2 and five[5] <= 22  # 5 planning steps: a few episodes later
    assert none[9] > 60 and none[1] > 300  # without planning, episode 10 is still far off
    assert all(row["greedy"]["reached_goal"] == 30 for row in rows.values())


def test_figure_8_4_dyna_q_plus_finds_the_way_round_the_moved_wall_sooner(
        capsys: pytest.CaptureFixture[str]) -> None:
    rows = _train(capsys, "blocking-maze")
    plain, plus = rows["Dyna-Q (10 planning)"]["metric"], rows["Dyna-Q+ (10 planning)"]["metric"]
    assert plain["name"] == plus["name"] == "cumulative-reward"
    # before the wall moves, both learn the short way; after it (step 1000) both stall ...
    for m in (plain, plus):
        assert _at(m, 1000) > 30 and _at(m, 1400) - _at(m, 1000) < 10
    # ... and Dyna-Q+ gains more over the next 2000 steps
    assert _at(plus, 3000) - _at(plus, 1000) > _at(plain, 3000) - _at(plain, 1000) + 20


def test_figure_8_5_only_dyna_q_plus_takes_the_shortcut(
        capsys: pytest.CaptureFixture[str]) -> None:
    rows = _train(capsys, "shortcut-maze")
    plain, plus = rows["Dyna-Q (50 planning)"], rows["Dyna-Q+ (50 planning)"]
    # the shortcut opens at step 3000: Dyna-Q+ earns faster after it, Dyna-Q keeps its slope
    gain = {k: _at(r["metric"], 6000) - _at(r["metric"], 3000) for k, r in
            (("plain", plain), ("plus", plus))}
    assert gain["plus"] > gain["plain"] + 20
    # the greedy path: the shortcut's 10 steps for Dyna-Q+, the old path's 16 for Dyna-Q
    assert plain["greedy"]["mean_steps_reaching"] >= 15.5
    assert plus["greedy"]["mean_steps_reaching"] <= 11.0
    assert plus["greedy"]["reached_goal"] >= 8


def test_kappa_and_planning_steps_are_checked_and_named_in_the_label() -> None:
    with pytest.raises(ValueError, match="planning_steps"):
        DynaQAgent(3, 2, planning_steps=-1)
    with pytest.raises(ValueError, match="kappa"):
        DynaQPlusAgent(3, 2, kappa=-1.0)
    assert math.isclose(DynaQPlusAgent(3, 2).kappa, 1e-3)
    from tui.lab.config import AgentSettings, base_label

    assert base_label("dyna-q", AgentSettings(planning_steps=50)) == "Dyna-Q (50 planning)"
