"""A learner's own step against the built-in one, in the engine, in one process.

``tabrl-tui new-step ALGORITHM`` writes ALGORITHM's step as a file; run unedited with
``--agent step:FILE`` it must give the built-in agent's numbers to the last bit, at no less
than half its speed. For each algorithm named (Q-learning, SARSA, Dyna-Q by default): its
kernel and the learner's file's kernel, each compiled first (the compile time of the
file's printed: it is compiled in every process, never cached), then both run on the
cliff, the runs timed in turn; the median updates per second of each and the ratio.
Run: ``python benchmarks/bench_step.py [ALGORITHM ...] [--runs N] [--repeats K]``.
"""

from __future__ import annotations

import argparse
import statistics
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

import agents  # noqa: E402
import envs  # noqa: E402
from agents.batch import run_batch, warm_up  # noqa: E402
from tui.cli.new_step import template  # noqa: E402
from tui.lab.own_step import load_step  # noqa: E402

SETTINGS = dict(alpha=0.5, gamma=0.99, epsilon=0.1)


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("algorithms", nargs="*", default=["q-learning", "sarsa", "dyna-q"])
    p.add_argument("--runs", type=int, default=200)
    p.add_argument("--episodes", type=int, default=500)
    p.add_argument("--repeats", type=int, default=5)
    args = p.parse_args()
    model = envs.transition_model(envs.make("cliff"))
    folder = Path(tempfile.mkdtemp(prefix="tabrl-bench-step-"))
    print(f"cliff, {args.runs} runs x {args.episodes} episodes, median of {args.repeats}")
    print(f"{'algorithm':<22} {'built-in':>12} {'your step':>12} {'ratio':>7} "
          f"{'compile':>9}  same numbers")
    for name in args.algorithms:
        path = folder / f"{name}_step.py"
        path.write_text(template(name, path.name))
        ours = agents.make_agent(name, model.n_states, model.n_actions, **SETTINGS)
        theirs = agents.make_agent(load_step(str(path)).entry, model.n_states,
                                   model.n_actions, **SETTINGS)
        warm_up(ours)
        started = time.perf_counter()
        warm_up(theirs)
        compile_s = time.perf_counter() - started
        speeds: dict[str, list[float]] = {"ours": [], "theirs": []}
        same = True
        for repeat in range(args.repeats):
            results = {}
            for who, agent in (("ours", ours), ("theirs", theirs)):
                result = run_batch(model, agent, runs=args.runs, episodes=args.episodes,
                                   seed=repeat, return_q=True)
                speeds[who].append(result.updates_per_second)
                results[who] = result
            same = same and np.array_equal(results["ours"].returns, results["theirs"].returns) \
                and np.array_equal(results["ours"].q, results["theirs"].q)
        a, b = statistics.median(speeds["ours"]), statistics.median(speeds["theirs"])
        print(f"{name:<22} {a:>12.3g} {b:>12.3g} {b / a:>6.2f}x {compile_s:>8.1f}s  "
              f"{'yes' if same else 'NO'}")


if __name__ == "__main__":
    main()
