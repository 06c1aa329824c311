"""The experiment the app shows: one lane per agent, each with its own env and seeded
streams, all advancing in lockstep. Plain Python: the widgets only draw what this holds."""

from __future__ import annotations

import math
import warnings
from dataclasses import replace
from typing import Any

import numpy as np

import agents
import agents.batch
import envs
from agents.base import TDAgent, UpdateRecord
from agents.training import EpisodeRunner
from envs.state import restore as restore_env
from tui.lab.config import AgentSpec, ExperimentConfig, ResolvedAgent, base_label
from tui.lab.lane import FINISH_STEPS as FINISH_STEPS
from tui.lab.lane import MAX_HISTORY as MAX_HISTORY
from tui.lab.lane import EpisodeHistory as EpisodeHistory
from tui.lab.lane import (
    Lane,
    _read_record,
    _transition,
)
from tui.lab.lane import Stop as Stop
from tui.lab.settings import format_value


class Simulation:
    """All lanes of one experiment."""

    def __init__(self, config: ExperimentConfig, watching: str = "value:start") -> None:
        self.config = config
        self.watching = watching
        """the measure (with a state) each lane's episode records watch"""
        self.env_notice = ""
        self.lanes: list[Lane] = []
        self._optimal: dict[int, tuple[object, np.ndarray | None]] = {}
        self._slots: list[int] = []
        self._max_slot = -1
        self.reset()

    def watch_measure(self, text: str) -> None:
        """Each lane's episode records watch the state (and action) of measure ``text``
        from now on (a world without that state: its start)."""
        self.watching = text
        for lane in self.lanes:
            lane.watching = text
            lane.watch = lane._watch()

    def _make_env(self, spec: ResolvedAgent) -> object:
        with warnings.catch_warnings(record=True) as caught:
            warnings.simplefilter("always", envs.EnvRenamedWarning)
            env = envs.make(spec.env, **spec.env_args)
        for w in caught:
            self.env_notice = str(w.message)
        return env

    def reset(self) -> None:
        """Fresh tables, the same seed: the run starts over exactly as before."""
        specs = self.config.resolved()
        slots = self._slots if len(self._slots) == len(specs) else list(range(len(specs)))
        self.lanes = [self._lane(i, spec, slot)
                      for i, (spec, slot) in enumerate(zip(specs, slots, strict=True))]
        self._slots = slots
        self._optimal = {}
        self._name_envs()

    def _lane(self, index: int, spec: ResolvedAgent, slot: int) -> Lane:
        """A fresh lane: a new env and agent, seeded from the experiment's stream ``slot``."""
        env = self._make_env(spec)
        n_s, n_a = env.observation_space.n, env.action_space.n  # type: ignore[attr-defined]
        agent = spec.make_agent(int(n_s), int(n_a))
        # the lane's seed sequence gives the agent's stream first, then one seed for each
        # episode stream and fast-forward (nothing unseeded, ever); stream i is the i-th
        # child of SeedSequence(seed), as spawn() numbers them
        seeds = np.random.SeedSequence(self.config.seed, spawn_key=(slot,))
        agent.reseed(seeds.spawn(1)[0])
        return Lane(index, spec, agent, env, envs.layout(env), seeds,  # type: ignore[arg-type]
                    transition=_transition(env), slot=slot, watching=self.watching)

    def _name_envs(self) -> None:
        ids = []
        for lane in self.lanes:
            gym_spec = getattr(lane.env, "spec", None)
            world = getattr(lane.env.unwrapped, "world", None)  # type: ignore[attr-defined]
            ids.append(world.name if world is not None else
                       gym_spec.id if gym_spec is not None else lane.spec.env)
        distinct = list(dict.fromkeys(ids))
        self.env_id = distinct[0] if len(distinct) == 1 else \
            " + ".join(distinct) if len(distinct) == 2 else f"{len(distinct)} envs"

    # -- changing the experiment while it runs ---------------------------------------
    def current_config(self) -> ExperimentConfig:
        """The experiment as it is now: every lane's agent with all its settings and its
        label (what the lab file's scenario holds)."""
        return replace(self.config, agents=tuple(
            agent_spec(lane.spec, self.config) for lane in self.lanes))

    def _sync_config(self) -> None:
        """The config names every lane as it is now."""
        self.config = self.current_config()
        self._slots = [lane.slot for lane in self.lanes]
        for i, lane in enumerate(self.lanes):
            lane.index = i
        self._optimal = {}
        self._name_envs()

    def _unique(self, spec: ResolvedAgent, index: int | None) -> ResolvedAgent:
        """``spec`` with a label no other lane has (`` #2`` added, as the config does)."""
        taken = {lane.label for i, lane in enumerate(self.lanes) if i != index}
        label, count = spec.label, 1
        while label in taken:
            count += 1
            label = f"{spec.label} #{count}"
        return spec if label == spec.label else replace(spec, label=label)

    def change_agent(self, index: int, spec: ResolvedAgent, *, restart: bool = False) -> None:
        """Give lane ``index`` new settings. By default from its next step on, keeping its
        tables, counts, history and random stream (an exploration schedule starts again
        from its first value); ``restart``: fresh tables and history, its seed stream
        from the start."""
        old = self.lanes[index]
        if spec.algorithm != old.spec.algorithm and spec.label == old.spec.label \
                and _given_label(old.spec) is None:
            # the label was the algorithm's own name ("Q-learning #2"): it follows the change
            spec = replace(spec, label=base_label(spec.algorithm, spec.settings))
        spec = self._unique(spec, index)
        if restart:
            self.lanes[index] = self._lane(index, spec, old.slot)
        else:
            agent = spec.make_agent(old.agent.n_states, old.agent.n_actions)
            carry_over(old.agent, agent)
            old.agent = agent
            if old.runner is not None:
                old.runner.agent = agent
            what = changed_settings(old.spec, spec)
            old.spec = spec
            if what:
                old.markers.append((old.episode, what))
        self._sync_config()

    def add_agent(self, spec: ResolvedAgent) -> Lane:
        """A new lane (fresh tables) on a seed stream no lane has used."""
        spec = self._unique(spec, None)
        slot = max([lane.slot for lane in self.lanes] + [self._max_slot]) + 1
        self._max_slot = slot
        lane = self._lane(len(self.lanes), spec, slot)
        self.lanes.append(lane)
        self._sync_config()
        return lane

    def remove_agent(self, index: int) -> None:
        if len(self.lanes) <= 1:
            raise ValueError("the last agent cannot be removed")
        self._max_slot = max(self._max_slot, self.lanes[index].slot)
        del self.lanes[index]
        self._sync_config()

    def switch(self, *, env: str | None = None, env_args: dict | None = None,
               seed: int | None = None) -> None:
        """Another shared env (every agent on it restarts) or another seed (all restart).
        ValueError (the env's own message) if the env cannot be made; nothing changes then."""
        config = self.config
        if env is not None:
            config = replace(config, env=env, env_kwargs=dict(env_args or {}))
        if seed is not None:
            config = replace(config, seed=seed)
        specs = config.resolved()
        for spec in specs:
            envs.make(spec.env, **spec.env_args).close()
        previous = self.config
        self.config = config
        try:
            self.reset()
        except Exception:
            self.config = previous
            self.reset()
            raise

    def step(self, n: int = 1) -> None:
        """``n`` steps for every lane."""
        for _ in range(n):
            for lane in self.lanes:
                lane.step()

    def compiled(self) -> bool:
        """Whether the batch engine is loaded for every lane's agent."""
        return all(agents.batch.ready(lane.agent) for lane in self.lanes
                   if agents.batch.supports(lane.agent))

    def fast_forward(self, episodes: int, compiled: bool = False,
                     record_last: bool = True, stop: Stop | None = None) -> int:
        """Train every lane ``episodes`` episodes at full speed; returns the steps taken.
        ``record_last``: keep the last episode's last update for the inspector. ``stop``:
        asked within the lanes' work in Python (see :meth:`Lane.train_episodes`), and
        between lanes there; a compiled chunk is short (the caller sizes it), so every lane
        gets it and the lanes stay the same number of episodes apart."""
        steps = 0
        for lane in self.lanes:
            if stop is not None and not compiled and stop():
                break
            steps += lane.train_episodes(episodes, compiled, record_last, stop)
        return steps

    @property
    def total_steps(self) -> int:
        return sum(lane.total_steps for lane in self.lanes)

    # -- the whole lab as data, for lab files -----------------------------------------
    def state(self) -> tuple[dict[str, Any], list[dict[str, np.ndarray]]]:
        """Everything the lab holds: JSON-ready values, and each lane's arrays by name.
        :meth:`restore` on a simulation of the same config puts it back exactly."""
        values, arrays = [], []
        for lane in self.lanes:
            lane_values, lane_arrays = lane.state()
            values.append(lane_values)
            arrays.append(lane_arrays)
        return {"lanes": values, "max_slot": self._max_slot}, arrays

    def restore(self, values: dict[str, Any], arrays: list[dict[str, np.ndarray]]) -> None:
        """Put back what :meth:`state` gave (this simulation made from the same config).
        ValueError naming the agent where something does not fit."""
        lanes = values["lanes"]
        if len(lanes) != len(self.lanes) or len(arrays) != len(self.lanes):
            raise ValueError(f"its state has {len(lanes)} agents, its scenario {len(self.lanes)}")
        try:
            self._max_slot = int(values.get("max_slot", -1))
        except (TypeError, ValueError) as exc:
            raise ValueError(f"its state is not readable: {exc}") from None
        for i, (lane_values, lane_arrays) in enumerate(zip(lanes, arrays, strict=True)):
            try:
                self._restore_lane(i, lane_values, lane_arrays)
            except (ValueError, KeyError, TypeError) as exc:
                raise ValueError(f"agent {i + 1} ({self.lanes[i].label}): "
                                 f"{str(exc).strip(chr(39))}") from None
        self._sync_config()

    def _restore_lane(self, i: int, values: dict[str, Any],
                      arrays: dict[str, np.ndarray]) -> None:
        """Lane ``i`` afresh on its seed stream, then as ``values`` and ``arrays`` say."""
        slot = int(values["slot"])
        lane = self._lane(i, self.lanes[i].spec, slot)
        lane.seeds = np.random.SeedSequence(self.config.seed, spawn_key=(slot,),
                                            n_children_spawned=int(values["spawned"]))
        lane.agent.restore(arrays, values["agent"])
        lane.history.restore(arrays, values["history"])
        restore_env(lane.env, values["env"])
        runner = values["runner"]
        if runner is not None:
            lane.runner = EpisodeRunner(lane.env, lane.agent)
            lane.runner.resume(runner)
        lane.trail = [int(x) for x in values["trail"]]
        position = values["position"]
        lane.position = None if position is None else int(position)
        lane.last = _read_record(values["last"])
        update = values["last_update"]
        lane.last_update = None if update is None else UpdateRecord(**update)
        lane.episode = int(values["episode"])
        lane.t = int(values["t"])
        lane.episode_return = float(values["episode_return"])
        lane.total_steps = int(values["total_steps"])
        if min(lane.episode, lane.t, lane.total_steps) < 0:
            raise ValueError("a negative episode, step or step count")
        if not math.isfinite(lane.episode_return):
            raise ValueError("its return so far is not a finite number")
        lane.markers = [(int(e), str(text)) for e, text in values["markers"]]
        seen = values.get("seen", [0, 0])
        lane.seen = (int(seen[0]), int(seen[1]))
        lane.refresh()  # a map's restored grid and wind: its model and layout read again
        self.lanes[i] = lane

    def goal_notice(self) -> str:
        """A warning where some lane's goal cannot be reached from its start now (its
        episodes then run to the time limit or FAST_EPISODE_CAP steps), else ""."""
        cut_off = [lane for lane in self.lanes if lane.goal_reachable() is False]
        if not cut_off:
            return ""
        whose = "" if len(cut_off) == len(self.lanes) else \
            " for " + ", ".join(lane.label for lane in cut_off)
        return f"⚠ no path reaches the goal{whose}"

    # -- value iteration, for the optimal-policy overlay ------------------------------
    def optimal_q(self, lane: Lane) -> np.ndarray | None:
        """Q* for the lane's env (as it is now: a drawn or timed change recomputes it) and
        gamma, or None where the env has no model."""
        lane.refresh()
        key = (lane.index, id(lane.transition), lane.agent.gamma)
        if self._optimal.get(lane.index, (None, None))[0] != key:
            q_star = None
            if lane.transition is not None:
                try:
                    q_star, _ = agents.value_iteration(
                        lane.transition, min(lane.agent.gamma, 1.0),
                        max_states=agents.planning.OPTIMAL_STATES)
                except (RuntimeError, agents.planning.TooLarge):  # did not converge, or
                    q_star = None                                 # would take minutes
            self._optimal[lane.index] = (key, q_star)
        return self._optimal[lane.index][1]

    def q_error(self, lane: Lane) -> float | None:
        """max |Q - Q*| over the pairs the agent has updated, or None."""
        q_star = self.optimal_q(lane)
        if q_star is None:
            return None
        return agents.planning.q_error(lane.agent.Q, q_star, lane.agent.visit_counts > 0)


