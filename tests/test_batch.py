"""The batch engine gives the reference agents' numbers exactly, and is reproducible."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

import agents
import envs
from agents.batch import run_batch, run_seed
from agents.training import split_seed

SEED = 11


def _exact(env_name: str, env_kwargs: dict, name: str, params: dict, episodes: int,
           runs: int = 2, max_steps: int | None = None) -> None:
    """Run r of the batch is agents.train with seed run_seed(SEED, r): the same returns,
    lengths and final table, to the last bit."""
    env = envs.make(env_name, **env_kwargs)
    n_s, n_a = env.observation_space.n, env.action_space.n
    batch = run_batch(env, name, runs=runs, episodes=episodes, seed=SEED, return_q=True,
                      max_steps=max_steps, **params)
    assert batch.q is not None
    for r in range(runs):
        agent = agents.make_agent(name, n_s, n_a, **params)
        ref = agents.train(env, agent, episodes, seed=run_seed(SEED, r), max_steps=max_steps)
        assert ref.used_table
        np.testing.assert_array_equal(ref.returns, batch.returns[r])
        np.testing.assert_array_equal(ref.lengths, batch.lengths[r])
        np.testing.assert_array_equal(agent.Q, batch.q[r])


STRATEGIES = {
    "epsilon": {"epsilon": 0.1},
    "boltzmann": {"exploration": "boltzmann", "temperature": 0.5},
    "ucb": {"exploration": "ucb", "c": 1.0},
}


@pytest.mark.parametrize("strategy", list(STRATEGIES))
@pytest.mark.parametrize("name", agents.agent_names())
def test_every_algorithm_and_strategy_gives_the_reference_numbers(name: str,
                                                                  strategy: str) -> None:
    # Boltzmann: numba's exp and Python's math.exp are the same libm call here, so even
    # its numbers agree exactly (tested exactly, not to 1e-12)
    params = {"alpha": 0.5, "gamma": 1.0, **STRATEGIES[strategy]}
    if name in ("sarsa-lambda", "q-lambda", "true-online-sarsa"):
        # traces at alpha 0.5 and gamma 1 on the cliff's loops move a pair by up to
        # alpha / (1 - gamma lambda) = 5 times its error: they diverge (as the theory says
        # they may); a step size they are stable at
        params.update(alpha=0.1, lam=0.5)
        _exact("cliff", {}, name, params, 25, max_steps=5000)
        return
    _exact("cliff", {}, name, params, 25)


@pytest.mark.parametrize(
    ("env_name", "env_kwargs", "name", "params", "episodes"),
    [
        # schedules: linear epsilon, exponential epsilon (the chapter's decay), step, and
        # a decaying Boltzmann temperature; stochastic transitions and a time limit
        ("cliff", {}, "q-learning",
         {"alpha": 0.5, "gamma": 1.0, "init_value": 5.0,
          "schedule": agents.LinearSchedule(0.3, 0.0, 0.005)}, 40),
        ("cliff", {}, "sarsa",
         {"alpha": 0.5, "gamma": 1.0, "epsilon": 0.5, "epsilon_decay": 0.95,
          "epsilon_min": 0.05}, 40),
        ("frozenlake", {}, "expected-sarsa",
         {"alpha": 0.2, "gamma": 0.95, "schedule": agents.StepSchedule(0.5, 0.01, 20.0)}, 150),
        ("frozenlake", {}, "q-learning",
         {"alpha": 0.2, "gamma": 0.95, "exploration": "boltzmann", "temperature": 0.5,
          "schedule": agents.ExponentialSchedule(0.5, 0.05, 0.99)}, 150),
        # adaptive alpha (1 / (1 + N(s, a)))
        ("windy", {}, "sarsa", {"alpha": "adaptive", "gamma": 1.0, "epsilon": 0.1}, 30),
        ("frozenlake", {"is_slippery": False}, "double-q",
         {"alpha": "adaptive", "gamma": 0.9, "exploration": "ucb", "c": 0.5}, 60),
        # n-step returns on stochastic wind, n = 1 and n = 5
        ("windy-stochastic", {}, "n-step-sarsa", {"alpha": 0.3, "gamma": 1.0, "n": 5}, 30),
        ("windy-stochastic", {}, "n-step-sarsa", {"alpha": 0.3, "gamma": 0.9, "n": 1}, 30),
        # action masks and Gaussian rewards (the maximization-bias MDP)
        ("maxbias", {}, "double-q", {"alpha": 0.1, "gamma": 1.0, "epsilon": 0.1}, 100),
        ("maxbias", {}, "expected-sarsa", {"alpha": 0.1, "gamma": 1.0, "epsilon": 0.1}, 100),
        ("maxbias", {"n_actions_b": 30}, "q-learning",
         {"alpha": 0.1, "gamma": 1.0, "exploration": "ucb", "c": 2.0}, 100),
        # Taxi: 500 states, a random start, its action mask
        ("taxi", {}, "q-learning", {"alpha": 0.5, "gamma": 0.99, "epsilon": 0.1}, 20),
        ("taxi", {}, "n-step-sarsa",
         {"alpha": 0.5, "gamma": 0.99, "exploration": "boltzmann", "temperature": 2.0}, 10),
    ],
)
def test_every_feature_gives_the_reference_numbers(env_name: str, env_kwargs: dict, name: str,
                                                   params: dict, episodes: int) -> None:
    _exact(env_name, env_kwargs, name, params, episodes)


@pytest.mark.parametrize("name", ["q-learning", "n-step-sarsa", "double-q"])
def test_max_steps_truncation_gives_the_reference_numbers(name: str) -> None:
    # truncated episodes bootstrap (n-step flushes with Q(S', A')); gamma < 1 keeps the
    # values finite while episodes are cut at 30 steps
    _exact("cliff", {}, name, {"alpha": 0.5, "gamma": 0.9, "epsilon": 0.1}, 30,
           max_steps=30)


def test_run_zero_is_the_seed_itself() -> None:
    env = envs.make("windy-stochastic")
    batch = run_batch(env, "sarsa", runs=1, episodes=20, seed=5, alpha=0.5, gamma=1.0)
    agent = agents.make_agent("sarsa", 70, 8, alpha=0.5, gamma=1.0)  # king's moves
    np.testing.assert_array_equal(agents.train(env, agent, 20, seed=5).returns,
                                  batch.returns[0])


def test_the_kernel_cache_is_the_users_and_follows_the_code(tmp_path: Path,
                                                            monkeypatch: pytest.MonkeyPatch) -> None:
    # numba's own cache watches _kernels.py only, and sits beside the installed source: the
    # kernels live in the user's cache folder under a digest of the files compiled into
    # them (rules, primitives' constants, steps, _compiled, _kernels) and of numba's and
    # Python's versions
    from agents import _kernel_cache, _kernels, rules

    assert set(_kernel_cache.SOURCES) == {"rules.py", "primitives.py", "steps.py",
                                          "_compiled.py", "_kernels.py"}
    folder = Path(_kernels.__file__).parent
    texts = tuple((folder / name).read_bytes() for name in _kernel_cache.SOURCES)
    assert _kernel_cache.DIGEST == _kernel_cache.code_digest(texts)
    for i in range(len(texts)):  # an edit to any of them is a new digest
        edited = tuple(text + b"# edited" if j == i else text for j, text in enumerate(texts))
        assert _kernel_cache.code_digest(edited) != _kernel_cache.DIGEST
    assert _kernel_cache.code_digest((texts[0] + texts[1], b"", *texts[2:])) != \
        _kernel_cache.DIGEST
    monkeypatch.setenv("XDG_CACHE_HOME", str(tmp_path))
    monkeypatch.setattr(_kernel_cache, "_FOLDER", False)  # (looked for afresh)
    locator = _kernel_cache.TabrlCacheLocator.from_function(_kernels._run_batch,
                                                            _kernels.__file__)
    assert locator is not None
    assert Path(locator.get_cache_path()) == tmp_path / "tabrl" / "numba" / _kernel_cache.DIGEST
    assert (tmp_path / "tabrl" / "numba" / _kernel_cache.DIGEST).is_dir()
    assert locator.get_source_stamp() == _kernel_cache.DIGEST
    # a function of any other file is left to numba's own locators
    assert _kernel_cache.TabrlCacheLocator.from_function(rules.uniform, rules.__file__) is None


def test_the_compiled_generator_is_numpys_sfc64() -> None:
    from agents._kernels import sfc64_uniform

    state = agents.rng.sfc64_state(123)
    ours = [sfc64_uniform(state) for _ in range(1000)]
    np.testing.assert_array_equal(ours, np.random.Generator(np.random.SFC64(123)).random(1000))


def test_same_seed_same_numbers_whatever_the_chunking_and_threads(
        monkeypatch: pytest.MonkeyPatch) -> None:
    from agents.batch import engine_threads

    env = envs.make("windy-stochastic")
    kwargs = {"runs": 40, "episodes": 30, "alpha": 0.5, "gamma": 1.0, "epsilon": 0.1}
    a = run_batch(env, "sarsa", seed=3, **kwargs)
    b = run_batch(env, "sarsa", seed=3, chunk_runs=7, **kwargs)
    monkeypatch.setenv("NUMBA_NUM_THREADS", "1")
    assert engine_threads() == 1
    c = run_batch(env, "sarsa", seed=3, **kwargs)
    monkeypatch.setenv("NUMBA_NUM_THREADS", "3")  # (more threads than this machine's CPUs)
    e = run_batch(env, "sarsa", seed=3, **kwargs)
    for other in (b, c, e):
        np.testing.assert_array_equal(a.returns, other.returns)
        np.testing.assert_array_equal(a.lengths, other.lengths)
        np.testing.assert_array_equal(a.greedy_returns, other.greedy_returns)
    d = run_batch(env, "sarsa", seed=4, **kwargs)
    assert not np.array_equal(a.returns, d.returns)


def test_results_shapes_tables_successes_and_greedy_returns() -> None:
    env = envs.make("cliff")
    goal = np.zeros(48, dtype=bool)
    goal[47] = True
    result = run_batch(env, "q-learning", runs=20, episodes=300, seed=0, alpha=0.5,
                       gamma=1.0, epsilon=0.1, return_q=True, goal_states=goal)
    assert result.returns.shape == result.lengths.shape == (20, 300)
    assert result.q is not None and result.q.shape == (20, 48, 4)
    assert result.successes.all()  # every Cliff Walking episode ends at the goal
    np.testing.assert_array_equal(result.greedy_returns, -13.0)  # the cliff edge path
    q_star, _ = agents.value_iteration(env, 1.0)
    assert np.abs(result.q[:, 36, 0] - q_star[36, 0]).max() < 0.5  # Q(start, up) heads for Q*
    progress = []
    run_batch(env, "sarsa", runs=10, episodes=5, chunk_runs=4, progress=progress.append)
    assert progress == [4, 8, 10]


def test_batch_refuses_what_it_cannot_run() -> None:
    with pytest.raises(ValueError, match="full transition model"):
        run_batch(envs.make("taxi", fickle_passenger=True), "q-learning", runs=2, episodes=2)
    with pytest.raises(ValueError, match="runs must be an integer >= 1"):
        run_batch(envs.make("cliff"), "q-learning", runs=0, episodes=2)
    with pytest.raises(ValueError, match="states"):
        run_batch(envs.make("cliff"), agents.QLearningAgent(16, 4), runs=2, episodes=2)


@pytest.mark.parametrize("name", agents.agent_names())
def test_advance_trains_the_agent_itself_exactly_as_train_does(name: str) -> None:
    from agents.batch import advance

    env = envs.make("cliff")
    params = {"alpha": 0.5, "gamma": 1.0, "epsilon": 0.1}
    ours = agents.make_agent(name, 48, 4, **params)
    ours.reseed(split_seed(3)[1])  # what train(seed=3) does to the agent's stream
    result = advance(env, ours, 30, seed=3)
    ref = agents.make_agent(name, 48, 4, **params)
    ref_result = agents.train(env, ref, 30, seed=3)
    np.testing.assert_array_equal(result.returns[0], ref_result.returns)
    np.testing.assert_array_equal(ours.Q, ref.Q)
    np.testing.assert_array_equal(ours.visit_counts, ref.visit_counts)
    np.testing.assert_array_equal(ours.action_counts, ref.action_counts)
    assert (ours.total_steps, ours.episodes_done) == (ref.total_steps, ref.episodes_done)
    # the agent's own stream goes on from where the engine left it, not a number skipped
    assert ours.progress()["stream"] == ref.progress()["stream"]


def test_advance_carries_schedules_counts_and_double_tables() -> None:
    from agents.batch import advance

    env = envs.make("cliff")
    agent = agents.DoubleQLearningAgent(48, 4, alpha=0.5, gamma=1.0, epsilon=1.0,
                                        epsilon_decay=0.99, epsilon_min=0.05)
    advance(env, agent, 300, seed=0)
    assert agent.epsilon == pytest.approx(max(0.05, 0.99**300))
    assert agent.Q1.any() and agent.Q2.any() and not np.array_equal(agent.Q1, agent.Q2)
    assert agents.greedy_path(agent.Q, envs.transition_model(env))[-1] == 47
    ucb = agents.SARSAAgent(48, 4, alpha=0.5, gamma=1.0, exploration=agents.UCBExploration(1.0))
    result = advance(env, ucb, 30, seed=1)
    # SARSA chooses once at the start and once after every step but the last of an episode
    assert ucb.action_counts.sum() == ucb.total_steps == result.updates
    # the reference agent goes on stepping from where the engine left it
    more = agents.train(env, ucb, 5, seed=2)
    assert ucb.episodes_done == 35 and more.returns.shape == (5,)


@pytest.mark.parametrize("name", ["sarsa", "n-step-sarsa", "double-q"])
def test_advance_recording_the_last_episode_gives_the_same_numbers(name: str) -> None:
    # the last episode runs through the reference loop, the two streams handed over: the
    # same tables, and the update records of that episode (what the app's inspector shows)
    from agents.batch import advance

    env = envs.make("windy-stochastic")
    params = {"alpha": 0.5, "gamma": 1.0, "epsilon": 0.1}
    plain = agents.make_agent(name, 70, 8, seed=1, **params)
    recorded = agents.make_agent(name, 70, 8, seed=1, **params)
    a = advance(env, plain, 12, seed=5)
    b = advance(env, recorded, 12, seed=5, record_last=True)
    np.testing.assert_array_equal(a.returns, b.returns)
    np.testing.assert_array_equal(plain.Q, recorded.Q)
    assert plain.progress()["stream"] == recorded.progress()["stream"]
    last = recorded.last_updates[-1]
    table = recorded.Q if name != "double-q" else (recorded.Q1 if last.table == 1 else recorded.Q2)
    assert last.kind == "terminal" and table[last.state, last.action] == last.new_value
    assert not plain.last_updates and recorded.record_updates


@pytest.mark.parametrize(("env_name", "name", "state"), [
    ("frozenlake", "q-learning", 0),  # goals and holes: success is the goal alone
    ("maxbias", "double-q", 0),  # A watched: the left share, and the mean of two tables
    ("cliff", "sarsa", 36),  # the start, left every step it falls back there
])
def test_the_watch_records_the_same_episodes_in_python_compiled_and_recording(
        env_name: str, name: str, state: int) -> None:
    # the app's per-episode measures (success, action-share, value) come from whichever
    # path trained the lane: stepping, agents.train, or the engine with its last episode
    # recorded; the three must agree to the bit
    from agents.batch import advance
    from agents.training import Watch

    env = envs.make(env_name)
    model = envs.transition_model(env)
    watch = Watch(state, 0, envs.goal_states(env))
    got = []
    for way in ("python", "compiled", "recording"):
        agent = agents.make_agent(name, model.n_states, model.n_actions, alpha=0.1, epsilon=0.1,
                                  seed=3)
        if way == "python":
            r = agents.train(env, agent, 150, seed=5, keep_agent_stream=True, watch=watch)
            w = r.episodes
            got.append((r.returns, w.successes, w.visits, w.hits, w.values))
        else:
            b = advance(model, agent, 150, seed=5, watch=watch, record_last=way == "recording")
            p = b.episodes
            assert p.visits is not None and p.hits is not None and p.values is not None
            got.append((b.returns[0], b.successes[0], p.visits[0], p.hits[0], p.values[0]))
    for other in got[1:]:
        for ours, theirs in zip(got[0], other, strict=True):
            np.testing.assert_array_equal(ours, theirs)
    returns, successes, visits, hits, values = got[0]
    assert (visits >= 1).all() and (hits <= visits).all()  # every episode starts there
    if env_name == "frozenlake":  # the goal pays 1, nothing else pays
        np.testing.assert_array_equal(successes, returns == 1.0)
    if env_name == "maxbias":  # A's left leads to B, whose value is learnt; right is 0
        assert successes.sum() == 0 and 0 < hits.sum() < visits.sum()


NOPATH_MAP = "name = \"No path\"\ngrid = '''\nS.#..\n..#.G\n'''\n"


@pytest.mark.parametrize(("env_name", "algorithm", "episodes"), [
    ("cliff", "q-learning", 30),  # deterministic: one evaluation episode
    ("cliff", "sarsa", 3),  # barely trained: its greedy policy can loop to the cap
    ("frozenlake", "expected-sarsa", 50),  # slippery: twenty, the starts and slips drawn
    ("windy-stochastic", "double-q", 20),
    ("taxi", "q-learning", 20),  # masked actions, a time limit
    ("maxbias", "double-q", 30),  # Gaussian rewards
    ("nopath", "n-step-sarsa", 2),  # no path to the goal: every greedy episode loops
])
def test_the_kernels_greedy_evaluation_is_pythons(tmp_path: Path, env_name: str,
                                                  algorithm: str, episodes: int) -> None:
    """run_batch's greedy_returns against agents.train(..., greedy_episodes=K): the same
    streams going on after training, the same ties, the same caps: the same number."""
    if env_name == "nopath":
        path = tmp_path / "nopath.toml"
        path.write_text(NOPATH_MAP, encoding="utf-8")
        env_name = f"map:{path}"
    env = envs.make(env_name)
    n_s, n_a = env.observation_space.n, env.action_space.n  # type: ignore[attr-defined]
    params = {"alpha": 0.5, "gamma": 0.9, "epsilon": 0.1}
    for run in range(3):
        seed = run_seed(11, run)
        agent = agents.make_agent(algorithm, n_s, n_a, **params)
        result = agents.train(env, agent, episodes, seed=seed, greedy_episodes=5,
                              max_steps=5_000)
        batch = run_batch(env, algorithm, runs=1, episodes=episodes, seed=seed, eval_episodes=5,
                          max_steps=5_000, **params)
        np.testing.assert_array_equal(result.returns, batch.returns[0])
        assert result.greedy_return == batch.greedy_returns[0], (run, result.greedy_return)
        if env_name.startswith("map:"):  # it loops: every step costs 1, to the cap
            assert result.greedy_return == -5_000.0


def test_each_algorithm_is_one_step_function_run_by_the_agent_and_the_kernel() -> None:
    # the agents run their step from agents.steps; the engine compiles the same function
    # (by its code), binding each primitive a step may call to a twin with the same
    # parameters, and its loop names no algorithm
    import inspect

    from agents import _kernels, steps
    from agents.algorithms import ALGORITHMS, ENGINE_STEPS, engine_code
    from agents.batch import _ALGORITHMS

    assert set(_ALGORITHMS) == {a.agent for a in ALGORITHMS} == set(agents.AGENTS.values())
    for entry in ALGORITHMS:  # each algorithm's kernel runs its own step
        assert ENGINE_STEPS[engine_code(entry)] is entry.agent.rule
        assert _ALGORITHMS[entry.agent] == engine_code(entry)
    for name in steps.PRIMITIVES:
        ours, twin = getattr(steps, name), getattr(_kernels, name)
        assert list(inspect.signature(ours).parameters) == \
            list(inspect.signature(twin).parameters), name
    loop = inspect.getsource(_kernels._run_batch)
    for name in ("Q_LEARNING", "SARSA", "EXPECTED", "N_STEP", "td_update", "n_step_return"):
        assert name not in loop, name


def test_each_kernel_compiles_its_loop_under_its_own_name() -> None:
    # numba names a compiled function by its qualified name and a counter of the process:
    # two kernels cached by two processes under one name ran each other's loop (found when
    # prioritized sweeping's were compiled in two processes); each loop, and each function
    # a kernel compiles of its own, has its own name
    from agents import _kernels

    kernels = [_kernels._make_kernel(algorithm, kind) for algorithm, kind in
               ((0, 0), (9, 0), (9, 2))]
    assert [k.py_func.__qualname__ for k in kernels] == \
        ["run_batch_0_0", "run_batch_9_0", "run_batch_9_2"]
    acts = [k.py_func.__globals__["act"].py_func.__qualname__ for k in kernels]
    assert acts == ["act_0_0", "act_9_0", "act_9_2"]
