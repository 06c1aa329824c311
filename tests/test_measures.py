"""The book's measures (tui/lab/measures.py and train --metric): hand-worked small cases,
names resolved on real worlds, and bad measures refused in one line."""

from __future__ import annotations

import dataclasses
import json
from pathlib import Path

import numpy as np
import pytest

import agents
import envs
from agents.batch import run_batch
from agents.records import Episodes
from tui.cli import main
from tui.lab.measures import MeasureError, resolve, series, summary


def _runs(returns: list[list[float]], lengths: list[list[int]], **extra: object) -> Episodes:
    r = np.array(returns, dtype=float)
    return Episodes(r, np.array(lengths, dtype=np.int64), np.zeros(r.shape, dtype=bool),
                    **extra)  # type: ignore[arg-type]


def test_episodes_and_cumulative_reward_against_time_steps_by_hand() -> None:
    # run 0: episodes of 3 and 2 steps (returns -3, +1); run 1: 1, 1 and 4 steps (5 in all)
    runs = _runs([[-3.0, 1.0, 0.0], [2.0, 2.0, -4.0]], [[3, 2, 4], [1, 1, 4]])
    episodes = series(resolve("episodes", None, 0, 5, 2), runs)
    # the shortest run took 6 steps: steps 0..6; run 0 ends episodes at 3, 5 (and 9),
    # run 1 at 1, 2, 6
    np.testing.assert_array_equal(episodes.x, np.arange(7))
    run0 = [0, 0, 0, 1, 1, 2, 2]
    run1 = [0, 1, 2, 2, 2, 2, 3]
    np.testing.assert_allclose(episodes.mean, (np.array(run0) + np.array(run1)) / 2)
    reward = series(resolve("cumulative-reward", None, 0, 5, 2), runs)
    np.testing.assert_allclose(reward.mean, [0, 1, 2, 0.5, 0.5, 1, -1])  # (run0 + run1) / 2
    mean, low, high, over = summary(resolve("episodes", None, 0, 5, 2), runs)
    assert (mean, over) == (2.5, "by step 6")
    assert high - mean == pytest.approx(1.959963984540054 * np.std([2, 3], ddof=1) / np.sqrt(2))


def test_action_share_leaves_out_episodes_that_never_visit_the_state() -> None:
    m = resolve("action-share:1:0", None, 0, 3, 2)
    runs = _runs([[0.0, 0.0], [0.0, 0.0]], [[2, 2], [2, 2]],
                 visits=np.array([[2, 0], [1, 4]]), hits=np.array([[1, 0], [1, 1]]),
                 values=None)
    curve = series(m, runs)
    # episode 1: 50% and 100%; episode 2: only run 1 visited, 1 of 4
    np.testing.assert_allclose(curve.mean, [75.0, 25.0])
    assert np.isnan(curve.std[1])  # one run counted: no spread
    mean, *_rest, over = summary(m, runs)
    assert over == "last 2"
    assert mean == pytest.approx(((50.0) + (100.0 + 25.0) / 2) / 2)  # per run, then averaged


def test_names_resolve_on_the_worlds_they_name() -> None:
    maxbias = envs.make("maxbias")
    layout = envs.layout(maxbias)
    m = resolve("action-share:A:left", layout, 0, 3, 10)
    assert (m.state, m.action, m.label) == (0, 0, "% left from A")
    assert resolve("action-share:A:right", layout, 0, 3, 10).action == 1
    assert resolve("value:B", layout, 0, 3, 10).state == 1
    assert resolve("value", layout, 0, 3, 10).label == "max Q(A, ·)"
    cliff = envs.layout(envs.make("cliff"))
    assert resolve("value:3,0", cliff, 36, 48, 4).state == 36
    assert resolve("action-share:start:up", cliff, 36, 48, 4).action == 0
    assert resolve("length", cliff, 36, 48, 4).label == "steps per episode"
    for bad, said in [("nope", "unknown measure 'nope'"), ("value:Z", "unknown state 'Z'"),
                      ("action-share:A:jump", "unknown action 'jump'"),
                      ("value:9", "not one of the world's 3 states"),
                      ("return:A", "takes no state")]:
        with pytest.raises(MeasureError, match=said):
            resolve(bad, layout, 0, 3, 10)
    with pytest.raises(MeasureError, match="no goal"):
        resolve("success", layout, 0, 3, 10, has_goal=False)
    with pytest.raises(MeasureError, match="has 4 rows and 12 columns"):
        resolve("value:4,0", cliff, 36, 48, 4)


