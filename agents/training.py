"""Driving agents through episodes: ``train`` for results, ``stream`` for step-by-step views.

Both seed once: ``seed`` is split into a stream for the env and one for the agent, so the
same seed gives the same numbers. ``train`` steps through the env's transition table where
sampling it is what ``env.step`` would do (the toy_text envs and ours, behind gymnasium's
standard wrappers), else calls ``env.step``; the agent's stream is the same either way.
"""

from __future__ import annotations

import time
import weakref
from collections.abc import Callable, Iterator, Sequence
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from agents import rules
from agents.base import TDAgent, UpdateRecord
from agents.records import Episodes, Recorded
from agents.rng import RandomStream
from agents.validation import check_int

_PLAIN_WRAPPERS = {"TimeLimit", "OrderEnforcing", "PassiveEnvChecker"}


@dataclass(frozen=True)
class TrainingResult(Recorded):
    """One training run: what each episode recorded (:class:`agents.records.Episodes`;
    whether it reached a goal and the watched state's columns only with ``watch``)."""

    episodes: Episodes
    elapsed: float  # seconds spent
    used_table: bool
    """whether the run stepped through the transition table rather than env.step"""
    greedy_return: float | None = None
    """with ``greedy_episodes``: the mean return of the greedy policy after training"""


@dataclass(frozen=True)
class Watch:
    """What :func:`train` watches: a state and an action (``state`` -1: none) and the
    goal states (None: no episode reaches a goal)."""

    state: int = -1
    action: int = 0
    goal: np.ndarray | None = None

    def reached(self, terminated: bool, state: int) -> bool:
        return bool(terminated and self.goal is not None and self.goal[state])


def watched_value(agent: TDAgent, state: int, valid: Sequence[int]) -> float:
    """max over ``valid`` of the agent's values at ``state`` (Double Q: of its mean table),
    as the batch engine computes its probe's value."""
    values = agent._values(state)
    best = max(values[a] for a in valid)
    return 0.5 * best if _is_double(agent) else best


def _is_double(agent: TDAgent) -> bool:
    return hasattr(agent, "Q1")


@dataclass(frozen=True)
class StepRecord:
    """One step of one episode, as :func:`stream` yields it."""

    episode: int
    t: int
    """the step's index within the episode, from 0"""
    state: int
    action: int
    reward: float
    next_state: int
    terminated: bool
    truncated: bool
    updates: tuple[UpdateRecord, ...]
    next_action: int | None
    episode_return: float
    """the return so far, this step's reward included"""
    info: dict[str, Any] = field(default_factory=dict)

    @property
    def done(self) -> bool:
        return self.terminated or self.truncated


Seed = int | Sequence[int] | np.random.SeedSequence | None


def split_seed(seed: Seed) -> tuple[int | None, np.random.SeedSequence | None]:
    """An env seed and an agent seed, independent streams from one ``seed``.

    The batch engine's run r of ``seed`` uses ``split_seed((seed, r))``; run 0 is ``seed``
    itself (numpy's SeedSequence pads entropy with zeros)."""
    if seed is None:
        return None, None
    root = seed if isinstance(seed, np.random.SeedSequence) else np.random.SeedSequence(seed)
    env_ss, agent_ss = root.spawn(2)
    return int(env_ss.generate_state(1)[0]), agent_ss


def _check_run(n_episodes: int | None, max_steps: int | None) -> None:
    if n_episodes is not None:
        check_int("n_episodes", n_episodes, 1)
    if max_steps is not None:
        check_int("max_steps", max_steps, 1)


def _plain_wrappers(env: Any) -> bool:
    while hasattr(env, "env") and env is not env.unwrapped:
        if type(env).__name__ not in _PLAIN_WRAPPERS:
            return False
        env = env.env
    return True


_TABLES: weakref.WeakKeyDictionary[Any, dict[bool, Any]] = weakref.WeakKeyDictionary()


def _table(env: Any, use_action_mask: bool) -> Any:
    """(P with cumulative probabilities, start distribution, valid lists, time limit) or None.

    Built once per env (and mask setting) and P: the app trains in many short calls, and a
    map's P changes when it is drawn on or a timed change comes."""
    table = getattr(env.unwrapped, "P", None)
    if not _plain_wrappers(env) or not isinstance(table, dict):
        return None
    cache = _TABLES.setdefault(env, {})
    built = cache.get(use_action_mask)
    if built is None or built[0] is not table:
        cache[use_action_mask] = (table, _build_table(env, use_action_mask))
    return cache[use_action_mask][1]


