"""Every preset: it opens in the app, and ``train --preset NAME`` shows the claim its file
states, averaged over the preset's runs and asserted as a range."""

from __future__ import annotations

import json

import numpy as np
import pytest

from tests.tui.helpers import preset_app
from tui.cli import main
from tui.lab.scenario import PRESET_DIR, PRESETS, TRAIN_ONLY, presets


def _train(capsys: pytest.CaptureFixture[str], name: str) -> dict[str, dict]:
    main(["train", "--preset", name, "--json"])
    out = json.loads(capsys.readouterr().out)
    # the preset's own claims ([[check]] tables), checked by train on these runs as the app
    # checks them on its average: each holds (the ranges below are this test's own)
    checks = (PRESET_DIR / f"{name}.toml").read_text().count("[[check]]")
    claims = out.get("claims", [])
    assert len(claims) == checks, (name, claims)
    assert all(c["holds"] for c in claims), claims
    return {row["label"]: row for row in out["results"]}


def _mean(row: dict, key: str, part: slice) -> float:
    return float(np.mean(row[key][part]))


def test_the_preset_files_are_the_listed_ones() -> None:
    assert sorted(p.stem for p in PRESET_DIR.glob("*.toml")) == sorted(PRESETS)
    for name, description in presets().items():
        text = (PRESET_DIR / f"{name}.toml").read_text()
        assert description and "# Claim (tested)" in text and "# Watch for" in text, name


@pytest.mark.parametrize("name", [p for p in PRESETS if p not in TRAIN_ONLY])
async def test_every_preset_opens_in_the_app(name: str) -> None:
    app = preset_app(name)
    async with app.run_test(size=(120, 40)) as pilot:
        await pilot.press("n", "n")
        lanes = app.simulation.lanes
        assert 1 <= len(lanes) <= 4
        assert all(lane.total_steps == 2 for lane in lanes)
        assert len({lane.label for lane in lanes}) == len(lanes)


def test_cliff(capsys: pytest.CaptureFixture[str]) -> None:
    rows = _train(capsys, "cliff")
    q, sarsa = rows["Q-learning"], rows["SARSA"]
    assert sarsa["mean_return_last_100"] > q["mean_return_last_100"] + 10
    assert -30 < sarsa["mean_return_last_100"] < -20 and -55 < q["mean_return_last_100"] < -45
    assert q["greedy_return"] == -13.0
    # the greedy episode after training: Q-learning's walks the cliff's edge in 13 steps in
    # every run
    assert q["greedy"] == {"episodes": 100, "reached_goal": 100, "mean_steps_reaching": 13.0,
                           "loops": 0}


def test_frozenlake(capsys: pytest.CaptureFixture[str]) -> None:
    for row in _train(capsys, "frozenlake").values():
        assert row["success_rate_last_100"] >= 0.95 and row["greedy_return"] >= 0.95
        assert row["metric"]["name"] == "success" and row["metric"]["mean"] >= 95.0
        assert row["greedy"]["reached_goal"] == row["greedy"]["episodes"]
        assert 6.0 <= row["greedy"]["mean_steps_reaching"] < 7.0  # the shortest path: 6


def test_windy(capsys: pytest.CaptureFixture[str]) -> None:
    row = _train(capsys, "windy")["SARSA"]
    done_by_8000 = int((np.cumsum(row["lengths_mean"]) <= 8000).sum())
    assert 145 <= done_by_8000 <= 180
    # the preset's measure is Example 6.5's: episodes completed against time steps
    metric = row["metric"]
    assert metric["name"] == "episodes" and metric["x"] == "time step"
    steps, curve = np.array(metric["steps"]), np.array(metric["curve"])
    assert steps[0] == 0 and curve[0] == 0 and (np.diff(curve) >= 0).all()
    # (200 episodes: every run passes step 8,000, where the claim is and the figure ends)
    assert 8000 < steps[-1] <= 9000 and 160 <= curve[-1] <= 200
    at_2000 = curve[np.searchsorted(steps, 2000)]
    assert at_2000 < 15  # the first episodes take most of the first two thousand steps
    assert -19 < row["start_value"] < -15.5 and row["start_value_optimal"] == -15.0


def test_windy_moves(capsys: pytest.CaptureFixture[str]) -> None:
    rows = _train(capsys, "windy-moves")
    last = {label: _mean(row, "lengths_mean", slice(-100, None)) for label, row in rows.items()}
    assert last["king's moves"] < last["four moves"] - 5
    assert last["king's moves + stay"] < last["four moves"] - 5
    assert last["stochastic wind"] > last["king's moves"] + 10
    assert rows["four moves"]["start_value_optimal"] == -15.0
    assert rows["king's moves"]["start_value_optimal"] == -7.0


