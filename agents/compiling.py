"""Compiling the engine's kernels ahead, or away from whoever waits: in child processes.

A kernel (one algorithm with one exploration strategy) is compiled once per machine and
kept in the disk cache (:mod:`agents._kernel_cache`); its first use then loads it in well
under a second. The compile itself (5-8 s a kernel here) holds the Python interpreter of
the process that runs it, so whoever must stay responsive (the app) has it done in a
child process (:class:`Background`), and ``tabrl-tui compile`` does many at once, one
process per CPU (:func:`compile_many`). A child killed half-way leaves nothing in the
cache: numba writes a kernel there whole, once compiled.
"""

from __future__ import annotations

import multiprocessing
import os
import subprocess
import sys
import time
from collections.abc import Callable, Iterable, Iterator
from concurrent.futures import Future, ProcessPoolExecutor
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from agents import codes

STRATEGIES = {codes.EPSILON_GREEDY: "epsilon-greedy", codes.BOLTZMANN: "Boltzmann",
              codes.UCB: "UCB"}


@dataclass(frozen=True)
class Kernel:
    """One kernel: an algorithm's engine code and a strategy's, and how to name them."""

    algorithm: int
    kind: int
    label: str
    """the algorithm as people name it: "Q-learning" """

    @property
    def pair(self) -> tuple[int, int]:
        return self.algorithm, self.kind

    @property
    def name(self) -> str:
        return f"run_batch_{self.algorithm}_{self.kind}"

    def describe(self) -> str:
        """"Dyna-Q", or "Dyna-Q with UCB" (epsilon-greedy, the default, goes unsaid)"""
        if self.kind == codes.EPSILON_GREEDY:
            return self.label
        return f"{self.label} with {STRATEGIES[self.kind]}"


def kernel_of(template: Any) -> Kernel | None:
    """The kernel an agent runs on (None where the engine does not run it)."""
    from agents.batch import _pair, supports

    if not supports(template):
        return None
    algorithm, kind = _pair(template)
    return Kernel(algorithm, kind, _label(algorithm))


def _label(algorithm: int) -> str:
    from agents.algorithms import of_code

    return str(of_code(algorithm).label)


def every_kernel() -> list[Kernel]:
    """Every kernel there is (Dyna-Q+ runs on Dyna-Q's)."""
    from agents.batch import _ALGORITHMS

    algorithms = sorted(set(_ALGORITHMS.values()))
    return [Kernel(a, k, _label(a)) for a in algorithms for k in sorted(STRATEGIES)]


def loaded(kernel: Kernel) -> bool:
    """Whether the kernel is ready in this process."""
    from agents import batch

    return batch._kernels is not None and bool(batch._kernels.compiled(*kernel.pair))


def on_disk(kernel: Kernel) -> bool:
    """Whether the kernel is in this machine's cache (its first use loads it)."""
    from agents import batch

    return bool(batch._load().on_disk(*kernel.pair))


def estimate(kernel: Kernel) -> float:
    """Seconds its compile takes here, about (as noted on this machine)."""
    from agents import _kernel_cache

    return _kernel_cache.estimate(kernel.name)


def template(kernel: Kernel) -> Any:
    """An agent that runs on ``kernel`` (for :func:`agents.batch.warm_up`)."""
    from agents.algorithms import of_code
    from agents.batch import _EXPLORATION

    cls = of_code(kernel.algorithm).agent
    strategy = next(c for c, code in _EXPLORATION.items() if code == kernel.kind)
    return cls(1, 1, exploration=strategy())


def load(kernel: Kernel) -> None:
    """The kernel ready in this process: loaded from the cache (or compiled, where it is
    not there)."""
    from agents.batch import warm_up

    warm_up(template(kernel))


def _compile_here(pair: tuple[int, int]) -> float:
    """A child's work: compile one kernel into the cache; the seconds it took."""
    algorithm, kind = pair
    started = time.perf_counter()
    load(Kernel(algorithm, kind, _label(algorithm)))
    return time.perf_counter() - started


