"""One lane of the experiment the app shows: an agent on its own env instance, with its
seeded streams, its episode under way and its history (:class:`EpisodeHistory`). Plain
Python: the widgets only draw what this holds; :mod:`tui.lab.simulation` keeps the lanes
in lockstep."""

from __future__ import annotations

import dataclasses
from collections.abc import Callable
from dataclasses import dataclass, field
from typing import Any

import numpy as np

import agents
import agents.batch
import envs
from agents.base import TDAgent, UpdateRecord
from agents.records import FIELDS, Episodes
from agents.training import EpisodeRunner, StepRecord, Watch, env_clock, split_seed, tick_clock, watched_value
from envs.layout import Layout
from envs.state import snapshot as snapshot_env
from tui.lab.config import ResolvedAgent
from tui.lab.learner import LearnerError
from tui.lab.measures import Measure
from tui.lab.settings import EPISODE_CAP

#: the most points an episode history keeps (a lab file asking for more is refused)
MAX_HISTORY = 10_000_000


class EpisodeHistory:
    """Return, length, success and one watched state's record of every episode, in
    bounded memory.

    Fast-forward can finish hundreds of thousands of episodes a second, so past
    ``capacity`` points neighbouring points are merged (averaged) and each point stands for
    twice as many episodes as before: the curve keeps its shape, the memory stays fixed.
    Totals (episodes, steps) stay exact."""

    def __init__(self, capacity: int = 100_000) -> None:
        self.capacity = capacity - capacity % 2
        self.clear()

    def clear(self) -> None:
        self._points = np.zeros((self.capacity, len(FIELDS)))
        self._n = 0  # points stored
        self._stride = 1  # episodes per point
        self._partial: list[tuple[float, ...]] = []  # episodes not yet a whole point
        self.episodes = 0
        self.steps = 0
        self.last_return: float | None = None

    def __len__(self) -> int:
        return self.episodes

    def extend(self, episodes: Episodes) -> None:
        """Episodes' records, one after another (a column not recorded: zeros)."""
        returns = np.ravel(episodes.returns).astype(float)
        if returns.size == 0:
            return
        self.episodes += returns.size
        self.steps += episodes.updates
        self.last_return = float(returns[-1])
        rows = np.zeros((returns.size, len(FIELDS)))
        for name, values in episodes.columns().items():
            rows[:, FIELDS.index(name)] = np.ravel(values)
        pending = self._partial + [tuple(row) for row in rows.tolist()]
        self._partial = []
        while pending:
            if self._n == self.capacity:
                self._compact()
            take = len(pending) - len(pending) % self._stride
            if take == 0:
                self._partial = pending
                return
            room = (self.capacity - self._n) * self._stride
            take = min(take, room)
            block = np.array(pending[:take]).reshape(-1, self._stride, len(FIELDS)).mean(axis=1)
            k = block.shape[0]
            self._points[self._n:self._n + k] = block
            self._n += k
            pending = pending[take:]

    def _compact(self) -> None:
        half = self._n // 2
        self._points[:half] = self._points[: 2 * half].reshape(half, 2, -1).mean(axis=1)
        self._n = half
        self._stride *= 2

    def series(self) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """(episode number at each point's centre, mean return, mean length)."""
        return self.x(), self.column("returns"), self.column("lengths")

    def x(self) -> np.ndarray:
        """The episode number at each point's centre."""
        return (np.arange(self._n) * self._stride + (self._stride + 1) / 2).astype(float)

    def column(self, name: str) -> np.ndarray:
        """Each point's mean of one of the record's columns (:data:`agents.records.FIELDS`;
        the watched action's share of a point is hits / visits, a ratio of means)."""
        return self._points[: self._n, FIELDS.index(name)].copy()

    @property
    def stride(self) -> int:
        return self._stride

    def state(self) -> tuple[dict[str, np.ndarray], dict[str, object]]:
        """Everything it holds: (arrays, JSON-ready values), for the lab file."""
        arrays = {name: self.column(name) for name in FIELDS}
        return arrays, {"capacity": self.capacity, "stride": self._stride,
                        "partial": [list(p) for p in self._partial], "episodes": self.episodes,
                        "steps": self.steps, "last_return": self.last_return}

    def restore(self, arrays: dict[str, np.ndarray], values: dict[str, object]) -> None:
        """Put back what :meth:`state` gave (ValueError if it does not fit together); a
        file from before the watched columns has them as zeros."""
        try:
            returns = np.asarray(arrays["returns"], dtype=float)
            columns = [np.asarray(arrays[name], dtype=float) if name in arrays
                       else np.zeros(returns.shape) for name in FIELDS]
            capacity = int(values["capacity"])  # type: ignore[call-overload]
            stride = int(values["stride"])  # type: ignore[call-overload]
            partial = [tuple(float(x) for x in p) + (0.0,) * (len(FIELDS) - len(p))
                       for p in values["partial"]]  # type: ignore[attr-defined]
            episodes = int(values["episodes"])  # type: ignore[call-overload]
            steps = int(values["steps"])  # type: ignore[call-overload]
            last = values["last_return"]
        except (KeyError, TypeError, ValueError) as exc:
            raise ValueError(f"bad episode history: {exc!r}") from None
        if not 2 <= capacity <= MAX_HISTORY:
            raise ValueError(f"bad episode history: a capacity of {capacity:,} points (2 to "
                             f"{MAX_HISTORY:,})")
        if returns.ndim != 1 or any(c.shape != returns.shape for c in columns) \
                or returns.size > capacity or stride < 1 or len(partial) >= stride \
                or any(len(p) != len(FIELDS) for p in partial):
            raise ValueError("bad episode history: its arrays do not fit together")
        table = np.stack(columns, axis=1) if columns else np.zeros((0, len(FIELDS)))
        if not np.isfinite(table).all() or (table[:, 1] < 0).any() or min(episodes, steps) < 0:
            raise ValueError("bad episode history: NaN, infinity or a negative count in it")
        self.capacity = capacity - capacity % 2
        self.clear()
        self._points[: returns.size] = table
        self._n, self._stride, self._partial = returns.size, stride, partial
        self.episodes, self.steps = episodes, steps
        self.last_return = None if last is None else float(last)  # type: ignore[arg-type]


