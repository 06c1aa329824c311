"""StatusBar: the experiment on the left, the run state and the speed on the right."""

from __future__ import annotations

from rich.text import Text
from textual.widget import Widget


class StatusBar(Widget):
    DEFAULT_CSS = """
    StatusBar { height: 1; background: $panel; color: $text; padding: 0 1; }
    """

    def __init__(self, **kwargs: object) -> None:
        super().__init__(**kwargs)  # type: ignore[arg-type]
        self._left = ""
        self._right = ""

    @property
    def left(self) -> str:
        """The experiment, as shown on the left (before it is cut to fit)."""
        return self._left

    @property
    def right(self) -> str:
        """The run state and the speed, as shown on the right."""
        return self._right

    def show(self, left: str, right: str) -> None:
        if (left, right) != (self._left, self._right):
            self._left, self._right = left, right
            self.refresh()

    def render(self) -> Text:
        width = self.content_size.width
        right = Text(self._right, style="bold")
        room = max(width - len(self._right) - 1, 0)
        left = self._left if len(self._left) <= room else self._left[: max(room - 1, 0)] + "…"
        return Text(left) + Text(" " * max(width - len(left) - len(self._right), 1)) + right
