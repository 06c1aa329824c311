"""A classroom on this machine: ten browser tabs on one ``tabrl-tui serve``.

Every tab's app runs at 20 steps per second (the default speed, not paused). For each tab,
several times: press ``v`` (the next view) and time until the status line's pixels change
(the view's name is there; the stepping never changes it), by polling screenshots of that
line: the figure includes the poll's own period, printed beside it. Then the memory: the
server's resident size and its apps', per tab. Needs textual-serve, playwright and Debian's
chromium. Run: ``python benchmarks/bench_serve.py [--tabs 10] [--presses 5]``.
"""

from __future__ import annotations

import argparse
import os
import shutil
import signal
import socket
import statistics
import subprocess
import sys
import time
from pathlib import Path

TOKEN = "bench-token-0001"
STATUS = {"x": 0, "y": 0, "width": 560, "height": 16}  # the status line's left part


def _free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return int(s.getsockname()[1])


def _rss_kib(pid: int) -> int:
    for line in Path(f"/proc/{pid}/status").read_text().splitlines():
        if line.startswith("VmRSS:"):
            return int(line.split()[1])
    return 0


def _children(pid: int) -> list[int]:
    out = []
    for entry in Path("/proc").iterdir():
        if entry.name.isdigit():
            try:
                if int((entry / "stat").read_text().rsplit(")", 1)[1].split()[1]) == pid:
                    out.append(int(entry.name))
            except (OSError, IndexError, ValueError):
                continue
    return out


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__)
    parser.add_argument("--tabs", type=int, default=10)
    parser.add_argument("--presses", type=int, default=5)
    args = parser.parse_args()
    chromium = os.environ.get("TABRL_CHROMIUM") or shutil.which("chromium")
    if chromium is None:
        sys.exit("bench_serve: needs chromium (apt-get install chromium)")
    from playwright.sync_api import sync_playwright

    port = _free_port()
    server = subprocess.Popen(
        [sys.executable, "-m", "tui", "serve", "--port", str(port), "--token", TOKEN,
         "--max-users", str(args.tabs + 2)], stdout=subprocess.PIPE, stderr=subprocess.STDOUT,
        text=True)
    assert server.stdout is not None
    while "open http" not in server.stdout.readline():
        pass
    url = f"http://127.0.0.1:{port}/?token={TOKEN}"
    try:
        with sync_playwright() as p:
            browser = p.chromium.launch(executable_path=chromium,
                                        args=["--no-sandbox", "--disable-gpu"])
            started = time.perf_counter()
            pages = []
            for _ in range(args.tabs):
                page = browser.new_page(viewport={"width": 1000, "height": 700})
                page.goto(url)
                pages.append(page)
            for page in pages:
                page.wait_for_selector("body.-first-byte", timeout=120_000)
            print(f"{args.tabs} tabs open and drawn in {time.perf_counter() - started:.1f} s")
            time.sleep(3)  # every app running at 20 steps per second
            latencies, polls = [], []
            for _ in range(args.presses):
                for page in pages:
                    page.bring_to_front()  # (a background tab has no keyboard focus)
                    page.mouse.click(700, 5)  # the status line: focus the terminal
                    before = page.screenshot(clip=STATUS)
                    page.keyboard.press("v")
                    pressed = time.perf_counter()
                    while True:
                        shot_started = time.perf_counter()
                        now = page.screenshot(clip=STATUS)
                        polls.append(time.perf_counter() - shot_started)
                        if now != before:
                            break
                        if time.perf_counter() - pressed > 10:
                            raise SystemExit("bench_serve: a key press changed nothing in 10 s")
                    latencies.append(time.perf_counter() - pressed)
            apps = _children(server.pid)
            app_kib = [_rss_kib(pid) for pid in apps]
            print(f"key press to changed frame, {len(latencies)} presses over {args.tabs} tabs: "
                  f"median {1000 * statistics.median(latencies):.0f} ms, worst "
                  f"{1000 * max(latencies):.0f} ms (one poll of the screen takes "
                  f"{1000 * statistics.median(polls):.0f} ms, median)")
            print(f"memory: server {_rss_kib(server.pid) / 1024:.0f} MiB; apps "
                  f"{len(apps)}, {statistics.mean(app_kib) / 1024:.0f} MiB each (resident), "
                  f"{sum(app_kib) / 1024:.0f} MiB in all")
            print(f"load average: {' '.join(f'{x:.2f}' for x in os.getloadavg())} "
                  f"({os.cpu_count()} cores)")
            browser.close()
    finally:
        server.send_signal(signal.SIGINT)
        server.wait(30)


if __name__ == "__main__":
    main()
