"""tabrl-tui: the terminal app over agents/ and envs/."""

__version__ = "0.1.0"