def test_maxbias(capsys: pytest.CaptureFixture[str]) -> None:
    rows = _train(capsys, "maxbias")
    # the preset's measure is Figure 6.5's: % left actions from A
    left = {label: _mean(row["metric"], "curve", slice(0, 50)) for label, row in rows.items()}
    assert left["Q-learning"] > 70 and left["Double Q"] < 40
    late = {label: _mean(row["metric"], "curve", slice(-100, None)) for label, row in rows.items()}
    assert late["Double Q"] < 12 and late["Q-learning"] < 25
    for row in rows.values():
        # an episode is 2 steps when the agent went left from A, 1 when it went right
        assert row["metric"]["label"] == "% left from A"
        np.testing.assert_allclose(row["metric"]["curve"],
                                   100 * (np.array(row["lengths_mean"]) - 1), atol=1e-9)


def test_epsilon_schedules(capsys: pytest.CaptureFixture[str]) -> None:
    rows = _train(capsys, "epsilon-schedules")
    constant = rows["constant 0.1"]["mean_return_last_100"]
    for label in ("linear", "exponential", "step"):
        assert rows[label]["mean_return_last_100"] > constant + 10, label


def test_double_q(capsys: pytest.CaptureFixture[str]) -> None:
    rows = _train(capsys, "double-q")
    q, double = rows["Q-learning"], rows["Double Q"]
    assert q["start_value_optimal"] == double["start_value_optimal"] == 0.0
    assert q["start_value"] > 0.05
    assert abs(double["start_value"]) < q["start_value"] / 4
    # the preset's measure: V(A) = max_a Q(A, a) after each episode, its last the above
    for row in (q, double):
        assert row["metric"]["label"] == "max Q(A, ·)"
        assert row["metric"]["curve"][-1] == pytest.approx(row["start_value"], abs=1e-12)
    assert _mean(q["metric"], "curve", slice(-100, None)) > 0.05


def test_n_step(capsys: pytest.CaptureFixture[str]) -> None:
    rows = _train(capsys, "n-step")
    early = {label: _mean(row, "returns_mean", slice(0, 200)) for label, row in rows.items()}
    assert early["3-step SARSA"] > early["1-step SARSA"] + 0.1
    assert early["5-step SARSA"] > early["1-step SARSA"] + 0.1


def test_adaptive_alpha(capsys: pytest.CaptureFixture[str]) -> None:
    rows = _train(capsys, "adaptive-alpha")
    fixed, adaptive = rows["fixed alpha 0.1"], rows["adaptive alpha"]
    assert _mean(adaptive, "returns_mean", slice(0, 200)) > _mean(fixed, "returns_mean", slice(0, 200)) + 20
    assert fixed["mean_return_last_100"] > adaptive["mean_return_last_100"] + 10


def test_exploration(capsys: pytest.CaptureFixture[str]) -> None:
    rows = _train(capsys, "exploration")
    eps = rows["epsilon-greedy 0.1"]["mean_return_last_100"]
    for label in ("Boltzmann 0.5", "UCB 2"):
        assert rows[label]["mean_return_last_100"] > eps + 20, label


def test_traces(capsys: pytest.CaptureFixture[str]) -> None:
    rows = _train(capsys, "traces")
    first = {label: _mean(row, "lengths_mean", slice(0, 20)) for label, row in rows.items()}
    one = first["SARSA"]
    for label in ("SARSA(λ 0.9, accumulating)", "SARSA(λ 0.9, replacing)"):
        assert first[label] < one / 2, (label, first)
    assert first["SARSA(λ 0.9, replacing)"] < first["3-step SARSA"] < one
    assert rows["SARSA"]["metric"]["name"] == "length"


# -- the two methods added through the table: calibrated by a few numpy lines of our own ---
def _cliff_step(s: int, a: int) -> tuple[int, float, bool]:
    """Cliff Walking (4 x 12, start (3,0), goal (3,11)): -1 a step, -100 and back to the
    start off the cliff; actions up, right, down, left."""
    r, c = divmod(s, 12)
    r, c = min(max(r + (-1, 0, 1, 0)[a], 0), 3), min(max(c + (0, 1, 0, -1)[a], 0), 11)
    if r == 3 and 0 < c < 11:
        return 36, -100.0, False
    return r * 12 + c, -1.0, r == 3 and c == 11


