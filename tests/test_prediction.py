"""Prediction on the random walks (Sutton & Barto Example 6.2, Figures 6.2, 7.2, 12.3,
12.6 and 12.8): the worlds and their true values, updates worked by hand, the learners'
equivalences, and the book's figures averaged over runs against an implementation of this
test's own (plain loops, other seeds)."""

from __future__ import annotations

import gymnasium as gym
import numpy as np
import pytest

import envs
from agents.prediction import METHODS, Settings, Walks, learn, random_walk_policy, rms, walks

A, B, C, D, E, RIGHT_END = 1, 2, 3, 4, 5, 6


def _walk(name: str = "random-walk") -> tuple[envs.RandomWalkEnv, object, np.ndarray]:
    env = envs.make(name)
    u = env.unwrapped
    assert isinstance(u, envs.RandomWalkEnv)
    return u, envs.transition_model(env), u.true_values()


def test_the_walks_and_their_true_values() -> None:
    u, model, truth = _walk()
    # Example 6.2: A-E, start C, +1 off the right end: v = 1/6 .. 5/6
    np.testing.assert_allclose(truth, [0, 1 / 6, 2 / 6, 3 / 6, 4 / 6, 5 / 6, 0])
    assert u.start_state == C and u.terminal_states == (0, RIGHT_END)
    lay = envs.layout(envs.make("random-walk"))
    assert (lay.rows, lay.cols) == (1, 7) and lay.cells[C] == "start"
    assert lay.cells[0] == "hole" and lay.cells[-1] == "goal"
    assert lay.state_names[1:6] == ("A", "B", "C", "D", "E")
    # the 19-state walk: -1 on the left, +1 on the right: v(i) = -1 + i / 10
    u19, _, truth19 = _walk("random-walk-19")
    np.testing.assert_allclose(truth19[1:-1], -1 + np.arange(1, 20) / 10, atol=1e-12)
    assert u19.start_state == 10
    # the gymnasium id, with its size and rewards as arguments
    made = gym.make("tabrl/RandomWalk-v0", n_states=3, left_reward=-2.0, right_reward=2.0)
    np.testing.assert_allclose(made.unwrapped.true_values(), [0, -1, 0, 1, 0])
    for bad, said in [({"n_states": 0}, "n_states"), ({"left_reward": "x"}, "left_reward")]:
        with pytest.raises(ValueError, match=said):
            gym.make("tabrl/RandomWalk-v0", **bad)


def _one(states: list[int], rewards: list[float], n_states: int = 7) -> Walks:
    """One run of one episode, written out."""
    return Walks(np.array([[states]]), np.array([[rewards]], dtype=float),
                 np.array([[len(rewards)]]), n_states)


ENDS = (0, RIGHT_END)
CDE = _one([C, D, E, RIGHT_END], [0.0, 0.0, 1.0])  # C -> D -> E -> off the right: +1


@pytest.mark.parametrize(("settings", "after"), [
    # TD(0), alpha 0.1 from 0.5: only E moves, 0.5 + 0.1 (1 + 0 - 0.5)
    (Settings("td-0", alpha=0.1, initial=0.5), {C: 0.5, D: 0.5, E: 0.55}),
    # 2-step TD: C's target 0 + 0 + V(E) = 0.5; D's and E's the return 1, no bootstrap
    (Settings("n-step-td", alpha=0.1, n=2, initial=0.5), {C: 0.5, D: 0.55, E: 0.55}),
    # the offline lambda-return, lambda 0.5: G(E) = 1, G(D) = 0 + 0.5 V(E) + 0.5 G(E) = 0.75,
    # G(C) = 0.5 V(D) + 0.5 G(D) = 0.625, from the values at the start
    (Settings("lambda-return", alpha=0.1, lam=0.5, initial=0.5), {C: 0.5125, D: 0.525, E: 0.55}),
    # TD(lambda 0.5): only the last step's delta (0.5) moves anything, by alpha delta e:
    # e = 0.25, 0.5, 1 for C, D, E
    (Settings("td-lambda", alpha=0.1, lam=0.5, initial=0.5), {C: 0.5125, D: 0.525, E: 0.55}),
    (Settings("true-online-td", alpha=0.1, lam=0.5, initial=0.5), {C: 0.5125, D: 0.525, E: 0.55}),
    # batch: after one episode, C D E have each one return of 1 (MC), and the one model
    # step each (TD): C -> D -> E -> +1, so 1 everywhere
    (Settings("batch-mc", initial=0.5), {C: 1.0, D: 1.0, E: 1.0, A: 0.5}),
    (Settings("batch-td", initial=0.5), {C: 1.0, D: 1.0, E: 1.0, A: 0.5}),
])
def test_one_episode_worked_by_hand(settings: Settings, after: dict[int, float]) -> None:
    values = learn(CDE, settings, ENDS)
    assert values.shape == (1, 2, 7)
    np.testing.assert_allclose(values[0, 0], [0, 0.5, 0.5, 0.5, 0.5, 0.5, 0])
    for state, value in after.items():
        assert values[0, 1, state] == pytest.approx(value, abs=1e-12), (settings, state)
    assert values[0, 1, 0] == values[0, 1, RIGHT_END] == 0.0


