"""Drawing on a map while the agents learn in it: the app's draw mode, as plain functions.

An edit (a cell painted, a column's wind changed) applies at once to the env of every
agent on the same map, through :meth:`envs.gridmap.GridMapEnv.set_grid`; their tables are
kept, so they must find their way again. No textual here: the app calls these and shows
what they return.
"""

from __future__ import annotations

from dataclasses import replace
from pathlib import Path

from envs.gridmap import GridMapEnv, MapError, as_map, goal_reachable, paint
from tui.lab.files import new_path, replacing, unstamped
from tui.lab.simulation import Lane, Simulation

#: the keys of draw mode and the cell each paints
PAINT_KEYS = {"#": "#", "C": "C", "H": "H", "G": "G", "S": "S", ".": "."}
CELL_NAMES = {"#": "wall", "C": "cliff", "H": "hole", "G": "goal", "S": "start", ".": "open"}
DRAW_HELP = "draw: # wall C cliff H hole G goal S start . open · w/W wind · ^s save map · d done"


def is_map(lane: Lane) -> bool:
    return isinstance(lane.env.unwrapped, GridMapEnv)  # type: ignore[attr-defined]


def map_env(lane: Lane) -> GridMapEnv:
    env = lane.env.unwrapped  # type: ignore[attr-defined]
    if not isinstance(env, GridMapEnv):
        raise MapError(f"{lane.layout.title} is not a map: ctrl+p, 'Edit as map' makes it one")
    return env


def map_lanes(simulation: Simulation, index: int) -> list[Lane]:
    """The lanes on the same map as lane ``index`` (an edit changes all of them)."""
    source = map_env(simulation.lanes[index]).source
    shape = map_env(simulation.lanes[index]).shape
    return [lane for lane in simulation.lanes if is_map(lane)
            and map_env(lane).source == source and map_env(lane).shape == shape]


def _after_edit(simulation: Simulation, index: int) -> str:
    for lane in map_lanes(simulation, index):
        lane.refresh()
    env = simulation.lanes[index].env
    return "" if goal_reachable(env) else "no path reaches a goal now"


def paint_cell(simulation: Simulation, index: int, row: int, col: int, cell: str) -> str:
    """Paint (row, col) on lane ``index``'s map and every other lane on it; returns a
    warning ('' if none). MapError (with the reason) for an edit that is refused."""
    grid = paint(map_env(simulation.lanes[index]).current.grid, row, col, cell)
    for lane in map_lanes(simulation, index):
        map_env(lane).set_grid(grid)
    return _after_edit(simulation, index)


def change_wind(simulation: Simulation, index: int, col: int, delta: int) -> str:
    """Raise (delta 1) or lower (-1) the wind of column ``col``; returns a warning or ''."""
    env = map_env(simulation.lanes[index])
    wind = list(env.current.wind or (0,) * env.shape[1])
    wind[col] = max(0, wind[col] + delta)
    for lane in map_lanes(simulation, index):
        map_env(lane).set_wind(tuple(wind))
    return _after_edit(simulation, index)


def _write(folder: Path, stem: str, text: str) -> Path:
    """``text`` to a new file ``stem-TIMESTAMP.toml`` in ``folder`` (never over another),
    through a temporary name."""
    path = new_path(folder, stem, ".toml")
    with replacing(path, "w", encoding="utf-8") as handle:
        handle.write(text)
    return path


def _stem(source: str) -> str:
    return unstamped(Path(source).stem) or "map"


def save_map(simulation: Simulation, index: int, folder: Path) -> Path:
    """The map as drawn to a new file in ``folder``; the agents on it refer to that file
    from then on (the lab's scenario says ``env = "map:PATH"``), keeping what they learned."""
    env = map_env(simulation.lanes[index])
    world = env.current
    # the grid and wind as they are now, and the timed changes still to come
    path = _write(folder, _stem(env.source),
                  replace(world, changes=env.world.changes[env.phase:]).to_toml())
    name = f"map:{path}"
    lanes = map_lanes(simulation, index)
    old = {lane.spec.env for lane in lanes}
    for lane in lanes:
        map_env(lane).source = str(path)
        lane.spec = replace(lane.spec, env=name)
    if simulation.config.env in old:
        simulation.config = replace(simulation.config, env=name)
    simulation._sync_config()
    return path


def edit_as_map(simulation: Simulation, index: int, folder: Path) -> Path:
    """Lane ``index``'s env written as a map file in ``folder``, and every agent restarted
    on it (the env becomes a map: it can then be drawn on). ValueError for an env that is
    not a plain grid (Taxi, maxbias)."""
    lane = simulation.lanes[index]
    if is_map(lane):
        raise ValueError("this env is a map already: d draws on it")
    world = as_map(lane.env)
    path = _write(folder, _stem(lane.layout.title.lower().replace(" ", "-")), world.to_toml())
    simulation.switch(env=f"map:{path}")
    return path
