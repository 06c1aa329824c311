"""Lab files: the whole lab saved to one ``.npz`` and resumed exactly; Q-table files.

A lab file is a plain numpy archive (``numpy.load(path, allow_pickle=False)`` reads it):

- ``format``: the format version (an int); ``kind``: ``"lab"``;
- ``scenario``: the experiment as scenario TOML (every agent with all its settings);
- ``state``: JSON text: the app's view, and for each agent where it is: its seed stream,
  its place in the current episode, the env's state and generator, the agent's counters
  and the position of its random stream, its curves' bookkeeping, its settings markers;
- ``agent{i}/{name}``: agent i's arrays: ``Q`` (or ``Q1`` and ``Q2``), ``visit_counts``,
  ``action_counts`` (states x actions), ``returns`` and ``lengths`` (its episode history,
  one point per ``stride`` episodes).

A Q-table file (``tabrl-tui train --save-q``) has ``kind`` ``"q-tables"``, the
``scenario``, ``labels`` (JSON text, one per agent) and ``agent{i}/Q`` (or ``Q1``/``Q2``):
runs x states x actions, every run's final tables.

Loading checks everything before anything is used: a file that fails is reported in one
line (:class:`LabFileError`) and nothing is half-loaded. Writing goes to a temporary name
in the same directory, then a rename.
"""

from __future__ import annotations

import io
import json
import os
import stat
import zipfile
from collections.abc import Iterator, Mapping
from pathlib import Path
from typing import Any

import numpy as np

from agents.records import FIELDS
from tui.lab import scenario
from tui.lab.config import AgentSettings, ExperimentConfig
from tui.lab.files import replacing
from tui.lab.settings import SettingError
from tui.lab.simulation import Simulation

FORMAT = 1
"""the lab file format this version writes, and the newest it reads"""


class LabFileError(ValueError):
    """A lab file that cannot be used; the message is the whole line to show."""


# -- writing ------------------------------------------------------------------------------
def scenario_text(simulation: Simulation, speed: int | None = None) -> str:
    """The lab's experiment as a scenario file (it opens the same agents afresh)."""
    return scenario_of(simulation.current_config(), speed)


def scenario_of(config: ExperimentConfig, speed: int | None = None) -> str:
    """``config`` as a scenario file."""
    draft = scenario.Draft(env_args=dict(config.env_kwargs), agents=list(config.agents))
    for key, value in config.shared.by_key().items():
        draft.set(key, [value], "lab")
    draft.set("env", [config.env], "lab")
    draft.set("seed", config.seed, "lab")
    if speed is not None:
        draft.set("speed", speed, "lab")
    return scenario.dump(draft)


def write_npz(path: Path, arrays: Mapping[str, np.ndarray]) -> None:
    """``arrays`` to ``path`` through a temporary file in the same directory."""
    with replacing(path, "wb") as handle:
        if stat.S_ISCHR(os.fstat(handle.fileno()).st_mode):  # (a device: a zip archive needs
            buffer = io.BytesIO()                           # a file it can seek in)
            np.savez_compressed(buffer, **arrays)  # type: ignore[arg-type]
            handle.write(buffer.getbuffer())
        else:
            np.savez_compressed(handle, **arrays)  # type: ignore[arg-type]


def _text(value: str) -> np.ndarray:
    return np.array(value)


def save(simulation: Simulation, path: str | Path, app: Mapping[str, Any] | None = None) -> Path:
    """The whole lab to ``path`` (``.npz`` added if missing); returns the path written.
    ValueError for a lab with a learner's own agent: its object is the learner's code's
    (a lab file holds arrays and JSON, never a pickle), so it could not resume exactly."""
    mine = [lane.label for lane in simulation.lanes if lane.spec.file is not None]
    if mine:
        raise ValueError(f"a lab with your own agent ({', '.join(mine)}) is not saved: its "
                         f"object is your code's, and a lab file keeps no pickle (its curves: "
                         f"c exports them)")
    path = Path(path)
    if path.suffix != ".npz":
        path = path.with_name(path.name + ".npz")
    arrays: dict[str, np.ndarray] = {
        "format": np.array(FORMAT), "kind": _text("lab"),
        "scenario": _text(scenario_text(simulation, (app or {}).get("speed"))),
    }
    values, lab_arrays = simulation.state()
    for i, lane_arrays in enumerate(lab_arrays):
        for name, array in lane_arrays.items():
            arrays[f"agent{i}/{name}"] = array
    arrays["state"] = _text(json.dumps({"app": dict(app or {}), **values}))
    write_npz(path, arrays)
    return path


