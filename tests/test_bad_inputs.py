"""Values that meant something else: each now one line and exit 2, or read as meant."""

from __future__ import annotations

import json
from pathlib import Path

import pytest

import envs
from tui.cli import main


def _refused(capsys: pytest.CaptureFixture[str], *argv: str) -> str:
    with pytest.raises(SystemExit) as exit_info:
        main(list(argv))
    assert exit_info.value.code == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1, err
    return err[0]


def _json(capsys: pytest.CaptureFixture[str], *argv: str) -> dict:  # type: ignore[type-arg]
    main(["train", "--runs", "2", "--episodes", "3", "--json", *argv])
    return json.loads(capsys.readouterr().out)  # type: ignore[no-any-return]


@pytest.mark.parametrize(("text", "slippery"), [("no", False), ("False", False), ("off", False),
                                                ("0", False), ("YES", True), ("on", True),
                                                ("1", True), ("true", True)])
def test_an_envs_booleans_read_as_meant(text: str, slippery: bool) -> None:
    env = envs.make("frozenlake", is_slippery=text)
    assert (len(env.unwrapped.P[0][0]) == 3) is slippery  # type: ignore[attr-defined]


def test_a_boolean_that_is_neither_is_refused_naming_its_key(
        capsys: pytest.CaptureFixture[str], tmp_path: Path) -> None:
    line = _refused(capsys, "train", "--env", "frozenlake", "--env-arg", "is_slippery=maybe")
    assert "is_slippery is true or false" in line and "'maybe'" in line
    line = _refused(capsys, "train", "--env", "windy", "--env-arg", "king_moves=maybe")
    assert "king_moves is true or false" in line
    scenario = tmp_path / "lake.toml"
    scenario.write_text('env = "frozenlake"\n[env-args]\nis_slippery = "maybe"\n')
    assert "is_slippery is true or false" in _refused(capsys, "train", "--scenario", str(scenario))


def test_bad_env_arguments_are_one_line_naming_what_the_env_takes(
        capsys: pytest.CaptureFixture[str]) -> None:
    for arg in ("map_name=16x16", "desc=SFF,FH"):  # (desc=SFHG is a lake of one row)
        line = _refused(capsys, "train", "--env", "frozenlake", "--env-arg", arg)
        assert arg.split("=")[0] in line and "map_name takes 4x4 or 8x8" in line
    assert "Traceback" not in capsys.readouterr().err


def test_a_lake_drawn_with_desc_runs(capsys: pytest.CaptureFixture[str]) -> None:
    out = _json(capsys, "--env", "frozenlake", "--env-arg", "desc=SFF,FHF,FFG",
                "--env-arg", "is_slippery=no")
    assert len(out["results"]) == 2


def test_agent_specs_that_say_two_things_are_refused(capsys: pytest.CaptureFixture[str]) -> None:
    line = _refused(capsys, "train", "--agent", "sarsa:alpha=0.1,alpha=0.2")
    assert "alpha is given twice" in line
    line = _refused(capsys, "train", "--agent", "sarsa:n=3")
    assert "n is for n-step-sarsa, tree-backup and q-sigma; sarsa does not take it" in line
    line = _refused(capsys, "train", "--schedule", "linear", "--epsilon", "0.1",
                    "--epsilon-min", "0.5")
    assert line.endswith("--epsilon-min 0.5 is above the schedule's start (epsilon 0.1): a "
                         "decaying schedule's floor is at most its start")


def test_negative_numbers_reach_the_range_check(capsys: pytest.CaptureFixture[str]) -> None:
    out = _json(capsys, "--agent", "q-learning", "--init-value", "-1e3")
    assert out["results"][0]["params"]["init_value"] == -1000.0
    line = _refused(capsys, "train", "--alpha", "-0.1,0.5")
    assert "--alpha must be in (0, 1] or 'adaptive', got -0.1" in line


def test_a_world_with_nothing_to_learn_is_refused_in_train_and_the_app(
        capsys: pytest.CaptureFixture[str], tmp_path: Path) -> None:
    walled = tmp_path / "walled.toml"
    walled.write_text("name = \"Walled\"\ngrid = '''\nS.#..\n..#.G\n'''\n")
    goalless = tmp_path / "goalless.toml"
    goalless.write_text("name = \"Goalless\"\ngrid = '''\nS...\n'''\n")
    for command in (["train"], []):
        line = _refused(capsys, *command, "--env", f"map:{walled}")
        assert line.endswith("--env: the goal at (1,4) cannot be reached from S: every episode "
                             "would run to the step limit")
        assert "Goalless has no goal" in _refused(capsys, *command, "--env", f"map:{goalless}")


