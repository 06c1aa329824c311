"""The app's CPU at a steady speed: tabrl-tui running at 20 steps/s in a real terminal
(tmux, 120x40), its CPU time over 10 s read from /proc, as a share of one core.

    python benchmarks/bench_idle.py [SECONDS] [-- tabrl-tui options]

Needs tmux and Linux's /proc. Prints the median of three launches, and a baseline: the same
app paused (what drawing nothing costs), so the ratio shows what stepping and drawing add.
"""

from __future__ import annotations

import os
import shlex
import statistics
import subprocess
import sys
import time


def _cpu_seconds(pid: int) -> float:
    with open(f"/proc/{pid}/stat") as handle:
        fields = handle.read().rsplit(")", 1)[1].split()
    return (int(fields[11]) + int(fields[12])) / os.sysconf("SC_CLK_TCK")


def _app_pid(session: str) -> int:
    pane = subprocess.run(["tmux", "list-panes", "-t", session, "-F", "#{pane_pid}"],
                          capture_output=True, text=True, check=True).stdout.split()[0]
    children = subprocess.run(["pgrep", "-P", pane], capture_output=True, text=True).stdout.split()
    return int(children[0]) if children else int(pane)


def share(options: list[str], seconds: float) -> float:
    session = f"bench-idle-{os.getpid()}"
    command = " ".join([shlex.quote(sys.executable), "-m", "tui", *map(shlex.quote, options)])
    subprocess.run(["tmux", "new", "-d", "-s", session, "-x", "120", "-y", "40", command], check=True)
    try:
        time.sleep(4)  # start-up, then steady state
        pid = _app_pid(session)
        before, started = _cpu_seconds(pid), time.perf_counter()
        time.sleep(seconds)
        return (_cpu_seconds(pid) - before) / (time.perf_counter() - started)
    finally:
        subprocess.run(["tmux", "kill-session", "-t", session], check=False)


def main() -> None:
    args = sys.argv[1:]
    seconds = float(args.pop(0)) if args and args[0] != "--" else 10.0
    options = args[1:] if args[:1] == ["--"] else []
    running = statistics.median(share([*options, "--speed", "20"], seconds) for _ in range(3))
    paused = statistics.median(share([*options, "--paused"], seconds) for _ in range(3))
    print(f"tabrl-tui {' '.join(options) or '(default: cliff, Q-learning and SARSA)'}, 120x40, "
          f"{seconds:g} s each, median of 3")
    print(f"  paused                 {paused:6.1%} of a core   1.00x")
    print(f"  running at 20 steps/s  {running:6.1%} of a core   {running / max(paused, 1e-9):.2f}x"
          f"   (target < 10%)")


if __name__ == "__main__":
    main()
