"""Experiments written down: agent specs, scenario files, --print-scenario, studies in train."""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

import pytest

from tui.cli import main

BAD = "tabrl-tui: error: "


def _run(*args: str) -> subprocess.CompletedProcess[str]:
    return subprocess.run([sys.executable, "-m", "tui", *args], capture_output=True, text=True,
                          timeout=120, stdin=subprocess.DEVNULL)


def _one_line_error(out: subprocess.CompletedProcess[str]) -> str:
    assert out.returncode == 2, (out.stdout, out.stderr)
    assert out.stdout == "" and "Traceback" not in out.stderr
    lines = out.stderr.strip().splitlines()
    assert len(lines) == 1, out.stderr
    return lines[0]


GOOD = """
env = "cliff"
seed = 3
alpha = 0.5

[[agent]]
algorithm = "q-learning"

[[agent]]
algorithm = "sarsa"
alpha = 0.2
"""


@pytest.mark.parametrize(
    ("text", "message"),
    [
        ("env = \n", "not valid TOML: "),
        ("env = \n", "(at line 1, column 7)"),
        ("alpah = 0.5\n[[agent]]\nalgorithm = 'sarsa'\n", "unknown key 'alpah' (did you mean 'alpha'?)"),
        ("[agents]\nalgorithm = 'sarsa'\n", "unknown table [agents] (did you mean 'agent'?)"),
        ("gamma = 'high'\n", "gamma must be a number in [0, 1], got 'high'"),
        ("seed = 1.5\n", "seed must be an integer >= 0, got 1.5"),
        ("[[agent]]\nalgorithm = 'sarsa'\n[[agent]]\nalgorithm = 'sarsa'\nalpha = 1.5\n",
         "[[agent]] 2: alpha must be in (0, 1] or 'adaptive', got 1.5"),
        ("[[agent]]\nalpha = 0.5\n", "[[agent]] 1: algorithm is missing"),
        ("[[agent]]\nalgorithm = 'sarsa'\nalpah = 0.5\n",
         "[[agent]] 1: unknown key 'alpah' (did you mean 'alpha'?)"),
        ("[[agent]]\nalgorithm = 'sarsaa'\n", "[[agent]] 1: 'sarsaa' is not an algorithm"),
        ("[[agent]]\nalgorithm = 'sarsa'\nenv = 'nope'\n", "[[agent]] 1: unknown env 'nope'"),
        ("[[agent]]\nalgorithm = 'sarsa'\nschedule = 'cosine'\n",
         "[[agent]] 1: schedule must be one of constant, linear, exponential, step"),
        ("agent = []\n", "no agent: write at least one [[agent]] table"),
        ("[agent]\nalgorithm = 'sarsa'\n", "agent must be an array of tables: write [[agent]]"),
        ("env-args = 3\n", "env-args must be a table"),
        ("alpha = [0.1, 0.5]\n", "alpha has 2 values; a list runs a study, in tabrl-tui train"),
        ("env = 'nope'\n", "unknown env 'nope'"),
        ("[[agent]]\nalgorithm='sarsa'\n" * 5, "the app shows 1 to 4 agents, got 5"),
        ("[[agent]]\nalgorithm = 'sarsa'\nenv-args = { is_slippery = false }\n",
         "[[agent]] 1: env-args needs env"),
        ("[[agent]]\nalgorithm = 'sarsa'\nenv = 'frozenlake'\nenv-args = { bogus = 1 }\n",
         "[[agent]] 1: bad arguments for 'frozenlake'"),
        ("speed = 0\n", "speed must be an integer in [1, 1000], got 0"),
        ("measure = 3\n", "measure must be an array of tables: write [[measure]]"),
        ("[[measure]]\nname = 'x'\nruns = 0\nepisodes = 5\n",
         "[[measure]] 1: runs must be an integer >= 1, got 0"),
        ("[[measure]]\nname = 'x'\nruns = 2\n", "[[measure]] 1: episodes is missing"),
        ("[[measure]]\nname = 'x'\nruns = 2\nepisodes = 5\nrun = 3\n",
         "[[measure]] 1: unknown key 'run' (did you mean 'runs'?)"),
        ("[[measure]]\nname = 'x'\nruns = 100000\nepisodes = 1000\n",
         "[[measure]] 1: runs x episodes must be at most 10,000,000, got 100,000,000"),
        ("[[measure]]\nname = 'x'\nruns = 2\nepisodes = 5\n"
         "[[measure]]\nname = 'x'\nruns = 2\nepisodes = 5\n",
         "[[measure]] 2: a second measure named 'x'"),
        ("[[measure]]\nname = 'x'\nruns = 2\nepisodes = 5\nuntil = 'optimal'\n",
         "[[measure]] 1: until takes near-optimal, got 'optimal'"),
        ("[[measure]]\nname = 'x'\nruns = 2\nepisodes = 5\nwithin = 0.1\n",
         "[[measure]] 1: within belongs to a measure with until"),
        ("[[measure]]\nname = 'x'\nruns = 2\nepisodes = 5\nuntil = 'near-optimal'\n"
         "within = -1\n", "[[measure]] 1: within must be a number from 0 to 10"),
    ],
)
def test_bad_scenarios_give_one_line_naming_the_file(tmp_path: Path, text: str, message: str) -> None:
    path = tmp_path / "bad.toml"
    path.write_text(text)
    line = _one_line_error(_run("--scenario", str(path)))
    assert line.startswith(BAD + str(path)) and message in line, line


