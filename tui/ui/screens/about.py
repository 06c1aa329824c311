"""The experiment's own words (``i``): its title, what it shows, what to watch for, its
claim, as the preset or scenario file's opening comment gives them."""

from __future__ import annotations

from typing import Any

from textual.app import ComposeResult
from textual.binding import Binding
from textual.containers import VerticalScroll
from textual.widgets import Static

from tui.lab.checks import Outcome
from tui.lab.scenario import About
from tui.ui.screens.sheet import Sheet, sheet_css


def _Plain(text: str, **options: Any) -> Static:  # noqa: N802 - a widget's maker
    """Text a preset, a scenario file or a person wrote, shown as written (no markup)."""
    return Static(text, markup=False, **options)


class AboutScreen(Sheet):
    """What the experiment on screen is about."""

    DEFAULT_CSS = sheet_css("AboutScreen", width=90) + """
    AboutScreen .title { text-style: bold; }
    AboutScreen .hint { color: $text-muted; margin-top: 1; }
    AboutScreen .held { color: $success; text-style: bold; }
    AboutScreen .failed { color: $error; text-style: bold; }
    """
    BINDINGS = [Binding("escape,i,q", "close", "Close", show=True)]

    def __init__(self, about: About, world: str, agents: list[str],
                 claims: list[Outcome] | None = None, average: int = 0) -> None:
        super().__init__()
        self.about = about
        self.world = world
        self.agents = agents
        self.claims = claims or []
        self.average = average

    def compose(self) -> ComposeResult:
        about = self.about
        who = ", ".join(self.agents)
        with VerticalScroll():
            if not about.description and not about.story:
                yield _Plain(f"{self.world}: {who}", classes="title")
                yield _Plain("No preset or scenario file says what this experiment is about. "
                             "ctrl+p, 'Open preset' opens one of the book's experiments (each "
                             "with what to watch for and its claim); tabrl-tui presets lists "
                             "them.")
                return
            where = f"scenario {about.path}" if about.path else \
                f"preset {about.name}" if about.name else "scenario"
            yield _Plain(about.title or about.description, classes="title")
            yield _Plain(f"{where} · {self.world} · {who}")
            if about.story:
                yield _Plain(about.story)
            if about.watch:
                yield _Plain("watch for", classes="heading")
                yield _Plain(about.watch)
            if about.claim:
                yield _Plain("the claim", classes="heading")
                yield _Plain(about.claim)
                for claim in self.claims:
                    yield _Plain(f"{'✓' if claim.holds else '✗'} {claim.text}",
                                 classes="held" if claim.holds else "failed")
                if about.checks and not self.claims:
                    how = "it is averaging" if self.average else "A averages the runs"
                    yield _Plain(f"checked on the averaged curves: {how}", classes="hint")
                if about.opened_with:
                    yield _Plain(f"checked over many runs: tabrl-tui train "
                                 f"{about.opened_with}", classes="hint")
            else:
                yield _Plain("the claim", classes="heading")
                yield _Plain("This experiment states no claim: nothing is checked on its "
                             "averaged curves (a scenario states one in its opening comment "
                             "and checks it with [[check]] tables).", classes="hint")
            if about.metric != "return":
                yield _Plain("its measure", classes="heading")
                how = about.opened_with or "--scenario FILE"
                yield _Plain(f"{about.metric}: the curves show it (m cycles the measures); "
                             f"averaged over runs: A here, or tabrl-tui train {how} --plot")
