"""The Textual app: the App, its screens and widgets, painting and colours.

It draws what :mod:`tui.lab` holds and sends the user's keys back to it; no TD arithmetic
and no env geometry live here.
"""
