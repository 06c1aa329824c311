"""Lab files: saved and resumed exactly; bad files refused whole; settings changed live."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest

import agents
from tui.lab import labfile
from tui.lab.config import AgentSpec, ExperimentConfig
from tui.lab.labfile import LabFileError
from tui.lab.simulation import Simulation


def _sim(env: str = "cliff", *algorithms: str, seed: int = 5) -> Simulation:
    specs = tuple(AgentSpec(a) for a in (algorithms or ("q-learning", "sarsa")))
    return Simulation(ExperimentConfig(env=env, agents=specs, seed=seed))


def _same(a: Simulation, b: Simulation) -> None:
    assert [lane.label for lane in a.lanes] == [lane.label for lane in b.lanes]
    for la, lb in zip(a.lanes, b.lanes, strict=True):
        tables_a, tables_b = la.agent.tables(), lb.agent.tables()
        assert tables_a.keys() == tables_b.keys()
        for name, table in tables_a.items():
            np.testing.assert_array_equal(table, tables_b[name], err_msg=name)
        for x, y in zip(la.history.series(), lb.history.series(), strict=True):
            np.testing.assert_array_equal(x, y)
        assert (la.episode, la.t, la.total_steps, la.position, la.trail, la.last_update) == \
            (lb.episode, lb.t, lb.total_steps, lb.position, lb.trail, lb.last_update)
        assert la.agent.exploration_param == lb.agent.exploration_param


@pytest.mark.parametrize("algorithm", agents.agent_names())
@pytest.mark.parametrize("env", ["cliff", "taxi", "windy-stochastic"])
def test_save_load_resumes_exactly(tmp_path: Path, algorithm: str, env: str) -> None:
    """N steps, save, load, M more steps: array-equal with N + M uninterrupted (mid-episode,
    on a slippery or stochastic env, with UCB's counts and a decaying schedule)."""
    run = _sim(env, algorithm, "sarsa")
    run.change_agent(1, _resolved(run, 1, exploration="ucb"))
    run.step(137)  # mid-episode
    path = labfile.save(run, tmp_path / "lab")
    assert path.name == "lab.npz"
    resumed, _app = labfile.load(path)
    _same(run, resumed)
    run.step(300)
    resumed.step(300)
    _same(run, resumed)
    run.fast_forward(15)
    resumed.fast_forward(15)
    _same(run, resumed)


def test_resume_after_a_fast_forward_and_twice(tmp_path: Path) -> None:
    run = _sim("frozenlake", "expected-sarsa", "n-step-sarsa")
    run.fast_forward(40)
    first, _ = labfile.load(labfile.save(run, tmp_path / "a.npz"))
    first.step(77)
    second, _ = labfile.load(labfile.save(first, tmp_path / "b.npz"))
    run.step(77)
    for sim in (run, first, second):
        sim.step(200)
    _same(run, first)
    _same(run, second)


def test_the_file_is_plain_numpy(tmp_path: Path) -> None:
    run = _sim("cliff", "double-q")
    run.step(10)
    path = labfile.save(run, tmp_path / "lab.npz", {"speed": 50, "view": "values"})
    with np.load(path, allow_pickle=False) as data:
        assert int(data["format"]) == labfile.FORMAT
        assert str(data["kind"]) == "lab"
        assert 'algorithm = "double-q"' in str(data["scenario"])
        assert data["agent0/Q1"].shape == (48, 4) and data["agent0/Q2"].shape == (48, 4)
        state = json.loads(str(data["state"]))
    assert state["app"] == {"speed": 50, "view": "values"}
    assert state["lanes"][0]["t"] == 10 and state["lanes"][0]["runner"]["in_episode"]
    assert not list(tmp_path.glob(".*tmp"))  # the temporary name is gone


def _state_with(path: Path, where: str = "lane", **values: object) -> str:
    """The lab file's state with the first lane's (or its agent's) values changed."""
    import json

    state = json.loads(str(labfile.read(path)["state"]))
    target = state["lanes"][0] if where == "lane" else state["lanes"][0]["agent"]
    target.update(values)
    return json.dumps(state)


def _rewrite(path: Path, **changes: object) -> Path:
    arrays = labfile.read(path)
    for key, value in changes.items():
        arrays[key.replace("__", "/")] = np.asarray(value)
    # a new name each time: the cases of one test are files side by side (one name for all
    # kept only the last of them, and a dict of cases keyed by it tested that one alone)
    out = path.with_name(f"changed-{len(list(path.parent.glob('changed-*.npz')))}.npz")
    labfile.write_npz(out, arrays)
    return out


@pytest.fixture
def saved(tmp_path: Path) -> Path:
    run = _sim()
    run.step(5)
    return labfile.save(run, tmp_path / "lab.npz")


def test_bad_files_are_refused_in_one_line(tmp_path: Path, saved: Path) -> None:
    text = tmp_path / "notes.npz"
    text.write_text("not an archive")
    truncated = tmp_path / "cut.npz"
    truncated.write_bytes(saved.read_bytes()[: saved.stat().st_size // 2])
    scenario = str(labfile.read(saved)["scenario"]).replace("alpha = 0.5", "alpha = 5.0")
    cases = {
        tmp_path / "missing.npz": "no such file",
        tmp_path: "is a directory",
        text: "not a tabrl lab or Q-table file",
        truncated: "not a tabrl lab or Q-table file",
        _rewrite(saved, agent0__Q=np.zeros((3, 4))): "agent0/Q has shape (3, 4), expected 48 x 4",
        _rewrite(saved, format=2): "format 2 is newer than this tabrl reads (1): upgrade",
        _rewrite(saved, scenario=scenario): "alpha must be in (0, 1]",
        _rewrite(saved, state="{"): "its state is not readable",
        _rewrite(saved, agent0__Q=np.full((48, 4), np.nan)): "Q holds NaN or infinity",
        _rewrite(saved, agent1__Q=np.full((48, 4), np.inf)): "Q holds NaN or infinity",
        _rewrite(saved, agent0__visit_counts=np.full((48, 4), -1)):
            "visit_counts must hold whole numbers >= 0",
        _rewrite(saved, agent0__returns=np.array([np.nan])): "bad episode history",
        _rewrite(saved, state=_state_with(saved, episode=-3)): "a negative episode",
        _rewrite(saved, state=_state_with(saved, total_steps=-1, where="agent")):
            "a negative count",
    }
    assert len(cases) == 14  # every case its own file
    for path, message in cases.items():
        with pytest.raises(LabFileError) as caught:
            labfile.load(path)
        line = str(caught.value)
        assert message in line, (path, line)
        assert "\n" not in line


def test_a_failed_load_leaves_nothing_half_done(tmp_path: Path, saved: Path) -> None:
    arrays = labfile.read(saved)
    del arrays["agent1/visit_counts"]
    labfile.write_npz(tmp_path / "partial.npz", arrays)
    with pytest.raises(LabFileError, match="agent 2 .*visit_counts missing"):
        labfile.load(tmp_path / "partial.npz")


def _resolved(sim: Simulation, index: int, **settings: object):  # type: ignore[no-untyped-def]
    from dataclasses import replace

    spec = sim.lanes[index].spec
    algorithm = str(settings.pop("algorithm", spec.algorithm))
    return replace(spec, algorithm=algorithm, settings=replace(spec.settings, **settings))


def test_changed_settings_keep_what_was_learned() -> None:
    sim = _sim("cliff", "q-learning")
    sim.step(500)
    lane = sim.lanes[0]
    q, visits = lane.agent.Q.copy(), lane.agent.visit_counts.copy()
    stream = lane.agent.progress()["stream"]
    sim.change_agent(0, _resolved(sim, 0, alpha=0.1, epsilon=0.05))
    lane = sim.lanes[0]
    np.testing.assert_array_equal(lane.agent.Q, q)
    np.testing.assert_array_equal(lane.agent.visit_counts, visits)
    assert lane.agent.progress()["stream"] == stream and lane.agent.alpha == 0.1
    assert lane.agent.epsilon == 0.05
    assert lane.markers == [(lane.episode, "α 0.1, ε 0.05")]
    state, action = lane.runner.state, lane.runner.action  # type: ignore[union-attr]
    record = lane.step()  # the episode under way goes on, with the new step size
    assert (record.state, record.action) == (state, action)
    assert record.updates[0].alpha == 0.1
    # to Double Q: both tables start from Q; back: their mean
    sim.change_agent(0, _resolved(sim, 0, algorithm="double-q"))
    double = sim.lanes[0].agent
    np.testing.assert_array_equal(double.Q1, double.Q2)  # type: ignore[attr-defined]
    assert "double-q" in sim.lanes[0].markers[-1][1]
    assert sim.config.agents[0].algorithm == "double-q"


def test_restart_gives_fresh_tables_and_the_same_seed() -> None:
    a, b = _sim(), _sim()
    a.step(200)
    new = _resolved(a, 0, alpha=0.2)
    a.change_agent(0, new, restart=True)
    b.change_agent(0, new, restart=True)
    assert a.lanes[0].episode == 0 and a.lanes[0].markers == []
    a.step(100)
    b.step(100)
    np.testing.assert_array_equal(a.lanes[0].agent.Q, b.lanes[0].agent.Q)


def test_agents_added_and_removed() -> None:
    sim = _sim()
    sim.step(20)
    lane = sim.add_agent(_resolved(sim, 0, alpha=0.3))
    assert len(sim.lanes) == 3 and lane.slot == 2 and lane.index == 2
    sim.remove_agent(0)
    assert [x.index for x in sim.lanes] == [0, 1] and [x.slot for x in sim.lanes] == [1, 2]
    sim.step(50)
    again = sim.add_agent(_resolved(sim, 0))
    assert again.slot == 3  # a stream no lane has used
    sim.remove_agent(2)
    sim.remove_agent(1)
    with pytest.raises(ValueError, match="last agent"):
        sim.remove_agent(0)


def test_switch_env_and_seed() -> None:
    sim = _sim()
    sim.step(30)
    sim.switch(env="windy")
    assert sim.env_id.startswith("tabrl/WindyGridworld") and sim.lanes[0].episode == 0
    assert sim.lanes[0].agent.Q.shape == (70, 4)
    with pytest.raises(ValueError):
        sim.switch(env="no-such-env")
    assert sim.config.env == "windy"  # nothing changed
    sim.switch(seed=9)
    assert sim.config.seed == 9


def test_q_table_file_opens_a_run(tmp_path: Path) -> None:
    sim = _sim("cliff", "q-learning", "double-q")
    q = np.random.default_rng(0).normal(size=(3, 48, 4))
    path = labfile.save_q(tmp_path / "q.npz", labfile.scenario_text(sim), ["a", "b"],
                          [{"Q": q}, {"Q1": q, "Q2": q + 1}])
    opened, app = labfile.load(path, run=2)
    assert app == {}
    np.testing.assert_array_equal(opened.lanes[0].agent.Q, q[2])
    np.testing.assert_array_equal(opened.lanes[1].agent.Q2, q[2] + 1)  # type: ignore[attr-defined]
    with pytest.raises(LabFileError, match="--run: 3 is not a run of .* runs 0 to 2"):
        labfile.load(path, run=3)


def test_shared_settings_and_own_envs_survive_the_file(tmp_path: Path) -> None:
    from tui.lab.config import AgentSettings

    config = ExperimentConfig(
        env="cliff", seed=3, shared=AgentSettings(alpha=0.1, schedule="linear", rate=0.01),
        agents=(AgentSpec("q-learning"),
                AgentSpec("sarsa", {"env": "frozenlake"}, {"is_slippery": False})))
    run = Simulation(config)
    run.step(50)
    resumed, _ = labfile.load(labfile.save(run, tmp_path / "lab.npz"))
    assert [lane.spec for lane in resumed.lanes] == [lane.spec for lane in run.lanes]
    assert resumed.lanes[0].agent.alpha == 0.1
    assert resumed.lanes[1].env.spec.id == "FrozenLake-v1"  # type: ignore[attr-defined]
    run.step(100)
    resumed.step(100)
    _same(run, resumed)


def test_a_drawn_map_resumes_exactly_with_its_edits(tmp_path: Path) -> None:
    from tui.lab.drawing import change_wind, paint_cell

    run = _sim("blocking-maze", "q-learning", "expected-sarsa")
    run.step(400)
    paint_cell(run, 0, 4, 4, "#")
    change_wind(run, 0, 2, 1)
    run.fast_forward(3)  # through the timed change at step 1000 (or close to it)
    run.step(31)
    resumed, _ = labfile.load(labfile.save(run, tmp_path / "maze.npz"))
    for a, b in zip(run.lanes, resumed.lanes, strict=True):
        ua, ub = a.env.unwrapped, b.env.unwrapped  # type: ignore[attr-defined]
        assert (ua.grid_text, ua.wind_text, ua.total_steps, ua.phase) == \
            (ub.grid_text, ub.wind_text, ub.total_steps, ub.phase)
        assert b.layout.wind == a.layout.wind
    run.step(500)
    resumed.step(500)
    run.fast_forward(5)
    resumed.fast_forward(5)
    _same(run, resumed)
