"""The command palette's lab commands: every action by name, another env, a preset, the
seed, a lab file, the focused env as a map. Offered on the lab screen (a dialog's palette
has only Textual's own)."""

from __future__ import annotations

from collections.abc import Awaitable, Callable
from dataclasses import dataclass
from typing import Any

from textual.command import DiscoveryHit, Hit, Hits, Provider

from tui.ui import actions


@dataclass(frozen=True)
class LabCommand:
    title: str
    help: str
    callback: Callable[[], Awaitable[None] | None]
    discover: bool = True
    """listed before anything is typed (another env or preset only when searched for)"""


def lab_commands(screen: Any) -> list[LabCommand]:
    """The commands for ``screen`` (a :class:`~tui.ui.lab_screen.LabScreen`)."""
    import envs
    from tui.lab.scenario import PRESETS, TRAIN_ONLY

    def run(action: str) -> Callable[[], Awaitable[None]]:
        async def call() -> None:
            await screen.run_action(action)
        return call

    def with_name(method: Callable[[str], Awaitable[None]], name: str) -> Callable[[], Awaitable[None]]:
        async def call() -> None:
            await method(name)
        return call

    out = [LabCommand(a.title, f"key {a.shown_key}", run(a.target)) for a in actions.palette()]
    out += [LabCommand(f"Switch env: {name}", f"{description} (every agent restarts)",
                       with_name(screen.changes.switch_env, name), discover=False)
            for name, description in envs.available().items()]
    out += [LabCommand(f"Open preset: {name}", "in place of this lab",
                       with_name(screen.changes.open_preset, name), discover=False)
            for name in PRESETS if name not in TRAIN_ONLY]
    out.append(LabCommand("Change the seed", "every agent restarts from it",
                          screen.changes.change_seed))
    if not screen.files.web:  # (served: nobody names a path on the server)
        out.append(LabCommand("Open a lab file", "a saved lab (ctrl+s) or train's --save-q "
                              "file, in place of this one", screen.changes.open_lab_file))
    out.append(LabCommand("Edit as map", "the focused agent's env written as a map file (every "
                          "agent restarts on it), to draw on with d", screen.painter.edit_as_map))
    return out


class LabCommands(Provider):
    """:func:`lab_commands` for Textual's command palette."""

    async def discover(self) -> Hits:
        for command in lab_commands(self.screen):
            if command.discover:
                yield DiscoveryHit(command.title, command.callback, help=command.help)

    async def search(self, query: str) -> Hits:
        matcher = self.matcher(query)
        for command in lab_commands(self.screen):
            score = matcher.match(command.title)
            if score > 0:
                yield Hit(score, matcher.highlight(command.title), command.callback,
                          help=command.help)
