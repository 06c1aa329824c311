"""``envs.make``: the project's short names, the chapter's old ids, any Discrete gymnasium id."""

from __future__ import annotations

import warnings
from dataclasses import dataclass, field
from typing import Any

import gymnasium as gym
from gymnasium import spaces

WINDY_ID = "tabrl/WindyGridworld-v0"
MAXBIAS_ID = "tabrl/MaximizationBias-v0"
GRIDMAP_ID = "tabrl/GridMap-v0"
RANDOM_WALK_ID = "tabrl/RandomWalk-v0"

#: the maps shipped with envs (envs/maps/NAME.toml), opened by name like any env
MAPS = {
    "dyna-maze": "the Dyna maze 6x9, Figure 8.2: reward 1 at the goal, 0 otherwise",
    "blocking-maze": "the blocking maze, Figure 8.4: the gap in the wall moves after 1000 steps",
    "shortcut-maze": "the shortcut maze, Figure 8.5: a shortcut opens after 3000 steps",
}


@dataclass(frozen=True)
class EnvSpec:
    """A short name: the gymnasium id it makes, fixed kwargs, and a one-line description."""

    gym_id: str
    description: str
    kwargs: dict[str, Any] = field(default_factory=dict)


ENVS: dict[str, EnvSpec] = {
    "frozenlake": EnvSpec("FrozenLake-v1", "FrozenLake 4x4 (slippery unless is_slippery=False)"),
    "frozenlake8x8": EnvSpec("FrozenLake8x8-v1", "FrozenLake 8x8 (slippery unless is_slippery=False)"),
    "cliff": EnvSpec("CliffWalking-v1", "Cliff Walking 4x12, Example 6.6"),
    "cliff-slippery": EnvSpec("CliffWalking-v1", "Cliff Walking, slippery", {"is_slippery": True}),
    "taxi": EnvSpec("Taxi-v4", "Taxi 5x5, 500 states, pick up and drop off a passenger"),
    "windy": EnvSpec(WINDY_ID, "Windy Gridworld 7x10, Example 6.5"),
    "windy-kings": EnvSpec(WINDY_ID, "Windy Gridworld with king's moves, Exercise 6.9",
                           {"king_moves": True}),
    "windy-kings-stay": EnvSpec(WINDY_ID, "king's moves and a ninth action that stays, Exercise 6.9",
                                {"king_moves": True, "stop_action": True}),
    "windy-stochastic": EnvSpec(WINDY_ID, "king's moves and stochastic wind, Exercise 6.10",
                                {"king_moves": True, "stochastic_wind": True}),
    "maxbias": EnvSpec(MAXBIAS_ID, "the maximization-bias MDP, Example 6.7"),
    "random-walk": EnvSpec(RANDOM_WALK_ID, "the random walk A-E of Example 6.2: +1 on the right"),
    "random-walk-19": EnvSpec(RANDOM_WALK_ID, "the 19-state random walk of chapters 7 and 12: "
                              "-1 on the left, +1 on the right",
                              {"n_states": 19, "left_reward": -1.0}),
}

#: ids the chapter uses that gymnasium 1.x removed
RENAMED = {"CliffWalking-v0": "CliffWalking-v1", "Taxi-v3": "Taxi-v4"}


class UnknownEnvError(ValueError):
    """An env name ``envs.make`` cannot make."""


class EnvRenamedWarning(UserWarning):
    """A chapter id that gymnasium no longer has was replaced by its successor."""


def register_ids() -> None:
    """Register the tabrl/ ids with gymnasium (once; done when this module is imported)."""
    entry_points = {WINDY_ID: "envs.windy:WindyGridworldEnv",
                    MAXBIAS_ID: "envs.maxbias:MaximizationBiasEnv",
                    GRIDMAP_ID: "envs.gridmap:GridMapEnv",
                    RANDOM_WALK_ID: "envs.random_walk:RandomWalkEnv"}
    for env_id, entry_point in entry_points.items():
        if env_id not in gym.registry:
            gym.register(id=env_id, entry_point=entry_point)


register_ids()


