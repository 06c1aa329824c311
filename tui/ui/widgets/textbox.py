"""TextBox: a Static that costs nothing when its text is unchanged.

``Static.update`` asks for a new layout of the whole screen by default, and a layout
repaints every widget: at 20 steps a second that was most of the app's CPU. A TextBox
redraws only when its text changes, and asks for a layout only when the number of rows the
text wraps to changes (the only way its size can change)."""

from __future__ import annotations

from rich.text import Text
from textual.widgets import Static


class TextBox(Static):
    """Plain text (no markup), shown with :meth:`show`."""

    def __init__(self, text: str = "", **kwargs: object) -> None:
        super().__init__(text, markup=False, **kwargs)  # type: ignore[arg-type]
        self._text = text
        self._rows = -1

    @property
    def text(self) -> str:
        return self._text

    def show(self, text: str) -> None:
        if text == self._text and self._rows >= 0:
            return
        rows = self._count_rows(text)
        layout = rows != self._rows
        self._text, self._rows = text, rows
        self.update(text, layout=layout)

    def _count_rows(self, text: str) -> int:
        width = self.content_size.width
        if width <= 0:
            return -1  # not laid out yet: the next show lays out again
        lines = text.split("\n")
        if all(len(line) <= width for line in lines):  # nothing wraps: the common case
            return len(lines)
        return len(Text(text).wrap(self.app.console, width))

    def on_resize(self) -> None:
        self._rows = -1  # the wrap changes with the width