def test_options_on_the_command_line_override_the_file(tmp_path: Path) -> None:
    from tui.cli.app_options import app_config, build_parser

    path = tmp_path / "s.toml"
    path.write_text(GOOD)
    config, speed = app_config(build_parser().parse_args(["--scenario", str(path)]))
    assert config.seed == 3 and speed == 20
    assert [a.settings.alpha for a in config.resolved()] == [0.5, 0.2]
    assert [a.label for a in config.resolved()] == ["Q-learning", "SARSA · alpha=0.2"]
    config, speed = app_config(build_parser().parse_args(
        ["--scenario", str(path), "--alpha", "0.3", "--seed", "4", "--speed", "100"]))
    assert config.seed == 4 and speed == 100
    assert [a.settings.alpha for a in config.resolved()] == [0.3, 0.2]  # the spec's own stays
    config, _ = app_config(build_parser().parse_args(["--scenario", str(path), "--agent", "double-q"]))
    assert config.algorithms == ("double-q",)  # --agent replaces the file's agents


def _json(capsys: pytest.CaptureFixture[str], *argv: str) -> dict:
    main(["train", *argv, "--json"])
    out = json.loads(capsys.readouterr().out)
    for row in out["results"]:
        row.pop("updates_per_second")
    return out


def test_print_scenario_gives_a_file_that_runs_the_same(tmp_path: Path,
                                                         capsys: pytest.CaptureFixture[str]) -> None:
    argv = ["--env", "windy", "--episodes", "30", "--runs", "6", "--seed", "5",
            "--alpha", "0.2,0.5", "--epsilon", "0.2",
            "--agent", "sarsa", "--agent", "q-learning:schedule=linear,rate=0.01,label=decaying",
            "--agent", "expected-sarsa:env=windy-kings", "--agent", "n-step-sarsa:n=2"]
    main(["train", *argv, "--print-scenario"])
    text = capsys.readouterr().out
    assert 'alpha = [0.2, 0.5]' in text and 'label = "decaying"' in text
    path = tmp_path / "printed.toml"
    path.write_text(text)
    assert _json(capsys, "--scenario", str(path)) == _json(capsys, *argv)
    # and the app's printed scenario opens the same experiment
    app_argv = ["--env", "frozenlake", "--env-arg", "is_slippery=false", "--speed", "7",
                "--agent", "sarsa:alpha=0.3", "--agent", "q-learning:exploration=ucb,c=1.5"]
    main([*app_argv, "--print-scenario"])
    path.write_text(capsys.readouterr().out)
    from tui.cli.app_options import app_config, build_parser

    direct = app_config(build_parser().parse_args(app_argv))
    printed = app_config(build_parser().parse_args(["--scenario", str(path)]))
    assert printed == direct and printed[0].resolved() == direct[0].resolved()


