"""tabrl-tui: the Textual app. It holds the styles, where files go, and the lab screen;
the screen (:mod:`tui.ui.lab_screen`) holds the experiment and every key."""

from __future__ import annotations

from pathlib import Path
from typing import Any

from textual.app import App

from tui.lab.files import unstamped
from tui.lab.scenario import About
from tui.lab.simulation import Simulation
from tui.ui.downloads import Files
from tui.ui.lab_screen import LabScreen


class TabrlApp(App[None]):
    """Agents learning side by side on one env, step by step under the keyboard."""

    CSS_PATH = Path(__file__).with_name("app.tcss")
    TITLE = "tabrl"

    def __init__(self, simulation: Simulation, *, speed: int = 20, paused: bool = False,
                 show_rates: bool = True, view: str | None = None, lab_path: str | None = None,
                 name: str = "", folder: Path | None = None,
                 about: About | None = None) -> None:
        super().__init__()
        self.files = Files(folder)
        self.lab = LabScreen(
            simulation, speed=speed, paused=paused, show_rates=show_rates, view=view,
            lab_name=name or (unstamped(Path(lab_path).stem) if lab_path else "lab"),
            files=self.files, about=about)
        """the lab screen: the experiment, its keys and its widgets"""
        self.notices: list[str] = []
        """what the app has told the person lately (its last 100 notifications), oldest first"""

    def get_default_screen(self) -> LabScreen:
        return self.lab

    def on_mount(self) -> None:
        if self.is_web:
            self.files.use_downloads()

    @property
    def simulation(self) -> Simulation:
        """The experiment the lab screen shows (for scripts and tests)."""
        return self.lab.simulation

    @property
    def folder(self) -> Path:
        """Where saved labs and exports go."""
        return self.files.folder

    @folder.setter
    def folder(self, value: Path) -> None:
        self.files.folder = value

    @property
    def web(self) -> bool:
        """Served to a browser: files are downloads."""
        return self.files.web

    def use_downloads(self) -> None:
        self.files.use_downloads()

    def notify(self, message: str, **options: Any) -> None:
        """Textual's notification, and the message kept in :attr:`notices`: plain text
        (a label or a path in it is shown as written, never read as markup)."""
        self.notices.append(message)
        del self.notices[:-100]
        options["markup"] = False  # (a widget's notify passes markup=True on)
        super().notify(message, **options)
