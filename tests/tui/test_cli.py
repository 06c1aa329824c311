"""tabrl-tui's command line: bad values give one line and status 2, never a traceback."""

from __future__ import annotations

import subprocess
import sys

import pytest

from tui.cli.app_options import app_config, build_parser


def _run(*args: str) -> subprocess.CompletedProcess[str]:
    return subprocess.run([sys.executable, "-m", "tui", *args], capture_output=True, text=True,
                          timeout=60, stdin=subprocess.DEVNULL)


def _config(*argv: str):  # noqa: ANN202
    return app_config(build_parser().parse_args(list(argv)))


@pytest.mark.parametrize(
    ("args", "message"),
    [
        (("--alpha", "2"), "--alpha must be in (0, 1] or 'adaptive', got 2.0"),
        (("--alpha", "x"), "--alpha must be a number in (0, 1] or 'adaptive', got 'x'"),
        (("--alpha", "0.1,0.5"), "--alpha: a comma-separated list runs a study, in tabrl-tui train"),
        (("--gamma", "1.5"), "--gamma must be in [0, 1], got 1.5"),
        (("--epsilon", "-0.1"), "--epsilon must be in [0, 1]"),
        (("--exploration", "boltzmann", "--temperature", "0"), "--temperature must be in (0, inf)"),
        (("--exploration", "boltzman"), "--exploration must be one of epsilon, boltzmann, ucb, "
                                        "got 'boltzman' (did you mean 'boltzmann'?)"),
        (("--c", "-1"), "--c must be in [0, inf)"),
        (("--n", "0"), "--n must be an integer in [1, 100000]"),
        (("--n", "2.5"), "--n must be an integer in [1, 100000], got '2.5'"),
        (("--init-value", "inf"), "--init-value must be in [-1e+12, 1e+12], got inf"),
        (("--seed", "-1"), "--seed must be an integer >= 0, got -1"),
        (("--speed", "5000"), "--speed must be an integer in [1, 1000], got 5000"),
        (("--env", "nope"), "--env: unknown env 'nope'; valid: frozenlake"),
        (("--env", "CartPole-v1"), "--env: 'CartPole-v1' has Box observations"),
        (("--agent", "td-lambda"), "--agent 'td-lambda': 'td-lambda' is not an algorithm; valid: q-learning"),
        (("--agent", "sarsa",) * 5, "--agent: the app shows 1 to 4 agents, got 5"),
        (("--schedule", "cosine"), "--schedule must be one of constant, linear, exponential, step"),
        (("--env-arg", "slippery"), "argument --env-arg: must be KEY=VALUE, got 'slippery'"),
        (("--env", "frozenlake", "--env-arg", "bogus=1"), "--env: bad arguments for 'frozenlake'"),
        # agent specs: the spec, the key, the range or the choices
        (("--agent", "q-learning:alpha=1.5"),
         "--agent 'q-learning:alpha=1.5': alpha must be in (0, 1] or 'adaptive', got 1.5"),
        (("--agent", "q-learning:alpah=0.1"),
         "--agent 'q-learning:alpah=0.1': unknown key 'alpah'; valid: alpha, gamma"),
        (("--agent", "q-learning:alpah=0.1"), "(did you mean 'alpha'?)"),
        (("--agent", "sarsa:schedule=linar"),
         "--agent 'sarsa:schedule=linar': schedule must be one of constant, linear, exponential, "
         "step, got 'linar' (did you mean 'linear'?)"),
        (("--agent", "sarsa:alpha=0.1,0.5"), "--agent 'sarsa:alpha=0.1,0.5': '0.5' is not KEY=VALUE"),
        (("--agent", "sarsa:"), "--agent 'sarsa:': nothing after ':'"),
        (("--agent", "qlearnin"), "(did you mean"),
        (("--agent", "sarsa:env=nope"), "--agent 'sarsa:env=nope': unknown env 'nope'"),
        (("--agent", "sarsa:n=0"), "--agent 'sarsa:n=0': n must be an integer in [1, 100000], "
                                   "got 0"),
        (("--preset", "clif"), "--preset: unknown preset 'clif'; valid: cliff, frozenlake"),
        (("--preset", "cliff", "--scenario", "x.toml"), "--preset and --scenario: give one of them"),
        (("--scenario", "/nonexistent/x.toml"), "--scenario: /nonexistent/x.toml: no such file"),
        (("--metric", "nope"), "--metric: unknown measure 'nope'; known: return, length"),
        (("--average", "-1"), "--average must be an integer in [0, 100000], got -1"),
        (("--average", "many"), "--average must be an integer in [0, 100000], got 'many'"),
        (("--metric", "action-share:A:left"), "--metric: unknown state 'A' (use start, "),
        (("--preset", "maxbias", "--metric", "success"), "--metric: success: this world has "
                                                        "no goal"),
        (("--planning-steps", "-1"), "--planning-steps must be an integer in [0, 10000], got -1"),
        (("--kappa", "-1"), "--kappa must be in [0, 1e+06], got -1.0"),
        (("--lambda", "2"), "--lambda must be in [0, 1], got 2.0"),
        (("--trace", "dutch"), "--trace must be one of replacing, accumulating, got 'dutch'"),
        (("--agent", "sarsa:lambda=0.5"), "lambda is for sarsa-lambda, q-lambda and "
                                          "true-online-sarsa; sarsa does not take it"),
        (("--agent", "q-learning:planning-steps=3"), "planning-steps is for dyna-q, dyna-q-plus "
                                                     "and prioritized-sweeping; q-learning does "
                                                     "not take it"),
        (("--agent", "dyna-q:theta=0.1"), "theta is prioritized sweeping's; dyna-q does not "
                                          "take it"),
        (("--theta", "-1"), "--theta must be in [0, 1e+06], got -1.0"),
        (("--agent", "prioritized-sweeping:planning-steps=0"), "prioritized-sweeping takes "
                                                               "planning_steps of at least 1"),
        (("--env", "dyna-maze-12x"), "scale must be a whole number from 1 to 10, got 12"),
        (("--env", "dyna-maze", "--env-arg", "scale=big"), "scale is a whole number from 1 to 10"),
        (("--agent", "dyna-q:kappa=0.1"), "kappa is Dyna-Q+'s; dyna-q does not take it"),
        (("--agent", "true-online-sarsa:trace=replacing"), "trace is for sarsa-lambda and "
                                                           "q-lambda; true-online-sarsa does not "
                                                           "take it"),
        (("--agent", "sarsa-lambda", "--alpha", "adaptive"), "sarsa-lambda takes a fixed alpha "
                                                             "in (0, 1], not 'adaptive'"),
    ],
)
def test_bad_values_exit_2_with_one_line(args: tuple[str, ...], message: str) -> None:
    out = _run(*args)
    assert out.returncode == 2, out.stderr
    assert out.stdout == ""
    lines = out.stderr.strip().splitlines()
    assert len(lines) == 1 and "Traceback" not in out.stderr, out.stderr
    assert lines[0].startswith("tabrl-tui: error: ") and message in lines[0], lines[0]


