"""The core never pulls in the app's libraries (nor numba)."""

import subprocess
import sys

FORBIDDEN = ("textual", "rich", "plotext", "textual_plotext", "numba")


def test_agents_and_envs_import_without_ui_libraries() -> None:
    code = (
        "import sys, agents, envs\n"
        "env = envs.make('cliff')\n"
        "agent = agents.make_agent('sarsa', 48, 4, seed=0)\n"
        "agents.train(env, agent, 3, seed=0)\n"
        "agents.value_iteration(env, 1.0)\n"
        f"bad = sorted(m for m in sys.modules if m.split('.')[0] in {FORBIDDEN!r})\n"
        "print(','.join(bad))\n"
    )
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    assert out.stdout.strip() == ""


def test_agents_alone_needs_only_numpy() -> None:
    code = (
        "import sys, agents\n"
        "agents.make_agent('q-learning', 4, 2, seed=0)\n"
        "print('gymnasium' in sys.modules)\n"
    )
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    assert out.stdout.strip() == "False"


def test_train_runs_a_preset_without_textual() -> None:
    """`tabrl-tui train` (its options, scenarios and presets included) never imports textual."""
    code = (
        "import sys, contextlib, io\n"
        "from tui.cli import main\n"
        "with contextlib.redirect_stdout(io.StringIO()):\n"
        "    main(['train', '--preset', 'cliff', '--runs', '2', '--episodes', '5', '--json'])\n"
        "ui = ('textual', 'textual_plotext')\n"
        "print(','.join(sorted(m for m in sys.modules if m.split('.')[0] in ui)))\n"
    )
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    assert out.stdout.strip() == ""
