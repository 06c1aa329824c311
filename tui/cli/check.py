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
from typing import NoReturn

from tui.cli.options import PROG
from tui.lab.check import AGAINST, Report, check_file, report_json
from tui.lab.compare import ROUNDING
from tui.lab.learner import LearnerError, split_target
from tui.lab.sandbox import TIME_LIMIT, run

CHECK = f"{PROG} check"


def _fail(message: str, prog: str = CHECK) -> NoReturn:
    sys.stderr.write(f"{prog}: error: {message}\n")
    raise SystemExit(2)


class _Parser(argparse.ArgumentParser):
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


def build_parser() -> argparse.ArgumentParser:
    p = _Parser(prog=CHECK, description="Run your agent class beside ours on the same "
                "transitions and say, step by step, where it differs.")
    p.add_argument("target", metavar="PATH[:Class]", help="your Python file (and its class)")
    p.add_argument("--against", required=True, choices=AGAINST, metavar="ALGORITHM",
                   help=f"the algorithm it implements: {', '.join(AGAINST)}")
    p.add_argument("--env", default="cliff", help="the world (default cliff)")
    p.add_argument("--steps", type=_number(1, 10_000_000, "--steps", True), default=2000,  # type: ignore[arg-type]
                   help="updates to compare (default 2000)")
    p.add_argument("--seed", type=_number(0, 2**63, "--seed", True), default=0)  # type: ignore[arg-type]
    p.add_argument("--alpha", type=_number(1e-12, 1, "--alpha"), default=0.5)  # type: ignore[arg-type]
    p.add_argument("--gamma", type=_number(0, 1, "--gamma"), default=0.9,  # type: ignore[arg-type]
                   help="the discount (default 0.9: below 1, so a missing gamma shows)")
    p.add_argument("--epsilon", type=_number(0, 1, "--epsilon"), default=0.1)  # type: ignore[arg-type]
    p.add_argument("--n", type=_number(1, 1000, "--n", True), default=3,  # type: ignore[arg-type]
                   help="n-step SARSA's n (default 3)")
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


def check_main(argv: Sequence[str]) -> None:
    args = build_parser().parse_args(argv)
    import envs

    try:  # (made once: a bad name, map file or argument is one line here)
        envs.make(args.env).close()
    except ValueError as exc:
        _fail(f"--env: {exc}")
    if args.target.endswith(":"):
        _fail(f"{args.target!r}: nothing after ':'; give PATH, or PATH:Class "
              f"({args.target.rstrip(':')}:MyAgent)")
    path, _ = split_target(args.target)
    if not path.exists():
        _fail(f"{path}: no such file")
    try:  # (the learner's code in a child process: nothing it does reaches this one)
        options = dict(steps=args.steps, seed=args.seed, alpha=args.alpha, gamma=args.gamma,
                       epsilon=args.epsilon, n=args.n, atol=args.atol, strict=args.strict)
        report = run(check_file, args.target, args.against, args.env, options,
                     what=str(path), limit=args.time_limit)
    except LearnerError as exc:
        _fail(str(exc))
    except KeyboardInterrupt:
        sys.stderr.write(f"{CHECK}: interrupted\n")
        raise SystemExit(130) from None
    code = 0 if report.ok else 1
    if args.json:
        print(json.dumps(report_json(report, code), allow_nan=False))
    else:
        _print(report, args)
    raise SystemExit(code)


def _print(report: Report, args: argparse.Namespace) -> None:
    head = (f"{report.file} against {report.against} on {report.env} (alpha {args.alpha:g}, "
            f"gamma {args.gamma:g}, epsilon {args.epsilon:g}"
            + (f", n {args.n}" if report.against == "n-step-sarsa" else "")
            + f", seed {args.seed})")
    print(head)
    if report.difference is None:
        print(f"updates   ✓ the same tables after every one of {report.steps:,} updates "
              f"({report.episodes:,} episodes ended in them)")
    else:
        print(f"updates   ✗ the same for {report.steps:,} updates, then:")
        for line in report.difference.lines():
            print(f"  {line}")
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
    print("result    " + ("everything agrees" if report.ok else "something differs (exit 1)"))


