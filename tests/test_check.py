"""``tabrl-tui check`` and ``new-agent``: a learner's class against ours, step by step.

The learners here are written in the chapter's shape (its class API; our own code, in
``tests/learners/``), correct ones and each mistake the issue names; the chapter's own
listings are read from the seed text where this machine has it."""

from __future__ import annotations

import json
import re
import subprocess
import sys
from pathlib import Path

import pytest

from agents.algorithms import BY_NAME
from agents.params import PARAMS

LEARNERS = Path(__file__).with_name("learners")
#: the chapter's text: beside the checkout (../shared), or where this machine keeps it (a
#: clean clone for CI sits elsewhere)
_TEXT = Path("shared") / "seed" / "000_1f9997adf0d2dcff.txt"
SEED = next((p for p in (Path(__file__).resolve().parents[2] / _TEXT, Path("/work") / _TEXT)
             if p.exists()), Path(__file__).resolve().parents[2] / _TEXT)

TABULAR = '''
import numpy as np


class Agent:
    def __init__(self, n_states, n_actions, alpha=0.1, gamma=0.99, epsilon=0.1):
        self.Q = np.zeros((n_states, n_actions))
        self.alpha, self.gamma, self.epsilon, self.n_actions = alpha, gamma, epsilon, n_actions

    def select_action(self, state):
{select}

    def update(self, {signature}):
{update}
'''
RANDOM_TIES = '''        if np.random.random() < self.epsilon:
            return np.random.randint(self.n_actions)
        row = self.Q[state]
        return int(np.random.choice(np.flatnonzero(row == row.max())))'''
ARGMAX = '''        if np.random.random() < self.epsilon:
            return np.random.randint(self.n_actions)
        return int(np.argmax(self.Q[state]))'''
Q_SIG = "state, action, reward, next_state, done"
SARSA_SIG = "state, action, reward, next_state, next_action, done"


def _learner(tmp_path: Path, update: str, signature: str = Q_SIG, select: str = RANDOM_TIES,
             name: str = "agent.py") -> Path:
    path = tmp_path / name
    body = "\n".join("        " + line for line in update.strip().splitlines())
    path.write_text(TABULAR.format(select=select, signature=signature, update=body))
    return path


def _check(*args: str, cwd: Path | None = None) -> subprocess.CompletedProcess[str]:
    return subprocess.run([sys.executable, "-m", "tui", "check", *args], capture_output=True,
                          text=True, timeout=300, cwd=cwd)


def _json(*args: str) -> tuple[int, dict]:
    out = _check(*args, "--json")
    assert out.stderr == "", out.stderr
    return out.returncode, json.loads(out.stdout)


# -- what agrees ---------------------------------------------------------------------------
@pytest.mark.parametrize(("file", "against", "env"), [
    ("expected_sarsa.py", "expected-sarsa", "cliff"),
    ("double_q.py", "double-q", "maxbias"),  # the coins differ: either table's update is fine
    ("double_q.py", "double-q", "cliff"),
    ("nstep.py", "n-step-sarsa", "frozenlake"),  # many episodes end: every pending flushed
])
def test_correct_classes_agree_update_for_update(file: str, against: str, env: str) -> None:
    code, report = _json(str(LEARNERS / file), "--against", against, "--env", env,
                         "--steps", "3000")
    assert code == 0 and report["ok"] and report["difference"] is None, report
    assert report["updates_checked"] == 3000 and report["episodes"] >= 3
    assert [p["verdict"] for p in report["select_action"]] == ["ok", "ok"]
    assert report["warnings"] == []


def _chapter_listing(first: str, last: str) -> str:
    """A listing of the chapter, from the line that starts with ``first`` up to ``last``."""
    if not SEED.exists():
        pytest.skip("the chapter's text is not on this machine")
    lines = SEED.read_text(encoding="utf-8").splitlines()
    start = next(i for i, line in enumerate(lines) if line.startswith(first))
    end = next(i for i in range(start, len(lines)) if lines[i].strip().startswith(last))
    return "\n".join(lines[start:end + 2])


@pytest.mark.parametrize(("cls", "against"), [("QLearningAgent", "q-learning"),
                                             ("SARSAAgent", "sarsa")])
