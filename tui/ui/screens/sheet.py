"""A page of text over the lab (the help, the experiment's own words): centred, scrolling,
closed by escape or the key that opened it."""

from __future__ import annotations

from textual.screen import ModalScreen


def sheet_css(name: str, width: int = 96) -> str:
    """The styles of the sheet class ``name`` (Textual scopes a class's DEFAULT_CSS to the
    class itself, so each sheet states them under its own name)."""
    return f"""
    {name} {{ align: center middle; }}
    {name} > VerticalScroll {{ width: {width}; max-width: 96%; height: auto; max-height: 90%;
        border: round $accent; background: $surface; padding: 0 1; }}
    {name} .heading {{ text-style: bold; color: $accent; margin-top: 1; }}
    """


class Sheet(ModalScreen[None]):
    """Subclasses compose a VerticalScroll of Statics (``.heading`` for a heading), state
    :func:`sheet_css` under their name and bind their keys to ``close``."""

    def action_close(self) -> None:
        self.dismiss()
