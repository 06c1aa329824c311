"""A learner's code where it cannot take the harness with it: a child process.

``check`` and ``train``'s rows of a learner's own class run their work (:func:`run`) in a
child process started afresh (multiprocessing's ``spawn``): the learner's file is loaded
there, its ``print`` goes to stderr (never into ``--json``'s stdout), and whatever it does
to its process (``sys.exit``, ``os._exit``, a crash, an ``update`` that never returns) is
said by the parent in one line, as what it was: "update did not return within 10 s",
"your code ended the process it ran in (exit status 0) in update".

Each call into the learner's code (:class:`~tui.lab.learner.Learner` makes them all) is
timed through three numbers in shared memory: when the call began, which method it is
and at which step; the parent kills the child once a call has lasted ``limit`` seconds.
Ctrl-C is the parent's: the child ignores SIGINT, and the parent stops it.
"""

from __future__ import annotations

import multiprocessing
import os
import signal
import sys
import time
from collections.abc import Callable, Iterator
from contextlib import contextmanager
from dataclasses import dataclass
from typing import Any

#: seconds a call into a learner's code may take, by default (``--time-limit``)
TIME_LIMIT = 10.0
#: what the learner's code was doing, by the number the child writes
METHODS = ("", "loading the file", "__init__", "select_action", "update", "decay_epsilon",
           "its constructor's signature")


class LearnerError(ValueError):
    """A learner's file or class that cannot be used, or what its code did; the message is
    what to show (``tui.lab.learner`` raises it too)."""


class ChildError(Exception):
    """The child's work failed in a way the parent reports in one line."""


@dataclass(frozen=True)
class Watch:
    """What the child is doing in the learner's code, shared with the parent."""

    started: Any  # multiprocessing Value('d'): monotonic time the call began (0: none)
    method: Any  # Value('i'): index into METHODS
    step: Any  # Value('q'): the step under way (0: none)


_WATCH: Watch | None = None
"""set in a child: the learner's calls report to it"""


@contextmanager
def learner_call(method: str, step: int = 0) -> Iterator[None]:
    """Around one call into a learner's code: in a child, the parent times it."""
    watch = _WATCH
    if watch is None:
        yield
        return
    watch.method.value = METHODS.index(method) if method in METHODS else 0
    watch.step.value = step
    watch.started.value = time.monotonic()
    try:
        yield
    finally:
        watch.started.value = 0.0


def _child(conn: Any, watch: Watch, fn: Callable[..., Any], args: tuple[Any, ...],
           reports: bool) -> None:
    """The child's side: the work, its result or its error sent back whole."""
    global _WATCH
    signal.signal(signal.SIGINT, signal.SIG_IGN)  # (Ctrl-C is the parent's to handle)
    try:
        os.dup2(2, 1)  # the learner's print() on stderr, never in stdout's JSON or table
    except OSError:
        pass
    sys.stdout = sys.stderr
    _WATCH = watch
    try:
        if reports:
            result = fn(*args, progress=lambda done: conn.send(("progress", done)))
        else:
            result = fn(*args)
        conn.send(("done", result))
    except LearnerError as exc:
        conn.send(("error", str(exc)))
    except ChildError as exc:
        conn.send(("error", str(exc)))
    except BaseException as exc:  # (ours, after the learner's code ran: say it as such)
        conn.send(("ours", f"tabrl's own code failed while your code was loaded "
                           f"({type(exc).__name__}: {str(exc)[:200]}); did your code change "
                           f"the world or tabrl's objects?"))
    finally:
        conn.close()


def run(fn: Callable[..., Any], *args: Any, what: str, limit: float = TIME_LIMIT,
        progress: Callable[[int], None] | None = None) -> Any:
    """``fn(*args)`` (with ``progress=`` a callback, where ``progress`` is given) in a child
    process; its result. ``what`` names the learner's file in a message. LearnerError for
    anything the learner's code did: an error in it, a call past ``limit`` seconds, the
    child's end before its answer. KeyboardInterrupt here stops the child."""
    context = multiprocessing.get_context("spawn")
    watch = Watch(context.Value("d", 0.0, lock=False), context.Value("i", 0, lock=False),
                  context.Value("q", 0, lock=False))
    ours, theirs = context.Pipe(duplex=False)
    child = context.Process(target=_child, args=(theirs, watch, fn, args, progress is not None),
                            name="tabrl-learner", daemon=True)
    child.start()
    theirs.close()
    try:
        while True:
            if ours.poll(0.05):
                try:
                    kind, value = ours.recv()
                except (EOFError, OSError):
                    break
                if kind == "progress" and progress is not None:
                    progress(int(value))
                elif kind == "done":
                    return value
                elif kind == "error":
                    raise LearnerError(str(value))
                elif kind == "ours":
                    raise LearnerError(f"{what}: {value}")
                continue
            started = watch.started.value
            if started and time.monotonic() - started > limit:
                method = METHODS[watch.method.value] or "your code"
                at = f" at step {watch.step.value:,}" if watch.step.value else ""
                child.kill()
                raise LearnerError(f"{what}: {method} did not return within {limit:g} s{at} "
                                   f"(--time-limit sets the limit)")
            if not child.is_alive() and not ours.poll():
                break
        child.join(5)
        method = METHODS[watch.method.value] if watch.started.value else ""
        during = f" in {method}" if method else ""
        at = f" at step {watch.step.value:,}" if watch.step.value and method else ""
        raise LearnerError(f"{what}: your code ended the process it ran in (exit status "
                           f"{child.exitcode}){during}{at}")
    finally:
        if child.is_alive():
            child.kill()
        child.join(5)
        ours.close()
