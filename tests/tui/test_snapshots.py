"""Pictures of key screens (pytest-textual-snapshot). Each SVG was opened and looked at."""

from __future__ import annotations

from collections.abc import Callable

import pytest
from textual.pilot import Pilot

from tests.tui.helpers import advance, make_app, preset_app

SIZE = (120, 40)


def _before(episodes: int = 0, steps: int = 0, keys: tuple[str, ...] = ()) -> Callable:
    async def run_before(pilot: Pilot) -> None:
        advance(pilot.app, episodes, steps)  # type: ignore[arg-type]
        for key in keys:
            await pilot.press(key)
        await pilot.pause()

    return run_before


def test_default_screen(snap_compare: Callable) -> None:
    assert snap_compare(make_app(), terminal_size=SIZE, run_before=_before())


def test_default_after_seeded_steps(snap_compare: Callable) -> None:
    assert snap_compare(make_app(), terminal_size=SIZE, run_before=_before(200, 5))


@pytest.mark.parametrize(
    ("env", "episodes"),
    [("frozenlake", 300), ("frozenlake8x8", 300), ("taxi", 300), ("windy", 150),
     ("windy-kings", 150), ("maxbias", 100)],
)
def test_every_env(snap_compare: Callable, env: str, episodes: int) -> None:
    assert snap_compare(make_app(env), terminal_size=SIZE, run_before=_before(episodes, 4))


def test_q_values_view(snap_compare: Callable) -> None:
    assert snap_compare(make_app(), terminal_size=SIZE, run_before=_before(200, 3, ("v",)))


def test_visit_counts_view(snap_compare: Callable) -> None:
    assert snap_compare(make_app(), terminal_size=SIZE, run_before=_before(200, 3, ("v", "v")))


def test_optimal_overlay_and_cursor(snap_compare: Callable) -> None:
    keys = ("o", "up", "up", "right", "right")
    assert snap_compare(make_app(), terminal_size=SIZE, run_before=_before(60, 2, keys))


def test_help_screen(snap_compare: Callable) -> None:
    assert snap_compare(make_app(), terminal_size=SIZE, run_before=_before(keys=("question_mark",)))


def test_about_screen_of_a_preset(snap_compare: Callable) -> None:
    assert snap_compare(preset_app("maxbias"), terminal_size=SIZE, run_before=_before(keys=("i",)))


@pytest.mark.parametrize("episodes", [0, 300])  # a policy that loops, one that reaches G
def test_greedy_check(snap_compare: Callable, episodes: int) -> None:
    app = make_app(agents=("q-learning", "sarsa"))
    assert snap_compare(app, terminal_size=SIZE, run_before=_before(episodes, 0, keys=("g",)))


def test_average_beside_the_live_run(snap_compare: Callable) -> None:
    # Example 6.6 as the book draws it: the mean of 100 runs of each, beside one live run
    async def run_before(pilot: Pilot) -> None:
        app = pilot.app
        for _ in range(1200):
            await pilot.pause(0.05)
            if len(app.lab.plots.averages) == 2:  # type: ignore[attr-defined]
                break
        advance(app, 100, 3)  # type: ignore[arg-type]
        await pilot.pause()

    assert snap_compare(preset_app("cliff", average=True), terminal_size=SIZE,
                        run_before=run_before)


def test_small_80x24(snap_compare: Callable) -> None:
    assert snap_compare(make_app(), terminal_size=(80, 24), run_before=_before(100, 3))


def test_large_160x50_four_agents(snap_compare: Callable) -> None:
    app = make_app(agents=("q-learning", "sarsa", "expected-sarsa", "double-q"))
    assert snap_compare(app, terminal_size=(160, 50), run_before=_before(150, 3))


def test_too_small_terminal(snap_compare: Callable) -> None:
    assert snap_compare(make_app(), terminal_size=(70, 20), run_before=_before())


@pytest.mark.parametrize(("preset", "episodes"),
                         [("windy-moves", 150), ("epsilon-schedules", 300), ("n-step", 100),
                          ("windy", 100)])
def test_presets(snap_compare: Callable, preset: str, episodes: int) -> None:
    assert snap_compare(preset_app(preset), terminal_size=SIZE, run_before=_before(episodes, 3))


def test_settings_screen_with_a_refused_value(snap_compare: Callable) -> None:
    async def run_before(pilot: Pilot) -> None:
        advance(pilot.app, 50, 2)  # type: ignore[arg-type]
        await pilot.press("s")
        await pilot.pause()
        await pilot.press("backspace", "backspace", "backspace", "2")  # alpha 0.5 -> 2
        await pilot.pause()

    assert snap_compare(make_app(), terminal_size=SIZE, run_before=run_before)


