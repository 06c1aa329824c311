"""Draw mode: cells painted under the cursor change every agent's map while they learn."""

from __future__ import annotations

from pathlib import Path

import numpy as np

import agents
from tests.tui.helpers import advance, make_app
from tui.lab import labfile
from tui.ui.widgets.grid import GridView
from tui.ui.widgets.status import StatusBar

SIZE = (120, 40)


def _notes(app) -> list[str]:  # type: ignore[no-untyped-def]
    return list(app.notices)


async def test_d_on_a_built_in_env_says_how_to_make_it_a_map() -> None:
    app = make_app("cliff")
    async with app.run_test(size=SIZE) as pilot:
        await pilot.press("d")
        assert not app.lab.drawing
        assert any("Edit as map" in n for n in _notes(app))


async def _cursor_to(pilot, row: int, col: int) -> None:  # type: ignore[no-untyped-def]
    grid = pilot.app.query_one(f"#grid-{pilot.app.lab.focused_lane}", GridView)
    grid.cursor = (row, col)
    grid.update_frame()
    await pilot.pause()


async def test_a_wall_on_the_greedy_path_changes_the_optimal_path() -> None:
    app = make_app("dyna-maze", gamma=0.95)
    async with app.run_test(size=SIZE) as pilot:
        advance(app, episodes=30)
        await pilot.press("o", "d")
        assert app.lab.drawing and "draw: # wall" in app.query_one(StatusBar).left
        lane = app.simulation.lanes[0]
        before = agents.greedy_path(app.simulation.optimal_q(lane), lane.model())
        q = lane.agent.Q.copy()
        row, col = divmod(before[3], 9)  # a cell on the shortest path
        await _cursor_to(pilot, row, col)
        await pilot.press("number_sign")
        for other in app.simulation.lanes:  # every agent's map has the wall
            assert other.layout.cell_kind(row, col) == "wall"
        after = agents.greedy_path(app.simulation.optimal_q(lane), lane.model())
        assert before[3] not in after and len(after) > len(before)
        np.testing.assert_array_equal(lane.agent.Q, q)  # what they learned is kept
        steps = lane.total_steps
        await pilot.press("n")  # and they go on learning on the new map
        assert lane.total_steps == steps + 1
        await pilot.press("full_stop")  # open again
        assert lane.layout.cell_kind(row, col) == "open"
        await pilot.press("d")
        assert not app.lab.drawing


async def test_refused_and_warned_edits() -> None:
    app = make_app("dyna-maze")
    async with app.run_test(size=SIZE) as pilot:
        await pilot.press("d")
        await _cursor_to(pilot, 2, 0)  # the only start
        await pilot.press("number_sign")
        assert app.simulation.lanes[0].layout.cell_kind(2, 0) == "start"
        assert any("only start" in n for n in _notes(app))
        await _cursor_to(pilot, 1, 8)  # the one way into the goal's corner ((0, 7) is a wall)
        await pilot.press("number_sign")
        assert "no path reaches a goal" in app.query_one(StatusBar).left  # allowed, with a warning
        await pilot.press("full_stop")  # open again
        assert "no path" not in app.query_one(StatusBar).left
        await _cursor_to(pilot, 5, 4)
        await pilot.press("w", "w", "W")
        assert app.simulation.lanes[0].layout.wind == (0, 0, 0, 0, 1, 0, 0, 0, 0)
        assert app.simulation.lanes[1].layout.wind == (0, 0, 0, 0, 1, 0, 0, 0, 0)


async def test_ctrl_s_in_draw_mode_saves_the_map_and_the_lab_refers_to_it(tmp_path: Path) -> None:
    app = make_app("dyna-maze")
    app.folder = tmp_path
    async with app.run_test(size=SIZE) as pilot:
        await pilot.press("d")
        await _cursor_to(pilot, 5, 0)
        await pilot.press("G", "ctrl+s")
        maps = list(tmp_path.glob("dyna-maze-*.toml"))
        assert len(maps) == 1
        assert app.simulation.config.env == f"map:{maps[0]}"
        await pilot.press("d", "ctrl+s")  # out of draw mode: the lab
        lab = next(tmp_path.glob("lab-*.npz"))
    resumed, _ = labfile.load(lab)
    assert resumed.config.env == f"map:{maps[0]}"
    assert resumed.lanes[0].layout.cell_kind(5, 0) == "goal"


async def test_edit_as_map_turns_the_cliff_into_a_map_to_draw_on(tmp_path: Path) -> None:
    app = make_app("cliff")
    app.folder = tmp_path
    async with app.run_test(size=SIZE) as pilot:
        await app.lab.painter.edit_as_map()
        await pilot.pause()
        path = next(tmp_path.glob("cliff-walking-*.toml"))
        assert app.simulation.config.env == f"map:{path}"
        assert app.simulation.lanes[0].layout.cell_kind(3, 5) == "cliff"
        await pilot.press("d")
        assert app.lab.drawing
