"""TableView: one agent's Q(s, a) as a table, for envs without a grid (maxbias).

A row per state, a column per action, coloured on the same heatmap as the grids; masked
actions show a dash, absorbing states (nothing is learned there) say so.
"""

from __future__ import annotations

import numpy as np
from rich.segment import Segment
from textual import events

from tui.ui import colors
from tui.ui import paint as p
from tui.ui.widgets.lane_view import LaneView, Line, model_of, traces_of

GREY = colors.style("#bbbbbb", None)


class TableView(LaneView):
    """The table of one lane."""

    def lines_wanted(self) -> tuple[int, int]:
        return 0, min(self.lane.layout.n_states, 12) + 2  # + its head and the legend

    def cursor_state(self) -> int | None:
        row = self.cursor[0]
        return row if row < self.lane.layout.n_states else None

    def move_cursor(self, d_row: int, d_col: int) -> None:
        rows = self.lane.layout.n_states
        self.cursor = (min(max(self.cursor[0] + d_row, 0), rows - 1), 0)
        self.update_frame()

    def on_click(self, event: events.Click) -> None:
        if 1 <= event.y <= self.lane.layout.n_states:
            self.cursor = (event.y - 1, 0)
            self.post_message(self.CellClicked(self.index, event.y - 1, 0))
        self.update_frame()

    def _absorbing(self) -> np.ndarray:
        model = self.lane.transition
        n = self.lane.layout.n_states
        return model.absorbing_states() if model is not None else np.zeros(n, dtype=bool)

    def build(self) -> list[Line]:
        if self.size.width <= 0 or self.size.height <= 0:
            return []
        lane = self.lane
        layout, agent = lane.layout, lane.agent
        q = agent.Q
        names = layout.state_names or tuple(str(s) for s in range(layout.n_states))
        n_show = min(layout.n_states, max(self.size.height - 2, 1))
        values, seen = self.heat()
        valid = np.ones_like(q, dtype=bool) if lane.action_mask is None else lane.action_mask
        lo, hi, below, above = self.scale(values, seen)
        absorbing = self._absorbing()
        what = {"visits": "visits", "traces": "trace e", "model": "known"}.get(self.view, "Q(s,a)")
        lines: list[Line] = [(Segment(f"  state  {what} of each action", GREY),)]
        for s in range(n_show):
            here = lane.position == s
            cursor = self.show_cursor and self.cursor[0] == s
            label = (("[" if cursor else " ") + names[s][:4].rjust(4) + ("●" if here else " ")
                     + ("]" if cursor else " "))
            line = [Segment(label, colors.style(colors.AGENT_MARK if here else "#dddddd", None))]
            if absorbing[s]:
                line.append(Segment(" terminal", colors.style("#777777", None)))
                lines.append(tuple(line))
                continue
            line += self._cells(s, np.flatnonzero(valid[s]).tolist(), values, seen, lo, hi,
                                self.size.width - len(label))
            lines.append(tuple(line))
        if self.view == "visits":
            lo, hi = float(np.expm1(lo)), float(np.expm1(hi))
        lines.append(tuple(p.legend(what, lo, hi,
                                    below, above, self.shared_scale is not None,
                                    self.size.width)))
        return lines

    def heat(self) -> tuple[np.ndarray, np.ndarray]:
        lane = self.lane
        visits = lane.agent.visit_counts
        valid = np.ones(visits.shape, dtype=bool) if lane.action_mask is None \
            else lane.action_mask
        if self.view == "traces":
            traces = traces_of(lane)
            e = np.zeros(visits.shape) if traces is None else traces
            return e, (e > 0) & valid
        if self.view == "model":
            known = model_of(lane)
            k = np.zeros(visits.shape) if known is None else known.astype(float)
            return k, (k > 0) & valid
        values = np.log1p(visits.astype(float)) if self.view == "visits" else lane.agent.Q
        return values, (visits > 0) & valid

    def _cells(self, s: int, actions: list[int], values: np.ndarray, seen: np.ndarray,
               lo: float, hi: float, width: int) -> list[Segment]:
        """State ``s``'s actions as "name value" cells, as many as fit in ``width``; the
        rest counted ("+94 more": the inspector lists the best of them)."""
        lane = self.lane
        layout, agent = lane.layout, lane.agent
        labels = [layout.action_label(s, a) for a in actions]
        shown = values if self.view == "traces" else agent.Q
        texts = [p.compact(float(agent.visit_counts[s, a])) if self.view == "visits"
                 else f"{float(shown[s, a]):.2f}".replace("-0.00", "0.00") for a in actions]
        name_w = max((len(x) for x in labels), default=1)
        value_w = max((len(x) for x in texts), default=4)
        cell_w = 1 + name_w + 1 + value_w
        fit = max(width // cell_w, 0)
        hidden = 0
        if fit < len(actions):
            fit = max((width - 10) // cell_w, 0)  # room for the count
            hidden = len(actions) - fit
        best = set(lane.greedy(s)) if seen[s].any() else set()
        out = []
        for a, label, text in list(zip(actions, labels, texts, strict=True))[:fit]:
            bg = colors.heat(p.fraction(float(values[s, a]), lo, hi)) if seen[s, a] \
                else colors.UNSEEN
            out.append(Segment(" " + label.rjust(name_w) + " ", GREY))
            out.append(Segment(text.rjust(value_w), colors.style(colors.contrast(bg), bg, a in best)))
        if hidden:
            out.append(Segment(f" +{hidden} more", GREY))
        return out
