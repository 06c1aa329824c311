"""Pilot tests: each key does what it says."""

from __future__ import annotations

import asyncio
from pathlib import Path

import numpy as np
import pytest

from agents.records import Episodes
from tests.tui.helpers import advance, make_app, screen_text, until_free
from tui.ui.widgets.curves import LearningCurves
from tui.ui.widgets.grid import GridView
from tui.ui.widgets.inspector import Inspector
from tui.ui.widgets.status import StatusBar

SIZE = (120, 40)


def _steps(app: object) -> list[int]:
    return [lane.total_steps for lane in app.simulation.lanes]  # type: ignore[attr-defined]


async def test_n_is_exactly_one_step_for_every_agent() -> None:
    app = make_app(agents=("q-learning", "sarsa", "expected-sarsa"))
    async with app.run_test(size=SIZE) as pilot:
        await pilot.press("n")
        assert _steps(app) == [1, 1, 1]
        await pilot.press("n", "n")
        assert _steps(app) == [3, 3, 3]
        lane = app.simulation.lanes[0]
        assert lane.last_update is not None
        text = str(app.query_one(Inspector).render())
        assert "last update  target = r + γ·max Q(" in text and "δ = target − Q(" in text


async def test_space_runs_and_pause_stops_stepping() -> None:
    app = make_app()
    async with app.run_test(size=SIZE) as pilot:
        await pilot.press("space")
        assert app.lab.running
        await pilot.pause(0.4)
        await pilot.press("space")
        assert not app.lab.running
        moved = _steps(app)
        assert min(moved) > 0
        await pilot.pause(0.3)
        assert _steps(app) == moved
        await pilot.press("space", "n")  # n pauses first
        assert not app.lab.running


async def test_e_ends_the_episode_and_the_curve_gains_a_point() -> None:
    app = make_app()
    async with app.run_test(size=SIZE) as pilot:
        await pilot.press("n", "n")
        await pilot.press("e")
        await until_free(pilot, app)  # (stepped to its end by a worker)
        lanes = app.simulation.lanes
        assert [lane.episode for lane in lanes] == [1, 1]
        assert all(not lane.in_episode for lane in lanes)
        assert app.query_one(LearningCurves).points == {"Q-learning": 1, "SARSA": 1}
        await pilot.press("e")
        await until_free(pilot, app)
        assert app.query_one(LearningCurves).points == {"Q-learning": 2, "SARSA": 2}


async def test_r_zeroes_the_tables_and_replays_the_same_run() -> None:
    app = make_app()
    async with app.run_test(size=SIZE) as pilot:
        for _ in range(30):
            await pilot.press("n")
        first = [lane.last.state for lane in app.simulation.lanes]  # type: ignore[union-attr]
        assert any(lane.agent.Q.any() for lane in app.simulation.lanes)
        await pilot.press("r")
        for lane in app.simulation.lanes:
            assert not lane.agent.Q.any() and lane.total_steps == 0 and len(lane.history) == 0
        for _ in range(30):
            await pilot.press("n")
        assert [lane.last.state for lane in app.simulation.lanes] == first  # type: ignore[union-attr]


async def test_speed_keys() -> None:
    app = make_app()
    async with app.run_test(size=SIZE) as pilot:
        assert app.lab.speed == 20
        await pilot.press("plus")
        assert app.lab.speed == 50
        await pilot.press("minus", "minus")
        assert app.lab.speed == 10
        for _ in range(12):
            await pilot.press("minus")
        assert app.lab.speed == 1
        for _ in range(12):
            await pilot.press("plus")
        assert app.lab.speed == 1000


@pytest.mark.parametrize("compiled", [False, True], ids=["python", "batch-engine"])
async def test_fast_forward_of_1000_episodes_leaves_the_app_responsive(
    compiled: bool, monkeypatch: pytest.MonkeyPatch
) -> None:
    import agents.batch

    if compiled:
        agents.batch.warm_up(*(agents.make_agent(n, 1, 1) for n in ("q-learning", "sarsa")))
    else:
        monkeypatch.setattr(agents.batch, "ready", lambda template=None: False)
        monkeypatch.setattr(agents.batch, "warm_up", lambda *templates: None)
    app = make_app()
    async with app.run_test(size=SIZE) as pilot:
        await pilot.press("f")
        assert app.lab.fast
        for _ in range(2400):
            await pilot.pause(0.05)
            if min(lane.episode for lane in app.simulation.lanes) >= 1000:
                break
        await pilot.press("f")
        assert not app.lab.fast
        await until_free(pilot, app)
        episodes = [lane.episode for lane in app.simulation.lanes]
        assert min(episodes) >= 1000
        if compiled:  # every lane gets each compiled chunk: stopping leaves them level
            assert episodes[0] == episodes[1]
        before = _steps(app)
        await pilot.press("n")
        assert _steps(app) == [b + 1 for b in before]
        # the learnt Q-learning agent walks the cliff edge; the curve holds every episode
        assert app.simulation.lanes[0].agent.greedy_actions(36) == [0]
        lane = app.simulation.lanes[0]
        assert len(lane.history) == lane.episode and lane.history.steps == lane.total_steps - 1


async def test_views_optimal_overlay_focus_and_cursor() -> None:
    app = make_app()
    async with app.run_test(size=SIZE) as pilot:
        advance(app, episodes=50)
        await pilot.press("v")
        assert app.lab.view == "q" and app.query_one("#grid-0", GridView).view == "q"
        await pilot.press("v", "v")
        assert app.lab.view == "policy"
        await pilot.press("o")
        assert "max |Q − Q*|" in str(app.query_one(Inspector).render())
        await pilot.press("tab")
        assert app.lab.focused_lane == 1 and app.query_one("#panel-1").has_class("focused")
        await pilot.press("up", "right")
        grid = app.query_one("#grid-1", GridView)
        assert grid.show_cursor and grid.cursor == (0, 1)
        assert "cursor (0,1) s=1" in str(app.query_one(Inspector).render())
        await pilot.press("tab")
        assert app.lab.focused_lane == 0