def test_a_probe_changes_no_number_learned_and_counts_what_it_says() -> None:
    env = envs.make("maxbias")
    agent = agents.make_agent("q-learning", 3, 10, alpha=0.1, gamma=1.0, epsilon=0.1)
    plain = run_batch(env, agent, runs=20, episodes=40, seed=3, return_q=True)
    probed = run_batch(env, agent, runs=20, episodes=40, seed=3, return_q=True, probe=(0, 0))
    np.testing.assert_array_equal(plain.returns, probed.returns)
    np.testing.assert_array_equal(plain.q, probed.q)
    p = probed.episodes
    assert p.visits is not None and p.hits is not None and p.values is not None
    assert (p.visits == 1).all() and p.state == 0 and p.action == 0  # every episode starts in A, once
    np.testing.assert_array_equal(p.hits == 1, probed.lengths == 2)  # left: B next
    assert probed.q is not None
    np.testing.assert_array_equal(p.values[:, -1], probed.q[:, 0].max(axis=1))
    with pytest.raises(ValueError, match="3 states"):
        run_batch(env, agent, runs=1, episodes=1, probe=(3, 0))


def _json(capsys: pytest.CaptureFixture[str], *argv: str) -> dict:  # type: ignore[type-arg]
    main(["train", "--json", *argv])
    return json.loads(capsys.readouterr().out)  # type: ignore[no-any-return]


def test_train_reports_the_chosen_measure_in_table_json_and_csv(
        capsys: pytest.CaptureFixture[str], tmp_path: Path) -> None:
    argv = ["--env", "cliff", "--agent", "q-learning", "--runs", "4", "--episodes", "30",
            "--metric", "length"]
    out = _json(capsys, *argv)
    row = out["results"][0]
    assert row["metric"]["curve"] == pytest.approx(row["lengths_mean"])
    main(["train", *argv, "--csv", str(tmp_path / "c.csv")])
    table = capsys.readouterr().out
    assert "steps, last 30" in table
    header = (tmp_path / "c.csv").read_text().splitlines()[0].split(",")
    assert header[-5:] == ["length_mean", "length_std", "length_ci95_low", "length_ci95_high",
                           "label"]
    main(["train", "--env", "windy", "--agent", "sarsa", "--runs", "3", "--episodes", "20",
          "--metric", "episodes", "--csv", str(tmp_path / "e.csv")])
    assert "episodes by step" in capsys.readouterr().out
    lines = (tmp_path / "e.csv").read_text().splitlines()
    assert lines[0].split(",")[:3] == ["agent", "step", "episodes_mean"]
    assert lines[1].split(",")[1:3] == ["0", "0"]


def test_the_greedy_column_says_how_many_runs_reach_the_goal_and_how_many_loop(
        capsys: pytest.CaptureFixture[str]) -> None:
    # three episodes of SARSA on the cliff: some greedy policies loop to the step cap
    out = _json(capsys, "--env", "cliff", "--agent", "sarsa", "--runs", "20", "--episodes", "3")
    greedy = out["results"][0]["greedy"]
    assert greedy["episodes"] == 20 and greedy["loops"] > 0
    assert greedy["reached_goal"] + greedy["loops"] == 20  # (the cliff's v1 never ends early)
    main(["train", "--env", "cliff", "--agent", "sarsa", "--runs", "20", "--episodes", "3"])
    table = capsys.readouterr().out
    assert f"loops in {greedy['loops']} of 20" in table