def _act(rng: np.random.Generator, row: np.ndarray) -> int:
    if rng.random() < 0.1:
        return int(rng.integers(row.size))
    return int(rng.choice(np.flatnonzero(row == row.max())))


def _independent_cliff(method: str, runs: int, episodes: int, n: int = 3) -> np.ndarray:
    """Returns per run and episode of Q-learning or n-step tree backup (greedy target,
    ties sharing its probability), alpha 0.5, gamma 1, epsilon 0.1."""
    out = np.zeros((runs, episodes))
    for run in range(runs):
        rng = np.random.default_rng(1000 + run)
        q = np.zeros((48, 4))
        for ep in range(episodes):
            s, done, total, pending = 36, False, 0.0, []
            a = _act(rng, q[s])
            while not done:
                s2, r, done = _cliff_step(s, a)
                total += r
                a2 = _act(rng, q[s2])
                if method == "q":
                    q[s, a] += 0.5 * (r + (0.0 if done else q[s2].max()) - q[s, a])
                else:
                    pending.append((s, a, r))
                    while pending and (len(pending) == n or done):
                        g = pending[-1][2] + (0.0 if done else q[s2].max())
                        for k in range(len(pending) - 1, 0, -1):
                            sk, ak, _ = pending[k]
                            best = np.flatnonzero(q[sk] == q[sk].max())
                            p = np.where(np.isin(np.arange(4), best), 1.0 / best.size, 0.0)
                            g = pending[k - 1][2] + (p @ q[sk] - p[ak] * q[sk, ak] + p[ak] * g)
                        s0, a0, _ = pending.pop(0)
                        q[s0, a0] += 0.5 * (g - q[s0, a0])
                        if not done:
                            break
                s, a = s2, a2
            out[run, ep] = total
    return out


def test_tree_backup(capsys: pytest.CaptureFixture[str]) -> None:
    rows = _train(capsys, "tree-backup")
    tree, sarsa, q = rows["3-step tree backup"], rows["3-step SARSA"], rows["Q-learning"]
    first = {k: _mean(r, "returns_mean", slice(0, 100)) for k, r in rows.items()}
    assert first["3-step tree backup"] > first["Q-learning"] + 10
    assert first["3-step tree backup"] > first["3-step SARSA"]
    assert tree["greedy"]["reached_goal"] == tree["greedy"]["episodes"] == 100
    # it learns the greedy policy's values, as Q-learning does (V* = -13), where 3-step
    # SARSA values its exploring policy
    assert -17 < tree["start_value"] < -13 and sarsa["start_value"] < -22
    assert q["start_value"] == -13.0
    # an implementation of our own, 20 runs of the first 100 episodes: the same gap
    ours = {m: _independent_cliff(m, 20, 100).mean() for m in ("tree", "q")}
    assert ours["tree"] > ours["q"] + 10
    assert abs(first["3-step tree backup"] - ours["tree"]) < 8
    assert abs(first["Q-learning"] - ours["q"]) < 8


def test_q_sigma(capsys: pytest.CaptureFixture[str]) -> None:
    rows = _train(capsys, "q-sigma")
    zero, half, one = (rows[f"3-step Q(σ {s})"] for s in ("0", "0.5", "1"))
    assert _mean(zero, "returns_mean", slice(0, 50)) > _mean(one, "returns_mean", slice(0, 50)) + 5
    assert half["mean_return_last_100"] > one["mean_return_last_100"] + 5
    for row in (zero, half, one):  # every one of them learns to reach the goal
        assert -75 < row["mean_return_last_100"] < -45


def test_train_prints_the_claims_verdicts_under_its_table(capsys: pytest.CaptureFixture[str]) -> None:
    main(["train", "--preset", "cliff"])
    out = capsys.readouterr().out
    verdicts = [line for line in out.strip().splitlines() if line[:1] in "✓✗"]
    assert out.strip().splitlines()[-2:] == verdicts  # (under the table, the last lines)
    verdict, greedy = verdicts
    assert verdict.startswith("✓ SARSA ") and "above Q-learning" in verdict
    assert "(return per episode, last 100 episodes, 100 runs)" in verdict
    # the greedy part of the claim, on each run's greedy episodes after training
    assert greedy == ("✓ Q-learning greedy: a goal in at most 13 steps in 100/100 runs "
                      "(median 13 steps, after training)")
