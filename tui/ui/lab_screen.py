"""The lab screen: the panels, curves and inspector of one experiment, and every key.

It owns the simulation (handed over by the App), its timers and the fast-forward worker;
it hands each widget what it draws and runs the actions of :mod:`tui.ui.actions`.
"""

from __future__ import annotations

import functools
import time
from collections.abc import Callable
from pathlib import Path
from typing import Any

import numpy as np
from rich.text import Text
from textual import events, on, work
from textual.app import ComposeResult
from textual.containers import Horizontal, Vertical
from textual.reactive import reactive
from textual.screen import Screen
from textual.timer import Timer
from textual.widgets import Static

from tui.lab.checks import Outcome
from tui.lab.engine import Engine
from tui.lab.exports import write_curves
from tui.lab.files import unstamped
from tui.lab.measures import Runs
from tui.lab.scenario import About
from tui.lab.series import app_measures, watched_spec
from tui.lab.simulation import Simulation
from tui.ui import actions, fast
from tui.ui import format as fmt
from tui.ui.averaging import Averager
from tui.ui.commands import LabCommands
from tui.ui.downloads import Files
from tui.ui.messages import FastFrame, FastStopped
from tui.ui.screens.about import AboutScreen
from tui.ui.screens.agent_settings import (
    AgentSettingsScreen,
    ConfirmScreen,
    PromptScreen,
    SettingsResult,
)
from tui.ui.screens.help import HelpScreen
from tui.ui.widgets.curves import SPANS, LearningCurves
from tui.ui.widgets.footer import LabFooter
from tui.ui.widgets.grid import GridView
from tui.ui.widgets.inspector import Inspector
from tui.ui.widgets.lane_view import VIEW_LABELS, VIEWS, LaneView, model_of, traces_of
from tui.ui.widgets.panel import AgentPanel
from tui.ui.widgets.status import StatusBar
from tui.ui.widgets.table import TableView

MIN_SIZE = (80, 24)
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