# -- new-agent ------------------------------------------------------------------------
_HEAD = '''"""My {title} agent, in the shape of the chapter's listings.

Check it against the lab's own:   tabrl-tui check my_agent.py --against {algorithm}
Run it beside the lab's:          tabrl-tui --agent file:my_agent.py --agent {algorithm}
"""

import numpy as np


class {cls}:
    """{title}{what}"""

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

_TEMPLATES = {
    "q-learning": dict(
        title="Q-learning", cls="MyQLearningAgent",
        what=": off-policy TD control, bootstrapping on the best next action.",
        signature="state, action, reward, next_state, done",
        update_doc="Q(s,a) <- Q(s,a) + alpha [r + gamma max_a' Q(s',a') - Q(s,a)];\n"
                   "        no bootstrap when done (the episode terminated)."),
    "sarsa": dict(
        title="SARSA", cls="MySARSAAgent",
        what=": on-policy TD control, bootstrapping on the action taken next.",
        signature="state, action, reward, next_state, next_action, done",
        update_doc="Q(s,a) <- Q(s,a) + alpha [r + gamma Q(s',a') - Q(s,a)];\n"
                   "        next_action is None and there is no bootstrap when done."),
    "expected-sarsa": dict(
        title="Expected SARSA", cls="MyExpectedSARSAAgent",
        what=": the next value as its expectation under the epsilon-greedy policy.",
        signature="state, action, reward, next_state, done",
        update_doc="Q(s,a) <- Q(s,a) + alpha [r + gamma sum_a' pi(a'|s') Q(s',a') - Q(s,a)],\n"
                   "        pi epsilon-greedy (every action epsilon / n_actions, the greedy\n"
                   "        ones sharing 1 - epsilon); no bootstrap when done."),
    "double-q": dict(
        title="Double Q-learning", cls="MyDoubleQAgent",
        what=": two tables, each valuing the other's greedy choice.",
        signature="state, action, reward, next_state, done",
        update_doc="With probability 1/2 update Q1:\n"
                   "        Q1(s,a) <- Q1(s,a) + alpha [r + gamma Q2(s', argmax_a Q1(s',a)) - Q1(s,a)],\n"
                   "        otherwise Q2 the same way with the tables swapped; no bootstrap when\n"
                   "        done. (select_action acts on Q1 + Q2.)"),
    "n-step-sarsa": dict(
        title="n-step SARSA", cls="MyNStepSARSAAgent",
        what=": the target is n rewards and then Q(S_n, A_n).",
        signature="state, action, reward, next_state, next_action, done",
        update_doc="Called after every step. Keep the last n (state, action, reward);\n"
                   "        once n are pending update the oldest towards\n"
                   "        G = r_1 + gamma r_2 + ... + gamma^(n-1) r_n\n"
                   "            + gamma^n Q(next_state, next_action);\n"
                   "        when done, update every pending one with the rewards it has (no\n"
                   "        bootstrap) and start the next episode with none pending."),
}


def new_agent_main(argv: Sequence[str]) -> None:
    p = _Parser(prog=f"{PROG} new-agent", description="Print a starting file for your own "
                "agent, in the chapter's shape: the class, its signatures and docstrings, "
                "the update left for you to write.")
    p.add_argument("algorithm", choices=AGAINST, metavar="ALGORITHM",
                   help=f"one of {', '.join(AGAINST)}")
    args = p.parse_args(argv)
    sys.stdout.write(template(args.algorithm))


def template(algorithm: str) -> str:
    """The starting file for ``algorithm`` (no solution in it)."""
    t = dict(_TEMPLATES[algorithm])
    double = algorithm == "double-q"
    t["algorithm"] = algorithm
    t["extra_params"] = ", n=3" if algorithm == "n-step-sarsa" else ""
    tables = "        self.Q1 = np.zeros((n_states, n_actions))\n" \
             "        self.Q2 = np.zeros((n_states, n_actions))\n" if double else \
             "        self.Q = np.zeros((n_states, n_actions))\n"
    if algorithm == "n-step-sarsa":
        tables += "        self.n = n\n        self.pending = []  # (state, action, reward)\n"
    t["tables"] = tables
    t["values"] = "self.Q1[state] + self.Q2[state]" if double else "self.Q[state]"
    return _HEAD.format(**t)
