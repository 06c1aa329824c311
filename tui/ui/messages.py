"""News the fast-forward worker sends the lab screen from its thread (``post_message`` is
thread-safe): a frame to draw, and the simulation handed back."""

from __future__ import annotations

import threading
from dataclasses import dataclass

from textual.message import Message


@dataclass
class FastFrame(Message):
    """The worker's news after a chunk: ``steps`` trained so far. The worker waits on
    ``drawn`` until the screen has drawn the simulation as it is, so nothing else ever
    touches the simulation while the worker has it."""

    steps: int
    drawn: threading.Event


@dataclass
class FastStopped(Message):
    """The worker has handed the simulation back."""
