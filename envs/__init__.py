"""Grid worlds for tabular RL: gymnasium's toy_text envs and the book's own.

``import envs`` registers ``tabrl/WindyGridworld-v0``, ``tabrl/MaximizationBias-v0`` and
``tabrl/GridMap-v0`` (a world from a map file's text: ``envs.make("map:PATH")``).
"""

from __future__ import annotations

from gymnasium.envs.registration import register
from gymnasium.envs.registration import registry as _gym_registry

from envs.layout import Layout, TaxiGeometry, goal_states, layout
from envs.maxbias import MaximizationBiasEnv
from envs.model import TransitionModel, time_limit_of, transition_model
from envs.registry import (
    ENVS,
    GRIDMAP_ID,
    MAPS,
    MAXBIAS_ID,
    WINDY_ID,
    EnvRenamedWarning,
    UnknownEnvError,
    available,
    make,
)
from envs.windy import WindyGridworldEnv

if WINDY_ID not in _gym_registry:
    register(id=WINDY_ID, entry_point="envs.windy:WindyGridworldEnv")
if MAXBIAS_ID not in _gym_registry:
    register(id=MAXBIAS_ID, entry_point="envs.maxbias:MaximizationBiasEnv")
if GRIDMAP_ID not in _gym_registry:
    register(id=GRIDMAP_ID, entry_point="envs.gridmap:GridMapEnv")

__all__ = [
    "ENVS", "GRIDMAP_ID", "MAPS", "EnvRenamedWarning", "Layout", "MaximizationBiasEnv", "TaxiGeometry",
    "TransitionModel", "UnknownEnvError", "WindyGridworldEnv", "available", "goal_states", "layout", "make",
    "time_limit_of", "transition_model",
]
