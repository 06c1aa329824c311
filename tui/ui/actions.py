"""Every action of the lab, defined once: its keys, its names, its help line, where it is
offered. The bindings, the footer, the help screen and the command palette are built from
this table (as harlequin's ``actions.py`` does), so an action added here is everywhere.
"""

from __future__ import annotations

from dataclasses import dataclass

from textual.binding import Binding, BindingType

MAIN, DRAW, ANYWHERE = "main", "draw", "anywhere"
"""where an action is offered: on the main screen (not while a dialog is open), only in
draw mode, or always"""


@dataclass(frozen=True)
class Action:
    """One thing a key does."""

    keys: str
    """Textual's key names, comma-separated ("plus,equals_sign"); "" for a help line only"""
    action: str
    """the action it runs, with its arguments ("cursor(-1, 0)")"""
    footer: str = ""
    """its short name in the footer"""
    title: str = ""
    """its name in the command palette; "" keeps it out of the palette"""
    help: str = ""
    """its line in the help screen; "" for one that shares the line before it"""
    help_keys: str = ""
    """the keys as the help screen lists them (default: the first key as shown)"""
    show: bool = False
    """in the footer"""
    where: str = MAIN
    key_display: str | None = None
    priority: bool = False
    part: str = ""
    """the lab screen's part that runs it (tui.ui.parts: timing, plots, grids ...); "" for
    the App's own (quit, the palette)"""

    @property
    def name(self) -> str:
        """The action's name without arguments or namespace ("cursor", "quit")."""
        return self.action.split("(", 1)[0].removeprefix("app.")

    @property
    def target(self) -> str:
        """The action as a binding runs it: ``part('grids', 'cursor', (-1, 0))`` for a
        part's (its arguments one tuple: Textual hands an action as many arguments as its
        signature names)."""
        if not self.part:
            return self.action
        name, _, args = self.action.partition("(")
        args = args.rstrip(")").strip()
        return f"part({self.part!r}, {name!r}" + (f", ({args},))" if args else ")")

    @property
    def shown_key(self) -> str:
        return self.key_display or self.keys.split(",")[0]


