"""The clock and fast-forward: the ticker that steps every agent at the chosen speed, run and
pause, one step, the episode's end, and the fast-forward worker that has the simulation
while it trains off the event loop (tui/ui/fast.py)."""

from __future__ import annotations

from collections.abc import Callable
from typing import Any

from textual.timer import Timer

from tui.ui import fast
from tui.ui.parts.base import MAX_TICK_RATE, SPEED_STEPS, Part


class Timing(Part):
    """The clock and fast-forward: the ticker that steps every agent at the chosen speed."""

    def __init__(self, lab: Any) -> None:
        super().__init__(lab)
        self.ticker: Timer | None = None
        self.owed = 0.0
        """steps owed to the clock (a speed above the frame rate takes several a frame)"""

    def tick_rate(self) -> float:
        return float(min(self.lab.speed, MAX_TICK_RATE))

    def restart_ticker(self) -> None:
        if self.ticker is not None:
            self.ticker.stop()
        self.ticker = self.lab.set_interval(1.0 / self.tick_rate(), self.tick,
                                         pause=not (self.lab.running and not self.lab.fast))

    def tick(self) -> None:
        self.owed += self.lab.speed / self.tick_rate()
        steps = int(self.owed)
        self.owed -= steps
        if steps:
            self.advance(steps)

    def advance(self, steps: int) -> None:
        """``steps`` steps for every agent, then redraw (not while fast-forward has the
        simulation: the ticker's steps are skipped then)."""
        if self.lab.fast_running:
            return
        before = [lane.episode for lane in self.lab.simulation.lanes]
        self.lab.simulation.step(steps)
        if [lane.episode for lane in self.lab.simulation.lanes] != before:
            self.lab.curves_dirty = True
        self.lab.refresh_all(curves=False)

    def start_fast(self) -> None:
        """Hand the simulation to a new fast-forward worker."""
        self.lab.trainer.start(self.lab.simulation, fast.fast_forward)

    async def when_free(self, change: Callable[[], object]) -> None:
        """Run ``change`` now if no worker has the simulation, else as soon as the worker
        hands it back: the key that asked is answered at once either way. Fast-forward,
        if it is still on then, goes on after the change."""
        if not await self.lab.trainer.when_free(change):
            self.lab.refresh_status()

    def curves_tick(self) -> None:
        if self.lab.curves_dirty and not self.lab.fast_running:
            self.lab.redraw_curves()

    def sync_timers(self) -> None:
        if self.ticker is None:
            return
        if self.lab.running and not self.lab.fast:
            self.ticker.resume()
        else:
            self.ticker.pause()
        if self.lab.fast and not self.lab.fast_running:
            self.lab.fast_clock = (0.0, 0)
            if not self.lab.simulation.compiled():
                self.lab.warm_up()
            self.start_fast()
        elif not self.lab.fast:
            self.lab.trainer.request_stop()
        self.lab.refresh_status()

    def toggle_run(self) -> None:
        if self.lab.fast:
            self.lab.fast = False
            self.lab.running = False
        else:
            self.lab.running = not self.lab.running

    async def step(self) -> None:
        self.lab.fast = False
        self.lab.running = False
        await self.when_free(lambda: self.advance(1))

    async def episode(self) -> None:
        self.lab.fast = False

        def finish() -> None:
            self.lab.curves_dirty = True
            self.lab.trainer.start(self.lab.simulation, fast.finish_episodes)
            self.lab.refresh_status()

        await self.when_free(finish)

    def fast(self) -> None:
        self.lab.fast = not self.lab.fast
        if not self.lab.fast:
            self.lab.refresh_all()

    def set_speed(self, direction: int) -> None:
        steps = SPEED_STEPS
        if direction > 0:
            self.lab.speed = next((s for s in steps if s > self.lab.speed), steps[-1])
        else:
            self.lab.speed = next((s for s in reversed(steps) if s < self.lab.speed), steps[0])

    def faster(self) -> None:
        self.set_speed(+1)

    def slower(self) -> None:
        self.set_speed(-1)

    def speed_changed(self) -> None:
        if self.ticker is not None:
            self.restart_ticker()
        self.lab.refresh_status()
