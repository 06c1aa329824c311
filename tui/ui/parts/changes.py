"""Changing the lab: the focused agent's settings, adding and removing agents, another env,
seed, preset or lab file, reset; the dialogs that ask, and their answers, handled here."""

from __future__ import annotations

from pathlib import Path
from typing import Any

from tui.lab.config import ResolvedAgent
from tui.lab.files import unstamped
from tui.lab.scenario import About
from tui.lab.simulation import Simulation
from tui.ui.parts.base import Part, needs_simulation
from tui.ui.screens.about import AboutScreen
from tui.ui.screens.agent_settings import (
    AgentSettingsScreen,
    ConfirmScreen,
    PromptScreen,
    SettingsResult,
)
from tui.ui.screens.help import HelpScreen
from tui.ui.widgets.grid import GridView
from tui.ui.widgets.lane_view import VIEWS
from tui.ui.widgets.panel import AgentPanel
from tui.ui.widgets.table import TableView


class Changes(Part):
    """Changing the lab, and the dialogs that ask for the changes."""

    def __init__(self, lab: Any) -> None:
        super().__init__(lab)
        self.was_running = False
        """whether the lab ran when a dialog paused it (it runs on when the dialog closes)"""
        self._about_said: tuple[Any, ...] | None = None
        """what the kept about screen says (i shows it again while that holds)"""

    async def reset(self) -> None:
        """Fresh tables, the same seed: new lanes, so new panels to draw them."""
        self.lab.fast = False

        async def reset() -> None:
            self.lab.simulation.reset()
            await self.rebuild_panels()

        await self.lab.timing.when_free(reset)

    def help(self) -> None:
        app = self.lab.app  # (one help screen, kept: laying its tables out again took 0.2 s)
        if not app.is_screen_installed("help"):
            app.install_screen(HelpScreen(), "help")
        app.push_screen("help")

    def about(self) -> None:
        """The experiment's own words and its claim's verdicts: the screen of the last
        time shown again while what it says is the same (composing it took 0.1-0.2 s)."""
        sim = self.lab.simulation
        said = (self.lab.about, sim.env_id, tuple(lane.label for lane in sim.lanes),
                tuple(self.lab.plots.claims), self.lab.average)
        app = self.lab.app
        if self._about_said != said or not app.is_screen_installed("about"):
            if app.is_screen_installed("about"):
                app.uninstall_screen("about")
            app.install_screen(AboutScreen(said[0], said[1], list(said[2]), list(said[3]),
                                           said[4]), "about")
            self._about_said = said
        app.push_screen("about")

    def hold(self) -> None:
        """Stop running and ask for the simulation back (before changing it: the change
        itself goes through :meth:`_when_free`); a dialog that closes calls
        :meth:`_resume` to run on if it was running (fast-forward stays off)."""
        self.was_running = self.lab.running and not self.lab.fast
        self.lab.fast = False
        self.lab.running = False

    def resume(self) -> None:
        if self.was_running:
            self.was_running = False
            self.lab.running = True

    def new_panels(self) -> list[AgentPanel]:
        """A panel for each lane as it is now: a grid, or a table for a world without one."""
        return [AgentPanel(i, GridView if lane.layout.is_grid else TableView, lane)
                for i, lane in enumerate(self.lab.simulation.lanes)]

    async def rebuild_panels(self, focus: int | None = None) -> None:
        """New panels for the lanes as they are now (an agent added, removed, restarted,
        another env); ``focus``: the lane to focus then."""
        box = self.lab.panel_box
        await box.remove_children()
        lanes = self.lab.simulation.lanes
        self.lab.panels = self.new_panels()
        box.set_class(len(lanes) > 2, "many")
        await box.mount_all(self.lab.panels)
        if self.lab.zoomed:
            self.lab.grids.show_zoomed()
        elif self.lab.solo:
            self.lab.solo = False  # (fit_panels decides again for the new panels)
            self.lab.fit_panels()
        self.lab.fit_panels()
        self.lab.focused_lane = min(self.lab.focused_lane if focus is None else focus, len(lanes) - 1)
        for grid in (panel.grid for panel in self.lab.panels):
            grid.view = self.lab.view
            grid.show_optimal = self.lab.show_optimal
        self.lab.curves_dirty = True
        self.lab.plots.average_stale()
        self.lab.refresh_all()

    def form(self, agent: ResolvedAgent, adding: bool, episode: int = 0) -> str:
        """The settings form for ``agent``, by its installed name: one screen kept for each
        use (s, a), filled again each time it opens."""
        name = f"settings-{'add' if adding else 'edit'}-{agent.file is not None}"
        app = self.lab.app
        if app.is_screen_installed(name):
            screen = app.get_screen(name)
            assert isinstance(screen, AgentSettingsScreen)
            screen.load(agent, episode)
        else:
            app.install_screen(AgentSettingsScreen(agent, adding=adding, episode=episode), name)
        return name

    def settings(self) -> None:
        """The focused agent's settings: apply from its next step, or restart it."""
        self.hold()
        index = self.lab.focused_lane
        lane = self.lab.simulation.lanes[index]
        self.lab.app.push_screen(self.form(lane.spec, False, lane.episode),
                                 lambda result: self.settings_done(index, result))

    @needs_simulation
    async def settings_done(self, index: int, result: SettingsResult | None) -> None:
        try:
            await self.apply_settings(index, result)
        finally:
            self.resume()

    async def apply_settings(self, index: int, result: SettingsResult | None) -> None:
        if result is None:
            return
        if result.action == "add":
            self.lab.simulation.add_agent(result.agent)
            await self.rebuild_panels(focus=len(self.lab.simulation.lanes) - 1)
            self.lab.notify(f"added {self.lab.simulation.lanes[-1].label}")
            return
        restart = result.action == "restart"
        self.lab.simulation.change_agent(index, result.agent, restart=restart)
        lane = self.lab.simulation.lanes[index]
        if restart:
            await self.rebuild_panels()
            self.lab.notify(f"{lane.label} restarted: fresh tables, the same seed")
        else:
            self.lab.curves_dirty = True
            self.lab.plots.average_stale()
            self.lab.refresh_all()
            marker = lane.markers[-1][1] if lane.markers else "no change"
            self.lab.notify(f"{lane.label}: {marker}, from its next step (episode {lane.episode})")

    def add_agent(self) -> None:
        """A new agent, on the focused one's settings to start from."""
        from tui.lab.config import APP_MAX_AGENTS

        if len(self.lab.simulation.lanes) >= APP_MAX_AGENTS:
            self.lab.notify(f"the app shows {APP_MAX_AGENTS} agents at most: remove one first (x)",
                        severity="warning")
            return
        self.hold()
        spec = self.lab.simulation.lanes[self.lab.focused_lane].spec
        self.lab.app.push_screen(self.form(spec, True),
                                 lambda result: self.settings_done(-1, result))

    def remove_agent(self) -> None:
        if len(self.lab.simulation.lanes) == 1:
            self.lab.notify("the last agent cannot be removed", severity="warning")
            return
        self.hold()
        index = self.lab.focused_lane
        label = self.lab.simulation.lanes[index].label
        self.lab.app.push_screen(ConfirmScreen(f"Remove {label}? What it learned is gone "
                                       f"(ctrl+s saves the lab first)."),
                         lambda yes: self.remove_done(index, bool(yes)))

    @needs_simulation
    async def remove_done(self, index: int, yes: bool) -> None:
        if not yes:
            self.resume()
            return
        label = self.lab.simulation.lanes[index].label
        self.lab.simulation.remove_agent(index)
        await self.rebuild_panels()
        self.lab.notify(f"removed {label}")
        self.resume()

    @needs_simulation
    async def switch_env(self, name: str) -> None:
        """Every agent on env ``name`` (they restart there)."""
        self.hold()
        try:
            self.lab.simulation.switch(env=name)
        except ValueError as exc:
            self.lab.notify(f"env {name}: {exc}", severity="error")
            return
        # files saved from now on hold another world: named after it, and the preset's
        # words no longer describe the lab
        self.lab.lab_name = name.replace(":", "-").replace("/", "-")
        self.lab.about = About()
        await self.rebuild_panels()
        self.lab.notify(f"every agent restarted on {self.lab.simulation.env_id}")

    def change_seed(self) -> None:
        from tui.lab.settings import RUN_BY_KEY

        self.hold()
        self.lab.app.push_screen(PromptScreen("the seed (every agent restarts from it)",
                                      str(self.lab.simulation.config.seed), RUN_BY_KEY["seed"]),
                         self.seed_done)

    @needs_simulation
    async def seed_done(self, text: str | None) -> None:
        if text is None:
            return
        self.lab.simulation.switch(seed=int(text))
        await self.rebuild_panels()
        self.lab.notify(f"every agent restarted from seed {self.lab.simulation.config.seed}")

    def open_lab_file(self) -> None:
        self.hold()
        self.lab.app.push_screen(PromptScreen("a lab file to open (saved with ctrl+s), or a Q-table "
                                      "file of tabrl-tui train --save-q", ""), self.open_done)

    @needs_simulation
    async def open_done(self, text: str | None) -> None:
        """The lab in the file in place of this one; a file that cannot be used leaves this
        lab as it is and says why."""
        from tui.lab.labfile import LabFileError, load

        if not text or not text.strip():
            return
        path = Path(text.strip()).expanduser()
        if not path.is_absolute():
            path = self.lab.files.folder / path
        try:
            simulation, state = load(path)
        except LabFileError as exc:
            self.lab.notify(str(exc).removeprefix("--load: "), severity="error", timeout=10)
            return
        self.lab.simulation = simulation
        self.lab.about = About()
        self.lab.lab_name = unstamped(path.stem)
        if state.get("view") in VIEWS:
            self.lab.view = state["view"]
        await self.rebuild_panels(focus=int(state.get("focused", 0)))
        self.lab.notify(f"opened {path}")

    @needs_simulation
    async def open_preset(self, name: str) -> None:
        """The preset's experiment in place of this one (as --preset NAME opens it)."""
        from tui.lab.labfile import LabFileError, config_from_scenario
        from tui.lab.scenario import about, preset_path

        self.hold()
        try:
            config = config_from_scenario(preset_path(name).read_text(encoding="utf-8"), f"preset {name}")
            simulation = Simulation(config)
        except (LabFileError, ValueError) as exc:
            self.lab.notify(str(exc), severity="error")
            return
        self.lab.simulation = simulation
        self.lab.about = about(preset_path(name), name)
        self.lab.measure = self.lab.plots.adopt_measure()
        self.lab.lab_name = name
        await self.rebuild_panels()
        self.lab.notify(f"preset {name}: {simulation.env_id}, {len(simulation.lanes)} agents")
