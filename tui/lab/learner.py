"""A learner's own agent: a Python file with a class written as the chapter writes its agents.

The class has ``__init__(self, n_states, n_actions, alpha=..., gamma=..., epsilon=...,
...)``, a ``Q`` array of ``n_states x n_actions`` (Double Q: ``Q1`` and ``Q2``),
``select_action(self, state) -> int`` and ``update(self, state, action, reward, next_state,
done)`` (Q-learning style) or ``update(self, state, action, reward, next_state,
next_action, done)`` (SARSA style, told apart by the signature), and optionally
``decay_epsilon()``, called after every episode.

The file is code that runs: it is loaded only when the person at the machine names it
(``--agent file:PATH``, ``tabrl-tui check PATH``), never from anything a browser sends.
Everything that can go wrong with it is a :class:`LearnerError`, one message naming the
file (for an exception inside the learner's code: that code's own traceback lines, and
none of ours). The chapter's listings draw from ``np.random`` directly: :func:`seed_globals`
seeds it (and ``random``) from the lab's seed, so a run repeats.
"""

from __future__ import annotations

import inspect
import itertools
import random
import sys
import traceback
import types
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from agents.algorithms import NEXT_ACTION, PLAIN
from agents.params import PARAMS as ALGORITHM_PARAMS
from tui.lab.sandbox import LearnerError, learner_call

#: the settings a learner's constructor may take, by their parameter names: every agent's,
#: then each algorithm's own (agents.params: n, planning_steps, theta, lam, trace ...)
PARAMS = ("alpha", "gamma", "epsilon", "epsilon_decay", "epsilon_min",
          *(p.field for p in ALGORITHM_PARAMS.values()))

_COUNTER = itertools.count()


@dataclass(frozen=True)
class LearnerClass:
    """A loaded class and what its signature says about it."""

    cls: type
    path: Path
    style: str
    """:data:`agents.algorithms.PLAIN` (update without next_action) or ``NEXT_ACTION``"""

    @property
    def name(self) -> str:
        return self.cls.__name__

    @property
    def where(self) -> str:
        return f"{self.path}:{self.name}"


def split_target(text: str) -> tuple[Path, str | None]:
    """``PATH`` or ``PATH:Class`` as (path, class name or None)."""
    head, colon, tail = text.rpartition(":")
    if colon and tail.isidentifier() and head:
        return Path(head), tail
    return Path(text), None


def _learner_frames(exc: BaseException, path: Path) -> str:
    """The traceback lines of ``exc`` that are in the learner's file (and its message)."""
    frames = [f for f in traceback.extract_tb(exc.__traceback__)
              if Path(f.filename).resolve() == path.resolve()]
    lines = [f'  File "{f.filename}", line {f.lineno}, in {f.name}\n    {f.line}'
             for f in frames]
    lines.append(f"{type(exc).__name__}: {exc}")
    return "\n".join(lines)


def _what_it_did(exc: BaseException) -> str:
    """How a learner's call ended that did not return: "raised an error", "called
    sys.exit(0)"."""
    if isinstance(exc, SystemExit):
        return f"called sys.exit({exc.code!r})"
    if isinstance(exc, KeyboardInterrupt):
        return "raised KeyboardInterrupt"
    return "raised an error"


def run_file(path: Path, not_python: str, prefix: str,
             filename: str | None = None) -> types.ModuleType:
    """The learner's Python file ``path`` run as a module of its own (named ``prefix`` and
    a counter; ``filename``: the name its code objects carry, default ``path``), every way
    it can fail a LearnerError naming the file: missing, not a .py file (``not_python``
    says what goes in one), unreadable, a syntax error, or an exception (its own traceback
    lines) while it runs."""
    if not path.exists():
        raise LearnerError(f"{path}: no such file")
    if not path.is_file():
        raise LearnerError(f"{path}: not a regular file")
    if path.suffix != ".py":
        raise LearnerError(f"{path}: not a Python file: {not_python}")
    try:
        source = path.read_text(encoding="utf-8-sig")
    except (OSError, UnicodeDecodeError) as exc:
        raise LearnerError(f"{path}: cannot read it: {exc}") from None
    try:
        code = compile(source, filename or str(path), "exec")
    except SyntaxError as exc:
        raise LearnerError(f"{path}:{exc.lineno}:{exc.offset}: syntax error: {exc.msg}") from None
    name = f"{prefix}_{next(_COUNTER)}"
    module = types.ModuleType(name)
    module.__file__ = filename or str(path)
    sys.modules[name] = module  # (dataclasses and pickling look a class's module up)
    try:
        with learner_call("loading the file"):
            exec(code, module.__dict__)
    except (Exception, SystemExit, KeyboardInterrupt) as exc:
        del sys.modules[name]
        raise LearnerError(f"{path}: running the file {_what_it_did(exc)}:\n"
                           + _learner_frames(exc, path)) from None
    return module


