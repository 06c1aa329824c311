"""A prediction study: ``[[predict]]`` tables, each a learner of a fixed policy's values
(:mod:`agents.prediction`) with its settings, any of them a list (a sweep: every
combination is a row), run on the scenario's world for its runs and episodes; the
measure is ``rms``, the root-mean-square error over the non-terminal states against the
true values, after each episode, averaged over the runs::

    env = "random-walk-19"
    runs = 100
    episodes = 10

    [[predict]]
    method = "n-step-td"          # td-0, mc, n-step-td, td-lambda, lambda-return,
    n = [1, 2, 4, 8]              # true-online-td, batch-td, batch-mc
    alpha = [0.0, 0.2, 0.4]
    initial = 0.0                 # V before the first episode (Example 6.2: 0.5)

The world must be a random walk (its policy: left and right alike; its true values from
its exact model). A study's claims are ``[[check]]`` tables on ``measure = "rms"``: one
row's mean error above another's (``agent``, ``above``, their labels), or, over a sweep,
the setting whose best (over the rest) is lowest (``best-of = "n"``, with ``at-least`` and
``at-most``). Nothing here imports textual.
"""

from __future__ import annotations

import itertools
import math
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from agents.prediction import METHODS, TRACES, Settings
from tui.lab.checks import Outcome, bounds, judge, span_of, window

#: the keys of a [[predict]] table, and the ones that may hold a list
KEYS = ("method", "alpha", "n", "lambda", "trace", "initial", "gamma", "label")
LISTS = ("alpha", "n", "lambda")
#: what each method is called in a row's label
NAMES = {"td-0": "TD(0)", "mc": "MC", "n-step-td": "{n}-step TD", "td-lambda": "TD(λ {lam:g})",
         "lambda-return": "λ-return (λ {lam:g})", "true-online-td": "true online TD(λ {lam:g})",
         "batch-td": "batch TD(0)", "batch-mc": "batch MC"}
#: the measure of a prediction study
RMS = "rms"
#: the book's figures clip their error axis here (Figures 7.2, 12.3, 12.6, 12.8)
CLIP = 0.55
MAX_ROWS = 2_000
#: runs x episodes at most (every step of every episode is kept)
MAX_EPISODES = 1_000_000


class PredictError(ValueError):
    """A [[predict]] table that cannot be run (a one-line message)."""


@dataclass(frozen=True)
class Row:
    """One setting of one learner: its label, its settings, what the study varies in it."""

    label: str
    settings: Settings
    varied: dict[str, Any] = field(default_factory=dict)


def _number(value: Any, key: str, where: str, whole: bool = False) -> float | int:
    if isinstance(value, bool) or not isinstance(value, (int, float)) or \
            not math.isfinite(value) or (whole and not isinstance(value, int)):
        kind = "an integer" if whole else "a number"
        raise PredictError(f"{where}: {key} must be {kind}, got {value!r}")
    return value


def rows_of(tables: Any, where: str) -> list[Row]:
    """The rows the [[predict]] tables make (PredictError naming the table for a bad one)."""
    if not isinstance(tables, list) or not tables or not all(isinstance(t, dict) for t in tables):
        raise PredictError(f"{where}: predict must be an array of tables: write [[predict]]")
    made: list[tuple[str, Settings, dict[str, Any], str | None]] = []
    for i, table in enumerate(tables, start=1):
        here = f"{where}: [[predict]] {i}"
        unknown = [k for k in table if k not in KEYS]
        if unknown:
            raise PredictError(f"{here}: unknown key {unknown[0]!r}; valid: {', '.join(KEYS)}")
        method = table.get("method")
        if method not in METHODS:
            raise PredictError(f"{here}: method must be one of {', '.join(METHODS)}, got "
                               f"{method!r}")
        trace = table.get("trace", "accumulating")
        if trace not in TRACES:
            raise PredictError(f"{here}: trace must be one of {', '.join(TRACES)}, got {trace!r}")
        lists: dict[str, list[Any]] = {}
        for key in LISTS:
            value = table.get(key, {"alpha": 0.1, "n": 1, "lambda": 0.0}[key])
            items = value if isinstance(value, list) else [value]
            if not items:
                raise PredictError(f"{here}: {key} is an empty list")
            lists[key] = [_number(v, key, here, whole=key == "n") for v in items]
        initial = _number(table.get("initial", 0.0), "initial", here)
        gamma = _number(table.get("gamma", 1.0), "gamma", here)
        label = table.get("label")
        if label is not None and (not isinstance(label, str) or not label.strip()):
            raise PredictError(f"{here}: label must be a non-empty string")
        for alpha, n, lam in itertools.product(lists["alpha"], lists["n"], lists["lambda"]):
            try:
                settings = Settings(method, float(alpha), float(gamma), int(n), float(lam),
                                    trace, float(initial))
            except ValueError as exc:
                raise PredictError(f"{here}: {exc}") from None
            own = {"alpha": alpha, "n": n, "lambda": lam}
            made.append((method, settings, own, label))
            if len(made) > MAX_ROWS:
                raise PredictError(f"{here}: more than {MAX_ROWS:,} settings in all")
    # what varies between rows: those keys, in every row that uses them
    used = {"alpha": {"td-0", "mc", "n-step-td", "td-lambda", "lambda-return",
                      "true-online-td"},
            "n": {"n-step-td"}, "lambda": {"td-lambda", "lambda-return", "true-online-td"}}
    varying = [k for k in LISTS if len({own[k] for m, _, own, _ in made if m in used[k]}) > 1]
    rows = []
    for method, settings, own, label in made:
        varied = {k: own[k] for k in varying if method in used[k]}
        base = label or NAMES[method].format(n=settings.n, lam=settings.lam)
        if method in ("td-lambda",) and settings.trace == "replacing":
            base += ", replacing"
        shown = [f"α {settings.alpha:g}"] if method in used["alpha"] else []
        rows.append(Row(f"{base} {' '.join(shown)}".strip(), settings, varied))
    labels = [row.label for row in rows]
    if len(set(labels)) != len(labels):
        twice = next(x for x in labels if labels.count(x) > 1)
        raise PredictError(f"{where}: two rows are both {twice!r}: give one a label")
    return rows


