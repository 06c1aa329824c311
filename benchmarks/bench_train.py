"""agents.train against a loop in the chapter's style, in one process.

The chapter loop: gymnasium ``env.step`` plus a numpy epsilon-greedy Q-learning update
(its ``np.random`` calls replaced by a seeded Generator). Prints updates per second for
each, medians over repeats, and the ratio. Run: ``python benchmarks/bench_train.py``.
"""

from __future__ import annotations

import argparse
import statistics
import time

import numpy as np

import agents
import envs


def chapter_loop(n_episodes: int, seed: int) -> int:
    env = envs.make("cliff")
    rng = np.random.default_rng(seed)
    q = np.zeros((48, 4))
    alpha, gamma, epsilon = 0.5, 1.0, 0.1
    updates = 0
    for episode in range(n_episodes):
        state, _ = env.reset(seed=seed if episode == 0 else None)
        while True:
            if rng.random() < epsilon:
                action = int(rng.integers(4))
            else:
                action = int(np.argmax(q[state]))
            next_state, reward, terminated, truncated, _ = env.step(action)
            done = terminated or truncated
            target = reward if done else reward + gamma * np.max(q[next_state])
            q[state, action] += alpha * (target - q[state, action])
            updates += 1
            state = next_state
            if done:
                break
    return updates


def tabrl_train(n_episodes: int, seed: int) -> int:
    env = envs.make("cliff")
    agent = agents.QLearningAgent(48, 4, alpha=0.5, gamma=1.0, epsilon=0.1)
    return agents.train(env, agent, n_episodes, seed=seed).updates


def rate(fn: object, n_episodes: int, repeats: int) -> float:
    rates = []
    for r in range(repeats):
        started = time.perf_counter()
        updates = fn(n_episodes, r)  # type: ignore[operator]
        rates.append(updates / (time.perf_counter() - started))
    return statistics.median(rates)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__)
    parser.add_argument("--episodes", type=int, default=300)
    parser.add_argument("--repeats", type=int, default=5)
    args = parser.parse_args()
    base = rate(chapter_loop, args.episodes, args.repeats)
    ours = rate(tabrl_train, args.episodes, args.repeats)
    print(f"Q-learning on CliffWalking, {args.episodes} episodes, median of {args.repeats}")
    print(f"  chapter loop (env.step + numpy)  {base:12,.0f} updates/s   1.00x")
    print(f"  agents.train                     {ours:12,.0f} updates/s   {ours / base:.2f}x")


if __name__ == "__main__":
    main()
