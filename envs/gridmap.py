"""Grid worlds written down: a map file's grid as text, one character a cell.

A map is TOML::

    name = "Dyna maze"            # optional: the title shown
    grid = '''
    .......#G
    ..#....#.
    S.#....#.
    ..#......
    .....#...
    .........
    '''
    step-reward = 0.0             # every step (default -1)
    goal-reward = 1.0             # the step into a goal (default: the step reward)

``S`` start (several: a uniform choice), ``G`` goal (terminal), ``#`` wall (cannot be
entered), ``C`` cliff (``cliff-reward``, default -100, then back to the start, as in
CliffWalking), ``H`` hole (terminal, ``hole-reward``, default 0, as in FrozenLake), ``.``
open. Also: ``wind`` (per column, blowing upward, from the column the agent moves from)
with ``stochastic-wind``, ``slip`` (the probability of sliding to either side of the
intended move, as slippery FrozenLake does with 2/3), ``king-moves``, ``stay``,
``time-limit``, and timed changes: ``[[change]]`` tables with ``at-step`` (steps taken
in the env, across episodes) and a new ``grid`` (the blocking and shortcut mazes).

Actions: up, right, down, left (CliffWalking's order), then the king's diagonals, then
stay, as in Windy Gridworld. :class:`GridMapEnv` keeps an exact transition table ``P``, so
value iteration, the optimal overlay and the batch engine work on every map.
"""

from __future__ import annotations

import math
import sys
from dataclasses import dataclass, field, replace
from pathlib import Path
from typing import Any

import gymnasium as gym
import numpy as np
from gymnasium import spaces

from envs.layout import Layout, layout, moves_glyphs
from envs.outcomes import sample_outcome
from envs.windy import action_moves

if sys.version_info >= (3, 11):
    import tomllib
else:  # pragma: no cover - Python 3.10
    import tomli as tomllib

MAP_DIR = Path(__file__).with_name("maps")
#: the maps shipped, opened by name like any env
BUILTIN_MAPS = ("dyna-maze", "blocking-maze", "shortcut-maze")
CELLS = {".": "open", "S": "start", "G": "goal", "#": "wall", "C": "cliff", "H": "hole"}
MAX_REWARD = 1e12
"""the largest reward a map may give, in magnitude: a return of a hundred thousand such
steps, and its square for a variance, stay far from float64's limit"""
KEYS = ("name", "grid", "step-reward", "goal-reward", "cliff-reward", "hole-reward", "wind",
        "stochastic-wind", "slip", "king-moves", "stay", "time-limit", "change")
CHANGE_KEYS = ("at-step", "grid")

Transition = tuple[float, int, float, bool]


class MapError(ValueError):
    """A map that cannot be used; the message is the whole line (file, line, column)."""


@dataclass(frozen=True)
class GridMap:
    """A parsed map: the grid and every rule of its world."""

    grid: tuple[str, ...]
    """one string a row, one character a cell"""
    name: str = "grid map"
    step_reward: float = -1.0
    goal_reward: float = -1.0
    cliff_reward: float = -100.0
    hole_reward: float = 0.0
    wind: tuple[int, ...] = ()
    """per column (empty: no wind)"""
    stochastic_wind: bool = False
    slip: float = 0.0
    king_moves: bool = False
    stay: bool = False
    time_limit: int | None = None
    changes: tuple[tuple[int, tuple[str, ...]], ...] = field(default_factory=tuple)
    """(at-step, grid), in order"""

    @property
    def rows(self) -> int:
        return len(self.grid)

    @property
    def cols(self) -> int:
        return len(self.grid[0])

    def with_grid(self, grid: tuple[str, ...]) -> GridMap:
        return replace(self, grid=grid)

    def to_toml(self) -> str:
        """The map as a map file (every key written)."""
        lines = [f"name = {_quote(self.name)}", "grid = '''", *self.grid, "'''",
                 f"step-reward = {_num(self.step_reward)}",
                 f"goal-reward = {_num(self.goal_reward)}",
                 f"cliff-reward = {_num(self.cliff_reward)}",
                 f"hole-reward = {_num(self.hole_reward)}"]
        if self.wind:
            lines.append(f"wind = [{', '.join(str(w) for w in self.wind)}]")
            lines.append(f"stochastic-wind = {str(self.stochastic_wind).lower()}")
        lines += [f"slip = {_num(self.slip)}", f"king-moves = {str(self.king_moves).lower()}",
                  f"stay = {str(self.stay).lower()}"]
        if self.time_limit is not None:
            lines.append(f"time-limit = {self.time_limit}")
        for at, grid in self.changes:
            lines += ["", "[[change]]", f"at-step = {at}", "grid = '''", *grid, "'''"]
        return "\n".join(lines) + "\n"