def env_clock(env: Any) -> int:
    """The steps a map env has taken (its timed changes run on this clock; 0 elsewhere),
    with the changes due by now applied."""
    sync = getattr(env.unwrapped, "sync", None)
    if sync is None:
        return 0
    sync()
    return int(env.unwrapped.total_steps)


def tick_clock(env: Any, steps: int) -> None:
    """Tell a map env that ``steps`` more steps were taken through its table."""
    if hasattr(env.unwrapped, "sync"):
        env.unwrapped.total_steps += steps
        env.unwrapped.sync()


def _build_table(env: Any, use_action_mask: bool) -> Any:
    try:
        from envs.model import transition_model
    except ImportError:  # pragma: no cover - envs is part of the distribution
        return None
    model = transition_model(env)
    if not model.exact:
        return None
    return EnvTable.of(model, use_action_mask)


def cumulative(model: Any) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """What :func:`agents.rules.sample_index` draws from: the cumulative outcome
    probabilities (S, A, K) with each action's last real outcome at exactly 1, the start
    states (int64) and their cumulative probabilities (the last exactly 1). The reference
    loop and the batch engine both sample from these."""
    cum = np.cumsum(model.probs, axis=2)
    last = np.maximum(model.n_outcomes - 1, 0)
    np.put_along_axis(cum, last[..., None], 1.0, axis=2)
    starts = np.flatnonzero(model.start).astype(np.int64)
    start_cum = np.cumsum(model.start[starts])
    start_cum[-1] = 1.0
    return cum, starts, start_cum


@dataclass(frozen=True)
class EnvTable:
    """An env's transition model as nested lists, for the Python loop (the batch engine
    reads the same model as arrays, and both sample it with :mod:`agents.rules`)."""

    cum: list[list[list[float]]]
    """[s][a]: cumulative outcome probabilities (the last one 1)"""
    n_outcomes: list[list[int]]
    next_states: list[list[list[int]]]
    rewards: list[list[list[float]]]
    reward_std: list[list[list[float]]] | None
    """Gaussian reward spread per outcome (maxbias's B), or None"""
    terminals: list[list[list[bool]]]
    starts: list[int]
    start_cum: list[float]
    valid: list[list[int] | None]
    """[s]: the valid actions where the env masks some, else None (every action)"""
    time_limit: int | None
    changes: tuple[tuple[int, EnvTable], ...] = ()
    """a map's timed changes: (at-step, the table from then on), on the env's step clock"""

    @classmethod
    def of(cls, model: Any, use_action_mask: bool) -> EnvTable:
        cum, starts, start_cum = cumulative(model)
        valid: list[list[int] | None] = [None] * model.n_states
        if use_action_mask and not model.action_mask.all():
            valid = [np.flatnonzero(m).tolist() or None for m in model.action_mask]
        changes = tuple((at, cls.of(later, use_action_mask))
                        for at, later in getattr(model, "changes", ()))
        return cls(
            cum.tolist(), model.n_outcomes.tolist(), model.next_states.tolist(),
            model.rewards.astype(float).tolist(),
            None if model.reward_std is None else model.reward_std.tolist(),
            model.terminals.astype(bool).tolist(), starts.tolist(), start_cum.tolist(), valid,
            model.time_limit, changes,
        )