def _given_label(spec: ResolvedAgent) -> str | None:
    """The label, where someone gave it (anything but the algorithm's own name, with its
    `` #2`` or its differing settings); None where it is the default."""
    name = base_label(spec.algorithm, spec.settings)
    label = spec.label
    if label == name or label.startswith(name + " #") or label.startswith(name + " · "):
        return None
    return label


def agent_spec(agent: ResolvedAgent, config: ExperimentConfig) -> AgentSpec:
    """An agent spec that names every setting of ``agent`` (and its label, and its env
    where it is not the shared one): resolved against any shared settings, it is ``agent``."""
    overrides: dict[str, object] = {"label": agent.label, **agent.settings.by_key()}
    own_env = agent.env != config.env or dict(agent.env_args) != dict(config.env_kwargs)
    if own_env:
        overrides["env"] = agent.env
    return AgentSpec(agent.algorithm, overrides, dict(agent.env_args) if own_env else None,
                     file=agent.file if agent.algorithm == "file" else None, step=agent.step)


def changed_settings(old: ResolvedAgent, new: ResolvedAgent) -> str:
    """What differs, shortly (``α 0.1, ε 0.05``), for a marker on the curves."""
    short = {"alpha": "α", "gamma": "γ", "epsilon": "ε", "temperature": "τ"}
    parts = []
    if old.algorithm != new.algorithm:
        parts.append(new.algorithm)
    before, after = old.settings.by_key(), new.settings.by_key()
    for key, value in after.items():
        if before[key] != value:
            parts.append(f"{short.get(key, key)} {format_value(value)}")
    return ", ".join(parts)


