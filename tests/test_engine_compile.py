"""The engine the first time on a new machine: compiled in seconds, said before it is,
never in the way (q and Ctrl-C at once, keys answered: the app compiles in a child
process), warmed ahead by ``tabrl-tui compile``, and a cache that survives two compilers
at once, damage, a home that cannot be written, and a disk that cannot be written at all.

Each test starts from an empty cache folder (``XDG_CACHE_HOME``) in fresh processes."""

from __future__ import annotations

import fcntl
import json
import os
import pty
import select
import signal
import struct
import subprocess
import sys
import termios
import time
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
TINY_BATCH = ("import agents, envs\nfrom agents.batch import run_batch\n"
              "r = run_batch(envs.make('cliff'), 'sarsa', runs=4, episodes=6, seed=2)\n"
              "print(int(r.lengths.sum()), float(r.returns.sum()))\n")


def _env(cache: Path, **extra: str) -> dict[str, str]:
    return {**os.environ, "XDG_CACHE_HOME": str(cache), "PYTHONPATH": str(ROOT), **extra}


def _python(code: str, cache: Path, **extra: str) -> subprocess.CompletedProcess[str]:
    return subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                          env=_env(cache, **extra), timeout=600)


def _kernel_files(cache: Path) -> list[str]:
    return sorted(p.name for p in cache.glob("tabrl/numba/*/*.nb[ic]"))


# -- the cache ---------------------------------------------------------------------------
def test_two_processes_compiling_one_kernel_at_once_both_work(tmp_path: Path) -> None:
    first, second = (subprocess.Popen([sys.executable, "-c", TINY_BATCH], stdout=subprocess.PIPE,
                                      stderr=subprocess.PIPE, text=True, env=_env(tmp_path))
                     for _ in range(2))
    outs = [p.communicate(timeout=600) for p in (first, second)]
    assert first.returncode == second.returncode == 0, outs
    assert outs[0][0] == outs[1][0] and outs[0][1] == outs[1][1] == ""
    assert len(_kernel_files(tmp_path)) == 2  # its index and its code, whole
    started = time.perf_counter()
    again = _python(TINY_BATCH, tmp_path)
    assert again.stdout == outs[0][0] and again.stderr == ""
    assert time.perf_counter() - started < 8  # (loaded: no compile)


def test_a_damaged_cache_entry_is_compiled_again_without_a_word(tmp_path: Path) -> None:
    expected = _python(TINY_BATCH, tmp_path)
    assert expected.returncode == 0
    for damage in (b"garbage\n", os.urandom(300)):
        for entry in tmp_path.glob("tabrl/numba/*/*.nb[ic]"):
            entry.write_bytes(damage)
        done = _python(TINY_BATCH, tmp_path)
        assert (done.returncode, done.stdout, done.stderr) == (0, expected.stdout, "")
    assert len(_kernel_files(tmp_path)) == 2  # (written afresh)


def test_a_home_that_cannot_be_written_keeps_kernels_in_the_temporary_folder(
        tmp_path: Path) -> None:
    code = ("from agents import _kernel_cache as c\nimport tempfile\n" + TINY_BATCH +
            "print(c.folder().is_relative_to(tempfile.gettempdir()))\n")
    done = _python(code, tmp_path, XDG_CACHE_HOME="/proc/self/no-cache-here",
                   TMPDIR=str(tmp_path))
    assert done.returncode == 0 and done.stderr == ""
    assert done.stdout.splitlines()[-1] == "True"
    assert list(tmp_path.glob(f"tabrl-{os.getuid()}/numba/*/*.nbi"))


def test_no_folder_to_write_and_a_full_disk_run_from_memory(tmp_path: Path) -> None:
    nowhere = ("from agents import _kernel_cache as c\nc._FOLDER = None\n" + TINY_BATCH +
               "print(c.cacheable())\n")
    done = _python(nowhere, tmp_path)
    assert done.returncode == 0 and done.stderr == "" and done.stdout.endswith("False\n")
    full = ("import errno\nfrom numba.core import caching\n"
            "def full(self, *a, **k):\n"
            "    raise OSError(errno.ENOSPC, 'No space left on device')\n"
            "caching.IndexDataCacheFile.save = full\n" + TINY_BATCH)
    done = _python(full, tmp_path)
    assert done.returncode == 0 and done.stderr == ""
    assert done.stdout == _python(TINY_BATCH, tmp_path / "other").stdout
    assert not _kernel_files(tmp_path)  # (nothing written: it ran from memory)


# -- train, and compile ahead ------------------------------------------------------------
def test_train_says_what_it_compiles_before_it_does_off_a_terminal(tmp_path: Path) -> None:
    argv = [sys.executable, "-m", "tui", "train", "--agent", "sarsa", "--agent", "dyna-q",
            "--runs", "3", "--episodes", "4", "--json"]
    with open(tmp_path / "err.log", "w") as err:
        done = subprocess.run(argv, stdout=subprocess.PIPE, stderr=err, text=True,
                              env=_env(tmp_path / "cache"), timeout=600)
    assert done.returncode == 0
    lines = (tmp_path / "err.log").read_text().splitlines()
    assert lines[:2] == [
        "tabrl-tui train: compiling the engine for SARSA (first use on this machine, about 8 s)",
        "tabrl-tui train: compiling the engine for Dyna-Q (first use on this machine, about 8 s)"]
    times = json.loads(next((tmp_path / "cache").glob("tabrl/numba/*/times.json")).read_text())
    assert set(times) == {"run_batch_1_0", "run_batch_5_0"} and all(0 < t < 120 for t in
                                                                    times.values())
    again = subprocess.run(argv, capture_output=True, text=True, env=_env(tmp_path / "cache"),
                           timeout=600)
    assert again.returncode == 0 and "compiling" not in again.stderr


