"""The settings of one agent (``s``; the run pauses meanwhile), or of a new one (``a``).

Every setting of the settings table, with its current value: choices as selects, numbers
as inputs checked by the same :func:`tui.lab.settings.coerce` the command line uses. A bad
value is refused where it is typed, naming the valid range; nothing is applied while any
value is bad. Enter (or Apply) changes the agent from its next step on, keeping what it
has learned; Restart gives it fresh tables on the same seed; escape cancels.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

from textual import on
from textual.app import ComposeResult
from textual.binding import Binding
from textual.containers import Horizontal, VerticalScroll
from textual.screen import ModalScreen
from textual.validation import ValidationResult, Validator
from textual.widgets import Button, Input, Label, Select, Static

import agents
from tui.lab.config import AgentSettings, ResolvedAgent, base_label
from tui.lab.settings import (
    AGENT_SETTINGS,
    SPEC_ONLY,
    Setting,
    SettingError,
    coerce,
    format_value,
    relevant,
)

LABEL = next(s for s in SPEC_ONLY if s.key == "label")


@dataclass(frozen=True)
class SettingsResult:
    """What the screen was closed with: the agent as edited, and what to do with it."""

    agent: ResolvedAgent
    action: str
    """apply (keep what it learned), restart (fresh tables) or add (a new agent)"""


class _Checked(Validator):
    """A value of one setting, checked as the command line checks it."""

    def __init__(self, setting: Setting) -> None:
        super().__init__()
        self.setting = setting

    def validate(self, value: str) -> ValidationResult:
        if self.setting.kind == "text":
            return self.success()  # an empty label means the default one
        try:
            coerce(self.setting, value, from_text=True)
        except SettingError as exc:
            return self.failure(exc.detail)
        return self.success()


def _options(values: tuple[str, ...] | list[str]) -> list[tuple[str, str]]:
    return [(value, value) for value in values]


class AgentSettingsScreen(ModalScreen[SettingsResult | None]):
    """One form: the algorithm, the label and every learning setting."""

    DEFAULT_CSS = """
    AgentSettingsScreen { align: center middle; }
    AgentSettingsScreen > VerticalScroll { width: 104; max-width: 98%; height: auto;
        max-height: 96%; border: round $accent; background: $surface; padding: 0 1; }
    AgentSettingsScreen .row { height: 1; }
    AgentSettingsScreen .row > .key { width: 13; padding: 0 1 0 0; text-style: bold; }
    AgentSettingsScreen .row > Input, AgentSettingsScreen .row > Select { width: 20; }
    AgentSettingsScreen .row > .note { width: 1fr; padding: 0 0 0 1; color: $text-muted; }
    AgentSettingsScreen .row > .note.bad { color: $error; text-style: bold; }
    AgentSettingsScreen #heading { text-style: bold; color: $accent; padding: 0 0 1 0; }
    AgentSettingsScreen #buttons { height: 3; margin-top: 1; }
    AgentSettingsScreen #buttons > Button { margin-right: 2; }
    AgentSettingsScreen #problem { color: $error; height: auto; }
    """
    BINDINGS = [Binding("escape", "cancel", "Cancel"),
                # enter applies from any field, a closed select's too (space, up and down
                # open a select; enter on a button presses that button)
                Binding("enter", "submit", "Apply", priority=True, show=False)]

    def __init__(self, agent: ResolvedAgent, *, adding: bool = False, episode: int = 0) -> None:
        super().__init__()
        self.agent = agent
        self.adding = adding
        self.episode = episode

    # -- the form -------------------------------------------------------------------
    def heading(self) -> str:
        return "a new agent" if self.adding else \
            f"settings of {self.agent.label} (at episode {self.episode})"

    def load(self, agent: ResolvedAgent, episode: int = 0) -> None:
        """The form again, for ``agent``: the lab keeps one screen and shows it again
        (composing its forty widgets anew took half a second a key)."""
        self.agent, self.episode = agent, episode
        if not self.is_mounted:
            return  # (compose reads them)
        values = agent.settings.by_key()
        self.query_one("#heading", Static).update(self.heading())
        wanted: dict[str, Any] = {"algorithm": agent.algorithm,
                                  "label": "" if self.adding else agent.label}
        for setting in AGENT_SETTINGS:
            wanted[setting.key] = values[setting.key] if setting.kind == "choice" else \
                format_value(values[setting.key])
        for key, value in wanted.items():  # (only what differs: each change redraws)
            field = self.query_one(f"#field-{key}")
            if field.value != value:  # type: ignore[attr-defined]
                field.value = value  # type: ignore[attr-defined]
        self.query_one("#problem", Static).update("")
        self.on_mount()

    def compose(self) -> ComposeResult:
        values = self.agent.settings.by_key()
        with VerticalScroll():
            yield Static(self.heading(), id="heading", markup=False)
            # (a learner's own agent keeps its file, named on the command line; nothing here
            # names another: a browser on the served app must not choose code to run)
            names = agents.agent_names() + (["file"] if self.agent.file is not None else [])
            yield self._row("algorithm", Select(_options(names),
                                                value=self.agent.algorithm, allow_blank=False,
                                                compact=True, id="field-algorithm"),
                            "the update rule")
            label = "" if self.adding else self.agent.label
            yield self._row("label", Input(label, placeholder="(the default)", compact=True,
                                           validators=[_Checked(LABEL)], id="field-label"),
                            "the name on panels and curves")
            for setting in AGENT_SETTINGS:
                widget: Input | Select[str]
                if setting.kind == "choice":
                    widget = Select(_options(setting.choices), value=values[setting.key],
                                    allow_blank=False, compact=True, id=f"field-{setting.key}")
                else:
                    widget = Input(format_value(values[setting.key]), compact=True,
                                   validators=[_Checked(setting)], id=f"field-{setting.key}")
                yield self._row(setting.key, widget, setting.help)
            yield Static("", id="problem", markup=False)
            with Horizontal(id="buttons"):
                if self.adding:
                    yield Button("Add (enter)", variant="primary", id="add")
                else:
                    yield Button("Apply (enter)", variant="primary", id="apply")
                    yield Button("Restart with these", variant="warning", id="restart")
                yield Button("Cancel (esc)", id="cancel")

    def _row(self, key: str, widget: Input | Select[str], note: str) -> Horizontal:
        return Horizontal(Label(key, classes="key"), widget,
                          Static(note, classes="note", id=f"note-{key}"), classes="row",
                          id=f"row-{key}")

    def on_mount(self) -> None:
        # on the first number, so that enter applies (on the algorithm's select it would
        # open the list); tab and the mouse reach the rest
        self.query_one("#field-alpha").focus()
        self._show_relevant()

    @on(Select.Changed)
    def _show_relevant(self) -> None:
        """Only the settings the chosen algorithm, strategy and schedule use (UCB has no
        epsilon, a constant schedule no decay); the others keep their values."""
        chosen = {key: str(self.query_one(f"#field-{key}", Select).value)
                  for key in ("algorithm", "exploration", "schedule")}
        for setting in AGENT_SETTINGS:
            row = self.query_one(f"#row-{setting.key}")
            shown = relevant(setting.key, chosen["algorithm"], chosen["exploration"],
                             chosen["schedule"])
            if row.display != shown:
                row.display = shown

    @on(Input.Changed)
    def _changed(self, event: Input.Changed) -> None:
        key = (event.input.id or "").removeprefix("field-")
        note = self.query_one(f"#note-{key}", Static)
        result = event.validation_result
        if result is None or result.is_valid:
            setting = LABEL if key == "label" else next(s for s in AGENT_SETTINGS if s.key == key)
            note.update(setting.help)
            note.remove_class("bad")
        else:
            note.update("must be " + _valid_values(key) if not result.failure_descriptions
                        else result.failure_descriptions[0])
            note.add_class("bad")

    # -- closing --------------------------------------------------------------------
    def edited(self) -> ResolvedAgent:
        """The agent as the form has it; SettingError naming the first bad value."""
        values: dict[str, Any] = {}
        for setting in AGENT_SETTINGS:
            widget = self.query_one(f"#field-{setting.key}")
            raw = widget.value  # type: ignore[attr-defined]
            values[setting.field] = coerce(setting, raw, from_text=True)
        algorithm = str(self.query_one("#field-algorithm", Select).value)
        settings = AgentSettings(**values)
        label = self.query_one("#field-label", Input).value.strip()
        mine = algorithm == "file"
        # (a learner's step stays the lane's while its algorithm does)
        step = self.agent.step if algorithm == self.agent.algorithm else None
        if not label:
            label = self.agent.label if mine or step else base_label(algorithm, settings)
        return ResolvedAgent(algorithm, label, self.agent.env, self.agent.env_args, settings,
                             self.agent.file if mine else None,
                             self.agent.compare if mine else None, step)

    def _close(self, action: str) -> None:
        try:
            agent = self.edited()
        except SettingError as exc:
            self.query_one("#problem", Static).update(f"not applied: {exc}")
            self.query_one(f"#field-{exc.key}").focus()
            return
        self.dismiss(SettingsResult(agent, action))

    def check_action(self, action: str, parameters: tuple[object, ...]) -> bool | None:
        if action == "submit" and self.focused is not None:
            if isinstance(self.focused, Button):
                return False  # the button's own press
            select = next((node for node in self.focused.ancestors_with_self
                           if isinstance(node, Select)), None)
            if select is not None and select.expanded:
                return False  # the open list's choice
        return True

    def action_submit(self) -> None:
        self._close("add" if self.adding else "apply")

    @on(Button.Pressed)
    def _pressed(self, event: Button.Pressed) -> None:
        if event.button.id == "cancel":
            self.dismiss(None)
        else:
            self._close(str(event.button.id))

    def action_cancel(self) -> None:
        self.dismiss(None)


def _valid_values(key: str) -> str:
    setting = next(s for s in AGENT_SETTINGS if s.key == key)
    return setting.describe()


class ConfirmScreen(ModalScreen[bool]):
    """A yes/no question (removing an agent)."""

    DEFAULT_CSS = """
    ConfirmScreen { align: center middle; }
    ConfirmScreen > VerticalScroll { width: 60; height: auto; border: round $warning;
        background: $surface; padding: 0 1; }
    ConfirmScreen #buttons { height: 3; margin-top: 1; }
    ConfirmScreen #buttons > Button { margin-right: 2; }
    """
    BINDINGS = [Binding("escape,n", "answer(False)", "No"), Binding("y", "answer(True)", "Yes")]

    def __init__(self, question: str) -> None:
        super().__init__()
        self.question = question

    def compose(self) -> ComposeResult:
        with VerticalScroll():
            yield Static(self.question, markup=False)
            with Horizontal(id="buttons"):
                yield Button("Yes (y)", variant="error", id="yes")
                yield Button("No (n)", variant="primary", id="no")

    def on_mount(self) -> None:
        self.query_one("#no").focus()

    @on(Button.Pressed)
    def _pressed(self, event: Button.Pressed) -> None:
        self.dismiss(event.button.id == "yes")

    def action_answer(self, yes: bool) -> None:
        self.dismiss(yes)


class PromptScreen(ModalScreen[str | None]):
    """One value typed in (the seed, from the command palette)."""

    DEFAULT_CSS = """
    PromptScreen { align: center middle; }
    PromptScreen > VerticalScroll { width: 60; height: auto; border: round $accent;
        background: $surface; padding: 0 1; }
    PromptScreen .bad { color: $error; }
    """
    BINDINGS = [Binding("escape", "cancel", "Cancel")]

    def __init__(self, question: str, value: str, setting: Setting | None = None) -> None:
        super().__init__()
        self.question = question
        self.value = value
        self.setting = setting

    def compose(self) -> ComposeResult:
        with VerticalScroll():
            yield Static(self.question, markup=False)
            checks = [] if self.setting is None else [_Checked(self.setting)]
            yield Input(self.value, validators=checks, id="prompt")
            yield Static("enter to apply, escape to cancel", id="prompt-note")

    def on_mount(self) -> None:
        self.query_one("#prompt", Input).focus()

    @on(Input.Changed)
    def _changed(self, event: Input.Changed) -> None:
        note = self.query_one("#prompt-note", Static)
        result = event.validation_result
        bad = result is not None and not result.is_valid
        note.update(result.failure_descriptions[0] if bad and result is not None
                    and result.failure_descriptions else "enter to apply, escape to cancel")
        note.set_class(bad, "bad")

    @on(Input.Submitted)
    def _submitted(self, event: Input.Submitted) -> None:
        if event.validation_result is not None and not event.validation_result.is_valid:
            return
        self.dismiss(event.value)

    def action_cancel(self) -> None:
        self.dismiss(None)