def test_a_study_over_categorical_settings(capsys: pytest.CaptureFixture[str]) -> None:
    out = _json(capsys, "--env", "cliff", "--agent", "q-learning", "--epsilon", "1",
                "--schedule", "linear,exponential,step", "--rate", "0.004", "--decay", "0.99",
                "--k", "20", "--episodes", "200", "--runs", "10")
    rows = out["results"]
    assert [r["settings"]["schedule"] for r in rows] == ["linear", "exponential", "step"]
    # each row names what varies: the schedule and the one parameter it uses
    assert rows[0]["varied"] == {"schedule": "linear", "decay": None, "rate": 0.004, "k": None}
    assert rows[2]["varied"]["k"] == 20.0
    for row in rows:  # the complete settings: one row is enough to rerun it
        spec = row["settings"]
        assert set(spec) >= {"algorithm", "label", "env", "alpha", "gamma", "epsilon",
                             "exploration", "temperature", "c", "schedule", "epsilon-min",
                             "decay", "rate", "k", "n", "init-value"}
    envs_ = _json(capsys, "--env", "windy,windy-kings", "--agent", "sarsa", "--episodes", "50",
                  "--runs", "5")
    assert [r["env"] for r in envs_["results"]] == ["tabrl/WindyGridworld-v0"] * 2
    assert [r["varied"]["env"] for r in envs_["results"]] == ["windy", "windy-kings"]
    expl = _json(capsys, "--exploration", "epsilon,boltzmann,ucb", "--agent", "q-learning",
                 "--episodes", "20", "--runs", "3")
    assert [r["params"]["exploration"] for r in expl["results"]] == ["epsilon", "boltzmann", "ucb"]


def test_an_agent_that_sets_a_studied_value_runs_once(capsys: pytest.CaptureFixture[str]) -> None:
    out = _json(capsys, "--alpha", "0.1,0.5", "--agent", "sarsa", "--agent", "q-learning:alpha=0.3",
                "--episodes", "20", "--runs", "3")
    assert [(r["agent"], r["params"]["alpha"]) for r in out["results"]] == [
        ("sarsa", 0.1), ("q-learning", 0.3), ("sarsa", 0.5)]


def test_a_json_row_reruns_exactly(capsys: pytest.CaptureFixture[str]) -> None:
    import envs
    from agents.batch import run_batch
    from tui.lab.config import AgentSettings
    from tui.lab.settings import BY_KEY

    out = _json(capsys, "--env", "cliff", "--agent", "expected-sarsa:alpha=0.4,epsilon=0.2",
                "--episodes", "40", "--runs", "4", "--seed", "9")
    row = out["results"][0]
    spec = row["settings"]
    settings = AgentSettings.from_keys({k: v for k, v in spec.items() if k in BY_KEY})
    env = envs.make(spec["env"])
    model = envs.transition_model(env)
    agent = settings.make_agent(spec["algorithm"], model.n_states, model.n_actions)
    again = run_batch(model, agent, runs=4, episodes=40, seed=row["seed"])
    assert again.returns.mean(axis=0).tolist() == row["returns_mean"]


