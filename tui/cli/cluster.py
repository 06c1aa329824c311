"""``train --ray``: the study's tasks (:mod:`tui.cli.parts`) on a Ray cluster.

The tasks are the ones ``train`` runs in its own process without ``--ray``: each row's
pilot (run 0) first, then that row's other slices as soon as its pilot is back. Each runs
in a worker with one engine thread (Ray gives each task one CPU), on the row's world as
this process made it (sent once per world), and sends back its part. The parts are merged
in run order, so the table, JSON, CSV and plots are those of the plain command. Ray retries
a task once, whether its worker died or its code raised; a task that fails twice names its
row and runs. Ctrl-C cancels what is still out. Ray is imported only here.
"""

from __future__ import annotations

import contextlib
import logging
import os
import signal
import sys
import threading
import time
from collections.abc import Callable
from typing import Any

from tui.cli.parts import Part, Task, opening, rest, run_task, whole
from tui.cli.study import Progress, Worlds

RAY_MISSING = 'train --ray needs Ray: pip install "tabrl[ray]"'
#: seconds between two looks at the cluster (how soon a finished task is counted, and
#: how soon Ctrl-C is heard: Ray's wait does not return for a signal)
POLL = 0.05


class ClusterError(Exception):
    """A cluster that cannot run the study (its message is one line, for the user)."""


class ClusterLost(ClusterError):
    """The cluster went away under the study (its head is gone): nothing of Ray may be
    called any more (a call would wait for it, or Ray would end the process itself)."""


#: seconds the head may not answer before the cluster counts as gone
LOST_AFTER = 5.0

def _work(task: Task, world: Any) -> Part:
    """What a worker runs: one task, with the engine on one thread. The world comes out of
    Ray's object store read-only; the engine's compiled kernels take writable arrays (a
    read-only one would be compiled again, for minutes), so the task works on a copy."""
    import copy

    one_engine_thread()
    return run_task(task, copy.deepcopy(world))


def one_engine_thread() -> None:
    """The engine in this worker on one thread (Ray gives the task one CPU). numba reads
    its thread count when first imported, which in a worker is in its first task's batch
    call, after this. (Not through a Ray runtime_env: with one, a Ray client's own server
    failed to start now and then, about one connection in eight here.)"""
    if "numba" not in sys.modules:
        os.environ["NUMBA_NUM_THREADS"] = "1"


