"""The help screen: every key and the colour legend."""

from __future__ import annotations

from rich.table import Table
from rich.text import Text
from textual.app import ComposeResult
from textual.binding import Binding
from textual.containers import VerticalScroll
from textual.widgets import Static

from tui.ui.actions import help_rows
from tui.ui.screens.sheet import Sheet, sheet_css

KEYS = help_rows()

COLOURS = (
    ("cell background", "max Q(s,a) on a purple → teal → yellow ramp, low → high; the legend "
                        "under each grid gives the scale; grey: never updated"),
    ("arrow", "the greedy action, in the env's own action order; several arrows are a tie, "
              "✱ a tie too wide to draw; no arrow before anything is learnt"),
    ("Q-values view", "each action's value in its own place in the cell (up above, down below, "
                      "left and right beside), the best one drawn as its arrow"),
    ("[#c0392b]▒[/] [#7fa7d9]○[/] G S [#8a8a8a]▓[/]", "the cliff, a hole, the goal, the start "
                                                  "(in the visit counts view: its count "
                                                  "underlined), a wall"),
    ("[#ff9f1c]●[/] [#ff9f1c]◉[/] [#d0d0d0]∙[/]", "the agent (◉: the taxi carrying its passenger), "
                                               "its trail this episode"),
    ("[#ff4fd8]magenta arrow[/]", "with o: the greedy action is not optimal (the optimal one "
                                  "beside it where there is room)"),
    ("model view", "each state by how many of its actions the planner's model knows; "
                   "◇ the states the last planning updates were about; ★ prioritized "
                   "sweeping's next pair (the head of its queue)"),
    ("Taxi", "depots [#e74c3c]R[/] [#2ecc71]G[/] [#f1c40f]Y[/] [#3498db]B[/], ◎ destination, "
             "☺ waiting passenger, ┃ wall"),
    ("Windy", "the row above the grid: · no wind, ↑ one, ⇈ two, ~ stochastic"),
)


def _table(rows: tuple[tuple[str, str], ...], key_style: str) -> Table:
    table = Table(show_header=False, box=None, padding=(0, 1), expand=True)
    table.add_column(style=key_style, no_wrap=True)
    table.add_column(ratio=1)
    for key, what in rows:
        table.add_row(Text.from_markup(key), Text.from_markup(what))
    return table


class HelpScreen(Sheet):
    """Keys and colours."""

    DEFAULT_CSS = sheet_css("HelpScreen")
    BINDINGS = [
        Binding("escape,question_mark,q", "close", "Close", show=True),
    ]

    def compose(self) -> ComposeResult:
        with VerticalScroll():
            yield Static("keys", classes="heading")
            yield Static(_table(KEYS, "bold #ff9f1c"))
            yield Static("colours", classes="heading")
            yield Static(_table(COLOURS, "bold"))
