"""The one writer (tui.lab.files.replacing): nothing a user has is lost or changed behind
their back."""

from __future__ import annotations

import os
import stat
import subprocess
import sys
import time
from collections.abc import Iterator
from pathlib import Path

import pytest

from tui.lab.files import replacing


@pytest.fixture
def umask() -> Iterator[None]:
    old = os.umask(0o022)
    try:
        yield
    finally:
        os.umask(old)


def _mode(path: Path) -> int:
    return stat.S_IMODE(path.stat().st_mode)


def test_a_new_file_takes_the_umask(tmp_path: Path, umask: None) -> None:
    with replacing(tmp_path / "a.csv") as handle:
        handle.write("x\n")
    assert _mode(tmp_path / "a.csv") == 0o644
    os.umask(0o077)
    with replacing(tmp_path / "b.csv") as handle:
        handle.write("x\n")
    assert _mode(tmp_path / "b.csv") == 0o600


def test_a_replaced_file_keeps_its_mode(tmp_path: Path, umask: None) -> None:
    shared = tmp_path / "shared.csv"
    shared.write_text("old\n")
    shared.chmod(0o664)
    os.umask(0o077)  # whatever the umask says now: the file was 0664 and stays so
    with replacing(shared) as handle:
        handle.write("new\n")
    assert shared.read_text() == "new\n" and _mode(shared) == 0o664


def test_a_symlink_is_followed_to_its_target(tmp_path: Path) -> None:
    target = tmp_path / "results" / "real.csv"
    target.parent.mkdir()
    target.write_text("old\n")
    link = tmp_path / "latest.csv"
    link.symlink_to(target)
    with replacing(link) as handle:
        handle.write("new\n")
    assert link.is_symlink() and os.readlink(link) == str(target)
    assert target.read_text() == "new\n"
    assert sorted(p.name for p in target.parent.iterdir()) == ["real.csv"]  # no temporary left


def test_a_device_is_written_directly_and_a_fifo_refused_at_once(tmp_path: Path) -> None:
    with replacing("/dev/null") as handle:
        handle.write("discarded\n")
    assert stat.S_ISCHR(os.stat("/dev/null").st_mode)  # still the device, not a file
    fifo = tmp_path / "pipe"
    os.mkfifo(fifo)
    started = time.perf_counter()
    with pytest.raises(OSError, match="not a regular file"):
        with replacing(fifo) as handle:
            handle.write("x")
    assert time.perf_counter() - started < 5  # refused, not blocked waiting for a reader
    assert stat.S_ISFIFO(os.stat(fifo).st_mode)


def test_an_error_leaves_the_old_file_and_no_temporary(tmp_path: Path) -> None:
    path = tmp_path / "kept.csv"
    path.write_text("old\n")
    with pytest.raises(RuntimeError):
        with replacing(path) as handle:
            handle.write("half")
            raise RuntimeError("interrupted")
    assert path.read_text() == "old\n" and [p.name for p in tmp_path.iterdir()] == ["kept.csv"]


def test_train_refuses_to_write_its_csv_over_its_scenario(tmp_path: Path) -> None:
    scenario = tmp_path / "mine.toml"
    scenario.write_text('env = "cliff"\nruns = 2\nepisodes = 3\n')
    before = scenario.read_text()
    for flag in ("--csv", "--save-q"):
        target = str(scenario) if flag == "--csv" else str(scenario.with_suffix(""))
        if flag == "--save-q":
            scenario.with_suffix(".npz").symlink_to(scenario)  # an output that is the input
            target = str(scenario.with_suffix(".npz"))
        out = subprocess.run([sys.executable, "-m", "tui", "train", "--scenario", str(scenario),
                              flag, target], capture_output=True, text=True)
        assert out.returncode == 2, out.stderr
        lines = out.stderr.strip().splitlines()
        assert len(lines) == 1 and "which this command reads" in lines[0]
        assert scenario.read_text() == before


def _one_line_exit_2(*argv: str) -> str:
    out = subprocess.run([sys.executable, "-m", "tui", *argv], capture_output=True, text=True,
                         timeout=60, stdin=subprocess.DEVNULL)
    lines = out.stderr.strip().splitlines()
    assert out.returncode == 2 and len(lines) == 1, out.stderr
    assert "Traceback" not in out.stderr
    return lines[0]


def test_a_fifo_named_as_an_input_is_refused_at_once(tmp_path: Path) -> None:
    fifo = tmp_path / "pipe"
    os.mkfifo(fifo)
    started = time.perf_counter()
    assert "not a regular file" in _one_line_exit_2("train", "--scenario", str(fifo))
    assert "not a regular file" in _one_line_exit_2("--load", str(fifo))
    assert "not a regular file" in _one_line_exit_2("train", "--env", f"map:{fifo}")
    assert time.perf_counter() - started < 50  # three refusals, none blocked on the pipe


def test_a_byte_order_mark_is_read_not_parsed(tmp_path: Path) -> None:
    from envs.gridmap import read
    from tui.lab.scenario import load

    scenario = tmp_path / "bom.toml"
    scenario.write_bytes("\ufeffenv = \"windy\"\nruns = 3\n".encode())
    draft = load(scenario)
    assert draft.get("env") == ["windy"] and draft.get("runs") == 3
    world = tmp_path / "bom-map.toml"
    world.write_bytes("\ufeffname = \"BOM\"\ngrid = '''\nS..G\n'''\n".encode())
    grid, _ = read(world)
    assert grid.name == "BOM" and grid.grid == ("S..G",)


def test_load_of_a_file_that_is_not_a_lab_says_so_without_pickle_advice(tmp_path: Path) -> None:
    import numpy as np

    text = tmp_path / "notes.txt"
    text.write_text("hello\n")
    array = tmp_path / "array.npy"
    np.save(array, np.zeros(3))
    for path in (text, array):
        line = _one_line_exit_2("--load", str(path))
        assert "not a tabrl lab or Q-table file" in line and "pickle" not in line