def _quote(text: str) -> str:
    import json

    return json.dumps(text, ensure_ascii=False)


def _num(x: float) -> str:
    return repr(float(x))


# -- reading --------------------------------------------------------------------------------
def _grid_lines(text: str) -> list[str]:
    lines = text.split("\n")
    while lines and not lines[0].strip():
        lines.pop(0)
    while lines and not lines[-1].strip():
        lines.pop()
    return [line.strip() for line in lines]


def _line_of(source: str, key: str, after: int = 0) -> int:
    """The 1-based line where ``key =`` is written (for messages; 0 if not found)."""
    for number, line in enumerate(source.split("\n"), 1):
        if number > after and line.strip().startswith((f"{key} ", f"{key}=")):
            return number
    return 0


def _parse_grid(text: Any, name: str, source: str, key_line: int, where: str) -> tuple[str, ...]:
    if not isinstance(text, str):
        raise MapError(f"{name}:{key_line}: {where} must be a multi-line string of cells")
    raw = text.split("\n")
    skip = 0
    while skip < len(raw) and not raw[skip].strip():
        skip += 1
    rows = _grid_lines(text)
    if not rows:
        raise MapError(f"{name}:{key_line}: {where} is empty")
    # TOML drops the newline right after the opening quotes: the rows then start on the
    # next line of the file
    opening = source.split("\n")[key_line - 1].rstrip() if key_line else ""
    first_line = key_line + skip + (1 if opening.endswith(("'''", '"""')) else 0)
    width = len(rows[0])
    for i, row in enumerate(rows):
        line = first_line + i
        for j, ch in enumerate(row):
            if ch not in CELLS:
                raise MapError(f"{name}:{line}:{j + 1}: unknown cell {ch!r}; valid: "
                               + " ".join(f"{c} {k}" for c, k in CELLS.items()))
        if len(row) != width:
            raise MapError(f"{name}:{line}:{min(len(row), width) + 1}: ragged grid: this row "
                           f"has {len(row)} cells, the first has {width}")
    if not any("S" in row for row in rows):
        raise MapError(f"{name}:{key_line}: {where} has no start (S)")
    return tuple(rows)