def workers() -> int:
    """The processes to compile in at once: one per CPU this process may use."""
    try:
        return max(1, len(os.sched_getaffinity(0)))
    except (AttributeError, OSError):  # pragma: no cover - not Linux
        return max(1, os.cpu_count() or 1)


def compile_many(kernels: Iterable[Kernel], done: Callable[[Kernel, float], None],
                 processes: int | None = None) -> None:
    """Compile ``kernels`` into the cache, one child process per CPU at a time; ``done``
    is told of each as it finishes (with its seconds). KeyboardInterrupt stops them all."""
    todo = list(kernels)
    if not todo:
        return
    context = multiprocessing.get_context("spawn")
    pool = ProcessPoolExecutor(max_workers=min(processes or workers(), len(todo)),
                               mp_context=context)
    futures: dict[Future[float], Kernel] = {}
    try:
        for kernel in todo:
            futures[pool.submit(_compile_here, kernel.pair)] = kernel
        pending = set(futures)
        while pending:
            finished = [f for f in pending if f.done()]
            for future in finished:
                pending.discard(future)
                done(futures[future], future.result())
            if pending and not finished:
                time.sleep(0.05)
    except BaseException:
        for process in list(getattr(pool, "_processes", {}).values()):
            process.kill()
        pool.shutdown(wait=False, cancel_futures=True)
        raise
    pool.shutdown(wait=True)


class Background:
    """Kernels compiled in child processes while this one goes on: :meth:`poll` says which
    are done (each then loads here in well under a second); :meth:`stop` ends the children
    at once (what they had not finished never reaches the cache). The children are plain
    subprocesses (``python -m agents.compiling``), their output sent nowhere: the app that
    starts them draws its screen on stderr, which it has replaced."""

    def __init__(self, kernels: Iterable[Kernel], quiet: bool = True) -> None:
        self.kernels = list(dict.fromkeys(kernels))
        self._quiet = quiet
        self._running: dict[tuple[int, int], tuple[Kernel, subprocess.Popen[bytes]]] = {}
        self._queue = list(self.kernels)
        self.started = time.monotonic()
        self.failed: list[tuple[Kernel, int | None]] = []
        self._fill()

    def _fill(self) -> None:
        import agents

        root = str(Path(agents.__file__).resolve().parents[1])
        env = {**os.environ, "PYTHONPATH": os.pathsep.join(
            p for p in (root, os.environ.get("PYTHONPATH", "")) if p)}
        quiet = subprocess.DEVNULL if self._quiet else None
        while self._queue and len(self._running) < workers():
            kernel = self._queue.pop(0)
            process = subprocess.Popen(
                [sys.executable, "-m", "agents.compiling", str(kernel.algorithm),
                 str(kernel.kind)], stdin=subprocess.DEVNULL, stdout=quiet, stderr=quiet,
                env=env, start_new_session=True)  # (the terminal's Ctrl-C is the app's)
            self._running[kernel.pair] = (kernel, process)

    def poll(self) -> list[Kernel]:
        """The kernels whose compile has ended since the last poll (failed ones are
        listed in :attr:`failed` instead)."""
        ended = []
        for pair, (kernel, process) in list(self._running.items()):
            code = process.poll()
            if code is None:
                continue
            del self._running[pair]
            if code == 0:
                ended.append(kernel)
            else:
                self.failed.append((kernel, code))
        self._fill()
        return ended

    @property
    def busy(self) -> bool:
        return bool(self._running or self._queue)

    def waiting(self) -> Iterator[Kernel]:
        """The kernels not done yet (compiling, then queued)."""
        for kernel, _ in self._running.values():
            yield kernel
        yield from self._queue

    def stop(self) -> None:
        for _, process in self._running.values():
            if process.poll() is None:
                process.kill()
        for _, process in self._running.values():
            try:
                process.wait(1.0)
            except subprocess.TimeoutExpired:  # pragma: no cover - a kill is not refused
                pass
        self._running.clear()
        self._queue.clear()


if __name__ == "__main__":  # a child of Background: one kernel into the cache
    _compile_here((int(sys.argv[1]), int(sys.argv[2])))