# -- reading ------------------------------------------------------------------------------
#: the most one text entry (the scenario, the state, the labels) may hold
MAX_TEXT = 64 * 2**20


class Archive(Mapping[str, np.ndarray]):
    """An npz file's entries, each read when asked for and not before: its header (shape
    and type) is checked first, so an entry of the wrong shape, or larger than the machine
    can hold, is refused before a byte of it is inflated (an archive of a few megabytes can
    hold an entry of gigabytes of zeros); entries nobody asks for are never read. Never
    unpickles. A LabFileError names the file and the entry."""

    def __init__(self, path: Path, name: str) -> None:
        self.name = name
        try:
            self._zip = zipfile.ZipFile(path)
            self._members = {info.filename.removesuffix(".npy"): info
                             for info in self._zip.infolist() if info.filename.endswith(".npy")}
        except (zipfile.BadZipFile, OSError, ValueError, EOFError):
            raise LabFileError(f"--load: {name}: not a tabrl lab or Q-table file (those are "
                               f".npz archives saved by ctrl+s or train --save-q)") from None

    def close(self) -> None:
        self._zip.close()

    def __enter__(self) -> Archive:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()

    def __iter__(self) -> Iterator[str]:
        return iter(self._members)

    def __len__(self) -> int:
        return len(self._members)

    def __contains__(self, key: object) -> bool:
        return key in self._members

    def header(self, key: str) -> tuple[tuple[int, ...], np.dtype[Any]]:
        """The entry's shape and type, from its header alone."""
        try:
            with self._zip.open(self._members[key]) as handle:
                version = np.lib.format.read_magic(handle)
                if version == (1, 0):
                    shape, _, dtype = np.lib.format.read_array_header_1_0(handle)
                else:
                    shape, _, dtype = np.lib.format.read_array_header_2_0(handle)
        except KeyError:
            raise
        except (ValueError, OSError, EOFError, zipfile.BadZipFile) as exc:
            raise LabFileError(f"{self.name}: {key} is not a readable array ({exc})") from None
        return tuple(int(x) for x in shape), dtype

    def get_checked(self, key: str, shape: tuple[int | None, ...] | None = None, *,
                    numeric: bool = True) -> np.ndarray:
        """The entry, once its header says it is of ``shape`` (None: any size in that
        place) and numeric (or text, with ``numeric`` False), and fits in memory."""
        found, dtype = self.header(key)
        if numeric and (dtype.kind not in "biuf" or dtype.hasobject):
            raise LabFileError(f"{self.name}: {key} holds {dtype} values, not numbers")
        if not numeric and dtype.kind != "U":
            raise LabFileError(f"{self.name}: {key!r} must be text")
        if shape is not None and (len(found) != len(shape) or any(
                want is not None and want != got for want, got in zip(shape, found, strict=True))):
            wanted = " x ".join("any" if w is None else str(w) for w in shape) or "a scalar"
            raise LabFileError(f"{self.name}: {key} has shape {found}, expected {wanted}")
        size = int(np.prod(found, dtype=np.float64)) * dtype.itemsize
        limit = MAX_TEXT if not numeric else _memory_limit()
        if size > limit:
            raise LabFileError(f"{self.name}: {key} would take {size / 1e9:,.1f} GB to read, "
                               f"more than this machine can spare ({limit / 1e9:,.1f} GB)")
        try:
            with self._zip.open(self._members[key]) as handle:
                return np.lib.format.read_array(handle, allow_pickle=False)
        except (ValueError, OSError, EOFError, zipfile.BadZipFile) as exc:
            raise LabFileError(f"{self.name}: {key} is not a readable array "
                               f"({str(exc) or type(exc).__name__})") from None
        except MemoryError:
            raise LabFileError(f"{self.name}: {key} does not fit in memory") from None

    def __getitem__(self, key: str) -> np.ndarray:
        return self.get_checked(key, numeric=self.header(key)[1].kind != "U")


def _memory_limit() -> int:
    """The most one entry may take: half the memory available now (Linux), else 4 GB."""
    try:
        with open("/proc/meminfo", encoding="ascii") as info:
            for line in info:
                if line.startswith("MemAvailable:"):
                    return int(line.split()[1]) * 1024 // 2
    except (OSError, ValueError, IndexError):
        pass
    return 4 * 2**30


