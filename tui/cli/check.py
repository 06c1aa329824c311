"""``tabrl-tui check`` and ``tabrl-tui new-agent``: a learner's own agent, checked and begun.

``check PATH[:Class] --against ALGORITHM`` runs the learner's class beside ours on one
stream of transitions and says where it goes wrong (:mod:`tui.lab.check`): exit 0 when
everything agrees, 1 when something does not, 2 for a file that cannot be used.
``new-agent ALGORITHM`` prints a starting file in the chapter's shape, its update left to
write.
"""

from __future__ import annotations

import argparse
import json
import sys
from collections.abc import Sequence
from typing import Any, NoReturn

from agents.algorithms import BY_NAME, NEXT_ACTION, Algorithm, resolve
from agents.params import PARAMS
from tui.cli.options import PROG
from tui.lab.check import AGAINST, Report, check_file, report_json
from tui.lab.compare import ROUNDING
from tui.lab.learner import LearnerError, split_target
from tui.lab.sandbox import TIME_LIMIT, run

CHECK = f"{PROG} check"


def _fail(message: str, prog: str = CHECK) -> NoReturn:
    sys.stderr.write(f"{prog}: error: {message}\n")
    raise SystemExit(2)


class OneLineParser(argparse.ArgumentParser):
    """argparse whose errors are one line and exit 2 (check, new-agent, new-step)."""

    def error(self, message: str) -> NoReturn:  # one line, exit 2
        _fail(message, self.prog)


def _number(low: float, high: float, name: str, whole: bool = False) -> object:
    def parse(text: str) -> float:
        try:
            value = int(text) if whole else float(text)
        except ValueError:
            raise argparse.ArgumentTypeError(f"{name} must be a number in [{low:g}, {high:g}], "
                                             f"got {text!r}") from None
        if not low <= value <= high:
            raise argparse.ArgumentTypeError(f"{name} must be in [{low:g}, {high:g}], got "
                                             f"{text}")
        return value
    return parse


def algorithm_arg(text: str) -> Algorithm:
    """An ``ALGORITHM`` argument: any name or alias of the table of algorithms."""
    try:
        return resolve(text)
    except ValueError as exc:
        raise argparse.ArgumentTypeError(str(exc)) from None


def _shown(value: object) -> str:
    return f"{value:g}" if isinstance(value, float) else str(value)


def build_parser() -> argparse.ArgumentParser:
    p = OneLineParser(prog=CHECK, description="Run your agent class beside ours on the same "
                "transitions and say, step by step, where it differs.")
    p.add_argument("target", metavar="PATH[:Class]", help="your Python file (and its class)")
    p.add_argument("--against", required=True, type=algorithm_arg, metavar="ALGORITHM",
                   help=f"the algorithm it implements: {', '.join(AGAINST)}")
    p.add_argument("--env", default="cliff", help="the world (default cliff)")
    p.add_argument("--steps", type=_number(1, 10_000_000, "--steps", True), default=2000,  # type: ignore[arg-type]
                   help="updates to compare (default 2000)")
    p.add_argument("--seed", type=_number(0, 2**63, "--seed", True), default=0)  # type: ignore[arg-type]
    p.add_argument("--alpha", type=_number(1e-12, 1, "--alpha"), default=0.5)  # type: ignore[arg-type]
    p.add_argument("--gamma", type=_number(0, 1, "--gamma"), default=0.9,  # type: ignore[arg-type]
                   help="the discount (default 0.9: below 1, so a missing gamma shows)")
    p.add_argument("--epsilon", type=_number(0, 1, "--epsilon"), default=0.1)  # type: ignore[arg-type]
    for param in PARAMS.values():  # (each algorithm's own settings: the one it is checked
        flag = f"--{param.key}"      # against takes its own, the others are left alone)
        if param.kind == "choice":
            p.add_argument(flag, choices=param.choices, default=param.default, dest=param.field,
                           help=f"{param.help} (default {param.default})")
        else:
            p.add_argument(flag, type=_number(float(param.low or 0), float(param.high or 1e6),  # type: ignore[arg-type]
                                              flag, param.kind == "int"),
                           default=param.default, dest=param.field, metavar=param.key.upper(),
                           help=f"{param.help} (default {param.default:g})")
    p.add_argument("--atol", type=_number(0, 1e6, "--atol"), default=ROUNDING,  # type: ignore[arg-type]
                   help=f"how far two values may differ (default {ROUNDING:g}: the last bits "
                        f"of the same sums in another order)")
    p.add_argument("--strict", action="store_true",
                   help="ties broken toward the first action fail (else a warning)")
    p.add_argument("--json", action="store_true", help="the report as JSON (for a grader)")
    p.add_argument("--time-limit", type=_number(0.1, 86_400, "--time-limit"), default=TIME_LIMIT,  # type: ignore[arg-type]
                   metavar="SECONDS",
                   help=f"how long one call into your class may take (default {TIME_LIMIT:g} s)")
    return p