def test_every_visit_monte_carlo_moves_a_state_met_twice_twice() -> None:
    # C B C D E +1: every G is 1; in order: C 0.55, B 0.55, C 0.55 + 0.1 x 0.45 = 0.595
    walk = _one([C, B, C, D, E, RIGHT_END], [0.0, 0.0, 0.0, 0.0, 1.0])
    values = learn(walk, Settings("mc", alpha=0.1, initial=0.5), ENDS)[0, 1]
    np.testing.assert_allclose(values[[B, C, D, E]], [0.55, 0.595, 0.55, 0.55])
    # the 2-step TD on it, bootstrapping on values as they are then: C's first target
    # V(C) = 0.5 (no change), B's V(D) = 0.5, C's second V(E) = 0.5, D's and E's 1
    values = learn(walk, Settings("n-step-td", alpha=0.1, n=2, initial=0.5), ENDS)[0, 1]
    np.testing.assert_allclose(values[[B, C, D, E]], [0.5, 0.5, 0.55, 0.55])


def test_the_learners_agree_where_the_book_says_they_do() -> None:
    u, model, truth = _walk("random-walk-19")
    w = walks(model, random_walk_policy(21), runs=5, episodes=8, seed=3)
    ends = (0, 20)

    def run(**kw: object) -> np.ndarray:
        return learn(w, Settings(initial=0.0, alpha=0.2, **kw), ends)  # type: ignore[arg-type]

    td0 = run(method="td-0")
    for same in (run(method="n-step-td", n=1), run(method="td-lambda", lam=0.0),
                 run(method="true-online-td", lam=0.0)):
        np.testing.assert_allclose(same, td0, atol=1e-12)
    mc = run(method="mc")
    for same in (run(method="lambda-return", lam=1.0), run(method="n-step-td", n=100_000)):
        np.testing.assert_allclose(same, mc, atol=1e-12)
    assert len(METHODS) == 8 and not np.allclose(td0, mc)


def test_a_run_draws_the_same_episodes_whatever_the_number_of_runs() -> None:
    _, model, _ = _walk()
    few, many = walks(model, random_walk_policy(7), 2, 5, 9), walks(model, random_walk_policy(7), 4, 5, 9)
    t = int(few.lengths.max())
    np.testing.assert_array_equal(few.states[:, :, : t + 1], many.states[:2, :, : t + 1])
    assert (few.states[..., 0] == C).all() and (few.lengths >= 3).all()


# -- the book's figures, against this test's own implementation ------------------------
def _mine(method: str, alpha: float, runs: int, episodes: int, seed: int) -> np.ndarray:
    """RMS after each episode, averaged over runs: Example 6.2's TD(0) and constant-alpha
    MC, written as plain loops (one state at a time), seeds of their own."""
    truth = np.arange(1, 6) / 6
    errors = np.zeros(episodes)
    for run in range(runs):
        rng = np.random.default_rng(10_000 + seed + run)
        v = np.full(7, 0.5)
        v[0] = v[6] = 0.0
        for episode in range(episodes):
            s, seen, reward = 3, [3], 0.0
            while s not in (0, 6):
                nxt = s + (1 if rng.random() < 0.5 else -1)
                reward = 1.0 if nxt == 6 else 0.0
                if method == "td":
                    v[s] += alpha * (reward + v[nxt] - v[s])
                s = nxt
                seen.append(s)
            if method == "mc":  # every visit, gamma 1: each G is the one final reward
                for state in seen[:-1]:
                    v[state] += alpha * (reward - v[state])
            errors[episode] += np.sqrt(np.mean((v[1:6] - truth) ** 2))
    return errors / runs


