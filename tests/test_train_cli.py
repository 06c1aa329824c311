"""``tabrl-tui train``: tables, JSON, CSV, studies, plots, errors and Ctrl-C."""

from __future__ import annotations

import json
import signal
import subprocess
import sys
import time
from pathlib import Path

import gymnasium as gym
import pytest

from tui.cli import main

BASE = ["train", "--env", "cliff", "--agent", "q-learning", "--agent", "sarsa",
        "--alpha", "0.5", "--gamma", "1", "--epsilon", "0.1", "--seed", "0"]


def _json(capsys: pytest.CaptureFixture[str], *extra: str) -> dict:
    main([*BASE, *extra, "--json"])
    return json.loads(capsys.readouterr().out)


def test_the_books_cliff_numbers_from_the_command(capsys: pytest.CaptureFixture[str]) -> None:
    out = _json(capsys, "--episodes", "500", "--runs", "100")
    assert set(out) == {"env", "episodes", "runs", "seed", "results"}
    assert (out["env"], out["episodes"], out["runs"], out["seed"]) == ("CliffWalking-v1", 500, 100, 0)
    q, sarsa = out["results"]
    assert (q["agent"], sarsa["agent"]) == ("q-learning", "sarsa")
    for row in (q, sarsa):
        assert {"agent", "params", "mean_return_last_100", "ci95_last_100", "returns_mean",
                "lengths_mean", "greedy_return", "updates_per_second"} <= set(row)
        assert len(row["returns_mean"]) == len(row["lengths_mean"]) == 500
        lo, hi = row["ci95_last_100"]
        assert lo < row["mean_return_last_100"] < hi
    assert q["params"] == {"alpha": 0.5, "gamma": 1.0, "exploration": "epsilon",
                           "schedule": "constant", "epsilon": 0.1}
    assert -55 < q["mean_return_last_100"] < -45 and -30 < sarsa["mean_return_last_100"] < -22
    assert q["greedy_return"] == -13.0 and q["success_rate_last_100"] == 1.0


def test_same_seed_same_numbers_to_the_last_digit(capsys: pytest.CaptureFixture[str]) -> None:
    a = _json(capsys, "--episodes", "50", "--runs", "20")
    b = _json(capsys, "--episodes", "50", "--runs", "20")
    for row in a["results"] + b["results"]:
        row.pop("updates_per_second")
    assert a == b
    c = _json(capsys, "--episodes", "50", "--runs", "20", "--seed", "1")
    assert c["results"][0]["returns_mean"] != a["results"][0]["returns_mean"]


def test_table_and_parameter_study(capsys: pytest.CaptureFixture[str]) -> None:
    main(["train", "--env", "windy", "--agent", "sarsa", "--alpha", "0.1,0.5", "--runs", "10",
          "--episodes", "100"])
    out = capsys.readouterr().out
    assert "tabrl/WindyGridworld-v0 · 10 runs × 100 episodes" in out
    assert out.count("SARSA") == 2 and "alpha" in out and "0.1" in out and "0.5" in out
    study = _json(capsys, "--alpha", "0.1,0.5,1.0", "--runs", "5", "--episodes", "30")
    assert [r["params"]["alpha"] for r in study["results"]] == [0.1, 0.1, 0.5, 0.5, 1.0, 1.0]


