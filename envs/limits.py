"""An env's time limit, read through its wrappers."""

from __future__ import annotations

import gymnasium as gym


def time_limit_of(env: gym.Env) -> int | None:
    """The max_episode_steps of the innermost TimeLimit wrapper, or None."""
    current: object = env
    while isinstance(current, gym.Wrapper):
        if isinstance(current, gym.wrappers.TimeLimit):
            return int(current._max_episode_steps)
        current = current.env
    return None