def _against(argv: Sequence[str]) -> str | None:
    """The --against value as written (a prediction learner's goes its own way)."""
    argv = list(argv)
    for i, word in enumerate(argv):
        if word == "--against" and i + 1 < len(argv):
            return argv[i + 1]
        if word.startswith("--against="):
            return word.split("=", 1)[1]
    return None


def prediction_parser() -> argparse.ArgumentParser:
    from tui.lab.check_prediction import PREDICTORS

    p = OneLineParser(prog=CHECK, description="Run your prediction class beside ours on the "
                "same random-walk transitions and say, step by step, where V differs.")
    p.add_argument("target", metavar="PATH[:Class]", help="your Python file (and its class)")
    p.add_argument("--against", required=True, choices=tuple(PREDICTORS))
    p.add_argument("--env", default="random-walk", help="the walk (default random-walk)")
    p.add_argument("--steps", type=_number(1, 10_000_000, "--steps", True), default=2000)  # type: ignore[arg-type]
    p.add_argument("--seed", type=_number(0, 2**63, "--seed", True), default=0)  # type: ignore[arg-type]
    p.add_argument("--alpha", type=_number(1e-12, 1, "--alpha"), default=0.5)  # type: ignore[arg-type]
    p.add_argument("--gamma", type=_number(0, 1, "--gamma"), default=0.9)  # type: ignore[arg-type]
    p.add_argument("--lambda", dest="lam", type=_number(0, 1, "--lambda"), default=0.8)  # type: ignore[arg-type]
    p.add_argument("--atol", type=_number(0, 1e6, "--atol"), default=ROUNDING)  # type: ignore[arg-type]
    p.add_argument("--json", action="store_true", help="the report as JSON (for a grader)")
    p.add_argument("--time-limit", type=_number(0.1, 86_400, "--time-limit"), default=TIME_LIMIT,  # type: ignore[arg-type]
                   metavar="SECONDS")
    return p


def prediction_check_main(argv: Sequence[str]) -> None:
    """``check FILE --against td-0 | td-lambda``: V compared after every update."""
    from tui.lab.check_prediction import check_predictor

    args = prediction_parser().parse_args(argv)
    options = dict(steps=args.steps, seed=args.seed, alpha=args.alpha, gamma=args.gamma,
                   lam=args.lam, atol=args.atol)
    report = _checked(check_predictor, args, args.against, options)
    if not args.json:
        own = f", lambda {args.lam:g}" if args.against == "td-lambda" else ""
        print(f"{report.file} against {report.against} on {report.env} (alpha "
              f"{args.alpha:g}, gamma {args.gamma:g}{own}, seed {args.seed})")
        _print_updates(report, "V")
        _print_result(report)
    _end(report, args.json)


