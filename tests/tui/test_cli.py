"""tabrl-tui's command line: bad values give one line and status 2, never a traceback."""

from __future__ import annotations

import subprocess
import sys

import pytest

from tui.cli import build_parser, experiment_config


def _run(*args: str) -> subprocess.CompletedProcess[str]:
    return subprocess.run([sys.executable, "-m", "tui", *args], capture_output=True, text=True,
                          timeout=60, stdin=subprocess.DEVNULL)


@pytest.mark.parametrize(
    ("args", "message"),
    [
        (("--alpha", "2"), "--alpha must be in (0, 1] or 'adaptive', got 2.0"),
        (("--alpha", "x"), "argument --alpha: must be a number in (0, 1] or 'adaptive'"),
        (("--gamma", "1.5"), "--gamma must be in [0, 1], got 1.5"),
        (("--epsilon", "-0.1"), "--epsilon must be in [0, 1]"),
        (("--exploration", "boltzmann", "--temperature", "0"), "--temperature must be in (0, inf)"),
        (("--c", "-1"), "--c must be in [0, inf)"),
        (("--n", "0"), "--n must be an integer >= 1"),
        (("--speed", "5000"), "--speed must be an integer in [1, 1000], got 5000"),
        (("--env", "nope"), "--env: unknown env 'nope'; valid: frozenlake"),
        (("--env", "CartPole-v1"), "--env: 'CartPole-v1' has Box observations"),
        (("--agent", "td-lambda"), "--agent: unknown agent 'td-lambda'; valid: q-learning"),
        (("--agent", "sarsa",) * 5, "--agent takes 1 to 4 agents, got 5"),
        (("--schedule", "cosine"), "argument --schedule: invalid choice"),
        (("--env-arg", "slippery"), "argument --env-arg: must be KEY=VALUE, got 'slippery'"),
        (("--env", "frozenlake", "--env-arg", "bogus=1"), "--env: bad arguments for 'frozenlake'"),
    ],
)
def test_bad_values_exit_2_with_one_line(args: tuple[str, ...], message: str) -> None:
    out = _run(*args)
    assert out.returncode == 2
    assert out.stdout == ""
    lines = out.stderr.strip().splitlines()
    assert len(lines) == 1 and "Traceback" not in out.stderr
    assert lines[0].startswith("tabrl-tui: error: ") and message in lines[0]


def test_version_and_help() -> None:
    out = _run("--version")
    assert out.returncode == 0 and out.stdout.startswith("tabrl-tui 0.")
    out = _run("--help")
    assert out.returncode == 0 and "--paused" in out.stdout and "--exploration" in out.stdout


def test_options_build_the_experiment() -> None:
    args = build_parser().parse_args(
        ["--env", "windy-kings", "--agent", "expected-sarsa", "--agent", "n-step-sarsa",
         "--alpha", "adaptive", "--gamma", "0.9", "--exploration", "boltzmann",
         "--temperature", "2", "--schedule", "exponential", "--decay", "0.9", "--n", "4",
         "--seed", "7"]
    )
    config = experiment_config(args)
    assert config.env == "windy-kings" and config.agents == ("expected-sarsa", "n-step-sarsa")  # type: ignore[attr-defined]
    agent = config.make_agent("n-step-sarsa", 70, 8)  # type: ignore[attr-defined]
    assert agent.alpha == "adaptive" and agent.gamma == 0.9 and agent.n == 4
    assert agent.exploration_param == ("temperature", 2.0)
    agent.decay_epsilon()
    assert agent.exploration_param == ("temperature", pytest.approx(1.8))


def test_env_args_reach_the_env() -> None:
    from tui.simulation import Simulation

    args = build_parser().parse_args(["--env", "frozenlake", "--env-arg", "is_slippery=false",
                                      "--env-arg", "map_name=8x8"])
    config = experiment_config(args)
    assert config.env_kwargs == {"is_slippery": False, "map_name": "8x8"}
    lane = Simulation(config).lanes[0]
    assert lane.layout.rows == 8 and not lane.layout.slippery