def available() -> dict[str, str]:
    """The short names with a one-line description each."""
    return {**{name: spec.description for name, spec in ENVS.items()}, **MAPS}


def _valid_names() -> str:
    return ", ".join([*ENVS, *MAPS]) + " (a map scaled K times: dyna-maze-3x), map:PATH " \
        "(a map file), or any registered gymnasium id with Discrete spaces"


def _make_map(name: str, **kwargs: Any) -> gym.Env:
    """A map env from a built-in map's name or ``map:PATH`` (MapError, a ValueError
    naming the file, line and column, for a bad map)."""
    from envs.gridmap import MapError, map_path, read, scaled

    builtin, k = _scaled_name(name)
    target = builtin if builtin is not None else name[len("map:"):]
    if not target:
        raise UnknownEnvError("map: needs a path, as in map:maze.toml")
    world, text = read(target)
    unknown = set(kwargs) - {"render_mode", "scale"}
    if unknown:
        raise UnknownEnvError(f"bad arguments for {name!r}: a map takes its settings from its "
                              f"file (and scale=K), not {', '.join(sorted(unknown))}")
    if "scale" in kwargs:
        if k != 1:
            raise UnknownEnvError(f"bad arguments for {name!r}: its name sets the scale; "
                                  f"drop scale={kwargs['scale']}")
        text_k = str(kwargs.pop("scale")).strip()
        if not text_k.isdigit():
            raise UnknownEnvError(f"bad arguments for {name!r}: scale is a whole number from 1 "
                                  f"to 10, got {text_k!r}")
        k = int(text_k)
    try:
        world = scaled(world, k)
    except MapError as exc:
        raise UnknownEnvError(f"bad arguments for {name!r}: {exc}") from None
    return gym.make(GRIDMAP_ID, map_text=text, source=str(map_path(target)), scale=k,
                    max_episode_steps=world.time_limit, **kwargs)


def _scaled_name(name: str) -> tuple[str | None, int]:
    """A built-in map's name, and the scale its name asks for (``dyna-maze-3x``: 3);
    (None, 1) for ``map:PATH``."""
    import re

    low = name.lower()
    if low in MAPS:
        return low, 1
    match = re.fullmatch(r"(.+)-(\d+)x", low)
    if match and match.group(1) in MAPS:
        return match.group(1), int(match.group(2))
    return None, 1


_TRUE = ("true", "yes", "on", "1")
_FALSE = ("false", "no", "off", "0")
_ARGUMENT_HINTS = {
    "FrozenLake-v1": "map_name takes 4x4 or 8x8, desc rows of S F H G cells of one length "
                     "(desc=SFFF,FHFH,FFFH,HFFG)",
}


def _booleans(name: str, gym_id: str, params: dict[str, Any]) -> dict[str, Any]:
    """The env's boolean arguments read as booleans (true/false, yes/no, on/off, 1/0, any
    case): "no" is a string, and any string is true. Anything else: one line naming it."""
    import inspect

    from gymnasium.envs.registration import load_env_creator

    entry = gym.spec(gym_id).entry_point
    creator: Any = load_env_creator(entry) if isinstance(entry, str) else entry
    try:
        defaults = {k: p.default for k, p in inspect.signature(creator).parameters.items()}
    except (TypeError, ValueError):  # no signature to read: nothing to check
        return params
    out = dict(params)
    if gym_id.startswith("FrozenLake") and isinstance(out.get("desc"), str):
        out["desc"] = [row.strip() for row in out["desc"].split(",")]  # --env-arg desc=SF,HG
    if gym_id.startswith("FrozenLake") and out.get("desc") is not None:
        _check_lake(name, out["desc"])
    for key, value in params.items():
        if not isinstance(defaults.get(key), bool) or isinstance(value, bool):
            continue
        text = str(value).strip().lower()
        if text in _TRUE or text in _FALSE:
            out[key] = text in _TRUE
        else:
            raise UnknownEnvError(f"bad arguments for {name!r}: {key} is true or false (or yes/no, "
                                  f"on/off, 1/0), got {value!r}")
    return out