@pytest.fixture(scope="module")
def example_6_2() -> dict[tuple[str, float], np.ndarray]:
    _, model, truth = _walk()
    w = walks(model, random_walk_policy(7), runs=100, episodes=100, seed=0)
    out = {}
    for method, alpha in [("td-0", 0.05), ("td-0", 0.1), ("td-0", 0.15), ("mc", 0.01),
                          ("mc", 0.02), ("mc", 0.03), ("mc", 0.04)]:
        values = learn(w, Settings(method, alpha=alpha, initial=0.5), ENDS)
        out[(method, alpha)] = rms(values, truth, range(1, 6)).mean(axis=0)
    return out


def test_example_6_2_td_beats_constant_alpha_monte_carlo(
        example_6_2: dict[tuple[str, float], np.ndarray]) -> None:
    for (method, alpha), curve in example_6_2.items():
        mine = _mine("td" if method == "td-0" else "mc", alpha, 100, 100, 0)
        # the same curve as the plain loops' over other seeds: within the runs' noise
        assert abs(curve[99] - mine[-1]) < 0.012, (method, alpha, curve[99], mine[-1])
        assert abs(curve[1:].mean() - mine.mean()) < 0.008, (method, alpha)
        assert curve[0] == pytest.approx(np.sqrt(np.mean((0.5 - np.arange(1, 6) / 6) ** 2)))
    # the book's reading of the figure: after 100 episodes TD (alpha .05 and .1) is below
    # every constant-alpha MC, and MC at .04 ends near 0.1 (every visit: 0.107 in the issue's
    # independent run; first visit would be 0.059)
    for td in (0.05, 0.1):
        assert all(example_6_2[("td-0", td)][100] < example_6_2[("mc", a)][100]
                   for a in (0.01, 0.02, 0.03, 0.04))
    assert 0.08 < example_6_2[("mc", 0.04)][100] < 0.125
    # a larger TD alpha learns faster at first and ends noisier
    assert example_6_2[("td-0", 0.15)][10] < example_6_2[("td-0", 0.05)][10]
    assert example_6_2[("td-0", 0.15)][100] > example_6_2[("td-0", 0.05)][100]


def _batch_by_sweeps(w: Walks, method: str, alpha: float = 0.001, tol: float = 1e-7
                     ) -> np.ndarray:
    """Figure 6.2's batch updating as the book describes it: after each episode, every
    increment over all episodes so far summed and applied, again and again until the values
    stop moving (one run, plain loops)."""
    v = np.full(7, 0.5)
    v[0] = v[6] = 0.0
    out = []
    for e in range(w.episodes):
        steps = []
        for k in range(e + 1):
            t_end = int(w.lengths[0, k])
            states, rewards = w.states[0, k, : t_end + 1], w.rewards[0, k, :t_end]
            ret = float(rewards.sum())
            steps += [(int(states[t]), int(states[t + 1]), float(rewards[t]), ret)
                      for t in range(t_end)]
        for _ in range(200_000):
            change = np.zeros(7)
            for s, nxt, r, ret in steps:
                change[s] += (r + v[nxt] - v[s]) if method == "td" else (ret - v[s])
            v += alpha * change
            if np.abs(alpha * change).max() < tol:
                break
        out.append(v.copy())
    return np.array(out)


def test_batch_updating_converges_where_the_fixed_points_say_figure_6_2() -> None:
    _, model, truth = _walk()
    w = walks(model, random_walk_policy(7), runs=1, episodes=6, seed=5)
    for method, name in (("td", "batch-td"), ("mc", "batch-mc")):
        ours = learn(w, Settings(name, initial=0.5), ENDS)[0, 1:]
        swept = _batch_by_sweeps(w, method)
        np.testing.assert_allclose(ours, swept, atol=2e-3)
    # Figure 6.2: over 100 runs, batch TD below batch MC after the first episodes
    w = walks(model, random_walk_policy(7), runs=100, episodes=100, seed=0)
    td = rms(learn(w, Settings("batch-td", initial=0.5), ENDS), truth, range(1, 6)).mean(axis=0)
    mc = rms(learn(w, Settings("batch-mc", initial=0.5), ENDS), truth, range(1, 6)).mean(axis=0)
    assert (td[20:] < mc[20:]).all() and td[100] < 0.06 and mc[100] > td[100] + 0.01


