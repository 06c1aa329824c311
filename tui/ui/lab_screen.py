"""The lab screen: the panels, curves and inspector of one experiment.

It owns the simulation (handed over by the App) and the state its widgets draw (its
reactives), composes the widgets and hands each what it draws; the keys' actions
(:mod:`tui.ui.actions`) are run by its parts (:mod:`tui.ui.parts`: the clock and
fast-forward, the curves, the grids, changes to the lab, draw mode, files), each a group
of actions with the state only they use.
"""

from __future__ import annotations

import inspect
import time
from typing import Any

from rich.text import Text
from textual import events, on, work
from textual.app import ComposeResult
from textual.containers import Horizontal, Vertical
from textual.reactive import reactive
from textual.screen import Screen
from textual.widgets import Static

from tui.lab.engine import Engine
from tui.lab.scenario import About
from tui.lab.simulation import Simulation
from tui.ui import actions, fast
from tui.ui import format as fmt
from tui.ui.averaging import Averager
from tui.ui.commands import LabCommands
from tui.ui.downloads import Files
from tui.ui.messages import FastFrame, FastStopped
from tui.ui.parts.base import (
    ANYWHERE_ACTIONS,
    COMPACT_BELOW,
    CURVE_INTERVAL,
    CURVES_MIN,
    CURVES_MIN_SHORT,
    DRAW_ACTIONS,
    MIN_SIZE,
    SMALL,
)
from tui.ui.parts.changes import Changes
from tui.ui.parts.grids import Grids
from tui.ui.parts.painter import Painter
from tui.ui.parts.plots import Plots
from tui.ui.parts.saving import Saving
from tui.ui.parts.timing import Timing
from tui.ui.widgets.curves import LearningCurves
from tui.ui.widgets.footer import LabFooter
from tui.ui.widgets.inspector import Inspector
from tui.ui.widgets.lane_view import VIEW_LABELS, VIEWS, LaneView
from tui.ui.widgets.panel import AgentPanel
from tui.ui.widgets.status import StatusBar


