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

import json
import sys
import zipfile
from collections.abc import Mapping
from pathlib import Path
from typing import Any

import numpy as np

from tui.lab import scenario
from tui.lab.config import AgentSettings, ExperimentConfig
from tui.lab.files import replacing
from tui.lab.settings import SettingError
from tui.lab.simulation import Simulation

if sys.version_info >= (3, 11):
    import tomllib
else:  # pragma: no cover - Python 3.10
    import tomli as tomllib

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
def read(path: str | Path) -> dict[str, np.ndarray]:
    """Every array of an npz file, read without unpickling; LabFileError if it is not one."""
    path = Path(path)
    name = str(path)
    if not path.exists():
        raise LabFileError(f"--load: {name}: no such file")
    if path.is_dir():
        raise LabFileError(f"--load: {name} is a directory")
    if not path.is_file():
        raise LabFileError(f"--load: {name} is not a regular file")  # (a FIFO would block)
    try:
        data = np.load(path, allow_pickle=False)
        if not hasattr(data, "files"):  # a bare .npy array: not ours either
            raise ValueError("a single array")
        with data:
            return {key: data[key] for key in data.files}
    except (zipfile.BadZipFile, EOFError, OSError, ValueError, KeyError):
        # (numpy's own message for a file it cannot read advises unpickling it: never)
        raise LabFileError(f"--load: {name}: not a tabrl lab or Q-table file "
                           f"(those are .npz archives saved by ctrl+s or train --save-q)") from None


def _scalar_text(arrays: Mapping[str, np.ndarray], key: str, name: str) -> str:
    if key not in arrays:
        raise LabFileError(f"{name}: not a tabrl lab file: no {key!r} in it")
    value = arrays[key]
    if value.shape != () or value.dtype.kind != "U":
        raise LabFileError(f"{name}: {key!r} must be text")
    return str(value)


def config_from_scenario(text: str, name: str) -> ExperimentConfig:
    """The scenario in a lab file, checked as a scenario file is."""
    try:
        draft = scenario.from_mapping(tomllib.loads(text), f"{name}: its scenario")
        keys = scenario.STUDY_KEYS
        for key in keys:
            if len(draft.get(key)) != 1:
                raise LabFileError(f"{name}: its scenario lists several values of {key}")
        shared = {key: draft.get(key)[0] for key in keys if key != "env"}
        return ExperimentConfig(env=draft.get("env")[0], agents=tuple(draft.agents or ()),
                                shared=AgentSettings.from_keys(shared), seed=draft.get("seed"),
                                env_kwargs=dict(draft.env_args))
    except tomllib.TOMLDecodeError as exc:
        raise LabFileError(f"{name}: its scenario is not valid TOML: {exc}") from None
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
    0) as a fresh lab on those tables; and the app's saved view ({} for a Q-table file)."""
    name = str(path)
    arrays = read(path)
    kind = _header(arrays, name)
    config = config_from_scenario(_scalar_text(arrays, "scenario", name), name)
    if kind == "q-tables":
        return _load_q(arrays, config, name, 0 if run is None else run), {}
    if kind != "lab":
        raise LabFileError(f"{name}: unknown kind {kind!r} (lab or q-tables)")
    if run is not None:
        raise LabFileError(f"--run: {name} is a lab file; --run picks a run of a Q-table file "
                           f"(tabrl-tui train --save-q)")
    try:
        state = json.loads(_scalar_text(arrays, "state", name))
        lanes = state["lanes"]
        app = dict(state.get("app", {}))
    except (json.JSONDecodeError, KeyError, TypeError, ValueError) as exc:
        raise LabFileError(f"{name}: its state is not readable: {exc}") from None
    simulation = _simulation(config, name)
    if not isinstance(lanes, list) or len(lanes) != len(simulation.lanes):
        raise LabFileError(f"{name}: its state has {len(lanes) if isinstance(lanes, list) else 0}"
                           f" agents, its scenario {len(simulation.lanes)}")
    lane_arrays = [{key.split("/", 1)[1]: array for key, array in arrays.items()
                    if key.startswith(f"agent{i}/")} for i in range(len(lanes))]
    try:
        simulation.restore(state, lane_arrays)
    except ValueError as exc:
        raise LabFileError(f"{name}: {exc}") from None
    return simulation, app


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


def _load_q(arrays: Mapping[str, np.ndarray], config: ExperimentConfig, name: str,
            run: int) -> Simulation:
    simulation = _simulation(config, name)
    for i, lane in enumerate(simulation.lanes):
        own = lane.agent.tables()
        wanted = [key for key in own if key not in ("visit_counts", "action_counts")]
        found = {}
        for key in wanted:
            stored = arrays.get(f"agent{i}/{key}")
            if stored is None:
                raise LabFileError(f"{name}: no agent{i}/{key} for agent {i + 1} ({lane.label})")
            shape = (lane.agent.n_states, lane.agent.n_actions)
            if stored.ndim != 3 or stored.shape[1:] != shape:
                raise LabFileError(f"{name}: agent{i}/{key} has shape {stored.shape}, "
                                   f"expected runs x {shape[0]} x {shape[1]}")
            if not 0 <= run < stored.shape[0]:
                raise LabFileError(f"--run: {run} is not a run of {name}: it holds runs 0 to "
                                   f"{stored.shape[0] - 1}")
            found[key] = stored[run]
        for key, array in found.items():
            own[key][...] = array
    return simulation
