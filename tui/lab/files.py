"""Writing files so that nothing a user wrote is lost: a temporary name, then a rename;
a symlink followed to its target, a replaced file's mode kept, devices written directly.

Used by every file tabrl writes (train's CSVs, the figure's points, lab files, maps, the
app's curves), and the timestamps their names carry. No textual here: ``train`` uses it.
"""

from __future__ import annotations

import os
import re
import secrets
import stat
import time
from collections.abc import Iterator
from contextlib import contextmanager
from pathlib import Path
from typing import IO, Any

_STAMP = re.compile(r"-\d{8}-\d{6}(-\d+)?$")


@contextmanager
def replacing(path: str | Path, mode: str = "w", **options: Any) -> Iterator[IO[Any]]:
    """An open file that becomes ``path`` when the block ends without an error: it is
    written under a temporary name beside ``path`` and renamed over it; on an error the
    temporary file is removed and ``path`` is untouched. ``options`` go to ``open``.

    A symlink is followed: its target is written, the link stays. A file replaced keeps its
    mode; a new file takes the umask's (as ``open`` would make it). A character device
    (``/dev/null``) is written directly; a FIFO, a socket or a folder is refused (OSError)."""
    target = Path(os.path.realpath(path))
    try:
        info: os.stat_result | None = target.stat()
    except FileNotFoundError:
        info = None
    if info is not None and not stat.S_ISREG(info.st_mode):
        if stat.S_ISCHR(info.st_mode):
            with open(target, mode, **options) as handle:
                yield handle
            return
        raise OSError(f"{path} is not a regular file: tabrl writes only files and devices")
    temporary = _temporary(target)
    try:
        with open(temporary, mode, **options) as handle:
            yield handle
        if info is not None:
            os.chmod(temporary, stat.S_IMODE(info.st_mode))
        os.replace(temporary, target)
    except BaseException:
        temporary.unlink(missing_ok=True)
        raise


def _temporary(target: Path) -> Path:
    """A new, empty file beside ``target`` (created with the umask's mode, as ``open`` makes
    files), named so that nobody mistakes it for a result."""
    for _ in range(100):
        name = target.parent / f".{target.name}.{secrets.token_hex(4)}.tmp"
        try:
            os.close(os.open(name, os.O_WRONLY | os.O_CREAT | os.O_EXCL, 0o666))
        except FileExistsError:
            continue
        return name
    raise FileExistsError(f"no free temporary name beside {target}")


def stamp() -> str:
    """A timestamp for file names: 20261213-142501."""
    return time.strftime("%Y%m%d-%H%M%S")


def new_path(folder: Path, stem: str, suffix: str) -> Path:
    """``folder/stem-TIMESTAMP{suffix}``, or ``...-TIMESTAMP-2{suffix}`` and on where that
    exists: a name no file has yet (two saves in one second keep both)."""
    when = stamp()
    path = folder / f"{stem}-{when}{suffix}"
    n = 2
    while path.exists() or path.is_symlink():
        path = folder / f"{stem}-{when}-{n}{suffix}"
        n += 1
    return path


def unstamped(stem: str) -> str:
    """A file name's stem without the timestamp :func:`stamp` gave it (and the ``-2`` a
    second file in the same second gets): saving twice gives maze-T1, maze-T2."""
    return _STAMP.sub("", stem)
