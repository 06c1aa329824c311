"""Where the compiled kernels are kept: one folder per user, named by a digest of the code.

numba's own cache sits beside the source (``agents/__pycache__``) or under a folder named
by the source's path, so every fresh clone, virtual environment or wheel install compiled
every kernel again (~30 s each, 15 of them). Here the folder is
``$XDG_CACHE_HOME/tabrl/numba/DIGEST`` (``~/.cache/...`` by default), where DIGEST is the
sha256 of ``rules.py``, ``steps.py`` and ``_kernels.py`` together, computed at import: the
same code finds its kernels wherever it is installed, and a change to any of them (numba itself
only watches the file that holds the jitted function) gets a new folder. A folder that
cannot be written leaves numba's own locators to do what they did before.
"""

from __future__ import annotations

import hashlib
import os
from pathlib import Path
from typing import Any

from numba.core import caching

_HERE = Path(__file__).resolve().parent
SOURCES = ("rules.py", "steps.py", "_kernels.py")


def code_digest(texts: tuple[bytes, ...] | None = None) -> str:
    """sha256 of the compiled code's sources (:data:`SOURCES`), 16 hex digits."""
    if texts is None:
        texts = tuple((_HERE / name).read_bytes() for name in SOURCES)
    h = hashlib.sha256()
    for text in texts:
        h.update(len(text).to_bytes(8, "little"))
        h.update(text)
    return h.hexdigest()[:16]


DIGEST = code_digest()


def cache_root() -> Path:
    """The user's folder for compiled kernels (all digests)."""
    base = os.environ.get("XDG_CACHE_HOME") or str(Path.home() / ".cache")
    return Path(base) / "tabrl" / "numba"


class TabrlCacheLocator(caching._CacheLocator):
    """numba's cache locator for the functions of ``_kernels.py``: the user's folder for
    this digest, the digest as the source stamp."""

    def __init__(self, py_func: Any, py_file: str) -> None:
        self._py_file = py_file  # (numba names it where a function cannot be cached)
        self._lineno = py_func.__code__.co_firstlineno
        self._cache_path = str(cache_root() / DIGEST)

    def get_cache_path(self) -> str:
        return self._cache_path

    def get_source_stamp(self) -> str:
        return DIGEST

    def get_disambiguator(self) -> str:
        return str(self._lineno)

    @classmethod
    def from_function(cls, py_func: Any, py_file: str) -> TabrlCacheLocator | None:
        if Path(py_file).resolve().parent != _HERE or Path(py_file).name != "_kernels.py":
            return None
        self = cls(py_func, py_file)
        try:
            self.ensure_cache_path()
        except OSError:  # not writable: numba's own locators take over
            return None
        return self


def install() -> None:
    """Put the locator first in numba's list (once)."""
    classes = caching.CacheImpl._locator_classes
    if TabrlCacheLocator not in classes:
        classes.insert(0, TabrlCacheLocator)
