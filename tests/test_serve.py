"""tabrl-tui serve: the token, the room size, no orphaned apps, and a real browser."""

from __future__ import annotations

import asyncio
import os
import shutil
import signal
import socket
import subprocess
import sys
import time
from collections.abc import Iterator
from pathlib import Path

import pytest

aiohttp = pytest.importorskip("aiohttp", reason="serve tests need textual-serve (tabrl[serve])")
pytest.importorskip("textual_serve", reason="serve tests need textual-serve (tabrl[serve])")

TOKEN = "class-token-1234"


def _run(*args: str) -> subprocess.CompletedProcess[str]:
    return subprocess.run([sys.executable, "-m", "tui", "serve", *args], capture_output=True,
                          text=True, timeout=60, stdin=subprocess.DEVNULL)


@pytest.mark.parametrize(("args", "message"), [
    (("--no-token", "--host", "0.0.0.0"), "--no-token is allowed only on a loopback host"),
    (("--port", "0"), "--port must be an integer in [1, 65535], got '0'"),
    (("--max-users", "x"), "--max-users must be an integer in [1, 1000]"),
    (("--token", "short"), "--token must be at least 8 characters"),
    (("--alpha", "5"), "--alpha must be in (0, 1] or 'adaptive', got 5.0"),
    (("--load", "/nonexistent.npz"), "--load: /nonexistent.npz: no such file"),
    (("--host", ""), "--host needs an address: 127.0.0.1 for this machine only, 0.0.0.0 for "
                     "every network it is on"),
    (("--host", "192.0.2.7"), "--host 192.0.2.7: not an address of this machine"),
    (("--host", "nosuch.invalid"), "--host nosuch.invalid: no such host"),
])
def test_bad_serve_options_are_one_line_and_status_2(args: tuple[str, ...], message: str) -> None:
    out = _run(*args)
    lines = out.stderr.strip().splitlines()
    assert out.returncode == 2 and len(lines) == 1, out.stderr
    assert message in lines[0], lines[0]
    assert out.stdout == ""  # (no link to a server that never started)


def test_a_port_in_use_is_one_line_before_any_link() -> None:
    with socket.socket() as taken:
        taken.bind(("127.0.0.1", 0))
        taken.listen()
        port = taken.getsockname()[1]
        out = _run("--port", str(port))
    assert out.returncode == 2 and out.stdout == ""
    assert out.stderr.strip() == (f"tabrl-tui serve: error: --port {port}: another program "
                                  f"listens at 127.0.0.1:{port}: pick another --port")


def test_without_textual_serve_it_says_how_to_install_it() -> None:
    code = ("import sys; sys.modules['textual_serve'] = None; sys.modules['textual_serve.server']"
            " = None; from tui.cli import main; main(['serve'])")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=60)
    assert out.returncode == 2
    assert out.stderr.strip() == ('tabrl-tui serve: error: serve needs textual-serve, an '
                                  'optional extra: pip install "tabrl[serve]"')


def _free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return int(s.getsockname()[1])


def _children(pid: int) -> list[int]:
    """The processes whose parent is ``pid`` (from /proc)."""
    out = []
    for entry in Path("/proc").iterdir():
        if entry.name.isdigit():
            try:
                fields = (entry / "stat").read_text().rsplit(")", 1)[1].split()
            except OSError:
                continue
            if int(fields[1]) == pid:
                out.append(int(entry.name))
    return out


class Served:
    def __init__(self, process: subprocess.Popen[str], port: int, url: str) -> None:
        self.process, self.port, self.url = process, port, url

    @property
    def base(self) -> str:
        return f"http://127.0.0.1:{self.port}"

    def apps(self) -> list[int]:
        return _children(self.process.pid)


def _start(*extra: str) -> Served:
    import tempfile

    port = _free_port()
    # the server's output to a file: a pipe nobody reads would fill and stall the server
    log = Path(tempfile.mkdtemp(prefix="tabrl-serve-test-")) / "server.log"
    with log.open("w") as out:
        process = subprocess.Popen(
            [sys.executable, "-m", "tui", "serve", "--port", str(port), "--token", TOKEN,
             "--paused", *extra], stdout=out, stderr=subprocess.STDOUT, stdin=subprocess.DEVNULL)
    lines: list[str] = []
    deadline = time.monotonic() + 60
    while time.monotonic() < deadline:
        lines = log.read_text().splitlines()
        line = next((x for x in lines if "open http" in x), "")
        if not line:
            if process.poll() is not None:
                break
            time.sleep(0.1)
            continue
        if "open http" in line:
            # (printed as the server starts: wait until it listens)
            def listening() -> bool:
                with socket.socket() as probe:
                    return probe.connect_ex(("127.0.0.1", port)) == 0

            assert _wait(listening, 30)
            return Served(process, port, line.split("open ", 1)[1].strip())
        if not line and process.poll() is not None:
            break
    process.kill()
    raise AssertionError("the server did not start: " + "\n".join(lines))


