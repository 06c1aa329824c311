"""The lab screen's parts (see :mod:`tui.ui.parts.base`)."""