def _check_lake(name: str, desc: Any) -> None:
    """A lake drawn with ``desc``: rows of one length, of the letters S F H G, a start."""
    hint = _ARGUMENT_HINTS["FrozenLake-v1"]
    rows = [desc] if isinstance(desc, str) else desc
    if not isinstance(rows, list | tuple) or not rows \
            or not all(isinstance(r, str) and r for r in rows):
        raise UnknownEnvError(f"bad arguments for {name!r}: {hint}")
    for i, row in enumerate(rows, 1):
        odd = sorted(set(row) - set("SFHG"))
        if odd:
            raise UnknownEnvError(f"bad arguments for {name!r}: desc row {i} ({row!r}) has "
                                  f"{', '.join(map(repr, odd))}; the lake knows S start, F "
                                  f"frozen, H hole, G goal")
    if len({len(r) for r in rows}) > 1:
        raise UnknownEnvError(f"bad arguments for {name!r}: {hint}")
    if not any("S" in r for r in rows):
        raise UnknownEnvError(f"bad arguments for {name!r}: desc has no start S")


def _check_wrapping(name: str, kwargs: dict[str, Any]) -> None:
    """The arguments gymnasium's make takes for every env: a time limit of at least one
    step, and no window to draw in (tabrl draws the world itself; ``ansi`` is text)."""
    if "max_episode_steps" in kwargs:
        steps = kwargs["max_episode_steps"]
        if isinstance(steps, bool) or not isinstance(steps, int) or steps < 1:
            raise UnknownEnvError(f"bad arguments for {name!r}: max_episode_steps is a whole "
                                  f"number of steps >= 1, got {steps!r}")
    mode = kwargs.get("render_mode")
    if mode is not None and mode != "ansi":
        raise UnknownEnvError(f"bad arguments for {name!r}: render_mode {mode!r} opens a "
                              f"window of its own; tabrl draws the world itself (drop "
                              f"render_mode, or ansi for text)")


def make(name: str, **kwargs: Any) -> gym.Env:
    """Make an env by short name or gymnasium id, wrapped as ``gymnasium.make`` wraps."""
    if not isinstance(name, str) or not name:
        raise UnknownEnvError(f"env name must be a non-empty string; valid: {_valid_names()}")
    _check_wrapping(name, kwargs)
    if _scaled_name(name)[0] is not None or name.startswith("map:"):
        return _make_map(name, **kwargs)
    spec = ENVS.get(name.lower())
    if spec is not None:
        gym_id, params = spec.gym_id, {**spec.kwargs, **kwargs}
    else:
        gym_id, params = name, kwargs
        if name in RENAMED:
            gym_id = RENAMED[name]
            warnings.warn(
                f"{name} is gone from gymnasium {gym.__version__}; using {gym_id}",
                EnvRenamedWarning,
                stacklevel=2,
            )
        elif name not in gym.registry:
            raise UnknownEnvError(f"unknown env {name!r}; valid: {_valid_names()}")
    params = _booleans(name, gym_id, params)
    try:
        env = gym.make(gym_id, **params)
    except TypeError as exc:
        raise UnknownEnvError(f"bad arguments for {name!r}: {exc}") from None
    except gym.error.Error as exc:
        raise UnknownEnvError(f"cannot make {name!r}: {exc}") from None
    except (KeyError, ValueError, IndexError) as exc:  # the env's own checks, or none
        given = ", ".join(f"{k}={v!r}" for k, v in kwargs.items())
        hint = _ARGUMENT_HINTS.get(gym_id, "")
        said = str(exc) if isinstance(exc, ValueError) and str(exc) else repr(exc)
        raise UnknownEnvError(f"bad arguments for {name!r} ({given}): {hint or said}") from None
    if not (
        isinstance(env.observation_space, spaces.Discrete)
        and isinstance(env.action_space, spaces.Discrete)
    ):
        kinds = f"{type(env.observation_space).__name__} observations, " \
                f"{type(env.action_space).__name__} actions"
        env.close()
        raise UnknownEnvError(
            f"{name!r} has {kinds}; tabular methods need Discrete spaces; valid: {_valid_names()}"
        )
    return env