def open_archive(path: str | Path) -> Archive:
    """The npz file at ``path``, its entries unread (LabFileError if it is not one)."""
    name = str(path)
    if not name.strip():
        raise LabFileError("--load needs a file name (got an empty one)")
    path = Path(path)
    if not path.exists():
        raise LabFileError(f"--load: {name}: no such file")
    if path.is_dir():
        raise LabFileError(f"--load: {name} is a directory")
    if not path.is_file():
        raise LabFileError(f"--load: {name} is not a regular file")  # (a FIFO would block)
    return Archive(path, name)


def read(path: str | Path) -> dict[str, np.ndarray]:
    """Every array of an npz file, read without unpickling, each checked for size before
    it is read; LabFileError if it is not one."""
    with open_archive(path) as archive:
        return {key: archive[key] for key in archive}


def _scalar_text(arrays: Mapping[str, np.ndarray], key: str, name: str) -> str:
    if key not in arrays:
        raise LabFileError(f"{name}: not a tabrl lab file: no {key!r} in it")
    if isinstance(arrays, Archive):
        value = arrays.get_checked(key, (), numeric=False)
    else:
        value = arrays[key]
    if value.shape != () or value.dtype.kind != "U":
        raise LabFileError(f"{name}: {key!r} must be text")
    return str(value)


def config_from_scenario(text: str, name: str) -> ExperimentConfig:
    """The scenario in a lab file, checked as a scenario file is."""
    try:
        data = scenario.parse_toml(text, f"{name}: its scenario")
        draft = scenario.from_mapping(data, f"{name}: its scenario", trusted=False)
        keys = scenario.STUDY_KEYS
        for key in keys:
            if len(draft.get(key)) != 1:
                raise LabFileError(f"{name}: its scenario lists several values of {key}")
        shared = {key: draft.get(key)[0] for key in keys if key != "env"}
        return ExperimentConfig(env=draft.get("env")[0], agents=tuple(draft.agents or ()),
                                shared=AgentSettings.from_keys(shared), seed=draft.get("seed"),
                                env_kwargs=dict(draft.env_args))
    except scenario.UntrustedFile as exc:  # (nothing of that file was read, nor run)
        raise LabFileError(f"{name}: {exc}") from None
    except scenario.ScenarioError as exc:
        raise LabFileError(str(exc)) from None
    except SettingError as exc:
        raise LabFileError(f"{name}: its scenario: {exc}") from None


def _header(arrays: Mapping[str, np.ndarray], name: str) -> str:
    if "format" not in arrays or arrays["format"].shape != () \
            or arrays["format"].dtype.kind not in "iu":
        raise LabFileError(f"{name}: not a tabrl lab file: no format version in it")
    version = int(arrays["format"])
    if version > FORMAT:
        raise LabFileError(f"{name}: lab file format {version} is newer than this tabrl reads "
                           f"({FORMAT}): upgrade tabrl")
    if version < 1:
        raise LabFileError(f"{name}: bad lab file format {version}")
    return _scalar_text(arrays, "kind", name)


def _simulation(config: ExperimentConfig, name: str) -> Simulation:
    try:
        return Simulation(config)
    except (ValueError, TypeError) as exc:
        raise LabFileError(f"{name}: its scenario's env cannot be made: {exc}") from None