@pytest.mark.parametrize(("argv", "said"), [
    (["--metric", "nope"], "--metric: unknown measure 'nope'; known: return, length"),
    (["--env", "maxbias", "--metric", "success"], "--metric: success: this world has no goal"),
    (["--env", "maxbias", "--metric", "action-share:A:jump"], "unknown action 'jump'"),
    (["--preset", "figure-6.3", "--metric", "length"], "reports its own measures"),
])
def test_a_measure_that_cannot_be_used_is_one_line_and_exit_2(
        capsys: pytest.CaptureFixture[str], argv: list[str], said: str) -> None:
    with pytest.raises(SystemExit) as exit_info:
        main(["train", "--runs", "2", "--episodes", "2", *argv])
    assert exit_info.value.code == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and said in err[0], err


def test_a_check_says_whether_it_holds_with_its_numbers() -> None:
    from tui.lab.checks import Check, CheckError, evaluate

    low = _runs([[-50.0, -40.0], [-60.0, -30.0]], [[9, 9], [9, 9]])
    high = _runs([[-20.0, -10.0], [-30.0, -20.0]], [[9, 9], [9, 9]])
    m = resolve("return", None, 0, 3, 2)
    check = Check.of({"measure": "return", "episodes": "last 1", "agent": "B", "above": "A",
                      "by": 10}, "t")
    out = evaluate(check, m, {"A": low, "B": high})
    # last episode: B (-10 - 20) / 2 = -15, A (-40 - 30) / 2 = -35: above by 20 > 10
    assert out.holds and out.text == ("B -15.0 above A -35.0 by more than 10 (return per "
                                      "episode, the last episode, 2 runs)")
    # the numbers in the precision of the check's threshold
    fine = evaluate(Check("return", "all", "A", at_least=-45.125), m, {"A": low})
    assert fine.text.startswith("A -45.000, at least -45.125") and fine.holds
    out = evaluate(Check("return", "first 1", "A", at_least=-50), m, {"A": low})
    assert not out.holds and out.text.startswith("A -55.0, at least -50")
    episodes = resolve("episodes", None, 0, 3, 2)  # 9 steps an episode: 1 done by step 9
    out = evaluate(Check("episodes", "all", "A", at_least=1, at_most=1, step=9), episodes,
                   {"A": low})
    assert out.holds and "step 9" in out.text
    for table, said in [({"measure": "return", "agent": "A"}, "needs above"),
                        ({"measure": "return", "agent": "A", "above": "B", "x": 1},
                         "unknown key 'x'"),
                        ({"measure": "return", "agent": "A", "above": "B",
                          "episodes": "middle 5"}, "'last N' or 'A-B'")]:
        with pytest.raises(CheckError, match=said):
            Check.of(table, "t")


