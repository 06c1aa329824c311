"""What the lab screen's parts share: the screen's constants, and how a part waits for the
simulation (the fast-forward worker may have it).

The lab screen (:class:`tui.ui.lab_screen.LabScreen`) composes the widgets and keeps the
state they draw (its reactives); each part is a plain object that owns a group of the
screen's actions and what they need: the clock and fast-forward (:mod:`.timing`), the
curves' measure, span and average (:mod:`.plots`), the grid panels' view, zoom, colours and
overlays (:mod:`.grids`), changes to the lab and the dialogs that ask for them
(:mod:`.changes`), draw mode (:mod:`.painter`) and files (:mod:`.saving`). A key's action is
``part('NAME', 'ACTION', ...)`` (tui.ui.actions), run by the part of that name.
"""

from __future__ import annotations

import functools
from collections.abc import Callable
from typing import Any, Protocol

from textual.app import App
from textual.containers import Horizontal
from textual.timer import Timer

from tui.lab.scenario import About
from tui.lab.simulation import Simulation
from tui.ui import actions
from tui.ui.averaging import Averager
from tui.ui.downloads import Files
from tui.ui.fast import Trainer
from tui.ui.widgets.curves import LearningCurves
from tui.ui.widgets.lane_view import LaneView
from tui.ui.widgets.panel import AgentPanel

MIN_SIZE = (80, 24)
#: a screen this size or smaller (in either way) shows the focused panel alone where the
#: panels cannot all show their whole grids (tab moves between them)
SMALL = (100, 30)
#: runs averaged when A turns the average on and the experiment names no number
DEFAULT_AVERAGE = 100
#: the curves' lines at least: a border, the plot's frame, its x ticks and label (at 30
#: lines and more), and 8 rows of plot; on a shorter screen 6 rows and no x label
CURVES_MIN = 2 + 2 + 1 + 1 + 8
CURVES_MIN_SHORT = 2 + 2 + 1 + 6
#: a screen shorter than this has the compact inspector (two lines, no border)
COMPACT_BELOW = 32
SPEED_STEPS = (1, 2, 5, 10, 20, 50, 100, 200, 500, 1000)
MAX_TICK_RATE = 12
"""frames per second at most while running: faster speeds take several steps a frame (a
person reads no more, and each frame costs the terminal a screen update)"""
CURVE_INTERVAL = 0.5
#: the actions of draw mode (only while drawing)
DRAW_ACTIONS = actions.offered(actions.DRAW)
#: the actions offered over a dialog too
ANYWHERE_ACTIONS = actions.offered(actions.ANYWHERE)


class Lab(Protocol):
    """What the parts read and change of the lab screen (tui.ui.lab_screen.LabScreen): the
    state its widgets draw, the widgets, and the other parts. (A protocol, not the class:
    the screen imports its parts, and nothing imports it back.)"""

    simulation: Simulation
    about: About
    files: Files
    lab_name: str
    app: App[Any]
    trainer: Trainer
    averager: Averager
    # the state the widgets draw (the screen's reactives)
    running: bool
    fast: bool
    speed: int
    view: str
    show_optimal: bool
    focused_lane: int
    drawing: bool
    measure: str
    span: str
    shared_colors: bool
    zoomed: bool
    solo: bool
    average: int
    # the widgets, and what the screen does with them
    panels: list[AgentPanel]
    panel_box: Horizontal
    curves: LearningCurves
    curves_dirty: bool
    fast_clock: tuple[float, int]
    is_mounted: bool
    # the other parts (each of its own type: tui.ui.parts.NAME)
    timing: Any
    plots: Any
    grids: Any
    changes: Any
    painter: Any
    saving: Any

    @property
    def fast_running(self) -> bool: ...
    @property
    def simulation_free(self) -> bool: ...
    def notify(self, message: str, *, title: str = "", severity: Any = "information",
               timeout: float | None = None, markup: bool = True) -> None: ...
    def refresh_all(self, curves: bool = True) -> None: ...
    def call_after_refresh(self, callback: Any, *args: Any) -> bool: ...
    def set_timer(self, delay: float, callback: Any = None, *, name: str | None = None,
                  pause: bool = False) -> Any: ...
    def refresh_status(self) -> None: ...
    def refresh_inspector(self) -> None: ...
    def redraw_curves(self) -> None: ...
    def grid(self, index: int) -> LaneView: ...
    def panels_match(self) -> bool: ...
    def fit_panels(self, height: int | None = None) -> None: ...
    def warm_up(self) -> Any: ...
    def set_interval(self, interval: float, callback: Any = None, *, name: str | None = None,
                     repeat: int = 0, pause: bool = False) -> Timer: ...


class Part:
    """One group of the lab screen's actions, and the state only they use."""

    def __init__(self, lab: Any) -> None:
        self.lab: Lab = lab


def needs_simulation(method: Callable[..., Any]) -> Callable[..., Any]:
    """The method's body runs once the simulation is the screen's: at once, or when the
    fast-forward worker hands it back (:meth:`tui.ui.parts.timing.Timing.when_free`)."""

    @functools.wraps(method)
    async def wrapper(self: Part, *args: Any, **kwargs: Any) -> None:
        await self.lab.timing.when_free(lambda: method(self, *args, **kwargs))

    return wrapper
