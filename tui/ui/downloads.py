"""Where the lab's files go: a folder on this machine, or, served to a browser, a private
folder whose files are delivered to the browser as downloads (nobody names a path)."""

from __future__ import annotations

from pathlib import Path

from textual.app import App

from tui.lab.files import new_path


class Files:
    """The folder files are written to, and how the person hears of each."""

    def __init__(self, folder: Path | None = None) -> None:
        self.folder = folder or Path.cwd()
        """where saved labs and exports go"""
        self.web = False
        """served (tabrl-tui serve): files go to the browser as downloads"""

    def use_downloads(self) -> None:
        """Files from now on: written to a private folder, then delivered to the browser."""
        import atexit
        import shutil
        import tempfile

        self.web = True
        self.folder = Path(tempfile.mkdtemp(prefix="tabrl-web-"))
        atexit.register(shutil.rmtree, self.folder, ignore_errors=True)

    def new_file(self, stem: str, suffix: str) -> Path:
        """A new file's name in the folder (never one that exists)."""
        return new_path(self.folder, stem, suffix)

    def deliver(self, app: App[None], path: Path, said: str = "") -> None:
        """Say where a file went: ``said`` (default: "wrote PATH"), or, served, a download
        of it."""
        if self.web:
            app.deliver_binary(path, save_filename=path.name)
            app.notify(f"downloading {path.name}")
        else:
            app.notify(said or f"wrote {path}")