def load(path: str | Path, run: int | None = None) -> tuple[Simulation, dict[str, Any]]:
    """A lab from a lab file (exactly as saved), or a Q-table file's run ``run`` (default
    0) as a fresh lab on those tables; and the app's saved view ({} for a Q-table file).
    Only the entries a lab has are read, each checked for its shape before it is."""
    name = str(path)
    with open_archive(path) as arrays:
        kind = _header(arrays, name)
        config = config_from_scenario(_scalar_text(arrays, "scenario", name), name)
        if kind == "q-tables":
            return _load_q(arrays, config, name, 0 if run is None else run), {}
        if kind != "lab":
            raise LabFileError(f"{name}: unknown kind {kind!r} (lab or q-tables)")
        if run is not None:
            raise LabFileError(f"--run: {name} is a lab file; --run picks a run of a Q-table "
                               f"file (tabrl-tui train --save-q)")
        try:
            state = json.loads(_scalar_text(arrays, "state", name))
            lanes = state["lanes"]
            app = dict(state.get("app", {}))
        except (json.JSONDecodeError, KeyError, TypeError, ValueError, RecursionError) as exc:
            raise LabFileError(f"{name}: its state is not readable: "
                               f"{exc if not isinstance(exc, RecursionError) else 'too deep'}"
                               ) from None
        simulation = _simulation(config, name)
        if not isinstance(lanes, list) or len(lanes) != len(simulation.lanes):
            raise LabFileError(f"{name}: its state has "
                               f"{len(lanes) if isinstance(lanes, list) else 0} agents, its "
                               f"scenario {len(simulation.lanes)}")
        for i, (lane, saved) in enumerate(zip(simulation.lanes, lanes, strict=True)):
            written = saved.get("algorithm") if isinstance(saved, dict) else None
            if written is not None and written != lane.spec.algorithm:
                raise LabFileError(f"{name}: agent {i + 1}: its scenario says {lane.spec.algorithm}"
                                   f", its tables were learned by {written}: the file was "
                                   f"edited (open the scenario afresh: --scenario)")
        lane_arrays = [_lane_arrays(arrays, i, lane) for i, lane in enumerate(simulation.lanes)]
        try:
            simulation.restore(state, lane_arrays)
        except ValueError as exc:
            raise LabFileError(f"{name}: {exc}") from None
        return simulation, app


def _lane_arrays(arrays: Archive, i: int, lane: Any) -> dict[str, np.ndarray]:
    """Lane ``i``'s entries: its agent's tables (states x actions each) and its history
    (one column each), nothing else of the file."""
    from tui.lab.simulation import MAX_HISTORY

    shape = (lane.agent.n_states, lane.agent.n_actions)
    out = {}
    for key in lane.agent.tables():
        if f"agent{i}/{key}" in arrays:
            out[key] = arrays.get_checked(f"agent{i}/{key}", shape)
    for key in FIELDS:
        if f"agent{i}/{key}" in arrays:
            column = arrays.get_checked(f"agent{i}/{key}", (None,))
            if column.size > MAX_HISTORY:
                raise LabFileError(f"{arrays.name}: agent{i}/{key} holds {column.size:,} "
                                   f"points, more than a lab keeps ({MAX_HISTORY:,})")
            out[key] = column
    return out


# -- Q tables from train ---------------------------------------------------------------------
def save_q(path: str | Path, scenario_toml: str, labels: list[str],
           tables: list[dict[str, np.ndarray]]) -> Path:
    """Every run's final tables of each agent (``tables[i]``: name -> runs x S x A)."""
    path = Path(path)
    arrays: dict[str, np.ndarray] = {"format": np.array(FORMAT), "kind": _text("q-tables"),
                                     "scenario": _text(scenario_toml),
                                     "labels": _text(json.dumps(labels))}
    for i, named in enumerate(tables):
        for table, array in named.items():
            arrays[f"agent{i}/{table}"] = np.asarray(array)
    write_npz(path, arrays)
    return path


def _load_q(arrays: Archive, config: ExperimentConfig, name: str,
            run: int) -> Simulation:
    simulation = _simulation(config, name)
    for i, lane in enumerate(simulation.lanes):
        own = lane.agent.tables()
        wanted = [key for key in own if key not in ("visit_counts", "action_counts")]
        found = {}
        for key in wanted:
            entry = f"agent{i}/{key}"
            if entry not in arrays:
                raise LabFileError(f"{name}: no {entry} for agent {i + 1} ({lane.label})")
            shape = (lane.agent.n_states, lane.agent.n_actions)
            stored, dtype = arrays.header(entry)
            if len(stored) != 3 or stored[1:] != shape:
                raise LabFileError(f"{name}: {entry} has shape {stored}, "
                                   f"expected runs x {shape[0]} x {shape[1]}")
            if dtype.kind not in "biuf" or dtype.hasobject:
                raise LabFileError(f"{name}: {entry} holds {dtype} values, not numbers")
            if not 0 <= run < stored[0]:
                raise LabFileError(f"--run: {run} is not a run of {name}: it holds runs 0 to "
                                   f"{stored[0] - 1}")
            table = np.asarray(arrays.get_checked(entry, (None, *shape))[run], dtype=float)
            if not np.isfinite(table).all():
                raise LabFileError(f"{name}: {entry} holds NaN or infinity in run {run}")
            found[key] = table
        for key, array in found.items():
            own[key][...] = array
    return simulation