def train(
    env: Any,
    agent: TDAgent,
    n_episodes: int,
    *,
    max_steps: int | None = None,
    seed: Seed = None,
    use_action_mask: bool = True,
    keep_agent_stream: bool = False,
    record_last: bool = False,
    stop: Callable[[], bool] | None = None,
    greedy_episodes: int = 0,
    watch: Watch | None = None,
) -> TrainingResult:
    """Run ``n_episodes`` episodes, learning as it goes; returns per-episode returns and lengths.

    ``max_steps`` truncates an episode (as a time limit does: the last update bootstraps).
    ``use_action_mask`` honours ``info["action_mask"]`` where the env gives one.
    ``keep_agent_stream`` leaves the agent's random stream where it is (``seed`` then
    seeds the env alone), as :func:`agents.batch.advance` does. ``record_last`` leaves the
    UpdateRecords of the last episode's last step in ``agent.last_updates``. ``stop`` is
    asked between episodes and every 1,024 steps within one: once it says True the episode
    under way ends at that step, truncated as a time limit would end it, and no other begins (the
    result then holds the episodes run, fewer than ``n_episodes``). ``greedy_episodes``:
    after training, that many episodes of the greedy policy (ties broken at random) from
    the start, each at most the time limit or ``max_steps`` (1,000 with neither), learning
    nothing; their mean return is ``greedy_return``. On an env with a table this is the
    batch engine's evaluation, to the last bit (the same streams go on). ``watch``: a state
    and the goals to record per episode (``result.episodes``' successes and watched
    columns; the numbers do not change).
    """
    _check_run(n_episodes, max_steps)
    env_seed, agent_seed = split_seed(seed)
    if agent_seed is not None and not keep_agent_stream:
        agent.reseed(agent_seed)
    record = Episodes.empty(n_episodes, *((-1, 0) if watch is None else (watch.state,
                                                                         watch.action)))
    returns, lengths = record.returns, record.lengths
    recording, agent.record_updates = agent.record_updates, False
    started = time.perf_counter()
    try:
        clock = env_clock(env)  # (a map applies its due changes first)
        table = _table(env, use_action_mask)
        greedy = None
        if table is not None:
            env_stream = RandomStream(env_seed)
            end, done = _run_table(table, agent, returns, lengths, max_steps, env_stream,
                                   record_last, clock=clock, stop=stop,
                                   watch=None if watch is None else (watch, record))
            tick_clock(env, int(lengths.sum()))
            if greedy_episodes:
                greedy = greedy_return(table, agent, env_stream, greedy_episodes,
                                       _eval_limit(table.time_limit, max_steps), end)
        else:
            done = _run_env(env, agent, returns, lengths, max_steps, env_seed, use_action_mask,
                            record_last, stop,
                            watch=None if watch is None else (watch, record))
            if greedy_episodes:
                from envs.model import time_limit_of

                greedy = _greedy_env(env, agent, greedy_episodes, use_action_mask,
                                     _eval_limit(time_limit_of(env), max_steps))
    finally:
        agent.record_updates = recording
    return TrainingResult(record.head(done), time.perf_counter() - started, table is not None,
                          greedy)


GREEDY_LIMIT = 1000
"""steps a greedy episode may last where neither a time limit nor max_steps bounds it"""


def _eval_limit(time_limit: int | None, max_steps: int | None) -> int:
    limits = [x for x in (time_limit, max_steps) if x is not None]
    return min(limits) if limits else GREEDY_LIMIT


def greedy_return(table: EnvTable, agent: TDAgent, rng: RandomStream, episodes: int,
                  limit: int, clock: int = 0) -> float:
    """The mean return of ``episodes`` greedy episodes on ``table`` (its layer at step
    ``clock``), from starts and outcomes drawn with ``rng``, ties broken with the agent's
    stream: what the batch engine's evaluation after training does, in Python."""
    layers = [table] + [later for _, later in table.changes]
    layer = layers[sum(1 for at, _ in table.changes if at < clock)]
    valid = [v if v is not None else agent._all_actions for v in layer.valid]
    sample = rules.sample_index
    total = 0.0
    for _ in range(episodes):
        s = layer.starts[sample(layer.start_cum, len(layer.starts), rng)]
        g = 0.0
        for _t in range(limit):
            a = rules.greedy(agent._values(s), valid[s], len(valid[s]), agent._stream)
            k = sample(layer.cum[s][a], layer.n_outcomes[s][a], rng)
            r = layer.rewards[s][a][k]
            if layer.reward_std is not None and layer.reward_std[s][a][k] > 0.0:
                r += layer.reward_std[s][a][k] * rules.normal(rng)
            g += r
            if layer.terminals[s][a][k]:
                break
            s = layer.next_states[s][a][k]
        total += g
    return total / episodes


def _greedy_env(env: Any, agent: TDAgent, episodes: int, use_action_mask: bool,
                limit: int) -> float:
    """:func:`greedy_return` through ``env.step`` (an env without a table)."""
    total = 0.0
    for _ in range(episodes):
        state, info = env.reset()
        for _t in range(limit):
            mask = info.get("action_mask") if use_action_mask else None
            valid = agent._valid(mask)
            action = rules.greedy(agent._values(int(state)), valid, len(valid), agent._stream)
            state, reward, terminated, truncated, info = env.step(action)
            total += float(reward)
            if terminated or truncated:
                break
    return total / episodes