def test_curves_mark_a_settings_change(snap_compare: Callable) -> None:
    async def run_before(pilot: Pilot) -> None:
        app = pilot.app
        advance(app, 100)  # type: ignore[arg-type]
        sim = app.simulation  # type: ignore[attr-defined]
        from dataclasses import replace

        spec = sim.lanes[1].spec
        sim.change_agent(1, replace(spec, settings=replace(spec.settings, epsilon=0.01)))
        advance(app, 100, 2)  # type: ignore[arg-type]
        await pilot.pause()

    assert snap_compare(make_app(), terminal_size=SIZE, run_before=run_before)


def test_draw_mode_on_the_dyna_maze(snap_compare: Callable) -> None:
    async def run_before(pilot: Pilot) -> None:
        advance(pilot.app, 40, 3)  # type: ignore[arg-type]
        await pilot.press("o", "d", "right", "right", "right", "number_sign", "down")
        await pilot.pause()

    assert snap_compare(make_app("dyna-maze", gamma=0.95), terminal_size=SIZE,
                        run_before=run_before)


def test_blocking_maze_after_its_change(snap_compare: Callable) -> None:
    # 60 episodes take well over 1000 steps: the gap has moved to the left
    assert snap_compare(make_app("blocking-maze", gamma=0.95, init_value=1.0, alpha=1.0),
                        terminal_size=SIZE, run_before=_before(60, 2))


@pytest.mark.parametrize(("preset", "episodes", "keys"), [
    ("maxbias", 300, ()),  # Figure 6.5's measure: % left from A
    ("double-q", 200, ()),  # max Q(A, ·) as it learns
    ("frozenlake", 300, ()),  # % of episodes reaching the goal
    ("cliff", 200, ("m",)),  # steps per episode
    ("cliff", 200, ("m", "m", "m")),  # cumulative reward against time steps
], ids=["action-share", "value", "success", "length", "cumulative-reward"])
def test_each_measure(snap_compare: Callable, preset: str, episodes: int,
                      keys: tuple[str, ...]) -> None:
    assert snap_compare(preset_app(preset), terminal_size=SIZE,
                        run_before=_before(episodes, 2, keys))


def test_medium_100x30(snap_compare: Callable) -> None:
    assert snap_compare(make_app(), terminal_size=(100, 30), run_before=_before(100, 3))


def test_a_scrolled_grid(snap_compare: Callable, tmp_path: object) -> None:
    from pathlib import Path

    from tests.tui.test_app import BIG_MAP

    path = Path(str(tmp_path)) / "big.toml"
    path.write_text(BIG_MAP, encoding="utf-8")
    keys = ("down",) * 30 + ("right",) * 50
    assert snap_compare(make_app(f"map:{path}"), terminal_size=SIZE,
                        run_before=_before(0, 40, keys))


def test_z_zooms_the_focused_panel(snap_compare: Callable) -> None:
    assert snap_compare(preset_app("windy-moves"), terminal_size=SIZE,
                        run_before=_before(100, 3, ("tab", "z")))


def test_traces_view(snap_compare: Callable) -> None:
    # SARSA(lambda) mid-episode: the trail of the episode so far, fading as it decays
    assert snap_compare(preset_app("traces"), terminal_size=SIZE,
                        run_before=_before(5, 40, ("v", "v", "v")))


def test_model_view_of_the_planners(snap_compare: Callable) -> None:
    assert snap_compare(preset_app("dyna-maze"), terminal_size=SIZE,
                        run_before=_before(2, 30, ("v", "v", "v")))


def test_model_view_of_prioritized_sweeping(snap_compare: Callable) -> None:
    # the queue's head starred, the last planning updates' states marked, and the
    # inspector: where the real step's pair went, the queue's length and head
    app = make_app("dyna-maze", ("prioritized-sweeping", "dyna-q"), alpha=0.5, gamma=0.95)
    assert snap_compare(app, terminal_size=SIZE, run_before=_before(4, 12, ("v", "v", "v")))


def test_your_own_agent_beside_ours(snap_compare: Callable) -> None:
    # a learner's SARSA with Q-learning's target beside ours: its panel says where the two
    # tables parted, the inspector shows both updates of that transition
    from pathlib import Path

    from tui.lab.config import AgentSpec, ExperimentConfig
    from tui.lab.simulation import Simulation
    from tui.ui.app import TabrlApp

    mine = Path(__file__).resolve().parents[1] / "learners" / "sarsa_with_max.py"
    config = ExperimentConfig(env="cliff", agents=(AgentSpec("file", file=str(mine)),
                                                   AgentSpec("sarsa")), seed=0)
    app = TabrlApp(Simulation(config), paused=True, show_rates=False)
    assert snap_compare(app, terminal_size=SIZE, run_before=_before(3, 5))
