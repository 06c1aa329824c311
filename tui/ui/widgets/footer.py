"""LabFooter: Textual's footer, drawn before the app first has focus.

A served page starts with the browser's terminal unfocused (textual-serve tells the app it
is blurred), and Textual's footer waits for focus before it lists any key: the page showed
an empty footer until the first click. The lab's keys are the screen's own, whatever has
focus, so this footer lists them at once.

It lists ``? Help`` and ``q Quit`` first, whatever the width: Textual's footer lists a
priority binding (``tab``) first, and a narrow terminal cut the list before ``q``."""

from __future__ import annotations

from textual.app import ComposeResult
from textual.screen import Screen
from textual.widgets import Footer
from textual.widgets._footer import FooterKey

#: the keys listed first, in this order (help, quit)
FIRST = ("question_mark", "q")
#: the columns the command palette's key takes at the footer's right end
PALETTE_WIDTH = 13


class LabFooter(Footer):
    def compose(self) -> ComposeResult:
        keys = list(super().compose())

        def rank(widget: object) -> int:
            key = widget.key if isinstance(widget, FooterKey) else ""
            return FIRST.index(key) if key in FIRST else len(FIRST)

        room = self.app.size.width - PALETTE_WIDTH
        kept = []
        for widget in sorted(keys, key=rank):  # (stable: the rest keep their order)
            if isinstance(widget, FooterKey) and not widget.has_class("-command-palette"):
                # a key that does not fit whole is left out (? and q always stay)
                room -= len(widget.key_display) + len(widget.description) + 3
                if room < 0 and rank(widget) == len(FIRST):
                    continue
            kept.append(widget)
        self.styles.grid_size_columns = sum(isinstance(w, FooterKey) for w in kept)
        yield from kept

    def on_resize(self) -> None:
        self.call_after_refresh(self.recompose)  # (what fits whole, at the new width)

    def bindings_changed(self, screen: Screen) -> None:
        self._bindings_ready = True
        if self.is_attached and screen is self.screen:
            self.call_after_refresh(self.recompose)