def parse(text: str, name: str = "map") -> GridMap:
    """A map file's text as a :class:`GridMap`; MapError naming ``name``, the line and the
    column of the first problem."""
    try:
        data = tomllib.loads(text)
    except tomllib.TOMLDecodeError as exc:
        raise MapError(f"{name}: not valid TOML: {exc}") from None
    except RecursionError:  # (thousands of brackets deep: Python's parser gives up)
        raise MapError(f"{name}: not valid TOML here: nested too deep to read") from None
    for key in data:
        if key not in KEYS:
            import difflib

            close = difflib.get_close_matches(key, KEYS, n=1, cutoff=0.6)
            hint = f" (did you mean {close[0]!r}?)" if close else ""
            raise MapError(f"{name}:{_line_of(text, key)}: unknown key {key!r}; valid: "
                           f"{', '.join(KEYS)}{hint}")
    if "grid" not in data:
        raise MapError(f"{name}: no grid: write grid = ''' ... ''' with one character a cell")
    grid = _parse_grid(data["grid"], name, text, _line_of(text, "grid"), "grid")
    cols = len(grid[0])

    def number(key: str, default: float, low: float | None = None,
               high: float | None = None) -> float:
        value = data.get(key, default)
        if isinstance(value, bool) or not isinstance(value, (int, float)) or \
                not math.isfinite(float(value)) or (low is not None and value < low) or \
                (high is not None and value > high):
            span = f" in [{low:g}, {high:g}]" if low is not None and high is not None else ""
            raise MapError(f"{name}:{_line_of(text, key)}: {key} must be a number{span}, "
                           f"got {value!r}")
        return float(value)

    def flag(key: str) -> bool:
        value = data.get(key, False)
        if not isinstance(value, bool):
            raise MapError(f"{name}:{_line_of(text, key)}: {key} must be true or false, "
                           f"got {value!r}")
        return value

    def reward(key: str, default: float) -> float:
        """A reward, bounded so that no table, return or variance of them overflows."""
        return number(key, default, -MAX_REWARD, MAX_REWARD)

    step = reward("step-reward", -1.0)
    wind = data.get("wind", [])
    if not isinstance(wind, list) or not all(
            isinstance(w, int) and not isinstance(w, bool) and w >= 0 for w in wind):
        raise MapError(f"{name}:{_line_of(text, 'wind')}: wind must be a list of whole "
                       f"numbers >= 0, one per column, got {wind!r}")
    if wind and len(wind) != cols:
        raise MapError(f"{name}:{_line_of(text, 'wind')}: wind has {len(wind)} values; the "
                       f"grid has {cols} columns")
    limit = data.get("time-limit")
    if limit is not None and (isinstance(limit, bool) or not isinstance(limit, int) or limit < 1):
        raise MapError(f"{name}:{_line_of(text, 'time-limit')}: time-limit must be a whole "
                       f"number >= 1, got {limit!r}")
    changes = []
    raw_changes = data.get("change", [])
    if not isinstance(raw_changes, list):
        raise MapError(f"{name}: change must be [[change]] tables")
    after = 0
    last_at = -1
    for i, change in enumerate(raw_changes, 1):
        where = f"[[change]] {i}"
        after = _line_of(text, "at-step", after) or after
        if not isinstance(change, dict):
            raise MapError(f"{name}: {where} must be a table")
        for key in change:
            if key not in CHANGE_KEYS:
                raise MapError(f"{name}:{_line_of(text, key, after - 1)}: {where}: unknown key "
                               f"{key!r}; valid: at-step, grid")
        at = change.get("at-step")
        if isinstance(at, bool) or not isinstance(at, int) or at < 1 or at <= last_at:
            raise MapError(f"{name}:{after}: {where}: at-step must be a whole number >= 1, "
                           f"after the change before it, got {at!r}")
        last_at = at
        new = _parse_grid(change.get("grid"), name, text, _line_of(text, "grid", after),
                          f"{where}'s grid")
        if (len(new), len(new[0])) != (len(grid), cols):
            raise MapError(f"{name}:{_line_of(text, 'grid', after)}: {where}'s grid is "
                           f"{len(new)} x {len(new[0])}; the map is {len(grid)} x {cols}")
        changes.append((at, new))
    title = data.get("name", "grid map")
    if not isinstance(title, str) or not title.strip():
        raise MapError(f"{name}:{_line_of(text, 'name')}: name must be a non-empty string")
    return GridMap(
        grid, title.strip(), step, reward("goal-reward", step), reward("cliff-reward", -100.0),
        reward("hole-reward", 0.0), tuple(wind), flag("stochastic-wind"),
        number("slip", 0.0, 0.0, 1.0), flag("king-moves"), flag("stay"), limit, tuple(changes),
    )


MAX_SCALE = 10


def scaled(world: GridMap, k: int) -> GridMap:
    """The map with each cell ``k`` x ``k`` cells (Example 8.4's mazes, 1x to 5x): a wall,
    goal, cliff or hole becomes a block of them, a start one start (its block's top-left
    cell) and open cells; the wind is repeated per column; timed changes alike."""
    if isinstance(k, bool) or not isinstance(k, int) or not 1 <= k <= MAX_SCALE:
        raise MapError(f"scale must be a whole number from 1 to {MAX_SCALE}, got {k!r}")
    if k == 1:
        return world

    def grow(grid: tuple[str, ...]) -> tuple[str, ...]:
        out = []
        for row in grid:
            for i in range(k):
                out.append("".join(("S" if i == 0 else ".") + "." * (k - 1) if c == "S"
                                   else c * k for c in row))
        return tuple(out)

    name = f"{world.name} ({k}x)"
    return replace(world, grid=grow(world.grid), name=name,
                   wind=tuple(w for w in world.wind for _ in range(k)),
                   changes=tuple((at, grow(g)) for at, g in world.changes))


def map_path(name: str) -> Path:
    """The file of a built-in map (``dyna-maze``) or of ``name`` itself."""
    if name in BUILTIN_MAPS:
        return MAP_DIR / f"{name}.toml"
    return Path(name)