def test_ctrl_c_while_train_compiles_stops_within_a_second(tmp_path: Path) -> None:
    process = subprocess.Popen(
        [sys.executable, "-m", "tui", "train", "--agent", "q-lambda", "--runs", "3",
         "--episodes", "4", "--csv", str(tmp_path / "out.csv")], stdout=subprocess.PIPE,
        stderr=subprocess.PIPE, text=True, env=_env(tmp_path / "cache"))
    assert process.stderr is not None
    line = process.stderr.readline()  # said before the compile begins
    assert "compiling the engine for Q(λ)" in line, line
    time.sleep(1.0)  # (well inside the compile)
    process.send_signal(signal.SIGINT)
    sent = time.perf_counter()
    _, err = process.communicate(timeout=60)
    assert time.perf_counter() - sent < 1.0
    assert process.returncode == 130 and err.strip().endswith("interrupted")
    assert not (tmp_path / "out.csv").exists()
    assert not _kernel_files(tmp_path / "cache")  # nothing half-made in the cache


def test_compile_ahead_uses_every_cpu_and_counts_what_is_there(tmp_path: Path) -> None:
    argv = [sys.executable, "-m", "tui", "compile", "q-learning", "expected-sarsa",
            "--strategies", "epsilon,ucb"]
    done = subprocess.run(argv, capture_output=True, text=True, env=_env(tmp_path),
                          timeout=900)
    assert done.returncode == 0, done.stderr
    said = done.stderr.splitlines()
    assert sorted(line.rsplit(":", 1)[0] for line in said) == sorted(
        f"tabrl-tui compile: {what}" for what in ("Q-learning", "Q-learning with UCB",
                                                  "Expected SARSA",
                                                  "Expected SARSA with UCB"))
    assert done.stdout.startswith("tabrl-tui compile: 4 kernels ready (4 compiled in ")
    assert len(_kernel_files(tmp_path)) == 8
    again = subprocess.run(argv, capture_output=True, text=True, env=_env(tmp_path),
                           timeout=600)
    assert again.stderr == "tabrl-tui compile: 4 of 4 kernels are in this machine's cache " \
                           "already\n"
    assert again.stdout == "tabrl-tui compile: 4 kernels ready (nothing to compile)\n"
    bad = subprocess.run([sys.executable, "-m", "tui", "compile", "--strategies", "greedy"],
                         capture_output=True, text=True, env=_env(tmp_path), timeout=60)
    assert bad.returncode == 2 and bad.stderr.strip().endswith(
        "--strategies: 'greedy' is not a strategy; valid: epsilon, boltzmann, ucb")


# -- the app --------------------------------------------------------------------------------
class Terminal:
    """The app in a pseudo-terminal of 120 x 40, as a person runs it."""

    def __init__(self, argv: list[str], cache: Path) -> None:
        self.pid, self.fd = pty.fork()
        if self.pid == 0:  # the child: the app
            os.execve(sys.executable, [sys.executable, "-m", "tui", *argv],
                      _env(cache, TERM="xterm-256color"))
        fcntl.ioctl(self.fd, termios.TIOCSWINSZ, struct.pack("HHHH", 40, 120, 0, 0))
        self.seen = b""

    def read_until(self, text: bytes, timeout: float = 30.0) -> bool:
        deadline = time.monotonic() + timeout
        while text not in self.seen and time.monotonic() < deadline:
            ready, _, _ = select.select([self.fd], [], [], 0.05)
            if ready:
                try:
                    self.seen += os.read(self.fd, 65536)
                except OSError:
                    break
        return text in self.seen

    def send(self, keys: bytes) -> None:
        os.write(self.fd, keys)

    def exited_within(self, seconds: float) -> bool:
        deadline = time.monotonic() + seconds
        while time.monotonic() < deadline:
            self.read_until(b"\0", 0.02)  # (keep its output flowing)
            pid, _ = os.waitpid(self.pid, os.WNOHANG)
            if pid:
                return True
        return False

    def kill(self) -> None:
        try:
            os.kill(self.pid, signal.SIGKILL)
            os.waitpid(self.pid, 0)
        except (ProcessLookupError, ChildProcessError):
            pass


def _compilers() -> list[int]:
    return [int(p.name) for p in Path("/proc").iterdir() if p.name.isdigit()
            and b"agents.compiling" in (p / "cmdline").read_bytes()] \
        if Path("/proc").is_dir() else []


def test_the_app_says_what_its_average_waits_for_and_q_quits_at_once(tmp_path: Path) -> None:
    term = Terminal(["--preset", "dyna-maze"], tmp_path)
    try:
        assert term.read_until(b"compiling the engine for Dyna-Q (first use on this machine")
        time.sleep(0.5)
        term.send(b"q")
        sent = time.perf_counter()
        assert term.exited_within(5.0)
        assert time.perf_counter() - sent < 1.0
        time.sleep(0.3)
        assert not _compilers()  # its compile ended with it
        assert not _kernel_files(tmp_path)  # and left nothing half-made
    finally:
        term.kill()


@pytest.mark.parametrize("key", [b"f"])
def test_fast_forward_runs_in_python_meanwhile_and_says_so(tmp_path: Path, key: bytes) -> None:
    term = Terminal(["--agent", "q-lambda", "--paused"], tmp_path)
    try:
        assert term.read_until(b"paused")
        term.send(key)
        assert term.read_until(b"fast-forward in Python: compiling the engine for Q(")
        assert term.read_until(b"steps/s", 5.0)
        term.send(b"q")
        assert term.exited_within(5.0)
    finally:
        term.kill()
