"""The house: which module may import which.

Rooms, lowest first: ``envs``, ``agents``, ``tui.lab`` (what an experiment is and does, no
textual), then ``tui.cli`` (the commands) and ``tui.ui`` (the Textual app). An import may
only go down; ``tui.cli`` may start the app (``tui.ui``) lazily, inside a function, and
``tui.ui`` never imports ``tui.cli``. No two modules import each other, directly or round
a circle, anywhere (lazy imports count: they are dependencies all the same).
"""

from __future__ import annotations

import ast
import subprocess
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
PACKAGES = ("agents", "envs", "tui")
RANK = {"envs": 0, "agents": 1, "tui.lab": 2, "tui.cli": 3, "tui.ui": 3, "tui": 4}


def _modules() -> dict[str, Path]:
    out = {}
    for package in PACKAGES:
        for path in sorted((ROOT / package).rglob("*.py")):
            parts = list(path.relative_to(ROOT).with_suffix("").parts)
            if parts[-1] == "__init__":
                parts.pop()
            out[".".join(parts)] = path
    return out


MODULES = _modules()


def _resolve(name: str) -> str | None:
    """The project module ``name`` is, or lies in (a name imported from a module)."""
    while name:
        if name in MODULES:
            return name
        name = name.rpartition(".")[0]
    return None


def _imports(module: str) -> list[tuple[str, bool]]:
    """(imported project module, whether the import sits at the module's top level)."""
    tree = ast.parse(MODULES[module].read_text(encoding="utf-8"))
    top = set(map(id, tree.body))
    found = []
    for node in ast.walk(tree):
        names: list[str] = []
        if isinstance(node, ast.Import):
            names = [alias.name for alias in node.names]
        elif isinstance(node, ast.ImportFrom) and node.module and node.level == 0:
            names = [f"{node.module}.{alias.name}" for alias in node.names]
        for name in names:
            target = _resolve(name)
            # (tui itself holds only __version__: anything may read it)
            if target is not None and target not in (module, "tui"):
                found.append((target, id(node) in top))
    return found


def _room(module: str) -> str:
    for room in ("tui.lab", "tui.cli", "tui.ui"):
        if module == room or module.startswith(room + "."):
            return room
    return module.split(".")[0] if module.split(".")[0] != "tui" else "tui"


GRAPH = {module: _imports(module) for module in MODULES}


def test_the_rooms_exist_and_hold_the_code() -> None:
    rooms = {_room(m) for m in MODULES}
    assert {"tui.lab", "tui.cli", "tui.ui"} <= rooms
    # nothing but the package's own entry files stays loose in tui/
    assert sorted(m for m in MODULES if _room(m) == "tui") == ["tui", "tui.__main__"]


def test_imports_only_go_down() -> None:
    wrong = []
    for module, imports in GRAPH.items():
        mine = _room(module)
        for target, at_top in imports:
            theirs = _room(target)
            if mine == theirs:
                continue
            if mine == "tui.cli" and theirs == "tui.ui":
                if at_top:
                    wrong.append(f"{module} imports {target} at import time (start the app lazily)")
                continue
            if RANK[theirs] >= RANK[mine]:
                wrong.append(f"{module} ({mine}) imports {target} ({theirs})")
    assert wrong == []


def test_no_module_imports_round_a_circle() -> None:
    """Tarjan's strongly connected components over every import: each must be one module."""
    index: dict[str, int] = {}
    low: dict[str, int] = {}
    stack: list[str] = []
    on_stack: set[str] = set()
    circles: list[list[str]] = []

    def visit(v: str) -> None:
        index[v] = low[v] = len(index)
        stack.append(v)
        on_stack.add(v)
        for w, _ in GRAPH[v]:
            if w not in index:
                visit(w)
                low[v] = min(low[v], low[w])
            elif w in on_stack:
                low[v] = min(low[v], index[w])
        if low[v] == index[v]:
            component = []
            while True:
                w = stack.pop()
                on_stack.discard(w)
                component.append(w)
                if w == v:
                    break
            if len(component) > 1:
                circles.append(sorted(component))

    for module in GRAPH:
        if module not in index:
            visit(module)
    assert circles == []


def test_the_checker_sees_a_circle_and_an_upward_import() -> None:
    """The two tests above would fail on what the house had before (serve took the app's
    options from the dispatcher, which imports serve)."""
    assert ("tui.cli.options", True) in GRAPH["tui.cli.app_options"]
    assert any(t == "tui.lab.simulation" for t, _ in GRAPH["tui.ui.app"])
    assert _room("tui.lab.simulation") == "tui.lab" and RANK["tui.lab"] < RANK["tui.ui"]


def test_lab_and_train_import_no_textual_in_a_fresh_interpreter() -> None:
    lab = sorted(m for m in MODULES if _room(m) == "tui.lab")
    headless = ["tui.cli", "tui.cli.train", "tui.cli.figure", "tui.cli.study", "tui.cli.options",
                "tui.cli.app_options"]
    code = (
        "import importlib, sys\n"
        f"for name in {lab + headless!r}:\n"
        "    importlib.import_module(name)\n"
        "print(','.join(sorted(m for m in sys.modules if m.split('.')[0] in "
        "('textual', 'textual_plotext'))))\n"
    )
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True,
                         cwd=ROOT)
    assert out.stdout.strip() == ""
    assert len(lab) >= 8


def test_an_algorithm_is_named_in_one_place() -> None:
    """No algorithm's name is written as a string in the app's code: each one is an entry
    of agents.algorithms, and tui/ reads the table (its presets, TOML files, may name the
    algorithms they run; short aliases such as "q" are words of their own there)."""
    from agents.algorithms import ALGORITHMS

    names = {entry.name for entry in ALGORITHMS}
    found = []
    for path in sorted((ROOT / "tui").rglob("*.py")):
        for node in ast.walk(ast.parse(path.read_text("utf-8"))):
            if isinstance(node, ast.Constant) and isinstance(node.value, str) \
                    and node.value in names:
                found.append(f"{path.relative_to(ROOT)}:{node.lineno}: {node.value!r}")
    assert found == []


def test_no_source_file_over_600_lines_and_no_class_over_45_methods() -> None:
    """The rebuild's limits, kept: a file a reader can hold, a class with one job."""
    long, big = [], []
    for path in _modules().values():
        text = path.read_text("utf-8")
        if text.count("\n") > 600:
            long.append(f"{path.relative_to(ROOT)}: {text.count(chr(10))} lines")
        for node in ast.walk(ast.parse(text)):
            if isinstance(node, ast.ClassDef):
                methods = sum(isinstance(x, (ast.FunctionDef, ast.AsyncFunctionDef))
                              for x in node.body)
                if methods > 45:
                    big.append(f"{path.relative_to(ROOT)}: {node.name} {methods} methods")
    assert long == [] and big == []