def read(path: str | Path) -> tuple[GridMap, str]:
    """The map in ``path`` (or a built-in map's name), and its text."""
    path = map_path(str(path))
    if path.exists() and not path.is_file():  # a folder, or a FIFO that would block for ever
        raise MapError(f"{path}: not a regular file")
    try:
        text = path.read_text(encoding="utf-8-sig")  # (a byte-order mark is read, not parsed)
    except FileNotFoundError:
        raise MapError(f"{path}: no such map file") from None
    except (OSError, UnicodeDecodeError) as exc:
        raise MapError(f"{path}: cannot read it: {exc}") from None
    return parse(text, str(path)), text


# -- the world --------------------------------------------------------------------------------
def transitions(world: GridMap) -> dict[int, dict[int, list[Transition]]]:
    """The exact table P of ``world``'s current grid."""
    rows, cols = world.rows, world.cols
    moves = action_moves(world.king_moves, world.stay)
    cells = "".join(world.grid)
    starts = [i for i, ch in enumerate(cells) if ch == "S"]
    wind = world.wind or (0,) * cols

    def landing(row: int, col: int, d_row: int, d_col: int, blow: int) -> int:
        """Where a move ends: clipped at the edges, blocked by walls (the agent stays)."""
        r = min(max(row + d_row - blow, 0), rows - 1)
        c = min(max(col + d_col, 0), cols - 1)
        if cells[r * cols + c] == "#":
            if blow:  # blown into a wall: the move alone, if that cell is free
                r2 = min(max(row + d_row, 0), rows - 1)
                if cells[r2 * cols + c] != "#":
                    return r2 * cols + c
            return row * cols + col
        return r * cols + c

    def outcomes_of(state: int, action: int) -> list[Transition]:
        kind = cells[state]
        if kind in "GH":  # terminal: absorbing, as our Windy Gridworld's goal
            return [(1.0, state, 0.0, True)]
        row, col = divmod(state, cols)
        intended = moves[action]
        tries: list[tuple[tuple[int, int], float]]
        if world.slip > 0 and intended != (0, 0):
            side = world.slip / 2
            d_row, d_col = intended
            left, right = (-d_col, d_row), (d_col, -d_row)  # a quarter turn either way
            tries = [(left, side), (intended, 1.0 - world.slip), (right, side)]
        else:
            tries = [(intended, 1.0)]
        strength = wind[col]
        winds = [(strength - 1, 1 / 3), (strength, 1 / 3), (strength + 1, 1 / 3)] \
            if world.stochastic_wind and strength > 0 else [(strength, 1.0)]
        merged: dict[tuple[int, float, bool], float] = {}
        for (d_row, d_col), p_move in tries:
            if p_move <= 0:
                continue
            for blow, p_wind in winds:
                nxt = landing(row, col, d_row, d_col, blow)
                target = cells[nxt]
                if target == "C":
                    for s0 in starts:
                        key = (s0, world.cliff_reward, False)
                        merged[key] = merged.get(key, 0.0) + p_move * p_wind / len(starts)
                    continue
                reward = world.goal_reward if target == "G" else \
                    world.hole_reward if target == "H" else world.step_reward
                key = (nxt, reward, target in "GH")
                merged[key] = merged.get(key, 0.0) + p_move * p_wind
        return [(p, nxt, r, done) for (nxt, r, done), p in merged.items()]

    return {s: {a: outcomes_of(s, a) for a in range(len(moves))} for s in range(rows * cols)}


