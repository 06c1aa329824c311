"""The book's figure beside the live run: R runs of each agent's current settings on the
compiled engine, from a fresh world, with the very seeds ``tabrl-tui train`` gives its rows,
so the mean the app draws is the mean ``train`` reports (tested). Nothing here imports
textual; the app runs :func:`average_runs` in a worker thread, one agent after another.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass
from typing import Any

import numpy as np

import envs
from agents.records import Episodes
from tui.lab.checks import Check, Outcome, evaluate, evaluate_greedy
from tui.lab.config import ResolvedAgent
from tui.lab.measures import Measure, resolve_on
from tui.lab.settings import EPISODE_CAP


class Cancelled(Exception):
    """The average was asked to stop (a setting changed, or it was switched off)."""


@dataclass(frozen=True)
class AverageJob:
    """One agent's average: which lane, its settings, its seed (train's row seed)."""

    index: int
    spec: ResolvedAgent
    seed: int


def row_seed(seed: int, index: int) -> int:
    """The batch seed of row ``index`` of ``tabrl-tui train --seed SEED`` (one row per
    agent, in order)."""
    return int(np.random.SeedSequence([seed, index]).generate_state(1)[0])


def average_jobs(seed: int, specs: list[ResolvedAgent]) -> list[AverageJob]:
    return [AverageJob(i, spec, row_seed(seed, i)) for i, spec in enumerate(specs)]


def measure_on(spec: ResolvedAgent, text: str) -> Measure:
    """The measure ``text`` names, on the agent's world (MeasureError if it cannot be)."""
    env = envs.make(spec.env, **spec.env_args)
    return resolve_on(text, envs.layout(env), envs.transition_model(env),
                      envs.goal_states(env) is not None)


def average_runs(job: AverageJob, runs: int, episodes: int,
                 stop: Callable[[], bool] = lambda: False, watch: str | None = None) -> Any:
    """``runs`` runs of ``episodes`` episodes of the job's agent, as train runs its row
    (a :class:`agents.batch.BatchResult`: the episodes, and the greedy episodes after)
    (ValueError where the world has no table the engine can run; Cancelled once ``stop``
    says so, checked between chunks of runs). ``watch``: a measure with a state
    (``action-share:A:left``) whose state the engine watches (the numbers do not change)."""
    from agents.batch import run_batch

    spec = job.spec
    if spec.file is not None:
        raise ValueError("your own agent runs in Python: it is not averaged in the background "
                         "(tabrl-tui train averages it)")
    if spec.step is not None:
        raise ValueError("your step compiles in the process that runs it, and the lab keeps "
                         "that free: tabrl-tui train --agent step:... averages it, compiled")
    env = envs.make(spec.env, **spec.env_args)
    model = envs.transition_model(env)
    if not model.exact:
        raise ValueError(f"the batch engine needs a full transition model: {model.note}")
    template = spec.make_agent(model.n_states, model.n_actions)
    probe = None
    if watch is not None:
        measure = measure_on(spec, watch)
        if measure.state is not None:
            probe = (measure.state, measure.action or 0)

    def progress(_done: int) -> None:
        if stop():
            raise Cancelled

    if stop():
        raise Cancelled
    result = run_batch(model, template, runs=runs, episodes=episodes, seed=job.seed,
                       max_steps=EPISODE_CAP, goal_states=envs.goal_states(env),
                       chunk_runs=max(1, runs // 20), progress=progress, probe=probe)
    return result


def check_claims(checks: tuple[Check, ...], specs: list[ResolvedAgent],
                 results: dict[int, Episodes], greedy: dict[int, Any] | None = None
                 ) -> list[Outcome]:
    """Each check on the averaged runs (by lane index, labels from ``specs``); a
    greedy-steps check on ``greedy`` (by lane index: each run's greedy episodes after
    training, :class:`agents.batch.Greedy`)."""
    by_label = {specs[i].label: runs for i, runs in results.items() if i < len(specs)}
    greedy_by_label = {specs[i].label: g for i, g in (greedy or {}).items()
                       if i < len(specs) and g is not None}
    out = []
    for check in checks:
        if check.greedy_steps is not None:
            if check.agent not in greedy_by_label:
                out.append(Outcome(False, f"? {check.agent}: no greedy episodes to check"))
            else:
                out.append(evaluate_greedy(check, greedy_by_label[check.agent]))
            continue
        try:
            measure = measure_on(specs[0], check.measure)
        except ValueError as exc:
            out.append(Outcome(False, f"? {check.measure}: {exc}"))
            continue
        needs_probe = measure.state is not None
        if needs_probe and any(r.visits is None for r in by_label.values()):
            out.append(Outcome(False, f"? {check.measure}: not watched in this average"))
            continue
        out.append(evaluate(check, measure, by_label))
    return out