def needs_simulation(method: Callable[..., Any]) -> Callable[..., Any]:
    """The method's body runs once the simulation is the screen's: at once, or when the
    fast-forward worker hands it back (:meth:`LabScreen._when_free`)."""

    @functools.wraps(method)
    async def wrapper(self: LabScreen, *args: Any, **kwargs: Any) -> None:
        await self._when_free(lambda: method(self, *args, **kwargs))

    return wrapper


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
    average: reactive[int] = reactive(0, init=False)
    """how many runs of each agent the curves average beside the live run (0: none)"""

    def __init__(self, simulation: Simulation, *, speed: int = 20, paused: bool = False,
                 show_rates: bool = True, view: str | None = None, lab_name: str = "lab",
                 files: Files | None = None, about: About | None = None) -> None:
        super().__init__()
        self.simulation = simulation
        self.about = about or About()
        """what the experiment is about (its preset's or scenario's words)"""
        self._greedy_at = {}  # lane index: its step count at its last greedy check
        self.engine = Engine()
        """the batch engine's kernels: loaded, or compiled in child processes meanwhile"""
        self.averager = Averager(self, self._curves_changed,
                                 lambda why: self.notify(f"no average: {why}",
                                                         severity="warning"), self.engine)
        """the background average (A) and the claim checked on it"""
        self._initial_average = self.about.average
        self.set_reactive(LabScreen.measure, self._adopt_measure())
        self.files = files or Files()
        """where files go (the app's: served, they are downloads)"""
        self._initial_view = view if view in VIEWS else None
        self.lab_name = lab_name
        """the start of the names files are saved under"""
        self._start_running = not paused
        self._initial_speed = speed
        self.show_rates = show_rates
        self._ticker: Timer | None = None
        self._owed = 0.0
        self._curves_dirty = True
        self._fast_rate = 0.0
        self._fast_clock = (0.0, 0)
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
        self._panels = self._new_panels()
        self._curves = LearningCurves(id="curves")
        self._inspector = Inspector(id="inspector")
        with Vertical(id="main"):
            yield self._status
            with Horizontal(id="panels", classes="many" if n > 2 else "") as box:
                self._panel_box = box
                yield from self._panels
            yield self._curves
            yield self._inspector
        yield Static(f"make the terminal larger: tabrl needs {MIN_SIZE[0]}x{MIN_SIZE[1]}",
                     id="too-small")
        yield LabFooter()

    def on_mount(self) -> None:
        if self._initial_view is not None:
            self.view = self._initial_view
        self.speed = self._initial_speed
        self._restart_ticker()
        self.set_interval(CURVE_INTERVAL, self._curves_tick)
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
        self._fit_panels(h)

    def _fit_panels(self, height: int | None = None) -> None:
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
            self._panel_box.styles.height = "1fr"
            return
        bands = 2 if len(self.simulation.lanes) > 2 else 1  # panels one above the other
        wanted = [panel.lines_wanted() for panel in self._panels]
        least = bands * max((extra + rows for rows, extra in wanted), default=8)
        room = height - 2 - 5 - CURVES_MIN
        compact = height < COMPACT_BELOW or least > room
        if compact:
            room = height - 2 - 2 - CURVES_MIN_SHORT
        self._inspector.set_class(compact, "compact")
        self._curves.set_class(compact, "short")
        # a band keeps one row of its grid and the line saying which rows are in view
        per_band = max(room // bands, max((extra + 1 for _, extra in wanted), default=5))
        want = 0
        for rows, extra in wanted:
            fit = max((per_band - extra) // max(rows, 1), 1)
            want = max(want, extra + rows * min(fit, 3))
        self._panel_box.styles.height = bands * min(want, per_band)

    # -- the simulation loop -------------------------------------------------------
    def _tick_rate(self) -> float:
        return float(min(self.speed, MAX_TICK_RATE))

    def _restart_ticker(self) -> None:
        if self._ticker is not None:
            self._ticker.stop()
        self._ticker = self.set_interval(1.0 / self._tick_rate(), self._tick,
                                         pause=not (self.running and not self.fast))

    def _tick(self) -> None:
        self._owed += self.speed / self._tick_rate()
        steps = int(self._owed)
        self._owed -= steps
        if steps:
            self.advance(steps)

    def advance(self, steps: int) -> None:
        """``steps`` steps for every agent, then redraw (not while fast-forward has the
        simulation: the ticker's steps are skipped then)."""
        if self.fast_running:
            return
        before = [lane.episode for lane in self.simulation.lanes]
        self.simulation.step(steps)
        if [lane.episode for lane in self.simulation.lanes] != before:
            self._curves_dirty = True
        self.refresh_all(curves=False)

    # -- fast-forward: the worker owns the simulation while it runs (tui/ui/fast.py) ----
    def _start_fast(self) -> None:
        """Hand the simulation to a new fast-forward worker."""
        self.trainer.start(self.simulation, fast.fast_forward)

    async def _when_free(self, change: Callable[[], object]) -> None:
        """Run ``change`` now if no worker has the simulation, else as soon as the worker
        hands it back: the key that asked is answered at once either way. Fast-forward,
        if it is still on then, goes on after the change."""
        if not await self.trainer.when_free(change):
            self.refresh_status()

    @on(FastStopped)
    async def _fast_stopped(self) -> None:
        await self.trainer.handed_back()
        if self.fast and not self.fast_running:
            self._start_fast()
        else:
            self.refresh_all()

    @on(FastFrame)
    def _fast_frame(self, message: FastFrame) -> None:
        try:
            if self.trainer.running:  # the worker is waiting: the simulation is ours
                now = time.perf_counter()
                last_time, last_steps = self._fast_clock
                if last_time:
                    self._fast_rate = (message.steps - last_steps) / max(now - last_time, 1e-9)
                self._fast_clock = (now, message.steps)
                self._curves_dirty = True
                self._in_frame = True
                self.refresh_all(curves=now - self._curves_drawn >= CURVE_INTERVAL)
        finally:
            self._in_frame = False
            message.drawn.set()

    @work(thread=True, exclusive=True, group="warm-up")
    def _warm_up(self) -> None:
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

    def _curves_tick(self) -> None:
        if self._curves_dirty and not self.fast_running:
            self.redraw_curves()

    def redraw_curves(self) -> None:
        self._curves_dirty = False
        self._curves_drawn = time.perf_counter()
        if self._curves.is_mounted:
            self._curves.redraw(self.simulation.lanes, self.measure, self.span,
                                self.averager.results, self.averager.note,
                                self.measure_label())

    def watch_running(self) -> None:
        self._sync_timers()

    def watch_fast(self) -> None:
        self._sync_timers()

    def _sync_timers(self) -> None:
        if self._ticker is None:
            return
        if self.running and not self.fast:
            self._ticker.resume()
        else:
            self._ticker.pause()
        if self.fast and not self.fast_running:
            self._fast_clock = (0.0, 0)
            if not self.simulation.compiled():
                self._warm_up()
            self._start_fast()
        elif not self.fast:
            self.trainer.request_stop()
        self.refresh_status()

    def watch_speed(self) -> None:
        if self._ticker is not None:
            self._restart_ticker()
        self.refresh_status()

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
        if not self._panels_match():
            return  # the panels are being rebuilt: they draw when mounted
        self._share_scales()
        for panel in self._panels:
            panel.set_class(panel.index == self.focused_lane, "focused")
            self._draw_panel(panel)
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

            left = DRAW_HELP + (f" · ⚠ {self._draw_warning}" if self._draw_warning else "")
        elif sim.env_notice:
            left += f" · {sim.env_notice}"
        if self._goal_notice and not self.drawing:
            left += f" · {self._goal_notice}"
        if self._panels_match() and not self.drawing:
            greedy = self._grid(self.focused_lane).greedy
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

    def _panels_match(self) -> bool:
        """Whether the panels show the simulation's lanes (not while they are rebuilt)."""
        lanes = self.simulation.lanes
        return len(self._panels) == len(lanes) and self.focused_lane < len(lanes) and \
            all(panel.lane is lane for panel, lane in zip(self._panels, lanes, strict=True))

    def refresh_inspector(self) -> None:
        if not self.simulation_free or not self._panels_match():
            return
        sim = self.simulation
        lane = sim.lanes[self.focused_lane]
        grid = self._grid(self.focused_lane)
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
            if compact:  # (two lines: the update's on one, the cursor's on the other)
                lines.append(head + change + "   " + target)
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

    def _grid(self, index: int) -> LaneView:
        return self._panels[index].grid

    # -- actions -------------------------------------------------------------------
    def action_toggle_run(self) -> None:
        if self.fast:
            self.fast = False
            self.running = False
        else:
            self.running = not self.running

    async def action_step(self) -> None:
        self.fast = False
        self.running = False
        await self._when_free(lambda: self.advance(1))

    async def action_episode(self) -> None:
        self.fast = False

        def finish() -> None:
            self._curves_dirty = True
            self.trainer.start(self.simulation, fast.finish_episodes)
            self.refresh_status()

        await self._when_free(finish)

    def action_fast(self) -> None:
        self.fast = not self.fast
        if not self.fast:
            self.refresh_all()

    def _set_speed(self, direction: int) -> None:
        steps = SPEED_STEPS
        if direction > 0:
            self.speed = next((s for s in steps if s > self.speed), steps[-1])
        else:
            self.speed = next((s for s in reversed(steps) if s < self.speed), steps[0])

    def action_faster(self) -> None:
        self._set_speed(+1)

    def action_slower(self) -> None:
        self._set_speed(-1)

    @needs_simulation
    def action_greedy(self) -> None:
        """One greedy episode of the focused agent (learning nothing), drawn on its grid;
        pressed again, it is hidden."""
        from tui.lab.greedy import greedy_run

        if not self._panels_match():
            return
        view = self._grid(self.focused_lane)
        lane = self.simulation.lanes[self.focused_lane]
        if view.greedy is not None and self._greedy_at.get(self.focused_lane) == lane.total_steps:
            view.greedy = None  # (pressed again with nothing learnt since: hidden)
        else:
            self._greedy_at[self.focused_lane] = lane.total_steps
            self._greedy_checks += 1
            seed = np.random.SeedSequence([int(self.simulation.config.seed), lane.slot,
                                           self._greedy_checks]).generate_state(1)[0]
            try:
                view.greedy = greedy_run(lane, int(seed))
            except ValueError as exc:
                self.notify(str(exc), severity="warning")
                return
        self.refresh_all(curves=False)

    _greedy_checks = 0
    _greedy_at: dict[int, int]

    def measures(self) -> tuple[str, ...]:
        """What ``m`` cycles through on this experiment's worlds."""
        has_goal = any(lane.watch.goal is not None for lane in self.simulation.lanes)
        return app_measures(self.simulation.watching, has_goal)

    def _adopt_measure(self) -> str:
        """The lanes watch the state the experiment's measure (or its checks) name; the
        measure the curves open with: the experiment's, where the app can draw it here."""
        about = self.about
        self.simulation.watch_measure(
            watched_spec(about.metric, tuple(c.measure for c in about.checks)))
        return about.metric if about.metric in self.measures() else "return"

    def measure_label(self) -> str:
        """The measure as the curves name it on the first lane's world ("% left from A")."""
        from tui.lab.measures import MeasureError

        try:
            return self.simulation.lanes[0].measure(self.measure).label
        except (MeasureError, IndexError):
            return ""

    def action_next_measure(self) -> None:
        measures = self.measures()
        at = measures.index(self.measure) if self.measure in measures else -1
        self.measure = measures[(at + 1) % len(measures)]

    # -- the book's figure: R runs of every agent, averaged in the background ----------
    def action_average(self) -> None:
        """The averaged curves on (R runs of each agent's settings) or off."""
        self.average = 0 if self.average else (self.about.average or DEFAULT_AVERAGE)

    def watch_average(self) -> None:
        self._average_stale()

    def _average_stale(self) -> None:
        """The settings changed: what was averaged no longer holds; average again."""
        self.averager.restart(self.average, self.simulation, self.about)

    @property
    def averages(self) -> dict[int, Runs]:
        """Each lane's averaged runs, by lane index, as far as they are done."""
        return self.averager.results

    @property
    def claims(self) -> list[Outcome]:
        """The experiment's checks on the average, once every agent's is done."""
        return self.averager.claims

    def action_next_span(self) -> None:
        self.span = SPANS[(SPANS.index(self.span) + 1) % len(SPANS)]

    def watch_span(self) -> None:
        self._curves_changed()

    def watch_measure(self) -> None:
        self._curves_changed()

    def _curves_changed(self) -> None:
        """What the curves show changed (measure, span, average): redraw them now, or at
        the fast-forward's next frame."""
        if self.simulation_free:
            self.redraw_curves()
        else:
            self._curves_dirty = True

    def action_next_view(self) -> None:
        views = self.views()
        self.view = views[(views.index(self.view) + 1) % len(views)] if self.view in views \
            else views[0]

    def views(self) -> tuple[str, ...]:
        """What ``v`` cycles through: the traces view where some agent keeps traces, the
        model view where some agent plans."""
        lanes = self.simulation.lanes
        traced = any(traces_of(lane) is not None for lane in lanes)
        planning = any(model_of(lane) is not None for lane in lanes)
        return tuple(v for v in VIEWS if (v != "traces" or traced) and (v != "model" or planning))

    def watch_view(self) -> None:
        for grid in (panel.grid for panel in self._panels):
            grid.view = self.view
        if self.is_mounted:
            self.refresh_all(curves=False)  # (the shared colour scale is the new view's)

    def action_optimal(self) -> None:
        self.show_optimal = not self.show_optimal
        if self.show_optimal:
            from agents.planning import OPTIMAL_STATES

            big = [lane for lane in self.simulation.lanes
                   if lane.agent.n_states > OPTIMAL_STATES]
            if big:
                self.notify(f"no optimal overlay on {big[0].layout.title}: value iteration "
                            f"over {big[0].agent.n_states:,} states would take minutes (it is "
                            f"left out above {OPTIMAL_STATES:,})", severity="warning")

    def watch_show_optimal(self) -> None:
        for grid in (panel.grid for panel in self._panels):
            grid.show_optimal = self.show_optimal
        if self.is_mounted:
            self.refresh_all(curves=False)

    def action_next_agent(self) -> None:
        self.focused_lane = (self.focused_lane + 1) % len(self.simulation.lanes)

    def watch_focused_lane(self) -> None:
        if self.zoomed:
            self._show_zoomed()
        if self.is_mounted:
            self.refresh_all(curves=False)

    def _share_scales(self) -> None:
        """One colour scale for the panels on the same world (the same env and size), so
        that a colour means one value across them: the widest of their own scales."""
        groups: dict[tuple[object, ...], list[LaneView]] = {}
        for panel in self._panels:
            grid = panel.grid
            grid.shared_scale = None
            lane = panel.lane
            key = (lane.spec.env, repr(sorted(lane.spec.env_args.items())),
                   lane.layout.n_states, lane.layout.n_actions)
            groups.setdefault(key, []).append(grid)
        if not self.shared_colors:
            return
        for grids in groups.values():
            if len(grids) < 2:
                continue
            scales = [grid.own_scale() for grid in grids]
            shared = (min(lo for lo, _ in scales), max(hi for _, hi in scales))
            for grid in grids:
                grid.shared_scale = shared

    def action_colors(self) -> None:
        self.shared_colors = not self.shared_colors
        self.notify("one colour scale for the panels on a world" if self.shared_colors
                    else "each panel its own colour scale")

    def watch_shared_colors(self) -> None:
        self.refresh_all(curves=False)

    def action_zoom(self) -> None:
        self.zoomed = not self.zoomed

    def watch_zoomed(self) -> None:
        self._show_zoomed()
        self.refresh_all()

    def _show_zoomed(self) -> None:
        """Zoomed: the focused panel alone, as tall as the screen lets it be; else all."""
        zoomed = self.zoomed
        for panel in self._panels:
            panel.display = not zoomed or panel.index == self.focused_lane
        self._curves.display = not zoomed
        self._panel_box.set_class(not zoomed and len(self.simulation.lanes) > 2, "many")
        self._fit_panels()

    def action_cursor(self, d_row: int, d_col: int) -> None:
        if not self._panels_match():
            return
        grid = self._grid(self.focused_lane)
        if grid.show_cursor:
            grid.move_cursor(d_row, d_col)
        else:
            grid.show_cursor = True
        self.refresh_inspector()

    def _draw_panel(self, panel: AgentPanel) -> None:
        """One panel from its lane as it is now, with Q* where the overlay is on."""
        sim = self.simulation
        optimal = sim.optimal_q(panel.lane) if self.show_optimal else None
        error = sim.q_error(panel.lane) if self.show_optimal else None
        short = fmt.stats_short([(p.lane, p.stats_width()) for p in self._panels])
        panel.update_frame(optimal, error, short)

    @on(AgentPanel.Resized)
    def _panel_resized(self, event: AgentPanel.Resized) -> None:
        panel = event.control
        if self.simulation_free and isinstance(panel, AgentPanel) and panel in self._panels:
            self._draw_panel(panel)

    @on(LaneView.CellClicked)
    def _clicked(self, event: LaneView.CellClicked) -> None:
        self.focused_lane = event.index
        self._grid(event.index).show_cursor = True
        self.refresh_inspector()

    async def action_reset(self) -> None:
        """Fresh tables, the same seed: new lanes, so new panels to draw them."""
        self.fast = False

        async def reset() -> None:
            self.simulation.reset()
            await self._rebuild_panels()

        await self._when_free(reset)

    def action_help(self) -> None:
        self.app.push_screen(HelpScreen())

    def action_about(self) -> None:
        sim = self.simulation
        self.app.push_screen(AboutScreen(self.about, sim.env_id, [lane.label for lane in sim.lanes],
                                         self.claims, self.average))

    def check_action(self, action: str, parameters: tuple[object, ...]) -> bool | None:
        """The lab's keys only while no dialog is over it (the footer under a dialog then
        shows its own keys and q); draw mode's only while drawing."""
        if action in ANYWHERE_ACTIONS:
            return True
        if not self.is_active:
            return False
        if action in DRAW_ACTIONS:
            return self.drawing
        return True

    # -- changing the lab --------------------------------------------------------------
    def _hold(self) -> None:
        """Stop running and ask for the simulation back (before changing it: the change
        itself goes through :meth:`_when_free`); a dialog that closes calls
        :meth:`_resume` to run on if it was running (fast-forward stays off)."""
        self._was_running = self.running and not self.fast
        self.fast = False
        self.running = False

    def _resume(self) -> None:
        if getattr(self, "_was_running", False):
            self._was_running = False
            self.running = True

    def _new_panels(self) -> list[AgentPanel]:
        """A panel for each lane as it is now: a grid, or a table for a world without one."""
        return [AgentPanel(i, GridView if lane.layout.is_grid else TableView, lane)
                for i, lane in enumerate(self.simulation.lanes)]

    async def _rebuild_panels(self, focus: int | None = None) -> None:
        """New panels for the lanes as they are now (an agent added, removed, restarted,
        another env); ``focus``: the lane to focus then."""
        box = self._panel_box
        await box.remove_children()
        lanes = self.simulation.lanes
        self._panels = self._new_panels()
        box.set_class(len(lanes) > 2, "many")
        await box.mount_all(self._panels)
        if self.zoomed:
            self._show_zoomed()
        self._fit_panels()
        self.focused_lane = min(self.focused_lane if focus is None else focus, len(lanes) - 1)
        for grid in (panel.grid for panel in self._panels):
            grid.view = self.view
            grid.show_optimal = self.show_optimal
        self._curves_dirty = True
        self._average_stale()
        self.refresh_all()

    def action_settings(self) -> None:
        """The focused agent's settings: apply from its next step, or restart it."""
        self._hold()
        index = self.focused_lane
        lane = self.simulation.lanes[index]
        self.app.push_screen(AgentSettingsScreen(lane.spec, episode=lane.episode),
                         lambda result: self._settings_done(index, result))

    @needs_simulation
    async def _settings_done(self, index: int, result: SettingsResult | None) -> None:
        try:
            await self._apply_settings(index, result)
        finally:
            self._resume()

    async def _apply_settings(self, index: int, result: SettingsResult | None) -> None:
        if result is None:
            return
        if result.action == "add":
            self.simulation.add_agent(result.agent)
            await self._rebuild_panels(focus=len(self.simulation.lanes) - 1)
            self.notify(f"added {self.simulation.lanes[-1].label}")
            return
        restart = result.action == "restart"
        self.simulation.change_agent(index, result.agent, restart=restart)
        lane = self.simulation.lanes[index]
        if restart:
            await self._rebuild_panels()
            self.notify(f"{lane.label} restarted: fresh tables, the same seed")
        else:
            self._curves_dirty = True
            self._average_stale()
            self.refresh_all()
            marker = lane.markers[-1][1] if lane.markers else "no change"
            self.notify(f"{lane.label}: {marker}, from its next step (episode {lane.episode})")

    def action_add_agent(self) -> None:
        """A new agent, on the focused one's settings to start from."""
        from tui.lab.config import APP_MAX_AGENTS

        if len(self.simulation.lanes) >= APP_MAX_AGENTS:
            self.notify(f"the app shows {APP_MAX_AGENTS} agents at most: remove one first (x)",
                        severity="warning")
            return
        self._hold()
        spec = self.simulation.lanes[self.focused_lane].spec
        self.app.push_screen(AgentSettingsScreen(spec, adding=True),
                         lambda result: self._settings_done(-1, result))

    def action_remove_agent(self) -> None:
        if len(self.simulation.lanes) == 1:
            self.notify("the last agent cannot be removed", severity="warning")
            return
        self._hold()
        index = self.focused_lane
        label = self.simulation.lanes[index].label
        self.app.push_screen(ConfirmScreen(f"Remove {label}? What it learned is gone "
                                       f"(ctrl+s saves the lab first)."),
                         lambda yes: self._remove_done(index, bool(yes)))

    @needs_simulation
    async def _remove_done(self, index: int, yes: bool) -> None:
        if not yes:
            self._resume()
            return
        label = self.simulation.lanes[index].label
        self.simulation.remove_agent(index)
        await self._rebuild_panels()
        self.notify(f"removed {label}")
        self._resume()

    @needs_simulation
    async def switch_env(self, name: str) -> None:
        """Every agent on env ``name`` (they restart there)."""
        self._hold()
        try:
            self.simulation.switch(env=name)
        except ValueError as exc:
            self.notify(f"env {name}: {exc}", severity="error")
            return
        # files saved from now on hold another world: named after it, and the preset's
        # words no longer describe the lab
        self.lab_name = name.replace(":", "-").replace("/", "-")
        self.about = About()
        await self._rebuild_panels()
        self.notify(f"every agent restarted on {self.simulation.env_id}")

    def change_seed(self) -> None:
        from tui.lab.settings import RUN_BY_KEY

        self._hold()
        self.app.push_screen(PromptScreen("the seed (every agent restarts from it)",
                                      str(self.simulation.config.seed), RUN_BY_KEY["seed"]),
                         self._seed_done)

    @needs_simulation
    async def _seed_done(self, text: str | None) -> None:
        if text is None:
            return
        self.simulation.switch(seed=int(text))
        await self._rebuild_panels()
        self.notify(f"every agent restarted from seed {self.simulation.config.seed}")

    def open_lab_file(self) -> None:
        self._hold()
        self.app.push_screen(PromptScreen("a lab file to open (saved with ctrl+s), or a Q-table "
                                      "file of tabrl-tui train --save-q", ""), self._open_done)

    @needs_simulation
    async def _open_done(self, text: str | None) -> None:
        """The lab in the file in place of this one; a file that cannot be used leaves this
        lab as it is and says why."""
        from tui.lab.labfile import LabFileError, load

        if not text or not text.strip():
            return
        path = Path(text.strip()).expanduser()
        if not path.is_absolute():
            path = self.files.folder / path
        try:
            simulation, state = load(path)
        except LabFileError as exc:
            self.notify(str(exc).removeprefix("--load: "), severity="error", timeout=10)
            return
        self.simulation = simulation
        self.about = About()
        self.lab_name = unstamped(path.stem)
        if state.get("view") in VIEWS:
            self.view = state["view"]
        await self._rebuild_panels(focus=int(state.get("focused", 0)))
        self.notify(f"opened {path}")

    @needs_simulation
    async def open_preset(self, name: str) -> None:
        """The preset's experiment in place of this one (as --preset NAME opens it)."""
        from tui.lab.labfile import LabFileError, config_from_scenario
        from tui.lab.scenario import about, preset_path

        self._hold()
        try:
            config = config_from_scenario(preset_path(name).read_text(encoding="utf-8"), f"preset {name}")
            simulation = Simulation(config)
        except (LabFileError, ValueError) as exc:
            self.notify(str(exc), severity="error")
            return
        self.simulation = simulation
        self.about = about(preset_path(name), name)
        self.measure = self._adopt_measure()
        self.lab_name = name
        await self._rebuild_panels()
        self.notify(f"preset {name}: {simulation.env_id}, {len(simulation.lanes)} agents")

    # -- draw mode ---------------------------------------------------------------------
    _draw_warning = ""

    def action_draw(self) -> None:
        """Draw on the focused agent's map: paint cells under the cursor while they learn."""
        from tui.lab.drawing import is_map

        if self.drawing:
            self.action_draw_done()
            return
        if not self._panels_match():
            return
        lane = self.simulation.lanes[self.focused_lane]
        if not is_map(lane):
            self.notify(f"{lane.layout.title} is not a map: ctrl+p, 'Edit as map' makes it one "
                        f"(the agents restart on it)", severity="warning")
            return
        self.drawing = True
        self._grid(self.focused_lane).show_cursor = True
        self.refresh_all(curves=False)

    def action_draw_done(self) -> None:
        self.drawing = False
        self._draw_warning = ""
        self.refresh_all(curves=False)

    def watch_drawing(self) -> None:
        self.refresh_status()

    @needs_simulation
    def _edit(self, change: Callable[[], str]) -> None:
        """Apply one edit (a function of the simulation that returns a warning) between two
        fast-forward chunks, then redraw."""
        from envs.gridmap import MapError

        try:
            self._draw_warning = change()
        except MapError as exc:
            self.notify(f"not painted: {exc}", severity="warning")
        self.refresh_all(curves=False)

    async def action_paint(self, cell: str) -> None:
        from tui.lab.drawing import paint_cell

        grid = self._grid(self.focused_lane)
        row, col = grid.cursor
        await self._edit(lambda: paint_cell(self.simulation, self.focused_lane, row, col, cell))

    async def action_wind(self, delta: int) -> None:
        from tui.lab.drawing import change_wind

        col = self._grid(self.focused_lane).cursor[1]
        await self._edit(lambda: change_wind(self.simulation, self.focused_lane, col, delta))

    def _save_map(self) -> None:
        from tui.lab.drawing import save_map

        try:
            path = save_map(self.simulation, self.focused_lane, self.files.folder)
        except OSError as exc:
            self.notify(f"map not saved: {exc}", severity="error")
            return
        self._written(path, f"saved the map to {path}; the lab's scenario refers to it now")
        self.refresh_status()

    @needs_simulation
    async def edit_as_map(self) -> None:
        """The focused agent's env as a map file, and every agent restarted on it."""
        from tui.lab.drawing import edit_as_map

        self._hold()
        try:
            path = edit_as_map(self.simulation, self.focused_lane, self.files.folder)
        except (ValueError, OSError) as exc:
            self.notify(str(exc), severity="warning")
            return
        await self._rebuild_panels()
        self.notify(f"wrote {path}: every agent restarted on it; d draws on it")

    # -- files (the app's folder; served, delivered as downloads) ----------------------
    def _file(self, suffix: str) -> Path:
        """A new file's name in the lab's folder (never one that exists)."""
        return self.files.new_file(self.lab_name, suffix)

    def _written(self, path: Path, said: str = "") -> None:
        self.files.deliver(self.app, path, said)

    @needs_simulation
    def action_save_lab(self) -> None:
        """The whole lab to NAME-TIMESTAMP.npz (tabrl-tui --load FILE resumes it); in draw
        mode, the map as drawn to a map file."""
        from tui.lab.labfile import save

        if self.drawing:
            self._save_map()
            return
        app = {"speed": self.speed, "view": self.view, "focused": self.focused_lane}
        try:  # (between fast-forward chunks: the file holds whole episodes)
            path = save(self.simulation, self._file(".npz"), app)
        except (OSError, ValueError) as exc:
            self.notify(f"not saved: {exc}", severity="error")
            return
        self._written(path, f"saved {path} (tabrl-tui --load {path.name})")

    @needs_simulation
    def action_export_curves(self) -> None:
        """Every agent's episode returns and lengths as CSV."""
        path = self._file("-curves.csv")
        try:
            write_curves(path, self.simulation)
        except OSError as exc:
            self.notify(f"not written: {exc}", severity="error")
            return
        self._written(path)

    def action_export_screen(self) -> None:
        """The screen as SVG (Textual's screenshot)."""
        path = self._file(".svg")
        try:
            self.app.save_screenshot(path.name, str(path.parent))
        except OSError as exc:
            self.notify(f"not written: {exc}", severity="error")
        else:
            self._written(path)
