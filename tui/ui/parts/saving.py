"""Files: the whole lab (ctrl+s), the curves as CSV, the screen as SVG, under timestamped
names in the app's folder (served: downloads)."""

from __future__ import annotations

from pathlib import Path

from tui.lab.exports import write_curves
from tui.ui.parts.base import Part, needs_simulation

#: how many times (20 ms apart) an export waits for the toasts to leave the screen
TOAST_WAITS = 50


class Saving(Part):
    """Files: the lab, the curves, the screen."""


    def file(self, suffix: str) -> Path:
        """A new file's name in the lab's folder (never one that exists)."""
        return self.lab.files.new_file(self.lab.lab_name, suffix)

    def written(self, path: Path, said: str = "") -> None:
        self.lab.files.deliver(self.lab.app, path, said)

    @needs_simulation
    def save_lab(self) -> None:
        """The whole lab to NAME-TIMESTAMP.npz (tabrl-tui --load FILE resumes it); in draw
        mode, the map as drawn to a map file."""
        from tui.lab.labfile import save

        if self.lab.drawing:
            self.lab.painter.save_map()
            return
        app = {"speed": self.lab.speed, "view": self.lab.view, "focused": self.lab.focused_lane}
        try:  # (between fast-forward chunks: the file holds whole episodes)
            path = save(self.lab.simulation, self.file(".npz"), app)
        except (OSError, ValueError) as exc:
            self.lab.notify(f"not saved: {exc}", severity="error")
            return
        self.written(path, f"saved {path} (tabrl-tui --load {path.name})")

    @needs_simulation
    def export_curves(self) -> None:
        """Every agent's episode returns and lengths as CSV."""
        path = self.file("-curves.csv")
        try:
            write_curves(path, self.lab.simulation)
        except OSError as exc:
            self.lab.notify(f"not written: {exc}", severity="error")
            return
        self.written(path)

    def export_screen(self) -> None:
        """The screen as SVG (Textual's screenshot), without the toasts over it (an earlier
        export's "wrote ..." landed in the next one): they go first, the picture is taken
        once the screen is drawn without them."""
        path = self.file(".svg")

        def take() -> None:
            try:
                self.lab.app.save_screenshot(path.name, str(path.parent))
            except OSError as exc:
                self.lab.notify(f"not written: {exc}", severity="error")
            else:
                self.written(path)

        app = self.lab.app
        app.clear_notifications()

        def when_clear(tries: int = 0) -> None:  # (the toasts leave a frame or two later)
            if app.screen.query("Toast") and tries < TOAST_WAITS:
                self.lab.set_timer(0.02, lambda: when_clear(tries + 1))
                return
            take()

        self.lab.call_after_refresh(when_clear)
