"""The batch engine against the chapter-style loop and agents.train, in one process.

For Q-learning and SARSA on CliffWalking and slippery FrozenLake: the chapter's loop
(gymnasium env.step plus a numpy update), the single-run agents.train, and the batch
engine at 1, 100 and 1000 runs; updates per second (median of repeats) and the ratio to
the chapter loop. Then every algorithm against Q-learning, and Q-learning against the
machine's limit: the least compiled code that gives the engine's numbers bit for bit
(:func:`floor_loop`). Run: ``python benchmarks/bench_batch.py``.
"""

from __future__ import annotations

import argparse
import statistics
import time

import numpy as np
from numba import njit, prange

import agents
import envs
from agents._kernels import sfc64_uniform, unowned
from agents.batch import engine_threads, model_arrays, run_batch, run_streams, warm_up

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


@njit(inline="always")
def _best(row: np.ndarray) -> tuple[float, int, int]:
    best, ties, first = row[0], 1, 0
    for a in range(1, row.shape[0]):
        if row[a] > best:
            best, ties, first = row[a], 1, a
        elif row[a] == best:
            ties += 1
    return best, ties, first


@njit(inline="always")
def _choose(row: np.ndarray, best: float, ties: int, first: int, epsilon: float,
            rng: np.ndarray) -> int:
    n = row.shape[0]
    if sfc64_uniform(rng) < epsilon:
        return min(int(sfc64_uniform(rng) * n), n - 1)
    if ties == 1:
        return first
    k = min(int(sfc64_uniform(rng) * ties), ties - 1)
    for a in range(n):
        if row[a] == best:
            if k == 0:
                return a
            k -= 1
    return first


@njit(error_model="numpy")
def _floor_run(run: int, next_states: np.ndarray, rewards: np.ndarray, terminals: np.ndarray,
               start: int, q: np.ndarray, streams: np.ndarray, lengths: np.ndarray,
               episodes: int, alpha: float, gamma: float, epsilon: float) -> None:
    table, rng, length = unowned(q[run]), unowned(streams[run]), unowned(lengths[run])
    nxt, rew, end = unowned(next_states), unowned(rewards), unowned(terminals)
    for episode in range(episodes):
        s = start
        best, ties, first = _best(table[s])
        a = _choose(table[s], best, ties, first, epsilon, rng)
        t = 0
        while True:
            s2, r = nxt[s, a, 0], rew[s, a, 0]
            t += 1
            if end[s, a, 0]:
                table[s, a] += alpha * (r - table[s, a])
                break
            best, ties, first = _best(table[s2])
            table[s, a] += alpha * (r + gamma * best - table[s, a])
            if s2 == s:  # the update changed the row the next choice reads
                best, ties, first = _best(table[s2])
            a = _choose(table[s2], best, ties, first, epsilon, rng)
            s = s2
        length[episode] = t


@njit(parallel=True, nogil=True)
def _floor(next_states: np.ndarray, rewards: np.ndarray, terminals: np.ndarray, start: int,
           q: np.ndarray, streams: np.ndarray, lengths: np.ndarray, episodes: int,
           alpha: float, gamma: float, epsilon: float) -> None:
    for run in prange(q.shape[0]):
        _floor_run(run, next_states, rewards, terminals, start, q, streams, lengths, episodes,
                   alpha, gamma, epsilon)