def test_version_and_help() -> None:
    out = _run("--version")
    assert out.returncode == 0 and out.stdout.startswith("tabrl-tui 0.")
    out = _run("--help")
    assert out.returncode == 0 and "--paused" in out.stdout and "--exploration" in out.stdout
    assert "--preset" in out.stdout and "--print-scenario" in out.stdout


def test_options_build_the_experiment() -> None:
    config, speed = _config(
        "--env", "windy-kings", "--agent", "expected-sarsa", "--agent", "n-step-sarsa",
        "--alpha", "adaptive", "--gamma", "0.9", "--exploration", "boltzmann",
        "--temperature", "2", "--schedule", "exponential", "--decay", "0.9", "--n", "4",
        "--seed", "7", "--speed", "50")
    assert speed == 50 and config.seed == 7
    assert config.env == "windy-kings" and config.algorithms == ("expected-sarsa", "n-step-sarsa")
    lane = config.resolved()[1]
    assert lane.label == "4-step SARSA" and lane.env == "windy-kings"
    agent = lane.make_agent(70, 8)
    assert agent.alpha == "adaptive" and agent.gamma == 0.9 and agent.n == 4  # type: ignore[attr-defined]
    assert agent.exploration_param == ("temperature", 2.0)
    agent.decay_epsilon()
    assert agent.exploration_param == ("temperature", pytest.approx(1.8))


@pytest.mark.parametrize(
    ("argv", "expected"),
    [
        # command lines that worked before agent specs keep their meaning
        ((), [("q-learning", "Q-learning", {"alpha": 0.5, "gamma": 1.0, "epsilon": 0.1})] +
         [("sarsa", "SARSA", {"alpha": 0.5, "gamma": 1.0, "epsilon": 0.1})]),
        (("--agent", "sarsa", "--alpha", "0.1"), [("sarsa", "SARSA", {"alpha": 0.1})]),
        (("--env", "taxi", "--agent", "q-learning", "--alpha", "adaptive", "--gamma", "0.99"),
         [("q-learning", "Q-learning", {"alpha": "adaptive", "gamma": 0.99})]),
        (("--env", "maxbias", "--agent", "q-learning", "--agent", "double-q", "--alpha", "0.1"),
         [("q-learning", "Q-learning", {"alpha": 0.1}), ("double-q", "Double Q", {"alpha": 0.1})]),
        (("--env", "frozenlake", "--exploration", "boltzmann", "--temperature", "0.5",
          "--schedule", "exponential"),
         [("q-learning", "Q-learning", {"exploration": "boltzmann", "temperature": 0.5,
                                        "schedule": "exponential", "decay": 0.995})] * 1 +
         [("sarsa", "SARSA", {"exploration": "boltzmann", "temperature": 0.5})]),
        (("--agent", "n-step-sarsa", "--n", "5"), [("n-step-sarsa", "5-step SARSA", {"n": 5})]),
    ],
)
def test_old_command_lines_keep_their_meaning(argv: tuple[str, ...], expected: list) -> None:
    config, _ = _config(*argv)
    resolved = config.resolved()
    assert len(resolved) == len(expected)
    for agent, (algorithm, label, settings) in zip(resolved, expected, strict=True):
        assert (agent.algorithm, agent.label) == (algorithm, label)
        for key, value in settings.items():
            assert getattr(agent.settings, key) == value