def test_a_factor_a_greedy_path_and_a_studys_points_checked_by_hand() -> None:
    from types import SimpleNamespace

    from tui.lab.checks import Check, CheckError, evaluate, evaluate_greedy, evaluate_points

    m = resolve("length", None, 0, 3, 2)
    slow = _runs([[0.0, 0.0], [0.0, 0.0]], [[300, 100], [200, 100]])  # means 250, 100
    quick = _runs([[0.0, 0.0], [0.0, 0.0]], [[80, 40], [60, 40]])  # means 70, 40
    check = Check.of({"measure": "length", "episodes": "first 1", "agent": "slow",
                      "above": "quick", "times": 3}, "t")
    out = evaluate(check, m, {"slow": slow, "quick": quick})
    # the first episode: 250 against 70, 3.57 times it
    assert out.holds and out.text == ("slow 250.0, 3.6 times quick's 70.0, more than 3 times "
                                      "(steps per episode, the first episode, 2 runs)")
    out = evaluate(dataclasses.replace(check, episodes="last 1"), m, {"slow": slow,
                                                                      "quick": quick})
    assert not out.holds and out.text.startswith("slow 100.0, 2.5 times quick's 40.0")
    # a window of episodes A-B (Figure 8.2's 2-10): here the second alone
    out = evaluate(dataclasses.replace(check, episodes="2-2"), m, {"slow": slow,
                                                                   "quick": quick})
    assert out.text.endswith("(steps per episode, episodes 2-2, 2 runs)") and not out.holds
    with pytest.raises(CheckError, match="'A-B'"):
        Check.of({"measure": "length", "episodes": "5-2", "agent": "a", "above": "b"}, "t")
    # greedy: 4 runs of 2 greedy episodes; run 2 reached the goal once only, run 3 in 15
    # steps on average (30 in all): 2 of 4 runs in at most 13 steps
    greedy = SimpleNamespace(episodes=2, reached=np.array([2, 2, 1, 2]),
                             reached_steps=np.array([26, 26, 13, 30]))
    greedy_table = {"agent": "Q", "greedy-steps": 13}
    out = evaluate_greedy(Check.of(greedy_table, "t"), greedy)
    assert not out.holds and out.text == ("Q greedy: a goal in at most 13 steps in 2/4 runs "
                                          "(median 13 steps, after training)")
    out = evaluate_greedy(Check.of({**greedy_table, "in-runs": 50}, "t"), greedy)
    assert out.holds and "in 2/4 runs, at least 50% needed" in out.text
    assert Check.of({**greedy_table, "in-runs": 50}, "t").table() == {**greedy_table,
                                                                       "in-runs": 50.0}
    # a study's points: above at each, and by more at the last
    point = Check.of({"measure": "updates", "agent": "D", "above": "P", "widening": True},
                     "t", points=("updates",))
    mine, theirs = [("47 states", 400.0), ("186 states", 900.0)], [("", 100.0), ("", 300.0)]
    out = evaluate_points(point, mine, theirs)
    assert out.holds and out.text == ("D above P at every point, by 300, 600 (more than 0 "
                                      "each; more at the last than at the first) (updates; "
                                      "47 states to 186 states)")
    factor = dataclasses.replace(point, times=2.0)
    out = evaluate_points(factor, mine, theirs)  # 4.0 then 3.0: never widening
    assert not out.holds and "by factors of 4.0, 3.0 (more than 2 times each;" in out.text
    for table, said in [({**greedy_table, "measure": "return"}, "takes agent and in-runs"),
                        ({"agent": "Q", "greedy-steps": 0}, "integer >= 1"),
                        ({"agent": "Q", "greedy-steps": 5, "in-runs": 0}, "percentage"),
                        ({"measure": "return", "agent": "A", "above": "B", "by": 1,
                          "times": 2}, "not both"),
                        ({"measure": "return", "agent": "A", "at-least": 1, "times": 2},
                         "times belongs to a check with above"),
                        ({"measure": "return", "agent": "A", "above": "B", "widening": True},
                         "widening belongs")]:
        with pytest.raises(CheckError, match=said):
            Check.of(table, "t")


@pytest.mark.parametrize(("text", "said"), [
    ('[[check]]\nmeasure = "return"\nagent = "SARSA"\n', "[[check]] 1: a check needs above"),
    ('[[check]]\nmeasure = "return"\nagent = "SARSA"\nabove = "Q-learning"\nby = "x"\n',
     "[[check]] 1: by must be a number, got 'x'"),
    ('[[check]]\nmeasure = "episodes"\nagent = "SARSA"\nat-least = 1\nstep = -5\n',
     "step must be an integer >= 0"),
    ('metric = 5\n', "metric must be a non-empty string, got 5"),
    ('average = -3\n', "average must be an integer in [0, 100000], got -3"),
    ('figure-from = 0\n', "figure-from must be an episode (or time step) number >= 1, got 0"),
    ('figure-to = "end"\n', "figure-to must be an episode (or time step) number >= 1"),
])
def test_a_scenarios_bad_check_metric_or_average_is_one_line_and_exit_2(
        tmp_path: Path, capsys: pytest.CaptureFixture[str], text: str, said: str) -> None:
    path = tmp_path / "bad.toml"
    path.write_text(text)
    for argv in (["train", "--scenario", str(path), "--runs", "2", "--episodes", "2"],
                 ["--scenario", str(path), "--print-scenario"]):
        with pytest.raises(SystemExit) as exit_info:
            main(argv)
        assert exit_info.value.code == 2
        err = capsys.readouterr().err.strip().splitlines()
        assert len(err) == 1 and said in err[0], err