def _run_table(
    table: EnvTable, agent: TDAgent, returns: np.ndarray, lengths: np.ndarray,
    max_steps: int | None, rng: RandomStream, record_last: bool = False, clock: int = 0,
    stop: Callable[[], bool] | None = None,
    watch: tuple[Watch, Episodes | None] | None = None,
) -> tuple[int, int]:
    """The env sampled from its table with ``rng``: the batch engine's episode loop, in
    Python. ``record_last`` keeps the UpdateRecords of the last episode's last step in
    ``agent.last_updates`` (the app shows the last one after a fast-forward). ``clock``:
    the env's steps so far, on which a map's timed changes come (as the engine counts
    them: a change at step n applies from the n+1-th step on). ``stop``: as :func:`train`
    takes it. ``watch``: what to watch and where to write it down, per episode. Returns
    the clock after, and the episodes run."""
    limits = [x for x in (table.time_limit, max_steps) if x is not None]
    limit = min(limits) if limits else -1
    all_actions = agent._all_actions
    valid = [v if v is not None else all_actions for v in table.valid]
    phases = [table] + [later for _, later in table.changes]
    change_at = [at for at, _ in table.changes]

    def layer(p: int) -> tuple[Any, ...]:
        """The step clock of the change after layer ``p`` (-1: none), then its lists."""
        table = phases[p]
        return (change_at[p] if p < len(change_at) else -1, table.cum, table.n_outcomes,
                table.next_states, table.rewards, table.terminals, table.reward_std,
                table.starts, table.start_cum)

    phase = sum(1 for at in change_at if at <= clock)
    (following, cum, n_outcomes, next_states, rewards, terminals, spread, starts,
     start_cum) = layer(phase)
    sample = rules.sample_index
    begin, step = agent._begin, agent._step
    seen_state, seen_action = (watch[0].state, watch[0].action) if watch else (-1, 0)
    episodes = len(returns)
    for episode in range(len(returns)):
        if stop is not None and stop():
            episodes = episode
            break
        recording = record_last and episode == len(returns) - 1
        if recording:
            agent.record_updates, agent.last_updates = True, []
        if clock == following:  # a timed change, due as the episode starts
            phase += 1
            (following, cum, n_outcomes, next_states, rewards, terminals, spread, starts,
             start_cum) = layer(phase)
        s = starts[sample(start_cum, len(starts), rng)]
        a: int | None = begin(s, valid[s])
        total, t, stopped, seen, hit, term = 0.0, 0, False, 0, 0, False
        while a is not None:
            if s == seen_state:
                seen += 1
                hit += a == seen_action
            if clock == following:  # a timed change: the new grid from this step on
                phase += 1
                (following, cum, n_outcomes, next_states, rewards, terminals, spread, starts,
                 start_cum) = layer(phase)
            clock += 1
            k = sample(cum[s][a], n_outcomes[s][a], rng)
            r = rewards[s][a][k]
            if spread is not None and spread[s][a][k] > 0.0:
                r += spread[s][a][k] * rules.normal(rng)
            term = terminals[s][a][k]
            s = next_states[s][a][k]
            t += 1
            total += r
            cut = t == limit
            if stop is not None and (t & 1023) == 0 and not term and stop():
                cut = stopped = True  # the episode ends here, as a time limit ends it
            if recording:  # (the last step's updates are kept, as _run_env keeps them)
                agent.last_updates = []
            a = step(r, s, term, cut, valid[s])
        returns[episode] = total
        lengths[episode] = t
        if watch is not None:
            _write_down(watch, episode, agent, term, s, seen, hit, valid)
        if stopped:
            episodes = episode + 1
            break
    return clock, episodes


def _write_down(watch: tuple[Watch, Episodes | None], episode: int, agent: TDAgent,
                terminated: bool, last_state: int, seen: int, hit: int,
                valid: Sequence[Sequence[int]]) -> None:
    what, out = watch
    assert out is not None
    out.successes[episode] = what.reached(terminated, last_state)
    if what.state >= 0:
        assert out.visits is not None and out.hits is not None and out.values is not None
        out.visits[episode], out.hits[episode] = seen, hit
        out.values[episode] = watched_value(agent, what.state, valid[what.state])


def _run_env(
    env: Any, agent: TDAgent, returns: np.ndarray, lengths: np.ndarray,
    max_steps: int | None, env_seed: int | None, use_action_mask: bool,
    record_last: bool = False, stop: Callable[[], bool] | None = None,
    watch: tuple[Watch, Episodes | None] | None = None,
) -> int:
    last: tuple[UpdateRecord, ...] = ()
    seen_state, seen_action = (watch[0].state, watch[0].action) if watch else (-1, 0)
    valid = [agent._all_actions] * agent.n_states
    runner = EpisodeRunner(env, agent, env_seed, max_steps, use_action_mask)
    episodes = len(returns)
    for episode in range(len(returns)):
        if stop is not None and stop():
            episodes = episode
            break
        if record_last and episode == len(returns) - 1:
            agent.record_updates = True
        stopped, seen, hit = False, 0, 0
        while True:
            if stop is not None and (runner.t & 1023) == 1023 and runner.in_episode and stop():
                runner.cut_next = stopped = True
            record = runner.step()
            last = record.updates or last
            if record.state == seen_state:
                seen += 1
                hit += record.action == seen_action
            if record.done:
                break
        returns[episode] = record.episode_return
        lengths[episode] = record.t + 1
        if watch is not None:
            _write_down(watch, episode, agent, record.terminated, record.next_state, seen, hit,
                        valid)
        if stopped:
            episodes = episode + 1
            break
    if record_last:
        agent.last_updates = list(last)
    return episodes


