"""A learner's own step: ``tabrl-tui new-step ALGORITHM`` writes the lab's step as a file,
``--agent step:FILE`` runs it, as Python (the app, step by step) and compiled (the engine).

The file written for an algorithm, unedited, is that algorithm to the last bit, both ways;
an edited one runs its edit both ways alike; a file that cannot be used, or a step numba
cannot compile, is one line naming the file (and the line), exit 2; a lab file naming a
step is refused. (Speed, half of the built-in's at least: ``benchmarks/bench_step.py``.)"""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

import agents
import envs
from agents.algorithms import BY_NAME
from agents.batch import run_batch
from tui.cli.new_step import template
from tui.lab.own_step import load_step
from tui.lab.sandbox import LearnerError

SETTINGS = dict(alpha=0.5, gamma=0.95, epsilon=0.1)
#: where each algorithm's episodes end within a few hundred steps
WORLD = {"prioritized-sweeping": "dyna-maze", "dyna-q-plus": "dyna-maze",
         "dyna-q": "dyna-maze", "double-q": "maxbias"}


def _written(tmp_path: Path, algorithm: str, edit: tuple[str, str] | None = None) -> str:
    text = template(algorithm)
    if edit is not None:
        assert edit[0] in text
        text = text.replace(*edit)
    path = tmp_path / f"{algorithm.replace('-', '_')}_step.py"
    path.write_text(text)
    return str(path)


def _cli(*args: str, cwd: Path | None = None) -> subprocess.CompletedProcess[str]:
    return subprocess.run([sys.executable, "-m", "tui", *args], capture_output=True, text=True,
                          timeout=600, cwd=cwd)


@pytest.mark.parametrize("algorithm", list(BY_NAME))
def test_the_written_step_is_the_algorithm_as_python_to_the_bit(tmp_path: Path,
                                                                algorithm: str) -> None:
    step = load_step(_written(tmp_path, algorithm))
    assert step.based_on == algorithm and step.name == "step"
    env = envs.make(WORLD.get(algorithm, "cliff"))
    n_s, n_a = env.observation_space.n, env.action_space.n
    ours = agents.make_agent(algorithm, n_s, n_a, **SETTINGS)
    theirs = agents.make_agent(step.entry, n_s, n_a, **SETTINGS)
    a = agents.train(env, ours, 30, seed=4, max_steps=2000)
    b = agents.train(envs.make(WORLD.get(algorithm, "cliff")), theirs, 30, seed=4,
                     max_steps=2000)
    np.testing.assert_array_equal(a.returns, b.returns)
    np.testing.assert_array_equal(ours.Q, theirs.Q)


@pytest.mark.parametrize("algorithm", ["q-learning", "sarsa-lambda", "prioritized-sweeping"])
def test_the_written_step_compiled_is_the_built_in_kernel_to_the_bit(tmp_path: Path,
                                                                     algorithm: str) -> None:
    step = load_step(_written(tmp_path, algorithm))
    model = envs.transition_model(envs.make(WORLD.get(algorithm, "cliff")))
    ours = run_batch(model, algorithm, runs=6, episodes=40, seed=3, return_q=True,
                   **SETTINGS)
    mine = agents.make_agent(step.entry, model.n_states, model.n_actions, **SETTINGS)
    theirs = run_batch(model, mine, runs=6, episodes=40, seed=3, return_q=True)
    np.testing.assert_array_equal(ours.returns, theirs.returns)
    np.testing.assert_array_equal(ours.q, theirs.q)


def test_an_edited_step_runs_its_edit_alike_compiled_and_as_python(tmp_path: Path) -> None:
    # SARSA with its reward doubled: a different algorithm, the same in both places
    step = load_step(_written(tmp_path, "sarsa", ("    sarsa_update(ctx, s, a, r, s2, a2, False)",
                                                  "    sarsa_update(ctx, s, a, 2.0 * r, s2, a2, False)")))
    model = envs.transition_model(envs.make("cliff"))
    compiled = run_batch(model, agents.make_agent(step.entry, 48, 4, **SETTINGS), runs=1,
                         episodes=30, seed=[5, 0], return_q=True)
    sarsa = run_batch(model, "sarsa", runs=1, episodes=30, seed=[5, 0], return_q=True,
                      **SETTINGS)
    assert not np.array_equal(compiled.q, sarsa.q)
    from agents.batch import run_seed

    python = agents.make_agent(step.entry, 48, 4, **SETTINGS)
    agents.train(envs.make("cliff"), python, 30, seed=run_seed([5, 0], 0))
    np.testing.assert_array_equal(compiled.q[0], python.Q)