FAST_EPISODE_CAP = EPISODE_CAP
FINISH_STEPS = 20_000
"""steps of a stepped episode :meth:`Lane.train_episodes` finishes per call, at most"""
Stop = Callable[[], bool]
"""asked now and then during long work: True to stop soon"""


@dataclass
class Lane:
    """One agent on its own env instance."""

    index: int
    """its place on screen"""
    spec: ResolvedAgent
    """the agent's complete settings, its label and its env"""
    agent: TDAgent
    env: object
    layout: Layout
    seeds: np.random.SeedSequence
    history: EpisodeHistory = field(default_factory=EpisodeHistory)
    trail: list[int] = field(default_factory=list)
    position: int | None = None
    """where the agent stands now (None before the first step)"""
    transition: envs.TransitionModel | None = None
    """the env's transition model, looked up once (None where the env has no P)"""
    last: StepRecord | None = None
    last_update: UpdateRecord | None = None
    """the last real update (a planner's planning updates are counted in ``planned``)"""
    planned: tuple[int, tuple[UpdateRecord, ...]] = (0, ())
    """a planner's last step: how many planning updates it made, and the last few"""
    planned_states: frozenset[int] = frozenset()
    """the states those planning updates were about (the model view marks them)"""
    failed: str | None = None
    """why a learner's own agent stopped (its code raised, or gave a bad answer): the lane
    is paused with the message, the others run on"""
    queued: tuple[tuple[int, int, float, bool], ...] | None = None
    """prioritized sweeping's last step: its offers to the queue, (s, a, priority, taken),
    the real transition's first (None for the other agents)"""
    episode: int = 0
    t: int = 0
    episode_return: float = 0.0
    total_steps: int = 0
    slot: int = 0
    """which of the experiment's seed streams it draws from (SeedSequence(seed, (slot,)))"""
    runner: EpisodeRunner | None = None
    """the episode under way, step by step (None before the first step and after a
    fast-forward: the next step starts a fresh, freshly seeded episode)"""
    markers: list[tuple[int, str]] = field(default_factory=list)
    """(episode, what changed): where its settings were changed, for the curves"""
    _table_seen: object = field(init=False, default=None, repr=False)
    _reach: tuple[object, bool | None] = field(init=False, default=(None, None), repr=False)
    action_mask: np.ndarray | None = field(init=False, default=None)
    """(S, A) bool: the actions valid in each state, where the env restricts them"""
    watching: str = "value:start"
    """the measure whose state each episode's record watches (action-share:A:left)"""
    watch: Watch = field(init=False, default_factory=Watch)
    """what each episode's record holds: the goals reached and the watched state"""
    seen: tuple[int, int] = (0, 0)
    """the episode under way's visits to the watched state, and the watched action's"""

    def __post_init__(self) -> None:
        mask = None if self.transition is None else self.transition.action_mask
        self.action_mask = None if mask is None or mask.all() else mask
        if self._table_seen is None:
            self._table_seen = getattr(self.env.unwrapped, "P", None)  # type: ignore[attr-defined]
        self.watch = self._watch()

    def measure(self, text: str) -> Measure:
        """The measure ``text`` names, on this lane's world (MeasureError if it cannot)."""
        from tui.lab.measures import resolve, resolve_on

        has_goal = envs.goal_states(self.env) is not None  # type: ignore[arg-type]
        if self.transition is not None:  # (as the background average resolves it)
            return resolve_on(text, self.layout, self.transition, has_goal)
        return resolve(text, self.layout, 0, int(self.env.observation_space.n),  # type: ignore[attr-defined]
                       int(self.env.action_space.n), has_goal=has_goal)  # type: ignore[attr-defined]

    def _watch(self) -> Watch:
        from tui.lab.measures import MeasureError

        try:
            measure = self.measure(self.watching)
        except MeasureError:  # (a state this world does not have: its start instead)
            measure = self.measure("value:start")
        assert measure.state is not None
        return Watch(measure.state, measure.action or 0,
                     envs.goal_states(self.env))  # type: ignore[arg-type]

    def ended(self, episode_return: float) -> Episodes:
        """The record of the episode just ended (the last step's), for the history."""
        last = self.last
        assert last is not None and last.done
        valid = self.agent._all_actions if self.action_mask is None else \
            np.flatnonzero(self.action_mask[self.watch.state]).tolist()
        return Episodes(np.array([episode_return]), np.array([self.t]),
                        np.array([self.watch.reached(last.terminated, last.next_state)]),
                        np.array([self.seen[0]]), np.array([self.seen[1]]),
                        np.array([watched_value(self.agent, self.watch.state, valid)]),
                        state=self.watch.state, action=self.watch.action)

    @property
    def label(self) -> str:
        return self.spec.label

    def greedy(self, state: int) -> list[int]:
        """The agent's greedy actions in ``state`` among the valid ones."""
        mask = self.action_mask
        return self.agent.greedy_actions(state, None if mask is None else mask[state])

    def _next_seed(self) -> int:
        return int(self.seeds.spawn(1)[0].generate_state(1)[0])

    def _runner(self) -> EpisodeRunner:
        if self.runner is None:
            # as agents.stream(env, agent, seed=...) seeds: the env's first reset and the
            # agent's stream from one seed
            env_seed, agent_seed = split_seed(self._next_seed())
            self.agent.reseed(agent_seed)
            self.runner = EpisodeRunner(self.env, self.agent, env_seed)
        return self.runner

    def step(self) -> StepRecord | None:
        """One step of the current episode (starting the next one if the last ended);
        None, and the lane stopped, where a learner's own code failed (:attr:`failed`)."""
        if self.failed is not None:
            return None
        try:
            record = self._runner().step()
        except LearnerError as exc:
            self.failed = str(exc)
            return None
        self.refresh()  # a map's timed change may have come with this step
        if record.t == 0:
            self.trail = [record.state]
            self.seen = (0, 0)
        if record.state == self.watch.state:
            self.seen = (self.seen[0] + 1, self.seen[1] + (record.action == self.watch.action))
        self.trail.append(record.next_state)
        self.last = record
        if record.updates:
            self._note_updates(record.updates)
        self._note_queue(bool(record.updates))
        self.position = record.next_state
        self.t = record.t + 1
        self.episode_return = record.episode_return
        self.total_steps += 1
        if record.done:
            self.history.extend(self.ended(record.episode_return))
            self.episode += 1
        return record

    def _note_queue(self, updated: bool = True) -> None:
        """Prioritized sweeping's offers to its queue in the last step (a step of it may
        update nothing: its real steps never do, and its queue may be empty)."""
        offers = getattr(self.agent, "queued", None)
        if offers is not None:
            self.queued = tuple(offers)
            if not updated:
                self.planned, self.planned_states = (0, ()), frozenset()

    def _note_updates(self, updates: tuple[UpdateRecord, ...] | list[UpdateRecord]) -> None:
        """The last real update, and the planning updates after it (Dyna's)."""
        real = [u for u in updates if u.kind != "planned"]
        plans = [u for u in updates if u.kind == "planned"]
        if real:
            self.last_update = real[-1]
        self.planned = (len(plans), tuple(plans[-3:]))
        self.planned_states = frozenset(u.state for u in plans)

    def refresh(self) -> bool:
        """Read the env's model and layout again if its table changed (a map drawn on, or a
        timed change come); returns whether it did."""
        table = getattr(self.env.unwrapped, "P", None)  # type: ignore[attr-defined]
        if table is None or table is self._table_seen:
            return False
        self._table_seen = table  # (__post_init__ saw the table the lane was made with)
        self.transition = _transition(self.env)
        self.layout = envs.layout(self.env)  # type: ignore[arg-type]
        self.__post_init__()
        return True

    def goal_reachable(self) -> bool | None:
        """Whether an episode from a start can reach the goal of a map as it is now (drawn
        on, or after a timed change: draw mode's own check); None for an env that is not a
        map (a built-in world's goal cannot be cut off)."""
        from envs.gridmap import GridMapEnv, goal_reachable

        self.refresh()
        unwrapped = self.env.unwrapped  # type: ignore[attr-defined]
        if not isinstance(unwrapped, GridMapEnv):
            return None
        if self._reach[0] is not unwrapped.P:
            self._reach = (unwrapped.P, goal_reachable(self.env))
        return self._reach[1]

    def state(self) -> tuple[dict[str, Any], dict[str, np.ndarray]]:
        """Everything the lane holds: (JSON-ready values, arrays by name), for a lab file."""
        arrays = {name: np.array(array) for name, array in self.agent.tables().items()}
        history_arrays, history = self.history.state()
        arrays.update(history_arrays)
        values = {
            "algorithm": self.spec.algorithm,  # (an edited scenario that names another is refused)
            "slot": self.slot, "spawned": self.seeds.n_children_spawned,
            "agent": self.agent.progress(),
            "runner": None if self.runner is None else self.runner.progress(),
            "env": snapshot_env(self.env), "history": history, "trail": list(self.trail),
            "position": self.position, "last": _record(self.last),
            "last_update": None if self.last_update is None else dataclasses.asdict(self.last_update),
            "episode": self.episode, "t": self.t, "episode_return": self.episode_return,
            "total_steps": self.total_steps, "markers": [list(m) for m in self.markers],
            "seen": list(self.seen),
        }
        return values, arrays

    def model(self) -> envs.TransitionModel | None:
        """The env's transition model, where it describes the env fully (else None)."""
        self.refresh()
        return self.transition if self.transition is not None and self.transition.exact \
            else None

    @property
    def in_episode(self) -> bool:
        return self.last is not None and not self.last.done and self.failed is None

    def finish_episode(self, limit: int = 1_000_000, stop: Stop | None = None) -> int:
        """Step until the current episode ends (or start and finish one); returns the steps.
        ``stop`` is asked every 1,024 steps: True leaves the episode under way where it is
        (the next step goes on with it)."""
        steps = 0
        while steps < limit:
            steps += 1
            record = self.step()
            if record is None or record.done:
                break
            if stop is not None and (steps & 1023) == 0 and stop():
                break
        return steps

    def train_episodes(self, n: int, compiled: bool = False, record_last: bool = True,
                       stop: Stop | None = None) -> int:
        """Finish the current episode (FINISH_STEPS of it at most: a longer one goes on at
        the next call), then train ``n`` more at full speed; returns steps.

        ``compiled`` uses the batch engine (where the env has a full model), else
        ``agents.train``. Episodes longer than FAST_EPISODE_CAP steps are truncated (as a
        time limit would): on envs without one, an unlucky agent can otherwise wander for
        hundreds of millions of steps. ``stop`` (asked every 1,024 steps, in Python) ends
        the work early: an episode under way from stepping stays under way; one of
        ``agents.train`` ends truncated, and the episodes run are the ones counted."""
        steps = self.finish_episode(FINISH_STEPS, stop) if self.in_episode else 0
        if self.in_episode or self.failed is not None:  # a long one: the next call goes on
            return steps  # with it (a frame between); a learner's failed code: stopped
        model = self.model() if compiled and agents.batch.supports(self.agent) else None
        if model is not None:
            clock = env_clock(self.env)
            batch = agents.batch.advance(
                model, self.agent, n, seed=self._next_seed(), max_steps=FAST_EPISODE_CAP,
                record_last=record_last, clock=clock, watch=self.watch)
            tick_clock(self.env, batch.updates)
            record, updates = batch.episodes, batch.updates
        else:
            # the agent's own stream goes on, as advance() does: on an env with a table the
            # two give the same numbers, compiled or not
            try:
                result = agents.train(self.env, self.agent, n, seed=self._next_seed(),
                                      max_steps=FAST_EPISODE_CAP, keep_agent_stream=True,
                                      record_last=record_last, stop=stop, watch=self.watch)
            except LearnerError as exc:  # (the episodes of this call are not counted)
                self.failed = str(exc)
                return steps
            record, updates = result.episodes, result.updates
        if record_last and self.agent.last_updates:  # the inspector shows the last update
            self._note_updates(self.agent.last_updates)
        if record_last:
            self._note_queue()
        self.refresh()  # a timed change may have come
        self.history.extend(record)
        self.episode += int(record.lengths.size)  # (fewer than n where it was stopped)
        self.total_steps += updates
        self.runner = None  # the next step starts a fresh, freshly seeded episode
        self.trail = []
        self.position = None
        self.last = None
        self.t = 0
        self.episode_return = 0.0
        return steps + updates


def _transition(env: object) -> envs.TransitionModel | None:
    try:
        return envs.transition_model(env)  # type: ignore[arg-type]
    except ValueError:  # no P: nothing to plan over, no masks to read
        return None


def _record(record: StepRecord | None) -> dict[str, Any] | None:
    if record is None:
        return None
    out = {f.name: getattr(record, f.name) for f in dataclasses.fields(record)
           if f.name not in ("updates", "info")}
    out["updates"] = [dataclasses.asdict(u) for u in record.updates]
    out["info"] = {k: (v.tolist() if isinstance(v, np.ndarray) else v)
                   for k, v in record.info.items()
                   if isinstance(v, (bool, int, float, str, np.ndarray)) or v is None}
    return out


def _read_record(values: dict[str, Any] | None) -> StepRecord | None:
    if values is None:
        return None
    data = dict(values)
    data["updates"] = tuple(UpdateRecord(**u) for u in data["updates"])
    data["info"] = {k: (np.asarray(v) if isinstance(v, list) else v)
                    for k, v in data["info"].items()}
    return StepRecord(**data)
