"""Figure 6.3 of the book at its full size, timed: ``python benchmarks/figure_6_3.py``.

Interim performance (mean return of the first 100 episodes, 50,000 runs) and asymptotic
performance (mean of 100,000 episodes, 10 runs) of SARSA, Expected SARSA and Q-learning
for alpha 0.1 .. 1.0 on the cliff: exactly ``tabrl-tui train --preset figure-6.3``, which
prints the table and the figure and writes a figure-6.3 CSV (here: into a temporary folder). This
prints the wall time of the run (the kernel compiled or loaded beforehand, and timed
apart) and the updates per second over the whole study. ``--scale 0.1`` runs a tenth of
the runs of each measure.
"""

from __future__ import annotations

import argparse
import contextlib
import io
import json
import sys
import tempfile
import time
from pathlib import Path

import agents
from agents.batch import warm_up
from tui.cli import main as tabrl
from tui.lab.scenario import PRESET_DIR


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__)
    parser.add_argument("--scale", type=float, default=1.0, help="fraction of each measure's runs")
    args = parser.parse_args()
    started = time.perf_counter()
    warm_up(*(agents.make_agent(name, 1, 1) for name in ("sarsa", "expected-sarsa", "q-learning")))
    compiled = time.perf_counter() - started
    text = (PRESET_DIR / "figure-6.3.toml").read_text()
    if args.scale != 1.0:
        text = text.replace("runs = 50000", f"runs = {max(2, int(50000 * args.scale))}")
        text = text.replace("runs = 10\n", f"runs = {max(2, int(10 * args.scale))}\n")
    with tempfile.TemporaryDirectory() as folder:
        scenario = Path(folder) / "figure-6.3.toml"
        scenario.write_text(text)
        started = time.perf_counter()
        buffer = io.StringIO()
        with contextlib.redirect_stdout(buffer):
            tabrl(["train", "--scenario", str(scenario), "--json",
                   "--csv", str(Path(folder) / "figure-6.3.csv")])
        wall = time.perf_counter() - started
    data = json.loads(buffer.getvalue())
    updates = sum(p["updates"] for p in data["points"])
    print(f"kernel compiled or loaded in {compiled:.1f} s")
    for m in data["measures"]:
        print(f"  {m['name']}: {m['runs']:,} runs x {m['episodes']:,} episodes, 30 settings")
    print(f"Figure 6.3 (scale {args.scale:g}): {wall:.1f} s wall, {updates:,} updates, "
          f"{updates / wall:,.0f} updates/s")
    for p in data["points"]:
        print(f"  {p['measure']:10s} {p['label']:16s} alpha {p['varied']['alpha']:<4} "
              f"{p['mean_return']:9.2f}", file=sys.stderr)


if __name__ == "__main__":
    main()