class EpisodeRunner:
    """An agent on an env through ``env.step``, one step at a time, episode after episode.

    Its whole state is a few numbers (:meth:`progress`), so a lab can be saved mid-episode
    and resumed exactly (with the agent's and the env's own state). ``env_seed`` seeds the
    first episode's reset; the env's generator goes on from there."""

    def __init__(self, env: Any, agent: TDAgent, env_seed: int | None = None,
                 max_steps: int | None = None, use_action_mask: bool = True) -> None:
        self.env = env
        self.agent = agent
        self.env_seed = env_seed
        self.max_steps = max_steps
        self.use_action_mask = use_action_mask
        self.episode = 0
        """episodes finished"""
        self.in_episode = False
        self.state = 0
        self.action: int | None = None
        self.t = 0
        self.total = 0.0
        self.cut_next = False
        """end the episode at the next step, truncated (as a time limit would)"""

    def _mask(self, info: dict[str, Any]) -> list[int]:
        return self.agent._valid(info.get("action_mask") if self.use_action_mask else None)

    def step(self) -> StepRecord:
        """One step (the first of a new episode, if the last one is over)."""
        agent, env = self.agent, self.env
        if not self.in_episode:
            state, info = env.reset(seed=self.env_seed if self.episode == 0 else None)
            self.state = int(state)
            self.action = agent._begin(self.state, self._mask(info))
            self.t, self.total, self.in_episode = 0, 0.0, True
        action, t = self.action, self.t
        assert action is not None
        agent.last_updates = []
        next_state, reward, terminated, truncated, info = env.step(action)
        next_state, reward = int(next_state), float(reward)
        truncated = bool(truncated) or (self.max_steps is not None and t + 1 >= self.max_steps) \
            or (self.cut_next and not terminated)
        self.cut_next = False
        next_action = agent._step(reward, next_state, bool(terminated), truncated,
                                  self._mask(info))
        self.total += reward
        record = StepRecord(self.episode, t, self.state, action, reward, next_state,
                            bool(terminated), truncated, tuple(agent.last_updates), next_action,
                            self.total, info)
        self.state, self.action, self.t = next_state, next_action, t + 1
        if next_action is None:
            self.in_episode = False
            self.episode += 1
        return record

    def progress(self) -> dict[str, Any]:
        """Where it is, as JSON-ready values."""
        return {"episode": self.episode, "in_episode": self.in_episode, "state": self.state,
                "action": self.action, "t": self.t, "total": self.total,
                "env_seed": self.env_seed}

    def resume(self, progress: dict[str, Any]) -> None:
        """Go on from :meth:`progress` (the env and agent restored separately)."""
        try:
            self.episode = int(progress["episode"])
            self.in_episode = bool(progress["in_episode"])
            self.state = int(progress["state"])
            action = progress["action"]
            self.action = None if action is None else int(action)
            self.t = int(progress["t"])
            self.total = float(progress["total"])
            seed = progress["env_seed"]
            self.env_seed = None if seed is None else int(seed)
        except (KeyError, TypeError, ValueError) as exc:
            raise ValueError(f"bad episode progress: {exc!r}") from None
        if self.in_episode and self.action is None:
            raise ValueError("bad episode progress: an episode under way needs an action")


def stream(
    env: Any,
    agent: TDAgent,
    *,
    seed: Seed = None,
    n_episodes: int | None = None,
    max_steps: int | None = None,
    use_action_mask: bool = True,
) -> Iterator[StepRecord]:
    """Step records, episode after episode (for ever, or ``n_episodes``), through ``env.step``.

    Each record carries the updates the agent made on that step, with every number used.
    """
    _check_run(n_episodes, max_steps)
    env_seed, agent_seed = split_seed(seed)
    if agent_seed is not None:
        agent.reseed(agent_seed)
    runner = EpisodeRunner(env, agent, env_seed, max_steps, use_action_mask)
    while n_episodes is None or runner.episode < n_episodes:
        yield runner.step()