def test_the_chapters_own_listings_pass_with_the_ties_warning(tmp_path: Path, cls: str,
                                                              against: str) -> None:
    listing = _chapter_listing(f"class {cls}", "self.epsilon = max(self.epsilon_min")
    path = tmp_path / "chapter.py"
    path.write_text("import numpy as np\nfrom typing import Optional\n\n" + listing + "\n")
    code, report = _json(str(path), "--against", against)
    assert code == 0 and report["difference"] is None, report
    assert [p["verdict"] for p in report["select_action"]] == ["ok", "ties-first"]
    assert len(report["warnings"]) == 1 and "FrozenLake" in report["warnings"][0]
    strict = _check(str(path), "--against", against, "--strict")
    assert strict.returncode == 1 and "ties" in strict.stdout


def test_the_chapters_expected_sarsa_update_as_a_class_passes(tmp_path: Path) -> None:
    listing = _chapter_listing("def expected_sarsa_update", "Q[state, action] += alpha")
    path = tmp_path / "chapter_expected.py"
    path.write_text("import numpy as np\n\n" + listing + "\n\n" + '''
class ChapterExpectedSARSA:
    def __init__(self, n_states, n_actions, alpha=0.1, gamma=0.99, epsilon=0.1):
        self.Q = np.zeros((n_states, n_actions))
        self.alpha, self.gamma, self.epsilon, self.n_actions = alpha, gamma, epsilon, n_actions

    def select_action(self, state):
        if np.random.random() < self.epsilon:
            return np.random.randint(self.n_actions)
        return int(np.argmax(self.Q[state]))

    def update(self, state, action, reward, next_state, done):
        expected_sarsa_update(self.Q, state, action, reward, next_state, done, self.alpha,
                              self.gamma, self.epsilon)
''')
    code, report = _json(str(path), "--against", "expected-sarsa")
    assert code == 0 and report["difference"] is None, report
    assert report["select_action"][1]["verdict"] == "ties-first"


# -- each mistake, and its first differing step ------------------------------------------
MISTAKES = {
    "sarsa with a max target": ("sarsa", SARSA_SIG, '''
target = reward if done else reward + self.gamma * np.max(self.Q[next_state])
self.Q[state, action] += self.alpha * (target - self.Q[state, action])'''),
    "q-learning ignoring done": ("q-learning", Q_SIG, '''
target = reward + self.gamma * np.max(self.Q[next_state])
self.Q[state, action] += self.alpha * (target - self.Q[state, action])'''),
    "alpha applied twice": ("q-learning", Q_SIG, '''
target = reward if done else reward + self.gamma * np.max(self.Q[next_state])
self.Q[state, action] += self.alpha * self.alpha * (target - self.Q[state, action])'''),
    "gamma left out": ("q-learning", Q_SIG, '''
target = reward if done else reward + np.max(self.Q[next_state])
self.Q[state, action] += self.alpha * (target - self.Q[state, action])'''),
    "expected sarsa with a uniform expectation": ("expected-sarsa", Q_SIG, '''
expected = np.mean(self.Q[next_state])
target = reward if done else reward + self.gamma * expected
self.Q[state, action] += self.alpha * (target - self.Q[state, action])'''),
}


@pytest.mark.parametrize("mistake", list(MISTAKES))
def test_each_mistake_is_caught_at_its_first_differing_step(tmp_path: Path, mistake: str) -> None:
    against, signature, update = MISTAKES[mistake]
    path = _learner(tmp_path, update, signature)
    env = "frozenlake" if mistake == "q-learning ignoring done" else "cliff"
    code, report = _json(str(path), "--against", against, "--env", env)
    assert code == 1 and not report["ok"]
    diff = report["difference"]
    assert diff is not None and diff["step"] == report["updates_checked"] + 1
    assert diff["ours"] != diff["yours"] and diff["our_update"]
    if mistake == "q-learning ignoring done":  # the first terminal transition
        assert diff["transition"].endswith("done=True")
        assert "terminal" in diff["our_update"][0]
    else:
        assert diff["step"] <= 20  # (these go wrong at once)
    text = _check(str(path), "--against", against, "--env", env).stdout
    assert f"differs at step {diff['step']:,}" in text and "ours: target" in text


