"""A learner's own step: ``--agent step:PATH[:name]``, a Python file with one step function
in the shape of :mod:`agents.steps` (``tabrl-tui new-step ALGORITHM`` writes one).

The file names the algorithm it is written for (``BASED_ON``, a name of
:data:`agents.algorithms.ALGORITHMS`): the lab keeps for it what it keeps for that one
(its tables, model, traces, the settings it takes), and runs the learner's function as
its step, both ways a built-in step runs: as Python in the app (step by step, the
inspector's updates), and compiled into a kernel of its own in the engine (``train``, the
app's averages). The function calls the primitives of
:mod:`agents.steps` by name, as the built-in ones do, so the engine binds each to its
compiled twin; a copy of one of our helpers in the file is the file's own.

The file is code that runs: it is loaded only when the person at the machine names it
(``--agent step:PATH``, a scenario they run), never from a lab file or a browser
(:class:`tui.lab.scenario.UntrustedFile`).
"""

from __future__ import annotations

import types
from dataclasses import dataclass
from pathlib import Path

from agents.algorithms import Algorithm, learner_step, resolve
from tui.lab.learner import file_key, run_file, split_target
from tui.lab.sandbox import LearnerError

#: what a step takes: ctx, the pair, the reward, the next state, terminated, truncated
ARGUMENTS = ("ctx", "s", "a", "r", "s2", "term", "trunc")


@dataclass(frozen=True)
class StepFile:
    path: Path
    name: str
    entry: Algorithm
    """its entry: the based-on algorithm's, with this step"""

    @property
    def based_on(self) -> str:
        return self.entry.name

    @property
    def label(self) -> str:
        return self.entry.label


_LOADED: dict[tuple[str, float], StepFile] = {}


def load_step(target: str) -> StepFile:
    """The step of ``PATH[:name]`` (``step`` where no name is given), once per file and
    modification time in a process; LearnerError, one line naming the file, for anything
    unusable."""
    path, wanted = split_target(target)
    key = file_key(target)
    if key not in _LOADED:
        _LOADED[key] = _load(path, wanted or "step")
    return _LOADED[key]


def _load(path: Path, wanted: str) -> StepFile:
    # (its code objects carry the whole path: numba's messages name the file by it)
    module = run_file(path, "your step is a function in a .py file (tabrl-tui new-step "
                            "starts one)", "tabrl_step", str(path.resolve()))
    name = module.__name__
    function = getattr(module, wanted, None)
    if not isinstance(function, types.FunctionType) or function.__module__ != name:
        known = [k for k, v in vars(module).items()
                 if isinstance(v, types.FunctionType) and v.__module__ == name]
        raise LearnerError(f"{path}: no function {wanted} in it (functions: "
                           f"{', '.join(known) or 'none'}); name one: {path}:NAME")
    arguments = function.__code__.co_varnames[:function.__code__.co_argcount]
    if len(arguments) != len(ARGUMENTS):
        raise LearnerError(f"{path}:{function.__code__.co_firstlineno}: {wanted} takes "
                           f"({', '.join(arguments)}); a step takes ({', '.join(ARGUMENTS)})")
    based_on = getattr(module, "BASED_ON", None)
    if not isinstance(based_on, str):
        raise LearnerError(f"{path}: no BASED_ON = \"ALGORITHM\" in it: the algorithm whose "
                           f"tables and settings the step uses (tabrl-tui new-step writes it)")
    try:
        base = resolve(based_on)
    except ValueError as exc:
        raise LearnerError(f"{path}: BASED_ON: {exc}") from None
    label = f"{path.name} (your step)" if wanted == "step" else f"{wanted} of {path.name}"
    return StepFile(path, wanted, learner_step(function, base, label))
