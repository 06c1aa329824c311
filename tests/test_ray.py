"""``train --ray``: a local Ray on this machine's two CPUs gives the plain command's numbers,
bit for bit (table, JSON, CSV, plots, saved tables; float rewards included), survives a
killed worker, names a task that fails twice, and stops at Ctrl-C writing nothing."""

from __future__ import annotations

import contextlib
import json
import os
import signal
import subprocess
import sys
import threading
import time
from collections.abc import Iterator
from pathlib import Path
from typing import Any

import numpy as np
import pytest

pytest.importorskip("ray", reason="train --ray needs the ray extra (pip install \"tabrl[ray]\")")

from tui.cli import cluster as cluster_module  # noqa: E402
from tui.cli import main, parts  # noqa: E402


def _processes() -> Iterator[tuple[int, str]]:
    """(pid, command line) of every process on this machine."""
    for entry in Path("/proc").iterdir():
        if entry.name.isdigit():
            try:
                line = (entry / "cmdline").read_bytes().replace(b"\0", b" ")
            except OSError:
                continue
            yield int(entry.name), line.decode(errors="replace")


def _ray_processes() -> list[str]:
    """Ray's own processes on this machine (a local Ray's head, agents and workers)."""
    return [f"{pid} {line[:60]}" for pid, line in _processes()
            if line.startswith("ray::") or "/ray/core/src/ray/" in line or "gcs_server" in line
            or "raylet" in line.split(" ")[0]]


@pytest.fixture(autouse=True)
def nothing_left_behind() -> Iterator[None]:
    """Each test's local Ray is gone when it ends: no head, agent or worker left over (a
    Ray that was running before the test is not the test's)."""
    before = set(_ray_processes())
    yield
    deadline = time.monotonic() + 15
    while set(_ray_processes()) - before and time.monotonic() < deadline:
        time.sleep(0.1)
    assert not set(_ray_processes()) - before


@pytest.fixture
def small_tasks(monkeypatch: pytest.MonkeyPatch) -> Iterator[list[list[int]]]:
    """Tasks of a few thousand steps (a row in several slices, as a big study has), and
    the sizes of the tasks each cluster sent."""
    monkeypatch.setattr(parts, "TASK_STEPS", 4_000)
    sent: list[list[int]] = []
    leave = cluster_module.Cluster.__exit__

    def record(self: Any, *exc: object) -> None:
        sent.append(list(self.task_sizes))
        leave(self, *exc)

    monkeypatch.setattr(cluster_module.Cluster, "__exit__", record)
    yield sent


def _out(capsys: pytest.CaptureFixture[str], *argv: str) -> str:
    main(["train", *argv])
    return capsys.readouterr().out


def _without_speed(text: str) -> Any:
    """The JSON, less each row's updates/s (a timing: two plain runs differ there too)."""
    data = json.loads(text)
    for row in data.get("results", data.get("points", [])):
        row.pop("updates_per_second", None)
    return data


def _table_without_speed(text: str) -> list[list[str]]:
    """The table's cells as printed, less the last column (updates/s, a timing whose width
    also moves the borders: those are left out)."""
    import re

    rows = []
    for line in text.splitlines():
        if "│" in line or "┃" in line:
            rows.append([cell.strip() for cell in re.split("[│┃]", line)][:-2])
        elif line.strip() and not set(line.strip()) <= set("┏┳┓┡╇┩└┴┘━─ "):
            rows.append([line.strip()])
    return rows


def test_the_ray_study_is_the_plain_one_bit_for_bit(
        capsys: pytest.CaptureFixture[str], tmp_path: Path, small_tasks: list[list[int]]) -> None:
    study = ["--env", "cliff", "--agent", "q-learning", "--agent", "sarsa", "--alpha", "0.3,0.5",
             "--runs", "40", "--episodes", "60", "--seed", "7"]
    plain_csv, ray_csv = tmp_path / "plain.csv", tmp_path / "ray.csv"
    plain = _out(capsys, *study, "--csv", str(plain_csv))
    on_ray = _out(capsys, *study, "--csv", str(ray_csv), "--ray")
    assert _table_without_speed(plain) == _table_without_speed(on_ray)
    assert len(_table_without_speed(plain)) >= 6  # title, header, four rows (some wrap)
    assert plain_csv.read_bytes() == ray_csv.read_bytes()
    # the plot, with --json, goes to stderr after everything Ray said there
    main(["train", *study, "--json", "--plot"])
    plot = capsys.readouterr().err
    main(["train", *study, "--json", "--plot", "--ray"])
    assert capsys.readouterr().err.endswith(plot) and len(plot.splitlines()) > 20
    assert _without_speed(_out(capsys, *study, "--json")) == \
        _without_speed(_out(capsys, *study, "--json", "--ray"))
    sizes = small_tasks[0]
    assert len(sizes) > 2 * 4 and sizes.count(1) >= 4  # each row: its pilot, then slices
    assert sum(sizes) == 4 * 40