def _n_step_mine(n: int, alpha: float, runs: int, seed: int) -> float:
    """Figure 7.2's measure for one n and alpha, as plain loops: the 19-state walk, V from
    0, n-step TD (eq. 7.2), RMS over the states averaged over the first 10 episodes."""
    truth = -1 + np.arange(1, 20) / 10
    total = 0.0
    for run in range(runs):
        rng = np.random.default_rng(20_000 + seed + run)
        v = np.zeros(21)
        for _ in range(10):
            states, rewards = [10], [0.0]
            while states[-1] not in (0, 20):
                nxt = states[-1] + (1 if rng.random() < 0.5 else -1)
                states.append(nxt)
                rewards.append(-1.0 if nxt == 0 else 1.0 if nxt == 20 else 0.0)
            t_end = len(states) - 1
            for tau in range(t_end):
                g = sum(rewards[tau + 1: min(tau + n, t_end) + 1])
                if tau + n < t_end:
                    g += v[states[tau + n]]
                v[states[tau]] += alpha * (g - v[states[tau]])
            total += np.sqrt(np.mean((v[1:20] - truth) ** 2))
    return total / (runs * 10)


def test_figure_7_2_an_intermediate_n_is_best() -> None:
    _, model, truth = _walk("random-walk-19")
    w = walks(model, random_walk_policy(21), runs=100, episodes=10, seed=0)
    alphas = np.linspace(0.0, 1.0, 11)
    best = {}
    for n in (1, 2, 4, 8, 16, 64, 512):
        errors = [rms(learn(w, Settings("n-step-td", alpha=float(a), n=n), (0, 20)), truth,
                      range(1, 20))[:, 1:].mean() for a in alphas]
        best[n] = min(errors)
        if n == 4:
            assert abs(errors[4] - _n_step_mine(4, 0.4, 100, 0)) < 0.02  # (alpha 0.4)
    # the book: n = 4 (or 8) best, about 0.27; one-step TD and n = 512 well above it
    assert min(best, key=lambda n: best[n]) in (4, 8)
    assert 0.24 < best[4] < 0.31
    assert best[1] > best[4] + 0.05 and best[512] > best[4] + 0.2


@pytest.mark.parametrize(("method", "best_lambdas"), [
    ("lambda-return", (0.8, 0.9)),  # Figure 12.3
    ("td-lambda", (0.8, 0.9)),  # Figure 12.6
    ("true-online-td", (0.8, 0.9)),  # Figure 12.8
])
def test_figures_12_3_12_6_12_8_an_intermediate_lambda_is_best(
        method: str, best_lambdas: tuple[float, ...]) -> None:
    _, model, truth = _walk("random-walk-19")
    w = walks(model, random_walk_policy(21), runs=50, episodes=10, seed=0)
    alphas = np.linspace(0.0, 1.0, 11)
    best = {}
    for lam in (0.0, 0.4, 0.8, 0.9, 0.95, 1.0):
        errors = [rms(learn(w, Settings(method, alpha=float(a), lam=lam), (0, 20)), truth,
                      range(1, 20))[:, 1:].mean() for a in alphas]
        best[lam] = float(np.nanmin(errors))
    assert min(best, key=lambda lam: best[lam]) in best_lambdas, best
    assert best[0.0] > best[0.8] + 0.05 and best[1.0] > best[0.8] + 0.1
    if method == "td-lambda":  # lambda 0: exactly one-step TD's figure (7.2, n = 1)
        assert best[0.0] == pytest.approx(min(
            rms(learn(w, Settings("td-0", alpha=float(a)), (0, 20)), truth,
                range(1, 20))[:, 1:].mean() for a in alphas))


# -- the prediction presets, in train ---------------------------------------------------
def _train(capsys: pytest.CaptureFixture[str], *argv: str) -> dict:
    import json

    from tui.cli import main

    main(["train", *argv, "--json"])
    return json.loads(capsys.readouterr().out)


