"""A classroom on this machine: ten browser tabs on one ``tabrl-tui serve``.

Every tab's app runs at 20 steps per second (the default speed, not paused). Press ``v``
(the next view) and time until the status line's pixels change (the view's name is there;
the stepping never changes it), by polling screenshots of that line: the figure includes
the poll's own period, printed beside it. First for one tab alone (the baseline, in the
same run), then for every tab with all ten open. Then the CPU (the server and its apps
against the browser, which here shares the two cores; in a classroom each browser is on its
own laptop) and the memory: the server's resident size and its apps', per tab. Needs
textual-serve, playwright and Debian's chromium.
Run: ``python benchmarks/bench_serve.py [--tabs 10] [--presses 5]``.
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
import tempfile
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


def _cpu_seconds(pids: list[int]) -> float:
    """user + system CPU seconds the processes have used so far."""
    tick = os.sysconf("SC_CLK_TCK")
    total = 0.0
    for pid in pids:
        try:
            fields = Path(f"/proc/{pid}/stat").read_text().rsplit(")", 1)[1].split()
        except OSError:
            continue
        total += (int(fields[11]) + int(fields[12])) / tick
    return total


def _browser_pids() -> list[int]:
    out = []
    for entry in Path("/proc").iterdir():
        if entry.name.isdigit():
            try:
                if "chrom" in (entry / "comm").read_text():
                    out.append(int(entry.name))
            except OSError:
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
    # the server's output to a file: a pipe nobody reads would fill and stall the server
    log = Path(tempfile.mkdtemp(prefix="bench-serve-")) / "server.log"
    with log.open("w") as out:
        server = subprocess.Popen(
            [sys.executable, "-m", "tui", "serve", "--port", str(port), "--token", TOKEN,
             "--max-users", str(args.tabs + 2)], stdout=out, stderr=subprocess.STDOUT)
    while "open http" not in log.read_text():
        time.sleep(0.1)
    while socket.socket().connect_ex(("127.0.0.1", port)) != 0:
        time.sleep(0.1)
    url = f"http://127.0.0.1:{port}/?token={TOKEN}"
    try:
        with sync_playwright() as p:
            browser = p.chromium.launch(executable_path=chromium,
                                        args=["--no-sandbox", "--disable-gpu"])
            def open_tab() -> object:
                page = browser.new_page(viewport={"width": 1000, "height": 700})
                page.goto(url)
                return page

            def press_times(pages: list, presses: int) -> tuple[list[float], list[float], int]:
                latencies, polls, lost = [], [], 0
                for _ in range(presses):
                    for page in pages:
                        page.bring_to_front()  # (a background tab has no keyboard focus)
                        page.focus(".xterm-helper-textarea")  # the terminal's keyboard input
                        before = page.screenshot(clip=STATUS)
                        page.keyboard.press("v")
                        pressed = time.perf_counter()
                        while True:
                            shot_started = time.perf_counter()
                            now = page.screenshot(clip=STATUS)
                            polls.append(time.perf_counter() - shot_started)
                            if now != before:
                                latencies.append(time.perf_counter() - pressed)
                                break
                            if time.perf_counter() - pressed > 30:
                                lost += 1
                                page.screenshot(path=f"bench_serve_lost_{lost}.png")
                                break
                return latencies, polls, lost

            # the baseline, in the same run: one tab alone
            first = open_tab()
            first.wait_for_selector("body.-first-byte", timeout=120_000)  # type: ignore[attr-defined]
            time.sleep(3)
            alone, alone_polls, _ = press_times([first], 3 * args.presses)
            started = time.perf_counter()
            pages = [first] + [open_tab() for _ in range(args.tabs - 1)]
            for page in pages:
                page.wait_for_selector("body.-first-byte", timeout=120_000)  # type: ignore[attr-defined]
            print(f"{args.tabs - 1} more tabs open and drawn in {time.perf_counter() - started:.1f} s")
            time.sleep(3)  # every app running at 20 steps per second
            # who uses the machine while all tabs run: the server and its apps, or the browser
            served = [server.pid, *_children(server.pid)]
            cpu_served, cpu_browser = _cpu_seconds(served), _cpu_seconds(_browser_pids())
            window = time.perf_counter()
            time.sleep(10)
            window = time.perf_counter() - window
            share_served = (_cpu_seconds(served) - cpu_served) / window
            share_browser = (_cpu_seconds(_browser_pids()) - cpu_browser) / window
            print(f"CPU over {window:.0f} s, all tabs stepping at 20 steps/s: the server and its "
                  f"apps {100 * share_served:.0f}% of one core ({100 * share_served / args.tabs:.1f}% "
                  f"per tab), the browser (all tabs, on the same machine here) "
                  f"{100 * share_browser:.0f}%")
            latencies, polls, lost = press_times(pages, args.presses)
            print(f"key press to changed frame, one tab alone: median "
                  f"{1000 * statistics.median(alone):.0f} ms, worst {1000 * max(alone):.0f} ms "
                  f"({len(alone)} presses; a poll of the screen "
                  f"{1000 * statistics.median(alone_polls):.0f} ms)")
            print(f"key press to changed frame, {len(latencies)} presses over {args.tabs} tabs: "
                  f"median {1000 * statistics.median(latencies):.0f} ms "
                  f"({statistics.median(latencies) / statistics.median(alone):.1f}x one tab), worst "
                  f"{1000 * max(latencies):.0f} ms (a poll of the screen "
                  f"{1000 * statistics.median(polls):.0f} ms)"
                  + (f"; {lost} presses changed nothing in 30 s (screenshots "
                     f"bench_serve_lost_*.png)" if lost else ""))
            apps = _children(server.pid)
            app_kib = [_rss_kib(pid) for pid in apps]
            print(f"memory: server {_rss_kib(server.pid) / 1024:.0f} MiB; apps "
                  f"{len(apps)}, {statistics.mean(app_kib) / 1024:.0f} MiB each (resident), "
                  f"{sum(app_kib) / 1024:.0f} MiB in all")
            print(f"load average: {' '.join(f'{x:.2f}' for x in os.getloadavg())} "
                  f"({os.cpu_count()} cores)")
            browser.close()
    finally:
        server.send_signal(signal.SIGINT)
        try:
            server.wait(60)
        except subprocess.TimeoutExpired:
            print("bench_serve: the server took over 60 s to stop; killed", file=sys.stderr)
            server.kill()


if __name__ == "__main__":
    main()
