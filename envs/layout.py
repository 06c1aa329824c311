"""``layout``: the one place that knows each env's geometry, for any renderer.

Rows and columns, where each state sits, what kind each cell is, a glyph per action in the
env's own action order, Windy Gridworld's wind, Taxi's walls, depots and state decoding.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any

import gymnasium as gym
import numpy as np

# cell kinds
OPEN, START, GOAL, HOLE, CLIFF, DEPOT, WALL = (
    "open", "start", "goal", "hole", "cliff", "depot", "wall")

ARROWS = {(-1, 0): "↑", (0, 1): "→", (1, 0): "↓", (0, -1): "←",
          (-1, 1): "↗", (1, 1): "↘", (1, -1): "↙", (-1, -1): "↖", (0, 0): "·"}
NAMES = {(-1, 0): "up", (0, 1): "right", (1, 0): "down", (0, -1): "left",
         (-1, 1): "up-right", (1, 1): "down-right", (1, -1): "down-left",
         (-1, -1): "up-left", (0, 0): "stay"}

FROZENLAKE_MOVES = ((0, -1), (1, 0), (0, 1), (-1, 0))  # left, down, right, up
CLIFF_MOVES = ((-1, 0), (0, 1), (1, 0), (0, -1))  # up, right, down, left
TAXI_MOVES = ((1, 0), (-1, 0), (0, 1), (0, -1))  # south, north, east, west (then pickup, dropoff)
TAXI_DEPOTS = "RGYB"
PASSENGER_IN_TAXI = 4


@dataclass(frozen=True)
class TaxiGeometry:
    """Taxi's 5x5 map: depots, the walls between cells, and how states decode."""

    depots: tuple[tuple[int, int], ...]
    """(row, col) of R, G, Y, B"""
    walls_east: frozenset[tuple[int, int]]
    """cells with a wall on their east side"""

    @staticmethod
    def decode(state: int) -> tuple[int, int, int, int]:
        """(taxi row, taxi col, passenger location 0-3 or 4 = in taxi, destination 0-3)."""
        state, dest = divmod(state, 4)
        state, passenger = divmod(state, 5)
        row, col = divmod(state, 5)
        return row, col, passenger, dest

    @staticmethod
    def encode(row: int, col: int, passenger: int, dest: int) -> int:
        return ((row * 5 + col) * 5 + passenger) * 4 + dest

    @staticmethod
    def carrying(passenger: int) -> bool:
        """Whether the passenger location ``passenger`` means: in the taxi."""
        return passenger == PASSENGER_IN_TAXI

    @staticmethod
    def depot_letter(depot: int) -> str:
        return TAXI_DEPOTS[depot]

    def where(self, passenger: int) -> str:
        """The passenger's place in words: "in the taxi" or "at R"."""
        return "in the taxi" if self.carrying(passenger) else f"at {TAXI_DEPOTS[passenger]}"


@dataclass(frozen=True)
class Layout:
    """Geometry of one env. Grid envs have ``rows``/``cols``; others (maxbias) have None."""

    title: str
    n_states: int
    n_actions: int
    rows: int | None
    cols: int | None
    cells: tuple[str, ...]
    """kind of each grid cell, row-major (empty for non-grid envs)"""
    action_glyphs: tuple[str, ...]
    """a short glyph per action, in the env's own action order"""
    action_names: tuple[str, ...]
    action_moves: tuple[tuple[int, int] | None, ...]
    """(d_row, d_col) each action intends, None for non-moves (pickup, dropoff)"""
    wind: tuple[int, ...] | None = None
    stochastic_wind: bool = False
    taxi: TaxiGeometry | None = None
    state_names: tuple[str, ...] = field(default_factory=tuple)
    """names of states for non-grid envs"""
    slippery: bool = False
    """whether the actual move may differ from the intended one"""
    state_actions: tuple[tuple[str, ...], ...] = ()
    """per state, the name of each action there where they differ by state (maxbias: left
    and right in A, b1..bN in B); empty: every state names them by their glyphs"""

    def action_label(self, state: int, action: int) -> str:
        """``action`` as it is named in ``state`` (its glyph where states do not differ)."""
        if state < len(self.state_actions) and action < len(self.state_actions[state]):
            return self.state_actions[state][action]
        return self.action_glyphs[action] if action < len(self.action_glyphs) else str(action)

    @property
    def is_grid(self) -> bool:
        return self.rows is not None and self.cols is not None

    def position(self, state: int) -> tuple[int, int] | None:
        """(row, col) of ``state``, or None for non-grid envs."""
        if self.cols is None:
            return None
        if self.taxi is not None:
            row, col, _, _ = self.taxi.decode(state)
            return row, col
        return divmod(int(state), self.cols)

    def cell_kind(self, row: int, col: int) -> str:
        assert self.cols is not None
        return self.cells[row * self.cols + col]

    def actual_move(self, state: int, next_state: int) -> str:
        """The glyph of the move from ``state`` to ``next_state`` ('·' for none, '?' if unknown)."""
        a, b = self.position(state), self.position(next_state)
        if a is None or b is None:
            return "?"
        delta = (int(np.sign(b[0] - a[0])), int(np.sign(b[1] - a[1])))
        if abs(b[0] - a[0]) > 1 or abs(b[1] - a[1]) > 1:
            return "⤳"  # a jump: the cliff sent the agent back to start, or strong wind
        return ARROWS.get(delta, "?")

    def slice_caption(self, passenger: int, dest: int) -> str:
        """Taxi: which slice of the states one grid shows (one passenger place, one
        destination); '' for other envs."""
        if self.taxi is None or self.rows is None or self.cols is None:
            return ""
        return (f"passenger {self.taxi.where(passenger)} → {TAXI_DEPOTS[dest]}"
                f" · {self.rows * self.cols} of {self.n_states} states")

    @property
    def other_actions(self) -> tuple[int, ...]:
        """The actions that are not moves (Taxi's pickup and dropoff), in action order."""
        return tuple(a for a, move in enumerate(self.action_moves) if move is None)

    def states_at(self, row: int, col: int, passenger: int = 0, dest: int = 0) -> int:
        """The state at (row, col); for Taxi, in the slice (passenger, dest)."""
        if self.taxi is not None:
            return self.taxi.encode(row, col, passenger, dest)
        assert self.cols is not None
        return row * self.cols + col


