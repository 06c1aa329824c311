"""What the lab exports besides lab files: the curves as CSV."""

from __future__ import annotations

import csv
from pathlib import Path

from tui.lab.files import replacing
from tui.lab.simulation import Simulation


def write_curves(path: Path, simulation: Simulation) -> None:
    """One row per agent and point of its history: episode (the point's centre), mean return
    and length over the episodes it stands for (one, until the history is compacted)."""
    with replacing(path, "w", newline="", encoding="utf-8") as handle:
        writer = csv.writer(handle)
        writer.writerow(["agent", "episode", "episodes_per_point", "return", "length"])
        for lane in simulation.lanes:
            x, returns, lengths = lane.history.series()
            for e, g, n in zip(x, returns, lengths, strict=True):
                writer.writerow([lane.label, f"{e:g}", lane.history.stride, f"{g:.10g}",
                                 f"{n:.10g}"])
