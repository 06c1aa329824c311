"""Training off the event loop: the worker that owns the simulation while it runs.

A job (fast-forward, or stepping each episode to its end) runs in a thread worker and owns
the simulation until it ends. It hands the simulation to the screen for a frame now and
then (a message, and a wait until it is drawn). A request to stop is seen between chunks
and, in Python, every 1,024 steps of a long episode; the event loop never waits for it:
what needs the simulation meanwhile waits in :attr:`Trainer.pending` and runs when the
worker has handed the simulation back.
"""

from __future__ import annotations

import inspect
import threading
import time
from collections.abc import Callable
from typing import Any

from textual.screen import Screen
from textual.worker import get_current_worker

from tui.lab.simulation import FINISH_STEPS, Simulation, Stop
from tui.ui.messages import FastFrame, FastStopped

FAST_TICK = 0.1
"""seconds between two frames of a job"""
FAST_CHUNK = 10
"""episodes per chunk in Python (agents.train; it is asked to stop every 1,024 steps)"""
COMPILED_CHUNK = 100
"""episodes per chunk once the batch engine is ready, at most"""
PYTHON_STEPS = 20_000
"""steps per lane a Python chunk aims at (~0.1 s): a stop is seen within an episode, but a
lane's chunk left undone leaves it behind the others by that chunk"""
COMPILED_STEPS = 200_000
"""steps per lane a compiled chunk aims at (~20-40 ms here): the engine is not asked to
stop mid-chunk, so chunks of long episodes get fewer of them"""

Frame = Callable[[int], None]
"""hands the simulation to the screen for one frame (with the steps trained so far)"""
Job = Callable[[Simulation, Stop, Frame], None]


def yielding(stop: Stop) -> Stop:
    """``stop`` that first lets the event loop have the GIL for a moment: for the Python
    loops, which ask every 1,024 steps (without it a pilot pause of 0.5 s took 1.0 s beside
    a long episode). Not for the compiled engine: it releases the GIL while it runs, and a
    yield at each of its short chunks halved fast-forward (10.6M to 5.5M steps/s)."""

    def check() -> bool:
        time.sleep(0)
        return stop()

    return check


def fast_forward(simulation: Simulation, stop: Stop, frame: Frame) -> None:
    """Train in chunks of whole episodes until asked to stop, a frame every FAST_TICK."""
    steps, last_frame = 0, time.perf_counter()
    lanes = simulation.lanes
    # steps per episode and lane: as the history has them, then as the last chunk did
    # (none yet: as if one episode filled a chunk, so the first chunk is one episode)
    per_episode = sum(lane.history.steps for lane in lanes) / \
        max(sum(lane.history.episodes for lane in lanes), 1) or float(PYTHON_STEPS)
    while not stop():
        compiled = simulation.compiled()
        # the chunk before a frame records its last episode's updates for the inspector
        # (the others do not: that costs ~40% of the throughput)
        due = time.perf_counter() - last_frame >= FAST_TICK
        most, budget = (COMPILED_CHUNK, COMPILED_STEPS) if compiled else \
            (FAST_CHUNK, PYTHON_STEPS)
        episodes = max(1, min(most, int(budget / per_episode)))
        done = simulation.fast_forward(episodes, compiled, record_last=due,
                                       stop=stop if compiled else yielding(stop))
        per_episode = max(1.0, done / (episodes * len(simulation.lanes)))
        steps += done
        if due and not stop():
            frame(steps)
            last_frame = time.perf_counter()


FINISH_LIMIT = 1_000_000
"""steps e takes of one lane's episode at most (an episode that never ends stays under way)"""


def finish_episodes(simulation: Simulation, stop: Stop, frame: Frame) -> None:
    """Each lane's episode stepped to its end (one begun where none is under way), FINISH_LIMIT
    steps at most: an episode of a world whose goal cannot be reached, without a time limit,
    never ends. A frame after each FINISH_STEPS of every lane."""
    steps = 0
    taken = {id(lane): 0 for lane in simulation.lanes}
    todo = list(simulation.lanes)
    stepping = yielding(stop)
    while todo and not stop():
        for lane in list(todo):
            done = lane.finish_episode(FINISH_STEPS, stepping)
            steps += done
            taken[id(lane)] += done
            if not lane.in_episode or taken[id(lane)] >= FINISH_LIMIT:
                todo.remove(lane)
        if todo and not stop():
            frame(steps)


class Trainer:
    """The screen's worker: at most one job at a time, and the changes that wait for it."""

    def __init__(self, screen: Screen[Any]) -> None:
        self._screen = screen
        self._stop = threading.Event()
        self._done = threading.Event()
        self._done.set()
        self.pending: list[Callable[[], object]] = []
        """changes to the simulation waiting for the worker to hand it back"""
        self.job: Job | None = None
        """the job the worker runs now (None when none runs)"""

    @property
    def running(self) -> bool:
        """Whether a worker has the simulation now."""
        return not self._done.is_set()

    def start(self, simulation: Simulation, job: Job) -> None:
        """Hand the simulation to a new worker running ``job``."""
        self._stop.clear()
        self._done.clear()
        self.job = job
        self._screen.run_worker(lambda: self._run(simulation, job), thread=True,
                                exclusive=True, group="fast")

    def _run(self, simulation: Simulation, job: Job) -> None:
        worker = get_current_worker()

        def stop() -> bool:
            return self._stop.is_set() or worker.is_cancelled

        def frame(steps: int) -> None:
            drawn = threading.Event()
            self._screen.post_message(FastFrame(steps, drawn))
            while not drawn.wait(0.02) and not stop():
                pass

        try:
            job(simulation, stop, frame)
        finally:
            self.job = None
            self._done.set()
            self._screen.post_message(FastStopped())

    def request_stop(self) -> None:
        """Ask the worker to hand the simulation back (within a few milliseconds); never
        waits."""
        if self.running:
            self._stop.set()

    async def when_free(self, change: Callable[[], object]) -> bool:
        """Run ``change`` (a coroutine function is awaited) now if no worker has the
        simulation, else once it hands it back (:meth:`handed_back`); returns whether it
        ran now."""
        if self.running:
            self.pending.append(change)
            self.request_stop()
            return False
        await self._apply(change)
        return True

    async def handed_back(self) -> None:
        """Run what waited for the simulation (on FastStopped)."""
        while self.pending and not self.running:
            await self._apply(self.pending.pop(0))

    @staticmethod
    async def _apply(change: Callable[[], object]) -> None:
        result = change()
        if inspect.isawaitable(result):
            await result
