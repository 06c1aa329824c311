"""A learner's own agent beside ours: ``--agent file:PATH`` in train, scenario files and the
app (read from the screen), its failures, and that a served page cannot name a file."""

from __future__ import annotations

import asyncio
import json
import subprocess
import sys
from pathlib import Path

import pytest

from tests.test_check import ARGMAX, SARSA_SIG, TABULAR

LEARNERS = Path(__file__).with_name("learners")

SARSA_UPDATE = '''        target = reward if done else reward + self.gamma * self.Q[next_state, next_action]
        self.Q[state, action] += self.alpha * (target - self.Q[state, action])'''
MAX_UPDATE = '''        target = reward if done else reward + self.gamma * np.max(self.Q[next_state])
        self.Q[state, action] += self.alpha * (target - self.Q[state, action])'''


def _write(folder: Path, name: str, update: str, select: str = ARGMAX) -> Path:
    path = folder / name
    path.write_text(TABULAR.format(select=select, signature=SARSA_SIG, update=update))
    return path


def _tui(*args: str, cwd: Path) -> subprocess.CompletedProcess[str]:
    return subprocess.run([sys.executable, "-m", "tui", *args], capture_output=True, text=True,
                          timeout=300, cwd=cwd)


def test_train_runs_a_learners_class_beside_ours_and_says_it_is_uncompiled(tmp_path: Path) -> None:
    mine = _write(tmp_path, "mine.py", SARSA_UPDATE)
    out = _tui("train", "--agent", f"file:{mine}", "--agent", "sarsa", "--runs", "4",
               "--episodes", "60", "--json", cwd=tmp_path)
    assert out.returncode == 0, out.stderr
    assert "Agent (yours) runs in Python, uncompiled" in out.stderr
    rows = {row["label"]: row for row in json.loads(out.stdout)["results"]}
    assert set(rows) == {"Agent (yours)", "SARSA"}
    ours, theirs = rows["SARSA"]["mean_return_last_100"], rows["Agent (yours)"]["mean_return_last_100"]
    assert -150 < theirs < -15 and abs(theirs - ours) < 40  # the same algorithm, learning
    again = _tui("train", "--agent", f"file:{mine}", "--runs", "4", "--episodes", "60",
                 "--json", cwd=tmp_path)
    first = json.loads(out.stdout)["results"][0]
    assert json.loads(again.stdout)["results"][0]["returns_mean"] == first["returns_mean"]


def test_a_scenario_names_the_file_beside_it(tmp_path: Path) -> None:
    _write(tmp_path, "mine.py", SARSA_UPDATE)
    scenario = tmp_path / "lab.toml"
    scenario.write_text('env = "cliff"\nepisodes = 20\nruns = 2\n[[agent]]\nfile = "mine.py:Agent"\n'
                        'alpha = 0.2\n[[agent]]\nalgorithm = "sarsa"\n')
    out = _tui("train", "--scenario", str(scenario), "--json", cwd=Path("/"))
    assert out.returncode == 0, out.stderr
    labels = [row["label"] for row in json.loads(out.stdout)["results"]]
    assert labels == ["Agent (yours) · alpha=0.2", "SARSA"]
    scenario.write_text('[[agent]]\nfile = "mine.py"\nalgorithm = "sarsa"\n')
    out = _tui("train", "--scenario", str(scenario), cwd=tmp_path)
    assert out.returncode == 2 and "give algorithm or file, not both" in out.stderr


BAD = {
    "missing": (None, "no such file"),
    "syntax": ("class A(:\n", "syntax error"),
    "two classes": (TABULAR.format(select=ARGMAX, signature=SARSA_SIG, update="        pass")
                    + "\nclass B(Agent):\n    pass\n", "2 agent classes"),
    "no select_action": ("class A:\n    def update(self, s, a, r, s2, done):\n        pass\n",
                         "no class with select_action and update"),
    "wrong Q shape": (TABULAR.format(select=ARGMAX, signature=SARSA_SIG, update="        pass")
                      .replace("(n_states, n_actions)", "(2, 2)"), "has shape (2, 2)"),
    "raises": (TABULAR.format(select=ARGMAX, signature=SARSA_SIG,
                              update="        raise KeyError('oops')"), "update raised an error"),
    "not an action": (TABULAR.format(select="        return 7.5", signature=SARSA_SIG,
                                     update="        pass"), "returned 7.5, not an action"),
    "nan": (TABULAR.format(select=ARGMAX, signature=SARSA_SIG,
                           update="        self.Q[state, action] = float('inf')"), "holds inf"),
}


#: what goes wrong only once the class runs: in the app it stops that agent (tested below)
RUNNING = ("raises", "not an action", "nan")


@pytest.mark.parametrize(("case", "command"), [(c, "train") for c in BAD]
                         + [(c, "app") for c in BAD if c not in RUNNING])
def test_a_file_that_cannot_be_used_stops_train_and_the_app_with_one_message(
        tmp_path: Path, case: str, command: str) -> None:
    text, message = BAD[case]
    path = tmp_path / "bad.py"
    if text is not None:
        path.write_text(text)
    args = ["train", "--runs", "1", "--episodes", "2"] if command == "train" else ["--paused"]
    out = _tui(*args, "--agent", f"file:{path}", cwd=tmp_path)
    assert out.returncode == 2 and out.stdout == "", (out.stdout, out.stderr)
    assert message in out.stderr and "Traceback" not in out.stderr, out.stderr
    assert "tui/" not in out.stderr
    assert not list(tmp_path.glob("*.csv"))