def test_train_random_walk_gives_example_6_2_with_its_claims(
        capsys: pytest.CaptureFixture[str], example_6_2: dict[tuple[str, float], np.ndarray]
) -> None:
    out = _train(capsys, "--preset", "random-walk")
    rows = {r["label"]: r for r in out["results"]}
    assert list(rows) == ["TD(0) α 0.05", "TD(0) α 0.1", "TD(0) α 0.15", "MC α 0.01",
                          "MC α 0.02", "MC α 0.03", "MC α 0.04"]
    for (method, alpha), curve in example_6_2.items():  # the very curves of the library
        name = "TD(0)" if method == "td-0" else "MC"
        row = rows[f"{name} α {alpha:g}"]
        assert row["varied"] == {"alpha": alpha} and row["metric"]["name"] == "rms"
        np.testing.assert_allclose(row["metric"]["curve"], curve)
        assert row["metric"]["mean"] == pytest.approx(curve[1:].mean())
    assert len(out["claims"]) == 3 and all(c["holds"] for c in out["claims"]), out["claims"]
    # the example's left panel: the first run of TD(0) at alpha 0.1, after 0, 1, 10, 100
    panel = out["values"]
    assert panel["label"] == "TD(0) α 0.1" and set(panel["after"]) == {"0", "1", "10", "100"}
    np.testing.assert_allclose(panel["true"], np.arange(1, 6) / 6)
    assert panel["after"]["0"] == [0.5] * 5
    # the first episode moves one value only: the last state's, towards 0 (left) or 1 (right)
    moved = [i for i, v in enumerate(panel["after"]["1"]) if v != 0.5]
    assert moved in ([0], [4]) and panel["after"]["1"][moved[0]] in (0.45, 0.55)

    def error(values: list[float]) -> float:
        return float(np.sqrt(np.mean((np.array(values) - np.arange(1, 6) / 6) ** 2)))

    assert error(panel["after"]["100"]) < error(panel["after"]["10"]) < error(panel["after"]["0"])


@pytest.mark.parametrize(("preset", "rows", "varied"), [
    ("batch-walk", 2, set()),
    ("n-step-walk", 110, {"alpha", "n"}),
    ("true-online-walk", 88, {"alpha", "lambda"}),
])
def test_the_figures_presets_run_in_train_and_their_claims_hold(
        capsys: pytest.CaptureFixture[str], preset: str, rows: int, varied: set[str]) -> None:
    out = _train(capsys, "--preset", preset)
    assert len(out["results"]) == rows
    assert {k for r in out["results"] for k in r["varied"]} == varied
    assert out["claims"] and all(c["holds"] for c in out["claims"]), out["claims"]
    text = (envs.__file__.replace("envs/__init__.py", f"tui/lab/presets/{preset}.toml"))
    assert len(out["claims"]) == open(text, encoding="utf-8").read().count("[[check]]")


def test_a_prediction_study_plots_the_books_figure_and_writes_its_csv(
        capsys: pytest.CaptureFixture[str], tmp_path) -> None:
    from tui.cli import main

    path = tmp_path / "walk.toml"
    path.write_text('env = "random-walk-19"\nruns = 5\nepisodes = 3\n\n[[predict]]\n'
                    'method = "td-lambda"\nlambda = [0.0, 0.8]\nalpha = [0.2, 0.4]\n'
                    'trace = "replacing"\n')
    main(["train", "--scenario", str(path), "--plot", "--csv", str(tmp_path / "w.csv")])
    shown = capsys.readouterr().out
    assert "TD(λ 0.8), replacing α 0.4" in shown and "lambda 0.8" in shown and "alpha" in shown
    lines = (tmp_path / "w.csv").read_text().splitlines()
    assert lines[0] == "label,method,alpha,n,lambda,episode,rms" and len(lines) == 1 + 4 * 4
    # --print-scenario writes the tables back
    main(["train", "--scenario", str(path), "--print-scenario"])
    again = tmp_path / "again.toml"
    again.write_text(capsys.readouterr().out)
    main(["train", "--scenario", str(again), "--json"])
    assert len(json_rows := __import__("json").loads(capsys.readouterr().out)["results"]) == 4
    assert json_rows[0]["settings"]["trace"] == "replacing"


