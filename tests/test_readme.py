"""The README and the manual (docs/): their examples run and say what they promise, every
link leads somewhere, every command they show parses."""

import ast
import contextlib
import io
import re
from pathlib import Path

README = Path(__file__).resolve().parent.parent / "README.md"
DOCS = README.parent / "docs"


def _page(name: str) -> str:
    return (DOCS / f"{name}.md").read_text()


def test_readme_python_example_prints_a_path_to_the_goal() -> None:
    blocks = re.findall(r"```python\n(.*?)```", README.read_text(), re.S)
    assert blocks, "the README shows the library in use"
    code = blocks[0]
    assert len(code.strip().splitlines()) == 5
    out = io.StringIO()
    with contextlib.redirect_stdout(out):
        exec(compile(code, "README.md", "exec"), {})
    path = ast.literal_eval(out.getvalue().strip())
    assert path[0] == (3, 0) and path[-1] == (3, 7)
    assert 15 <= len(path) - 1 <= 20  # the optimum is 15 steps; SARSA's is near it


def test_readme_quick_start_has_two_commands() -> None:
    text = README.read_text()
    start = text.index("## Quick start")
    section = text[start:text.index("##", start + 3)]
    commands = re.findall(r"```sh\n(.*?)```", section, re.S)
    assert [c.strip() for c in commands] == [
        "pip install . && tabrl-tui",
        'pip install ".[test]" && pytest',
    ]


def test_readme_scenario_example_opens_and_every_preset_is_listed(tmp_path: Path) -> None:
    from tui.cli.app_options import app_config, build_parser
    from tui.lab.scenario import PRESETS

    text = _page("experiments")
    blocks = [b for b in re.findall(r"```toml\n(.*?)```", text, re.S) if "grid =" not in b]
    predicting = [b for b in blocks if "[[predict]]" in b]
    block, checked, greedy, fragment = [b for b in blocks if "[[predict]]" not in b]
    # the prediction study: its rows and its claim read as train reads them
    from tui.lab.predict import rows_of
    from tui.lab.scenario import tomllib as toml

    (study,) = predicting
    rows = rows_of(toml.loads(study)["predict"], "docs")
    assert len(rows) == 12 and rows[0].label == "1-step TD α 0.2"
    path = tmp_path / "readme.toml"
    path.write_text(block)
    config, _ = app_config(build_parser().parse_args(["--scenario", str(path)]))
    assert [a.label for a in config.resolved()] == ["four moves", "king's moves"]
    assert [a.env for a in config.resolved()] == ["windy", "windy-kings"]
    rows = re.findall(r"^\| `([a-z0-9.-]+)` \|", text[text.index("### The chapter's experiments"):], re.M)
    assert rows[:len(PRESETS)] == list(PRESETS)
    # the [[measure]] fragment reads as a scenario (over the cliff preset's agents)
    from tui.lab.scenario import Measure, from_mapping, tomllib

    draft = from_mapping(tomllib.loads(fragment), "docs/experiments.md")
    assert draft.measures == [Measure("interim", 1000, 100)]
    assert draft.get("alpha") == [0.1, 0.5, 1.0]
    # the [[check]] fragment: what the app checks on its average
    from tui.lab.checks import Check
    from tui.lab.scenario import about

    path.write_text(checked)
    found = about(path)
    assert (found.metric, found.average) == ("return", 100)
    assert found.checks == (Check("return", "last 100", "SARSA", "Q-learning"),)
    path.write_text(greedy)  # the greedy-steps check
    assert about(path).checks == (Check("greedy", "all", "Q-learning", greedy_steps=13),)


