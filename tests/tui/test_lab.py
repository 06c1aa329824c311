"""The live lab in the app: settings changed while it learns, agents added and removed,
the lab saved and resumed, exports, the command palette, pi(a|s) in the inspector."""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
from textual.widgets import Input, Static

from tests.tui.helpers import advance, make_app
from tui.lab import labfile
from tui.ui.app import TabrlApp
from tui.ui.commands import lab_commands
from tui.ui.screens.agent_settings import AgentSettingsScreen, ConfirmScreen
from tui.ui.widgets.curves import LearningCurves
from tui.ui.widgets.inspector import Inspector
from tui.ui.widgets.panel import AgentPanel

SIZE = (120, 40)


async def _type(pilot, field: str, text: str) -> None:  # type: ignore[no-untyped-def]
    widget = pilot.app.screen.query_one(f"#field-{field}", Input)
    widget.focus()
    await pilot.pause()
    widget.value = text
    await pilot.pause()


async def test_settings_refuse_a_bad_value_in_place_and_apply_a_good_one() -> None:
    app = make_app()
    async with app.run_test(size=SIZE) as pilot:
        advance(app, episodes=30, steps=3)
        q = app.simulation.lanes[0].agent.Q.copy()
        await pilot.press("s")
        assert isinstance(app.screen, AgentSettingsScreen)
        await _type(pilot, "alpha", "2")
        note = str(app.screen.query_one("#note-alpha", Static).render())
        assert "must be in (0, 1] or 'adaptive', got 2.0" in note
        await pilot.press("enter")  # refused: nothing applied, the dialog stays
        assert isinstance(app.screen, AgentSettingsScreen)
        assert "not applied: alpha must be in (0, 1]" in str(
            app.screen.query_one("#problem", Static).render())
        assert app.simulation.lanes[0].agent.alpha == 0.5
        await pilot.press("n")  # typing into the form steps nothing
        assert app.simulation.lanes[0].total_steps == advance_steps(app, 0)
        await _type(pilot, "alpha", "0.1")
        await _type(pilot, "epsilon", "0.05")
        await pilot.press("enter")
        assert not isinstance(app.screen, AgentSettingsScreen)
        lane = app.simulation.lanes[0]
        assert lane.agent.alpha == 0.1 and lane.agent.epsilon == 0.05
        np.testing.assert_array_equal(lane.agent.Q, q)  # what it learned is kept
        assert lane.markers == [(30, "α 0.1, ε 0.05")]
        assert "α 0.10" in str(app.query_one("#panel-0", AgentPanel).border_title)
        await pilot.press("n")
        assert lane.last_update is not None and lane.last_update.alpha == 0.1
        assert app.simulation.config.agents[0].overrides["alpha"] == 0.1


def advance_steps(app: TabrlApp, index: int) -> int:
    return app.simulation.lanes[index].total_steps


async def test_escape_cancels_and_restart_gives_fresh_tables() -> None:
    app = make_app()
    async with app.run_test(size=SIZE) as pilot:
        advance(app, episodes=20)
        await pilot.press("s")
        await _type(pilot, "gamma", "0.9")
        await pilot.press("escape")
        assert app.simulation.lanes[0].agent.gamma == 1.0
        await pilot.press("s")
        await _type(pilot, "gamma", "0.9")
        await pilot.click("#restart")
        await pilot.pause()
        lane = app.simulation.lanes[0]
        assert lane.agent.gamma == 0.9 and lane.episode == 0 and not lane.agent.Q.any()
        assert app.simulation.lanes[1].episode == 20  # the other agent goes on


async def test_agents_added_up_to_four_and_removed_after_asking() -> None:
    app = make_app()
    async with app.run_test(size=SIZE) as pilot:
        for expected in (3, 4):
            await pilot.press("a")
            await _type(pilot, "label", f"agent {expected}")
            await pilot.press("enter")
            await pilot.pause()
            assert len(app.query(AgentPanel)) == expected
        assert [lane.label for lane in app.simulation.lanes][2:] == ["agent 3", "agent 4"]
        assert app.lab.focused_lane == 3
        await pilot.press("a")  # a fifth: refused with a message
        assert not isinstance(app.screen, AgentSettingsScreen)
        assert len(app.simulation.lanes) == 4
        await pilot.press("n", "x")
        assert isinstance(app.screen, ConfirmScreen)
        await pilot.press("n")  # no: nothing removed
        assert len(app.simulation.lanes) == 4
        await pilot.press("x", "y")
        await pilot.pause()
        assert len(app.simulation.lanes) == 3 and len(app.query(AgentPanel)) == 3
        assert app.lab.focused_lane == 2
        await pilot.press("n")
        assert [lane.total_steps for lane in app.simulation.lanes] == [2, 2, 2]


