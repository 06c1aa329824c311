"""LabFooter: Textual's footer, drawn before the app first has focus.

A served page starts with the browser's terminal unfocused (textual-serve tells the app it
is blurred), and Textual's footer waits for focus before it lists any key: the page showed
an empty footer until the first click. The lab's keys are the screen's own, whatever has
focus, so this footer lists them at once."""

from __future__ import annotations

from textual.screen import Screen
from textual.widgets import Footer


class LabFooter(Footer):
    def bindings_changed(self, screen: Screen) -> None:
        self._bindings_ready = True
        if self.is_attached and screen is self.screen:
            self.call_after_refresh(self.recompose)
