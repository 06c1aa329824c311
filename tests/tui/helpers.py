"""Building the app for tests: seeded, paused, no measured-speed readout."""

from __future__ import annotations

import time

from textual.pilot import Pilot

from tui.lab.config import AgentSettings, ExperimentConfig
from tui.lab.simulation import Simulation
from tui.ui.app import TabrlApp


def make_app(env: str = "cliff", agents: tuple[str, ...] = ("q-learning", "sarsa"),
             seed: int = 0, **shared: object) -> TabrlApp:
    config = ExperimentConfig(env=env, agents=agents, seed=seed,  # type: ignore[arg-type]
                              shared=AgentSettings(**shared))  # type: ignore[arg-type]
    return TabrlApp(Simulation(config), paused=True, show_rates=False)


def preset_app(name: str, average: bool = False) -> TabrlApp:
    """The app as ``tabrl-tui --preset NAME --paused`` opens it; without the preset's
    background average unless asked (a picture must not depend on when it finishes)."""
    from dataclasses import replace

    from tui.cli.app_options import app_about, app_config, build_parser

    args = build_parser().parse_args(["--preset", name])
    config, speed = app_config(args)
    about = app_about(args)
    return TabrlApp(Simulation(config), speed=speed, paused=True, show_rates=False,
                    about=about if average else replace(about, average=0))


async def until_free(pilot: Pilot[None], app: TabrlApp, timeout: float = 5.0) -> float:
    """Wait until the fast-forward worker has handed the simulation back and what waited
    for it is done; returns the seconds it took (AssertionError past ``timeout``)."""
    started = time.perf_counter()
    while app.lab.fast_running or app.lab.trainer.pending:
        assert time.perf_counter() - started < timeout, "the worker kept the simulation"
        await pilot.pause(0.01)
    await pilot.pause()
    return time.perf_counter() - started


def screen_text(app: TabrlApp) -> str:
    """Every line of the app's screen as the terminal shows it."""
    return "\n".join(strip.text for strip in app.screen._compositor.render_strips())


def advance(app: TabrlApp, episodes: int = 0, steps: int = 0) -> None:
    """Move the simulation on without timers, then redraw."""
    if episodes:
        app.simulation.fast_forward(episodes)
    if steps:
        app.simulation.step(steps)
    app.lab.refresh_all()