async def test_click_moves_the_cursor() -> None:
    app = make_app()
    async with app.run_test(size=SIZE) as pilot:
        grid = app.query_one("#grid-0", GridView)
        geometry = grid.geometry
        assert geometry is not None
        x = geometry.left + geometry.cell_w * 5 + 1
        y = geometry.top + geometry.cell_h * 2 + 1
        await pilot.click("#grid-0", offset=(x, y))
        assert grid.show_cursor and grid.cursor == (2, 5)


async def test_help_opens_and_closes() -> None:
    app = make_app()
    async with app.run_test(size=SIZE) as pilot:
        await pilot.press("question_mark")
        assert app.screen.__class__.__name__ == "HelpScreen"
        await pilot.press("escape")
        assert app.screen.__class__.__name__ != "HelpScreen"


async def test_i_tells_what_the_experiment_is_about_and_the_header_names_it() -> None:
    from tests.tui.helpers import preset_app

    app = preset_app("windy")
    async with app.run_test(size=SIZE) as pilot:
        await pilot.pause()
        assert "tabrl · Example 6.5: SARSA on the Windy Gridworld · seed 0" in screen_text(app)
        await pilot.press("i")
        text = screen_text(app)
        assert "watch for" in text and "the claim" in text
        assert "about 170 episodes are complete after the first 8000 time steps" in text
        assert "tabrl-tui train --preset windy" in text
        await pilot.press("escape")
        assert "the claim" not in screen_text(app)
        # another preset from the palette brings its own words
        await app.lab.changes.open_preset("maxbias")
        await pilot.pause()
        assert "tabrl · Example 6.7: Q-learning and Double Q-learning" in screen_text(app)
    plain = make_app()  # no preset: the world's id, and i says where the book's are
    async with plain.run_test(size=SIZE) as pilot:
        await pilot.pause()
        assert "tabrl · CliffWalking-v1 · seed" in screen_text(plain)
        await pilot.press("i")
        assert "No preset or scenario file says what this experiment is about" in \
            screen_text(plain)


async def test_i_says_so_where_a_scenario_states_no_claim(tmp_path: Path) -> None:
    from tui.cli.app_options import app_about, app_config, build_parser
    from tui.lab.simulation import Simulation
    from tui.ui.app import TabrlApp

    path = tmp_path / "mine.toml"
    path.write_text("# My own look at the cliff.\n"
                    'description = "two agents on the cliff"\nenv = "cliff"\n'
                    '[[agent]]\nalgorithm = "q-learning"\n')
    args = build_parser().parse_args(["--scenario", str(path)])
    config, speed = app_config(args)
    app = TabrlApp(Simulation(config), speed=speed, paused=True, show_rates=False,
                   about=app_about(args))
    async with app.run_test(size=SIZE) as pilot:
        await pilot.pause()
        await pilot.press("i")
        await pilot.pause()
        text = screen_text(app)
        assert "two agents on the cliff" in text and "the claim" in text
        assert "This experiment states no claim: nothing is checked" in text


async def test_m_cycles_the_measure_the_curves_show_and_a_preset_opens_with_its_own() -> None:
    from tests.tui.helpers import preset_app

    app = preset_app("windy")  # Example 6.5's figure: episodes completed against time steps
    async with app.run_test(size=SIZE) as pilot:
        advance(app, 30)
        await pilot.pause()
        curves = app.screen.query_one(LearningCurves)
        assert curves.border_title.startswith("episodes completed against time steps")
        assert "time step" in screen_text(app)
        seen = []
        for _ in range(7):
            await pilot.press("m")
            await pilot.pause()
            seen.append(curves.border_title.split(" (")[0].split(" · ")[0])
        assert seen == ["cumulative reward against time steps", "% of episodes reaching the goal",
                        "max Q((3,0), ·)", "return per episode", "steps per episode",
                        "episodes completed against time steps",
                        "cumulative reward against time steps"]
        # the curve itself: its last point is the episodes done, at the steps taken
        from tui.lab.measures import history_curve

        lane = app.simulation.lanes[0]
        x, returns, lengths = lane.history.series()
        steps, done = history_curve(x, returns, lengths, lane.history.stride, "episodes")
        assert done[-1] == lane.history.episodes and steps[-1] == lane.history.steps


async def test_g_plays_the_greedy_policy_and_says_where_it_loops_or_how_long_it_takes() -> None:
    app = make_app(agents=("q-learning",))
    async with app.run_test(size=SIZE) as pilot:
        # nothing learnt: every value 0, so the first action, up, from the start (3,0):
        # (2,0), (1,0), (0,0), and up again stays at (0,0), a state met before
        await pilot.press("g")
        await pilot.pause()
        assert "greedy: loops after 4 steps at (0,0) (g hides)" in screen_text(app)
        assert screen_text(app).count("◆") == 4  # the start (no agent there yet) and those
        await pilot.press("g")  # nothing learnt since: hidden
        await pilot.pause()
        assert "greedy:" not in screen_text(app) and "◆" not in screen_text(app)
        advance(app, 300)
        await pilot.press("g")
        await pilot.pause()
        text = screen_text(app)
        # Q-learning's greedy path on the cliff: along the edge, the optimal 13 steps
        assert "greedy: 13 steps to the goal, return -13 (g hides)" in text, text[:200]
        assert text.count("◆") >= 11  # the path's cells but the start, the goal and the agent
        assert app.simulation.lanes[0].total_steps == app.simulation.lanes[0].history.steps


def test_the_greedy_check_on_a_stochastic_world_ends_or_stops_at_the_cap() -> None:
    from tui.lab.greedy import greedy_run

    app = make_app(env="frozenlake", agents=("q-learning",))
    lane = app.simulation.lanes[0]
    run = greedy_run(lane, seed=1)  # slippery: drawn outcomes, no loop claimed
    assert run.outcome in ("terminal", "cap", "goal") and run.path[0] == 0
    assert greedy_run(lane, seed=1) == run  # the same seed, the same episode