class LabScreen(Screen[None]):
    """Agents learning side by side on one env, step by step under the keyboard."""

    BINDINGS = actions.bindings()
    COMMANDS = {LabCommands}

    running: reactive[bool] = reactive(False)
    fast: reactive[bool] = reactive(False)
    speed: reactive[int] = reactive(20)
    view: reactive[str] = reactive("policy")
    show_optimal: reactive[bool] = reactive(False)
    focused_lane: reactive[int] = reactive(0)
    drawing: reactive[bool] = reactive(False)
    measure: reactive[str] = reactive("return")
    """what the curves show (one of :meth:`measures`)"""
    span: reactive[str] = reactive("all")
    """which episodes the curves show (one of tui.ui.widgets.curves.SPANS)"""
    shared_colors: reactive[bool] = reactive(True, init=False)
    """panels on the same world colour on one scale (k: each its own)"""
    zoomed: reactive[bool] = reactive(False, init=False)
    """the focused panel fills the screen (z)"""
    solo = False
    """a small screen: the focused panel alone above the curves (tab: the next agent)"""
    average: reactive[int] = reactive(0, init=False)
    """how many runs of each agent the curves average beside the live run (0: none)"""

    def __init__(self, simulation: Simulation, *, speed: int = 20, paused: bool = False,
                 show_rates: bool = True, view: str | None = None, lab_name: str = "lab",
                 files: Files | None = None, about: About | None = None) -> None:
        super().__init__()
        self.simulation = simulation
        # the parts, each with its actions (a key runs part('NAME', 'ACTION', ...))
        self.timing, self.plots, self.grids = Timing(self), Plots(self), Grids(self)
        self.changes, self.painter, self.saving = Changes(self), Painter(self), Saving(self)
        self.about = about or About()
        """what the experiment is about (its preset's or scenario's words)"""
        self.engine = Engine()
        """the batch engine's kernels: loaded, or compiled in child processes meanwhile"""
        self.averager = Averager(self, self.plots.curves_changed,
                                 lambda why: self.notify(f"no average: {why}",
                                                         severity="warning"), self.engine)
        """the background average (A) and the claim checked on it"""
        self._initial_average = self.about.average
        self.set_reactive(LabScreen.measure, self.plots.adopt_measure())
        self.files = files or Files()
        """where files go (the app's: served, they are downloads)"""
        self._initial_view = view if view in VIEWS else None
        self.lab_name = lab_name
        """the start of the names files are saved under"""
        self._start_running = not paused
        self._initial_speed = speed
        self.show_rates = show_rates
        self.curves_dirty = True
        self._fast_rate = 0.0
        self.fast_clock = (0.0, 0)
        self._curves_drawn = 0.0
        self._in_frame = False
        self.trainer = fast.Trainer(self)
        """the worker that has the simulation while it trains off the event loop"""
        self._goal_notice = ""

    # -- layout --------------------------------------------------------------------
    def compose(self) -> ComposeResult:
        # the main screen's widgets, kept by reference: queries would search whichever
        # screen is on top (the help screen, say)
        n = len(self.simulation.lanes)
        self._status = StatusBar(id="status")
        self.panels = self.changes.new_panels()
        self.curves = LearningCurves(id="curves")
        self._inspector = Inspector(id="inspector")
        with Vertical(id="main"):
            yield self._status
            with Horizontal(id="panels", classes="many" if n > 2 else "") as box:
                self.panel_box = box
                yield from self.panels
            yield self.curves
            yield self._inspector
        yield Static(f"make the terminal larger: tabrl needs {MIN_SIZE[0]}x{MIN_SIZE[1]}",
                     id="too-small")
        yield LabFooter()

    def on_mount(self) -> None:
        if self._initial_view is not None:
            self.view = self._initial_view
        self.speed = self._initial_speed
        self.timing.restart_ticker()
        self.set_interval(CURVE_INTERVAL, self.timing.curves_tick)
        self.running = self._start_running
        self._check_size()
        self.refresh_all()
        if self._initial_average:
            self.average = self._initial_average

    def on_resize(self, event: events.Resize) -> None:
        self._check_size(event.size.width, event.size.height)

    def _check_size(self, width: int | None = None, height: int | None = None) -> None:
        w, h = (width, height) if width is not None and height is not None else self.size
        self.set_class(w < MIN_SIZE[0] or h < MIN_SIZE[1], "too-small")
        self.fit_panels(h)

    def fit_panels(self, height: int | None = None) -> None:
        """The panels as tall as their grids want (cells up to three lines, one at least:
        Windy's seven rows in a 2 x 2 layout were once cut to four), within what the
        status line, the footer, the inspector and the curves (CURVES_MIN lines) leave.
        Where one line a row does not fit beside them, or the screen is shorter than
        COMPACT_BELOW, the inspector turns compact (two lines, no border) and the curves
        short (CURVES_MIN_SHORT); a grid that still gets fewer lines than rows scrolls
        with its cursor."""
        height = self.size.height if height is None else height
        if not height:
            return
        if self.zoomed:  # (the focused panel, the inspector: nothing else)
            compact = height < COMPACT_BELOW
            self._inspector.set_class(compact, "compact")
            self.panel_box.styles.height = "1fr"
            return
        bands = 2 if len(self.simulation.lanes) > 2 else 1  # panels one above the other

        def most(tight: bool) -> int:  # the lines every panel's whole grid takes
            return bands * max((sum(p.lines_wanted(tight)) for p in self.panels), default=8)

        least = most(False)
        room = height - 2 - 5 - CURVES_MIN
        compact = height < COMPACT_BELOW or least > room
        if compact:
            room = height - 2 - 2 - CURVES_MIN_SHORT
        # where the panels do not fit whole, their captions and statistics go into their
        # frames; where even then they do not, on a small screen, the focused panel alone
        # shows its grid whole (tab moves to the next agent)
        many = len(self.panels) > 1
        small = (self.size.width or SMALL[0]) <= SMALL[0] or height <= SMALL[1]
        tight = many and least > room
        solo = many and small and most(True) > room
        if solo != self.solo:
            self.solo = solo
            self.grids.show_panels()
        hidden = False
        if solo or not many:  # one panel: its grid whole, if it can be
            panel = self.panels[min(self.focused_lane, len(self.panels) - 1)]
            tight = compact and sum(panel.lines_wanted(False)) > room
            if small and tight and sum(panel.lines_wanted(True)) > room:  # the inspector
                hidden, room = True, room + 2  # steps aside (z shows it with the grid)
            bands = 1
        for panel in self.panels:
            panel.tight = tight
        wanted = [panel.lines_wanted(tight) for panel in self.panels]
        self._inspector.display = not hidden
        self._inspector.set_class(compact, "compact")
        self.curves.set_class(compact, "short")
        # a band keeps one row of its grid and the line saying which rows are in view
        per_band = max(room // bands, max((extra + 1 for _, extra in wanted), default=5))
        want = 0
        for rows, extra in wanted:
            fit = max((per_band - extra) // max(rows, 1), 1)
            want = max(want, extra + rows * min(fit, 3))
        self.panel_box.styles.height = bands * min(want, per_band)

    # -- the simulation loop -------------------------------------------------------




    # -- fast-forward: the worker owns the simulation while it runs (tui/ui/fast.py) ----


    @on(FastStopped)
    async def _fast_stopped(self) -> None:
        await self.trainer.handed_back()
        if self.fast and not self.fast_running:
            self.timing.start_fast()
        else:
            self.refresh_all()

    @on(FastFrame)
    def _fast_frame(self, message: FastFrame) -> None:
        try:
            if self.trainer.running:  # the worker is waiting: the simulation is ours
                now = time.perf_counter()
                last_time, last_steps = self.fast_clock
                if last_time:
                    self._fast_rate = (message.steps - last_steps) / max(now - last_time, 1e-9)
                self.fast_clock = (now, message.steps)
                self.curves_dirty = True
                self._in_frame = True
                self.refresh_all(curves=now - self._curves_drawn >= CURVE_INTERVAL)
        finally:
            self._in_frame = False
            message.drawn.set()

    @work(thread=True, exclusive=True, group="warm-up")
    def warm_up(self) -> None:
        """Load the batch engine for fast-forward (the first time ever, it compiles in
        child processes meanwhile: fast-forward runs in Python until it is ready)."""
        from textual.worker import get_current_worker

        worker = get_current_worker()
        self.engine.prepare([lane.agent for lane in self.simulation.lanes],
                            stop=lambda: worker.is_cancelled)
        if self.engine.problem:
            self.log.warning(self.engine.problem)
        if not worker.is_cancelled:
            self.app.call_from_thread(self.refresh_status)

    def on_unmount(self) -> None:
        self.engine.stop()  # (a compile under way ends with the app: it quits at once)

    @property
    def fast_running(self) -> bool:
        """Whether the fast-forward worker has the simulation now."""
        return self.trainer.running


    def redraw_curves(self) -> None:
        self.curves_dirty = False
        self._curves_drawn = time.perf_counter()
        if self.curves.is_mounted:
            self.curves.redraw(self.simulation.lanes, self.measure, self.span,
                                self.averager.results, self.averager.note,
                                self.plots.measure_label(),
                                (self.about.figure_from, self.about.figure_to))

    def watch_running(self) -> None:
        self.timing.sync_timers()

    def watch_fast(self) -> None:
        self.timing.sync_timers()


    def watch_speed(self) -> None:
        self.timing.speed_changed()

    # -- drawing -------------------------------------------------------------------
    @property
    def simulation_free(self) -> bool:
        """Whether the screen may read the simulation now: no fast-forward worker has it, or
        the worker is waiting for the frame being drawn."""
        return not self.fast_running or self._in_frame

    def refresh_all(self, curves: bool = True) -> None:
        if not self._status.is_mounted:  # starting up, or shutting down
            return
        if not self.simulation_free:  # the next frame of the fast-forward draws it
            self.refresh_status()
            return
        if not self.panels_match():
            return  # the panels are being rebuilt: they draw when mounted
        self.grids.share_scales()
        for panel in self.panels:
            panel.set_class(panel.index == self.focused_lane, "focused")
            self.grids.draw_panel(panel)
        self.refresh_status()
        self.refresh_inspector()
        if curves:
            self.redraw_curves()

    def refresh_status(self) -> None:
        if not self._status.is_mounted:
            return
        sim = self.simulation
        title = self.about.title or sim.env_id
        left = f"tabrl · {title} · seed {sim.config.seed} · {VIEW_LABELS[self.view]}"
        if self.simulation_free:  # (during fast-forward: as the last frame found it)
            self._goal_notice = sim.goal_notice()
        if self.drawing:
            from tui.lab.drawing import DRAW_HELP

            left = DRAW_HELP + (f" · ⚠ {self.painter.warning}" if self.painter.warning else "")
        elif sim.env_notice:
            left += f" · {sim.env_notice}"
        if self._goal_notice and not self.drawing:
            left += f" · {self._goal_notice}"
        if self.panels_match() and not self.drawing:
            greedy = self.grid(self.focused_lane).greedy
            if greedy is not None:
                left = f"{greedy.describe()} (g hides) · " + left
        if self.trainer.job is fast.finish_episodes:
            right = "▶ stepping to the episode's end"
        elif self.fast_running and not self.fast:
            right = "■ stopping fast-forward"
        elif self.fast:
            rate = f" · {self._fast_rate:,.0f} steps/s" if self.show_rates else ""
            right = f"▶▶ fast{rate}"
            waiting = self.engine.note()
            if waiting and not self.simulation.compiled():  # (Python meanwhile)
                left = f"fast-forward in Python: {waiting}"
        else:
            state = "▶ running" if self.running else "■ paused"
            right = f"{state} · {self.speed} steps/s"
        self._status.show(left, right)

    def panels_match(self) -> bool:
        """Whether the panels show the simulation's lanes (not while they are rebuilt)."""
        lanes = self.simulation.lanes
        return len(self.panels) == len(lanes) and self.focused_lane < len(lanes) and \
            all(panel.lane is lane for panel, lane in zip(self.panels, lanes, strict=True))

    def refresh_inspector(self) -> None:
        if not self.simulation_free or not self.panels_match():
            return
        sim = self.simulation
        lane = sim.lanes[self.focused_lane]
        grid = self.grid(self.focused_lane)
        inspector = self._inspector
        inspector.border_title = Text(f"inspector · {lane.label}")
        lines = []
        move = fmt.format_move(lane)
        compact = inspector.has_class("compact")
        if lane.failed is not None:  # a learner's own code failed: the lane is stopped
            inspector.show(f"stopped      {lane.failed}\n(the other agents run on; fix the "
                           f"file and start the lab again)")
            return
        if lane.queued is not None and not compact:  # prioritized sweeping: no real update
            lines += fmt.format_queued(lane)
        elif lane.last_update is not None:
            target, change = fmt.format_update(lane.last_update, lane.layout)
            head = f"{lane.label}: " if compact else "last update  "
            if compact:  # (two lines: the update's on one, the cursor's on the other):
                # its target whole first, then the change it made; the agent's name where
                # there is room (the focused panel says whose it is)
                room = inspector.content_size.width or 100
                line = target + ("   " + change if change else "")
                lines.append(head + line if len(head) + len(line) <= room else line)
            else:
                lines.append(head + target + (f"  ({move})" if move else ""))
                if change:
                    lines.append(" " * len(head) + change)
        else:
            lines.append("last update  (none yet: press n to step)")
        if not compact:
            lines += fmt.format_differs(lane)
        count, plans = lane.planned
        if plans and not compact:  # Dyna: the model's replays after the real one
            source = "the queue" if lane.queued is not None else "the model"
            lines.append(f"planning     {count} updates from {source}, the last "
                         f"{len(plans)}: " + fmt.format_planned(plans, lane.layout))
        q_star = sim.optimal_q(lane) if self.show_optimal else None
        state = grid.cursor_state() if grid.show_cursor else lane.position
        if state is not None:
            label = "cursor" if grid.show_cursor else "agent at"
            lines.append(fmt.format_cursor(lane, state, q_star, label))
            policy = fmt.format_policy(lane, state, (inspector.content_size.width or 100))
            if policy:
                lines.append(policy)
        if self.show_optimal:
            error = sim.q_error(lane)
            lines.append("optimal policy: not available for this env" if error is None
                         else f"max |Q − Q*| over updated pairs {error:.2f}")
        inspector.show("\n".join(lines))

    def grid(self, index: int) -> LaneView:
        return self.panels[index].grid

    # -- actions -------------------------------------------------------------------













    # -- the book's figure: R runs of every agent, averaged in the background ----------

    def watch_average(self) -> None:
        self.plots.average_changed()





    def watch_span(self) -> None:
        self.plots.span_changed()

    def watch_measure(self) -> None:
        self.plots.measure_changed()




    def watch_view(self) -> None:
        self.grids.view_changed()


    def watch_show_optimal(self) -> None:
        self.grids.show_optimal_changed()


    def watch_focused_lane(self) -> None:
        self.grids.focused_lane_changed()



    def watch_shared_colors(self) -> None:
        self.grids.shared_colors_changed()


    def watch_zoomed(self) -> None:
        self.grids.zoomed_changed()




    @on(AgentPanel.Resized)
    def _panel_resized(self, event: AgentPanel.Resized) -> None:
        panel = event.control
        if self.simulation_free and isinstance(panel, AgentPanel) and panel in self.panels:
            self.grids.draw_panel(panel)

    @on(LaneView.CellClicked)
    def _clicked(self, event: LaneView.CellClicked) -> None:
        self.focused_lane = event.index
        self.grid(event.index).show_cursor = True
        self.refresh_inspector()




    async def action_part(self, part: str, name: str, args: tuple[Any, ...] = ()) -> None:
        """A key's action, run by the part that owns it (tui.ui.actions: ``part('grids',
        'cursor', (-1, 0))``)."""
        result = getattr(getattr(self, part), name)(*args)
        if inspect.isawaitable(result):
            await result

    def check_action(self, action: str, parameters: tuple[object, ...]) -> bool | None:
        """The lab's keys only while no dialog is over it (the footer under a dialog then
        shows its own keys and q); draw mode's only while drawing."""
        if action == "part" and len(parameters) > 1:  # (a part's action: by its own name)
            action = str(parameters[1])
        if action in ANYWHERE_ACTIONS:
            return True
        if not self.is_active:
            return False
        if action in DRAW_ACTIONS:
            return self.drawing
        return True

    # -- changing the lab --------------------------------------------------------------
















    # -- draw mode ---------------------------------------------------------------------



    def watch_drawing(self) -> None:
        self.painter.drawing_changed()






    # -- files (the app's folder; served, delivered as downloads) ----------------------




