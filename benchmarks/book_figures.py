"""The book's chapter-6 figures, measured with the reference agents (agents.train).

Prints what tests/test_book.py asserts ranges on: Example 6.6 (Cliff Walking), 6.5 (Windy
Gridworld), 6.7 (maximization bias) and the value-iteration shortest paths of Exercise 6.9.
Run: ``python benchmarks/book_figures.py`` (about half a minute).
"""

from __future__ import annotations

import numpy as np

import agents
import envs


def main() -> None:
    cliff = envs.make("cliff")
    model = envs.transition_model(cliff)
    print("Example 6.6, Cliff Walking: alpha 0.5, gamma 1, epsilon 0.1, 500 episodes, 20 seeds")
    for name in ("sarsa", "q-learning"):
        finals, edge, safe = [], 0, []
        for seed in range(20):
            agent = agents.make_agent(name, 48, 4, alpha=0.5, gamma=1.0, epsilon=0.1)
            finals.append(agents.train(cliff, agent, 500, seed=seed).returns[-100:].mean())
            path = agents.greedy_path(agent.Q, model)
            edge += path == [36, *range(24, 36), 47]
            if path[-1] == 47 and path != [36, *range(24, 36), 47]:
                safe.append(len(path) - 1)
        print(f"  {name:10s} mean return over the last 100 episodes {np.mean(finals):7.2f};"
              f" greedy path: the cliff edge for {edge}/20 seeds, a longer path to the goal"
              f" for {len(safe)} (mean {np.mean(safe) if safe else float('nan'):.1f} steps)")

    windy = envs.make("windy")
    done = []
    for seed in range(20):
        agent = agents.SARSAAgent(70, 4, alpha=0.5, gamma=1.0, epsilon=0.1)
        lengths = agents.train(windy, agent, 400, seed=seed).lengths
        done.append(int(np.searchsorted(np.cumsum(lengths), 8000, side="right")))
    print("Example 6.5, Windy Gridworld, SARSA alpha 0.5 epsilon 0.1, 20 seeds")
    print(f"  episodes completed in the first 8000 steps: mean {np.mean(done):.1f}"
          f" (min {min(done)}, max {max(done)})")
    for name, kwargs in (("windy", {}), ("windy-kings", {}), ("windy-kings", {"stop_action": True})):
        _, v = agents.value_iteration(envs.make(name, **kwargs), 1.0)
        label = name + (" + stay" if kwargs else "")
        print(f"  value iteration, {label:18s} shortest path {-v[30]:.0f} steps")

    maxbias = envs.make("maxbias")
    print("Example 6.7, maximization bias: alpha 0.1, epsilon 0.1, 300 episodes, 300 runs")
    for name in ("q-learning", "double-q"):
        left = np.zeros(300)
        for seed in range(300):
            agent = agents.make_agent(name, 3, 10, alpha=0.1, gamma=1.0, epsilon=0.1)
            left += agents.train(maxbias, agent, 300, seed=seed).lengths == 2
        left /= 300
        print(f"  {name:10s} left from A: episodes 1-50 {left[:50].mean():.1%},"
              f" last 100 {left[-100:].mean():.1%}")


if __name__ == "__main__":
    main()
