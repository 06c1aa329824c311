"""A preset's claim, checked on the averaged curves and said with its numbers.

A scenario file states its claim in words (its opening comment) and, for the app to check,
as ``[[check]]`` tables::

    [[check]]
    measure = "return"            # any measure of tui.lab.measures
    episodes = "last 100"         # or "first 50", or "all"; a time-step measure: step = N
    agent = "SARSA"               # the agent the check is about (its label)
    above = "Q-learning"          # ... whose value is above this agent's ...
    by = 0                        # ... by more than this (default 0)
    # or a range instead of a comparison:
    # at-least = 70
    # at-most = 40

Evaluated on R runs of each agent (the app's background average), a check reads
"✓ SARSA -25.9 above Q-learning -50.1 (return, last 100 episodes, 100 runs)". Nothing here
imports textual.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any

import numpy as np

from agents.records import Episodes
from tui.lab.measures import Measure, per_run_over, per_step

KEYS = ("measure", "episodes", "step", "agent", "above", "by", "at-least", "at-most")


class CheckError(ValueError):
    """A [[check]] table that cannot be used (a one-line message)."""


@dataclass(frozen=True)
class Check:
    measure: str
    episodes: str
    """"all", "first N" or "last N" """
    agent: str
    above: str | None = None
    by: float = 0.0
    at_least: float | None = None
    at_most: float | None = None
    step: int | None = None
    """a time-step measure (episodes, cumulative-reward): its value at this step"""

    @classmethod
    def of(cls, table: Any, where: str) -> Check:
        if not isinstance(table, dict):
            raise CheckError(f"{where}: a [[check]] must be a table")
        unknown = [k for k in table if k not in KEYS]
        if unknown:
            raise CheckError(f"{where}: unknown key {unknown[0]!r}; valid: {', '.join(KEYS)}")
        for key in ("measure", "agent"):
            if not isinstance(table.get(key), str) or not table[key].strip():
                raise CheckError(f"{where}: {key} must be a non-empty string")
        episodes = str(table.get("episodes", "all"))
        _window(episodes, where)
        numbers = {}
        for key in ("by", "at-least", "at-most"):
            value = table.get(key)
            if value is not None and (isinstance(value, bool) or not isinstance(value, (int, float))
                                      or not math.isfinite(value)):
                raise CheckError(f"{where}: {key} must be a number, got {value!r}")
            numbers[key] = None if value is None else float(value)
        above = table.get("above")
        if above is not None and (not isinstance(above, str) or not above.strip()):
            raise CheckError(f"{where}: above must be an agent's label, got {above!r}")
        ranged = numbers["at-least"] is not None or numbers["at-most"] is not None
        if above is None and not ranged:
            raise CheckError(f"{where}: a check needs above = AGENT, at-least or at-most")
        if above is not None and ranged:
            raise CheckError(f"{where}: give above = AGENT or a range (at-least, at-most), not "
                             f"both: write two checks")
        if above is None and numbers["by"] is not None:
            raise CheckError(f"{where}: by belongs to a check with above")
        if numbers["at-least"] is not None and numbers["at-most"] is not None \
                and numbers["at-least"] > numbers["at-most"]:
            raise CheckError(f"{where}: at-least {numbers['at-least']:g} is above at-most "
                             f"{numbers['at-most']:g}: nothing could pass")
        step = table.get("step")
        if step is not None and (isinstance(step, bool) or not isinstance(step, int)
                                 or step < 0):
            raise CheckError(f"{where}: step must be an integer >= 0, got {step!r}")
        from tui.lab.measures import KINDS, MeasureError, check_name

        name = table["measure"].strip()
        try:
            base = check_name(name)
        except MeasureError as exc:
            raise CheckError(f"{where}: measure: {exc}") from None
        per_step = KINDS[base].per_step
        if per_step and step is None:
            raise CheckError(f"{where}: {name} is against time steps: give step = N, not "
                             f"episodes")
        if not per_step and step is not None:
            raise CheckError(f"{where}: step belongs to a measure against time steps (episodes, "
                             f"cumulative-reward); {name} is per episode: give episodes")
        return cls(name, episodes, table["agent"].strip(), None if above is None else above.strip(),
                   numbers["by"] or 0.0, numbers["at-least"], numbers["at-most"], step)

    def table(self) -> dict[str, Any]:
        """The check as its [[check]] table (what :meth:`of` reads)."""
        out: dict[str, Any] = {"measure": self.measure}
        if self.step is not None:
            out["step"] = self.step
        else:
            out["episodes"] = self.episodes
        out["agent"] = self.agent
        if self.above is not None:
            out["above"] = self.above
            if self.by:
                out["by"] = self.by
        if self.at_least is not None:
            out["at-least"] = self.at_least
        if self.at_most is not None:
            out["at-most"] = self.at_most
        return out

    def against(self, labels: list[str], episodes: int | None, where: str) -> None:
        """CheckError where the check names an agent the experiment does not have, or a
        window longer than its ``episodes`` (None: not known here)."""
        for who in (self.agent, self.above):
            if who is not None and who not in labels:
                raise CheckError(f"{where}: no agent {who!r} here (the agents: "
                                 f"{', '.join(labels)})")
        kind, n = _window(self.episodes, where)
        if episodes is not None and self.step is None and kind != "all" and n > episodes:
            raise CheckError(f"{where}: episodes {self.episodes!r}, but the experiment runs "
                             f"{episodes:,} episode{'s' if episodes != 1 else ''}")


def _window(text: str, where: str = "check") -> tuple[str, int]:
    parts = text.split()
    if parts == ["all"]:
        return "all", 0
    if len(parts) == 2 and parts[0] in ("first", "last") and parts[1].isdigit() \
            and int(parts[1]) > 0:
        return parts[0], int(parts[1])
    raise CheckError(f"{where}: episodes must be 'all', 'first N' or 'last N', got {text!r}")


def value_over(measure: Measure, runs: Episodes, episodes: str, step: int | None = None) -> float:
    """The measure's mean over the window of episodes, per run, averaged over runs (as
    :func:`~tui.lab.measures.summary` averages); a
    time-step measure's mean over runs at ``step`` (a run that ended before it counts
    what it had done)."""
    if measure.per_step:
        if step is None:
            raise CheckError(f"{measure.name} is against time steps: the check needs step = N")
        return float(per_step(measure, runs, np.array([step]))[:, 0].mean())
    kind, n = _window(episodes)
    part = slice(None) if kind == "all" else slice(0, n) if kind == "first" else slice(-n, None)
    per = per_run_over(measure, runs, part)  # (as train's table averages: per run, then runs)
    return float(per.mean()) if per.size else math.nan


@dataclass(frozen=True)
class Outcome:
    holds: bool
    text: str


def evaluate(check: Check, measure: Measure, runs_by_label: dict[str, Episodes]) -> Outcome:
    """Whether the check holds on these runs, said with its numbers."""
    if check.agent not in runs_by_label or (check.above and check.above not in runs_by_label):
        missing = check.agent if check.agent not in runs_by_label else check.above
        return Outcome(False, f"? no agent {missing!r} to check")
    unit = "%" if measure.share else ""
    runs = runs_by_label[check.agent]
    mine = value_over(measure, runs, check.episodes, check.step)
    count = runs.returns.shape[0]
    span = f"step {check.step:,}" if measure.per_step else _span(check.episodes)
    where = f"({measure.label}, {span}, {count:,} runs)"
    # the numbers in the precision of the check's own (0.0125: four decimals)
    digits = max([1, *(_decimals(x) for x in (check.by, check.at_least, check.at_most)
                       if x is not None)])
    if check.above is not None:
        other = value_over(measure, runs_by_label[check.above], check.episodes, check.step)
        holds = mine > other + check.by
        margin = f" by more than {check.by:g}" if check.by else ""
        text = (f"{check.agent} {mine:.{digits}f}{unit} above {check.above} "
                f"{other:.{digits}f}{unit}{margin} {where}")
        return Outcome(holds, text)
    holds = (check.at_least is None or mine >= check.at_least) and \
        (check.at_most is None or mine <= check.at_most)
    bound = " and ".join(x for x in (
        f"at least {check.at_least:g}{unit}" if check.at_least is not None else "",
        f"at most {check.at_most:g}{unit}" if check.at_most is not None else "") if x)
    return Outcome(holds, f"{check.agent} {mine:.{digits}f}{unit}, {bound} {where}")


def _span(episodes: str) -> str:
    kind, n = _window(episodes)
    if kind == "all":
        return "all episodes"
    return f"the {kind} episode" if n == 1 else f"{kind} {n} episodes"


def _decimals(x: float) -> int:
    """How many decimals ``x`` is written with (0.0125: 4; 95: 0), at most 6."""
    text = f"{x:.6f}".rstrip("0")
    return len(text.split(".")[1]) if "." in text else 0