@pytest.mark.parametrize(("text", "argv", "said"), [
    ('[[predict]]\nmethod = "sarsa"\n', (), "method must be one of td-0, mc"),
    ('[[predict]]\nmethod = "td-0"\nalpha = 2.0\n', (), "alpha and gamma must be in [0, 1]"),
    ('[[predict]]\nmethod = "n-step-td"\nn = 0.5\n', (), "n must be an integer"),
    ('[[predict]]\nmethod = "td-0"\nspeed = 3\n', (), "unknown key 'speed'"),
    ('env = "cliff"\n[[predict]]\nmethod = "td-0"\n', (), "runs on a random walk"),
    ('env = "random-walk"\n[[predict]]\nmethod = "td-0"\n', ("--alpha", "0.3"),
     "a prediction study's settings are its [[predict]] tables'"),
    ('env = "random-walk"\n[[predict]]\nmethod = "td-0"\n[[check]]\nmeasure = "rms"\n'
     'agent = "TD(0) α 0.7"\nat-most = 1\n', (), "no row 'TD(0) α 0.7' here"),
    ('env = "random-walk"\n[[predict]]\nmethod = "td-0"\n', ("--runs", "100000", "--episodes",
                                                          "100"), "at most 1,000,000 in all"),
    ('[[agent]]\nalgorithm = "sarsa"\n[[check]]\nmeasure = "rms"\nbest-of = "n"\n', (),
     "measure 'rms' is a prediction study's ([[predict]] tables); this experiment has none"),
])
def test_a_bad_prediction_study_is_one_line_and_exit_2(
        tmp_path, capsys: pytest.CaptureFixture[str], text: str, argv: tuple[str, ...],
        said: str) -> None:
    from tui.cli import main

    path = tmp_path / "bad.toml"
    path.write_text(text)
    with pytest.raises(SystemExit) as exit_info:
        main(["train", "--scenario", str(path), *(argv if "--runs" in argv else
                                                  ("--runs", "2", "--episodes", "2", *argv))])
    assert exit_info.value.code == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and said in err[0], err


def test_the_app_says_a_prediction_preset_runs_in_train(capsys: pytest.CaptureFixture[str]) -> None:
    from tui.cli import main

    with pytest.raises(SystemExit) as exit_info:
        main(["--preset", "random-walk"])
    assert exit_info.value.code == 2
    err = capsys.readouterr().err.strip()
    assert err.endswith("run in tabrl-tui train; the app shows control agents: tabrl-tui train "
                        "--preset random-walk")


# -- check: a learner's prediction class against ours -----------------------------------
LEARNERS = str(__import__("pathlib").Path(__file__).parent / "learners" / "prediction.py")


@pytest.mark.parametrize(("cls", "against", "env_name", "code", "said"), [
    ("TD0", "td-0", "random-walk", 0, "✓ the same V after every one of 3,000 updates"),
    ("TDLambda", "td-lambda", "random-walk-19", 0, "✓ the same V after every one of 3,000"),
    ("TD0Bootstraps", "td-0", "random-walk", 1, "0 (done)"),
    ("TDLambdaKeepsTraces", "td-lambda", "random-walk", 1, "differs at step"),
])
def test_check_compares_a_learners_v_after_every_update(
        capsys: pytest.CaptureFixture[str], cls: str, against: str, env_name: str, code: int,
        said: str) -> None:
    from tui.cli import main

    with pytest.raises(SystemExit) as exit_info:
        main(["check", f"{LEARNERS}:{cls}", "--against", against, "--env", env_name,
              "--steps", "3000"])
    assert exit_info.value.code == code
    out = capsys.readouterr().out
    assert said in out, out
    if code:  # where it parted: the transition, the value, both results, our update
        assert "V(" in out and "ours" in out and "yours" in out


def test_new_agent_td_0_starts_a_class_check_runs(capsys: pytest.CaptureFixture[str],
                                                  tmp_path) -> None:
    from tui.cli import main

    main(["new-agent", "td-0"])
    text = capsys.readouterr().out
    assert "class MyTD0:" in text and "def update(self, state, reward, next_state, done):" in text
    path = tmp_path / "my_td.py"
    path.write_text(text)
    with pytest.raises(SystemExit) as exit_info:  # the update is the learner's to write
        main(["check", str(path), "--against", "td-0"])
    assert exit_info.value.code == 2
    err = capsys.readouterr().err
    assert "update raised an error" in err and "write the TD(0) update here" in err
    # written, it agrees
    path.write_text(text.replace('raise NotImplementedError("write the TD(0) update here")',
                                 "target = reward + (0.0 if done else self.gamma * "
                                 "self.V[next_state])\n        self.V[state] += self.alpha * "
                                 "(target - self.V[state])"))
    with pytest.raises(SystemExit) as exit_info:
        main(["check", str(path), "--against", "td-0"])
    assert exit_info.value.code == 0