def file_key(target: str) -> tuple[str, float]:
    """``PATH[:NAME]`` with its file's modification time (-1 where it cannot be read): a
    process loads each file once per version of it."""
    path, _ = split_target(target)
    try:
        return target, path.stat().st_mtime
    except OSError:
        return target, -1.0


def load(text: str) -> LearnerClass:
    """The agent class of ``PATH[:Class]`` (LearnerError for anything unusable)."""
    path, wanted = split_target(text)
    module = run_file(path, "your agent's class is in a .py file (tabrl-tui new-agent starts "
                            "one)", "tabrl_learner")
    name = module.__name__
    classes = {k: v for k, v in vars(module).items()
               if isinstance(v, type) and v.__module__ == name}
    if wanted is not None:
        if wanted not in classes:
            known = ", ".join(classes) or "none"
            raise LearnerError(f"{path}: no class {wanted} in it (classes: {known})")
        cls = classes[wanted]
        missing = [m for m in ("select_action", "update") if not callable(getattr(cls, m, None))]
        if missing:
            raise LearnerError(f"{path}:{wanted}: the class has no {' and no '.join(missing)}")
    else:
        agents = [c for c in classes.values()
                  if callable(getattr(c, "select_action", None))
                  and callable(getattr(c, "update", None))]
        if not agents:
            if classes:
                raise LearnerError(f"{path}: no class with select_action and update (classes: "
                                   f"{', '.join(classes)})")
            raise LearnerError(f"{path}: no class in it; write one with select_action and "
                               f"update")
        if len(agents) > 1:
            names = ", ".join(c.__name__ for c in agents)
            raise LearnerError(f"{path}: {len(agents)} agent classes ({names}); name one: "
                               f"{path}:{agents[0].__name__}")
        cls = agents[0]
    return LearnerClass(cls, path, _style(cls, path))


def _style(cls: type, path: Path) -> str:
    try:
        params = list(inspect.signature(cls.update).parameters)  # type: ignore[attr-defined]
    except (TypeError, ValueError):
        raise LearnerError(f"{path}:{cls.__name__}: cannot read update's signature") from None
    params = [p for p in params if p != "self"]
    if "next_action" in params or len(params) == 6:
        return NEXT_ACTION
    if len(params) == 5:
        return PLAIN
    raise LearnerError(f"{path}:{cls.__name__}: update takes (state, action, reward, "
                       f"next_state, done) or (state, action, reward, next_state, next_action, "
                       f"done), not ({', '.join(params)})")


def seed_globals(seed: int | list[int]) -> None:
    """Seed ``np.random`` and ``random`` (the chapter's listings draw from them)."""
    state = np.random.SeedSequence(seed).generate_state(2)
    np.random.seed(int(state[0]))
    random.seed(int(state[1]))


def constructor_kwargs(cls: type, settings: dict[str, Any], where: str
                       ) -> tuple[inspect.Signature, dict[str, Any]]:
    """The learner's constructor's signature, and those of ``settings`` it takes (all of
    them where it takes ``**kwargs``); LearnerError where it cannot be read."""
    try:
        sig = inspect.signature(cls)
    except (TypeError, ValueError):
        raise LearnerError(f"{where}: cannot read its constructor") from None
    open_kwargs = any(p.kind is p.VAR_KEYWORD for p in sig.parameters.values())
    return sig, {k: v for k, v in settings.items() if open_kwargs or k in sig.parameters}


def guarded(where: str, path: Path, method: str, step: int, call: Any) -> Any:
    """``call()``, one of the learner's methods: an exception in it, or an exit, is a
    LearnerError naming ``where``, the method and the learner's own traceback lines."""
    try:
        with learner_call(method, step):
            return call()
    except LearnerError:
        raise
    except (Exception, SystemExit, KeyboardInterrupt) as exc:
        raise LearnerError(f"{where}: {method} {_what_it_did(exc)}:\n"
                           + _learner_frames(exc, path)) from None