def test_a_goal_that_a_timed_change_opens_is_a_world_to_learn(
        capsys: pytest.CaptureFixture[str], tmp_path: Path) -> None:
    later = tmp_path / "later.toml"
    later.write_text("name = \"Later\"\ngrid = '''\nS#G\n'''\n[[change]]\nat-step = 50\n"
                     "grid = '''\nS.G\n'''\n")
    out = _json(capsys, "--env", f"map:{later}", "--agent", "q-learning")
    assert out["results"][0]["agent"] == "q-learning"


def test_a_measure_run_never_writes_over_a_file_nobody_named(
        capsys: pytest.CaptureFixture[str], tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    monkeypatch.chdir(tmp_path)
    scenario = tmp_path / "study.toml"
    scenario.write_text('env = "cliff"\nalpha = [0.5, 1.0]\n[[measure]]\nname = "tiny"\n'
                        "runs = 2\nepisodes = 3\n[[agent]]\nalgorithm = \"sarsa\"\n")
    (tmp_path / "study.csv").write_text("mine\n")  # a file of the person's, by that name
    for _ in range(2):
        main(["train", "--scenario", str(scenario), "--json"])
        capsys.readouterr()
    written = sorted(p.name for p in tmp_path.glob("study-*.csv"))
    assert len(written) == 2 and (tmp_path / "study.csv").read_text() == "mine\n"
    for flag in ("--csv", "--save-q"):
        assert f"{flag} needs a file name" in _refused(capsys, "train", flag, "")


def test_values_that_overflow_the_tables_are_refused_and_json_stays_strict(
        capsys: pytest.CaptureFixture[str], tmp_path: Path) -> None:
    assert "--init-value must be in [-1e+12, 1e+12], got 1e+300" in _refused(
        capsys, "train", "--init-value", "1e300")
    big = tmp_path / "big.toml"
    big.write_text("name = \"Big\"\ngrid = '''\nSCG\n...\n'''\ncliff-reward = 1e308\n")
    assert "cliff-reward must be a number in [-1e+12, 1e+12], got 1e+308" in _refused(
        capsys, "train", "--env", f"map:{big}")
    main(["train", "--runs", "1", "--episodes", "3", "--json"])  # one run: no interval
    text = capsys.readouterr().out

    def refuse(constant: str) -> None:
        raise ValueError(f"not JSON: {constant}")

    data = json.loads(text, parse_constant=refuse)
    assert data["results"][0]["ci95_last_100"] is None


def test_a_study_that_does_not_fit_the_machine_is_refused_before_it_starts(
        capsys: pytest.CaptureFixture[str], tmp_path: Path) -> None:
    import time

    started = time.perf_counter()
    for argv in (["--runs", "10000000000"], ["--runs", "1000000000"],
                 ["--episodes", "1000000000"]):
        line = _refused(capsys, "train", *argv)
        assert "this study would hold about" in line and "available: use fewer runs" in line
    scenario = tmp_path / "huge.toml"
    scenario.write_text('env = "cliff"\nruns = 1000000000\n')
    assert "would hold about 128.5 GB" in _refused(capsys, "train", "--scenario", str(scenario))
    assert time.perf_counter() - started < 30  # refused at once, nothing allocated
    assert "n must be an integer in [1, 100000]" in _refused(
        capsys, "train", "--agent", "n-step-sarsa:n=100000000")
    assert "n_actions_b must be an integer in [1, 10,000], got 100000000" in _refused(
        capsys, "train", "--env", "maxbias", "--env-arg", "n_actions_b=100000000")


def test_the_estimate_counts_what_a_study_holds() -> None:
    from tui.cli.options import build, read_draft
    from tui.cli.study import Worlds
    from tui.cli.train import TRAIN_RUN_KEYS, build_parser, memory_needed

    args = build_parser().parse_args(["--agent", "q-learning", "--agent", "double-q",
                                      "--runs", "10", "--episodes", "100"])
    draft = read_draft(args, study=True, run_keys=TRAIN_RUN_KEYS, prog="train")
    worlds = Worlds()
    study = build(draft, study=True, prog="train", check_env=worlds)
    pairs = 48 * 4  # the cliff
    # per row: 64 bytes a run, 72 an episode; and the largest task in flight (Double Q's:
    # all 10 runs' episodes, its three tables and two count tables)
    expected = 2 * (10 * 64 + 72 * 100) + 10 * (17 * 100 + 8 * pairs * 5)
    assert memory_needed(study, worlds, 10, 100) == expected
    # --save-q keeps every run's tables: Q for Q-learning, Q1, Q2 and their mean for Double Q
    assert memory_needed(study, worlds, 10, 100, save_q=True) == \
        expected + 10 * 8 * pairs * (1 + 3)


# -- issue 29: settings that would do nothing, claims that could not be checked ------------
LEARNER = Path(__file__).parent / "learners" / "sarsa_with_max.py"


@pytest.mark.parametrize(("spec", "said"), [
    ("sarsa:exploration=ucb,temperature=0.5",
     "temperature is Boltzmann's (exploration=boltzmann); this agent explores with ucb: drop "
     "temperature"),
    ("sarsa:schedule=constant,decay=0.5",
     "decay is the exponential schedule's; this agent has the constant schedule: drop decay"),
    ("q-learning:exploration=boltzmann,epsilon=0.2", "epsilon is epsilon-greedy's"),
    ("q-learning:exploration=ucb,schedule=linear", "schedule is for epsilon-greedy and Boltzmann"),
    ("sarsa:n=5", "n is for n-step-sarsa, tree-backup and q-sigma; sarsa does not take it"),
])
def test_a_setting_an_agent_would_not_use_is_refused(
        capsys: pytest.CaptureFixture[str], spec: str, said: str) -> None:
    line = _refused(capsys, "train", "--agent", spec)
    assert line.startswith(f"tabrl-tui train: error: --agent {spec!r}: ") and said in line


@pytest.mark.parametrize(("extra", "said"), [
    ("lambda=0.5", "lambda: your class is handed alpha, gamma, epsilon and n (what its "
                   "constructor takes), not lambda: drop it"),
    ("epsilon-min=0.5", "epsilon-min: your class is handed alpha, gamma, epsilon and n"),
    ("n=5", "n: SarsaWithMax's constructor takes no n: add it to __init__, or drop it"),
])
def test_a_learners_agent_is_given_only_what_its_class_takes(
        capsys: pytest.CaptureFixture[str], extra: str, said: str) -> None:
    assert said in _refused(capsys, "train", "--agent", f"file:{LEARNER},{extra}")


def test_a_shared_flag_no_agent_uses_is_refused(capsys: pytest.CaptureFixture[str]) -> None:
    line = _refused(capsys, "train", "--agent", f"file:{LEARNER}", "--exploration", "ucb")
    assert line.endswith("--exploration: no agent here uses exploration (SarsaWithMax (yours)): "
                         "drop it")
    assert "--temperature: no agent here uses temperature (SARSA)" in _refused(
        capsys, "train", "--agent", "sarsa", "--temperature", "0.5")
    out = _json(capsys, "--agent", "sarsa", "--agent", "sarsa:exploration=boltzmann",
                "--temperature", "0.5")  # (one agent uses it: taken)
    assert out["results"][1]["params"]["temperature"] == 0.5


def test_an_agents_own_adaptive_alpha_is_named_at_its_spec(
        capsys: pytest.CaptureFixture[str]) -> None:
    line = _refused(capsys, "train", "--agent", "sarsa-lambda:alpha=adaptive")
    assert line.startswith("tabrl-tui train: error: --agent 'sarsa-lambda:alpha=adaptive': "
                           "sarsa-lambda takes a fixed alpha")
    assert "--alpha: sarsa-lambda takes a fixed alpha" in _refused(
        capsys, "train", "--agent", "sarsa-lambda", "--alpha", "adaptive")


CLAIM = 'env = "cliff"\nepisodes = 500\n\n[[agent]]\nalgorithm = "sarsa"\n\n[[check]]\n'


@pytest.mark.parametrize(("table", "said"), [
    ('measure = "retrun"\nagent = "SARSA"\nat-least = 1', "measure: unknown measure 'retrun'"),
    ('measure = "return"\nagent = "Nobody"\nat-least = 1',
     "no agent 'Nobody' here (the agents: SARSA)"),
    ('measure = "return"\nagent = "SARSA"\nabove = "SARSA"\nat-most = 3',
     "give above = AGENT or a range (at-least, at-most), not both"),
    ('measure = "return"\nagent = "SARSA"\nat-least = nan', "at-least must be a number, got nan"),
    ('measure = "return"\nstep = 100\nagent = "SARSA"\nat-least = 1',
     "step belongs to a measure against time steps"),
    ('measure = "episodes"\nagent = "SARSA"\nat-least = 1',
     "episodes is against time steps: give step = N"),
    ('measure = "return"\nepisodes = "first 600"\nagent = "SARSA"\nat-least = 1',
     "episodes 'first 600', but the experiment runs 500 episodes"),
])
def test_a_claim_that_could_not_be_checked_is_refused_at_start_naming_its_table(
        capsys: pytest.CaptureFixture[str], tmp_path: Path, table: str, said: str) -> None:
    scenario = tmp_path / "claim.toml"
    scenario.write_text(CLAIM + table + "\n")
    for command in (["train"], []):
        line = _refused(capsys, *command, "--scenario", str(scenario), "--print-scenario")
        assert f"{scenario}: [[check]] 1: {said}" in line, line


def test_a_claims_state_is_checked_on_the_world(capsys: pytest.CaptureFixture[str],
                                                tmp_path: Path) -> None:
    scenario = tmp_path / "claim.toml"
    scenario.write_text('env = "maxbias"\n[[agent]]\nalgorithm = "sarsa"\n[[check]]\n'
                        'measure = "action-share:Z:left"\nepisodes = "first 5"\n'
                        'agent = "SARSA"\nat-least = 1\n')
    assert _refused(capsys, "--scenario", str(scenario)).endswith(
        f"{scenario}: [[check]] 1: measure: unknown state 'Z' (use start, A, B, end)")


def test_print_scenario_keeps_the_claims_and_the_opening_comment(
        capsys: pytest.CaptureFixture[str], tmp_path: Path) -> None:
    from tui.lab.scenario import about

    main(["--preset", "maxbias", "--print-scenario"])
    text = capsys.readouterr().out
    assert text.startswith("# Example 6.7 of Sutton & Barto (maximization bias)")
    assert text.count("[[check]]") == 4 and 'agent = "Double Q"' in text
    again = tmp_path / "again.toml"
    again.write_text(text)
    found = about(again, "again", preset=False)
    original = about(Path(__file__).parents[1] / "tui/lab/presets/maxbias.toml", "maxbias")
    assert (found.story, found.watch, found.claim) == (original.story, original.watch,
                                                       original.claim)
    assert found.checks == original.checks
    assert found.opened_with == f"--scenario {again}"


@pytest.mark.parametrize("preset", ["dyna-maze", "windy", "cliff", "sweeping"])
def test_print_scenario_keeps_the_figures_axes_greedy_and_point_checks(
        capsys: pytest.CaptureFixture[str], tmp_path: Path, preset: str) -> None:
    from tui.lab.scenario import about

    main((["train"] if preset == "sweeping" else []) + ["--preset", preset, "--print-scenario"])
    again = tmp_path / "again.toml"
    again.write_text(capsys.readouterr().out)
    found = about(again, "again", preset=False)
    original = about(Path(__file__).parents[1] / f"tui/lab/presets/{preset}.toml", preset)
    assert found.checks == original.checks and found.checks
    assert (found.figure_from, found.figure_to) == (original.figure_from, original.figure_to)


def test_a_map_a_scenario_names_is_found_beside_the_scenario(
        capsys: pytest.CaptureFixture[str], tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    folder = tmp_path / "course"
    folder.mkdir()
    (folder / "m.toml").write_text("name = \"M\"\ngrid = '''\nS..\n..G\n'''\n")
    (folder / "s.toml").write_text('env = "map:m.toml"\n\n[[agent]]\nalgorithm = "sarsa"\n'
                                   'env = "map:m.toml"\n')
    monkeypatch.chdir(tmp_path)  # (no m.toml here)
    main(["train", "--scenario", "course/s.toml", "--runs", "1", "--episodes", "2", "--json"])
    row = json.loads(capsys.readouterr().out)["results"][0]
    assert row["settings"]["env"] == "map:course/m.toml"


@pytest.mark.parametrize(("arg", "said"), [
    ("max_episode_steps=-1", "max_episode_steps is a whole number of steps >= 1, got -1"),
    ("render_mode=human", "render_mode 'human' opens a window of its own"),
])
def test_wrapper_arguments_that_cannot_work_are_refused(
        capsys: pytest.CaptureFixture[str], arg: str, said: str) -> None:
    for command in (["train"], []):
        assert said in _refused(capsys, *command, "--env-arg", arg)


def test_value_iteration_on_a_huge_map_is_left_out_and_said(
        capsys: pytest.CaptureFixture[str], tmp_path: Path) -> None:
    import time

    import agents
    from agents.planning import OPTIMAL_STATES, TooLarge

    side = 240  # 57,600 states: past the limit, quick to build
    grid = "S" + "." * (side - 1) + "\n" + ("." * side + "\n") * (side - 2) + \
        "." * (side - 1) + "G\n"
    big = tmp_path / "big.toml"
    big.write_text(f"name = \"Big\"\ngrid = '''\n{grid}'''\n")
    model = envs.transition_model(envs.make(f"map:{big}"))
    assert model.n_states > OPTIMAL_STATES
    with pytest.raises(TooLarge, match="value iteration over 57,600 states would take"):
        agents.value_iteration(model, 1.0, max_states=OPTIMAL_STATES)
    started = time.perf_counter()
    main(["train", "--env", f"map:{big}", "--runs", "1", "--episodes", "1", "--json",
          "--max-steps", "50"])
    out, err = capsys.readouterr()
    assert json.loads(out)["results"][0]["start_value_optimal"] is None
    assert "V* left out (the table's V(s₀) / V* shows —): value iteration over 57,600 " \
           "states would take minutes here" in err
    assert time.perf_counter() - started < 60