def test_double_q_updating_the_table_it_bootstraps_from_is_caught(tmp_path: Path) -> None:
    source = (LEARNERS / "double_q.py").read_text().replace(
        "second[next_state, best]", "first[next_state, best]")
    path = tmp_path / "wrong_double.py"
    path.write_text(source)
    code, report = _json(str(path), "--against", "double-q")
    assert code == 1 and report["difference"]["table"] in ("Q1", "Q2")
    assert "other table" in " ".join(report["difference"]["our_update"])


def test_an_epsilon_greedy_that_never_explores_fails(tmp_path: Path) -> None:
    update = '''
target = reward if done else reward + self.gamma * np.max(self.Q[next_state])
self.Q[state, action] += self.alpha * (target - self.Q[state, action])'''
    path = _learner(tmp_path, update, select="        return int(np.argmax(self.Q[state]))")
    code, report = _json(str(path), "--against", "q-learning")
    assert code == 1 and report["difference"] is None  # its updates are right
    assert "never explores" in report["select_action"][0]["verdict"]
    wrong_rate = RANDOM_TIES.replace("< self.epsilon", "< 3 * self.epsilon")
    path = _learner(tmp_path, update, select=wrong_rate, name="rate.py")
    code, report = _json(str(path), "--against", "q-learning")
    assert code == 1 and "chose" in report["select_action"][0]["verdict"]


# -- files that cannot be used: one clear message, exit 2 --------------------------------
BAD_FILES = {
    "syntax": ("import numpy as np\nclass A:\n    def f(self:\n        pass\n",
               r"bad\.py:3:\d+: syntax error"),
    "no class": ("x = 1\n", "no class in it"),
    "two classes": (TABULAR.format(select=ARGMAX, signature=Q_SIG, update="        pass")
                    + "\n\nclass Other(Agent):\n    pass\n", "2 agent classes"),
    "no update": ("class A:\n    def select_action(self, s):\n        return 0\n",
                  "no class with select_action and update"),
    "wrong Q shape": (TABULAR.format(select=ARGMAX, signature=Q_SIG, update="        pass")
                      .replace("np.zeros((n_states, n_actions))", "np.zeros((n_actions, n_states))"),
                      r"self\.Q has shape \(4, 48\); the env needs \(48, 4\)"),
    "raises": (TABULAR.format(select=ARGMAX, signature=Q_SIG,
                              update="        raise ValueError('not yet')"),
               "update raised an error"),
    "bad action": (TABULAR.format(select="        return 'up'", signature=Q_SIG,
                                  update="        pass"),
                   r"select_action\(0\) returned 'up', not an action"),
    "nan": (TABULAR.format(select=ARGMAX, signature=Q_SIG,
                           update="        self.Q[state, action] = float('nan')"),
            r"self\.Q holds nan at \(36, \d\) \(after update at step 1\)"),
}


@pytest.mark.parametrize("case", list(BAD_FILES))
def test_a_file_that_cannot_be_used_is_one_message_and_exit_2(tmp_path: Path, case: str) -> None:
    text, pattern = BAD_FILES[case]
    path = tmp_path / "bad.py"
    path.write_text(text)
    out = _check(str(path), "--against", "q-learning", cwd=tmp_path)
    assert out.returncode == 2 and out.stdout == "", out
    assert re.search(pattern, out.stderr), out.stderr
    assert out.stderr.startswith("tabrl-tui check: error: ")
    if case == "raises":  # the learner's own traceback lines, and none of ours
        assert "raise ValueError('not yet')" in out.stderr and "ValueError: not yet" in out.stderr
        assert "tui/" not in out.stderr and "Traceback" not in out.stderr
    else:
        assert len(out.stderr.strip().splitlines()) == 1


def test_missing_files_and_classes_and_styles(tmp_path: Path) -> None:
    out = _check(str(tmp_path / "nope.py"), "--against", "sarsa")
    assert out.returncode == 2 and "nope.py: no such file" in out.stderr
    path = _learner(tmp_path, "pass")
    out = _check(f"{path}:Missing", "--against", "q-learning")
    assert out.returncode == 2 and "no class Missing in it (classes: Agent)" in out.stderr
    out = _check(str(path), "--against", "sarsa")  # a Q-learning-style update for SARSA
    assert out.returncode == 2 and "sarsa's update takes (state, action, reward, next_state, " \
        "next_action, done)" in out.stderr