class Learner:
    """One instance of a learner's class, every call into it guarded: an exception, an
    answer that is not an action, a table of the wrong shape or with NaN in it is a
    :class:`LearnerError` saying so, in the learner's terms."""

    def __init__(self, loaded: LearnerClass, n_states: int, n_actions: int,
                 settings: dict[str, Any]) -> None:
        self.loaded = loaded
        self.n_states, self.n_actions = n_states, n_actions
        self.steps = 0
        """updates made so far (a call that does not return is said with its step)"""
        cls = loaded.cls
        sig, kwargs = constructor_kwargs(cls, settings, loaded.where)
        for p in list(sig.parameters.values())[2:]:
            if p.default is p.empty and p.kind in (p.POSITIONAL_OR_KEYWORD, p.KEYWORD_ONLY) \
                    and p.name not in kwargs:
                raise LearnerError(f"{loaded.where}: its constructor needs {p.name}, which "
                                   f"the lab cannot give (it gives n_states, n_actions, "
                                   f"{', '.join(PARAMS)})")
        self.agent = self._guard("__init__", lambda: cls(n_states, n_actions, **kwargs))
        self.double = hasattr(self.agent, "Q1") and hasattr(self.agent, "Q2")
        self.check_tables("after __init__")

    @property
    def style(self) -> str:
        return self.loaded.style

    def _guard(self, method: str, call: Any) -> Any:
        return guarded(self.loaded.where, self.loaded.path, method, self.steps, call)

    def tables(self) -> dict[str, np.ndarray]:
        """The learner's tables by name (Q, or Q1 and Q2), as they are."""
        names = ("Q1", "Q2") if self.double else ("Q",)
        return {n: getattr(self.agent, n) for n in names}

    def extras(self, names: tuple[str, ...]) -> dict[str, np.ndarray]:
        """The learner's other arrays the check compares (its traces ``E``, its queue), as
        they are (LearnerError where one is missing)."""
        out = {}
        for name in names:
            if not hasattr(self.agent, name):
                raise LearnerError(f"{self.loaded.where}: this algorithm keeps self.{name} (an "
                                   f"n_states x n_actions array), and this class has none")
            out[name] = getattr(self.agent, name)
        return out

    def check_tables(self, when: str, extras: tuple[str, ...] = ()) -> None:
        shape = (self.n_states, self.n_actions)
        for name, table in {**self.tables(), **self.extras(extras)}.items():
            if not isinstance(table, np.ndarray):
                raise LearnerError(f"{self.loaded.where}: self.{name} is a "
                                   f"{type(table).__name__}, not a numpy array ({when})")
            if table.shape != shape:
                raise LearnerError(f"{self.loaded.where}: self.{name} has shape {table.shape}; "
                                   f"the env needs {shape} (n_states x n_actions) ({when})")
            if not np.issubdtype(table.dtype, np.number):
                raise LearnerError(f"{self.loaded.where}: self.{name} is not numeric ({when})")
            if not np.isfinite(table).all():
                bad = np.argwhere(~np.isfinite(table))[0]
                raise LearnerError(f"{self.loaded.where}: self.{name} holds "
                                   f"{table[tuple(bad)]} at {tuple(int(x) for x in bad)} "
                                   f"({when})")

    @property
    def q(self) -> np.ndarray:
        """The values it acts on: Q, or (Q1 + Q2) / 2."""
        if self.double:
            return (self.agent.Q1 + self.agent.Q2) / 2.0
        return np.asarray(self.agent.Q)

    def select_action(self, state: int) -> int:
        action = self._guard("select_action", lambda: self.agent.select_action(state))
        if isinstance(action, (bool, np.bool_)) or not isinstance(action, (int, np.integer)) \
                or not 0 <= int(action) < self.n_actions:
            raise LearnerError(f"{self.loaded.where}: select_action({state}) returned "
                               f"{action!r}, not an action (an int from 0 to "
                               f"{self.n_actions - 1})")
        return int(action)

    def update(self, state: int, action: int, reward: float, next_state: int,
               next_action: int | None, done: bool) -> None:
        self.steps += 1
        if self.style == NEXT_ACTION:
            self._guard("update", lambda: self.agent.update(state, action, reward, next_state,
                                                            next_action, done))
        else:
            self._guard("update", lambda: self.agent.update(state, action, reward, next_state,
                                                            done))

    def end_episode(self) -> None:
        decay = getattr(self.agent, "decay_epsilon", None)
        if callable(decay):
            self._guard("decay_epsilon", decay)


