"""``transition_model``: an env's dynamics as dense arrays, for planning and batch runs."""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import gymnasium as gym
import numpy as np

from envs.limits import time_limit_of as time_limit_of  # (where the lab looks for it)


@dataclass(frozen=True)
class TransitionModel:
    """Dense dynamics: outcome k of action a in state s happens with ``probs[s, a, k]``,
    leads to ``next_states[s, a, k]`` with ``rewards[s, a, k]`` and ends the episode where
    ``terminals[s, a, k]``. Actions with fewer outcomes are padded with probability 0."""

    probs: np.ndarray
    next_states: np.ndarray
    rewards: np.ndarray
    terminals: np.ndarray
    n_outcomes: np.ndarray
    """(S, A): how many of the K outcome slots are real"""
    start: np.ndarray
    """(S,): the start-state distribution"""
    action_mask: np.ndarray
    """(S, A) bool: the actions valid in each state (all True where the env has no mask)"""
    time_limit: int | None
    """the TimeLimit wrapper's max_episode_steps, or None"""
    exact: bool
    """whether sampling from these arrays reproduces the env's dynamics"""
    reward_std: np.ndarray | None = None
    """(S, A, K): where rewards are Gaussian, their standard deviation (``rewards`` holds
    the means); None where every reward is the number in ``rewards``"""
    note: str = ""
    """what P leaves out, where the env is not fully described by it"""
    changes: tuple[tuple[int, TransitionModel], ...] = ()
    """timed changes still to come (a map's [[change]] tables): after ``at`` steps taken in
    the env (counted across episodes), the dynamics are those of that model"""
    steps_taken: int = 0
    """the env's step count when this model was read (the clock ``changes`` run on)"""

    @property
    def n_states(self) -> int:
        return int(self.probs.shape[0])

    @property
    def n_actions(self) -> int:
        return int(self.probs.shape[1])

    def absorbing_states(self) -> np.ndarray:
        """(S,) bool: states whose every action ends the episode where it stands (maxbias's
        end state): nothing is ever learned there."""
        s = np.arange(self.n_states)[:, None]
        single = self.n_outcomes == 1
        stays = self.next_states[:, :, 0] == s
        return np.asarray((single & stays & self.terminals[:, :, 0]).all(axis=1))


def _inexact_reason(unwrapped: gym.Env) -> str:
    if getattr(unwrapped, "fickle_passenger", False):
        return "the fickle passenger's change of destination is not in P"
    return ""


def _reward_std(unwrapped: gym.Env, shape: tuple[int, int, int]) -> tuple[np.ndarray | None, str]:
    from envs.maxbias import STD_B, B, MaximizationBiasEnv

    if isinstance(unwrapped, MaximizationBiasEnv):
        std = np.zeros(shape)
        std[B, : unwrapped.n_actions_b, 0] = STD_B
        return std, "B's rewards are drawn from N(-0.1, 1): P holds the mean, reward_std the spread"
    return None, ""


def transition_model(env: gym.Env) -> TransitionModel:
    """The dense model of ``env`` built from its ``P`` table; ValueError where it has none.
    For a map with timed changes, the model as it is now, with the changes to come."""
    from dataclasses import replace

    from envs.gridmap import GridMapEnv, timed_models

    unwrapped = env.unwrapped
    model = _model(env, getattr(unwrapped, "P", None))
    if isinstance(unwrapped, GridMapEnv):
        changes = tuple((at, replace(_model(env, table), start=start))
                        for at, table, start in timed_models(env))
        model = replace(model, changes=changes, steps_taken=unwrapped.total_steps)
    return model


def _model(env: gym.Env, table: Any) -> TransitionModel:
    unwrapped = env.unwrapped
    if not isinstance(table, dict):
        name = env.spec.id if env.spec else type(unwrapped).__name__
        raise ValueError(f"{name} has no transition table P; it cannot be planned over")
    n_states = int(unwrapped.observation_space.n)  # type: ignore[attr-defined]
    n_actions = int(unwrapped.action_space.n)  # type: ignore[attr-defined]
    k = max(len(table[s][a]) for s in range(n_states) for a in range(n_actions))
    probs = np.zeros((n_states, n_actions, k))
    next_states = np.zeros((n_states, n_actions, k), dtype=np.int64)
    rewards = np.zeros((n_states, n_actions, k))
    terminals = np.zeros((n_states, n_actions, k), dtype=bool)
    n_outcomes = np.zeros((n_states, n_actions), dtype=np.int64)
    for s in range(n_states):
        for a in range(n_actions):
            outcomes = table[s][a]
            n_outcomes[s, a] = len(outcomes)
            for i, (p, nxt, r, done) in enumerate(outcomes):
                probs[s, a, i] = p
                next_states[s, a, i] = nxt
                rewards[s, a, i] = r
                terminals[s, a, i] = done
            # padding points at the last real outcome, so a sampled index never escapes
            next_states[s, a, len(outcomes):] = next_states[s, a, len(outcomes) - 1]
    start = np.asarray(getattr(unwrapped, "initial_state_distrib", None), dtype=float)
    if start.shape != (n_states,):
        start = np.zeros(n_states)
        start[0] = 1.0
    mask_fn = getattr(unwrapped, "action_mask", None)
    if callable(mask_fn):
        action_mask = np.array([mask_fn(s) for s in range(n_states)], dtype=bool)
    else:
        action_mask = np.ones((n_states, n_actions), dtype=bool)
    note = _inexact_reason(unwrapped)
    reward_std, std_note = _reward_std(unwrapped, probs.shape)
    return TransitionModel(
        probs, next_states, rewards, terminals, n_outcomes, start, action_mask,
        time_limit_of(env), exact=not note, reward_std=reward_std, note=note or std_note,
    )