def test_train_runs_the_written_step_with_the_built_in_numbers(tmp_path: Path) -> None:
    path = _written(tmp_path, "q-learning")
    args = ("train", "--runs", "5", "--episodes", "60", "--json")
    mine = _cli(*args, "--agent", f"step:{path}")
    ours = _cli(*args, "--agent", "q-learning")
    assert mine.returncode == 0, mine.stderr
    a, b = json.loads(mine.stdout)["results"][0], json.loads(ours.stdout)["results"][0]
    assert a["label"] == "q_learning_step.py (your step)"
    assert a["returns_mean"] == b["returns_mean"] and a["start_value"] == b["start_value"]
    assert "compiling the engine for q_learning_step.py (your step)" in mine.stderr


def test_a_step_numba_cannot_compile_is_one_line_with_its_file_and_line(tmp_path: Path) -> None:
    path = _written(tmp_path, "q-learning", (
        "    best, ties, choice = q_learning_update(ctx, s, a, r, s2, term)\n",
        "    best, ties, choice = q_learning_update(ctx, s, a, r, s2, term)\n"
        "    best = best + \"1\"\n"))  # (a number and a string: numba types neither way)
    line = Path(path).read_text().splitlines().index('    best = best + "1"') + 1
    out = _cli("train", "--agent", f"step:{path}", "--runs", "2", "--episodes", "3")
    assert out.returncode == 2 and out.stdout == ""
    error = [x for x in out.stderr.splitlines() if "error" in x]
    assert len(error) == 1 and "Traceback" not in out.stderr
    assert f"{path}:{line}: the engine cannot compile this step" in error[0]


@pytest.mark.parametrize(("source", "message"), [
    ("def step(ctx, s, a, r, s2, term, trunc):\n    return -1\n", "no BASED_ON"),
    ("BASED_ON = 'q-lurning'\ndef step(ctx, s, a, r, s2, term, trunc):\n    return -1\n",
     "BASED_ON: unknown agent 'q-lurning'"),
    ("BASED_ON = 'sarsa'\ndef step(ctx, s):\n    return -1\n",
     ":2: step takes (ctx, s); a step takes (ctx, s, a, r, s2, term, trunc)"),
    ("BASED_ON = 'sarsa'\ndef other(ctx, s, a, r, s2, term, trunc):\n    return -1\n",
     "no function step in it (functions: other)"),
    ("BASED_ON = 'sarsa'\nimport sys\nsys.exit(3)\n", "running the file called sys.exit(3)"),
    ("BASED_ON = 'sarsa'\ndef step(ctx, s, a, r, s2, term, trunc)\n", "syntax error"),
])
def test_a_step_file_that_cannot_be_used_is_one_line_exit_2(tmp_path: Path, source: str,
                                                             message: str) -> None:
    path = tmp_path / "mine.py"
    path.write_text(source)
    with pytest.raises(LearnerError, match="mine.py"):
        load_step(str(path))
    out = _cli("train", "--agent", f"step:{path}", "--runs", "2", "--episodes", "3")
    assert out.returncode == 2 and out.stdout == "", out.stderr
    lines = out.stderr.strip().splitlines()
    assert message in lines[0], out.stderr
    # one line; where the file's own code raised, its own traceback lines and none of ours
    assert len(lines) == 1 or all("mine.py" in x or not x.startswith("  File") for x in lines)
    assert "site-packages" not in out.stderr and "/tui/" not in out.stderr


def test_settings_the_based_on_algorithm_does_not_take_are_refused(tmp_path: Path) -> None:
    path = _written(tmp_path, "q-learning")
    out = _cli("train", "--agent", f"step:{path},lambda=0.5", "--runs", "2")
    assert out.returncode == 2 and "q-learning does not take it" in out.stderr


def test_a_lab_file_or_a_loaded_scenario_naming_a_step_is_refused(tmp_path: Path) -> None:
    from tui.lab.scenario import UntrustedFile, from_mapping

    table = {"agent": [{"step": str(tmp_path / "mine.py")}]}
    with pytest.raises(UntrustedFile, match=r"open it with --agent step:"):
        from_mapping(table, "lab.npz: its scenario", trusted=False)
    # the person's own scenario may name one: it runs, as on the command line
    path = _written(tmp_path, "sarsa")
    draft = from_mapping({"agent": [{"step": path, "alpha": 0.2}]}, "mine.toml")
    assert draft.agents[0].step == path and draft.agents[0].algorithm == "sarsa"


def test_new_step_names_only_what_it_uses_and_refuses_an_unknown_algorithm() -> None:
    out = _cli("new-step", "dyna-q")
    assert out.returncode == 0 and 'BASED_ON = "dyna-q"' in out.stdout
    assert "def q_learning_update(" in out.stdout and "def step(ctx" in out.stdout
    assert "recall," in out.stdout and "sweep," not in out.stdout
    # the primitives' long calls by keyword, as they read
    assert "update(ctx, ONLY, ps, pa, reward=pr, discount=" in out.stdout
    bad = _cli("new-step", "dyna-z")
    assert bad.returncode == 2 and bad.stdout == "" and "unknown agent 'dyna-z'" in bad.stderr