# -- what the harness knows of a learner's class, learned in a child process --------------
@dataclass(frozen=True)
class LearnerInfo:
    """A learner's class as the harness needs it before any of its code runs here: its
    name, its update's form, its constructor's parameters."""

    path: Path
    name: str
    style: str
    params: tuple[str, ...]
    """its constructor's parameter names (beyond self)"""
    takes_any: bool
    """its constructor takes **kwargs"""

    @property
    def where(self) -> str:
        return f"{self.path}:{self.name}"


def describe(target: str) -> LearnerInfo:
    """:class:`LearnerInfo` of ``PATH[:Class]``, loading the file in this process."""
    loaded = load(target)
    try:
        with learner_call("its constructor's signature"):
            parameters = inspect.signature(loaded.cls).parameters
    except (TypeError, ValueError):
        return LearnerInfo(loaded.path, loaded.name, loaded.style, (), True)
    return LearnerInfo(loaded.path, loaded.name, loaded.style, tuple(parameters),
                       any(p.kind is p.VAR_KEYWORD for p in parameters.values()))


_INFO: dict[tuple[str, float], LearnerInfo] = {}


def info(target: str) -> LearnerInfo:
    """:func:`describe`, its file loaded in a child process (tui.lab.sandbox) so that
    nothing it does at import (sys.exit, os._exit, a loop) reaches this one; once per file
    and modification time in a process."""
    from tui.lab.sandbox import run

    path, _ = split_target(target)
    key = file_key(target)
    if key not in _INFO:
        if not path.exists():  # (said at once, as load() says it, without a child)
            raise LearnerError(f"{path}: no such file")
        _INFO[key] = run(describe, target, what=str(path))
    return _INFO[key]


# -- a learner's agent in the lab ----------------------------------------------------------
_LOADED: dict[tuple[str, float], LearnerClass] = {}


def load_cached(target: str) -> LearnerClass:
    """:func:`load`, once per file and modification time in a process (a lab resolves its
    agents' labels many times; the file is run once)."""
    key = file_key(target)
    if key not in _LOADED:
        _LOADED[key] = load(target)
    return _LOADED[key]


def _seed_of(seed: Any) -> list[int]:
    if isinstance(seed, np.random.SeedSequence):
        return [int(x) for x in seed.generate_state(2)]
    if seed is None:
        return [0]
    if isinstance(seed, (int, np.integer)):
        return [int(seed)]
    return [int(x) for x in seed]