def test_readme_lab_file_example_reads_a_saved_lab(tmp_path: Path, monkeypatch) -> None:  # type: ignore[no-untyped-def]
    from tui.lab import labfile
    from tui.lab.config import ExperimentConfig
    from tui.lab.simulation import Simulation

    sim = Simulation(ExperimentConfig())
    sim.fast_forward(20)
    labfile.save(sim, tmp_path / "lab.npz")
    blocks = re.findall(r"```python\n(.*?)```", _page("lab"), re.S)
    code = next(b for b in blocks if "allow_pickle=False" in b)
    monkeypatch.chdir(tmp_path)
    out = io.StringIO()
    with contextlib.redirect_stdout(out):
        exec(compile(code, "README.md", "exec"), {})
    lines = out.getvalue().strip().splitlines()
    assert lines[-1] == "20 episodes"
    assert len(lines) == 5  # the 4 x 12 grid of max Q, then the count


def test_readme_map_example_is_a_world_with_a_way_to_its_goal() -> None:
    import envs
    from envs.gridmap import GridMapEnv, goal_reachable

    text = _page("worlds")
    block = next(b for b in re.findall(r"```toml\n(.*?)```", text, re.S) if "grid =" in b)
    env = GridMapEnv(block, source="README")
    assert env.shape == (4, 8) and goal_reachable(env)
    model = envs.transition_model(env)
    import agents

    q, _ = agents.value_iteration(model, 1.0)
    path = agents.greedy_path(q, model)
    assert path[0] == 0 and path[-1] == 2 * 8 + 7  # from S to G, round the walls


def test_readme_own_agent_example_passes_check(tmp_path: Path) -> None:
    import subprocess
    import sys

    text = _page("agents")
    start = text.index("## Write your own agent")
    code = re.findall(r"```python\n(.*?)```", text[start:], re.S)[0]
    (tmp_path / "my_agent.py").write_text(code)
    out = subprocess.run([sys.executable, "-m", "tui", "check", "my_agent.py", "--against",
                          "sarsa"], capture_output=True, text=True, cwd=tmp_path, timeout=300)
    assert out.returncode == 0, out.stdout + out.stderr
    assert "everything agrees" in out.stdout and "warning" not in out.stdout


def test_the_readme_is_a_front_page_and_every_page_of_the_manual_is_linked() -> None:
    text = README.read_text()
    assert len(text.splitlines()) <= 250
    assert "![" in text and (README.parent / "docs" / "lab.svg").exists()  # the screenshot
    pages = sorted(p.name for p in DOCS.glob("*.md"))
    linked = sorted(set(re.findall(r"\]\(docs/([\w-]+\.md)", text)))
    assert linked == pages


def _slug(title: str) -> str:
    return re.sub(r"[^\w\- ]", "", title.strip().lower()).replace(" ", "-")


def test_every_link_of_the_readme_and_the_manual_leads_to_a_page_and_a_heading() -> None:
    files = [README, *sorted(DOCS.glob("*.md"))]
    headings = {f.resolve(): {_slug(h) for h in re.findall(r"(?m)^#{1,4} (.+)$", f.read_text())}
                for f in files}
    for f in files:
        for target in re.findall(r"\]\(([^)\s]+)\)", f.read_text()):
            if target.startswith(("http://", "https://")):
                continue
            path, _, anchor = target.partition("#")
            page = (f.parent / path).resolve() if path else f.resolve()
            assert page.exists(), f"{f.name}: {target}"
            if anchor:
                assert anchor in headings[page], f"{f.name}: {target}"


def test_the_readmes_commands_parse() -> None:
    """The five commands (and the quick start's app) as the command line reads them: the
    app's and train's by --print-scenario, the others by what they print."""
    import subprocess
    import sys

    text = README.read_text()
    block = re.findall(r"```sh\n(.*?)```", text[text.index("## Five commands"):], re.S)[0]
    for line in block.strip().splitlines():
        command = line.split("#")[0].split("&&")[0].split(">")[0].split()
        assert command[0] == "tabrl-tui", line
        args = command[1:]
        if args[0] in ("serve", "new-agent"):
            args = [args[0], "--help"] if args[0] == "serve" else args
        else:
            args = [a for a in args if a != "--plot"] + ["--print-scenario"]
        out = subprocess.run([sys.executable, "-m", "tui", *args], capture_output=True,
                             text=True, timeout=120)
        assert out.returncode == 0 and out.stdout, (line, out.stderr)
