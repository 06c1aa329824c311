"""The experiment's own words (``i``): its title, what it shows, what to watch for, its
claim, as the preset or scenario file's opening comment gives them."""

from __future__ import annotations

from textual.app import ComposeResult
from textual.binding import Binding
from textual.containers import VerticalScroll
from textual.widgets import Static

from tui.lab.checks import Outcome
from tui.lab.scenario import About
from tui.ui.screens.sheet import Sheet, sheet_css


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
                yield Static(f"{self.world}: {who}", classes="title")
                yield Static("No preset or scenario file says what this experiment is about. "
                             "ctrl+p, 'Open preset' opens one of the book's experiments (each "
                             "with what to watch for and its claim); tabrl-tui presets lists "
                             "them.")
                return
            where = f"preset {about.name}" if about.name else "scenario"
            yield Static(about.title or about.description, classes="title")
            yield Static(f"{where} · {self.world} · {who}")
            if about.story:
                yield Static(about.story)
            if about.watch:
                yield Static("watch for", classes="heading")
                yield Static(about.watch)
            if about.claim:
                yield Static("the claim", classes="heading")
                yield Static(about.claim)
                for claim in self.claims:
                    yield Static(f"{'✓' if claim.holds else '✗'} {claim.text}",
                                 classes="held" if claim.holds else "failed")
                if about.checks and not self.claims:
                    how = "it is averaging" if self.average else "A averages the runs"
                    yield Static(f"checked on the averaged curves: {how}", classes="hint")
                if about.name:
                    yield Static(f"checked over many runs: tabrl-tui train --preset "
                                 f"{about.name}", classes="hint")
            if about.metric != "return":
                yield Static("its measure", classes="heading")
                how = f"--preset {about.name}" if about.name else "--scenario FILE"
                yield Static(f"{about.metric}: the curves show it (m cycles the measures); "
                             f"averaged over runs: A here, or tabrl-tui train {how} --plot")