def _app(tmp_path: Path, *specs: str):  # type: ignore[no-untyped-def]
    from tui.lab.config import AgentSpec, ExperimentConfig
    from tui.lab.simulation import Simulation
    from tui.ui.app import TabrlApp

    agents = tuple(AgentSpec("file", file=s[5:]) if s.startswith("file:") else AgentSpec(s)
                   for s in specs)
    config = ExperimentConfig(env="cliff", agents=agents, seed=0)
    return TabrlApp(Simulation(config), paused=True, show_rates=False)


def test_the_app_marks_where_a_learners_table_parts_from_ours(tmp_path: Path) -> None:
    right = _write(tmp_path, "right.py", SARSA_UPDATE)
    wrong = _write(tmp_path, "wrong.py", MAX_UPDATE)

    async def run() -> tuple[str, str, object, object]:
        app = _app(tmp_path, f"file:{right}", "sarsa", f"file:{wrong}")
        async with app.run_test(size=(120, 40)) as pilot:
            for _ in range(4):  # four episodes, each to its end
                await pilot.press("e")
                await pilot.pause(0.3)
            await pilot.press("n")
            await pilot.pause()
            screen = app.export_screenshot()
            lanes = app.screen.simulation.lanes  # type: ignore[attr-defined]
            await pilot.press("tab", "tab")  # the wrong one's inspector
            await pilot.pause()
            inspector = app.export_screenshot()
            return screen, inspector, lanes[0].agent.differs, lanes[2].agent.differs

    screen, inspector, right_differs, wrong_differs = asyncio.run(run())
    assert right_differs is None and wrong_differs is not None
    step = wrong_differs[0]
    assert "✓&#160;as&#160;SARSA&#160;so&#160;far" in screen
    assert f"✗&#160;differs&#160;from&#160;SARSA&#160;at&#160;step&#160;{step}" in screen
    assert "differs&#160;" in inspector and "ours" in inspector and "yours" in inspector


def test_an_error_in_a_learners_code_stops_that_agent_and_the_others_run_on(tmp_path: Path) -> None:
    update = "        self.calls = getattr(self, 'calls', 0) + 1\n" \
             "        if self.calls > 5:\n            raise ValueError('my mistake')"
    broken = _write(tmp_path, "broken.py", update)

    async def run() -> tuple[str, int, int, str | None]:
        app = _app(tmp_path, f"file:{broken}", "q-learning")
        async with app.run_test(size=(120, 40)) as pilot:
            for _ in range(12):
                await pilot.press("n")
            await pilot.pause()
            lanes = app.screen.simulation.lanes  # type: ignore[attr-defined]
            return app.export_screenshot(), lanes[0].total_steps, lanes[1].total_steps, \
                lanes[0].failed

    screen, mine, ours, failed = asyncio.run(run())
    assert failed is not None and "ValueError: my mistake" in failed
    assert "broken.py" in failed and "tui/" not in failed
    assert mine == 5 and ours == 12  # stopped at its error; ours stepped on
    assert "stopped" in screen and "my&#160;mistake" in screen


def test_nothing_a_browser_sends_names_a_file() -> None:
    # the served app's forms: the algorithm select lists the built-in agents, and "file"
    # only on the lane the person at the machine started with a file
    from tui.lab.config import AgentSettings, ResolvedAgent
    from tui.ui.screens.agent_settings import AgentSettingsScreen

    plain = ResolvedAgent("sarsa", "SARSA", "cliff", {}, AgentSettings())

    async def run() -> list[str]:
        from tui.ui.app import TabrlApp

        app = _app(Path("."), "sarsa")
        assert isinstance(app, TabrlApp)
        async with app.run_test(size=(120, 40)) as pilot:
            screen = AgentSettingsScreen(plain, adding=True)
            await app.push_screen(screen)
            await pilot.pause()
            from textual.widgets import Select

            select = screen.query_one("#field-algorithm", Select)
            return [str(value) for _, value in select._options]  # type: ignore[attr-defined]

    values = asyncio.run(run())
    assert "file" not in values and "sarsa" in values
    # and serve passes only its own command line's file, made absolute
    from tui.cli.serve import _absolute_file

    assert _absolute_file("file:mine.py:Agent,alpha=0.2") == \
        f"file:{Path('mine.py').resolve()}:Agent,alpha=0.2"
    assert _absolute_file("--agent=file:x.py") == f"--agent=file:{Path('x.py').resolve()}"
    assert _absolute_file("sarsa") == "sarsa"


def test_a_settings_change_keeps_what_it_learned_and_compares_from_there() -> None:
    import dataclasses

    from tui.lab.config import AgentSpec, ExperimentConfig
    from tui.lab.simulation import Simulation

    config = ExperimentConfig(env="cliff", agents=(
        AgentSpec("file", file=str(LEARNERS / "nstep.py")), AgentSpec("n-step-sarsa")), seed=0)
    sim = Simulation(config)
    sim.fast_forward(2)  # (in Python: the learner's class, two episodes)
    sim.step(7)
    lane = sim.lanes[0]
    learned = lane.agent.Q.copy()
    assert learned.min() < 0 and lane.agent.differs is None
    spec = dataclasses.replace(lane.spec, settings=dataclasses.replace(lane.spec.settings,
                                                                       alpha=0.2))
    sim.change_agent(0, spec)
    lane = sim.lanes[0]
    assert lane.label == "NStepSARSA (yours)" and float(lane.agent.alpha) == 0.2
    import numpy as np

    np.testing.assert_array_equal(lane.agent.Q, learned)  # its table, into a new object
    np.testing.assert_array_equal(lane.agent.learner.agent.Q, learned)
    assert lane.agent.learner.agent.alpha == 0.2  # handed to the class
    sim.step(40)
    assert lane.agent.differs is None  # compared from its table, not from zeros
