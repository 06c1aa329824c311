"""Nothing a user wrote is lost, nothing is left half-written, and a fault is one line.

Outputs over inputs, a signal while a file is written, devices and folders as outputs, a
reader that closes the pipe, a full disk, labels that look like markup, values that look
like numbers: each a clean refusal or a clean result, never a traceback.
"""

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

LEARNER = Path(__file__).parent / "learners" / "sarsa_with_max.py"


def _refused(capsys: pytest.CaptureFixture[str], *argv: str) -> str:
    with pytest.raises(SystemExit) as exit_info:
        main(list(argv))
    assert exit_info.value.code == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1, err
    return err[0]


def _tabrl(*argv: str, stdout: object = subprocess.PIPE) -> subprocess.CompletedProcess[str]:
    return subprocess.run([sys.executable, "-m", "tui", *argv], stdout=stdout,  # type: ignore[call-overload]
                          stderr=subprocess.PIPE, text=True, timeout=600)


# -- an output over an input, or over another output ---------------------------------------
def test_no_output_replaces_a_file_the_command_reads(
        tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    maze = tmp_path / "m.toml"
    maze.write_text("name = \"M\"\ngrid = '''\nS..\n..G\n'''\n")
    kept = maze.read_text()
    line = _refused(capsys, "train", "--env", f"map:{maze}", "--csv", str(maze))
    assert line.endswith(f"--csv: {maze} is the map of map:{maze}, which this command reads: "
                         f"write elsewhere")
    scenario = tmp_path / "s.toml"
    scenario.write_text(f'env = "map:{maze}"\n')
    assert "which this command reads" in _refused(capsys, "train", "--scenario", str(scenario),
                                                  "--csv", str(maze))
    learner = tmp_path / "l.py"
    learner.write_text(LEARNER.read_text())
    source = learner.read_text()
    line = _refused(capsys, "train", "--agent", f"file:{learner}", "--csv", str(learner))
    assert f"is your agent's file {learner}, which this command reads" in line
    out = tmp_path / "out.npz"
    line = _refused(capsys, "train", "--csv", str(out), "--save-q", str(out))
    assert line.endswith(f"--save-q: {out} is also --csv's file: give each output its own")
    assert "also --csv's file" in _refused(capsys, "train", "--csv", str(out), "--save-q",
                                           str(tmp_path / "out"))
    assert maze.read_text() == kept and learner.read_text() == source and not out.exists()


def test_a_device_is_written_as_itself_and_a_folder_is_refused_for_every_output(
        tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    for flag in ("--csv", "--save-q"):
        assert _refused(capsys, "train", flag, str(tmp_path)).endswith(
            f"{flag}: {tmp_path} is a directory")
    main(["train", "--runs", "2", "--episodes", "2", "--save-q", "/dev/null", "--csv",
          "/dev/null", "--json"])
    assert "wrote /dev/null" in capsys.readouterr().err
    assert not Path("/dev/null.npz").exists()


def test_a_full_disk_behind_an_output_is_one_line_and_the_report_waits_for_nothing(
        capsys: pytest.CaptureFixture[str]) -> None:
    for flag in ("--csv", "--save-q"):
        line = _refused(capsys, "train", "--runs", "2", "--episodes", "2", flag, "/dev/full")
        assert line.endswith(f"{flag}: cannot write /dev/full: No space left on device")
    assert not Path("/dev/full.npz").exists()


def test_a_full_disk_behind_stdout_is_one_line() -> None:
    with open("/dev/full", "w") as full:
        done = _tabrl("train", "--runs", "2", "--episodes", "2", "--json", stdout=full)
    assert done.returncode == 2
    assert done.stderr.strip().splitlines() == [
        "tabrl-tui: error: cannot write the output: No space left on device"]


@pytest.mark.parametrize("argv", [["--print-scenario"], ["new-agent", "sarsa"],
                                  ["train", "--runs", "2", "--episodes", "2", "--json"]])
def test_a_reader_that_closes_the_pipe_is_one_line_not_a_traceback(argv: list[str]) -> None:
    read, write = os.pipe()
    os.close(read)  # (as `| head` does once it has its lines)
    try:
        done = _tabrl(*argv, stdout=write)
    finally:
        os.close(write)
    assert done.returncode == 141
    assert done.stderr.strip().splitlines()[-1] == \
        "tabrl-tui: error: the output's reader closed it before the end (broken pipe)"
    assert "Traceback" not in done.stderr


def test_sigterm_while_the_tables_are_written_leaves_nothing_behind(tmp_path: Path) -> None:
    out = tmp_path / "big.npz"
    out.write_text("an earlier result")
    process = subprocess.Popen(
        [sys.executable, "-m", "tui", "train", "--env", "taxi", "--agent", "q-learning",
         "--runs", "3000", "--episodes", "2", "--max-steps", "50", "--save-q", str(out),
         "--json"], stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, text=True)
    started = time.monotonic()
    while not list(tmp_path.glob(".big.npz.*.tmp")):  # the writing has begun
        assert process.poll() is None and time.monotonic() - started < 600
        time.sleep(0.005)
    process.send_signal(signal.SIGTERM)
    _, err = process.communicate(timeout=60)
    assert process.returncode == 130 and err.strip().endswith("interrupted")
    assert sorted(p.name for p in tmp_path.iterdir()) == ["big.npz"]
    assert out.read_text() == "an earlier result"


# -- text that looks like something else ---------------------------------------------------
def test_labels_that_look_like_markup_are_plain_text_in_train(
        tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    out = tmp_path / "out.csv"
    main(["train", "--runs", "2", "--episodes", "2", "--agent", "sarsa:label=[/red]",
          "--agent", "q-learning:label=[red]x[/red]", "--csv", str(out)])
    table = capsys.readouterr().out
    assert "[/red]" in table and "[red]x[/red]" in table
    assert "[/red]" in out.read_text() and "[red]x[/red]" in out.read_text()


def test_numbers_that_are_not_ascii_digits_and_a_scenario_too_deep_are_one_line(
        tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    line = _refused(capsys, "train", "--metric", "value:①")
    assert line.endswith("--metric: unknown state '①' (use start, a number, ROW,COL)")
    deep = tmp_path / "deep.toml"
    deep.write_text('env = "cliff"\nx = ' + "[" * 5000 + "]" * 5000 + "\n")
    assert _refused(capsys, "train", "--scenario", str(deep)).endswith(
        f"{deep}: not valid TOML here: nested too deep to read")


@pytest.mark.parametrize(("desc", "said"), [
    ("SFXG", "desc row 1 ('SFXG') has 'X'; the lake knows S start, F frozen, H hole, G goal"),
    ("SF,F", "desc rows of S F H G cells of one length"),
    ("FFHG", "desc has no start S")])
def test_a_lake_of_unknown_letters_is_one_line(desc: str, said: str,
                                               capsys: pytest.CaptureFixture[str]) -> None:
    for command in (["train"], []):
        assert said in _refused(capsys, *command, "--env", "frozenlake", "--env-arg",
                                f"desc={desc}")


def test_json_reports_the_labels_as_written(capsys: pytest.CaptureFixture[str]) -> None:
    main(["train", "--runs", "2", "--episodes", "2", "--json", "--agent", "sarsa:label=[b]"])
    assert json.loads(capsys.readouterr().out)["results"][0]["label"] == "[b]"