def test_train_bad_specs_and_files(tmp_path: Path) -> None:
    line = _one_line_error(_run("train", "--agent", "sarsa:gama=0.9"))
    assert line.startswith("tabrl-tui train: error: --agent 'sarsa:gama=0.9': unknown key 'gama'")
    assert "(did you mean 'gamma'?)" in line
    path = tmp_path / "t.toml"
    path.write_text("episodes = 0\n")
    line = _one_line_error(_run("train", "--scenario", str(path)))
    assert f"{path}: episodes must be an integer >= 1, got 0" in line
    path.write_text("[[agent]]\nalgorithm = 'sarsa'\nalpha = [0.1, 0.2]\n")
    line = _one_line_error(_run("train", "--scenario", str(path)))
    assert "[[agent]] 1: alpha must be one value; a list runs a study in the shared settings" in line


def test_an_agent_on_its_own_env_takes_its_own_env_args(tmp_path: Path) -> None:
    from tui.cli.app_options import app_config, build_parser
    from tui.lab.simulation import Simulation

    path = tmp_path / "own.toml"
    path.write_text("env = 'frozenlake'\n[env-args]\nmap_name = '8x8'\n"
                    "[[agent]]\nalgorithm = 'sarsa'\n"
                    "[[agent]]\nalgorithm = 'sarsa'\nenv = 'frozenlake'\n"
                    "env-args = { is_slippery = false }\n")
    config, _ = app_config(build_parser().parse_args(["--scenario", str(path)]))
    shared, own = Simulation(config).lanes
    assert shared.layout.rows == 8 and shared.layout.slippery
    assert own.layout.rows == 4 and not own.layout.slippery
    assert own.label == "SARSA · env=frozenlake"


def test_measures_belong_to_train_and_set_its_sizes(tmp_path: Path,
                                                    capsys: pytest.CaptureFixture[str]) -> None:
    path = tmp_path / "study.toml"
    path.write_text("env = 'cliff'\nalpha = [0.2, 0.5]\n[[agent]]\nalgorithm = 'sarsa'\n"
                    "[[measure]]\nname = 'first'\nruns = 4\nepisodes = 20\n")
    line = _one_line_error(_run("--scenario", str(path)))
    assert "its [[measure]] tables are for tabrl-tui train" in line
    assert f"tabrl-tui train --scenario {path}" in line
    out = _run("train", "--scenario", str(path), "--runs", "3")
    assert out.returncode == 2 and out.stderr.count("\n") == 1
    assert "--runs: the [[measure]] tables set runs and episodes" in out.stderr
    # printed back, the study (measures included) runs the same points
    main(["train", "--scenario", str(path), "--print-scenario"])
    printed = tmp_path / "printed.toml"
    printed.write_text(capsys.readouterr().out)
    runs = []
    for scenario in (path, printed):
        main(["train", "--scenario", str(scenario), "--json", "--csv", str(tmp_path / "p.csv")])
        data = json.loads(capsys.readouterr().out)
        runs.append([(p["label"], p["measure"], p["mean_return"]) for p in data["points"]])
    assert runs[0] == runs[1] and len(runs[0]) == 2


def test_agent_settings_are_the_settings_table() -> None:
    """One definition: AgentSettings has the table's fields with its defaults (the
    algorithms' own settings among them, made from agents.params), and every setting has
    one name (the key with underscores)."""
    import dataclasses

    from agents.params import PARAMS
    from tui.lab.config import AgentSettings
    from tui.lab.settings import AGENT_SETTINGS

    fields = {f.name: f.default for f in dataclasses.fields(AgentSettings)}
    assert fields == {s.field: s.default for s in AGENT_SETTINGS}
    assert {p.field for p in PARAMS.values()} <= set(fields)
    # (lambda is the one exception: a Python keyword, its field is lam)
    assert all(s.field == s.key.replace("-", "_") or (s.key, s.field) == ("lambda", "lam")
               for s in AGENT_SETTINGS)
    schedule = AgentSettings(schedule="linear", epsilon=0.5, epsilon_min=0.2).schedule_for()
    assert schedule.value(10_000) == 0.2  # the floor reaches the schedule under its one name
