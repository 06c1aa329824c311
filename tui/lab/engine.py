"""The batch engine readied for the app's agents without holding anyone up.

A kernel in the disk cache loads in well under a second (in the caller's worker thread);
one that is not there is compiled in a child process (:class:`agents.compiling.Background`)
while the app goes on, fast-forward in Python meanwhile, and loads once the child is done.
The app asks :meth:`Engine.note` what it waits for ("compiling the engine for Dyna-Q with
epsilon-greedy (first use on this machine, ~8 s)") and shows it where it waits: the
curves' title while ``A`` waits, the status line while ``f`` runs on Python. Quitting
stops the children at once. Nothing here imports textual.
"""

from __future__ import annotations

import threading
import time
from collections.abc import Callable, Iterable
from typing import Any


class Engine:
    """Which kernels the lab's agents need, which are ready, and which are compiling."""

    def __init__(self) -> None:
        self._lock = threading.Lock()
        self._background: Any = None
        self._ready: set[tuple[int, int]] = set()
        self._problem = ""
        self._started = 0.0
        self._expected = 0.0

    @staticmethod
    def kernels(templates: Iterable[Any]) -> list[Any]:
        """The kernels ``templates`` run on (agents the engine does not run have none)."""
        from agents.compiling import kernel_of

        return list(dict.fromkeys(k for k in map(kernel_of, templates) if k is not None))

    def ready(self, templates: Iterable[Any]) -> bool:
        """Whether every kernel of ``templates`` is loaded here."""
        from agents.compiling import loaded

        return all(loaded(k) for k in self.kernels(templates))

    def prepare(self, templates: Iterable[Any], stop: Callable[[], bool] = lambda: False
                ) -> bool:
        """Make ``templates``' kernels ready here, waiting for what compiles elsewhere (for
        a worker thread: compiling happens in child processes, loading here); True once
        all are loaded, False if ``stop`` said so first or the engine cannot be had."""
        from agents import _kernel_cache
        from agents.compiling import load, loaded, on_disk

        kernels = self.kernels(templates)
        try:
            missing = [k for k in kernels if not loaded(k) and not on_disk(k)]
        except Exception as exc:  # (numba missing or broken: Python goes on)
            self._problem = f"the batch engine is unavailable ({type(exc).__name__})"
            return False
        if missing and not _kernel_cache.cacheable():
            self._problem = "the engine cannot be kept on this machine's disk: Python runs"
            return False
        if missing:
            self._compile(missing)
        while True:
            with self._lock:
                background = self._background
                if background is not None:
                    background.poll()
                    if background.failed:
                        kernel, code = background.failed[0]
                        self._problem = f"compiling the engine for {kernel.describe()} " \
                                        f"failed (exit {code}): Python runs"
                        return False
            if all(loaded(k) or on_disk(k) for k in kernels):
                break
            if stop():
                return False
            time.sleep(0.1)
        for kernel in kernels:
            if stop():
                return False
            if not loaded(kernel):
                try:
                    load(kernel)  # (from the cache: a fraction of a second)
                except Exception as exc:  # noqa: BLE001 - the engine is an accelerator
                    self._problem = f"the batch engine is unavailable ({type(exc).__name__})"
                    return False
            self._ready.add(kernel.pair)
        with self._lock:
            if self._background is not None and not self._background.busy:
                self._background = None
        return True

    def _compile(self, kernels: list[Any]) -> None:
        from agents.compiling import Background, estimate, workers

        with self._lock:
            if self._background is not None:
                known = {k.pair for k in self._background.kernels}
                kernels = [k for k in kernels if k.pair not in known]
                if not kernels:
                    return
                self._background.stop()
                kernels = list(self._background.waiting()) + kernels
            self._background = Background(kernels, quiet=True)
            self._started = time.monotonic()
            # (one process per CPU: the slowest batch of them)
            times = sorted((estimate(k) for k in kernels), reverse=True)
            self._expected = sum(times[::max(1, workers())])

    def note(self) -> str:
        """What the engine waits for, for the screen: "compiling the engine for Dyna-Q
        with epsilon-greedy (first use on this machine, ~8 s)", or "" when nothing."""
        with self._lock:
            background = self._background
            if background is None or not background.busy:
                return ""
            waiting = list(background.waiting())
        if not waiting:
            return ""
        left = max(1.0, self._expected - (time.monotonic() - self._started))
        what = waiting[0].describe() + (f" and {len(waiting) - 1} more" if len(waiting) > 1
                                        else "")
        return f"compiling the engine for {what} (first use on this machine, ~{left:.0f} s)"

    @property
    def problem(self) -> str:
        """Why the engine is not to be had ("" when nothing is wrong)."""
        return self._problem

    def stop(self) -> None:
        """End every compile under way (the app quits, or its agents changed)."""
        with self._lock:
            if self._background is not None:
                self._background.stop()
                self._background = None
