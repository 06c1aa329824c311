"""Where a command writes: one rule for every output file it is told to write.

A command's outputs (``--csv``, ``--save-q``, a measure study's points) are checked before
anything runs: a folder is refused, a character device (``/dev/null``) is written as
itself (no suffix added to its name), a FIFO or a socket is refused, the folder must exist
and be writable, and no output may be a file the command reads (its scenario, a map, a
learner's source) nor another output of the same command. The writing itself is
:func:`tui.lab.files.replacing`'s (a temporary name, then a rename).
"""

from __future__ import annotations

import os
import stat
from collections.abc import Callable, Iterable, Sequence
from pathlib import Path
from typing import NoReturn

Fail = Callable[[str], NoReturn]


def _stat(path: Path) -> os.stat_result | None:
    try:
        return path.stat()
    except (FileNotFoundError, NotADirectoryError):
        return None
    except OSError:  # (a path too long, a loop of links: the writer says so)
        return None


def is_device(path: Path) -> bool:
    info = _stat(path)
    return info is not None and stat.S_ISCHR(info.st_mode)


def same_file(a: Path, b: Path) -> bool:
    """Whether ``a`` and ``b`` name one file (a link, another spelling of the path, a hard
    link), whether or not it exists yet."""
    if _stat(a) is not None and _stat(b) is not None:
        try:
            return os.path.samefile(a, b)
        except OSError:
            return False
    return os.path.realpath(a) == os.path.realpath(b)


def output_path(text: str, flag: str, fail: Fail, *, suffix: str = "",
                inputs: Iterable[tuple[str, Path]] = (),
                others: Sequence[tuple[str, Path]] = ()) -> Path:
    """The file ``flag`` names, checked as the module says. ``suffix`` is added to a name
    without it (never to a device's); ``inputs`` are (what, path) of the files the command
    reads, ``others`` (flag, path) of its outputs checked before this one."""
    if not text.strip():
        fail(f"{flag} needs a file name (got an empty one)")
    target = Path(text)
    info = _stat(target)
    if info is not None and stat.S_ISDIR(info.st_mode):
        fail(f"{flag}: {text} is a directory")
    device = info is not None and stat.S_ISCHR(info.st_mode)
    if info is not None and not device and not stat.S_ISREG(info.st_mode):
        fail(f"{flag}: {text} is not a regular file (a FIFO or a socket): write to a file")
    if suffix and not device and not text.endswith(suffix):
        target = Path(text + suffix)
        info = _stat(target)
        if info is not None and stat.S_ISDIR(info.st_mode):
            fail(f"{flag}: {target} is a directory")
    if device:
        return target  # (written as itself: no rename, no folder to check)
    for what, given in inputs:
        if same_file(target, given):
            fail(f"{flag}: {target} is {what}, which this command reads: write elsewhere")
    for other, path in others:
        if not is_device(path) and same_file(target, path):
            fail(f"{flag}: {target} is also {other}'s file: give each output its own")
    folder = target.parent if str(target.parent) else Path(".")
    if not folder.is_dir():
        fail(f"{flag}: folder {folder} does not exist")
    if not os.access(folder, os.W_OK) or (info is not None and not os.access(target, os.W_OK)):
        fail(f"{flag}: {target} is not writable")
    return target


def read_by(scenario: str | None, envs: Iterable[str], learners: Iterable[str | None]
            ) -> list[tuple[str, Path]]:
    """The files a command reads, as (what, path): its scenario file, the map files its envs
    name (``map:PATH``) and its learners' Python files (``PATH[:Class]``)."""
    from tui.lab.learner import split_target

    out: list[tuple[str, Path]] = []
    if scenario:
        out.append((f"the scenario {scenario}", Path(scenario)))
    for env in dict.fromkeys(envs):
        if env.startswith("map:") and env[4:].strip():
            out.append((f"the map of {env}", Path(env[4:])))
    for target in dict.fromkeys(t for t in learners if t):
        path, _ = split_target(target)
        out.append((f"your agent's file {path}", path))
    return out