def carry_over(old: TDAgent, new: TDAgent) -> None:
    """What ``old`` learned and where it is, into ``new`` (other settings, maybe another
    algorithm): the tables (Q into both of Double Q's, their mean out of them), the counts,
    the episode under way and the random stream. n-step SARSA's pending updates carry over
    to another n-step SARSA that has room for them; otherwise they are dropped."""
    tables = old.tables()
    mine = new.tables()
    q = tables["Q"] if "Q" in tables else (tables["Q1"] + tables["Q2"]) / 2.0
    for name, array in mine.items():
        if name in tables:
            array[...] = tables[name]
        elif name in ("Q", "Q1", "Q2"):
            array[...] = q
        # (else: a model the old agent had none of starts empty)
    progress = old.progress()
    n = getattr(new, "n", None)
    if n is not None:  # n-step SARSA: its ring of pending (S, A, R), oldest first
        ring = progress.get("ring")
        pending = []
        if isinstance(ring, dict) and ring["count"] <= n:
            pending = [(ring["head"] + i) % len(ring["s"]) for i in range(ring["count"])]
        pad = int(n) - len(pending)
        progress["ring"] = {
            "s": [ring["s"][i] for i in pending] + [0] * pad,  # type: ignore[index]
            "a": [ring["a"][i] for i in pending] + [0] * pad,  # type: ignore[index]
            "r": [ring["r"][i] for i in pending] + [0.0] * pad,  # type: ignore[index]
            "head": 0, "count": len(pending)}
    progress["schedule_t"] = 0  # a new schedule starts from its first value
    new.restore(mine, progress)
    new._stream = old._stream  # the same stream goes on (restore positioned a copy)