def floor_loop(runs: int, episodes: int, seed: int) -> tuple[float, float]:
    """The machine's limit for the engine's Q-learning: the least compiled code that gives
    the same numbers (one start, a deterministic env, every action valid, no time limit,
    nothing counted: CliffWalking), none of the engine's generality. Returns (its updates
    per second, the engine's), each run once on the same seed; the two must agree to the
    last bit (checked)."""
    model = envs.transition_model(envs.make("cliff"))
    m = model_arrays(model)
    assert (model.n_outcomes == 1).all() and m.n_starts[0] == 1 and model.time_limit is None
    q = np.zeros((runs, model.n_states, model.n_actions))
    streams, _ = run_streams(seed, runs)
    lengths = np.zeros((runs, episodes), dtype=np.int64)
    started = time.perf_counter()
    _floor(m.next_states[0], m.rewards[0], m.terminals[0], int(m.start_states[0, 0]), q, streams,
           lengths, episodes, ALPHA, GAMMA, EPSILON)
    floor = lengths.sum() / (time.perf_counter() - started)
    engine = run_batch(model, "q-learning", runs=runs, episodes=episodes, seed=seed,
                       alpha=ALPHA, gamma=GAMMA, epsilon=EPSILON)
    if not np.array_equal(engine.lengths, lengths):
        raise AssertionError("the floor loop and the engine disagree")
    return floor, engine.updates_per_second


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__)
    parser.add_argument("--episodes", type=int, default=300)
    parser.add_argument("--repeats", type=int, default=3)
    args = parser.parse_args()
    warm_up(*(agents.make_agent(name, 1, 1) for name in agents.agent_names()))
    print(f"{args.episodes} episodes per run, alpha {ALPHA} gamma {GAMMA} epsilon {EPSILON}, "
          f"median of {args.repeats}; engine threads: {engine_threads()}")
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
    print("  (Dyna-Q and Dyna-Q+ at their default 5 planning steps: real steps per second, "
          "each with 6 updates)")
    for name in ("dyna-q", "dyna-q-plus"):  # the floor: a quarter of Q-learning's
        rate = statistics.median(
            run_batch(envs.transition_model(envs.make("cliff")), name, runs=1000,
                      episodes=args.episodes, seed=seed, alpha=ALPHA, gamma=1.0,
                      epsilon=EPSILON, planning_steps=0).updates_per_second
            for seed in range(args.repeats))
        label = f"{name}, 0 planning"
        print(f"  {label:24s} {rate:14,.0f} updates/s {rate / rates['q-learning']:8.2f}x")
    # the trace agents at lambda 0 (the floor) and 0.9 (the traces list only the
    # pairs with one: a sweep visits those, not every pair); prioritized sweeping with a
    # budget of 1 (0 is refused: its real steps update nothing)
    extra = [(f"{name}, lambda {lam:g}", name, {"lam": lam})
             for name in ("sarsa-lambda", "q-lambda", "true-online-sarsa") for lam in (0.0, 0.9)]
    extra.append(("prioritized-sweeping, 1 planning", "prioritized-sweeping",
                  {"planning_steps": 1}))
    print("  (per real step:)")
    for label, name, params in extra:
        rate = statistics.median(
            run_batch(envs.transition_model(envs.make("cliff")), name, runs=1000,
                      episodes=args.episodes, seed=seed, alpha=ALPHA, gamma=1.0,
                      epsilon=EPSILON, **params).updates_per_second
            for seed in range(args.repeats))
        print(f"  {label:32s} {rate:14,.0f} updates/s {rate / rates['q-learning']:8.2f}x")
    # the cliff at gamma 1 is prioritized sweeping's hardest case (every -1 keeps about 130
    # of its 192 pairs queued, five offers a step); its own world, the Dyna maze, beside it
    maze = envs.transition_model(envs.make("dyna-maze"))
    pairs = []
    for seed in range(max(args.repeats, 5)):  # (each pair run back to back: the machine is noisy)
        q = run_batch(maze, "q-learning", runs=1000, episodes=50, seed=seed, alpha=ALPHA,
                      gamma=0.95, epsilon=EPSILON).updates_per_second
        ps = run_batch(maze, "prioritized-sweeping", runs=1000, episodes=50, seed=seed,
                       alpha=ALPHA, gamma=0.95, epsilon=EPSILON,
                       planning_steps=1).updates_per_second
        pairs.append((q, ps))
    print("\nDyna maze, gamma 0.95, 1000 runs x 50 episodes, prioritized sweeping with 1 planning "
          "step against Q-learning there (per real step)")
    print(f"  q-learning                       {statistics.median(p[0] for p in pairs):14,.0f} "
          "updates/s")
    print(f"  prioritized-sweeping, 1 planning {statistics.median(p[1] for p in pairs):14,.0f} "
          f"updates/s {statistics.median(p[1] / p[0] for p in pairs):8.2f}x")
    floor_loop(10, 10, 99)  # compile
    pairs = [floor_loop(1000, args.episodes, seed) for seed in range(max(args.repeats, 5))]
    floor = statistics.median(p[0] for p in pairs)
    engine = statistics.median(p[1] for p in pairs)
    ratio = statistics.median(p[1] / p[0] for p in pairs)
    print(f"\nCliffWalking, Q-learning, 1000 runs, gamma {GAMMA}: the machine's limit "
          f"(median of {len(pairs)}, the same numbers bit for bit)")
    print(f"  least code, same numbers         {floor:14,.0f} updates/s      1.0x")
    print(f"  batch engine                     {engine:14,.0f} updates/s {ratio:8.2f}x")


if __name__ == "__main__":
    main()
