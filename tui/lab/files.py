"""Writing files so that nothing a user wrote is lost: a temporary name, then a rename.

Used by every file tabrl writes (train's CSVs, the figure's points, lab files, maps, the
app's curves), and the timestamps their names carry. No textual here: ``train`` uses it.
"""

from __future__ import annotations

import os
import re
import tempfile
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
    temporary file is removed and ``path`` is untouched. ``options`` go to ``open``."""
    path = Path(path)
    fd, temporary = tempfile.mkstemp(prefix=f".{path.name}.", suffix=".tmp", dir=path.parent)
    try:
        with os.fdopen(fd, mode, **options) as handle:
            yield handle
        os.replace(temporary, path)
    except BaseException:
        Path(temporary).unlink(missing_ok=True)
        raise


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
