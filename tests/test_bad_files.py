"""Lab and Q-table files that were edited, damaged or made to hurt: each refused in one line
before anything of it is used, nothing read that the lab has no use for, and nothing
inflated before its header says it fits."""

from __future__ import annotations

import json
import time
import zipfile
from pathlib import Path

import numpy as np
import pytest

from tui.cli import main
from tui.lab import labfile
from tui.lab.config import ExperimentConfig
from tui.lab.labfile import LabFileError
from tui.lab.simulation import Simulation

SCENARIO = 'env = "cliff"\nseed = 0\n\n[[agent]]\nalgorithm = "q-learning"\n'


def _q_file(path: Path, table: np.ndarray, **extra: np.ndarray) -> Path:
    labfile.write_npz(path, {"format": np.array(1), "kind": np.array("q-tables"),
                             "scenario": np.array(SCENARIO),
                             "labels": np.array(json.dumps(["Q-learning"])),
                             "agent0/Q": table, **extra})
    return path


def _claims(path: Path, entry: str, shape: tuple[int, ...]) -> None:
    """Add to the archive at ``path`` an entry whose header says ``shape`` of float64 (4
    GB and more), with next to nothing behind it: the size of what it claims, not what it
    holds, is what a reader must look at first."""
    header = {"descr": "<f8", "fortran_order": False, "shape": shape}
    with zipfile.ZipFile(path, "a", compression=zipfile.ZIP_DEFLATED) as archive, \
            archive.open(f"{entry}.npy", "w") as handle:
        np.lib.format.write_array_header_2_0(handle, header)  # type: ignore[attr-defined]
        handle.write(bytes(1 << 20))


def _refused(capsys: pytest.CaptureFixture[str], *argv: str) -> str:
    with pytest.raises(SystemExit) as exit_info:
        main(list(argv))
    assert exit_info.value.code == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1, err
    return err[0]


def test_a_q_table_of_strings_or_of_nan_is_refused(tmp_path: Path,
                                                   capsys: pytest.CaptureFixture[str]) -> None:
    words = _q_file(tmp_path / "words.npz", np.full((1, 48, 4), "x"))
    assert "agent0/Q holds <U1 values, not numbers" in _refused(capsys, "--load", str(words))
    nan = _q_file(tmp_path / "nan.npz", np.full((1, 48, 4), np.nan))
    assert "agent0/Q holds NaN or infinity in run 0" in _refused(capsys, "--load", str(nan))


def test_an_entry_nobody_asks_for_is_never_read(tmp_path: Path) -> None:
    path = _q_file(tmp_path / "padded.npz", np.zeros((1, 48, 4)))
    _claims(path, "junk", (2**29,))  # "4 GB" behind a name no lab has
    started = time.perf_counter()
    simulation, _ = labfile.load(path)
    assert time.perf_counter() - started < 10
    assert simulation.lanes[0].agent.Q.shape == (48, 4)


def test_an_entry_larger_than_memory_is_refused_from_its_header(
        tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    path = _q_file(tmp_path / "big.npz", np.zeros((1, 48, 4)))
    with zipfile.ZipFile(path) as archive:  # (the real table out, a claimed one in)
        kept = {i.filename: archive.read(i) for i in archive.infolist()
                if i.filename != "agent0/Q.npy"}
    with zipfile.ZipFile(path, "w") as archive:
        for name, data in kept.items():
            archive.writestr(name, data)
    _claims(path, "agent0/Q", (10**9, 48, 4))  # 1.5 TB of tables, claimed
    line = _refused(capsys, "--load", str(path))
    assert "agent0/Q would take 1,536.0 GB to read, more than this machine can spare" in line


def test_a_lab_file_edited_to_another_algorithm_is_refused(tmp_path: Path) -> None:
    run = Simulation(ExperimentConfig(agents=("q-learning",)))
    run.step(5)
    saved = labfile.save(run, tmp_path / "lab.npz")
    arrays = labfile.read(saved)
    arrays["scenario"] = np.array(str(arrays["scenario"]).replace(
        'algorithm = "q-learning"', 'algorithm = "expected-sarsa"'))
    edited = tmp_path / "edited.npz"
    labfile.write_npz(edited, arrays)
    with pytest.raises(LabFileError, match="agent 1: its scenario says expected-sarsa, its "
                                           "tables were learned by q-learning"):
        labfile.load(edited)


def test_a_history_of_absurd_capacity_is_refused_before_it_is_made(tmp_path: Path) -> None:
    run = Simulation(ExperimentConfig(agents=("q-learning",)))
    saved = labfile.save(run, tmp_path / "lab.npz")
    arrays = labfile.read(saved)
    state = json.loads(str(arrays["state"]))
    state["lanes"][0]["history"]["capacity"] = 10**12
    arrays["state"] = np.array(json.dumps(state))
    edited = tmp_path / "edited.npz"
    labfile.write_npz(edited, arrays)
    with pytest.raises(LabFileError, match="a capacity of 1,000,000,000,000 points"):
        labfile.load(edited)


def test_an_empty_name_is_refused_as_empty(capsys: pytest.CaptureFixture[str]) -> None:
    assert _refused(capsys, "--load", "").endswith("--load needs a file name (got an empty one)")