class Cluster:
    """A Ray to run tasks on: started here for the command (``address`` None) or joined
    (``auto``, ``ray://host:port``, ``host:port``)."""

    def __init__(self, address: str | None, worlds: Worlds, *, num_cpus: int | None = None,
                 work: Callable[[Task, Any], Part] | None = None) -> None:
        self.address = address
        self.worlds = worlds
        self.num_cpus = num_cpus
        self.work = work
        self.started = 0.0
        self.task_sizes: list[int] = []
        """the runs of each task sent, in the order sent (the benchmark reports them)"""

    def __enter__(self) -> Cluster:
        try:
            import ray
        except ImportError:
            raise ClusterError(RAY_MISSING) from None
        self._ray = ray
        self.lost = False
        # Ctrl-C (and a kill, a closed terminal) from here until Ray is shut down sets a
        # flag the loop raises on, never lands inside a call into Ray (a second Ctrl-C
        # during the shutdown made Ray's C++ fail a check and leave its agents behind)
        self.interrupted = threading.Event()
        self._handlers = _hear_signals(self.interrupted)
        # Ray prints what its raylet reports (a worker that died, a task retried) on
        # stdout, where the table or JSON goes: while the cluster runs, that is stderr
        self._quiet = contextlib.redirect_stdout(sys.stderr)
        self._quiet.__enter__()
        if self.address is not None:
            problem = unreachable(self.address)
            if problem is not None:
                self._quiet.__exit__(None, None, None)
                _restore(self._handlers)
                raise ClusterError(f"could not reach Ray at {self.address}: {problem}")
        try:
            if self.address is None:
                ray.init(num_cpus=self.num_cpus or os.cpu_count(), include_dashboard=False,
                         logging_level=logging.ERROR, log_to_driver=False)
            else:
                ray.init(address=self.address, logging_level=logging.ERROR, log_to_driver=False)
        except Exception as exc:  # (ConnectionError, RuntimeError, ValueError from Ray)
            self._quiet.__exit__(None, None, None)
            _restore(self._handlers)
            where = "a local Ray" if self.address is None else f"Ray at {self.address}"
            raise ClusterError(f"could not start {where}: {_one_line(exc)}") from None
        try:
            self.gcs = str(ray.get_runtime_context().gcs_address)
        except Exception:  # (an older Ray: the address given, where there is one)
            self.gcs = "" if self.address is None else self.address.removeprefix("ray://")
        work = self.work or _work
        self._remote = ray.remote(num_cpus=1, max_retries=1, retry_exceptions=True)(work)
        return self

    def __exit__(self, *exc: object) -> None:
        try:
            if not self.lost:  # (a lost cluster answers no call: shutting down would wait)
                self._ray.shutdown()
        finally:
            self._quiet.__exit__(None, None, None)
            if self.interrupted.is_set() or (exc and isinstance(exc[1], KeyboardInterrupt)):
                # the command is ending: a second Ctrl-C must not land in what is left of it
                self._handlers = {n: signal.SIG_IGN for n in self._handlers}
            _restore(self._handlers)

    def cpus(self) -> int:
        return int(self._ray.cluster_resources().get("CPU", 0))

    def run(self, firsts: list[Task], progress: Progress,
            weight: Callable[[Task], int] = lambda t: t.size) -> list[list[Part]]:
        """Every row's tasks on the cluster; the parts of each row in run order."""
        ray = self._ray
        refs: dict[str, Any] = {}  # one copy of each world in the object store

        def world_ref(task: Task) -> Any:
            key = repr((task.job.env, sorted(task.job.env_args.items())))
            if key not in refs:
                refs[key] = ray.put(self.worlds(task.job))
            return refs[key]

        pending: dict[Any, Task] = {}

        def send(task: Task) -> None:
            self.task_sizes.append(task.size)
            pending[self._remote.remote(task, world_ref(task))] = task

        for first in firsts:
            send(opening(first))
        progress.note(f"on the cluster ({self.cpus()} CPUs)")
        out: list[list[Part]] = [[] for _ in firsts]
        done = 0
        interrupted = self.interrupted
        heard = time.monotonic()  # when the head last answered
        looked = 0.0
        try:
            while pending:
                ready, _ = ray.wait(list(pending), num_returns=1, timeout=POLL)
                if interrupted.is_set():  # raised here, between two calls into Ray
                    raise KeyboardInterrupt
                now = time.monotonic()
                if self.gcs and now - looked >= 1.0:  # is the head still there?
                    looked = now
                    if unreachable(self.gcs, timeout=1.0) is None:
                        heard = now
                    elif now - heard > LOST_AFTER:
                        self.lost = True
                        where = "a local Ray" if self.address is None else \
                            f"the Ray cluster at {self.address}"
                        first = min(pending.values(), key=lambda t: (t.row, t.lo))
                        raise ClusterLost(f"{where} went away (row {first.row + 1}, "
                                          f"{first.describe()}); nothing was written")
                for ref in ready:
                    task = pending.pop(ref)
                    try:
                        part = ray.get(ref)
                    except ray.exceptions.RayError as exc:
                        raise ClusterError(f"{task.describe()} failed twice on the cluster: "
                                           f"{_one_line(exc)}") from None
                    out[task.row].append(part)
                    done += weight(task)
                    progress.update(done)
                    if task.lo == 0 and task.hi == 1 and not whole(task):
                        for later in rest(task, part):
                            send(later)
        except BaseException:
            if not self.lost:
                self.cancel(list(pending))
            raise
        for parts in out:
            parts.sort(key=lambda p: p.lo)
        return out

    def cancel(self, refs: list[Any]) -> None:
        """Stop what is still out (its workers are killed: nothing of it comes back)."""
        for ref in refs:
            try:
                self._ray.cancel(ref, force=True)
            except Exception:  # already done, or gone with its worker
                pass


def _hear_signals(heard: threading.Event) -> dict[int, Any]:
    """While Ray runs, Ctrl-C, SIGTERM and SIGHUP set ``heard`` (the loop raises
    KeyboardInterrupt at its next look) instead of landing inside a call into Ray, whose
    own state they could leave half-changed; the handlers they replace ({} off the main
    thread)."""
    if threading.current_thread() is not threading.main_thread():
        return {}
    replaced = {}
    for name in ("SIGINT", "SIGTERM", "SIGHUP"):
        number = getattr(signal, name, None)
        if number is not None:
            replaced[number] = signal.signal(number, lambda *_: heard.set())
    return replaced


def _restore(handlers: dict[int, Any]) -> None:
    for number, handler in handlers.items():
        signal.signal(number, handler)


def unreachable(address: str, timeout: float = 3.0) -> str | None:
    """Why nothing answers at ``address`` (``host:port`` or ``ray://host:port``), or None
    where something does or the address names no port (``auto``: Ray looks for itself).
    Ray itself would wait minutes on a dead address before saying so."""
    import socket

    where = address.removeprefix("ray://")
    host, sep, port = where.rpartition(":")
    if not sep:
        return None
    if not port.isdigit() or not host:
        return f"{address!r} is not HOST:PORT (or ray://HOST:PORT, or auto)"
    if not 1 <= int(port) <= 65535:
        return f"port {port} is out of range (a port is 1 to 65535)"
    try:
        with socket.create_connection((host.strip("[]"), int(port)), timeout=timeout):
            return None
    except OSError as exc:
        return exc.strerror or type(exc).__name__


def _one_line(exc: BaseException, most: int = 600) -> str:
    """The last line of an error that says what went wrong (Ray's carry tracebacks), in
    whole sentences: a long one is cut after the last sentence that fits in ``most``."""
    text = str(exc).strip()
    lines = [line.strip() for line in text.splitlines() if line.strip()]
    for line in reversed(lines):
        if not line.startswith(("File ", "Traceback", "^", "~")):
            if len(line) <= most:
                return line
            cut = line.rfind(". ", 0, most)
            return line[:cut + 1] if cut > 0 else line[:most].rsplit(" ", 1)[0] + " …"
    return type(exc).__name__