@dataclass(frozen=True)
class Result:
    """A row's errors: (R, E + 1) RMS per run before the first episode and after each."""

    row: Row
    errors: np.ndarray
    seconds: float
    first_run: np.ndarray | None = None
    """(E + 1, S) the first run's values before the first episode and after each (Example
    6.2's left panel)"""
    truth: np.ndarray | None = None
    """(S,) the true values"""

    @property
    def curve(self) -> np.ndarray:
        """The mean over runs, per episode (episode 0: before any)."""
        return self.errors.mean(axis=0)

    def per_run_mean(self) -> np.ndarray:
        """Each run's error averaged over its episodes 1 .. E (the figures' measure)."""
        return self.errors[:, 1:].mean(axis=1)

    @property
    def mean(self) -> float:
        return float(self.per_run_mean().mean())

    def ci(self) -> tuple[float, float]:
        per = self.per_run_mean()
        half = 1.96 * float(per.std(ddof=1)) / math.sqrt(per.size) if per.size > 1 else math.nan
        return self.mean - half, self.mean + half


def run_rows(rows: list[Row], env: Any, runs: int, episodes: int, seed: int,
             progress: Any = None) -> list[Result]:
    """Every row on the same episodes of the walk's random policy (drawn once: the policy
    is fixed, so what is learnt does not change them)."""
    import time

    import envs
    from agents.prediction import learn, random_walk_policy, rms, walks

    unwrapped = env.unwrapped
    if not isinstance(unwrapped, envs.RandomWalkEnv):
        raise PredictError("a prediction study runs on a random walk (random-walk, "
                           "random-walk-19, or tabrl/RandomWalk-v0 with its arguments)")
    model = envs.transition_model(env)
    if runs * episodes > MAX_EPISODES:
        raise PredictError(f"{runs:,} runs x {episodes:,} episodes: a prediction study keeps "
                           f"every step of every episode; at most {MAX_EPISODES:,} in all")
    try:
        drawn = walks(model, random_walk_policy(model.n_states), runs, episodes, seed)
    except ValueError as exc:
        raise PredictError(str(exc)) from None
    ends = unwrapped.terminal_states
    row_states = range(1, model.n_states - 1)
    out = []
    truths: dict[float, np.ndarray] = {}
    for i, row in enumerate(rows):
        started = time.perf_counter()
        gamma = row.settings.gamma
        if gamma not in truths:
            truths[gamma] = unwrapped.true_values(gamma)
        values = learn(drawn, row.settings, ends)
        errors = rms(values, truths[gamma], row_states)
        out.append(Result(row, errors, time.perf_counter() - started, values[0].copy(),
                          truths[gamma]))
        if progress is not None:
            progress(i + 1)
    return out


#: the episodes after which Example 6.2's left panel shows the values
SNAPSHOTS = (0, 1, 10, 100)


def panel_row(results: list[Result]) -> Result | None:
    """The row whose first run the left panel shows: TD(0) at alpha 0.1 (the example's),
    else the first TD(0) row, else none."""
    td = [r for r in results if r.row.settings.method == "td-0" and r.first_run is not None]
    return next((r for r in td if r.row.settings.alpha == 0.1), td[0] if td else None)


# -- the claims ------------------------------------------------------------------------
def check(check_: Any, results: list[Result]) -> Outcome:
    """A [[check]] on ``rms``: a row's error (averaged over its ``episodes`` window and the
    runs) above another's, in a range, or, with ``best_of``, where a sweep is best."""
    by = {r.row.label: r for r in results}
    if check_.best_of is not None:
        return _best(check_, results)
    if check_.agent not in by or (check_.above is not None and check_.above not in by):
        missing = check_.agent if check_.agent not in by else check_.above
        return Outcome(False, f"? no row {missing!r} to check")
    runs = by[check_.agent].errors.shape[0]
    other = None if check_.above is None else _over(by[check_.above], check_.episodes)
    verdict = judge(check_, _over(by[check_.agent], check_.episodes), other,
                    f"(RMS error, {span_of(check_.episodes)}, {runs:,} runs)",
                    lambda x: f"{x:.3f}" if math.isfinite(x) else "diverged")
    return verdict


def _over(result: Result, episodes: str) -> float:
    return float(result.errors[:, 1:][:, window(episodes)].mean())


def _best(check_: Any, results: list[Result]) -> Outcome:
    key = check_.best_of
    best: dict[Any, tuple[float, str]] = {}
    for result in results:
        if key not in result.row.varied:
            continue
        value = result.row.varied[key]
        mean = result.mean
        if math.isfinite(mean) and (value not in best or mean < best[value][0]):
            best[value] = (mean, result.row.label)
    if not best:
        return Outcome(False, f"? no row varies {key}")
    winner = min(best, key=lambda v: best[v][0])
    holds = (check_.at_least is None or winner >= check_.at_least) and \
        (check_.at_most is None or winner <= check_.at_most)
    bound = bounds(check_)
    others = ", ".join(f"{key} {v:g}: {best[v][0]:.3f}" for v in sorted(best))
    return Outcome(holds, f"best {key} {winner:g} ({best[winner][1]}, RMS {best[winner][0]:.3f}), "
                          f"{bound}; the best of each: {others}")
