"""Where the compiled kernels are kept: one folder per user, named by a digest of the code.

numba's own cache sits beside the source (``agents/__pycache__``) or under a folder named
by the source's path, so every fresh clone, virtual environment or wheel install compiled
every kernel again. Here the folder is ``$XDG_CACHE_HOME/tabrl/numba/DIGEST``
(``~/.cache/...`` by default), where DIGEST is the sha256 of the files compiled into the
kernels (:data:`SOURCES`) together with the numba, llvmlite and Python versions and the optimisation
level: the same code finds its kernels wherever it is installed; a change to any of them
(numba itself only watches the file that holds the jitted function), or another numba,
gets a folder of its own (two virtual environments with two numbas do not overwrite each
other's kernels).

Whatever the disk does, the engine works and says nothing alarming: a home that cannot be
written has its kernels kept in the system's temporary folder instead; where no folder
can be written at all, or the disk fills while a kernel is saved, the kernel runs from
memory (compiled again by the next process). Two processes compiling one kernel at once
each write it whole (numba writes a file under a temporary name, then renames it). Each
kernel's compile time is noted beside it (``times.json``), for the next first use's
estimate.
"""

from __future__ import annotations

import hashlib
import json
import os
import sys
import tempfile
from pathlib import Path
from typing import Any

from numba.core import caching

_HERE = Path(__file__).resolve().parent
SOURCES = ("rules.py", "primitives.py", "steps.py", "_compiled.py", "_kernels.py")
#: a first compile's estimate where this machine has compiled nothing yet (seconds; 5-8 s
#: a kernel here, benchmarks/bench_compile.py)
FIRST_ESTIMATE = 8.0


def _versions() -> bytes:
    import llvmlite
    import numba

    level = os.environ.get("TABRL_OPT", "1")
    return f"numba {numba.__version__} llvmlite {llvmlite.__version__} python " \
           f"{sys.version_info[0]}.{sys.version_info[1]} opt {level}".encode()


def code_digest(texts: tuple[bytes, ...] | None = None) -> str:
    """sha256 of the compiled code's sources (:data:`SOURCES`) and the compiler's versions,
    16 hex digits."""
    if texts is None:
        texts = tuple((_HERE / name).read_bytes() for name in SOURCES)
    h = hashlib.sha256()
    for text in (*texts, _versions()):
        h.update(len(text).to_bytes(8, "little"))
        h.update(text)
    return h.hexdigest()[:16]


DIGEST = code_digest()


def cache_root() -> Path:
    """The user's folder for compiled kernels (all digests)."""
    base = os.environ.get("XDG_CACHE_HOME") or str(Path.home() / ".cache")
    return Path(base) / "tabrl" / "numba"


def _writable(folder: Path) -> bool:
    try:
        folder.mkdir(parents=True, exist_ok=True)
        probe = folder / f".probe-{os.getpid()}"
        probe.write_bytes(b"")
        probe.unlink()
        return True
    except OSError:
        return False


_FOLDER: Path | None | bool = False  # (False: not looked for yet)


def folder() -> Path | None:
    """This code's kernel folder: the user's, else one in the temporary folder; None where
    neither can be written (the kernels then run from memory)."""
    global _FOLDER
    if _FOLDER is False:
        found = None
        for root in (cache_root(), Path(tempfile.gettempdir()) / f"tabrl-{os.getuid()}"
                     / "numba"):
            if _writable(root / DIGEST):
                found = root / DIGEST
                break
        _FOLDER = found
    return _FOLDER if isinstance(_FOLDER, Path) else None


class TabrlCacheLocator(caching._CacheLocator):
    """numba's cache locator for the functions of ``_kernels.py``: this code's folder, the
    digest as the source stamp."""

    def __init__(self, py_func: Any, py_file: str, path: Path) -> None:
        self._py_file = py_file  # (numba names it where a function cannot be cached)
        self._lineno = py_func.__code__.co_firstlineno
        self._cache_path = str(path)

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
        path = folder()
        return None if path is None else cls(py_func, py_file, path)


def install() -> None:
    """Put the locator first in numba's list (once)."""
    classes: Any = caching.CacheImpl._locator_classes
    if TabrlCacheLocator not in classes:
        classes.insert(0, TabrlCacheLocator)


def cacheable() -> bool:
    """Whether compiled kernels can be kept on disk here (else they run from memory)."""
    return folder() is not None


def keep_quietly(dispatcher: Any) -> None:
    """A kernel whose cache entry cannot be read (damaged, cut short, written by something
    else) is compiled again, and one that cannot be written (a full disk, a folder made
    read-only since) is kept in memory, without a word: the damaged entry is removed, a
    failed save is dropped."""
    cache: Any = getattr(dispatcher, "_cache", None)
    load = getattr(cache, "load_overload", None)
    save = getattr(cache, "save_overload", None)
    if load is None or save is None or getattr(save, "_tabrl_quiet", False):
        return

    def forget() -> None:
        """This kernel's entry in the folder, removed (only its own files)."""
        try:
            index = Path(cache._cache_file._index_path)
            for stale in index.parent.glob(index.name.removesuffix(".nbi") + "*.nb[ic]"):
                stale.unlink(missing_ok=True)
        except (AttributeError, OSError):
            pass

    def load_overload(sig: Any, target_context: Any) -> Any:
        try:
            return load(sig, target_context)
        except Exception:  # noqa: BLE001 - any damage: compile afresh
            forget()
            return None

    def save_overload(sig: Any, data: Any) -> None:
        try:
            save(sig, data)
        except OSError:
            return
        except Exception:  # noqa: BLE001 - a damaged index beside it: start it afresh
            forget()
            try:
                save(sig, data)
            except Exception:  # noqa: BLE001 - then it runs from memory
                return

    save_overload._tabrl_quiet = True  # type: ignore[attr-defined]
    cache.load_overload = load_overload
    cache.save_overload = save_overload


def on_disk(dispatcher: Any) -> bool:
    """Whether ``dispatcher`` (a kernel, cache on) has an entry in this code's folder (its
    first call loads it, in well under a second)."""
    try:
        index = Path(dispatcher._cache._cache_file._index_path)
    except AttributeError:
        return False
    return index.exists() and index.stat().st_size > 0


def _times_path() -> Path | None:
    path = folder()
    return None if path is None else path / "times.json"


def noted_times() -> dict[str, float]:
    """The compile times noted on this machine for this code, by kernel name."""
    path = _times_path()
    try:
        data = json.loads(path.read_text()) if path is not None else {}
    except (OSError, ValueError):
        return {}
    return {str(k): float(v) for k, v in data.items() if isinstance(v, int | float)} \
        if isinstance(data, dict) else {}


def note_time(name: str, seconds: float) -> None:
    """Note a kernel's compile time (best effort: a full disk notes nothing)."""
    path = _times_path()
    if path is None:
        return
    times = noted_times()
    times[name] = round(float(seconds), 2)
    try:
        temporary = path.with_name(f".times-{os.getpid()}.json")
        temporary.write_text(json.dumps(times, sort_keys=True))
        os.replace(temporary, path)
    except OSError:
        pass


def estimate(name: str) -> float:
    """Seconds a kernel's first compile takes here, about: as noted for it, else the
    slowest one noted on this machine, else :data:`FIRST_ESTIMATE`."""
    times = noted_times()
    if name in times:
        return times[name]
    return max(times.values()) if times else FIRST_ESTIMATE