def _checked(check: Any, args: argparse.Namespace, against: str, options: dict[str, Any]
             ) -> Report:
    """``check`` of the learner's file ``args.target`` in a child process (nothing its code
    does reaches this one); its errors one line, exit 2."""
    if args.target.endswith(":"):
        _fail(f"{args.target!r}: nothing after ':'; give PATH, or PATH:Class "
              f"({args.target.rstrip(':')}:MyAgent)")
    path, _ = split_target(args.target)
    if not path.exists():
        _fail(f"{path}: no such file")
    try:
        return run(check, args.target, against, args.env, options, what=str(path),
                   limit=args.time_limit)
    except LearnerError as exc:
        _fail(str(exc))
    except KeyboardInterrupt:
        sys.stderr.write(f"{CHECK}: interrupted\n")
        raise SystemExit(130) from None


def _print_updates(report: Report, tables: str) -> None:
    if report.difference is None:
        print(f"updates   ✓ the same {tables} after every one of {report.steps:,} updates "
              f"({report.episodes:,} episodes ended in them)")
    else:
        print(f"updates   ✗ the same for {report.steps:,} updates, then:")
        for line in report.difference.lines():
            print(f"  {line}")


def _print_result(report: Report) -> None:
    print("result    " + ("everything agrees" if report.ok else "something differs (exit 1)"))


def _end(report: Report, as_json: bool) -> NoReturn:
    """The report as JSON where asked, and the exit status: 0 where everything agrees."""
    code = 0 if report.ok else 1
    if as_json:
        print(json.dumps(report_json(report, code), allow_nan=False))
    raise SystemExit(code)


def check_main(argv: Sequence[str]) -> None:
    from tui.lab.check_prediction import PREDICTORS

    if _against(argv) in PREDICTORS:
        prediction_check_main(argv)
        return
    args = build_parser().parse_args(argv)
    import envs

    try:  # (made once: a bad name, map file or argument is one line here)
        envs.make(args.env).close()
    except ValueError as exc:
        _fail(f"--env: {exc}")
    own = {PARAMS[k].field: getattr(args, PARAMS[k].field) for k in args.against.params}
    options = dict(steps=args.steps, seed=args.seed, alpha=args.alpha, gamma=args.gamma,
                   epsilon=args.epsilon, atol=args.atol, strict=args.strict, **own)
    report = _checked(check_file, args, args.against.name, options)
    if not args.json:
        _print(report, args)
    _end(report, args.json)


def _print(report: Report, args: argparse.Namespace) -> None:
    own = "".join(f", {PARAMS[k].key} {_shown(getattr(args, PARAMS[k].field))}"
                  for k in args.against.params)
    head = (f"{report.file} against {report.against} on {report.env} (alpha {args.alpha:g}, "
            f"gamma {args.gamma:g}, epsilon {args.epsilon:g}{own}, seed {args.seed})")
    print(head)
    _print_updates(report, "tables")
    for p in report.policy:
        mark = "✓" if p.verdict == "ok" else ("!" if p.verdict == "ties-first" else "✗")
        text = "as epsilon-greedy chooses" if p.verdict == "ok" else (
            "ties go to the first action" if p.verdict == "ties-first" else p.verdict)
        print(f"select    {mark} {p.state}: {text}")
    for w in report.warnings:
        print(f"warning   {w}")
    for f in report.failures:
        if not f.startswith("select_action at"):
            print(f"failure   {f}")
    _print_result(report)


