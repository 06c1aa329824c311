"""The ``tabrl-tui`` command: options, validation, then the app.

Every value is checked before the terminal is touched: a bad one prints a single line
naming the option (or the agent spec, or the scenario file and place) and its valid range,
and exits with status 2. ``tabrl-tui train``, ``presets``, ``check``, ``new-agent``,
``new-step`` and ``serve`` are dispatched from here; the options both commands share
live in :mod:`tui.cli.options`.
"""

from __future__ import annotations

import argparse
import contextlib
import sys
from collections.abc import Iterator, Sequence
from pathlib import Path

from tui.cli.app_options import (
    APP_RUN_KEYS,
    app_about,
    app_config,
    build_parser,
    build_simulation,
    check_env,
    load_lab,
)
from tui.cli.options import PROG, build, fail, read_draft
from tui.cli.options import print_scenario as _print_scenario


def presets_main(argv: Sequence[str]) -> None:
    """``tabrl-tui presets``: every built-in scenario with its one-line description."""
    from tui.lab.scenario import TRAIN_ONLY, presets

    if argv:
        fail(f"presets takes no arguments, got {' '.join(argv)!r}", f"{PROG} presets")
    items = presets()
    width = max(map(len, items))
    for name, description in items.items():
        where = f"[{PROG} train only] " if name in TRAIN_ONLY else ""
        print(f"{name:<{width}}  {where}{description}")
    print(f"\nopen one: {PROG} --preset NAME · run it headless: {PROG} train --preset NAME"
          f" · see its file: {PROG} train --preset NAME --print-scenario")


def main(argv: Sequence[str] | None = None) -> None:
    """Entry point of ``tabrl-tui`` (and of ``tabrl-tui train``, ``presets`` ...). Output
    that cannot reach its reader (``| head`` closed the pipe, a full disk behind stdout) is
    one line on stderr and a non-zero exit, never a traceback."""
    try:
        _dispatch(argv)
        sys.stdout.flush()  # (here, where a failure can still be said)
    except BrokenPipeError:
        _lost_stdout()
        sys.stderr.write(f"{PROG}: error: the output's reader closed it before the end "
                         f"(broken pipe)\n")
        raise SystemExit(141) from None
    except OSError as exc:
        if not _is_stdout(exc):
            raise
        _lost_stdout()
        fail(f"cannot write the output: {exc.strerror or exc}")


def _is_stdout(exc: OSError) -> bool:
    """Whether ``exc`` came from writing standard output (a print, a flush)."""
    import errno

    if exc.errno not in (errno.ENOSPC, errno.EIO, errno.EDQUOT, errno.EFBIG, errno.EPIPE):
        return False
    return getattr(exc, "filename", None) is None


def _lost_stdout() -> None:
    """Standard output pointed at nothing, so that Python's own flush at exit does not
    fail again (and print a second complaint)."""
    import os

    try:
        devnull = os.open(os.devnull, os.O_WRONLY)
        os.dup2(devnull, sys.stdout.fileno())
    except (OSError, ValueError, AttributeError):  # (no real stdout: a test's capture)
        pass


@contextlib.contextmanager
def stop_as_ctrl_c() -> Iterator[None]:
    """SIGTERM and SIGHUP (a ``kill``, a closed terminal) end a command as Ctrl-C does:
    the file being written is removed, the result it would replace is untouched. (The
    handlers the process had are put back after.)"""
    import signal
    import threading

    if threading.current_thread() is not threading.main_thread():
        yield
        return

    def interrupt(signum: int, frame: object) -> None:
        raise KeyboardInterrupt

    kept = {}
    for name in ("SIGTERM", "SIGHUP"):
        number = getattr(signal, name, None)
        if number is not None and signal.getsignal(number) == signal.SIG_DFL:
            kept[number] = signal.signal(number, interrupt)
    try:
        yield
    finally:
        for number, handler in kept.items():
            signal.signal(number, handler)


def _dispatch(argv: Sequence[str] | None = None) -> None:
    argv = list(sys.argv[1:] if argv is None else argv)
    if argv[:1] in (["train"], ["check"], ["compile"]):
        with stop_as_ctrl_c():
            _command(argv)
        return
    _command(argv)


def _command(argv: list[str]) -> None:
    if argv[:1] == ["train"]:
        from tui.cli.train import train_main

        train_main(argv[1:])
        return
    if argv[:1] == ["presets"]:
        presets_main(argv[1:])
        return
    if argv[:1] == ["check"]:
        from tui.cli.check import check_main

        check_main(argv[1:])
        return
    if argv[:1] == ["compile"]:
        from tui.cli.compile import compile_main

        compile_main(argv[1:])
        return
    if argv[:1] == ["new-agent"]:
        from tui.cli.check import new_agent_main

        new_agent_main(argv[1:])
        return
    if argv[:1] == ["new-step"]:
        from tui.cli.new_step import new_step_main

        new_step_main(argv[1:])
        return
    if argv[:1] == ["serve"]:
        from tui.cli.serve import serve_main

        serve_main(argv[1:])
        return
    args = build_parser().parse_args(argv)
    if args.load is not None:
        _open_lab(args)
        return
    if args.run is not None:
        fail("--run needs --load FILE (a Q-table file of tabrl-tui train --save-q)")
    if args.print_scenario:
        draft = read_draft(args, study=False, run_keys=APP_RUN_KEYS, prog=PROG)
        build(draft, study=False, prog=PROG, check_env=check_env)  # refuse what would not run
        _print_scenario(draft)
        return
    config, speed = app_config(args)
    about = app_about(args)
    simulation = build_simulation(config, about)
    from tui.ui.app import TabrlApp

    name = args.preset or (Path(args.scenario).stem if args.scenario else "")
    TabrlApp(simulation, speed=speed, paused=args.paused, name=name, about=about).run()


def _open_lab(args: argparse.Namespace) -> None:
    from tui.lab.settings import RUN_BY_KEY, SettingError, coerce

    simulation, app = load_lab(args)
    speed = app.get("speed", RUN_BY_KEY["speed"].default)
    if args.speed is not None:
        try:
            speed = coerce(RUN_BY_KEY["speed"], args.speed, from_text=True)
        except SettingError as exc:
            fail(exc.named("--speed"))
    from tui.ui.app import TabrlApp

    TabrlApp(simulation, speed=int(speed), paused=args.paused or bool(app),
             view=app.get("view"), lab_path=args.load).run()


if __name__ == "__main__":
    main()