async def test_ctrl_s_saves_a_lab_that_resumes_exactly(tmp_path: Path) -> None:
    app = make_app(agents=("double-q", "n-step-sarsa"))
    app.folder = tmp_path
    async with app.run_test(size=SIZE) as pilot:
        advance(app, episodes=10, steps=7)
        await pilot.press("v", "ctrl+s")
        files = list(tmp_path.glob("lab-*.npz"))
        assert len(files) == 1
        resumed, state = labfile.load(files[0])
        assert state["view"] == "q" and state["speed"] == 20
        app.simulation.step(100)
        resumed.step(100)
        for a, b in zip(app.simulation.lanes, resumed.lanes, strict=True):
            for name, table in a.agent.tables().items():
                np.testing.assert_array_equal(table, b.agent.tables()[name])


async def test_two_saves_in_one_second_keep_both_files(tmp_path: Path) -> None:
    app = make_app()
    app.folder = tmp_path
    async with app.run_test(size=SIZE) as pilot:
        await pilot.press("ctrl+s")
        advance(app, steps=3)
        await pilot.press("ctrl+s", "c", "c")
        await pilot.pause()
    labs = sorted(tmp_path.glob("lab-*.npz"))
    assert len(labs) == 2 and len(list(tmp_path.glob("lab-*-curves.csv"))) == 2
    (first, _), (second, _) = labfile.load(labs[0]), labfile.load(labs[1])
    assert {first.lanes[0].total_steps, second.lanes[0].total_steps} == {0, 3}


async def test_a_loaded_lab_shows_the_same_screen(tmp_path: Path) -> None:
    app = make_app()
    app.folder = tmp_path
    async with app.run_test(size=SIZE) as pilot:
        advance(app, episodes=5, steps=4)
        await pilot.press("ctrl+s")
        before = str(app.query_one(Inspector).render())
        path = next(tmp_path.glob("lab-*.npz"))
    simulation, state = labfile.load(path)
    again = TabrlApp(simulation, paused=True, show_rates=False, view=state["view"])
    async with again.run_test(size=SIZE) as pilot:
        await pilot.pause()
        assert str(again.query_one(Inspector).render()) == before


async def test_exports_write_csv_and_svg(tmp_path: Path) -> None:
    app = make_app()
    app.folder = tmp_path
    async with app.run_test(size=SIZE, notifications=True) as pilot:  # (toasts shown)
        advance(app, episodes=12)
        await pilot.press("c")
        await pilot.pause(0.3)
        assert "wrote" in app.export_screenshot()  # (the CSV's toast is on the screen)
        await pilot.press("p")
        for _ in range(100):
            await pilot.pause(0.02)
            if list(tmp_path.glob("lab-*.svg")):
                break
    rows = next(tmp_path.glob("lab-*-curves.csv")).read_text().splitlines()
    assert rows[0] == "agent,episode,episodes_per_point,return,length"
    assert len(rows) == 1 + 2 * 12 and rows[1].startswith("Q-learning,1,1,")
    svg = next(tmp_path.glob("lab-*.svg")).read_text()
    assert svg.lstrip().startswith("<svg") and "tabrl" in svg
    assert "wrote" not in svg  # (the CSV's toast is not in the picture)
    assert not list(tmp_path.glob(".*"))  # no temporary file left


async def test_the_command_palette_switches_env_preset_and_seed() -> None:
    app = make_app()
    async with app.run_test(size=SIZE) as pilot:
        commands = {c.title: c for c in lab_commands(app.lab)}
        assert {"Settings of the focused agent", "Add an agent", "Save the lab (a .npz file)",
                "Switch env: windy", "Open preset: maxbias", "Change the seed"} <= set(commands)
        await commands["Switch env: windy"].callback()  # type: ignore[misc]
        await pilot.pause()
        assert app.simulation.config.env == "windy"
        assert app.simulation.lanes[0].agent.Q.shape == (70, 4)
        await pilot.press("n")
        assert app.simulation.lanes[0].total_steps == 1
        await commands["Open preset: maxbias"].callback()  # type: ignore[misc]
        await pilot.pause()
        assert app.simulation.env_id.startswith("tabrl/MaximizationBias")
        commands["Change the seed"].callback()
        await pilot.pause()
        prompt = app.screen.query_one("#prompt", Input)
        prompt.value = "7"
        await pilot.press("enter")
        await pilot.pause()
        assert app.simulation.config.seed == 7