# -- new-agent ---------------------------------------------------------------------------
@pytest.mark.parametrize("algorithm", list(BY_NAME))
def test_new_agent_writes_a_start_with_no_solution_that_check_reads(tmp_path: Path,
                                                                    algorithm: str) -> None:
    out = subprocess.run([sys.executable, "-m", "tui", "new-agent", algorithm],
                         capture_output=True, text=True, timeout=60)
    assert out.returncode == 0 and out.stderr == ""
    path = tmp_path / "my_agent.py"
    path.write_text(out.stdout)
    assert "def update(self, " in out.stdout and "NotImplementedError" in out.stdout
    assert "+= self.alpha" not in out.stdout  # the update is the learner's to write
    entry = BY_NAME[algorithm]
    # what it keeps, and the settings it takes, as its entry says
    for param in entry.params:
        field = PARAMS[param].field
        assert f"{field}={PARAMS[param].default!r}" in out.stdout and f"self.{field} = " in out.stdout
    assert ("self.E = np.zeros" in out.stdout) == entry.traces
    assert ("self.pick = " in out.stdout) == entry.model
    assert ("self.queue = np.zeros" in out.stdout) == entry.queue
    assert ("self.Q1 = " in out.stdout) == entry.double
    result = _check(str(path), "--against", algorithm)
    # the class loads, its signature fits the algorithm; the unwritten update says so
    assert result.returncode == 2 and "NotImplementedError" in result.stderr, result.stderr


# -- every algorithm of the table --------------------------------------------------------
@pytest.mark.parametrize(("target", "against", "env", "extra"), [
    ("traces.py:SarsaLambda", "sarsa-lambda", "frozenlake", ("--trace", "accumulating")),
    ("traces.py:SarsaLambda", "sarsa-lambda", "maxbias", ()),
    ("traces.py:QLambda", "q-lambda", "cliff", ("--lambda", "0.8")),
    ("traces.py:TrueOnline", "true-online-sarsa", "frozenlake", ()),
    ("planning.py:DynaQ", "dyna-q", "cliff", ("--planning-steps", "10")),
    ("planning.py:DynaQPlus", "dyna-q-plus", "dyna-maze", ("--kappa", "0.01")),
    ("planning.py:PrioritizedSweeping", "prioritized-sweeping", "cliff", ()),
    ("returns.py:TreeBackup", "tree-backup", "cliff", ("--n", "4")),
    ("returns.py:QSigma", "q-sigma", "frozenlake", ("--sigma", "0.3")),
])
def test_every_algorithm_is_checked_step_by_step(target: str, against: str, env: str,
                                                 extra: tuple[str, ...]) -> None:
    code, report = _json(str(LEARNERS / target), "--against", against, "--env", env,
                         "--steps", "3000", *extra)
    assert code == 0 and report["ok"] and report["difference"] is None, report
    assert report["updates_checked"] == 3000 and report["episodes"] >= 1
    text = _check(str(LEARNERS / target), "--against", against, "--env", env, *extra).stdout
    head = text.splitlines()[0]
    for param in BY_NAME[against].params:  # the settings checked with, in the first line
        assert f", {param} " in head, head


def _edited(tmp_path: Path, file: str, old: str, new: str) -> Path:
    source = (LEARNERS / file).read_text()
    assert old in source
    path = tmp_path / f"wrong_{file}"
    path.write_text(source.replace(old, new))
    return path


def test_traces_left_at_the_episodes_end_are_caught_there(tmp_path: Path) -> None:
    path = _edited(tmp_path, "traces.py", "self.E *= 0.0 if done else self.gamma * self.lam",
                   "self.E *= self.gamma * self.lam")
    code, report = _json(f"{path}:SarsaLambda", "--against", "sarsa-lambda", "--env",
                         "frozenlake")
    diff = report["difference"]
    assert code == 1 and diff["table"] == "E" and diff["transition"].endswith("done=True")
    assert diff["ours"] == 0.0 and diff["yours"] > 0.0