def test_float_rewards_and_a_measure_at_a_state_merge_to_the_same_bits(
        capsys: pytest.CaptureFixture[str], tmp_path: Path, small_tasks: list[list[int]]) -> None:
    # maxbias: B's rewards are Gaussian, every return a float; the share of left at A is
    # averaged over the runs that visited A (a count per episode)
    study = ["--env", "maxbias", "--agent", "q-learning", "--agent", "double-q",
             "--runs", "60", "--episodes", "50", "--seed", "3",
             "--metric", "action-share:A:left"]
    plain_q, ray_q = tmp_path / "plain.npz", tmp_path / "ray.npz"
    plain = _without_speed(_out(capsys, *study, "--json", "--save-q", str(plain_q)))
    on_ray = _without_speed(_out(capsys, *study, "--json", "--save-q", str(ray_q), "--ray"))
    assert plain == on_ray
    assert len(small_tasks[0]) > 2 * 2
    with np.load(plain_q) as a, np.load(ray_q) as b:
        assert sorted(a.files) == sorted(b.files)
        for name in a.files:
            np.testing.assert_array_equal(a[name], b[name])
    returns = np.array(plain["results"][0]["returns_mean"])
    assert (returns != np.round(returns)).any()  # floats, not counts


def test_a_time_step_measure_and_measure_tables_on_ray(
        capsys: pytest.CaptureFixture[str], tmp_path: Path, small_tasks: list[list[int]]) -> None:
    study = ["--env", "dyna-maze", "--agent", "dyna-q:planning-steps=5", "--runs", "6",
             "--episodes", "15", "--metric", "cumulative-reward"]
    assert _without_speed(_out(capsys, *study, "--json")) == \
        _without_speed(_out(capsys, *study, "--json", "--ray"))
    scenario = tmp_path / "points.toml"
    scenario.write_text(
        'env = "cliff"\nseed = 2\nalpha = [0.2, 0.6]\n'
        '[[agent]]\nalgorithm = "sarsa"\n[[agent]]\nalgorithm = "q-learning"\n'
        '[[measure]]\nname = "interim"\nruns = 30\nepisodes = 20\n'
        '[[measure]]\nname = "asymptotic"\nruns = 3\nepisodes = 200\n')
    maze = tmp_path / "until.toml"
    maze.write_text(
        'env = "dyna-maze"\nseed = 1\nalpha = 0.5\ngamma = 0.95\nplanning-steps = 5\n'
        '[[agent]]\nalgorithm = "prioritized-sweeping"\n[[agent]]\nalgorithm = "dyna-q"\n'
        '[[measure]]\nname = "updates"\nruns = 5\nepisodes = 300\nuntil = "near-optimal"\n')
    for path in (scenario, maze):
        plain_csv, ray_csv = tmp_path / f"{path.stem}-plain.csv", tmp_path / f"{path.stem}-ray.csv"
        plain = _out(capsys, "--scenario", str(path), "--json", "--csv", str(plain_csv))
        on_ray = _out(capsys, "--scenario", str(path), "--json", "--csv", str(ray_csv), "--ray")
        assert _without_speed(plain) == _without_speed(on_ray)
        assert plain_csv.read_bytes() == ray_csv.read_bytes()


def _ray_workers() -> list[int]:
    """The pids of Ray workers running one of train's tasks (process title ray::_work)."""
    return [pid for pid, line in _processes() if line.startswith("ray::_work")]


def test_a_worker_killed_mid_study_is_survived(capsys: pytest.CaptureFixture[str]) -> None:
    study = ["--env", "cliff", "--agent", "q-learning", "--runs", "6000", "--episodes", "300",
             "--seed", "5", "--json"]
    killed: list[int] = []
    stop = threading.Event()

    def kill_one() -> None:
        while not stop.is_set():
            workers = _ray_workers()
            if workers:
                time.sleep(0.3)  # well inside its task
                os.kill(workers[0], signal.SIGKILL)
                killed.append(workers[0])
                return
            time.sleep(0.02)

    killer = threading.Thread(target=kill_one, daemon=True)
    killer.start()
    try:
        on_ray = _out(capsys, *study, "--ray")
    finally:
        stop.set()
        killer.join()
    assert killed, "no worker was seen at work"
    assert _without_speed(on_ray) == _without_speed(_out(capsys, *study))


