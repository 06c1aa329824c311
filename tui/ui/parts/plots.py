"""The curves: the measure they show, their span, and the average of R runs beside the live
run (computed in the background: tui/ui/averaging.py), with the claim checked on it."""

from __future__ import annotations

from agents.records import Episodes
from tui.lab.checks import Outcome
from tui.lab.series import app_measures, watched_spec
from tui.ui.parts.base import DEFAULT_AVERAGE, Part
from tui.ui.widgets.curves import SPANS


class Plots(Part):
    """The curves: their measure, span and average."""


    def measures(self) -> tuple[str, ...]:
        """What ``m`` cycles through on this experiment's worlds."""
        has_goal = any(lane.watch.goal is not None for lane in self.lab.simulation.lanes)
        return app_measures(self.lab.simulation.watching, has_goal)

    def adopt_measure(self) -> str:
        """The lanes watch the state the experiment's measure (or its checks) name; the
        measure the curves open with: the experiment's, where the app can draw it here."""
        about = self.lab.about
        self.lab.simulation.watch_measure(
            watched_spec(about.metric, tuple(c.measure for c in about.checks)))
        return about.metric if about.metric in self.measures() else "return"

    def measure_label(self) -> str:
        """The measure as the curves name it on the first lane's world ("% left from A")."""
        from tui.lab.measures import MeasureError

        try:
            return self.lab.simulation.lanes[0].measure(self.lab.measure).label
        except (MeasureError, IndexError):
            return ""

    def next_measure(self) -> None:
        measures = self.measures()
        at = measures.index(self.lab.measure) if self.lab.measure in measures else -1
        self.lab.measure = measures[(at + 1) % len(measures)]

    def average(self) -> None:
        """The averaged curves on (R runs of each agent's settings) or off."""
        self.lab.average = 0 if self.lab.average else (self.lab.about.average or DEFAULT_AVERAGE)

    def average_stale(self) -> None:
        """The settings changed: what was averaged no longer holds; average again."""
        self.lab.averager.restart(self.lab.average, self.lab.simulation, self.lab.about)

    @property
    def averages(self) -> dict[int, Episodes]:
        """Each lane's averaged runs, by lane index, as far as they are done."""
        return self.lab.averager.results

    @property
    def claims(self) -> list[Outcome]:
        """The experiment's checks on the average, once every agent's is done."""
        return self.lab.averager.claims

    def next_span(self) -> None:
        self.lab.span = SPANS[(SPANS.index(self.lab.span) + 1) % len(SPANS)]

    def curves_changed(self) -> None:
        """What the curves show changed (measure, span, average): redraw them now, or at
        the fast-forward's next frame."""
        if self.lab.simulation_free:
            self.lab.redraw_curves()
        else:
            self.lab.curves_dirty = True

    def average_changed(self) -> None:
        self.average_stale()

    def span_changed(self) -> None:
        self.curves_changed()

    def measure_changed(self) -> None:
        self.curves_changed()
