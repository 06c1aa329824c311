"""The help screen: every key and the colour legend."""

from __future__ import annotations

from textual.app import ComposeResult
from textual.binding import Binding
from textual.containers import VerticalScroll
from textual.screen import ModalScreen
from textual.widgets import Markdown

HELP = """\
# tabrl · keys

| key | what it does |
|---|---|
| `space` | run / pause |
| `n` | one step for every agent (pauses first) |
| `e` | finish the current episode |
| `f` | fast-forward: train at full speed until `f` or `space` |
| `+` / `-` | speed, 1 to 1000 steps per second |
| `v` | next view: policy over value · Q-values per action · visit counts |
| `o` | overlay the optimal policy from value iteration |
| `tab` | focus the next agent (the inspector follows it) |
| arrows, mouse | move the cursor over the focused grid |
| `r` | reset: fresh Q tables, the same seed |
| `?` | this help; `escape` closes it |
| `q` | quit |

# colours

* **cell background**: max_a Q(s, a) on a purple → teal → yellow ramp (low → high);
  the legend under each grid gives the scale. Grey: never updated.
* **arrow**: the greedy action in the env's own action order; several arrows are a tie,
  `✱` a tie too wide to draw, no arrow when nothing has been learnt.
* **red ▒**: the cliff · **navy ○**: a hole · **green G**: the goal · **S**: the start.
* **●** the agent (◉ the taxi with its passenger) · **∙** its trail this episode.
* **magenta arrow** with `o`: the learned greedy action is not optimal; the optimal one
  is drawn beside it.
* Taxi: depots **R G Y B** in their colours, **◎** the destination, **☺** the waiting
  passenger, **┃** a wall.
* Windy Gridworld: the row above the grid gives each column's wind (`·` none, `↑` 1,
  `⇈` 2; `~` stochastic).
"""


class HelpScreen(ModalScreen[None]):
    """Keys and colours."""

    DEFAULT_CSS = """
    HelpScreen { align: center middle; }
    HelpScreen > VerticalScroll { width: 90%; max-width: 100; height: 90%;
        border: round $accent; background: $surface; padding: 0 1; }
    """
    BINDINGS = [
        Binding("escape,question_mark,q", "close", "Close", show=True),
    ]

    def compose(self) -> ComposeResult:
        with VerticalScroll():
            yield Markdown(HELP)

    def action_close(self) -> None:
        self.dismiss()