async def test_four_windy_panels_show_every_row_of_their_grids() -> None:
    # 120x40 showed four and five of Windy's seven rows in a 2 x 2 layout, with no hint
    from tests.tui.helpers import preset_app

    app = preset_app("windy-moves")
    async with app.run_test(size=SIZE) as pilot:
        advance(app, 20, 3)
        await pilot.pause()
        grids = list(app.screen.query(GridView))
        assert len(grids) == 4
        for grid in grids:
            layout = grid.lane.layout
            assert layout.rows == 7 and grid.geometry is not None
            shown = (grid.size.height - grid.geometry.top) // grid.geometry.cell_h
            assert shown >= layout.rows, (grid.lane.label, grid.size, grid.geometry)
        assert app.screen.query_one(LearningCurves).size.height >= 5  # the curves stay


@pytest.mark.parametrize("width", [100, 104, 108, 112, 116, 120])
async def test_every_panels_stats_line_takes_the_same_form(width: int) -> None:
    # one panel's long numbers once put "ep 1 · t 141 · G -438" beside "episode 0 · step
    # 350 · return -1736"
    app = make_app()
    async with app.run_test(size=(width, 40)) as pilot:
        advance(app, 3, 350)
        await pilot.pause()
        lines = screen_text(app).splitlines()
        long = sum(line.count("│ episode ") for line in lines)
        short = sum(line.count("│ ep ") for line in lines)
        assert long + short == 2 and 0 in (long, short), (long, short)


async def test_a_lab_on_another_world_is_saved_under_that_worlds_name(tmp_path: Path) -> None:
    from tests.tui.helpers import preset_app

    app = preset_app("cliff")
    app.folder = tmp_path
    async with app.run_test(size=SIZE) as pilot:
        await app.lab.changes.switch_env("windy")
        await pilot.pause()
        assert "tabrl · tabrl/WindyGridworld-v0 · seed 0" in screen_text(app)  # not the cliff's
        await pilot.press("ctrl+s")
        await until_free(pilot, app)
        saved = [p.name for p in tmp_path.glob("*.npz")]
        assert len(saved) == 1 and saved[0].startswith("windy-"), saved


async def test_h_shows_the_first_or_the_last_500_episodes_after_a_long_run() -> None:
    app = make_app()
    async with app.run_test(size=SIZE) as pilot:
        advance(app, 2000)
        await pilot.pause()
        curves = app.screen.query_one(LearningCurves)
        assert curves.border_title == "return per episode (moving average of 20)"
        titles = []
        for _ in range(3):
            await pilot.press("h")
            await pilot.pause()
            titles.append(curves.border_title)
        assert titles == ["return per episode (moving average of 10) · episodes 1–500",
                          "return per episode (moving average of 10) · episodes 1,501–2,000",
                          "return per episode (moving average of 20)"]


