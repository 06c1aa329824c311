"""``tabrl-tui compile``: the engine's kernels compiled ahead, for a classroom's machines, a
container image or a CI cache, one process per CPU, with a progress bar.

``compile`` compiles every kernel (each algorithm with each exploration strategy);
``compile ALGORITHM...`` those algorithms' (with every strategy, or ``--strategies``);
kernels already in this machine's cache are counted as done (``--force`` compiles them
again). Each first use after it loads in well under a second.
"""

from __future__ import annotations

import argparse
import sys
import time
from collections.abc import Sequence

from tui.cli.options import PROG, Parser, fail

COMPILE = f"{PROG} compile"
KINDS = {"epsilon": 0, "boltzmann": 1, "ucb": 2}


def build_parser() -> argparse.ArgumentParser:
    import agents

    parser = Parser(prog=COMPILE, description="Compile the batch engine's kernels ahead, one "
                    "process per CPU: every first use after it loads in well under a second.")
    parser.add_argument("algorithms", nargs="*", metavar="ALGORITHM",
                        help=f"algorithms to compile for (default: all): "
                             f"{', '.join(agents.agent_names())}")
    parser.add_argument("--all", action="store_true", help="every algorithm (the default)")
    parser.add_argument("--strategies", default="epsilon,boltzmann,ucb",
                        help="the exploration strategies, comma-separated (default: all three)")
    parser.add_argument("--force", action="store_true",
                        help="compile again what is in the cache already")
    parser.add_argument("--jobs", metavar="N", help="processes at once (default: one per CPU)")
    return parser


def compile_main(argv: Sequence[str]) -> None:
    import agents
    from agents.compiling import Kernel, compile_many, every_kernel, on_disk, workers

    args = build_parser().parse_args(list(argv))
    if args.all and args.algorithms:
        fail("give algorithms or --all, not both", COMPILE)
    wanted_kinds = []
    for word in (w.strip().lower() for w in args.strategies.split(",") if w.strip()):
        if word not in KINDS:
            fail(f"--strategies: {word!r} is not a strategy; valid: {', '.join(KINDS)}", COMPILE)
        wanted_kinds.append(KINDS[word])
    if not wanted_kinds:
        fail("--strategies needs at least one strategy", COMPILE)
    jobs = workers()
    if args.jobs is not None:
        if not args.jobs.isdigit() or not 1 <= int(args.jobs) <= 64:
            fail(f"--jobs must be an integer in [1, 64], got {args.jobs!r}", COMPILE)
        jobs = int(args.jobs)
    codes_of: set[int] | None = None
    if args.algorithms:
        from agents.batch import _ALGORITHMS

        codes_of = set()
        for name in args.algorithms:
            try:
                cls = agents.AGENTS[agents.resolve_agent_name(name)]
            except ValueError as exc:
                fail(str(exc), COMPILE)
            codes_of.add(_ALGORITHMS[cls])
    kernels: list[Kernel] = [k for k in every_kernel() if k.kind in wanted_kinds
                             and (codes_of is None or k.algorithm in codes_of)]
    cached = [] if args.force else [k for k in kernels if on_disk(k)]
    todo = [k for k in kernels if k not in cached]
    started = time.monotonic()
    say = _Bar(len(kernels), len(cached))
    if cached:
        say.line(f"{len(cached)} of {len(kernels)} kernels are in this machine's cache already")
    try:
        with say:
            compile_many(todo, lambda k, seconds: say.done(k.describe(), seconds), jobs)
    except KeyboardInterrupt:
        sys.stderr.write(f"{COMPILE}: interrupted (the kernels done so far are kept)\n")
        raise SystemExit(130) from None
    took = time.monotonic() - started
    how = f"{len(todo)} compiled in {took:.0f} s, {min(jobs, len(todo))} at a time" if todo \
        else "nothing to compile"
    print(f"{COMPILE}: {len(kernels)} kernels ready ({how})")


class _Bar:
    """rich's progress bar on a terminal; a line per kernel elsewhere (a log, CI)."""

    def __init__(self, total: int, done: int) -> None:
        self.total, self.count = total, done
        self._bar = None
        if sys.stderr.isatty():
            from rich.console import Console
            from rich.progress import BarColumn, MofNCompleteColumn, Progress, TextColumn, TimeElapsedColumn

            self._bar = Progress(TextColumn("compiling the engine", markup=False),
                                 BarColumn(), MofNCompleteColumn(), TextColumn("kernels"),
                                 TimeElapsedColumn(), console=Console(stderr=True))
            self._task = self._bar.add_task("compile", total=total, completed=done)

    def __enter__(self) -> _Bar:
        if self._bar is not None:
            self._bar.__enter__()
        return self

    def __exit__(self, *exc: object) -> None:
        if self._bar is not None:
            self._bar.__exit__(None, None, None)

    def line(self, text: str) -> None:
        if self._bar is not None:
            self._bar.console.print(text, markup=False, highlight=False)
        else:
            sys.stderr.write(f"{COMPILE}: {text}\n")
            sys.stderr.flush()

    def done(self, what: str, seconds: float) -> None:
        self.count += 1
        if self._bar is not None:
            self._bar.update(self._task, completed=self.count)
            self._bar.console.print(f"{what}: {seconds:.1f} s", markup=False, highlight=False)
        else:
            self.line(f"{what}: {seconds:.1f} s ({self.count}/{self.total})")
