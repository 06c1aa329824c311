"""``train --ray`` against plain ``train``, the same study in one run of this script.

The study (a parameter study: three algorithms x three step sizes on the cliff) runs
plain (the engine's threads on every core) and on a local Ray started for it (one worker
a CPU, one engine thread each), alternately, ``--repeats`` times each; the wall time of
each includes what a user waits for (Ray's start and shutdown included), the median and
the ratio ray / plain are printed, with the task sizes the study was cut into. Both give
the same rows, bit for bit (checked here too). Then Ctrl-C: how long ``train --ray`` takes
to exit after SIGINT, median of three. Run: ``python benchmarks/bench_ray.py``.
"""

from __future__ import annotations

import argparse
import collections
import signal
import statistics
import subprocess
import sys
import time
from pathlib import Path
from typing import Any

STUDY = ["--env", "cliff", "--agent", "q-learning", "--agent", "sarsa", "--agent",
         "expected-sarsa", "--alpha", "0.1,0.5,0.9", "--episodes", "200", "--seed", "0"]


def _study(runs: int) -> tuple[Any, Any]:
    from tui.cli.options import build, read_draft
    from tui.cli.study import Worlds
    from tui.cli.train import TRAIN_RUN_KEYS, build_parser

    args = build_parser().parse_args([*STUDY, "--runs", str(runs)])
    draft = read_draft(args, study=True, run_keys=TRAIN_RUN_KEYS, prog="train")
    return build(draft, study=True, prog="train", check_env=Worlds()), args


def _rows(rows: list[Any]) -> list[Any]:
    """What the outputs are made of (not the updates/s: a timing)."""
    return [(r.label, r.stats["return"].total.tobytes(), r.stats["return"].m2.tobytes(),
             r.last_returns.tobytes(), r.greedy.tobytes(), r.start_value) for r in rows]


def plain(runs: int) -> tuple[float, list[Any]]:
    from tui.cli.study import Worlds
    from tui.cli.train import run

    study, args = _study(runs)
    started = time.perf_counter()
    rows = run(study, args, Worlds())
    return time.perf_counter() - started, _rows(rows)


def on_ray(runs: int) -> tuple[float, list[Any], list[int], int]:
    from tui.cli.cluster import Cluster
    from tui.cli.study import Worlds
    from tui.cli.train import run

    study, args = _study(runs)
    worlds = Worlds()
    started = time.perf_counter()
    with Cluster(None, worlds) as cluster:
        rows = run(study, args, worlds, cluster)
        cpus = cluster.cpus()
    return time.perf_counter() - started, _rows(rows), cluster.task_sizes, cpus


def _workers() -> bool:
    for entry in Path("/proc").iterdir():
        try:
            if entry.name.isdigit() and (entry / "cmdline").read_bytes().startswith(b"ray::_work"):
                return True
        except OSError:
            pass
    return False


def ctrl_c() -> float:
    """Seconds from SIGINT to the exit of a ``train --ray`` at work."""
    proc = subprocess.Popen([sys.executable, "-m", "tui", "train", "--runs", "400000", "--ray"],
                            stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    while not _workers() and proc.poll() is None:
        time.sleep(0.02)
    time.sleep(1.0)
    sent = time.perf_counter()
    proc.send_signal(signal.SIGINT)
    proc.wait()
    return time.perf_counter() - sent


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--runs", type=int, default=15000, help="runs per row (default 15,000)")
    parser.add_argument("--repeats", type=int, default=3)
    options = parser.parse_args()
    from agents.batch import warm_up
    from tui.cli.study import Worlds, make_template, study_jobs

    study, _ = _study(options.runs)
    warm_up(*(make_template(job, Worlds()) for job in study_jobs(study)))
    plain_times, ray_times = [], []
    sizes: list[int] = []
    cpus = 0
    for _ in range(options.repeats):
        t, expected = plain(options.runs)
        plain_times.append(t)
        t, got, sizes, cpus = on_ray(options.runs)
        ray_times.append(t)
        if got != expected:
            raise SystemExit("bench_ray: the Ray study's rows differ from the plain ones")
    p, r = statistics.median(plain_times), statistics.median(ray_times)
    print(f"study: {' '.join(STUDY)} --runs {options.runs} (9 rows)")
    print(f"plain train       median {p:6.2f} s  ({', '.join(f'{t:.2f}' for t in plain_times)})")
    print(f"train --ray ({cpus} CPUs) median {r:6.2f} s  ({', '.join(f'{t:.2f}' for t in ray_times)})")
    print(f"ratio ray / plain  {r / p:.3f}x   (aim: under 1.15x)   rows identical: yes")
    counted = collections.Counter(sizes)
    print(f"tasks: {len(sizes)}, runs each: " +
          ", ".join(f"{size} x{count}" for size, count in sorted(counted.items())))
    exits = [ctrl_c() for _ in range(3)]
    print(f"Ctrl-C to exit     median {statistics.median(exits):.2f} s  "
          f"({', '.join(f'{t:.2f}' for t in exits)})   (aim: within 2 s)")


if __name__ == "__main__":
    main()
