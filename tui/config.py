"""What an experiment is made of: the env, the agents and their parameters, the seed.

Shared by the app and the headless commands; building from it validates everything, so a
bad value is reported before any screen is drawn.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any

import agents
from agents.base import TDAgent
from agents.schedules import Schedule, make_schedule
from agents.validation import check_number

DEFAULT_AGENTS = ("q-learning", "sarsa")


@dataclass(frozen=True)
class ExperimentConfig:
    """One experiment: an env and up to four agents with shared hyperparameters."""

    env: str = "cliff"
    """a name envs.make accepts"""
    agents: tuple[str, ...] = DEFAULT_AGENTS
    """agent names, 1 to 4"""
    alpha: float | str = 0.5
    """step size in (0, 1], or 'adaptive' for 1 / (1 + N(s, a))"""
    gamma: float = 1.0
    """discount factor in [0, 1]"""
    epsilon: float = 0.1
    """epsilon-greedy's epsilon in [0, 1] (the start value of its schedule)"""
    exploration: str = "epsilon"
    """epsilon, boltzmann or ucb"""
    temperature: float = 1.0
    """Boltzmann temperature, > 0 (the start value of its schedule)"""
    c: float = 2.0
    """UCB's exploration weight, >= 0"""
    schedule: str = "constant"
    """how epsilon (or the temperature) changes per episode"""
    schedule_min: float = 0.01
    """the floor of a decaying schedule"""
    decay: float = 0.995
    """exponential schedule's factor per episode"""
    rate: float = 0.001
    """linear schedule's decrease per episode"""
    k: float = 100.0
    """step schedule's k in start / (1 + t / k)"""
    n: int = 3
    """n for n-step SARSA"""
    init_value: float = 0.0
    """initial Q values (optimistic when above the returns)"""
    seed: int = 0
    """the one seed everything random is drawn from"""
    env_kwargs: dict[str, Any] = field(default_factory=dict)

    def __post_init__(self) -> None:
        if not 1 <= len(self.agents) <= 4:
            raise ValueError(f"--agent takes 1 to 4 agents, got {len(self.agents)}")
        for name in self.agents:
            agents.resolve_agent_name(name)

    def schedule_for(self) -> Schedule:
        start = self.temperature if self.exploration == "boltzmann" else self.epsilon
        if self.schedule == "constant":
            return make_schedule("constant", start)
        check_number("schedule_min", self.schedule_min, 0.0, None)
        return make_schedule(self.schedule, start, minimum=self.schedule_min, rate=self.rate,
                             decay=self.decay, k=self.k)

    def make_agent(self, name: str, n_states: int, n_actions: int) -> TDAgent:
        return agents.make_agent(
            name, n_states, n_actions, alpha=self.alpha, gamma=self.gamma, epsilon=self.epsilon,
            exploration=self.exploration, temperature=self.temperature, c=self.c,
            schedule=self.schedule_for(), n=self.n, init_value=self.init_value,
        )