ACTIONS: tuple[Action, ...] = (
    Action("space", "toggle_run", "Run/Pause", "Run / pause", "run / pause", show=True, part="timing"),
    Action("n", "step", "Step", "Step every agent once",
           "one step for every agent (pauses first)", show=True, part="timing"),
    Action("e", "episode", "Episode", "Finish the episode", "finish the current episode", part="timing"),
    Action("f", "fast", "Fast", "Fast-forward",
           "fast-forward: train at full speed until f or space", show=True, part="timing"),
    Action("plus,equals_sign", "faster", "Speed", "Faster",
           "speed, 1 to 1000 steps per second", help_keys="+ / -", key_display="+/-", part="timing"),
    Action("minus", "slower", "Slower", "Slower", part="timing"),
    Action("v", "next_view", "View", "Next view",
           "next view: policy over value, Q-values per action, visit counts (and an agent's "
           "traces, a planner's model)", show=True, part="grids"),
    Action("m", "next_measure", "Measure", "Next measure (the curves)",
           "next measure for the curves: return, steps per episode, episodes completed "
           "and cumulative reward against time steps, % reaching the goal, max Q at the "
           "watched state, the watched action's share there (maxbias: % left from A)", part="plots"),
    Action("h", "next_span", "Span", "Curves: all, the first or the last 500 episodes",
           "the curves' span: every episode, the first 500, the last 500 (the early "
           "episodes, where maxbias and n-step make their point, after a fast-forward); "
           "against time steps, the first or the last 10,000 steps", part="plots"),
    Action("A", "average", "Average", "Average: the book's figure beside the live run",
           "average: R runs of each agent's settings on the compiled engine (the preset's "
           "R, or 100), their mean and 95% band beside the live curves; again when a "
           "setting changes; A again hides it", part="plots"),
    Action("g", "greedy", "Greedy", "Greedy check: play the greedy policy once",
           "greedy check: one episode of the focused agent's greedy policy from the start, "
           "drawn ◆ on its grid, its length, or where it loops (g again hides it)", part="grids"),
    Action("o", "optimal", "Optimal", "Optimal policy overlay",
           "overlay the optimal policy from value iteration", show=True, part="grids"),
    Action("tab", "next_agent", "Agent", "Focus the next agent",
           "focus the next agent (the inspector follows it)", show=True, priority=True, part="grids"),
    Action("up", "cursor(-1, 0)", "Cursor",
           help="move the cursor over the focused grid", help_keys="arrows, click", part="grids"),
    Action("down", "cursor(1, 0)", "Cursor", part="grids"),
    Action("left", "cursor(0, -1)", "Cursor", part="grids"),
    Action("right", "cursor(0, 1)", "Cursor", part="grids"),
    Action("r", "reset", "Reset", "Reset: fresh tables, the same seed",
           "reset: fresh Q tables, the same seed", part="changes"),
    Action("s", "settings", "Settings", "Settings of the focused agent",
           "settings of the focused agent (the run pauses meanwhile): enter applies them "
           "from its next step (keeping what it learned), Restart starts it afresh, escape "
           "cancels", show=True, part="changes"),
    Action("a", "add_agent", "Add", "Add an agent",
           "add an agent (four at most) / remove the focused one (asks first)",
           help_keys="a  x", show=True, part="changes"),
    Action("x", "remove_agent", "Remove", "Remove the focused agent", part="changes"),
    Action("ctrl+s", "save_lab", "Save", "Save the lab (a .npz file)",
           "save the whole lab to NAME-TIME.npz here (tabrl-tui --load FILE resumes it)",
           show=True, part="saving"),
    Action("c", "export_curves", "CSV", "Export the curves as CSV",
           "export the curves as CSV / the screen as SVG, under a timestamped name here",
           help_keys="c  p", part="saving"),
    Action("p", "export_screen", "SVG", "Export the screen as SVG", part="saving"),
    Action("", "command_palette", help="command palette: every action by name, another env, "
           "a preset, the seed, open a lab file, edit as map", help_keys="ctrl+p"),
    Action("d", "draw", "Draw", "Draw on the map",
           "draw mode on a map: # C H G S . paint the cell under the cursor (wall, cliff, "
           "hole, goal, start, open), w / W the column's wind, ctrl+s saves the map, d or "
           "escape leaves", show=True, part="painter"),
    Action("number_sign", "paint('#')", "wall", where=DRAW, part="painter"),
    Action("C", "paint('C')", "cliff", where=DRAW, part="painter"),
    Action("H", "paint('H')", "hole", where=DRAW, part="painter"),
    Action("G", "paint('G')", "goal", where=DRAW, part="painter"),
    Action("S", "paint('S')", "start", where=DRAW, part="painter"),
    Action("full_stop", "paint('.')", "open", where=DRAW, part="painter"),
    Action("w", "wind(1)", "wind up", where=DRAW, part="painter"),
    Action("W", "wind(-1)", "wind down", where=DRAW, part="painter"),
    Action("escape", "draw_done", "Done", where=DRAW, part="painter"),
    Action("k", "colors", "Colours", "Colour scale: shared / per panel",
           "colour scale: one for the panels on a world (the default), or each its own", part="grids"),
    Action("z", "zoom", "Zoom", "Zoom the focused panel",
           "zoom: the focused panel fills the screen (tab picks another), z again shows all", part="grids"),
    Action("i", "about", "About", "About this experiment",
           "about this experiment: what it shows, what to watch for, its claim", part="changes"),
    Action("question_mark", "help", "Help", "Help: keys and colours", "open / close this help",
           help_keys="?  escape", show=True, part="changes"),
    Action("q", "app.quit", "Quit", help="quit", show=True, where=ANYWHERE),
)


#: the footer's first keys: a narrow terminal cuts the footer's end, never these
FOOTER_FIRST = ("help", "quit")


def bindings() -> list[BindingType]:
    """The App's BINDINGS (an id for each action bound to one key alone, for keymaps), in
    the footer's order: FOOTER_FIRST, then the table's."""
    names = [a.name for a in ACTIONS if a.keys]
    ordered = sorted((a for a in ACTIONS if a.keys), key=lambda a: a.name not in FOOTER_FIRST)
    return [Binding(a.keys, a.target, a.footer, show=a.show, key_display=a.key_display,
                    priority=a.priority,
                    id=a.name.replace("_", "-") if names.count(a.name) == 1 else None)
            for a in ordered]


def offered(where: str) -> frozenset[str]:
    """The names of the actions offered only there (MAIN or DRAW)."""
    return frozenset(a.name for a in ACTIONS if a.keys and a.where == where)


def help_rows() -> tuple[tuple[str, str], ...]:
    """(keys, what they do) for the help screen, one line per action or group."""
    return tuple((a.help_keys or a.shown_key, a.help) for a in ACTIONS if a.help)


def palette() -> tuple[Action, ...]:
    """The actions the command palette lists by name."""
    return tuple(a for a in ACTIONS if a.title and a.keys)