class GridMapEnv(gym.Env[int, int]):
    """The world a map describes (``tabrl/GridMap-v0``; ``envs.make("map:PATH")``).

    ``map_text`` is a map file's text. The env counts its steps across episodes
    (``total_steps``) and applies each ``[[change]]`` when that many have been taken;
    :meth:`set_grid` changes the grid now (the app's draw mode)."""

    metadata = {"render_modes": ["ansi"], "render_fps": 4}

    def __init__(self, map_text: str | None = None, render_mode: str | None = None,
                 source: str = "map", scale: int = 1) -> None:
        if map_text is None:
            map_text = map_path("dyna-maze").read_text(encoding="utf-8")
        self.world = scaled(parse(map_text, source), scale)
        self.source = source
        self.render_mode = render_mode
        self.moves = action_moves(self.world.king_moves, self.world.stay)
        self.shape = (self.world.rows, self.world.cols)
        self.nS = self.world.rows * self.world.cols
        self.nA = len(self.moves)
        self.observation_space = spaces.Discrete(self.nS)  # type: ignore[assignment]
        self.action_space = spaces.Discrete(self.nA)  # type: ignore[assignment]
        self.total_steps = 0
        self.phase = 0
        """how many of the timed changes have been applied"""
        self.grid_text = "\n".join(self.world.grid)
        """the current grid (a drawn edit or a timed change replaces it)"""
        self.wind_text = ",".join(str(w) for w in self.world.wind)
        """the current wind per column ("" for none; the draw mode changes it)"""
        self._build()
        self.s = int(np.flatnonzero(self.initial_state_distrib)[0])
        self.lastaction: int | None = None

    def _build(self) -> None:
        wind = tuple(int(w) for w in self.wind_text.split(",")) if self.wind_text else ()
        world = replace(self.world, grid=tuple(self.grid_text.split("\n")), wind=wind)
        self.current = world
        self.P: dict[int, dict[int, list[Transition]]] = transitions(world)
        self.initial_state_distrib = start_distribution(world.grid)

    def after_restore(self) -> None:
        """Rebuild P from the restored grid (envs.state.restore calls this)."""
        self._build()

    def set_grid(self, grid: tuple[str, ...]) -> None:
        """Another grid from now on (the same size; MapError without a start)."""
        if (len(grid), len(grid[0]) if grid else 0) != self.shape:
            raise MapError(f"the grid must stay {self.shape[0]} x {self.shape[1]}")
        if not any("S" in row for row in grid):
            raise MapError("a map needs a start (S)")
        self.grid_text = "\n".join(grid)
        self._build()

    def set_wind(self, wind: tuple[int, ...]) -> None:
        """Another wind per column from now on (all zero: none)."""
        if wind and len(wind) != self.shape[1]:
            raise MapError(f"the wind needs {self.shape[1]} values, one per column")
        self.wind_text = ",".join(str(int(w)) for w in wind) if any(wind) else ""
        self._build()

    def sync(self) -> None:
        """Apply the timed changes due by ``total_steps`` (the batch engine and train's table
        loop count steps without calling :meth:`step`, then say how many)."""
        self._due()

    def _due(self) -> None:
        changes = self.world.changes
        while self.phase < len(changes) and self.total_steps >= changes[self.phase][0]:
            self.grid_text = "\n".join(changes[self.phase][1])
            self.phase += 1
            self._build()

    def layout(self) -> Layout:
        """Its geometry, as it is now (a timed change redraws it)."""
        world = self.current
        glyphs, names = moves_glyphs(self.moves)
        return Layout(world.name, self.nS, self.nA,
                      world.rows, world.cols, tuple(CELLS[ch] for row in world.grid for ch in row),
                      glyphs, names, self.moves, wind=world.wind or None,
                      stochastic_wind=world.stochastic_wind,
                      slippery=world.slip > 0 or world.stochastic_wind)

    def step(self, action: int) -> tuple[int, float, bool, bool, dict[str, Any]]:
        self._due()
        outcomes = self.P[self.s][int(action)]
        prob, nxt, reward, terminated = outcomes[sample_outcome(outcomes, self.np_random)]
        self.s = int(nxt)
        self.lastaction = int(action)
        self.total_steps += 1
        return self.s, float(reward), bool(terminated), False, {"prob": prob}

    def reset(self, *, seed: int | None = None,
              options: dict[str, Any] | None = None) -> tuple[int, dict[str, Any]]:
        super().reset(seed=seed)
        self._due()
        starts = np.flatnonzero(self.initial_state_distrib)
        self.s = int(starts[0] if len(starts) == 1 else self.np_random.choice(starts))
        self.lastaction = None
        return self.s, {"prob": 1.0}

    def render(self) -> str | None:
        if self.render_mode != "ansi":
            return None
        cols = self.shape[1]
        rows = [list(row) for row in self.current.grid]
        r, c = divmod(self.s, cols)
        rows[r][c] = "x"
        return "\n".join("".join(row) for row in rows) + "\n"


def paint(grid: tuple[str, ...], row: int, col: int, cell: str) -> tuple[str, ...]:
    """``grid`` with cell (row, col) made ``cell`` (one of ``CELLS``); MapError if the grid
    would be left without a start."""
    if cell not in CELLS:
        raise MapError(f"{cell!r} is not a cell; valid: {' '.join(CELLS)}")
    rows = list(grid)
    line = rows[row]
    rows[row] = line[:col] + cell + line[col + 1:]
    if not any("S" in r for r in rows):
        raise MapError("that was the only start: paint another S first")
    return tuple(rows)


