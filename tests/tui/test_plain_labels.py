"""A label is plain text wherever it is shown: ``[/red]`` and ``[red]x[/red]`` are names,
never markup (``[/red]`` ended the app at start, ``[red]x[/red]`` was shown as ``x``)."""

from __future__ import annotations

from tests.tui.helpers import screen_text
from tui.lab.config import AgentSpec, ExperimentConfig
from tui.lab.simulation import Simulation
from tui.ui.app import TabrlApp

LABELS = ("[/red]", "[red]x[/red]")


def _app() -> TabrlApp:
    config = ExperimentConfig(agents=(AgentSpec("sarsa", {"label": LABELS[0]}),
                                      AgentSpec("q-learning", {"label": LABELS[1]})))
    return TabrlApp(Simulation(config), paused=True, show_rates=False)


async def test_labels_with_brackets_are_shown_as_written_on_every_screen() -> None:
    app = _app()
    async with app.run_test(size=(120, 40), notifications=True) as pilot:
        await pilot.pause()
        text = screen_text(app)
        assert "inspector · [/red]" in text and "[red]x[/red]" in text
        for key, shown in (("i", "[red]x[/red]"), ("s", "settings of [/red]"),
                           ("x", "Remove [/red]?")):
            await pilot.press(key)
            await pilot.pause()
            assert shown in screen_text(app), key
            await pilot.press("escape")
            await pilot.pause()
        await pilot.press("x", "y")  # (a notification naming the agent)
        await pilot.pause(0.3)
        assert app.notices[-1] == "removed [/red]"
        assert "removed [/red]" in screen_text(app)  # (the toast, as written)


async def test_i_on_a_scenario_file_names_the_file_not_a_preset(tmp_path, monkeypatch) -> None:  # type: ignore[no-untyped-def]
    from pathlib import Path

    from tui.cli.app_options import app_about, app_config, build_parser

    monkeypatch.chdir(tmp_path)
    scenario = Path("my-study.toml")
    scenario.write_text("# What my study is about.\n# Claim: SARSA beats nothing.\n"
                        'env = "cliff"\nepisodes = 50\n\n[[agent]]\nalgorithm = "sarsa"\n\n'
                        '[[check]]\nmeasure = "return"\nepisodes = "last 10"\nagent = "SARSA"\n'
                        "at-least = -1000\n")
    args = build_parser().parse_args(["--scenario", str(scenario)])
    config, _ = app_config(args)
    app = TabrlApp(Simulation(config), paused=True, show_rates=False, about=app_about(args))
    async with app.run_test(size=(120, 40)) as pilot:
        await pilot.press("i")
        await pilot.pause()
        text = screen_text(app)
        assert f"scenario {scenario}" in text
        assert f"tabrl-tui train --scenario {scenario}" in text
        assert "--preset my-study" not in text and "preset my-study" not in text