async def test_the_inspector_shows_pi_and_ucb_bonuses() -> None:
    app = make_app(agents=("q-learning", "sarsa"))
    async with app.run_test(size=SIZE) as pilot:
        await pilot.press("n")
        text = str(app.query_one(Inspector).render())
        assert "π(·|s) ε 0.100" in text
        probs = app.simulation.lanes[0].agent.policy(app.simulation.lanes[0].position)
        assert f"↑ {probs[0]:.2f}" in text and abs(sum(probs) - 1.0) < 1e-12
    ucb = make_app(exploration="ucb")
    async with ucb.run_test(size=SIZE) as pilot:
        await pilot.press("n")
        text = str(ucb.query_one(Inspector).render())
        # two actions chosen so far: the next choice is t = 3; the one tried action has the
        # bonus 2 sqrt(ln 3 / 1) = 2.10, the untried ones come first (probability 1/3 each)
        assert "UCB c 2 t 3" in text and text.count("0.33 ██▋      +∞◀") == 3
        assert "0.00          +2.10" in text


def _run(*args: str) -> subprocess.CompletedProcess[str]:
    return subprocess.run([sys.executable, "-m", "tui", *args], capture_output=True, text=True,
                          timeout=120, stdin=subprocess.DEVNULL)


def test_load_errors_are_one_line_and_status_2(tmp_path: Path) -> None:
    bad = tmp_path / "bad.npz"
    bad.write_text("hello")
    saved = labfile.save(make_app().simulation, tmp_path / "ok.npz")
    cases = [
        (("--load", str(tmp_path / "none.npz")), "none.npz: no such file"),
        (("--load", str(bad)), "not a tabrl lab or Q-table file"),
        (("--load", str(saved), "--env", "windy"), "--load: the lab file holds its experiment; "
                                                   "drop --env"),
        (("--run", "1"), "--run needs --load FILE"),
        (("--load", str(saved), "--run", "1"), "--run: "),
        (("--load", str(saved), "--run", "-1"), "--run must be an integer >= 0"),
    ]
    for args, message in cases:
        out = _run(*args)
        lines = out.stderr.strip().splitlines()
        assert out.returncode == 2 and len(lines) == 1, out.stderr
        assert message in lines[0], lines[0]


def test_train_save_q_opens_in_the_app(tmp_path: Path) -> None:
    path = tmp_path / "q.npz"
    out = subprocess.run([sys.executable, "-m", "tui", "train", "--runs", "3", "--episodes", "30",
                          "--agent", "q-learning", "--agent", "double-q", "--save-q", str(path)],
                         capture_output=True, text=True, timeout=600, stdin=subprocess.DEVNULL)
    assert out.returncode == 0, out.stderr
    assert f"wrote {path}" in out.stderr
    with np.load(path, allow_pickle=False) as data:
        assert data["agent0/Q"].shape == (3, 48, 4) and data["agent1/Q1"].shape == (3, 48, 4)
        q = data["agent0/Q"][2]
    simulation, _ = labfile.load(path, run=2)
    np.testing.assert_array_equal(simulation.lanes[0].agent.Q, q)
    assert [lane.label for lane in simulation.lanes] == ["Q-learning", "Double Q"]
    # the greedy policy it learned reaches the goal (30 episodes of Q-learning on the cliff)
    lane = simulation.lanes[0]
    assert lane.greedy(36) and lane.agent.Q[36].max() < 0


async def test_settings_markers_reach_the_curves() -> None:
    app = make_app()
    async with app.run_test(size=SIZE) as pilot:
        advance(app, episodes=40)
        await pilot.press("s")
        await _type(pilot, "alpha", "0.2")
        await pilot.press("enter")
        advance(app, episodes=40)
        app.lab.redraw_curves()
        await pilot.pause()
        plot = app.query_one(LearningCurves)
        assert app.simulation.lanes[0].markers == [(40, "α 0.2")]
        assert "α 0.2" in plot.plt.build()


async def test_opening_a_bad_file_in_the_app_leaves_the_lab_untouched(tmp_path: Path) -> None:
    (tmp_path / "broken.npz").write_bytes(b"PK\x03\x04 not really")
    good = make_app(env="windy")
    good.simulation.step(9)
    labfile.save(good.simulation, tmp_path / "windy.npz")
    app = make_app()
    app.folder = tmp_path
    async with app.run_test(size=SIZE) as pilot:
        advance(app, steps=5)
        before = app.simulation
        app.lab.changes.open_lab_file()
        await pilot.pause()
        app.screen.query_one("#prompt", Input).value = "broken.npz"
        await pilot.press("enter")
        await pilot.pause()
        assert app.simulation is before and before.lanes[0].total_steps == 5
        notes = list(app.notices)
        assert any("broken.npz: not a tabrl lab or Q-table file" in n for n in notes), notes
        app.lab.changes.open_lab_file()
        await pilot.pause()
        app.screen.query_one("#prompt", Input).value = "windy.npz"
        await pilot.press("enter")
        await pilot.pause()
        assert app.simulation.config.env == "windy" and app.simulation.lanes[0].total_steps == 9
        await pilot.press("n")
        assert app.simulation.lanes[0].total_steps == 10