def _stop(served: Served) -> None:
    served.process.send_signal(signal.SIGINT)
    try:
        served.process.wait(15)
    except subprocess.TimeoutExpired:
        served.process.kill()
        raise


@pytest.fixture
def served() -> Iterator[Served]:
    s = _start("--max-users", "1")
    try:
        yield s
    finally:
        if s.process.poll() is None:
            _stop(s)


def _wait(predicate, timeout: float = 15.0) -> bool:  # type: ignore[no-untyped-def]
    deadline = time.monotonic() + timeout
    while time.monotonic() < deadline:
        if predicate():
            return True
        time.sleep(0.1)
    return predicate()


def test_the_token_the_room_and_no_orphans(served: Served) -> None:
    assert served.url == f"http://127.0.0.1:{served.port}/?token={TOKEN}"

    async def check() -> None:
        async with aiohttp.ClientSession() as session:
            for path in ("/", f"/?token=wrong{TOKEN}", "/ws", "/ws/nope", "/download/x"):
                async with session.get(served.base + path) as response:
                    assert response.status == 403, path
            async with session.get(served.url) as response:
                assert response.status == 200
                page = await response.text()
                assert f"/ws/{TOKEN}" in page and response.cookies["tabrl_token"].value == TOKEN
            ws = await session.ws_connect(f"ws://127.0.0.1:{served.port}/ws/{TOKEN}"
                                          "?width=100&height=30")
            frame = await asyncio.wait_for(ws.receive(), 30)  # the app draws
            assert frame.type == aiohttp.WSMsgType.BINARY
            assert len(served.apps()) == 1
            async with aiohttp.ClientSession() as other:  # a second person: the room is full
                async with other.get(served.url) as response:
                    assert response.status == 503
                    assert "the room is full" in await response.text()
            await ws.close()  # the tab closes: its app ends
        assert _wait(lambda: served.apps() == []), served.apps()

    asyncio.run(check())
    _stop(served)  # Ctrl-C: the server ends cleanly (within _stop's 15 s, or it fails)
    assert served.process.returncode == 0


def test_stopping_the_server_ends_every_app(tmp_path: Path) -> None:
    from tui.lab import labfile
    from tui.lab.config import ExperimentConfig
    from tui.lab.simulation import Simulation

    lab = Simulation(ExperimentConfig(env="windy"))
    lab.fast_forward(5)
    path = labfile.save(lab, tmp_path / "class.npz")  # a teacher's prepared lab, for everyone
    s = _start("--max-users", "3", "--load", str(path))

    async def connect() -> list:  # type: ignore[type-arg]
        session = aiohttp.ClientSession()
        sockets = []
        for _ in range(2):
            ws = await session.ws_connect(f"ws://127.0.0.1:{s.port}/ws/{TOKEN}")
            frame = await asyncio.wait_for(ws.receive(), 30)
            assert frame.type == aiohttp.WSMsgType.BINARY  # the loaded lab's app draws
            sockets.append(ws)
        return [session, *sockets]

    loop = asyncio.new_event_loop()
    try:
        held = loop.run_until_complete(connect())
        apps = s.apps()
        assert len(apps) == 2
        _stop(s)
        assert _wait(lambda: not any(Path(f"/proc/{pid}").exists() for pid in apps))
    finally:
        loop.run_until_complete(held[0].close())
        loop.close()


# -- in a real browser ----------------------------------------------------------------------
def _chromium() -> str | None:
    return os.environ.get("TABRL_CHROMIUM") or shutil.which("chromium") or \
        shutil.which("chromium-browser")


@pytest.mark.browser
def test_in_a_real_browser(tmp_path: Path) -> None:
    executable = _chromium()
    if executable is None:
        pytest.skip("no chromium here (apt-get install chromium; or set TABRL_CHROMIUM)")
    playwright = pytest.importorskip("playwright.sync_api", reason="playwright is not installed")
    s = _start("--max-users", "2")
    try:
        with playwright.sync_playwright() as p:
            browser = p.chromium.launch(executable_path=executable,
                                        args=["--no-sandbox", "--disable-gpu"])
            page = browser.new_page(viewport={"width": 1280, "height": 800})
            denied = page.goto(f"{s.base}/?token=wrong-token-0")
            assert denied is not None and denied.status == 403
            assert "no entry" in page.content()
            response = page.goto(s.url)
            assert response is not None and response.status == 200
            page.wait_for_selector("body.-first-byte", timeout=60_000)
            page.wait_for_timeout(1500)
            assert len(s.apps()) == 1
            page.mouse.click(300, 5)  # the status line: focus the terminal
            shots = [page.screenshot(path=str(tmp_path / "0.png"))]
            for i, key in enumerate(("space", "n", "v"), 1):
                page.keyboard.press(" " if key == "space" else key)
                page.wait_for_timeout(1200)
                shots.append(page.screenshot(path=str(tmp_path / f"{i}.png")))
            for before, after in zip(shots, shots[1:], strict=False):
                assert before != after  # each key changed what the canvas shows
            page.close()
            assert _wait(lambda: s.apps() == []), s.apps()
            browser.close()
    finally:
        _stop(s)
