"""Inspector: the focused agent's last update in numbers, and the cell under the cursor."""

from __future__ import annotations

from tui.ui.widgets.textbox import TextBox


class Inspector(TextBox):
    DEFAULT_CSS = """
    Inspector { height: auto; max-height: 7; border: round $secondary; padding: 0 1;
                text-wrap: nowrap; text-overflow: ellipsis; }
    Inspector.compact { border: none; max-height: 2; }
    """

    def _count_rows(self, text: str) -> int:
        return len(text.split("\n"))  # (its lines are cut, not wrapped)
