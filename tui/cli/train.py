"""``tabrl-tui train``: the book's averaged experiments from the command line.

Every agent (and every combination of listed settings) is run R times for E episodes by
the batch engine; the results come back as a rich table, JSON, a CSV file or plotext
curves. The options, agent specs and scenario files are the app's (:mod:`tui.cli.options`).
"""

from __future__ import annotations

import argparse
import os
import sys
from collections.abc import Sequence
from pathlib import Path
from typing import Any, NoReturn

import numpy as np

from agents.records import Episodes
from tui.cli.options import (
    PROG,
    Parser,
    Study,
    add_experiment_options,
    add_run_options,
    build,
    fail,
    print_scenario,
    read_draft,
)
from tui.cli.parts import ROW, Task, pilot, run_here
from tui.cli.rows import Row, plot, print_table, report_cuts, to_json, write_csv
from tui.cli.study import (
    TRAIN,
    Progress,
    World,
    Worlds,
    make_template,
    ready_engine,
    study_jobs,
    used_value,
    varied_keys,
)
from tui.lab.average import row_seed
from tui.lab.files import new_path
from tui.lab.measures import (
    MeasureError,
    merged,
)

TRAIN_RUN_KEYS = ("episodes", "runs", "max-steps", "metric")


def _fail(message: str) -> NoReturn:
    fail(message, TRAIN)


def _seconds(text: str) -> float:
    try:
        value = float(text)
    except ValueError:
        value = -1.0
    if not 0.1 <= value <= 86_400:
        raise argparse.ArgumentTypeError(f"--time-limit must be seconds in [0.1, 86400], got "
                                         f"{text!r}")
    return value


def build_parser() -> argparse.ArgumentParser:
    parser = Parser(
        prog=TRAIN,
        description="Run agents R times for E episodes each at compiled speed and report "
                    "averaged results. A comma-separated list for any setting "
                    "(--alpha 0.1,0.2,0.5, --schedule linear,step, --env windy,windy-kings) "
                    "runs a study over every combination.",
    )
    add_experiment_options(parser, study=True)
    run = parser.add_argument_group("experiment size and output")
    add_run_options(run, TRAIN_RUN_KEYS)
    run.add_argument("--no-mask", action="store_true", help="ignore the env's action mask")
    out = run.add_mutually_exclusive_group()
    out.add_argument("--json", action="store_true", help="one JSON object on stdout")
    run.add_argument("--csv", metavar="PATH", help="per-episode means, std and 95%% CI")
    run.add_argument("--plot", action="store_true", help="averaged learning curves (plotext)")
    run.add_argument("--ray", nargs="?", const="local", metavar="ADDRESS",
                     help="run the study's tasks on Ray: a local one started for the command, "
                          "or join a running cluster (auto, ray://HOST:PORT); the numbers are "
                          "the plain command's, bit for bit (pip install \"tabrl[ray]\")")
    run.add_argument("--time-limit", type=_seconds, metavar="SECONDS",
                     help="how long one call into your own agent's class may take (default "
                          "10 s); its rows run in a process of their own")
    run.add_argument("--save-q", metavar="PATH",
                     help="every run's final Q tables, per agent, to one .npz (open a run in "
                          "the app: tabrl-tui --load PATH --run K)")
    return parser


def _outputs(args: argparse.Namespace, study: Study, *, csv: str | None = None,
             save_q: bool = True) -> tuple[Path | None, Path | None]:
    """The files this command writes (``--csv``, or ``csv`` for a measure study's points;
    ``--save-q``), checked by the one rule (tui.cli.outputs) against what it reads."""
    from tui.cli.outputs import output_path, read_by

    jobs = study_jobs(study)
    inputs = read_by(args.scenario, (job.env for job in jobs),
                     (job.file or job.step for job in jobs))
    text = args.csv if csv is None else csv
    csv_path = None if text is None else output_path(text, "--csv", _fail, inputs=inputs)
    q_path = None
    if save_q and args.save_q is not None:
        others = [] if csv_path is None else [("--csv", csv_path)]
        q_path = output_path(args.save_q, "--save-q", _fail, suffix=".npz", inputs=inputs,
                             others=others)
    return csv_path, q_path