def _fails_for_sarsa(task: Any, world: Any) -> Any:
    """A worker's body that fails, every time, on SARSA's slices (and counts its tries)."""
    if task.job.algorithm == "sarsa":
        with open(os.environ["TABRL_TEST_TRIES"], "a", encoding="utf-8") as log:
            log.write(f"{task.lo}\n")
        raise RuntimeError("this worker cannot run SARSA today")
    return parts.run_task(task, world)


def test_a_task_that_fails_twice_names_its_row_and_runs(
        capsys: pytest.CaptureFixture[str], monkeypatch: pytest.MonkeyPatch,
        tmp_path: Path) -> None:
    import cloudpickle

    cloudpickle.register_pickle_by_value(sys.modules[__name__])
    tries = tmp_path / "tries"
    monkeypatch.setenv("TABRL_TEST_TRIES", str(tries))
    monkeypatch.setattr(cluster_module, "_work", _fails_for_sarsa)
    with pytest.raises(SystemExit) as exit_:
        main(["train", "--agent", "q-learning", "--agent", "sarsa", "--runs", "10",
              "--episodes", "20", "--ray", "--csv", str(tmp_path / "out.csv")])
    assert exit_.value.code == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert err[-1] == ("tabrl-tui train: error: SARSA: run 1 of 10 failed twice on the cluster: "
                       "RuntimeError: this worker cannot run SARSA today")
    assert tries.read_text().split() == ["0", "0"]  # tried, then retried once
    assert not (tmp_path / "out.csv").exists()


def test_without_ray_or_with_a_learners_file_it_is_one_line(
        capsys: pytest.CaptureFixture[str], monkeypatch: pytest.MonkeyPatch) -> None:
    learner = Path(__file__).parent / "learners" / "expected_sarsa.py"
    with pytest.raises(SystemExit) as exit_:
        main(["train", "--agent", f"file:{learner}", "--runs", "2", "--episodes", "2", "--ray"])
    assert exit_.value.code == 2
    assert "runs here, never on a cluster: drop --ray" in capsys.readouterr().err
    with pytest.raises(SystemExit) as exit_:  # (Ray itself would wait minutes there)
        main(["train", "--runs", "2", "--episodes", "2", "--ray", "127.0.0.1:1"])
    assert exit_.value.code == 2
    assert capsys.readouterr().err.strip().splitlines() == [
        "tabrl-tui train: error: could not reach Ray at 127.0.0.1:1: Connection refused"]
    monkeypatch.setitem(sys.modules, "ray", None)  # import ray fails, as without the extra
    with pytest.raises(SystemExit) as exit_:
        main(["train", "--runs", "2", "--episodes", "2", "--ray"])
    assert exit_.value.code == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert err == ['tabrl-tui train: error: train --ray needs Ray: pip install "tabrl[ray]"']


def test_ctrl_c_cancels_the_cluster_and_writes_nothing(tmp_path: Path) -> None:
    out = tmp_path / "never.csv"
    proc = subprocess.Popen(
        [sys.executable, "-m", "tui", "train", "--runs", "400000", "--episodes", "500",
         "--ray", "--csv", str(out)], stdout=subprocess.PIPE, stderr=subprocess.PIPE,
        text=True)
    deadline = time.monotonic() + 120
    while not _ray_workers() and time.monotonic() < deadline and proc.poll() is None:
        time.sleep(0.05)
    assert _ray_workers(), "the study never reached the cluster"
    time.sleep(0.5)
    proc.send_signal(signal.SIGINT)
    _, err = proc.communicate(timeout=30)
    assert proc.returncode == 130, err[-3000:]
    assert err.strip().splitlines()[-1] == "tabrl-tui train: interrupted"
    assert not out.exists() and not list(tmp_path.iterdir())
    time.sleep(1.0)
    assert not _ray_workers()  # nothing left at work


def _free_port() -> int:
    import socket

    with socket.socket() as probe:
        probe.bind(("127.0.0.1", 0))
        return int(probe.getsockname()[1])


@contextlib.contextmanager
def _head(token: str | None = None) -> Iterator[tuple[int, dict[str, str]]]:
    """A Ray head started apart, as a cluster's is: the port, and the environment that
    reaches it. Recent Rays turn token authentication on: the head takes ``token``, or the
    user's own (~/.ray/auth_token, which a local Ray makes where it is missing: made here
    the same way, so that this process, whichever test ran first, joins with it)."""
    ray_cli = str(Path(sys.executable).parent / "ray")
    # (ray://, Ray client, is left out: on this machine the head's client server fails to
    # start a client's own server now and then, for the rest of that head's life: Ray's)
    port, client = _free_port(), _free_port()
    env = {**os.environ, "RAY_USAGE_STATS_ENABLED": "0"}
    if token is None:
        subprocess.run([ray_cli, "get-auth-token", "--generate"], capture_output=True, env=env,
                       timeout=120)
    else:
        env["RAY_AUTH_TOKEN"] = token
    subprocess.run([ray_cli, "start", "--head", "--num-cpus", "2", "--port", str(port),
                    "--ray-client-server-port", str(client), "--include-dashboard=false",
                    "--disable-usage-stats"],
                   check=True, capture_output=True, env=env, timeout=120)
    try:
        yield port, env
    finally:
        subprocess.run([ray_cli, "stop", "--force"], capture_output=True, env=env, timeout=120)


