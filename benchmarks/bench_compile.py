"""The engine's first use against a minimal kernel's compile, each in a fresh interpreter.

For every algorithm (and, with ``--strategies all``, every exploration strategy), a new
Python process with an empty kernel cache folder runs one tiny batch and reports how long
the first call took (almost all of it compiling); beside each, in its own fresh process,
the yardstick: the least numba kernel of the engine's shape (a parallel Q-learning batch
over a transition table, below), compiled the same way. Prints each pair, their ratio,
and the medians. The machine is shared and noisy: the pairs run back to back, and the
ratio is what to read. Run: ``python benchmarks/bench_compile.py [--repeats 3]``.
"""

from __future__ import annotations

import argparse
import os
import statistics
import subprocess
import sys
import tempfile
import textwrap
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]

#: the yardstick: a parallel batch of Q-learning runs on a grid's transition table
YARDSTICK = textwrap.dedent('''
    import time
    import numpy as np
    from numba import njit, prange

    @njit(parallel=True, nogil=True)
    def runs(nxt, rew, end, q, episodes, alpha, gamma, epsilon, seed, lengths):
        n_states, n_actions = nxt.shape
        for r in prange(q.shape[0]):
            np.random.seed(seed + r)
            table = q[r]
            for e in range(episodes):
                s, t = 0, 0
                while True:
                    if np.random.random() < epsilon:
                        a = np.random.randint(n_actions)
                    else:
                        a = 0
                        for b in range(1, n_actions):
                            if table[s, b] > table[s, a]:
                                a = b
                    s2 = nxt[s, a]
                    target = rew[s, a]
                    if not end[s, a]:
                        target += gamma * table[s2].max()
                    table[s, a] += alpha * (target - table[s, a])
                    t += 1
                    s = s2
                    if end[s, a] or t >= 1000:
                        break
                lengths[r, e] = t

    S, A = 48, 4
    nxt = np.array([[min(s + d, S - 1) for d in (1, 12, -1, -12)] for s in range(S)])
    nxt = np.clip(nxt, 0, S - 1).astype(np.int64)
    rew = -np.ones((S, A))
    end = nxt == S - 1
    started = time.perf_counter()
    runs(nxt, rew, end, np.zeros((2, S, A)), 2, 0.5, 1.0, 0.1, 0, np.zeros((2, 2), np.int64))
    print(f"SECONDS {time.perf_counter() - started:.3f}")
''')

ENGINE = textwrap.dedent('''
    import sys, time
    import agents
    from agents.batch import warm_up
    agent = agents.make_agent(sys.argv[1], 1, 1, exploration=sys.argv[2])
    started = time.perf_counter()
    warm_up(agent)
    print(f"SECONDS {time.perf_counter() - started:.3f}")
''')


def _seconds(code: str, *args: str) -> float:
    """The SECONDS a snippet prints, run in a fresh interpreter with an empty cache."""
    with tempfile.TemporaryDirectory() as cache:
        env = {**os.environ, "XDG_CACHE_HOME": cache, "NUMBA_CACHE_DIR": cache,
               "PYTHONPATH": str(ROOT)}
        out = subprocess.run([sys.executable, "-c", code, *args], capture_output=True,
                             text=True, env=env, timeout=900, check=True).stdout
    return float(next(line for line in out.splitlines() if line.startswith("SECONDS")).split()[1])


def main() -> None:
    sys.path.insert(0, str(ROOT))
    import agents

    parser = argparse.ArgumentParser(description=__doc__)
    parser.add_argument("--algorithms", default="all", help="comma-separated, or all")
    parser.add_argument("--strategies", default="epsilon",
                        help="epsilon, boltzmann, ucb (comma-separated), or all")
    parser.add_argument("--repeats", type=int, default=1)
    args = parser.parse_args()
    names = agents.agent_names() if args.algorithms == "all" else args.algorithms.split(",")
    names = [n for n in names if n != "dyna-q-plus"]  # (Dyna-Q's kernel)
    kinds = ["epsilon", "boltzmann", "ucb"] if args.strategies == "all" \
        else args.strategies.split(",")
    print("first use of each kernel, a fresh interpreter and an empty cache each; the "
          "yardstick beside it")
    print(f"{'algorithm':22s} {'strategy':10s} {'engine':>8s} {'yardstick':>10s} {'ratio':>6s}")
    ratios, totals = [], []
    for name in names:
        for kind in kinds:
            for _ in range(args.repeats):
                ours = _seconds(ENGINE, name, kind)
                base = _seconds(YARDSTICK)
                ratios.append(ours / base)
                totals.append(ours)
                print(f"{name:22s} {kind:10s} {ours:7.1f}s {base:9.1f}s {ours / base:5.2f}x",
                      flush=True)
    print(f"\nmedian ratio {statistics.median(ratios):.2f}x, largest {max(ratios):.2f}x; "
          f"every kernel one after another: {sum(totals) / args.repeats:.0f} s "
          f"(tabrl-tui compile --all shares them among the CPUs)")


if __name__ == "__main__":
    main()