def save_q(path: Path, rows: list[Row], draft: Any) -> Path:
    """Every row's final tables (one [[agent]] each in the file's scenario)."""
    from tui.lab.config import ExperimentConfig
    from tui.lab.labfile import save_q as write
    from tui.lab.labfile import scenario_of
    from tui.lab.simulation import agent_spec

    first = rows[0].spec
    base = ExperimentConfig(env=first.env, seed=draft.get("seed"),
                            env_kwargs=dict(first.env_args), max_agents=None)
    config = ExperimentConfig(env=first.env, agents=tuple(agent_spec(r.spec, base) for r in rows),
                              seed=base.seed, env_kwargs=base.env_kwargs, max_agents=None)
    tables = [row.tables or {} for row in rows]
    return write(path, scenario_of(config), [row.label for row in rows], tables)


def _optimal_start(world: World, gamma: float) -> float | None:
    if gamma not in world.optimal:
        from agents.planning import OPTIMAL_STATES, TooLarge, value_iteration

        try:
            _, v_star = value_iteration(world.model, gamma, max_states=OPTIMAL_STATES)
            world.optimal[gamma] = float(v_star @ world.model.start)
        except RuntimeError:  # did not converge (gamma 1 on an env that need not end)
            world.optimal[gamma] = None
        except TooLarge as exc:
            world.optimal[gamma] = None
            if "optimal" not in world.said:  # (once a world)
                world.said.add("optimal")
                sys.stderr.write(f"{TRAIN}: V* left out (the table's V(s₀) / V* shows —): "
                                 f"{exc}\n")
    return world.optimal[gamma]


