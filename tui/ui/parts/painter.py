"""Draw mode: painting walls, cliffs, holes, goals and starts on a map while the agents
learn, the wind, saving the map, and opening a built-in world as a map to draw on."""

from __future__ import annotations

from collections.abc import Callable
from typing import Any

from tui.ui.parts.base import Part, needs_simulation


class Painter(Part):
    """Draw mode: painting a map while the agents learn on it."""

    def __init__(self, lab: Any) -> None:
        super().__init__(lab)
        self.warning = ""
        """what the last paint made of the map (no way to the goal ...), in the status line"""

    def draw(self) -> None:
        """Draw on the focused agent's map: paint cells under the cursor while they learn."""
        from tui.lab.drawing import is_map

        if self.lab.drawing:
            self.draw_done()
            return
        if not self.lab.panels_match():
            return
        lane = self.lab.simulation.lanes[self.lab.focused_lane]
        if not is_map(lane):
            self.lab.notify(f"{lane.layout.title} is not a map: ctrl+p, 'Edit as map' makes it one "
                        f"(the agents restart on it)", severity="warning")
            return
        self.lab.drawing = True
        self.lab.grid(self.lab.focused_lane).show_cursor = True
        self.lab.refresh_all(curves=False)

    def draw_done(self) -> None:
        self.lab.drawing = False
        self.warning = ""
        self.lab.refresh_all(curves=False)

    @needs_simulation
    def edit(self, change: Callable[[], str]) -> None:
        """Apply one edit (a function of the simulation that returns a warning) between two
        fast-forward chunks, then redraw."""
        from envs.gridmap import MapError

        try:
            self.warning = change()
        except MapError as exc:
            self.lab.notify(f"not painted: {exc}", severity="warning")
        self.lab.refresh_all(curves=False)

    async def paint(self, cell: str) -> None:
        from tui.lab.drawing import paint_cell

        grid = self.lab.grid(self.lab.focused_lane)
        row, col = grid.cursor
        await self.edit(lambda: paint_cell(self.lab.simulation, self.lab.focused_lane, row, col, cell))

    async def wind(self, delta: int) -> None:
        from tui.lab.drawing import change_wind

        col = self.lab.grid(self.lab.focused_lane).cursor[1]
        await self.edit(lambda: change_wind(self.lab.simulation, self.lab.focused_lane, col, delta))

    def save_map(self) -> None:
        from tui.lab.drawing import save_map

        try:
            path = save_map(self.lab.simulation, self.lab.focused_lane, self.lab.files.folder)
        except OSError as exc:
            self.lab.notify(f"map not saved: {exc}", severity="error")
            return
        self.lab.saving.written(path, f"saved the map to {path}; the lab's scenario refers to it now")
        self.lab.refresh_status()

    @needs_simulation
    async def edit_as_map(self) -> None:
        """The focused agent's env as a map file, and every agent restarted on it."""
        from tui.lab.drawing import edit_as_map

        self.lab.changes.hold()
        try:
            path = edit_as_map(self.lab.simulation, self.lab.focused_lane, self.lab.files.folder)
        except (ValueError, OSError) as exc:
            self.lab.notify(str(exc), severity="warning")
            return
        await self.lab.changes.rebuild_panels()
        self.lab.notify(f"wrote {path}: every agent restarted on it; d draws on it")

    def drawing_changed(self) -> None:
        self.lab.refresh_status()
