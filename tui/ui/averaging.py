"""The lab screen's background average (``A``): R runs of each agent's current settings on
the compiled engine in a worker thread (:mod:`tui.lab.average`), handed to the curves as
they finish, and the experiment's claim checked once all are in."""

from __future__ import annotations

from collections.abc import Callable
from typing import Any

from textual.worker import get_current_worker

from agents.records import Episodes
from tui.lab.average import AverageJob, Cancelled, average_jobs, average_runs, check_claims
from tui.lab.checks import Outcome
from tui.lab.scenario import About
from tui.lab.simulation import Simulation


class Averager:
    """What is averaged, for whom, and how far it has got."""

    def __init__(self, screen: Any, changed: Callable[[], None],
                 failed: Callable[[str], None], engine: Any = None) -> None:
        self._screen = screen
        self._engine = engine
        """tui.lab.engine.Engine: the kernels, compiled in child processes where need be"""
        self._changed = changed
        self._failed = failed
        self._generation = 0
        self._lanes = 0
        self._runs = 0
        self.results: dict[int, Episodes] = {}
        """each lane's averaged runs, by lane index, as far as they are done"""
        self.claims: list[Outcome] = []
        """the experiment's checks on the average, once every agent's is done"""
        self.note = ""
        """what the average is doing, as the curves' title says it"""

    def restart(self, runs: int, simulation: Simulation, about: About) -> None:
        """Drop what was averaged (its settings no longer hold) and, with ``runs``, average
        again: every lane of ``simulation``, over ``about``'s episodes, its checks."""
        self._generation += 1
        self.results, self.claims, self.note = {}, [], ""
        self._screen.workers.cancel_group(self._screen, "average")
        self._runs, self._lanes = runs, len(simulation.lanes)
        if runs:
            jobs = average_jobs(int(simulation.config.seed),
                                [lane.spec for lane in simulation.lanes])
            self.note = f"averaging {runs:,} runs…"
            # the state the lanes watch (action-share:A:left, value:A): the engine too
            watch = simulation.watching
            generation = self._generation
            self._screen.run_worker(
                lambda: self._work(generation, jobs, runs, about, watch), thread=True,
                exclusive=True, group="average")
        self._changed()

    def _work(self, generation: int, jobs: list[AverageJob], runs: int, about: About,
              watch: str | None) -> None:
        worker = get_current_worker()
        results: dict[int, Episodes] = {}
        greedy: dict[int, Any] = {}
        app = self._screen.app
        for job in jobs:
            if not self._wait_for_engine(generation, job, worker):
                return
            try:
                result = average_runs(job, runs, about.episodes, lambda: worker.is_cancelled,
                                      watch)
            except Cancelled:
                return
            except ValueError as exc:
                app.call_from_thread(self._failure, generation, str(exc))
                return
            results[job.index], greedy[job.index] = result.episodes, result.greedy
            claims = check_claims(about.checks, [j.spec for j in jobs], results, greedy) \
                if len(results) == len(jobs) else []
            app.call_from_thread(self._done, generation, job.index, result.episodes, claims)

    def _wait_for_engine(self, generation: int, job: AverageJob, worker: Any) -> bool:
        """The job's kernel ready (compiled in a child process if it is not in the cache:
        the curves' title says so meanwhile); False if the average was cancelled first."""
        if self._engine is None or job.spec.file is not None or job.spec.step is not None:
            return not worker.is_cancelled
        from envs import make, transition_model

        model = transition_model(make(job.spec.env, **job.spec.env_args))
        template = job.spec.make_agent(model.n_states, model.n_actions)
        app = self._screen.app
        said = [""]

        def stop() -> bool:
            note = self._engine.note()
            if note != said[0]:
                said[0] = note
                app.call_from_thread(self._waiting, generation, note)
            return bool(worker.is_cancelled)

        self._engine.prepare([template], stop)
        if said[0]:
            app.call_from_thread(self._waiting, generation, "")
        return not worker.is_cancelled

    def _waiting(self, generation: int, note: str) -> None:
        if generation != self._generation:
            return
        done = len(self.results)
        self.note = note or (f"averaging {self._runs:,} runs…" if not done else
                             f"averaging {self._runs:,} runs… {done}/{self._lanes}")
        self._changed()

    def _done(self, generation: int, index: int, result: Episodes, claims: list[Outcome]) -> None:
        if generation != self._generation:
            return  # (an average of settings since changed)
        self.results[index] = result
        self.claims = claims
        runs, done = self._runs, len(self.results)
        self.note = f"mean of {runs:,} runs, 95% band" if done == self._lanes else \
            f"averaging {runs:,} runs… {done}/{self._lanes}"
        if claims:
            held = sum(c.holds for c in claims)
            mark = "✓" if held == len(claims) else "✗"
            self.note += f" · {mark} the claim ({held}/{len(claims)}: i)"
        self._changed()

    def _failure(self, generation: int, why: str) -> None:
        if generation == self._generation:
            self.note = ""
            self._failed(why)