def memory_needed(study: Study, world_of: Worlds, runs: int, episodes: int,
                  save_q: bool = False) -> int:
    """Bytes the study holds at its peak, about. Per row: each run's few numbers (64
    bytes), each episode's sums (72 bytes), every run's final tables with ``save_q`` (8
    bytes a pair each), every run's episodes for a time-step measure (17 bytes each). And
    the largest task in flight: its runs' episodes (17 bytes), tables and counts (8 bytes a
    pair each) and n-step SARSA's ring of pending updates; a task holds at most the runs
    that make TASK_STEPS steps at one step an episode."""
    from agents.algorithms import BY_NAME
    from tui.cli.parts import TASK_STEPS

    metric = study.draft.get("metric")
    total, task = 0, 0
    for job in study_jobs(study):
        world = world_of(job)
        model = world.model
        entry = BY_NAME.get(job.algorithm)
        tables = 3 if entry is not None and entry.double else 1  # (Q1, Q2 and their mean)
        pairs = model.n_states * model.n_actions
        ring = 24 * job.settings.n if entry is not None and entry.pending else 0
        total += runs * 64 + 72 * episodes
        if save_q:
            total += runs * 8 * pairs * tables
        try:
            per_step = world.measure(metric).per_step
        except MeasureError:
            per_step = False
        if per_step:
            total += runs * 17 * episodes
        size = min(runs, max(1, TASK_STEPS // episodes))
        task = max(task, size * (17 * episodes + 8 * pairs * (tables + 2) + ring))
    return total + task


def memory_available() -> int | None:
    """Bytes of memory the machine has free now (Linux's MemAvailable), or None."""
    try:
        with open("/proc/meminfo", encoding="ascii") as info:
            for line in info:
                if line.startswith("MemAvailable:"):
                    return int(line.split()[1]) * 1024
    except (OSError, ValueError, IndexError):
        pass
    try:
        return os.sysconf("SC_AVPHYS_PAGES") * os.sysconf("SC_PAGE_SIZE")
    except (OSError, ValueError, AttributeError):
        return None


def _size(n: float) -> str:
    for unit in ("bytes", "KB", "MB", "GB", "TB", "PB"):
        if n < 1000 or unit == "PB":
            return f"{n:,.0f} {unit}" if unit == "bytes" else f"{n:,.1f} {unit}"
        n /= 1000
    return f"{n:.1f} PB"


def check_memory(study: Study, world_of: Worlds, save_q: bool = False) -> None:
    """Refuse, before anything is allocated, a study that would not fit the machine."""
    draft = study.draft
    runs, episodes = draft.get("runs"), draft.get("episodes")
    needed = memory_needed(study, world_of, runs, episodes, save_q)
    available = memory_available()
    if available is not None and needed > 0.8 * available:
        _fail(f"this study would hold about {_size(needed)} ({len(study_jobs(study))} agent "
              f"rows x {runs:,} runs x {episodes:,} episodes); the machine has "
              f"{_size(available)} available: use fewer runs or episodes")


def run(study: Study, args: argparse.Namespace, world_of: Worlds | None = None,
        cluster: Any = None) -> list[Row]:
    """Every row's runs, as tasks (tui.cli.parts): here one after another, or on
    ``cluster`` (tui.cli.cluster.Cluster); the same tasks give the same rows."""
    draft = study.draft
    episodes, runs, seed = draft.get("episodes"), draft.get("runs"), draft.get("seed")
    max_steps = draft.get("max-steps")
    world_of = world_of or Worlds()
    jobs = study_jobs(study)
    varied = varied_keys(jobs)
    metric = draft.get("metric")
    for job in jobs:
        if job.file is not None:
            sys.stderr.write(f"{TRAIN}: {job.label} runs in Python, uncompiled (its speed is "
                             f"your code's)\n")
    firsts = [pilot(Task(row=index, job=job, kind=ROW, seed=row_seed(seed, index), lo=0,
                         hi=runs, episodes=episodes, max_steps=max_steps,
                         use_mask=not args.no_mask, metric=metric,
                         save_q=getattr(args, "save_q", None) is not None, runs=runs,
                         keep_runs=bool(draft.checks), watch=claims_watch(draft)))
              for index, job in enumerate(jobs)]

    def note(task: Task) -> None:
        job = task.job
        what = job.label + "".join(f" {k}={used_value(job, k)}" for k in varied
                                   if used_value(job, k) is not None)  # (one it does not take)
        progress.note(what + (": your class runs in Python, uncompiled" if job.file else ""))

    with Progress(len(jobs) * runs) as progress:
        if cluster is None:
            ready_engine([make_template(job, world_of) for job in jobs], progress.say)
            parts = run_here(firsts, world_of, progress.update, note,
                             limit=getattr(args, "time_limit", None))
        else:
            parts = cluster.run(firsts, progress)
    return [_row(first, row_parts, world_of(first.job), varied)
            for first, row_parts in zip(firsts, parts, strict=True)]


def _row(first: Task, parts: list[Any], world: World, varied: list[str]) -> Row:
    """A row from its tasks' parts (in run order)."""
    from agents.batch import Greedy

    job = first.job
    cat = np.concatenate
    step_runs = None
    if parts[0].runs is not None:
        step_runs = Episodes.joined([p.runs for p in parts if p.runs is not None], axis=0)
    tables = None
    if parts[0].tables is not None:
        tables = {name: cat([p.tables[name] for p in parts]) for name in parts[0].tables}
    elapsed = sum(p.elapsed for p in parts)
    updates = sum(p.updates for p in parts)
    return Row(
        spec=job, env_id=world.env_id, seed=first.seed, runs=first.runs,
        episodes=first.episodes,
        stats={name: merged([p.stats[name] for p in parts]) for name in parts[0].stats},
        last_returns=cat([p.last for p in parts]),
        success_count=sum(p.success_last for p in parts),
        measure_last=cat([p.measure_last for p in parts]), has_goal=world.goal is not None,
        greedy=cat([p.greedy for p in parts]),
        start_value=float(cat([p.start for p in parts]).mean()),
        start_optimal=_optimal_start(world, min(job.settings.gamma, 1.0)),
        updates_per_second=updates / elapsed if elapsed > 0 else 0.0,
        varied={k: used_value(job, k) for k in varied}, cut=sum(p.cut for p in parts),
        tables=tables, measure=world.measure(first.metric), step_runs=step_runs,
        greedy_runs=Greedy(parts[0].greedy_episodes, cat([p.reached for p in parts]),
                           cat([p.reached_steps for p in parts]),
                           cat([p.loops for p in parts])))


def check_metric(study: Study, world_of: Worlds) -> None:
    """Refuse, before anything runs, a measure some row's world cannot give."""
    draft = study.draft
    metric = draft.get("metric")
    for job in study_jobs(study):
        try:
            world_of(job).measure(metric)
        except MeasureError as exc:
            _fail(f"{draft.where('metric')}: {exc}")


def train_main(argv: Sequence[str]) -> None:
    args = build_parser().parse_args(list(argv))
    draft = read_draft(args, study=True, run_keys=TRAIN_RUN_KEYS, prog=TRAIN)
    worlds = Worlds()
    study = build(draft, study=True, prog=TRAIN, check_env=worlds)
    if args.print_scenario:
        print_scenario(draft)
        return
    if draft.predicts:
        from tui.cli.predict import predict_main

        predict_main(draft, args)
        return
    if draft.measures:
        _measures_main(study, args, worlds)
        return
    check_memory(study, worlds, args.save_q is not None)
    check_metric(study, worlds)
    csv_path, q_path = _outputs(args, study)
    episodes, runs, seed = draft.get("episodes"), draft.get("runs"), draft.get("seed")
    from tui.lab.learner import LearnerError

    try:
        try:
            with cluster_for(args, study, worlds) as cluster:
                rows = run(study, args, worlds, cluster)
        except LearnerError as exc:  # the learner's own code: its message, nothing written
            _fail(str(exc))
        # the files first: a report that cannot reach its reader (a closed pipe, a full
        # disk) loses nothing the study wrote
        if csv_path is not None:
            written(csv_path, "--csv", lambda: write_csv(csv_path, rows))
        if q_path is not None:
            written(q_path, "--save-q", lambda: save_q(q_path, rows, draft))
            sys.stderr.write(f"{TRAIN}: wrote {q_path} (open a run: {PROG} --load {q_path} "
                             f"--run K)\n")
        claims = study_claims(draft, rows)
        if args.json:
            env = ",".join(map(str, draft.get("env")))
            print(to_json(rows, env, runs, episodes, seed, claims))
        else:
            print_table(rows, runs, episodes, seed)
            for outcome in claims:
                print(f"{'✓' if outcome.holds else '✗'} {outcome.text}")
        report_cuts(rows, draft.get("max-steps"))
        if args.plot:
            plot(rows, sys.stderr if args.json else sys.stdout)
    except KeyboardInterrupt:
        _ending()
        sys.stderr.write(f"{TRAIN}: interrupted\n")
        raise SystemExit(130) from None


def claims_watch(draft: Any) -> str | None:
    """The measure with a state the engine watches for the metric or the claims
    (``value:start``), as the app's lanes watch one; None where none names a state."""
    from tui.lab.series import state_measure

    return state_measure(str(draft.get("metric")), tuple(c.measure for c in draft.checks))


def study_claims(draft: Any, rows: list[Row]) -> list[Any]:
    """The scenario's claims ([[check]] tables) checked on the study's runs, as the app
    checks them on its averaged curves (one experiment: a study of several settings
    checks none, its rows' labels are not the claims')."""
    from tui.lab.average import check_claims

    kept = {i: row.step_runs for i, row in enumerate(rows) if row.step_runs is not None}
    labels = [row.label for row in rows]
    if not draft.checks or len(kept) != len(rows) or len(set(labels)) != len(labels):
        return []
    return check_claims(draft.checks, [row.spec for row in rows], kept,
                        {i: row.greedy_runs for i, row in enumerate(rows)})


def _ending() -> None:
    """The command ends at a Ctrl-C: another one now must not interrupt its last words."""
    import signal
    import threading

    if threading.current_thread() is threading.main_thread():
        signal.signal(signal.SIGINT, signal.SIG_IGN)


def written(path: Path, flag: str, write: Any) -> None:
    """``write()`` the output ``flag`` names; a write that fails (a full disk, a device
    that refuses) is one line naming it, and the file is as it was."""
    try:
        write()
    except OSError as exc:
        _fail(f"{flag}: cannot write {path}: {exc.strerror or exc}")


def cluster_for(args: argparse.Namespace, study: Study, worlds: Worlds) -> Any:
    """The Ray cluster ``--ray`` names (a context manager), or a stand-in for none; a study
    that cannot go there, or a cluster that cannot be reached: one line, exit 2."""
    from contextlib import nullcontext

    if args.ray is None:
        return nullcontext(None)
    mine = [job.label for job in study_jobs(study) if job.file is not None
            or job.step is not None]
    if mine:
        _fail(f"--ray: {', '.join(mine)} is your own Python file; it runs here, never on a "
              f"cluster: drop --ray")
    from tui.cli.cluster import Cluster

    return _Joined(Cluster(None if args.ray == "local" else args.ray, worlds))


class _Joined:
    """A cluster whose errors end the command in one line."""

    def __init__(self, cluster: Any) -> None:
        self.cluster = cluster

    def __enter__(self) -> Any:
        from tui.cli.cluster import ClusterError

        try:
            return self.cluster.__enter__()
        except ClusterError as exc:
            _fail(str(exc))

    def __exit__(self, kind: Any, exc: Any, trace: Any) -> None:
        from tui.cli.cluster import ClusterError, ClusterLost

        self.cluster.__exit__(kind, exc, trace)
        if isinstance(exc, ClusterLost):  # Ray's own threads would keep this process for a
            sys.stderr.write(f"{TRAIN}: error: {exc}\n")  # minute, then abort it: leave now
            sys.stderr.flush()
            sys.stdout.flush()
            os._exit(2)
        if isinstance(exc, ClusterError):
            _fail(str(exc))


def _measures_main(study: Study, args: argparse.Namespace, worlds: Worlds) -> None:
    """A study with [[measure]] tables: points, not curves (tui/figure.py)."""
    from tui.cli.figure import (
        check_until,
        plot_points,
        point_claims,
        points_json,
        print_points,
        run_measures,
        write_points_csv,
    )

    draft = study.draft
    if args.save_q is not None:
        _fail("--save-q: a study with [[measure]] tables keeps no tables; drop --save-q")
    mine = [job.label for job in study_jobs(study) if job.file is not None]
    if mine:
        _fail(f"{', '.join(mine)}: a study with [[measure]] tables runs on the compiled engine; "
              f"your own agent runs in train without them")
    if draft.get("metric") != "return":
        _fail(f"{draft.where('metric')}: a study with [[measure]] tables reports its own "
              f"measures; drop the metric")
    for key in ("episodes", "runs"):
        if key in draft.values:
            _fail(f"{draft.where(key)}: the [[measure]] tables set runs and episodes; "
                  f"edit them in the scenario (tabrl-tui train --print-scenario ...)")
    # (unnamed: a new file, never over an earlier run's; named: where the person said)
    named = args.csv if args.csv is not None else \
        str(new_path(Path("."), draft.name or "measures", ".csv"))
    csv_path, _ = _outputs(args, study, csv=named, save_q=False)
    try:
        check_until(study, worlds)
    except ValueError as exc:
        _fail(f"{draft.where('env')}: {exc}")
    seed = draft.get("seed")
    try:
        with cluster_for(args, study, worlds) as cluster:
            points = run_measures(study, draft.get("max-steps"), args.no_mask, worlds, cluster)
        assert csv_path is not None
        written(csv_path, "--csv", lambda: write_points_csv(csv_path, points))
        claims = point_claims(draft.checks, points)
        if args.json:
            print(points_json(points, seed, claims))
        else:
            print_points(points, seed)
            for outcome in claims:
                print(f"{'✓' if outcome.holds else '✗'} {outcome.text}")
        cut = [f"{p.spec.label} ({p.measure.name}) {p.cut}" for p in points if p.cut]
        if cut:
            sys.stderr.write(f"{TRAIN}: episodes cut at {draft.get('max-steps'):,} steps "
                             f"(--max-steps): {', '.join(cut)}\n")
        plot_points(points, sys.stderr if args.json else sys.stdout)
        sys.stderr.write(f"{TRAIN}: wrote {csv_path}\n")
    except KeyboardInterrupt:
        _ending()
        sys.stderr.write(f"{TRAIN}: interrupted\n")
        raise SystemExit(130) from None