def goal_reachable(env: Any) -> bool:
    """Whether some goal can be reached from a start (through the table P, any outcome)."""
    u = env.unwrapped
    return _reaches(u.current.grid, u.P)


def unreachable_goal(env: Any) -> str | None:
    """Why a map has nothing to learn, or None: it has no goal, or no start reaches one in
    its grid now nor after any of its timed changes still to come (every episode would run
    to the step limit). None for any env that is not a map."""
    u = env.unwrapped
    if not isinstance(u, GridMapEnv):
        return None
    grids = [u.current.grid] + [grid for _, grid in u.world.changes[u.phase:]]
    cells = "".join(u.current.grid)
    if "G" not in cells and not any("G" in "".join(grid) for grid in grids):
        return f"{u.world.name} has no goal (a G cell): nothing to learn"
    for grid in grids:
        table = u.P if grid == u.current.grid else transitions(u.current.with_grid(grid))
        if _reaches(grid, table):
            return None
    goal = cells.index("G") if "G" in cells else 0
    cols = u.world.cols
    return (f"the goal at ({goal // cols},{goal % cols}) cannot be reached from S"
            + (", in any of its layers" if len(grids) > 1 else "")
            + ": every episode would run to the step limit")


def _reaches(grid: tuple[str, ...], table: Any) -> bool:
    """Whether some goal of ``grid`` can be reached from one of its starts through
    ``table`` (P: any outcome of positive probability)."""
    cells = "".join(grid)
    frontier = [i for i, ch in enumerate(cells) if ch == "S"]
    seen = set(frontier)
    while frontier:
        s = frontier.pop()
        if cells[s] == "G":
            return True
        if cells[s] == "H":
            continue
        for outcomes in table[s].values():
            for p, nxt, _r, done in outcomes:
                if p > 0 and nxt not in seen:
                    if done and cells[nxt] == "G":
                        return True
                    seen.add(nxt)
                    frontier.append(nxt)
    return False


def start_distribution(grid: tuple[str, ...]) -> np.ndarray:
    """Uniform over the grid's S cells, by state."""
    start = np.array([ch == "S" for ch in "".join(grid)], dtype=float)
    return start / start.sum()


def timed_models(env: Any) -> tuple[tuple[int, dict[int, dict[int, list[Transition]]],
                                          np.ndarray], ...]:
    """A map env's timed changes still to come, as (at-step, P, start distribution), the
    steps absolute. Each changes the grid alone: the wind as it is now stays (as
    :meth:`GridMapEnv.step` applies them)."""
    u = env.unwrapped
    if not isinstance(u, GridMapEnv):
        return ()
    return tuple((at, transitions(u.current.with_grid(grid)), start_distribution(grid))
                 for at, grid in u.world.changes[u.phase:])


def as_map(env: Any) -> GridMap:
    """A grid env as a map (CliffWalking, FrozenLake, Windy Gridworld): the palette's
    "edit as map"; ValueError for an env that is not a plain grid."""
    from envs.limits import time_limit_of

    u = env.unwrapped
    if isinstance(u, GridMapEnv):
        return u.current
    lay = layout(env)
    if not lay.is_grid or lay.taxi is not None:
        raise ValueError(f"{lay.title} is not a plain grid: it cannot be drawn as a map")
    assert lay.rows is not None and lay.cols is not None
    glyph = {"open": ".", "start": "S", "goal": "G", "hole": "H", "cliff": "C", "wall": "#"}
    grid = tuple("".join(glyph[lay.cell_kind(r, c)] for c in range(lay.cols))
                 for r in range(lay.rows))
    step, goal, cliff, hole, slip = -1.0, -1.0, -100.0, 0.0, 0.0
    name = lay.title
    if type(u).__name__ == "FrozenLakeEnv":
        step, goal, hole = 0.0, 1.0, 0.0
        slip = 2 / 3 if lay.slippery else 0.0
    elif type(u).__name__ == "CliffWalkingEnv" and lay.slippery:
        slip = 2 / 3
    king = bool(getattr(u, "king_moves", False))  # (Windy Gridworld's variants)
    stay = bool(getattr(u, "stop_action", False))
    # (FrozenLake's actions come in another order; the map has the usual one)
    return GridMap(grid, name, step, goal, cliff, hole, tuple(lay.wind or ()),
                   lay.stochastic_wind, slip, king, stay, time_limit_of(env))
