"""Figure 6.3 of the book (``train --preset figure-6.3``) on a reduced size: its shape.

The full size (50,000 and 10 runs) runs in ``benchmarks/figure_6_3.py``; here the same
preset with 400 runs of 100 episodes (interim) and 4 runs of 3,000 episodes (asymptotic).
"""

from __future__ import annotations

import csv
import json
from pathlib import Path

import pytest

from tui.cli import main
from tui.lab.scenario import PRESET_DIR

ALPHAS = [round(0.1 * k, 1) for k in range(1, 11)]


@pytest.fixture(scope="module")
def figure(tmp_path_factory: pytest.TempPathFactory) -> tuple[dict, Path]:
    folder = tmp_path_factory.mktemp("figure")
    text = (PRESET_DIR / "figure-6.3.toml").read_text()
    text = text.replace("runs = 50000", "runs = 400").replace("runs = 10\n", "runs = 4\n")
    text = text.replace("episodes = 100000", "episodes = 3000")
    scenario = folder / "small.toml"
    scenario.write_text(text)
    out_csv = folder / "points.csv"
    import contextlib
    import io

    buffer = io.StringIO()
    with contextlib.redirect_stdout(buffer):
        main(["train", "--scenario", str(scenario), "--json", "--csv", str(out_csv)])
    return json.loads(buffer.getvalue()), out_csv


def _curve(data: dict, agent: str, measure: str) -> list[float]:
    points = {p["varied"]["alpha"]: p["mean_return"] for p in data["points"]
              if p["agent"] == agent and p["measure"] == measure}
    assert sorted(points) == ALPHAS
    return [points[a] for a in ALPHAS]


def test_the_study_is_thirty_settings_under_two_measures(figure: tuple[dict, Path]) -> None:
    data, out_csv = figure
    assert [(m["name"], m["runs"], m["episodes"]) for m in data["measures"]] == [
        ("interim", 400, 100), ("asymptotic", 4, 3000)]
    assert len(data["points"]) == 60
    with out_csv.open() as f:
        rows = list(csv.DictReader(f))
    assert len(rows) == 60 and {r["measure"] for r in rows} == {"interim", "asymptotic"}
    assert {r["agent"] for r in rows} == {"sarsa", "expected-sarsa", "q-learning"}


def test_expected_sarsa_is_at_or_above_sarsa_in_interim_performance(
        figure: tuple[dict, Path]) -> None:
    data, _ = figure
    expected, sarsa = _curve(data, "expected-sarsa", "interim"), _curve(data, "sarsa", "interim")
    assert all(e >= s for e, s in zip(expected, sarsa, strict=True)), (expected, sarsa)
    # and it keeps improving with alpha (the book: best at alpha 1, about -40)
    assert expected[-1] > expected[0] + 50 and -55 < expected[-1] < -35


def test_sarsa_asymptotic_performance_falls_at_large_alpha(figure: tuple[dict, Path]) -> None:
    data, _ = figure
    sarsa = _curve(data, "sarsa", "asymptotic")
    best_small = max(sarsa[:5])  # alpha 0.1 .. 0.5
    assert -40 < best_small < -20
    assert sarsa[-1] < best_small - 20 and sarsa[-2] < best_small - 10
    # Expected SARSA does not fall: flat within a few points over every alpha
    expected = _curve(data, "expected-sarsa", "asymptotic")
    assert max(expected[2:]) - min(expected[2:]) < 6 and max(expected) > -30


def test_q_learning_is_nearly_flat_in_alpha(figure: tuple[dict, Path]) -> None:
    data, _ = figure
    interim = _curve(data, "q-learning", "interim")
    asymptotic = _curve(data, "q-learning", "asymptotic")
    # interim: it rises while alpha is too small to learn in 100 episodes (0.1 .. 0.3),
    # then stays within a few points of -75 for alpha 0.4 .. 1.0
    assert max(interim[3:]) - min(interim[3:]) < 15
    # asymptotic: the cliff-edge path, walked with epsilon 0.1, about -50 at every alpha
    assert max(asymptotic) - min(asymptotic) < 10 and all(-60 < v < -45 for v in asymptotic)
    # and below both SARSA variants online, at every alpha
    sarsa = _curve(data, "sarsa", "interim")
    assert all(q <= s for q, s in zip(interim, sarsa, strict=True))
