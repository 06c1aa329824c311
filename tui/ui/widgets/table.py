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
from tui.ui.widgets.lane_view import LaneView, Line

GREY = colors.style("#bbbbbb", None)


class TableView(LaneView):
    """The table of one lane."""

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
        visits = agent.visit_counts
        names = layout.state_names or tuple(str(s) for s in range(layout.n_states))
        n_show = min(layout.n_states, max(self.size.height - 2, 1))
        valid = np.ones_like(q, dtype=bool) if lane.action_mask is None else lane.action_mask
        values = np.log1p(visits.astype(float)) if self.view == "visits" else q
        seen = (visits > 0) & valid
        lo, hi = self.scale(values, seen)
        col_w = max(min((self.size.width - 8) // max(layout.n_actions, 1), 8), 4)
        digits = 2 if col_w >= 6 else 1
        absorbing = self._absorbing()
        head = [Segment("state ".rjust(7), GREY)]
        head += [Segment(layout.action_glyphs[a].center(col_w), GREY)
                 for a in range(layout.n_actions)]
        lines: list[Line] = [tuple(head)]
        for s in range(n_show):
            here = lane.position == s
            cursor = self.show_cursor and self.cursor[0] == s
            label = (("[" if cursor else " ") + names[s][:4].rjust(4) + ("●" if here else " ")
                     + ("]" if cursor else " "))
            line = [Segment(label, colors.style(colors.AGENT_MARK if here else "#dddddd", None))]
            if absorbing[s]:
                line.append(Segment("terminal".center(col_w), colors.style("#777777", None)))
                lines.append(tuple(line))
                continue
            best = set(agent.greedy_actions(s, valid[s])) if seen[s].any() else set()
            for a in range(layout.n_actions):
                if not valid[s, a]:
                    line.append(Segment("—".center(col_w), colors.style("#555555", None)))
                    continue
                bg = colors.heat(p.fraction(float(values[s, a]), lo, hi)) if seen[s, a] \
                    else colors.UNSEEN
                text = (p.compact(float(visits[s, a])) if self.view == "visits"
                        else f"{float(q[s, a]):.{digits}f}")
                line.append(Segment(text[:col_w].center(col_w),
                                    colors.style(colors.contrast(bg), bg, a in best)))
            lines.append(tuple(line))
        label = "visits" if self.view == "visits" else "Q(s,a)"
        if self.view == "visits":
            lo, hi = float(np.expm1(lo)), float(np.expm1(hi))
        lines.append(tuple(p.legend(label, lo, hi)))
        return lines
