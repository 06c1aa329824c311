"""A learner's code cannot take the harness with it: ``check`` and ``train``'s learner rows
run it in a child process, with a time limit per call, its output off stdout, and its exit
said as its exit (a grader never reads success from a learner that called sys.exit(0))."""

from __future__ import annotations

import json
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest

from tui.cli import main

BASE = '''import numpy as np


class Mine:
    def __init__(self, n_states, n_actions, alpha=0.5, gamma=0.9, epsilon=0.1):
        self.Q = np.zeros((n_states, n_actions))
        self.alpha, self.gamma, self.epsilon, self.n = alpha, gamma, epsilon, n_actions
        self.k = 0

    def select_action(self, state):
        if np.random.random() < self.epsilon:
            return int(np.random.randint(self.n))
        row = self.Q[state]
        return int(np.random.choice(np.flatnonzero(row == row.max())))

    def update(self, state, action, reward, next_state, done):
        self.k += 1
{line}
        target = reward if done else reward + self.gamma * self.Q[next_state].max()
        self.Q[state, action] += self.alpha * (target - self.Q[state, action])
'''


def _learner(tmp_path: Path, name: str, line: str, head: str = "") -> Path:
    path = tmp_path / f"{name}.py"
    path.write_text(head + BASE.format(line=line))
    return path


def _ends(capsys: pytest.CaptureFixture[str], *argv: str) -> tuple[int, str, str]:
    with pytest.raises(SystemExit) as exit_info:
        main(list(argv))
    out, err = capsys.readouterr()
    return int(exit_info.value.code or 0), out, err


@pytest.mark.parametrize(("line", "said"), [
    ("        import sys; sys.exit(0) if self.k == 5 else None", "update called sys.exit(0)"),
    ("        import os; os._exit(0) if self.k == 5 else None",
     "your code ended the process it ran in (exit status 0) in update at step 5"),
    ("        if self.k == 3: raise KeyboardInterrupt", "update raised KeyboardInterrupt"),
])
def test_a_learner_that_ends_its_process_is_said_as_it_is_never_a_pass(
        tmp_path: Path, capsys: pytest.CaptureFixture[str], line: str, said: str) -> None:
    path = _learner(tmp_path, "ends", line)
    code, out, err = _ends(capsys, "check", str(path), "--against", "q-learning", "--json")
    assert code == 2 and out == ""
    assert said in err and err.startswith("tabrl-tui check: error:")
    code, out, err = _ends(capsys, "train", "--agent", f"file:{path}", "--runs", "2",
                           "--episodes", "3", "--json")
    assert code == 2 and out == "" and said in err


def test_a_file_that_exits_as_it_loads_is_refused_in_every_command(
        tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    path = _learner(tmp_path, "leaves", "", head="import sys\nsys.exit(0)\n")
    for argv in (["check", str(path), "--against", "q-learning"],
                 ["train", "--agent", f"file:{path}", "--runs", "1", "--episodes", "1"],
                 ["--agent", f"file:{path}"]):
        code, _, err = _ends(capsys, *argv)
        assert code == 2 and "running the file called sys.exit(0)" in err


def test_a_learners_prints_stay_off_the_json(tmp_path: Path,
                                              capfd: pytest.CaptureFixture[str]) -> None:
    path = _learner(tmp_path, "chatty", "        print('hello from update')")
    code, out, err = _ends(capfd, "check", str(path), "--against", "q-learning", "--json",
                           "--steps", "50")
    assert code == 0 and json.loads(out)["ok"] is True
    assert "hello from update" in err
    main(["train", "--agent", f"file:{path}", "--runs", "1", "--episodes", "2", "--json",
          "--max-steps", "30"])
    out, err = capfd.readouterr()
    assert json.loads(out)["results"][0]["label"] == "Mine (yours)"
    assert "hello from update" in err and "hello" not in out


def test_an_update_that_never_returns_meets_the_time_limit(
        tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    path = _learner(tmp_path, "hangs", "        while self.k == 7:\n            pass")
    for argv in (["check", str(path), "--against", "q-learning"],
                 ["train", "--agent", f"file:{path}", "--runs", "1", "--episodes", "5"]):
        started = time.monotonic()
        code, out, err = _ends(capsys, *argv, "--time-limit", "1")
        assert code == 2 and "update did not return within 1 s at step 7" in err
        assert time.monotonic() - started < 20


def test_ctrl_c_during_a_check_ends_it_in_a_line_and_leaves_no_process(tmp_path: Path) -> None:
    path = _learner(tmp_path, "hangs", "        while self.k == 7:\n            pass")
    process = subprocess.Popen([sys.executable, "-m", "tui", "check", str(path), "--against",
                                "q-learning", "--time-limit", "600"], stdout=subprocess.PIPE,
                               stderr=subprocess.PIPE, text=True, start_new_session=True)
    time.sleep(4)  # (its child is in the learner's endless update by now)
    os.killpg(process.pid, signal.SIGINT)  # as the terminal sends Ctrl-C: to the group
    _, err = process.communicate(timeout=30)
    assert process.returncode == 130
    assert err.strip().splitlines() == ["tabrl-tui check: interrupted"]
    deadline = time.monotonic() + 10
    while _alive_in_group(process.pid) and time.monotonic() < deadline:
        time.sleep(0.1)
    assert _alive_in_group(process.pid) == []  # nobody of the group is left running


def _alive_in_group(group: int) -> list[int]:
    """The processes of ``group`` that still run (a zombie has ended: its parent is gone)."""
    alive = []
    for entry in Path("/proc").iterdir():
        if not entry.name.isdigit():
            continue
        try:
            fields = (entry / "stat").read_text().rsplit(")", 1)[1].split()
        except OSError:
            continue
        if int(fields[2]) == group and fields[0] != "Z":
            alive.append(int(entry.name))
    return alive


def test_a_target_with_an_empty_class_says_so(capsys: pytest.CaptureFixture[str]) -> None:
    code, _, err = _ends(capsys, "check", "good.py:", "--against", "sarsa")
    assert code == 2
    assert err.strip() == ("tabrl-tui check: error: 'good.py:': nothing after ':'; give PATH, "
                           "or PATH:Class (good.py:MyAgent)")


def test_a_learner_that_breaks_the_checks_world_is_one_line(
        tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    line = ("        if self.k == 5:\n            import gc\n"
            "            from gymnasium.envs.toy_text.cliffwalking import CliffWalkingEnv\n"
            "            for o in gc.get_objects():\n"
            "                if isinstance(o, CliffWalkingEnv):\n                    o.P.clear()")
    path = _learner(tmp_path, "breaks", line)
    code, out, err = _ends(capsys, "check", str(path), "--against", "q-learning")
    assert code == 2 and out == "" and len(err.strip().splitlines()) == 1
    assert err.startswith(f"tabrl-tui check: error: {path}: tabrl's own code failed while your "
                          f"code was loaded (KeyError")
    assert "did your code change the world or tabrl's objects?" in err