@pytest.fixture
def head() -> Iterator[tuple[int, dict[str, str]]]:
    with _head() as started:
        yield started


def test_joining_a_running_cluster_by_its_address(
        capsys: pytest.CaptureFixture[str], head: tuple[int, dict[str, str]]) -> None:
    port, _ = head
    study = ["--agent", "q-learning", "--agent", "sarsa", "--runs", "30", "--episodes", "40",
             "--seed", "4", "--json"]
    plain = _without_speed(_out(capsys, *study))
    assert _without_speed(_out(capsys, *study, "--ray", f"127.0.0.1:{port}")) == plain


def test_a_head_that_goes_away_mid_study_is_said_within_seconds(
        head: tuple[int, dict[str, str]], tmp_path: Path) -> None:
    port, env = head
    out = tmp_path / "never.csv"
    proc = subprocess.Popen(
        [sys.executable, "-m", "tui", "train", "--runs", "400000", "--episodes", "300",
         "--ray", f"127.0.0.1:{port}", "--csv", str(out)], stdout=subprocess.PIPE,
        stderr=subprocess.PIPE, text=True, env=env)
    deadline = time.monotonic() + 120
    while not _ray_workers() and time.monotonic() < deadline and proc.poll() is None:
        time.sleep(0.05)
    assert _ray_workers(), "the study never reached the cluster"
    for pid, line in _processes():  # the head's control store: the cluster is gone
        if "gcs_server" in line:
            os.kill(pid, signal.SIGKILL)
    killed = time.monotonic()
    _, err = proc.communicate(timeout=60)
    assert time.monotonic() - killed < 30
    assert proc.returncode == 2, err[-2000:]
    last = err.strip().splitlines()[-1]
    assert last.startswith(f"tabrl-tui train: error: the Ray cluster at 127.0.0.1:{port} went "
                           f"away (row 1, Q-learning: run")
    assert last.endswith("); nothing was written") and not out.exists()


def test_a_head_with_a_token_it_was_not_given_is_said_whole(
        capsys: pytest.CaptureFixture[str]) -> None:
    import secrets

    with _head(token=secrets.token_hex(32)) as (port, _), pytest.raises(SystemExit) as exit_:
        main(["train", "--runs", "2", "--episodes", "2", "--ray", f"127.0.0.1:{port}"])
    assert exit_.value.code == 2
    line = capsys.readouterr().err.strip().splitlines()[-1]
    assert line.startswith(f"tabrl-tui train: error: could not start Ray at 127.0.0.1:{port}: ")
    assert "token" in line.lower()  # (Ray's own words: which depend on what it kept)
    assert line.endswith("for more information.")  # (whole sentences, to the last)


def test_a_port_out_of_range_is_said_as_such(capsys: pytest.CaptureFixture[str]) -> None:
    with pytest.raises(SystemExit) as exit_:
        main(["train", "--runs", "2", "--episodes", "2", "--ray", "127.0.0.1:99999"])
    assert exit_.value.code == 2
    assert capsys.readouterr().err.strip().splitlines() == [
        "tabrl-tui train: error: could not reach Ray at 127.0.0.1:99999: port 99999 is out of "
        "range (a port is 1 to 65535)"]


def test_two_ctrl_cs_in_a_row_still_stop_cleanly(tmp_path: Path) -> None:
    out = tmp_path / "never.csv"
    proc = subprocess.Popen(
        [sys.executable, "-m", "tui", "train", "--runs", "400000", "--episodes", "500",
         "--ray", "--csv", str(out)], stdout=subprocess.PIPE, stderr=subprocess.PIPE,
        text=True)
    deadline = time.monotonic() + 120
    while not _ray_workers() and time.monotonic() < deadline and proc.poll() is None:
        time.sleep(0.05)
    assert _ray_workers(), "the study never reached the cluster"
    time.sleep(0.5)
    proc.send_signal(signal.SIGINT)
    time.sleep(0.1)
    proc.send_signal(signal.SIGINT)  # (while the first one's shutdown is under way)
    _, err = proc.communicate(timeout=60)
    assert proc.returncode == 130, err[-3000:]
    assert err.strip().splitlines()[-1] == "tabrl-tui train: interrupted"
    assert "Check failed" not in err and not out.exists()
