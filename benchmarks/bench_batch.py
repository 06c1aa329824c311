"""The batch engine against the chapter-style loop and agents.train, in one process.

For Q-learning and SARSA on CliffWalking and slippery FrozenLake: the chapter's loop
(gymnasium env.step plus a numpy update), the single-run agents.train, and the batch
engine at 1, 100 and 1000 runs; updates per second (median of repeats) and the ratio to
the chapter loop. Run: ``python benchmarks/bench_batch.py``.
"""

from __future__ import annotations

import argparse
import statistics
import time

import numba
import numpy as np

import agents
import envs
from agents.batch import run_batch, warm_up

ENVS = {"CliffWalking": ("cliff", {}, 48), "FrozenLake (slippery)": ("frozenlake", {}, 16)}
ALPHA, GAMMA, EPSILON = 0.5, 0.99, 0.1


def chapter_loop(env_name: str, kwargs: dict, algorithm: str, episodes: int, seed: int) -> float:
    env = envs.make(env_name, **kwargs)
    n_s, n_a = env.observation_space.n, env.action_space.n
    rng = np.random.default_rng(seed)
    q = np.zeros((n_s, n_a))

    def act(s: int) -> int:
        return int(rng.integers(n_a)) if rng.random() < EPSILON else int(np.argmax(q[s]))

    updates, started = 0, time.perf_counter()
    for episode in range(episodes):
        state, _ = env.reset(seed=seed if episode == 0 else None)
        action = act(state)
        while True:
            nxt, reward, terminated, truncated, _ = env.step(action)
            done = terminated or truncated
            nxt_action = act(nxt)
            if done:
                target = reward
            elif algorithm == "q-learning":
                target = reward + GAMMA * np.max(q[nxt])
            else:
                target = reward + GAMMA * q[nxt, nxt_action]
            q[state, action] += ALPHA * (target - q[state, action])
            updates += 1
            if done:
                break
            state, action = nxt, nxt_action
    return updates / (time.perf_counter() - started)


def single_train(env_name: str, kwargs: dict, algorithm: str, episodes: int, seed: int) -> float:
    env = envs.make(env_name, **kwargs)
    agent = agents.make_agent(algorithm, env.observation_space.n, env.action_space.n,
                              alpha=ALPHA, gamma=GAMMA, epsilon=EPSILON)
    result = agents.train(env, agent, episodes, seed=seed)
    return result.updates / result.elapsed


def batch(env_name: str, kwargs: dict, algorithm: str, episodes: int, seed: int,
          runs: int) -> float:
    model = envs.transition_model(envs.make(env_name, **kwargs))
    result = run_batch(model, algorithm, runs=runs, episodes=episodes, seed=seed,
                       alpha=ALPHA, gamma=GAMMA, epsilon=EPSILON)
    return result.updates_per_second


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__)
    parser.add_argument("--episodes", type=int, default=300)
    parser.add_argument("--repeats", type=int, default=3)
    args = parser.parse_args()
    warm_up(*(agents.make_agent(name, 1, 1) for name in agents.agent_names()))
    print(f"{args.episodes} episodes per run, alpha {ALPHA} gamma {GAMMA} epsilon {EPSILON}, "
          f"median of {args.repeats}; numba threads: {numba.get_num_threads()}")
    for title, (env_name, kwargs, _) in ENVS.items():
        for algorithm in ("q-learning", "sarsa"):
            def median(fn: object, *extra: int, env_name: str = env_name,
                       kwargs: dict = kwargs, algorithm: str = algorithm) -> float:
                return statistics.median(
                    fn(env_name, kwargs, algorithm, args.episodes, seed, *extra)  # type: ignore[operator]
                    for seed in range(args.repeats))

            base = median(chapter_loop)
            print(f"\n{title}, {algorithm}")
            print(f"  chapter loop (env.step + numpy)  {base:14,.0f} updates/s      1.0x")
            rate = median(single_train)
            print(f"  agents.train, 1 run              {rate:14,.0f} updates/s {rate / base:8.1f}x")
            for runs in (1, 100, 1000):
                rate = median(batch, runs)
                print(f"  batch engine, {runs:4d} runs         {rate:14,.0f} updates/s "
                      f"{rate / base:8.1f}x")
    # gamma 1 as in Example 6.6: with gamma 0.99 and no time limit, Double Q-learning at
    # alpha 0.5 has runs with episodes of millions of steps (agents.train too)
    print("\nCliffWalking, gamma 1, every algorithm, batch engine at 1000 runs (vs Q-learning)")
    rates = {name: statistics.median(
        run_batch(envs.transition_model(envs.make("cliff")), name, runs=1000,
                  episodes=args.episodes, seed=seed, alpha=ALPHA, gamma=1.0,
                  epsilon=EPSILON).updates_per_second
        for seed in range(args.repeats)) for name in agents.agent_names()}
    for name, rate in rates.items():
        print(f"  {name:15s}  {rate:14,.0f} updates/s {rate / rates['q-learning']:8.2f}x")


if __name__ == "__main__":
    main()