def learner_agent(target: str, n_states: int, n_actions: int, alpha: float, gamma: float,
                  epsilon: float, epsilon_decay: float = 1.0, epsilon_min: float = 0.01,
                  n: int = 3, seed: Any = None, compare_with: Any = None) -> Any:
    """A :class:`agents.base.TDAgent` that runs the learner's class (``PATH[:Class]``) under
    the lab's episode protocol: its Q is the class's, its updates what the class's Q did.
    ``compare_with``: our agent of the same algorithm, fed the same transitions, to say at
    which step the two tables part."""
    from agents.base import TDAgent, UpdateRecord

    loaded = load_cached(target)
    settings = {"alpha": alpha, "gamma": gamma, "epsilon": epsilon,
                "epsilon_decay": epsilon_decay, "epsilon_min": epsilon_min, "n": n}

    class LearnerAgent(TDAgent):
        """The learner's class behind the lab's agent protocol."""

        name = "file"
        label = f"{loaded.name} (yours)"

        def __init__(self) -> None:
            self.loaded = loaded
            self.learner: Learner | None = None
            seed_globals(_seed_of(seed))  # (before the class is made: its __init__ may draw)
            super().__init__(n_states, n_actions, alpha, gamma, epsilon, epsilon_decay,
                             epsilon_min, seed=seed)
            #: our agent beside it on the same transitions, and where the two parted:
            #: (step, our updates, the learner's) or None
            self.reference = compare_with
            self.differs: tuple[int, tuple[Any, ...], tuple[Any, ...]] | None = None
            self._steps_seen = 0

        def reset(self) -> None:
            super().reset()
            if getattr(self, "loaded", None) is not None:
                self.learner = Learner(self.loaded, n_states, n_actions, settings)
                self.Q[...] = self.learner.q

        def reseed(self, seed: Any) -> None:
            """The lab's seed for the class's draws: ``np.random`` and ``random`` (what it
            has learned stays)."""
            super().reseed(seed)
            seed_globals(_seed_of(seed))

        def _begin(self, state: int, valid: Any) -> int:
            assert self.learner is not None
            self._t = 0
            self._state = state
            self._action = self.learner.select_action(state)
            self.total_steps += 1
            self.action_counts[state, self._action] += 1
            if self.reference is not None:
                self.reference._state, self.reference._action = state, self._action
            return self._action

        def _step(self, reward: float, next_state: int, terminated: bool, truncated: bool,
                  valid: Any) -> int | None:
            learner = self.learner
            assert learner is not None
            s, a = self._state, self._action
            before = {k: np.array(v, dtype=float) for k, v in learner.tables().items()}
            over = terminated or truncated
            if learner.style == NEXT_ACTION:
                nxt = None if terminated else learner.select_action(next_state)
                learner.update(s, a, reward, next_state, nxt, terminated)
            else:
                learner.update(s, a, reward, next_state, None, terminated)
                nxt = None if over else learner.select_action(next_state)
            self._steps_seen += 1
            learner.check_tables(f"after update at step {self._steps_seen:,}")
            records = []
            for name, table in learner.tables().items():
                after = np.asarray(table, dtype=float)
                for x, y in np.argwhere(after != before[name]):
                    x, y = int(x), int(y)
                    self.visit_counts[x, y] += 1
                    if self.record_updates or self.differs is None:  # (also what parts)
                        old, new = float(before[name][x, y]), float(after[x, y])
                        records.append(UpdateRecord(
                            state=x, action=y, reward=reward, discount=0.0, kind="yours",
                            next_state=next_state, next_action=nxt, bootstrap=0.0,
                            target=new, old_value=old, new_value=new, alpha=0.0,
                            td_error=new - old, table=0 if name == "Q" else int(name[1])))
            if self.record_updates:
                self.last_updates.extend(records)
            self.Q[...] = learner.q
            if self.reference is not None and self.differs is None:
                self._compare(s, a, reward, next_state, terminated, nxt, tuple(records), before)
            self._t += 1
            if over:
                learner.end_episode()
                self.episodes_done += 1
                return None
            assert nxt is not None
            self._state, self._action = next_state, nxt
            self.total_steps += 1
            self.action_counts[next_state, nxt] += 1
            return nxt

        def _compare(self, s: int, a: int, r: float, s2: int, term: bool, a2: int | None,
                     theirs: tuple[Any, ...], before: dict[str, np.ndarray]) -> None:
            """Our update of the same transition, and whether the learner's table is it
            (Double Q: the update of either table, as ``check`` takes it)."""
            from tui.lab.compare import ROUNDING, double_q_matches, sync

            ref = self.reference
            learner = self.learner
            assert learner is not None
            for name, table in before.items():  # ours starts from the learner's table
                getattr(ref, name)[...] = table
            ref.record_updates = True
            ref.last_updates = []
            if learner.double:
                ok = double_q_matches(ref, learner, before, s, a, r, s2, term, ROUNDING)
                ours: tuple[Any, ...] = ()
            else:
                if learner.style == NEXT_ACTION:
                    ref.update(s, a, r, s2, a2, term)
                else:
                    ref.update(s, a, r, s2, term)
                ours = tuple(ref.last_updates)
                ok = bool(np.abs(ref.Q - learner.q).max() <= ROUNDING)
            if not ok:
                self.differs = (self._steps_seen, ours, theirs)
            sync(ref, learner, learner.double)  # (each step compared from the same tables)

        def restore(self, tables: dict[str, np.ndarray], progress: dict[str, object]) -> None:
            super().restore(tables, progress)
            if self.learner is not None:  # (settings changed: what was learned, into its Q)
                for table in self.learner.tables().values():
                    table[...] = self.Q

    return LearnerAgent()
