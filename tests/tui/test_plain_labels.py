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