def test_watkins_asking_greedy_after_the_update_is_caught(tmp_path: Path) -> None:
    path = _edited(tmp_path, "traces.py",
                   "        greedy = not done and self.Q[next_state, next_action] == best"
                   "  # (before the update)\n",
                   "")
    path.write_text(path.read_text().replace(
        "        self.E *= self.gamma * self.lam if greedy else 0.0",
        "        greedy = not done and self.Q[next_state, next_action] == self.Q[next_state].max()\n"
        "        self.E *= self.gamma * self.lam if greedy else 0.0"))
    code, report = _json(f"{path}:QLambda", "--against", "q-lambda", "--env", "cliff")
    assert code == 1 and report["difference"]["table"] == "E"


def test_a_model_that_lists_a_pair_twice_is_caught_at_its_draw(tmp_path: Path) -> None:
    path = _edited(tmp_path, "planning.py", "            else:\n                self.pairs.append((s, a))",
                   "            else:\n                self.pairs.append((s, a))\n"
                   "        else:\n            self.pairs.append((s, a))")
    code, report = _json(f"{path}:DynaQ", "--against", "dyna-q", "--env", "cliff")
    diff = report["difference"]
    assert code == 1 and diff["table"] == "planning"
    assert "pairs to draw from" in diff["message"] and "ours lists" in diff["message"]
    text = _check(f"{path}:DynaQ", "--against", "dyna-q", "--env", "cliff").stdout
    assert "your model lists" in text


def test_planning_on_the_wrong_target_is_caught_with_our_planning_updates(tmp_path: Path) -> None:
    path = _edited(tmp_path, "planning.py", "            self._q_update(s, a, r, s2, end)\n\n\nclass",
                   "            self._q_update(s, a, r, s2, False)\n\n\nclass")
    code, report = _json(f"{path}:DynaQ", "--against", "dyna-q", "--env", "cliff")
    diff = report["difference"]
    assert code == 1 and diff["table"] == "Q"
    assert any("target" in line for line in diff["our_update"])


def test_a_queue_without_its_threshold_is_caught(tmp_path: Path) -> None:
    path = _edited(tmp_path, "planning.py", "if priority > self.theta and priority",
                   "if priority")
    code, report = _json(f"{path}:PrioritizedSweeping", "--against", "prioritized-sweeping",
                         "--env", "dyna-maze", "--theta", "0.5")
    assert code == 1 and report["difference"]["table"] == "queue"


def test_a_tree_backup_on_the_behaviour_policy_is_caught(tmp_path: Path) -> None:
    path = _edited(tmp_path, "returns.py", "p = self._greedy(s)", "p = self._pi(s)")
    code, report = _json(f"{path}:TreeBackup", "--against", "tree-backup", "--env", "cliff")
    assert code == 1 and report["difference"]["table"] == "Q"


@pytest.mark.parametrize(("args", "message"), [
    (("--against", "q-learning", "--steps", "0"), "--steps must be in [1, 1e+07], got 0"),
    (("--against", "q-learning", "--alpha", "2"), "--alpha must be in [1e-12, 1], got 2"),
    (("--against", "q-learning", "--gamma", "x"), "--gamma must be a number in [0, 1], got 'x'"),
    (("--against", "dyna-z",), "argument --against: unknown agent 'dyna-z'"),
    (("--against", "sarsa-lambda", "--lambda", "2"), "--lambda must be in [0, 1], got 2"),
    (("--against", "sarsa", "--env", "nope"), "--env: unknown env 'nope'"),
    (("--against", "sarsa", "--env", "map:nope.toml"), "--env: nope.toml: no such map file"),
    ((), "the following arguments are required: --against"),
])
def test_bad_check_options_are_one_line_exit_2(args: tuple[str, ...], message: str) -> None:
    out = _check(str(LEARNERS / "nstep.py"), *args)
    assert out.returncode == 2 and out.stdout == ""
    lines = out.stderr.strip().splitlines()
    assert len(lines) == 1 and message in lines[0], out.stderr


def test_new_agent_refuses_an_algorithm_it_does_not_know() -> None:
    out = subprocess.run([sys.executable, "-m", "tui", "new-agent", "dyna-z"],
                         capture_output=True, text=True, timeout=60)
    assert out.returncode == 2 and out.stdout == "" and "unknown agent 'dyna-z'" in out.stderr
