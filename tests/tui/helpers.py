"""Building the app for tests: seeded, paused, no measured-speed readout."""

from __future__ import annotations

from tui.app import TabrlApp
from tui.config import ExperimentConfig
from tui.simulation import Simulation


def make_app(env: str = "cliff", agents: tuple[str, ...] = ("q-learning", "sarsa"),
             seed: int = 0, **params: object) -> TabrlApp:
    config = ExperimentConfig(env=env, agents=agents, seed=seed, **params)  # type: ignore[arg-type]
    return TabrlApp(Simulation(config), paused=True, show_rates=False)


def advance(app: TabrlApp, episodes: int = 0, steps: int = 0) -> None:
    """Move the simulation on without timers, then redraw."""
    if episodes:
        app.simulation.fast_forward(episodes)
    if steps:
        app.simulation.step(steps)
    app.refresh_all()
