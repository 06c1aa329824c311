"""A preset's claim, checked on the averaged curves and said with its numbers.

A scenario file states its claim in words (its opening comment) and, for the app to check,
as ``[[check]]`` tables::

    [[check]]
    measure = "return"            # any measure of tui.lab.measures
    episodes = "last 100"         # or "first 50", "2-10", "all"; a time-step measure: step = N
    agent = "SARSA"               # the agent the check is about (its label)
    above = "Q-learning"          # ... whose value is above this agent's ...
    by = 0                        # ... by more than this (default 0)
    # or "times = 3": above it by a factor (more than three times it)
    # or a range instead of a comparison:
    # at-least = 70
    # at-most = 40

and, of the final tables, where the greedy policy leads (the greedy episodes after
training, as ``train``'s greedy column runs them; no measure)::

    [[check]]
    agent = "Q-learning"
    greedy-steps = 13             # each run's greedy episodes reach a goal in <= 13 steps
    in-runs = 100                 # ... in at least this % of the runs (default 100)

Evaluated on R runs of each agent (the app's background average), a check reads
"✓ SARSA -25.9 above Q-learning -50.1 (return, last 100 episodes, 100 runs)". Nothing here
imports textual.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass
from typing import Any

import numpy as np

from agents.records import Episodes
from tui.lab.measures import Measure, per_run_over, per_step

KEYS = ("measure", "episodes", "step", "agent", "above", "by", "times", "at-least", "at-most",
        "greedy-steps", "in-runs", "widening", "best-of")
#: measures a prediction study's checks read (tui.lab.predict), not a control measure
PREDICTION_MEASURES = ("rms",)
GREEDY = "greedy"
"""the measure of a greedy-steps check: the greedy episodes after training"""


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
    times: float | None = None
    """above ``above`` by this factor (more than ``times`` times its value)"""
    greedy_steps: int | None = None
    """a greedy check: the greedy episodes reach a goal in at most this many steps ..."""
    in_runs: float = 100.0
    """... in at least this % of the runs"""
    point: bool = False
    """a check of a ``[[measure]]`` study (``measure`` names one of its tables): ``above``
    at every point of it"""
    widening: bool = False
    """(a point check) and by more at the last point than at the first"""
    best_of: str | None = None
    """a prediction sweep's check: the value of this setting whose best row is lowest, in
    [at_least, at_most]"""

    @classmethod
    def of(cls, table: Any, where: str, points: tuple[str, ...] = ()) -> Check:
        """The check a [[check]] table states; ``points``: the names of the scenario's
        [[measure]] tables (a check naming one is checked at each of its points)."""
        if not isinstance(table, dict):
            raise CheckError(f"{where}: a [[check]] must be a table")
        unknown = [k for k in table if k not in KEYS]
        if unknown:
            raise CheckError(f"{where}: unknown key {unknown[0]!r}; valid: {', '.join(KEYS)}")
        if "greedy-steps" in table:
            return cls._greedy(table, where)
        if "in-runs" in table:
            raise CheckError(f"{where}: in-runs belongs to a check with greedy-steps")
        if isinstance(table.get("measure"), str) and table["measure"].strip() in points:
            return cls._point(table, where)
        if "widening" in table:
            raise CheckError(f"{where}: widening belongs to a check of a [[measure]]'s points")
        if "best-of" in table:
            return cls._best_of(table, where)
        for key in ("measure", "agent"):
            if not isinstance(table.get(key), str) or not table[key].strip():
                raise CheckError(f"{where}: {key} must be a non-empty string")
        episodes = str(table.get("episodes", "all"))
        _window(episodes, where)
        numbers = {}
        for key in ("by", "times", "at-least", "at-most"):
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
        for key in ("by", "times"):
            if above is None and numbers[key] is not None:
                raise CheckError(f"{where}: {key} belongs to a check with above")
        if numbers["by"] is not None and numbers["times"] is not None:
            raise CheckError(f"{where}: give by (a difference) or times (a factor), not both")
        if numbers["times"] is not None and numbers["times"] <= 0:
            raise CheckError(f"{where}: times must be above 0, got {numbers['times']:g}")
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
            per_step = False if name in PREDICTION_MEASURES else KINDS[check_name(name)].per_step
        except MeasureError as exc:
            raise CheckError(f"{where}: measure: {exc}") from None
        if per_step and step is None:
            raise CheckError(f"{where}: {name} is against time steps: give step = N, not "
                             f"episodes")
        if not per_step and step is not None:
            raise CheckError(f"{where}: step belongs to a measure against time steps (episodes, "
                             f"cumulative-reward); {name} is per episode: give episodes")
        return cls(name, episodes, table["agent"].strip(), None if above is None else above.strip(),
                   numbers["by"] or 0.0, numbers["at-least"], numbers["at-most"], step,
                   numbers["times"])

    @classmethod
    def _point(cls, table: dict[str, Any], where: str) -> Check:
        others = [k for k in table if k not in ("measure", "agent", "above", "by", "times",
                                                "widening")]
        if others:
            raise CheckError(f"{where}: a check of a [[measure]]'s points takes agent, above, "
                             f"by or times and widening, not {others[0]}")
        for key in ("agent", "above"):
            if not isinstance(table.get(key), str) or not table[key].strip():
                raise CheckError(f"{where}: {key} must be an agent's label")
        numbers: dict[str, float | None] = {}
        for key in ("by", "times"):
            value = table.get(key)
            if value is not None and (isinstance(value, bool) or not isinstance(value, (int, float))
                                      or not math.isfinite(value)):
                raise CheckError(f"{where}: {key} must be a number, got {value!r}")
            numbers[key] = None if value is None else float(value)
        if numbers["by"] is not None and numbers["times"] is not None:
            raise CheckError(f"{where}: give by (a difference) or times (a factor), not both")
        widening = table.get("widening", False)
        if not isinstance(widening, bool):
            raise CheckError(f"{where}: widening must be true or false, got {widening!r}")
        return cls(table["measure"].strip(), "all", table["agent"].strip(),
                   table["above"].strip(), numbers["by"] or 0.0, times=numbers["times"],
                   point=True, widening=widening)

    @classmethod
    def _best_of(cls, table: dict[str, Any], where: str) -> Check:
        others = [k for k in table if k not in ("measure", "best-of", "at-least", "at-most")]
        if others:
            raise CheckError(f"{where}: a best-of check takes measure, at-least and at-most, "
                             f"not {others[0]}")
        if table.get("measure") not in PREDICTION_MEASURES:
            raise CheckError(f"{where}: best-of checks a prediction sweep: measure = \"rms\"")
        key = table["best-of"]
        if not isinstance(key, str) or not key.strip():
            raise CheckError(f"{where}: best-of must name a setting the study varies (n, "
                             f"lambda, alpha)")
        bounds: dict[str, float | None] = {}
        for name in ("at-least", "at-most"):
            value = table.get(name)
            if value is not None and (isinstance(value, bool) or
                                      not isinstance(value, (int, float))):
                raise CheckError(f"{where}: {name} must be a number, got {value!r}")
            bounds[name] = None if value is None else float(value)
        return cls(table["measure"], "all", "", at_least=bounds["at-least"],
                   at_most=bounds["at-most"], best_of=key.strip())

    @classmethod
    def _greedy(cls, table: dict[str, Any], where: str) -> Check:
        others = [k for k in table if k not in ("agent", "greedy-steps", "in-runs")]
        if others:
            raise CheckError(f"{where}: a greedy-steps check takes agent and in-runs, not "
                             f"{others[0]}")
        if not isinstance(table.get("agent"), str) or not table["agent"].strip():
            raise CheckError(f"{where}: agent must be a non-empty string")
        steps = table["greedy-steps"]
        if isinstance(steps, bool) or not isinstance(steps, int) or steps < 1:
            raise CheckError(f"{where}: greedy-steps must be an integer >= 1, got {steps!r}")
        share = table.get("in-runs", 100)
        if isinstance(share, bool) or not isinstance(share, (int, float)) \
                or not 0 < share <= 100:
            raise CheckError(f"{where}: in-runs must be a percentage above 0, at most 100, got "
                             f"{share!r}")
        return cls(GREEDY, "all", table["agent"].strip(), greedy_steps=steps,
                   in_runs=float(share))

    def table(self) -> dict[str, Any]:
        """The check as its [[check]] table (what :meth:`of` reads)."""
        if self.greedy_steps is not None:
            return {"agent": self.agent, "greedy-steps": self.greedy_steps,
                    **({"in-runs": self.in_runs} if self.in_runs != 100 else {})}
        if self.best_of is not None:
            best: dict[str, Any] = {"measure": self.measure, "best-of": self.best_of}
            if self.at_least is not None:
                best["at-least"] = self.at_least
            if self.at_most is not None:
                best["at-most"] = self.at_most
            return best
        if self.point:
            made: dict[str, Any] = {"measure": self.measure, "agent": self.agent,
                                    "above": self.above}
            if self.by:
                made["by"] = self.by
            if self.times is not None:
                made["times"] = self.times
            if self.widening:
                made["widening"] = True
            return made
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
            if self.times is not None:
                out["times"] = self.times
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
    """("all", 0), ("first", N), ("last", N) or ("range", B) for "A-B" (episodes A to B,
    from 1: Figure 8.2's "2-10")."""
    parts = text.split()
    if parts == ["all"]:
        return "all", 0
    if len(parts) == 2 and parts[0] in ("first", "last") and parts[1].isdigit() \
            and int(parts[1]) > 0:
        return parts[0], int(parts[1])
    low, dash, high = text.strip().partition("-")
    if dash and low.isdigit() and high.isdigit() and 1 <= int(low) <= int(high):
        return "range", int(high)
    raise CheckError(f"{where}: episodes must be 'all', 'first N', 'last N' or 'A-B' "
                     f"(episodes A to B), got {text!r}")


def window(text: str) -> slice:
    """The episodes a check's window picks, as a slice of a run's episodes."""
    kind, n = _window(text)
    if kind == "range":
        return slice(int(text.strip().partition("-")[0]) - 1, n)
    return slice(None) if kind == "all" else slice(0, n) if kind == "first" else slice(-n, None)


def value_over(measure: Measure, runs: Episodes, episodes: str, step: int | None = None) -> float:
    """The measure's mean over the window of episodes, per run, averaged over runs (as
    :func:`~tui.lab.measures.summary` averages); a
    time-step measure's mean over runs at ``step`` (a run that ended before it counts
    what it had done)."""
    if measure.per_step:
        if step is None:
            raise CheckError(f"{measure.name} is against time steps: the check needs step = N")
        return float(per_step(measure, runs, np.array([step]))[:, 0].mean())
    per = per_run_over(measure, runs, window(episodes))  # (as train's table averages: per run, then runs)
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
    span = f"step {check.step:,}" if measure.per_step else span_of(check.episodes)
    where = f"({measure.label}, {span}, {count:,} runs)"
    # the numbers in the precision of the check's own (0.0125: four decimals)
    digits = max([1, *(_decimals(x) for x in (check.by, check.at_least, check.at_most)
                       if x is not None)])
    other = None if check.above is None else \
        value_over(measure, runs_by_label[check.above], check.episodes, check.step)
    return judge(check, mine, other, where, lambda x: f"{x:.{digits}f}{unit}", unit)


def judge(check: Check, mine: float, other: float | None, where: str,
          shown: Callable[[float], str], unit: str = "") -> Outcome:
    """A comparison (``other``: the ``above`` agent's value; ``by`` or ``times``) or a range
    check of the value ``mine``, said with the numbers as ``shown`` writes them and
    ``where`` they come from (a control measure's checks and a prediction study's)."""
    if other is not None:
        if check.times is not None:
            holds = mine > other * check.times
            ratio = f"{mine / other:.1f}" if other else "∞"
            return Outcome(holds, f"{check.agent} {shown(mine)}, {ratio} times {check.above}'s "
                                  f"{shown(other)}, more than {check.times:g} times {where}")
        holds = mine > other + check.by
        margin = f" by more than {check.by:g}" if check.by else ""
        return Outcome(holds, f"{check.agent} {shown(mine)} above {check.above} "
                              f"{shown(other)}{margin} {where}")
    holds = (check.at_least is None or mine >= check.at_least) and \
        (check.at_most is None or mine <= check.at_most)
    return Outcome(holds, f"{check.agent} {shown(mine)}, {bounds(check, unit)} {where}")


def bounds(check: Check, unit: str = "") -> str:
    """A range check's bounds in words: "at least 145 and at most 180"."""
    return " and ".join(x for x in (
        f"at least {check.at_least:g}{unit}" if check.at_least is not None else "",
        f"at most {check.at_most:g}{unit}" if check.at_most is not None else "") if x)


def evaluate_greedy(check: Check, greedy: Any) -> Outcome:
    """A greedy-steps check on each run's greedy episodes after training
    (:class:`agents.batch.Greedy`): a run counts where every one of its greedy episodes
    reached a goal, in at most ``greedy_steps`` steps on average."""
    assert check.greedy_steps is not None
    runs = int(greedy.reached.shape[0])
    every = greedy.reached == greedy.episodes
    steps = np.where(every, greedy.reached_steps / np.maximum(greedy.reached, 1), np.inf)
    good = int((steps <= check.greedy_steps + 1e-9).sum())
    holds = good >= check.in_runs / 100.0 * runs - 1e-9
    need = "" if check.in_runs == 100 else f", at least {check.in_runs:g}% needed"
    seen = steps[np.isfinite(steps)]
    typical = f"median {float(np.median(seen)):g} steps" if seen.size else "no goal reached"
    return Outcome(holds, f"{check.agent} greedy: a goal in at most {check.greedy_steps} steps "
                          f"in {good:,}/{runs:,} runs{need} ({typical}, after training)")


def evaluate_points(check: Check, mine: list[tuple[str, float]],
                    theirs: list[tuple[str, float]]) -> Outcome:
    """A point check on a [[measure]] study's points: ``mine`` and ``theirs`` the two
    agents' (where, mean) at each setting, in the same order."""
    if not mine or len(mine) != len(theirs):
        return Outcome(False, f"? {check.agent} and {check.above}: not the same points")
    if check.times is not None:
        margins = [a / b if b else math.inf for (_, a), (_, b) in zip(mine, theirs, strict=True)]
        every = all(m > check.times for m in margins)
        said = "by factors of " + ", ".join(f"{m:.1f}" for m in margins)
        least = f"more than {check.times:g} times each"
    else:
        margins = [a - b for (_, a), (_, b) in zip(mine, theirs, strict=True)]
        every = all(m > check.by for m in margins)
        said = "by " + ", ".join(f"{m:,.0f}" if abs(m) >= 100 else f"{m:.3g}" for m in margins)
        least = f"more than {check.by:g} each"
    holds = every and (not check.widening or margins[-1] > margins[0])
    grows = "; more at the last than at the first" if check.widening else ""
    span = f"{mine[0][0]} to {mine[-1][0]}" if len(mine) > 1 else mine[0][0]
    return Outcome(holds, f"{check.agent} above {check.above} at every point, {said} "
                          f"({least}{grows}) ({check.measure}; {span})")


def span_of(episodes: str) -> str:
    kind, n = _window(episodes)
    if kind == "all":
        return "all episodes"
    if kind == "range":
        return f"episodes {episodes.strip()}"
    return f"the {kind} episode" if n == 1 else f"{kind} {n} episodes"


def _decimals(x: float) -> int:
    """How many decimals ``x`` is written with (0.0125: 4; 95: 0), at most 6."""
    text = f"{x:.6f}".rstrip("0")
    return len(text.split(".")[1]) if "." in text else 0