# -- new-agent ------------------------------------------------------------------------
_HEAD = '''"""My {title} agent, in the shape of the chapter's listings.

Check it against the lab's own:   tabrl-tui check my_agent.py --against {algorithm}
Run it beside the lab's:          tabrl-tui --agent file:my_agent.py --agent {algorithm}
"""

import numpy as np


class {cls}:
    """{what}"""

    def __init__(self, n_states, n_actions, alpha=0.1, gamma=0.99, epsilon=0.1,
                 epsilon_decay=1.0, epsilon_min=0.01{extra_params}):
        self.n_states = n_states
        self.n_actions = n_actions
        self.alpha = alpha
        self.gamma = gamma
        self.epsilon = epsilon
        self.epsilon_decay = epsilon_decay
        self.epsilon_min = epsilon_min
{tables}
    def select_action(self, state):
        """An action for state: with probability epsilon a uniformly random one, else a
        greedy one (ties broken at random)."""
        if np.random.random() < self.epsilon:
            return int(np.random.randint(self.n_actions))
        values = {values}
        return int(np.random.choice(np.flatnonzero(values == values.max())))

    def update(self, {signature}):
        """{update_doc}"""
        raise NotImplementedError("write the {title} update here")

    def decay_epsilon(self):
        """Called after every episode."""
        self.epsilon = max(self.epsilon_min, self.epsilon * self.epsilon_decay)
'''

#: what a class of each kind keeps beside its Q, as its template starts it
_KEEPS = {
    "pending": "        self.pending = []  # the last n (state, action, reward)\n",
    "traces": "        self.E = np.zeros((n_states, n_actions))  # eligibility traces\n",
    "model": ("        self.model = {}  # (state, action) -> (reward, next_state, done)\n"
              "        self.pairs = []  # the model's pairs, in the order they joined it\n"
              "        # a uniform index in [0, n) for planning: check hands you its own\n"
              "        self.pick = lambda n: int(np.random.randint(n))\n"),
    "queue": "        self.queue = np.zeros((n_states, n_actions))  # priorities (0: not queued)\n",
}


def new_agent_main(argv: Sequence[str]) -> None:
    p = OneLineParser(prog=f"{PROG} new-agent", description="Print a starting file for your own "
                "agent, in the chapter's shape: the class, its signatures and docstrings, "
                "the update left for you to write.")
    from tui.lab.check_prediction import PREDICTORS
    from tui.lab.check_prediction import template as prediction_template

    if len(argv) == 1 and argv[0] in PREDICTORS:  # a prediction class (V, not Q)
        sys.stdout.write(prediction_template(argv[0]))
        return
    p.add_argument("algorithm", type=algorithm_arg, metavar="ALGORITHM",
                   help=f"one of {', '.join(BY_NAME)}, or a prediction learner: "
                        f"{', '.join(PREDICTORS)}")
    args = p.parse_args(argv)
    sys.stdout.write(template(args.algorithm.name))


def template(algorithm: str) -> str:
    """The starting file for ``algorithm`` (no solution in it), from its entry in the
    table of algorithms: its update in words, the settings it takes, what it keeps."""
    entry = BY_NAME[algorithm]
    title = entry.agent.label
    own = [PARAMS[k] for k in entry.params]
    extra = "".join(f", {p.field}={p.default!r}" for p in own)
    tables = ("        self.Q1 = np.zeros((n_states, n_actions))\n"
              "        self.Q2 = np.zeros((n_states, n_actions))\n") if entry.double else \
        "        self.Q = np.zeros((n_states, n_actions))\n"
    tables += "".join(f"        self.{p.field} = {p.field}\n" for p in own)
    for kind, text in _KEEPS.items():
        if getattr(entry, kind):
            tables += text
    doc = entry.teach.replace("\n", "\n        ")
    words = "".join(w[:1].upper() + w[1:] for w in "".join(
        c if c.isascii() and c.isalnum() else " " for c in title).split())
    what = entry.summary if entry.summary.startswith(title) else f"{title}: {entry.summary}"
    return _HEAD.format(
        title=title, cls=f"My{words}Agent", what=what + ".", algorithm=entry.name,
        extra_params=extra, tables=tables,
        signature="state, action, reward, next_state, next_action, done"
        if entry.form == NEXT_ACTION else "state, action, reward, next_state, done",
        update_doc=doc, values="self.Q1[state] + self.Q2[state]" if entry.double
        else "self.Q[state]")
