"""The grid panels: the view (policy, Q per action, visits, traces, model), the optimal
overlay, the greedy check, the focused agent, the colour scale, zoom and the cursor."""

from __future__ import annotations

from typing import Any

import numpy as np

from tui.ui import format as fmt
from tui.ui.parts.base import Part, needs_simulation
from tui.ui.widgets.lane_view import VIEWS, LaneView, model_of, traces_of
from tui.ui.widgets.panel import AgentPanel


class Grids(Part):
    """The grid panels: their view, overlays, focus, colour scale, zoom and cursor."""

    def __init__(self, lab: Any) -> None:
        super().__init__(lab)
        self.greedy_at: dict[int, int] = {}
        """lane index: its step count at its last greedy check"""
        self.greedy_checks = 0

    @needs_simulation
    def greedy(self) -> None:
        """One greedy episode of the focused agent (learning nothing), drawn on its grid;
        pressed again, it is hidden."""
        from tui.lab.greedy import greedy_run

        if not self.lab.panels_match():
            return
        view = self.lab.grid(self.lab.focused_lane)
        lane = self.lab.simulation.lanes[self.lab.focused_lane]
        if view.greedy is not None and self.greedy_at.get(self.lab.focused_lane) == lane.total_steps:
            view.greedy = None  # (pressed again with nothing learnt since: hidden)
        else:
            self.greedy_at[self.lab.focused_lane] = lane.total_steps
            self.greedy_checks += 1
            seed = np.random.SeedSequence([int(self.lab.simulation.config.seed), lane.slot,
                                           self.greedy_checks]).generate_state(1)[0]
            try:
                view.greedy = greedy_run(lane, int(seed))
            except ValueError as exc:
                self.lab.notify(str(exc), severity="warning")
                return
        self.lab.refresh_all(curves=False)

    def next_view(self) -> None:
        views = self.views()
        self.lab.view = views[(views.index(self.lab.view) + 1) % len(views)] if self.lab.view in views \
            else views[0]

    def views(self) -> tuple[str, ...]:
        """What ``v`` cycles through: the traces view where some agent keeps traces, the
        model view where some agent plans."""
        lanes = self.lab.simulation.lanes
        traced = any(traces_of(lane) is not None for lane in lanes)
        planning = any(model_of(lane) is not None for lane in lanes)
        return tuple(v for v in VIEWS if (v != "traces" or traced) and (v != "model" or planning))

    def optimal(self) -> None:
        self.lab.show_optimal = not self.lab.show_optimal
        if self.lab.show_optimal:
            from agents.planning import OPTIMAL_STATES

            big = [lane for lane in self.lab.simulation.lanes
                   if lane.agent.n_states > OPTIMAL_STATES]
            if big:
                self.lab.notify(f"no optimal overlay on {big[0].layout.title}: value iteration "
                            f"over {big[0].agent.n_states:,} states would take minutes (it is "
                            f"left out above {OPTIMAL_STATES:,})", severity="warning")

    def next_agent(self) -> None:
        self.lab.focused_lane = (self.lab.focused_lane + 1) % len(self.lab.simulation.lanes)

    def share_scales(self) -> None:
        """One colour scale for the panels on the same world (the same env and size), so
        that a colour means one value across them: the widest of their own scales."""
        groups: dict[tuple[object, ...], list[LaneView]] = {}
        for panel in self.lab.panels:
            grid = panel.grid
            grid.shared_scale = None
            lane = panel.lane
            key = (lane.spec.env, repr(sorted(lane.spec.env_args.items())),
                   lane.layout.n_states, lane.layout.n_actions)
            groups.setdefault(key, []).append(grid)
        if not self.lab.shared_colors:
            return
        for grids in groups.values():
            if len(grids) < 2:
                continue
            scales = [grid.own_scale() for grid in grids]
            shared = (min(lo for lo, _ in scales), max(hi for _, hi in scales))
            for grid in grids:
                grid.shared_scale = shared

    def colors(self) -> None:
        self.lab.shared_colors = not self.lab.shared_colors
        self.lab.notify("one colour scale for the panels on a world" if self.lab.shared_colors
                    else "each panel its own colour scale")

    def zoom(self) -> None:
        self.lab.zoomed = not self.lab.zoomed

    def show_zoomed(self) -> None:
        """Zoomed: the focused panel alone, as tall as the screen lets it be; else all."""
        self.show_panels()
        self.lab.fit_panels()

    def show_panels(self) -> None:
        """Which panels show: the focused one alone where zoomed (without the curves) or on a
        small screen (solo, above the curves), else all of them."""
        alone = self.lab.zoomed or self.lab.solo
        for panel in self.lab.panels:
            panel.display = not alone or panel.index == self.lab.focused_lane
            panel.solo = len(self.lab.panels) if self.lab.solo and not self.lab.zoomed else 0
        self.lab.curves.display = not self.lab.zoomed
        self.lab.panel_box.set_class(not alone and len(self.lab.simulation.lanes) > 2, "many")

    def cursor(self, d_row: int, d_col: int) -> None:
        if not self.lab.panels_match():
            return
        grid = self.lab.grid(self.lab.focused_lane)
        if grid.show_cursor:
            grid.move_cursor(d_row, d_col)
        else:
            grid.show_cursor = True
        self.lab.refresh_inspector()

    def draw_panel(self, panel: AgentPanel) -> None:
        """One panel from its lane as it is now, with Q* where the overlay is on."""
        sim = self.lab.simulation
        optimal = sim.optimal_q(panel.lane) if self.lab.show_optimal else None
        error = sim.q_error(panel.lane) if self.lab.show_optimal else None
        short = fmt.stats_short([(p.lane, p.stats_width()) for p in self.lab.panels])
        panel.update_frame(optimal, error, short)

    def view_changed(self) -> None:
        for grid in (panel.grid for panel in self.lab.panels):
            grid.view = self.lab.view
        if self.lab.is_mounted:
            self.lab.refresh_all(curves=False)  # (the shared colour scale is the new view's)

    def show_optimal_changed(self) -> None:
        for grid in (panel.grid for panel in self.lab.panels):
            grid.show_optimal = self.lab.show_optimal
        if self.lab.is_mounted:
            self.lab.refresh_all(curves=False)

    def focused_lane_changed(self) -> None:
        if self.lab.zoomed:
            self.show_zoomed()
        elif self.lab.solo:
            self.show_panels()
            self.lab.fit_panels()
        if self.lab.is_mounted:
            self.lab.refresh_all(curves=False)

    def shared_colors_changed(self) -> None:
        self.lab.refresh_all(curves=False)

    def zoomed_changed(self) -> None:
        self.show_zoomed()
        self.lab.refresh_all()