def moves_glyphs(moves: tuple[tuple[int, int], ...]) -> tuple[tuple[str, ...], tuple[str, ...]]:
    return tuple(ARROWS[m] for m in moves), tuple(NAMES[m] for m in moves)


def _stochastic(u: object) -> bool:
    """Whether any action of the toy_text-style env ``u`` has more than one outcome."""
    table = getattr(u, "P", {})
    return any(len(outcomes) > 1 for row in table.values() for outcomes in row.values())


def layout(env: gym.Env) -> Layout:
    """The geometry of ``env`` (any Discrete env; unknown ones get a plain state list): our
    worlds answer for themselves (their ``layout()``), gymnasium's toy_text worlds through
    :data:`TOY_TEXT`, one function each (their classes are not ours to give a method)."""
    u = env.unwrapped
    own = getattr(u, "layout", None)
    if callable(own):
        return own()
    of = TOY_TEXT.get(f"{type(u).__module__}.{type(u).__name__}")
    if of is not None:
        return of(u)
    n_states = int(u.observation_space.n)  # type: ignore[attr-defined]
    n_actions = int(u.action_space.n)  # type: ignore[attr-defined]
    title = env.spec.id if env.spec else type(u).__name__
    return Layout(title, n_states, n_actions, None, None, (),
                  tuple(str(a) for a in range(n_actions)), tuple(f"a{a}" for a in range(n_actions)),
                  (None,) * n_actions, state_names=tuple(str(s) for s in range(n_states)))


def _sizes(u: Any) -> tuple[int, int]:
    return int(u.observation_space.n), int(u.action_space.n)


def _frozen_lake(u: Any) -> Layout:
    desc = np.asarray(u.desc).astype(str)
    rows, cols = desc.shape
    kinds = {"S": START, "G": GOAL, "H": HOLE, "F": OPEN}
    glyphs, names = moves_glyphs(FROZENLAKE_MOVES)
    return Layout(f"FrozenLake {rows}x{cols}", *_sizes(u), rows, cols,
                  tuple(kinds[c] for c in desc.ravel()), glyphs, names, FROZENLAKE_MOVES,
                  slippery=_stochastic(u))


def _cliff_walking(u: Any) -> Layout:
    rows, cols = u.shape
    cells = [OPEN] * (rows * cols)
    for c in range(1, cols - 1):
        cells[(rows - 1) * cols + c] = CLIFF
    cells[(rows - 1) * cols] = START
    cells[rows * cols - 1] = GOAL
    glyphs, names = moves_glyphs(CLIFF_MOVES)
    return Layout("Cliff Walking", *_sizes(u), rows, cols, tuple(cells), glyphs, names,
                  CLIFF_MOVES, slippery=_stochastic(u))


def _taxi(u: Any) -> Layout:
    desc = np.asarray(u.desc).astype(str)
    walls = frozenset((r, c) for r in range(5) for c in range(4) if desc[r + 1, 2 * c + 2] == "|")
    depots = tuple((int(r), int(c)) for r, c in u.locs)
    cells = [OPEN] * 25
    for r, c in depots:
        cells[r * 5 + c] = DEPOT
    glyphs = moves_glyphs(TAXI_MOVES)[0] + ("P", "D")
    names = ("south", "north", "east", "west", "pickup", "dropoff")
    return Layout("Taxi", *_sizes(u), 5, 5, tuple(cells), glyphs, names,
                  TAXI_MOVES + (None, None), taxi=TaxiGeometry(depots, walls),
                  slippery=_stochastic(u))


#: gymnasium's toy_text worlds, by their class's module and name: the layout of each
TOY_TEXT = {
    "gymnasium.envs.toy_text.frozen_lake.FrozenLakeEnv": _frozen_lake,
    "gymnasium.envs.toy_text.cliffwalking.CliffWalkingEnv": _cliff_walking,
    "gymnasium.envs.toy_text.taxi.TaxiEnv": _taxi,
}


def goal_states(env: gym.Env) -> np.ndarray | None:
    """Which states count as reaching the goal (bool per state), or None where the env has
    no goal (maxbias, unknown envs). Taxi's goal: the passenger delivered."""
    lay = layout(env)
    if lay.taxi is not None:
        goal = np.zeros(lay.n_states, dtype=bool)
        for s in range(lay.n_states):
            _, _, passenger, dest = lay.taxi.decode(s)
            goal[s] = passenger == dest
        return goal
    if not lay.is_grid or GOAL not in lay.cells:
        return None
    return np.array([kind == GOAL for kind in lay.cells], dtype=bool)