def test_agent_specs_override_the_shared_settings() -> None:
    config, _ = _config(
        "--env", "cliff", "--epsilon", "1",
        "--agent", "q-learning:schedule=linear,rate=0.004",
        "--agent", "q-learning:schedule=exponential,decay=0.99",
        "--agent", "q-learning:schedule=step,k=20",
        "--agent", "q-learning:epsilon=0.1")
    agents = config.resolved()
    assert [a.label for a in agents] == [
        "Q-learning · schedule=linear, rate=0.004", "Q-learning · schedule=exponential, decay=0.99",
        "Q-learning · schedule=step, k=20", "Q-learning · epsilon=0.1"]
    linear = agents[0].make_agent(48, 4)
    assert linear.schedule.value(0) == 1.0 and linear.schedule.value(100) == pytest.approx(0.6)
    assert agents[3].make_agent(48, 4).schedule.value(400) == 0.1
    assert agents[1].settings.epsilon == 1.0  # the shared value where the spec is silent


def test_labels_are_unique_and_envs_per_agent() -> None:
    config, _ = _config("--agent", "sarsa", "--agent", "sarsa", "--agent", "sarsa:env=windy-kings",
                        "--agent", "sarsa:label=mine,alpha=0.2", "--env", "windy")
    labels = [a.label for a in config.resolved()]
    assert labels == ["SARSA", "SARSA #2", "SARSA · env=windy-kings", "mine"]
    assert [a.env for a in config.resolved()] == ["windy", "windy", "windy-kings", "windy"]


def test_env_args_reach_the_env() -> None:
    from tui.lab.simulation import Simulation

    config, _ = _config("--env", "frozenlake", "--env-arg", "is_slippery=false",
                        "--env-arg", "map_name=8x8")
    assert config.env_kwargs == {"is_slippery": False, "map_name": "8x8"}
    lane = Simulation(config).lanes[0]
    assert lane.layout.rows == 8 and not lane.layout.slippery


def test_agents_on_different_envs_get_their_own_grids() -> None:
    from tui.lab.simulation import Simulation

    config, _ = _config("--env", "windy", "--agent", "sarsa", "--agent", "sarsa:env=windy-kings",
                        "--agent", "q-learning:env=cliff")
    sim = Simulation(config)
    assert [lane.agent.n_actions for lane in sim.lanes] == [4, 8, 4]
    assert [lane.layout.rows for lane in sim.lanes] == [7, 7, 4]
    sim.step(30)
    assert all(lane.total_steps == 30 for lane in sim.lanes)
    assert sim.env_id == "tabrl/WindyGridworld-v0 + CliffWalking-v1"


def test_presets_command_lists_every_preset() -> None:
    out = _run("presets")
    assert out.returncode == 0
    lines = out.stdout.splitlines()[:18]
    names = [line.split()[0] for line in lines]
    assert names == ["cliff", "frozenlake", "windy", "windy-moves", "maxbias", "epsilon-schedules",
                     "double-q", "n-step", "adaptive-alpha", "exploration", "dyna-maze",
                     "blocking-maze", "shortcut-maze", "sweeping", "traces", "tree-backup",
                     "q-sigma", "figure-6.3"]
    assert "7.5: 3-step tree backup" in out.stdout and "7.6: 3-step Q(σ)" in out.stdout
    assert "Figure 8.2" in out.stdout and "Figure 8.5" in out.stdout
    assert "Example 6.6" in out.stdout
    assert "[tabrl-tui train only] Figure 6.3" in lines[-1]


def test_a_train_only_preset_is_refused_by_the_app_with_the_command_to_use() -> None:
    out = _run("--preset", "figure-6.3")
    assert out.returncode == 2
    assert out.stderr.count("\n") == 1 and "tabrl-tui train --preset figure-6.3" in out.stderr


def test_a_narrow_panel_title_keeps_the_label_and_the_exploration_value() -> None:
    from tui.lab.simulation import Simulation
    from tui.ui.format import lane_title

    config, _ = _config("--agent", "q-learning:schedule=linear,rate=0.004", "--epsilon", "1")
    lane = Simulation(config).lanes[0]
    full = "Q-learning · schedule=linear, rate=0.004 · α 0.50 γ 1.00 ε 1.000"
    assert lane_title(lane) == lane_title(lane, len(full)) == full
    assert lane_title(lane, 50) == "Q-learning · schedule=linear, rate=0.004 · ε 1.000"