def test_csv_is_written_whole(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    path = tmp_path / "curves.csv"
    main([*BASE, "--runs", "8", "--episodes", "40", "--csv", str(path)])
    capsys.readouterr()
    lines = path.read_text().splitlines()
    assert lines[0].startswith("agent,episode,return_mean,return_std,return_ci95_low")
    assert len(lines) == 1 + 2 * 40
    assert lines[1].startswith("q-learning,1,")
    assert [p.name for p in tmp_path.iterdir()] == ["curves.csv"]  # no temporary left


def test_plot_draws_curves(capsys: pytest.CaptureFixture[str]) -> None:
    main([*BASE, "--runs", "5", "--episodes", "60", "--plot"])
    out = capsys.readouterr().out
    assert "mean return per episode" in out and "Q-learning" in out and "episode" in out


@pytest.mark.parametrize(
    ("args", "message"),
    [
        (["--episodes", "0"], "--episodes must be an integer >= 1, got 0"),
        (["--runs", "0"], "--runs must be an integer >= 1, got 0"),
        (["--env", "nope"], "--env: unknown env 'nope'"),
        (["--env", "CartPole-v1"], "--env: 'CartPole-v1' has Box observations"),
        (["--agent", "td-lambda"], "--agent 'td-lambda': 'td-lambda' is not an algorithm"),
        (["--alpha", "0.5,7"], "--alpha must be in (0, 1] or 'adaptive', got 7.0"),
        (["--gamma", "x"], "--gamma must be a number in [0, 1], got 'x'"),
        (["--csv", "/nonexistent-folder/out.csv"], "--csv: folder /nonexistent-folder does not exist"),
        (["--csv", "/"], "--csv: / is a directory"),
    ],
)
def test_bad_values_exit_2_with_one_line(args: list[str], message: str) -> None:
    out = subprocess.run([sys.executable, "-m", "tui", "train", "--runs", "2", "--episodes", "2",
                          *args], capture_output=True, text=True, timeout=300,
                         stdin=subprocess.DEVNULL)
    assert out.returncode == 2, out.stderr
    lines = out.stderr.strip().splitlines()
    assert len(lines) == 1 and "Traceback" not in out.stderr, out.stderr
    assert message in lines[0]


class _NoTable(gym.Env):
    """A Discrete env with no P: the batch engine cannot describe it."""

    observation_space = gym.spaces.Discrete(2)
    action_space = gym.spaces.Discrete(2)

    def reset(self, *, seed: int | None = None, options: dict | None = None) -> tuple:
        super().reset(seed=seed)
        return 0, {}

    def step(self, action: int) -> tuple:
        return 1, 0.0, True, False, {}


def test_an_env_without_a_full_model_is_refused(capsys: pytest.CaptureFixture[str]) -> None:
    if "tabrl-test/NoTable-v0" not in gym.registry:
        gym.register("tabrl-test/NoTable-v0", entry_point=_NoTable)
    with pytest.raises(SystemExit) as exit_info:
        main(["train", "--env", "tabrl-test/NoTable-v0"])
    assert exit_info.value.code == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "no transition table P" in err[0]


ANNOUNCE = (
    # the child says on stderr when the compiled kernel first runs (after the imports and
    # the compile, however long a cold cache makes that), so Ctrl-C lands inside it
    "import sys\n"
    "import agents.batch as _batch\n"
    "_run = _batch._interruptible\n"
    "def _announce(*args, _said=[], **kwargs):\n"
    "    if not _said:\n"
    "        _said.append(1)\n"
    "        sys.stderr.write('kernel running\\n')\n"
    "        sys.stderr.flush()\n"
    "    return _run(*args, **kwargs)\n"
    "_batch._interruptible = _announce\n"
)


def _without_progress(err: str) -> list[str]:
    """stderr's lines, less the progress lines a long run writes off a terminal."""
    return [line for line in err.strip().splitlines() if " runs (" not in line]


def _interrupt_inside_the_kernel(code: str) -> tuple[subprocess.Popen[str], float]:
    """Start ``code``, wait until its kernel runs, let it run a second, send Ctrl-C; returns
    the process (finished) and the seconds from the signal to its exit."""
    proc = subprocess.Popen([sys.executable, "-c", ANNOUNCE + code], stdout=subprocess.PIPE,
                            stderr=subprocess.PIPE, text=True, stdin=subprocess.DEVNULL)
    assert proc.stderr is not None
    line = proc.stderr.readline()
    while line.startswith("tabrl-tui train: ") and " s" in line:  # progress (a cold compile)
        line = proc.stderr.readline()
    assert line == "kernel running\n"
    time.sleep(1.0)
    assert proc.poll() is None  # still at work: the signal lands inside the kernel
    proc.send_signal(signal.SIGINT)
    sent = time.perf_counter()
    proc.wait(timeout=60)
    return proc, time.perf_counter() - sent


def test_ctrl_c_stops_cleanly_with_status_130(tmp_path: Path) -> None:
    path = tmp_path / "never.csv"
    # a tiny step size keeps Taxi's episodes at their 200-step limit: a long run on any
    # machine (about 1.6e9 updates), in chunks of a few seconds
    proc, _ = _interrupt_inside_the_kernel(
        "from tui.cli import main\n"
        f"main(['train', '--env', 'taxi', '--alpha', '0.001', '--runs', '400', '--episodes',"
        f" '20000', '--csv', {str(path)!r}])\n")
    err = _without_progress(proc.stderr.read() if proc.stderr else "")
    assert proc.returncode == 130, err
    assert err == ["tabrl-tui train: interrupted"]
    assert list(tmp_path.iterdir()) == []  # no half-written file


ENDLESS = '''
import gymnasium as gym

class Endless(gym.Env):
    """Two states, both actions stay put: an episode never ends by itself."""

    observation_space = gym.spaces.Discrete(2)
    action_space = gym.spaces.Discrete(2)

    def __init__(self):
        self.P = {s: {a: [(1.0, s, -1.0, False)] for a in range(2)} for s in range(2)}

    def reset(self, *, seed=None, options=None):
        super().reset(seed=seed)
        return 0, {}

    def step(self, action):
        return 0, -1.0, False, False, {}

if "tabrl-test/Endless-v0" not in gym.registry:
    gym.register("tabrl-test/Endless-v0", entry_point=Endless)
'''


def test_max_steps_cuts_endless_episodes_and_says_so(capsys: pytest.CaptureFixture[str]) -> None:
    exec(ENDLESS, {})
    main(["train", "--env", "tabrl-test/Endless-v0", "--agent", "q-learning", "--runs", "3",
          "--episodes", "4", "--max-steps", "50", "--json"])
    captured = capsys.readouterr()
    (row,) = json.loads(captured.out)["results"]
    assert row["episodes_cut"] == 12 and row["lengths_mean"] == [50.0] * 4
    assert captured.err.strip() == ("tabrl-tui train: episodes cut at 50 steps (--max-steps): "
                                    "Q-learning 12")
    main(["train", "--agent", "q-learning", "--runs", "3", "--episodes", "20", "--json"])
    captured = capsys.readouterr()
    assert json.loads(captured.out)["results"][0]["episodes_cut"] == 0 and captured.err == ""
    main(["train", "--print-scenario"])
    assert "max-steps = 100000" in capsys.readouterr().out  # the default, written down


def test_ctrl_c_inside_one_endless_episode_stops_at_once() -> None:
    """One episode of a trillion steps: the kernel itself must notice Ctrl-C."""
    proc, waited = _interrupt_inside_the_kernel(ENDLESS + (
        "from tui.cli import main\n"
        "main(['train', '--env', 'tabrl-test/Endless-v0', '--runs', '1', '--episodes', '1',"
        " '--max-steps', '1000000000000'])\n"
    ))
    err = _without_progress(proc.stderr.read() if proc.stderr else "")
    assert proc.returncode == 130, err
    assert err == ["tabrl-tui train: interrupted"]
    assert waited < 5  # 0.1-0.3 s here, exit included; the bound tells "stopped" from "ran on"


def test_off_a_terminal_long_work_says_where_it_is(capsys: pytest.CaptureFixture[str],
                                                    monkeypatch: pytest.MonkeyPatch) -> None:
    """stderr is no terminal here: a line every PROGRESS_EVERY seconds while train works (10
    s in use; a tenth of a second here), naming the phase, the runs done and the time."""
    import re

    import tui.cli.study

    monkeypatch.setattr(tui.cli.study, "PROGRESS_EVERY", 0.1)
    main(["train", "--env", "taxi", "--runs", "200", "--episodes", "1000", "--json"])
    lines = capsys.readouterr().err.strip().splitlines()
    assert lines, "nothing said while it worked"
    pattern = re.compile(r"^tabrl-tui train: .+ · [\d,]+/400 runs \(\d+%\) · \d+ s")
    assert all(pattern.match(line) for line in lines), lines
    assert any(line.startswith("tabrl-tui train: SARSA · 200/400 runs") for line in lines)
    monkeypatch.setattr(tui.cli.study, "PROGRESS_EVERY", 10.0)  # short work: not a word
    main(["train", "--runs", "2", "--episodes", "3", "--json"])
    assert capsys.readouterr().err == ""
