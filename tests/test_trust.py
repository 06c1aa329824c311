"""A file someone sent you never runs code: loading reads data.

A learner's Python file runs only when the person at the machine names it (``--agent
file:PATH``, a scenario they run, ``tabrl-tui check PATH``); a lab file or a Q-table file
that names one is refused in one line before anything of that file is read.
"""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest

from tui.cli import main
from tui.lab import labfile
from tui.lab.labfile import LabFileError

LEARNER = '''
from pathlib import Path
Path({ran!r}).write_text("ran")

import numpy as np


class Mine:
    def __init__(self, n_states, n_actions, alpha=0.5, gamma=1.0, epsilon=0.1):
        self.Q = np.zeros((n_states, n_actions))

    def select_action(self, state):
        return 0

    def update(self, state, action, reward, next_state, done):
        pass
'''


@pytest.fixture
def learner(tmp_path: Path) -> tuple[Path, Path]:
    """A learner's file that leaves a mark when it runs, and where the mark would be."""
    mark = tmp_path / "it-ran"
    path = tmp_path / "mine.py"
    path.write_text(LEARNER.format(ran=str(mark)))
    return path, mark


def _scenario(path: Path) -> str:
    return f'env = "cliff"\nseed = 0\n\n[[agent]]\nfile = "{path}"\n'


def _q_file(tmp_path: Path, learner: Path) -> Path:
    out = tmp_path / "sent.npz"
    labfile.write_npz(out, {"format": np.array(1), "kind": np.array("q-tables"),
                            "scenario": np.array(_scenario(learner)),
                            "labels": np.array(json.dumps(["Mine (yours)"])),
                            "agent0/Q": np.zeros((1, 48, 4))})
    return out


def _lab_file(tmp_path: Path, learner: Path) -> Path:
    """A real lab file, its scenario edited to name the learner's file."""
    from tui.lab.config import ExperimentConfig
    from tui.lab.simulation import Simulation

    saved = labfile.save(Simulation(ExperimentConfig(agents=("q-learning",))),
                         tmp_path / "lab.npz")
    arrays = labfile.read(saved)
    text = str(arrays["scenario"])
    head, _, _ = text.rpartition("\n[[agent]]")
    arrays["scenario"] = np.array(head + f'\n[[agent]]\nfile = "{learner}"\n')
    out = tmp_path / "sent-lab.npz"
    labfile.write_npz(out, arrays)
    return out


@pytest.mark.parametrize("kind", ["q-tables", "lab"])
def test_a_file_that_names_a_python_file_is_refused_and_nothing_runs(
        tmp_path: Path, learner: tuple[Path, Path], kind: str,
        capsys: pytest.CaptureFixture[str]) -> None:
    path, mark = learner
    sent = _q_file(tmp_path, path) if kind == "q-tables" else _lab_file(tmp_path, path)
    with pytest.raises(SystemExit) as exit_info:
        main(["--load", str(sent)])
    assert exit_info.value.code == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert err == [f"tabrl-tui: error: {sent}: this lab names a Python file ({path}); open it "
                   f"with --agent file:{path} if you trust it"]
    with pytest.raises(LabFileError, match="names a Python file"):  # (the app's palette too)
        labfile.load(sent)
    assert not mark.exists()


def test_the_same_file_named_by_the_person_runs(
        tmp_path: Path, learner: tuple[Path, Path], capsys: pytest.CaptureFixture[str]) -> None:
    path, mark = learner
    scenario = tmp_path / "mine.toml"
    scenario.write_text(_scenario(path))
    main(["train", "--scenario", str(scenario), "--runs", "1", "--episodes", "1", "--json",
          "--max-steps", "20"])
    assert json.loads(capsys.readouterr().out)["results"][0]["label"] == "Mine (yours)"
    assert mark.read_text() == "ran"
