"""StatusBar: the experiment, the run state and the speed, on one line."""

from __future__ import annotations

from textual.widgets import Static


class StatusBar(Static):
    DEFAULT_CSS = """
    StatusBar { height: 1; background: $panel; color: $text; padding: 0 1; }
    """

    def show(self, left: str, right: str) -> None:
        width = max(self.size.width - 2, 0)
        gap = max(width - len(left) - len(right), 1)
        self.update(left + " " * gap + right)
