"""``tabrl-tui new-step ALGORITHM``: an algorithm's step as a file of the learner's own.

It prints the step the lab runs for ALGORITHM (its function in :mod:`agents.steps`, with
the helpers it calls, renamed ``step``), the primitives it uses imported by name, and
``BASED_ON``: run unedited with ``--agent step:FILE`` it is ALGORITHM, number for number,
compiled in the engine as the built-in one is; edited, it is the learner's algorithm.
"""

from __future__ import annotations

import inspect
import sys
import types
from collections.abc import Sequence
from typing import Any

from agents import steps
from agents.algorithms import BY_NAME
from tui.cli.check import OneLineParser, algorithm_arg
from tui.cli.options import PROG

_HEAD = '''"""{label}'s step, as the lab runs it{book}: yours to change.

{summary}.
Run it step by step in the lab:   tabrl-tui --agent step:{file} --agent {name}
Compiled, beside ours:            tabrl-tui train --agent step:{file} --agent {name}

A step is handed the pair just taken (s, a), the reward r, the state s2 it led to, and
whether the episode terminated there (term) or was cut (trunc: bootstrap as if it went
on); it makes its updates and draws its actions through the primitives imported below
(each says what it does: python -c "import agents.steps as s; help(s.update)"), and
returns the next action, or -1 once the episode is over. It runs as Python in the app and
compiled in the engine (numba), so it uses what numba compiles: numbers, loops, the
primitives, functions of this file.
"""

{imports}

#: the algorithm whose tables, settings and model this step uses
BASED_ON = "{name}"
'''


def _names(code: types.CodeType) -> set[str]:
    out = set(code.co_names)
    for const in code.co_consts:
        if isinstance(const, types.CodeType):
            out |= _names(const)
    return out


def _helpers(function: Any) -> list[Any]:
    """The functions of agents.steps that ``function`` calls (not primitives), each before
    whatever calls it."""
    order: list[Any] = []

    def visit(f: Any) -> None:
        for name in sorted(_names(f.__code__)):
            value = getattr(steps, name, None)
            if isinstance(value, types.FunctionType) and value.__module__ == steps.__name__ \
                    and name not in steps.PRIMITIVES and value is not function \
                    and value not in order:
                visit(value)
                order.append(value)

    visit(function)
    return order


def template(algorithm: str, file: str = "my_step.py") -> str:
    """The step file of ``algorithm``."""
    entry = BY_NAME[algorithm]
    function = entry.step
    helpers = _helpers(function)
    mine = {f.__name__ for f in helpers} | {function.__name__}
    used = set().union(*(_names(f.__code__) for f in [*helpers, function]))
    imported = sorted(n for n in used - mine if hasattr(steps, n)
                      and not isinstance(getattr(steps, n), types.ModuleType)
                      and (n.isupper() or callable(getattr(steps, n))))
    lines = ["from __future__ import annotations", "", "from typing import Any", "",
             "from agents.steps import ("] + [f"    {n}," for n in imported] + [")"]
    head = _HEAD.format(label=entry.label, book=f" (Sutton & Barto {entry.book})" if entry.book
                        else "", summary=entry.summary[:1].upper() + entry.summary[1:],
                        file=file, name=entry.name, imports="\n".join(lines))
    bodies = [inspect.getsource(f) for f in helpers]
    main = inspect.getsource(function).replace(f"def {function.__name__}(", "def step(", 1)
    return head + "".join(f"\n\n{b}" for b in bodies) + f"\n\n{main}"


def new_step_main(argv: Sequence[str]) -> None:
    p = OneLineParser(prog=f"{PROG} new-step", description="Print an algorithm's step as a file "
                "of your own, to change and run with --agent step:FILE (compiled, as the "
                "lab's own steps are).")
    p.add_argument("algorithm", type=algorithm_arg, metavar="ALGORITHM",
                   help=f"one of {', '.join(BY_NAME)}")
    args = p.parse_args(argv)
    try:
        sys.stdout.write(template(args.algorithm.name))
        sys.stdout.flush()
    except BrokenPipeError:  # (| head)
        sys.stderr.close()
        raise SystemExit(0) from None
