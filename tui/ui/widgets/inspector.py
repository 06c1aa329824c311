"""Inspector: the focused agent's last update in numbers, and the cell under the cursor."""

from __future__ import annotations

from tui.ui.widgets.textbox import TextBox


class Inspector(TextBox):
    DEFAULT_CSS = """
    Inspector { height: auto; max-height: 7; border: round $secondary; padding: 0 1; }
    """