async def test_a_new_gamma_recomputes_the_optimal_overlay() -> None:
    app = make_app()
    async with app.run_test(size=SIZE) as pilot:
        await pilot.press("o")
        lane = app.simulation.lanes[0]
        before = app.simulation.optimal_q(lane)
        assert before is not None and before[36].max() == pytest.approx(-13.0)
        await pilot.press("s")
        await _type(pilot, "gamma", "0.9")
        await pilot.press("enter")
        after = app.simulation.optimal_q(app.simulation.lanes[0])
        # 13 steps of -1 at gamma 0.9: -(1 - 0.9**13) / (1 - 0.9)
        assert after is not None
        assert after[36].max() == pytest.approx(-(1 - 0.9 ** 13) / 0.1, abs=1e-6)


async def test_a_running_lab_pauses_for_the_dialog_and_runs_on_after_it() -> None:
    app = make_app()
    async with app.run_test(size=SIZE) as pilot:
        await pilot.press("space")
        assert app.lab.running
        await pilot.press("s")
        assert not app.lab.running  # nothing moves under the form
        steps = app.simulation.total_steps
        await pilot.pause(0.3)
        assert app.simulation.total_steps == steps
        await pilot.press("escape")
        assert app.lab.running


async def test_served_apps_deliver_files_as_downloads(tmp_path: Path) -> None:
    app = make_app()
    app.folder = tmp_path  # what a student could name: nothing may land here
    delivered: list[tuple[Path, str]] = []
    app.deliver_binary = lambda path, save_filename=None, **kw: delivered.append(  # type: ignore[method-assign]
        (Path(path), str(save_filename))) or "key"
    async with app.run_test(size=SIZE) as pilot:
        app.use_downloads()
        advance(app, episodes=3)
        await pilot.press("ctrl+s", "c", "p")
        await pilot.pause()
        commands = {c.title for c in lab_commands(app.lab)}
    assert [name.rsplit(".", 1)[-1] for _, name in delivered] == ["npz", "csv", "svg"]
    for path, name in delivered:
        assert path.parent == app.folder and path.parent != tmp_path and path.name == name
    assert list(tmp_path.iterdir()) == []
    assert "Open a lab file" not in commands  # nobody names a path on the server
    notes = list(app.notices)
    assert sum(n.startswith("downloading ") for n in notes) == 3


async def test_enter_applies_from_a_select_too() -> None:
    from textual.widgets import Select

    app = make_app()
    async with app.run_test(size=SIZE) as pilot:
        await pilot.press("s")
        select = app.screen.query_one("#field-exploration", Select)
        select.focus()
        await pilot.pause()
        await pilot.press("down")  # opens the list
        await pilot.pause()
        await pilot.press("down", "enter")  # epsilon -> boltzmann, chosen
        await pilot.pause()
        assert select.value == "boltzmann"
        assert isinstance(app.screen, AgentSettingsScreen)  # choosing did not apply yet
        await pilot.press("enter")  # the list is closed: enter applies
        await pilot.pause()
        assert not isinstance(app.screen, AgentSettingsScreen)
        assert app.simulation.lanes[0].agent.exploration_param[0] == "temperature"


async def test_enter_on_a_focused_button_presses_that_button() -> None:
    app = make_app()
    async with app.run_test(size=SIZE) as pilot:
        advance(app, episodes=5)
        await pilot.press("s")
        app.screen.query_one("#restart").focus()
        await pilot.pause()
        await pilot.press("enter")
        await pilot.pause()
        assert not isinstance(app.screen, AgentSettingsScreen)
        assert app.simulation.lanes[0].episode == 0  # restarted, not applied


async def test_a_label_follows_a_change_of_algorithm_unless_it_was_given() -> None:
    from dataclasses import replace

    app = make_app(agents=("q-learning", "q-learning"))
    async with app.run_test(size=SIZE) as pilot:
        sim = app.simulation
        assert [lane.label for lane in sim.lanes] == ["Q-learning", "Q-learning #2"]
        sim.change_agent(1, replace(sim.lanes[1].spec, algorithm="expected-sarsa"))
        app.lab.refresh_all()
        await pilot.pause()
        assert sim.lanes[1].label == "Expected SARSA"
        assert "Expected SARSA" in str(app.query_one("#panel-1", AgentPanel).border_title)
        sim.change_agent(0, replace(sim.lanes[0].spec, label="mine"))
        sim.change_agent(0, replace(sim.lanes[0].spec, algorithm="sarsa"))
        assert sim.lanes[0].label == "mine"  # given by hand: kept