async def test_the_average_beside_the_live_run_is_trains_mean(
        tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    import json

    from tui.cli import main
    from tui.cli.app_options import app_about, app_config, build_parser
    from tui.lab.simulation import Simulation
    from tui.ui.app import TabrlApp

    scenario = tmp_path / "cliff.toml"
    scenario.write_text('env = "cliff"\nseed = 4\nepisodes = 30\naverage = 20\n'
                        'alpha = 0.5\n[[agent]]\nalgorithm = "sarsa"\n'
                        '[[agent]]\nalgorithm = "q-learning"\n')
    args = build_parser().parse_args(["--scenario", str(scenario), "--paused"])
    config, speed = app_config(args)
    app = TabrlApp(Simulation(config), speed=speed, paused=True, about=app_about(args))
    async with app.run_test(size=SIZE) as pilot:
        curves = app.screen.query_one(LearningCurves)
        for _ in range(600):  # (the first call may load the compiled kernels)
            await pilot.pause(0.05)
            if len(app.lab.plots.averages) == 2:
                break
        await pilot.pause()
        assert curves.border_title.endswith("· mean of 20 runs, 95% band")
        assert "▀▀ mean · ░░ 95% band" in screen_text(app)  # the legend under the plot
        averaged = {i: runs.returns.mean(axis=0) for i, runs in app.lab.plots.averages.items()}
        await pilot.press("A")  # off
        await pilot.pause()
        assert app.lab.plots.averages == {} and "mean of" not in str(curves.border_title)
    main(["train", "--scenario", str(scenario), "--runs", "20", "--json"])
    rows = json.loads(capsys.readouterr().out)["results"]
    for i, row in enumerate(rows):  # the same numbers, to the last bit
        assert averaged[i].tolist() == row["returns_mean"], row["label"]


@pytest.mark.parametrize("preset", ["cliff", "windy", "maxbias", "double-q", "exploration",
                                    "dyna-maze", "blocking-maze", "shortcut-maze", "traces"])
async def test_a_presets_claim_is_checked_on_its_averaged_curves(preset: str) -> None:
    from tests.tui.helpers import preset_app

    app = preset_app(preset, average=True)
    async with app.run_test(size=SIZE) as pilot:
        lanes = len(app.simulation.lanes)
        for _ in range(2400):
            await pilot.pause(0.05)
            if len(app.lab.plots.averages) == lanes and app.lab.plots.claims:
                break
        claims = app.lab.plots.claims
        assert claims and all(c.holds for c in claims), [c.text for c in claims]
        curves = app.screen.query_one(LearningCurves)
        assert f"✓ the claim ({len(claims)}/{len(claims)}: i)" in str(curves.border_title)
        await pilot.press("i")
        text = screen_text(app)
        for claim in claims:  # each with its numbers, as the about screen shows it
            assert f"✓ {claim.text[:40]}" in text, claim.text


async def test_resizing_keeps_everything_drawn_and_small_terminals_get_a_message() -> None:
    app = make_app()
    async with app.run_test(size=SIZE) as pilot:
        advance(app, episodes=20, steps=2)
        for size in ((80, 24), (200, 60), (120, 40)):
            await pilot.resize_terminal(*size)
            await pilot.pause()
            assert not app.screen.has_class("too-small")
            grid = app.query_one("#grid-0", GridView)
            lines = [grid.render_line(y).text for y in range(grid.size.height)]
            assert sum("→" in line or "↑" in line for line in lines) >= 1
            assert any("G" in line for line in lines)
        await pilot.resize_terminal(70, 20)
        await pilot.pause()
        assert app.screen.has_class("too-small")
        assert app.query_one("#too-small").display
        await pilot.resize_terminal(100, 30)
        await pilot.pause()
        assert not app.screen.has_class("too-small")


async def test_q_quits() -> None:
    app = make_app()
    async with app.run_test(size=SIZE) as pilot:
        await pilot.press("q")
        await pilot.pause()
    assert app.return_code == 0 and not app.is_running


async def test_same_seed_same_screen_numbers() -> None:
    tables = []
    for _ in range(2):
        app = make_app(env="frozenlake")
        async with app.run_test(size=SIZE) as pilot:
            advance(app, episodes=50, steps=3)
            await pilot.press("n")
            tables.append(np.stack([lane.agent.Q for lane in app.simulation.lanes]))
    np.testing.assert_array_equal(tables[0], tables[1])


def test_counts_are_rounded_never_cut() -> None:
    from tui.ui.widgets.grid import fit_count

    assert [fit_count(x, 3) for x in (7, 359, 999, 1000, 1234, 12345, 999_999)] == [
        "7", "359", "999", "1k", "1k", "12k", "1M"]
    assert fit_count(1234, 4) == "1234" and fit_count(12345, 4) == "12k"
    assert fit_count(2_500_000, 4) == "2.5M" and fit_count(5, 1) == "5"
    assert fit_count(10**13, 3) == "+++"


def test_episode_history_stays_bounded_and_keeps_totals() -> None:
    from tui.lab.simulation import EpisodeHistory

    history = EpisodeHistory(capacity=100)
    returns = np.arange(1000, dtype=float)
    for chunk in np.array_split(returns, 37):  # uneven chunks, as fast-forward delivers them
        history.extend(Episodes.plain(chunk, np.full(chunk.size, 2)))
    assert len(history) == 1000 and history.steps == 2000 and history.last_return == 999.0
    x, y, lengths = history.series()
    assert len(y) <= 100 and history.stride == 16
    # each point is the mean of the episodes it stands for, placed at their centre
    np.testing.assert_allclose(y, x - 1)
    np.testing.assert_allclose(lengths, 2.0)
    small = EpisodeHistory()
    small.extend(Episodes.plain(np.array([-13.0]), np.array([13])))
    assert small.series()[1].tolist() == [-13.0] and small.stride == 1


async def test_help_over_a_running_and_fast_forwarding_app() -> None:
    app = make_app()
    async with app.run_test(size=SIZE) as pilot:
        await pilot.press("plus", "plus", "space", "question_mark")
        await pilot.pause(0.5)  # the simulation goes on under the help screen
        assert app.screen.__class__.__name__ == "HelpScreen"
        await pilot.press("escape", "f", "question_mark")
        await pilot.pause(0.5)
        await pilot.press("escape", "f")
        assert not app.lab.fast and min(lane.episode for lane in app.simulation.lanes) > 0


async def test_leaving_during_fast_forward_stops_the_worker() -> None:
    app = make_app()
    async with app.run_test(size=SIZE) as pilot:
        await pilot.press("f")
        await pilot.pause(0.5)
        assert app.simulation.total_steps > 0
    await asyncio.sleep(0.2)
    after_exit = app.simulation.total_steps
    await asyncio.sleep(0.5)
    assert app.simulation.total_steps == after_exit  # nothing trains once the app is gone


def _episode_on_screen(app: object) -> int:
    """The episode number the first panel's statistics line shows."""

    shown = _panel_stats(app)
    return shown[0][0] if shown else -1


async def test_f_moves_the_episode_count_on_screen_within_a_second_ten_launches() -> None:
    """The frames come from the worker (it hands the simulation over for each), so no race
    can leave the screen at episode 0 while it trains."""
    import time

    for _ in range(10):
        app = make_app(env="frozenlake")
        async with app.run_test(size=SIZE) as pilot:
            assert _episode_on_screen(app) == 0
            await pilot.press("f")
            started = time.perf_counter()
            while _episode_on_screen(app) <= 0 and time.perf_counter() - started < 1.0:
                await pilot.pause(0.02)
            assert _episode_on_screen(app) > 0
            assert app.lab.fast_running and "▶▶ fast" in app.query_one(StatusBar).right
            await pilot.press("f")  # answered at once; the worker hands the simulation back
            assert "▶▶ fast" not in app.query_one(StatusBar).right
            await until_free(pilot, app)
            shown = _episode_on_screen(app)
            assert shown == app.simulation.lanes[0].episode


@pytest.mark.parametrize("env", ["cliff", "frozenlake"])
def test_fast_forward_gives_the_same_numbers_compiled_or_not(env: str) -> None:
    # Python fast-forward (before the kernel is loaded) and the batch engine's continue the
    # same streams with the same rules: which one ran must not show on the screen
    from tui.cli.app_options import app_config, build_parser
    from tui.lab.simulation import Simulation

    config, _ = app_config(build_parser().parse_args(["--env", env, "--seed", "4"]))
    python, compiled = Simulation(config), Simulation(config)
    for sim, flag in ((python, False), (compiled, True)):
        sim.step(7)  # mid-episode: both finish it by stepping, then fast-forward
        sim.fast_forward(40, compiled=flag)
        sim.step(5)
    for a, b in zip(python.lanes, compiled.lanes, strict=True):
        np.testing.assert_array_equal(a.agent.Q, b.agent.Q)
        np.testing.assert_array_equal(a.agent.visit_counts, b.agent.visit_counts)
        assert a.history.series()[1].tolist() == b.history.series()[1].tolist()
        assert a.position == b.position and a.total_steps == b.total_steps
        assert a.last_update == b.last_update is not None


def test_the_moving_average_widens_with_the_episodes_shown() -> None:
    from tui.lab.series import average_window

    assert [average_window(n) for n in (0, 50, 1000, 1001, 16_000, 100_000, 3_000_000)] == [
        10, 10, 10, 20, 200, 1000, 50_000]


async def test_the_curves_title_names_the_window_after_a_long_fast_forward() -> None:
    app = make_app(env="frozenlake")
    async with app.run_test(size=SIZE) as pilot:
        curves = app.query_one(LearningCurves)
        assert curves.border_title == "return per episode (moving average of 10)"
        app.simulation.fast_forward(16_000, compiled=True)
        app.lab.redraw_curves()
        await pilot.pause()
        assert curves.border_title == "return per episode (moving average of 200)"


async def test_curves_survive_an_agent_whose_every_point_is_below_the_scale() -> None:
    """The scale starts at the 5th percentile of all returns: an agent with one terrible
    episode had all its points clipped, and plotext's legend then indexed an empty series
    (IndexError: the whole app died; found serving ten browser tabs). Outliers are drawn on
    the floor of the scale now."""
    app = make_app()
    async with app.run_test(size=SIZE) as pilot:
        lanes = app.simulation.lanes
        lanes[0].history.extend(Episodes.plain(np.array([-2432.0]), np.array([650])))
        lanes[1].history.extend(Episodes.plain(-np.linspace(13.0, 40.0, 40), np.full(40, 13)))
        app.lab.redraw_curves()
        await pilot.pause()
        assert app.query_one(LearningCurves).plt.build()  # (plotext draws both, clipped)
        legend = str(app.query_one(LearningCurves).border_subtitle)
        assert "Q-learning" in legend and "SARSA" in legend
        await pilot.press("n")  # the app is alive
        assert lanes[0].total_steps == 1


async def test_a_plotting_error_shows_a_line_instead_of_ending_the_app() -> None:
    app = make_app()
    async with app.run_test(size=SIZE) as pilot:
        curves = app.query_one(LearningCurves)

        def broken() -> str:
            raise IndexError("list index out of range")

        curves._plot.build = broken  # type: ignore[method-assign]
        app.lab.redraw_curves()  # (new data: the plot is built again, and fails)
        assert "cannot be drawn at this size: IndexError" in str(curves.render())
        curves.refresh()
        await pilot.press("n")
        assert app.simulation.lanes[0].total_steps == 1


def _panel_stats(app: object) -> list[tuple[int, int]]:
    """(episode, step) as each panel's statistics line shows it, in the panels' order."""
    import re

    found = re.findall(r"\b(?:episode|ep) (\d+) · (?:step|t) (\d+) ", screen_text(app))  # type: ignore[arg-type]
    return [(int(e), int(t)) for e, t in found]


async def test_r_keeps_the_screen_drawing_what_runs_after_it() -> None:
    """r made new lanes while the panels kept drawing the old ones: the grids, the status
    lines and the inspector froze for good while the simulation ran on."""
    app = make_app()
    async with app.run_test(size=SIZE) as pilot:
        for _ in range(6):
            await pilot.press("n")
        assert _panel_stats(app) == [(0, 6), (0, 6)]
        await pilot.press("r")
        await pilot.pause()
        assert _panel_stats(app) == [(0, 0), (0, 0)]
        for _ in range(3):
            await pilot.press("n")
        await pilot.pause()
        assert _panel_stats(app) == [(0, 3), (0, 3)]
        inspector = str(app.query_one(Inspector).render())
        assert "last update  target = " in inspector
        await pilot.press("space")
        await pilot.pause(0.6)
        await pilot.press("space")
        await pilot.pause()
        shown = [(lane.episode, lane.t) for lane in app.simulation.lanes]
        assert shown[0][0] > 0 or shown[0][1] > 3
        assert _panel_stats(app) == shown


def _nopath_map(folder: Path) -> Path:
    path = folder / "nopath.toml"
    path.write_text("name = \"No path\"\ngrid = '''\nS.#..\n..#.G\n'''\n", encoding="utf-8")
    return path


async def test_fast_forward_where_no_path_reaches_the_goal_answers_every_key(
        tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    """Episodes of 100,000 steps on the Python path (before the engine is compiled): f, space
    and ? are answered at once, and the status line says why the episodes are so long."""
    import agents.batch

    monkeypatch.setattr(agents.batch, "ready", lambda template=None: False)
    monkeypatch.setattr(agents.batch, "warm_up", lambda *templates: None)
    app = make_app(env=f"map:{_nopath_map(tmp_path)}")
    async with app.run_test(size=SIZE) as pilot:
        assert "no path reaches the goal" in screen_text(app)
        await pilot.press("f")
        await pilot.pause(0.5)
        assert app.lab.fast_running and "no path reaches the goal" in screen_text(app)
        await pilot.press("f")  # stop: answered at once, the simulation back within a moment
        assert "▶▶ fast" not in screen_text(app)
        took = await until_free(pilot, app)
        assert took < 2.0
        steps = app.simulation.lanes[0].total_steps
        await pilot.pause(0.3)
        assert app.simulation.lanes[0].total_steps == steps > 0  # stopped: nothing trains
        history = app.simulation.lanes[0].history
        _, _, lengths = history.series()
        assert history.episodes >= 1 and lengths.max() <= 100_000  # the cap, or cut by f
        episodes = [lane.episode for lane in app.simulation.lanes]
        assert max(episodes) - min(episodes) <= 1  # long episodes: a chunk of one each
        await pilot.press("n")
        await pilot.pause()
        assert app.simulation.lanes[0].total_steps == steps + 1
        assert _panel_stats(app) == [(lane.episode, lane.t) for lane in app.simulation.lanes]
        await pilot.press("f")
        await pilot.pause(0.3)
        await pilot.press("space")  # space stops fast-forward too
        assert "▶▶ fast" not in screen_text(app)
        await until_free(pilot, app)
        await pilot.press("f")
        await pilot.pause(0.3)
        await pilot.press("question_mark")  # help opens over a fast-forwarding app
        await pilot.pause()
        assert app.screen.__class__.__name__ == "HelpScreen"
        await pilot.press("escape", "f")
        await until_free(pilot, app)


async def test_a_key_that_changes_the_lab_during_fast_forward_waits_for_the_worker(
        tmp_path: Path) -> None:
    """n, r and ctrl+s during fast-forward: each is answered at once and done once the
    worker hands the simulation back (nothing touches it while the worker has it)."""
    app = make_app()
    app.folder = tmp_path
    async with app.run_test(size=SIZE) as pilot:
        await pilot.press("f")
        await pilot.pause(0.3)
        await pilot.press("ctrl+s")  # saved between two chunks; fast-forward goes on
        await pilot.pause(0.3)
        assert len(list(tmp_path.glob("lab-*.npz"))) == 1 and app.lab.fast
        await pilot.press("r")
        await until_free(pilot, app)
        assert not app.lab.fast and all(lane.total_steps == 0 for lane in app.simulation.lanes)
        assert _panel_stats(app) == [(0, 0), (0, 0)]


async def test_e_where_no_path_reaches_the_goal_finishes_off_the_event_loop(
        tmp_path: Path) -> None:
    """e steps each episode to its end: 100,000 steps here (no time limit, no path), in a
    worker that keys interrupt, drawing as it goes."""
    app = make_app(env=f"map:{_nopath_map(tmp_path)}")
    async with app.run_test(size=SIZE) as pilot:
        await pilot.press("e")
        await pilot.pause(0.3)
        assert app.lab.fast_running  # still stepping, and the app answers meanwhile
        assert app.query_one(StatusBar).right == "▶ stepping to the episode's end"
        await pilot.press("question_mark")
        await pilot.pause()
        assert app.screen.__class__.__name__ == "HelpScreen"
        await pilot.press("escape", "n")  # n stops it where it is, then steps once
        await until_free(pilot, app)
        assert _panel_stats(app) == [(lane.episode, lane.t) for lane in app.simulation.lanes]
        first = app.simulation.lanes[0]
        assert first.in_episode and first.t > 1


def test_the_td_line_reads_as_the_formula_with_the_numbers_it_used() -> None:
    import envs
    from agents.base import UpdateRecord
    from tui.ui.format import format_update

    cliff = envs.layout(envs.make("cliff"))
    # hand-worked: Q((3,0),↑) = -7.5, r = -1, max Q((2,0),·) = -7, α 0.1, γ 1:
    # target -8, δ = -8 - (-7.5) = -0.5, Q ← -7.5 + 0.1 × -0.5 = -7.55
    def record(*values: object, **more: object) -> UpdateRecord:
        names = ("state", "action", "reward", "discount", "kind", "next_state", "next_action",
                 "bootstrap", "target", "old_value", "new_value", "alpha", "td_error")
        return UpdateRecord(**dict(zip(names, values, strict=True)), **more)  # type: ignore[arg-type]

    u = record(36, 0, -1.0, 1.0, "max", 24, None, -7.0, -8.0, -7.5, -7.55, 0.1, -0.5)
    assert format_update(u, cliff) == (
        "target = r + γ·max Q((2,0),·) = -1.00 + 1.00 × -7.00 = -8.00",
        "δ = target − Q((3,0),↑) = -8.00 − (-7.50) = -0.50   Q((3,0),↑) ← -7.50 + 0.10 × "
        "(-0.50) = -7.55")
    maxbias = envs.layout(envs.make("maxbias"))
    end = record(1, 2, -0.3, 0.0, "terminal", None, None, 0.0, -0.3, 0.0, -0.03, 0.1, -0.3)
    assert format_update(end, maxbias) == (
        "target = r = -0.30 (s' terminal)",
        "δ = target − Q(B,b3) = -0.30 − 0.00 = -0.30   Q(B,b3) ← 0.00 + 0.10 × (-0.30) = -0.03")
    nstep = record(0, 1, 0.5, 0.81, "sample", 1, 0, 2.0, 2.12, 1.0, 1.112, 0.1, 1.12,
                         steps=2)
    assert format_update(nstep, maxbias)[0] == \
        "target = G₂ + γ²·Q(B,b1) = 0.50 + 0.81 × 2.00 = 2.12"


async def test_maxbias_opens_on_its_own_measure_the_share_of_left_from_a() -> None:
    # Figure 6.5 is "% left actions from A": the lanes watch A and the curves draw it
    from tests.tui.helpers import preset_app
    from tui.lab.measures import episode_curve

    app = preset_app("maxbias")
    async with app.run_test(size=SIZE) as pilot:
        lanes = app.simulation.lanes
        left = [0, 0]  # episodes whose action in A was left, per lane, as stepped
        for _ in range(400):
            app.simulation.step(1)
            for i, lane in enumerate(lanes):
                record = lane.last
                if record is not None and record.t == 0:
                    left[i] += record.action == 0
        app.lab.refresh_all()
        await pilot.pause()
        curves = app.screen.query_one(LearningCurves)
        assert curves.border_title.startswith("% left from A (moving average of 10)")
        for i, lane in enumerate(lanes):
            _x, share, _avg = episode_curve(lane.history, "action-share", 10)
            assert share.size == lane.episode > 100
            # (an episode under way after its first step, left or right, is not in yet)
            last = lane.last
            under_way = lane.in_episode and last is not None and last.action == 0
            assert share.sum() == pytest.approx(100.0 * (left[i] - under_way))
        # the last of m's cycle (return, length, episodes, cumulative reward, max Q(A,·),
        # % left from A): return comes round next
        await pilot.press("m")
        await pilot.pause()
        assert curves.border_title.startswith("return per episode")
        text = screen_text(app)
        assert "left" in text and "right" in text and "b1" in text  # the actions named


BIG_MAP = "name = \"Big\"\ngrid = '''\n" + "\n".join(
    "S" + "." * 69 if r == 0 else "." * 69 + "G" if r == 23 else "." * 70 for r in range(24)
) + "\n'''\n"


async def test_a_grid_too_big_for_its_panel_scrolls_with_the_cursor_and_says_what_is_in_view(
        tmp_path: Path) -> None:
    path = tmp_path / "big.toml"
    path.write_text(BIG_MAP, encoding="utf-8")
    app = make_app(env=f"map:{path}")
    async with app.run_test(size=SIZE) as pilot:
        await pilot.pause()
        grid = app.screen.query(GridView).first()
        g = grid.geometry
        assert g is not None and g.cell_w == 2 and (g.row0, g.col0) == (0, 0)
        assert g.rows < 24 and g.cols < 70
        text = screen_text(app)
        assert f"rows 1–{g.rows}/24 cols 1–{g.cols}/70" in text
        for _ in range(30):  # the cursor down past the last row in view: the rows follow
            await pilot.press("down")
        for _ in range(50):
            await pilot.press("right")
        await pilot.pause()
        g = grid.geometry
        assert g is not None and grid.cursor == (23, 50)
        assert g.row0 + g.rows == 24 and g.col0 <= 50 < g.col0 + g.cols
        assert f"rows {g.row0 + 1}–24/24 cols {g.col0 + 1}–{g.col0 + g.cols}/70" in \
            screen_text(app)


async def test_z_zooms_the_focused_panel_to_the_screen_and_back() -> None:
    from tests.tui.helpers import preset_app

    app = preset_app("windy-moves")  # four panels, 2 x 2
    async with app.run_test(size=SIZE) as pilot:
        await pilot.pause()
        grids = list(app.screen.query(GridView))
        assert all(g.geometry is not None and g.geometry.cell_h == 1 for g in grids)
        await pilot.press("tab", "z")
        await pilot.pause()
        shown = [g for g in grids if g.parent is not None and g.parent.display]
        assert [g.index for g in shown] == [1]
        assert not app.screen.query_one(LearningCurves).display
        g = shown[0].geometry
        assert g is not None and g.cell_h == 3 and g.rows == 7 and g.cols == 10
        assert "king's moves" in screen_text(app) and "four moves ·" not in screen_text(app)
        await pilot.press("z")
        await pilot.pause()
        assert all(g.parent is not None and g.parent.display for g in grids)
        assert app.screen.query_one(LearningCurves).display


async def test_the_settings_form_shows_the_settings_the_agent_uses_and_the_run_waits() -> None:
    from textual.widgets import Select

    app = make_app(agents=("q-learning",))
    async with app.run_test(size=SIZE) as pilot:
        app.lab.running = True
        await pilot.press("s")
        await pilot.pause()
        form = app.screen

        def shown() -> set[str]:
            return {row.id.removeprefix("row-") for row in form.query(".row")
                    if row.display and row.id}

        # epsilon-greedy, constant schedule, Q-learning: no temperature, c, decay, n
        assert shown() == {"algorithm", "label", "alpha", "gamma", "epsilon", "exploration",
                           "schedule", "init-value"}
        assert not app.lab.running  # held while the form is open
        form.query_one("#field-exploration", Select).value = "ucb"
        form.query_one("#field-algorithm", Select).value = "n-step-sarsa"
        await pilot.pause()
        assert {"c", "n"} <= shown() and not {"epsilon", "schedule", "epsilon-min"} & shown()
        form.query_one("#field-exploration", Select).value = "boltzmann"
        form.query_one("#field-schedule", Select).value = "exponential"
        await pilot.pause()
        assert {"temperature", "epsilon-min", "decay"} <= shown()
        assert not {"epsilon", "c", "rate", "k"} & shown()
        await pilot.press("escape")
        await pilot.pause()
        assert app.lab.running  # and it goes on when the form closes


async def test_the_footer_lists_the_keys_before_the_app_first_has_focus() -> None:
    # a served page starts unfocused: Textual's own footer stayed empty until a click
    from textual.app import App

    app = make_app()
    app.set_reactive(App.app_focus, False)
    async with app.run_test(size=SIZE) as pilot:
        await pilot.pause()
        assert not app.app_focus
        footer = screen_text(app).splitlines()[-1]
        assert "? Help" in footer and "q Quit" in footer and "space Run/Pause" in footer


async def test_v_reaches_the_traces_view_where_an_agent_keeps_traces() -> None:
    app = make_app(agents=("sarsa-lambda", "sarsa"))
    async with app.run_test(size=SIZE) as pilot:
        advance(app, 0, 30)
        for _ in range(3):
            await pilot.press("v")
        await pilot.pause()
        assert app.lab.view == "traces"
        text = screen_text(app)
        assert "eligibility traces" in text and "trace e" in text
        assert "no traces: this agent learns without them" in text  # SARSA's panel
        lane = app.simulation.lanes[0]
        grid = app.screen.query(GridView).first()
        values, seen = grid.heat()
        assert lane.agent.E.any() and seen.sum() == (lane.agent.E.max(axis=1) > 0).sum()
        await pilot.press("v")
        assert app.lab.view == "policy"
    plain = make_app()
    async with plain.run_test(size=SIZE) as pilot:
        for _ in range(3):
            await pilot.press("v")
        assert plain.lab.view == "policy"  # no agent with traces: three views


async def test_v_reaches_the_model_view_of_a_planner_with_its_last_planning_marked() -> None:
    app = make_app("dyna-maze", agents=("dyna-q", "q-learning"), gamma=0.95)
    async with app.run_test(size=SIZE) as pilot:
        advance(app, 0, 40)
        while app.lab.view != "model":
            await pilot.press("v")
        await pilot.pause()
        text = screen_text(app)
        assert "the planner's model" in text and "actions known" in text
        assert "◇ planned  actions known  0" in text
        assert "no model: this agent learns without one" in text
        lane = app.simulation.lanes[0]
        count, last = lane.planned
        assert count == 5 and len(last) == 3 and all(u.kind == "planned" for u in last)
        assert lane.planned_states and "◇" in text
        grid = app.screen.query(GridView).first()
        values, seen = grid.heat()
        known = (lane.agent.model_next > 0).sum(axis=1)  # type: ignore[attr-defined]
        assert values.sum() == known.sum() == lane.agent.model_regs[0]  # type: ignore[attr-defined]
        assert "planning     5 updates from the model, the last 3: Q(" in text


async def test_h_shows_the_first_or_last_ten_thousand_steps_of_a_time_step_measure() -> None:
    from tui.ui.widgets.curves import SPAN_STEPS

    app = make_app(agents=("q-learning",))
    async with app.run_test(size=SIZE) as pilot:
        advance(app, 1500)  # tens of thousands of steps
        app.lab.measure = "cumulative-reward"
        await pilot.pause()
        curves = app.screen.query_one(LearningCurves)
        end = app.simulation.lanes[0].history.steps
        assert end > 2 * SPAN_STEPS
        assert curves.border_title.startswith("cumulative reward against time steps")
        await pilot.press("h")
        await pilot.pause()
        assert "· steps 0–10,000" in curves.border_title
        assert "10,000" in screen_text(app)  # the x axis ends there
        await pilot.press("h")
        await pilot.pause()
        assert f"· steps {end - SPAN_STEPS:,}–{end:,}" in curves.border_title


async def _averaged(app: object, pilot: object) -> str:
    for _ in range(2400):  # (the averages run in the background, on the engine)
        await pilot.pause(0.05)  # type: ignore[attr-defined]
        if len(app.lab.plots.averages) == len(app.simulation.lanes):  # type: ignore[attr-defined]
            break
    await pilot.pause(0.3)  # type: ignore[attr-defined]
    return screen_text(app)  # type: ignore[arg-type]


@pytest.mark.parametrize(("preset", "first", "last", "marks"), [
    ("dyna-maze", "2", "50", ("20", "50", "100", "500")),  # Figure 8.2: a log axis of steps
    ("windy", "0", "8,000", ("0", "50", "100", "150")),  # Example 6.5's figure
    ("maxbias", "1", "300", ("0", "20", "40", "60", "80", "100")),  # Figure 6.5: % left
])
async def test_the_averaged_figure_is_drawn_in_the_experiments_own_axes(
        preset: str, first: str, last: str, marks: tuple[str, ...]) -> None:
    import re

    from tests.tui.helpers import preset_app

    app = preset_app(preset, average=True)
    async with app.run_test(size=(120, 40)) as pilot:
        text = await _averaged(app, pilot)
    lines = text.splitlines()
    axis = next(i for i, line in enumerate(lines) if "└┬" in line)
    ticks = lines[axis + 1].strip("│ ").split()
    assert ticks[0] == first and ticks[-1] == last, ticks
    labels = [m.group(1) for line in lines[:axis] if (m := re.match(r"│\s*([-\d.,]+)┤", line))]
    assert list(marks) == [x for x in labels[::-1] if x in marks], labels  # upright, round
    legend = next(line for line in lines if "95% band" in line and "━━" in line)
    assert "mean · ░" in legend


@pytest.mark.parametrize("size", [(80, 24), (100, 30), (120, 40), (160, 50)])
async def test_the_footer_lists_help_and_quit_first_and_cuts_no_key(size: tuple[int, int]) -> None:
    from tui.ui.actions import ACTIONS

    app = make_app()
    async with app.run_test(size=size) as pilot:
        await pilot.pause()
        footer = screen_text(app).splitlines()[-1]
    assert footer.startswith(" ? Help  q Quit  ") and footer.rstrip().endswith("▏^p palette")
    shown = footer.split("▏")[0].split("  ")
    names = {a.footer for a in ACTIONS if a.show}
    for item in (x.strip() for x in shown if x.strip()):
        assert item.split(" ", 1)[1] in names, (item, footer)  # each key whole, never cut


def _app_presets() -> list[str]:
    from tui.lab.scenario import PRESETS, TRAIN_ONLY

    return [p for p in PRESETS if p not in TRAIN_ONLY]


@pytest.mark.parametrize("size", [(80, 24), (100, 30)])
@pytest.mark.parametrize("preset", _app_presets())
async def test_a_small_screen_shows_the_focused_grid_whole_and_six_rows_of_curves(
        preset: str, size: tuple[int, int]) -> None:
    """Below 100x30 (and at it): the focused agent's grid with every row, the curves with
    at least 6 rows of plot, read off the screen; tab moves to the next agent, whole too."""
    import re

    from tests.tui.helpers import preset_app

    app = preset_app(preset)
    async with app.run_test(size=size) as pilot:
        advance(app, 5, 2)
        await pilot.pause()
        lanes = len(app.simulation.lanes)
        seen = []
        for turn in range(min(lanes, 2)):
            text = screen_text(app)
            lines = text.splitlines()
            # every row and column of the focused grid: a grid cut says which are in view
            assert not re.search(r"rows \d+–\d+/\d+|cols \d+–\d+/\d+", text), (turn, text)
            top = next(i for i, line in enumerate(lines) if "┌" in line and "┐" in line)
            bottom = next(i for i, line in enumerate(lines) if "└┬" in line or "└─" in line)
            assert bottom - top - 1 >= 6, text  # rows of plot
            assert lines[-1].startswith(" ? Help  q Quit")
            seen.append(app.lab.focused_lane)
            await pilot.press("tab")
            await pilot.pause()
        assert len(set(seen)) == len(seen)


async def test_the_compact_inspector_keeps_the_target_whole_with_four_agents() -> None:
    from tests.tui.helpers import preset_app

    app = preset_app("windy-moves")  # four agents: the inspector is two lines, no border
    async with app.run_test(size=(120, 40)) as pilot:
        advance(app, 3, 2)
        await pilot.pause()
        lane = app.simulation.lanes[app.lab.focused_lane]
        assert lane.last_update is not None
        u = lane.last_update
        inspector = app.lab._inspector
        assert inspector.has_class("compact")
        line = str(inspector.render()).splitlines()[0]
    # the target, whole: r + gamma * Q(s', a') and its value, as the update used it
    assert line.startswith("target = r + γ·Q(") and f"= {u.target:.2f}" in line, line


async def test_the_plot_is_built_again_only_when_its_data_or_size_changes() -> None:
    app = make_app()
    async with app.run_test(size=SIZE) as pilot:
        advance(app, 5)
        await pilot.pause()
        curves = app.query_one(LearningCurves)
        built = []
        build = curves._plot.build

        def counted() -> str:
            built.append(1)
            return build()

        curves._plot.build = counted  # type: ignore[method-assign]
        app.lab.redraw_curves()
        curves.render()
        assert len(built) == 1
        curves.border_title = "another title"  # (a repaint, nothing new to plot)
        curves.render()
        curves.render()
        assert len(built) == 1
        app.lab.redraw_curves()  # new data: built again
        curves.render()
        assert len(built) == 2
