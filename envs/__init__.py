"""Grid worlds for tabular RL: gymnasium's toy_text envs and the book's own.

``import envs`` (or ``envs.registry``, which makes them) registers
``tabrl/WindyGridworld-v0``, ``tabrl/MaximizationBias-v0``, ``tabrl/RandomWalk-v0`` (Example
6.2's walk; ``n_states``, ``left_reward``, ``right_reward``) and ``tabrl/GridMap-v0`` (a world
from a map file's text: ``envs.make("map:PATH")``).
"""

from __future__ import annotations

from envs.layout import Layout, TaxiGeometry, goal_states, layout
from envs.maxbias import MaximizationBiasEnv
from envs.model import TransitionModel, time_limit_of, transition_model
from envs.random_walk import RandomWalkEnv
from envs.registry import (
    ENVS,
    GRIDMAP_ID,
    MAPS,
    MAXBIAS_ID,
    RANDOM_WALK_ID,
    WINDY_ID,
    EnvRenamedWarning,
    UnknownEnvError,
    available,
    make,
)
from envs.windy import WindyGridworldEnv

__all__ = [
    "ENVS", "GRIDMAP_ID", "MAPS", "MAXBIAS_ID", "WINDY_ID", "EnvRenamedWarning", "Layout",
    "MaximizationBiasEnv", "RANDOM_WALK_ID", "RandomWalkEnv", "TaxiGeometry",
    "TransitionModel", "UnknownEnvError", "WindyGridworldEnv", "available", "goal_states", "layout", "make",
    "time_limit_of", "transition_model",
]
