"""The app's speed, headless: start-up, grid redraw, fast-forward throughput.

Run: ``python benchmarks/bench_tui.py``. Each figure is a median over repeats, printed
beside a baseline measured in the same run (the machine is shared and noisy).
"""

from __future__ import annotations

import asyncio
import statistics
import subprocess
import sys
import time
from typing import Any

CHILD = """
import time, sys
t0 = float(sys.argv[1])
from tui.ui.app import TabrlApp
from tui.lab.config import ExperimentConfig
from tui.lab.simulation import Simulation

async def first_frame(pilot):
    await pilot.pause()
    print(time.time() - t0)
    pilot.app.exit()

TabrlApp(Simulation(ExperimentConfig()), paused=True).run(headless=True, auto_pilot=first_frame)
"""


def startup(repeats: int) -> tuple[float, float, float]:
    """Median seconds: bare python, imports alone, launch to first frame."""
    def timed(code: str, *args: str) -> float:
        t0 = time.time()
        out = subprocess.run([sys.executable, "-c", code, str(t0), *args],
                             capture_output=True, text=True, check=True)
        return float(out.stdout.strip().splitlines()[-1]) if "print" in code else time.time() - t0

    bare = statistics.median(timed("pass") for _ in range(repeats))
    imports = statistics.median(
        timed("import textual.app, gymnasium") for _ in range(repeats))
    first = statistics.median(timed(CHILD) for _ in range(repeats))
    return bare, imports, first


def _time_the_view_key(app: Any) -> list[float]:
    """A list that gets the time each v is handled (its action wrapped)."""
    handled: list[float] = []
    original = app.lab.grids.next_view  # (v's action: the grids part's next_view)

    def timed_view() -> None:
        handled.append(time.perf_counter())
        original()

    app.lab.grids.next_view = timed_view
    return handled


async def in_app(seconds: float) -> dict[str, float]:
    import agents
    import envs
    from tui.lab.config import ExperimentConfig
    from tui.lab.simulation import Simulation
    from tui.ui.app import TabrlApp
    from tui.ui.widgets.grid import GridView

    # baseline: agents.train alone, the same chunks the app runs
    env = envs.make("cliff")
    lanes = [agents.make_agent(n, 48, 4, alpha=0.5, gamma=1.0, epsilon=0.1)
             for n in ("q-learning", "sarsa")]
    steps, started = 0, time.perf_counter()
    seed = 0
    while time.perf_counter() - started < seconds:
        for agent in lanes:
            steps += agents.train(env, agent, 10, seed=seed).updates
            seed += 1
    train_rate = steps / (time.perf_counter() - started)

    import agents
    from agents.batch import warm_up

    # fast-forward uses the batch engine once it is loaded for every lane's agent
    warm_up(*(agents.make_agent(n, 1, 1) for n in ("q-learning", "sarsa")))
    app = TabrlApp(Simulation(ExperimentConfig()), paused=True, show_rates=False)
    figures: dict[str, float] = {"train_rate": train_rate}
    async with app.run_test(size=(120, 40)) as pilot:
        app.simulation.fast_forward(200)
        app.lab.refresh_all()
        await pilot.pause()
        grids = list(app.query(GridView))
        times = []
        for _ in range(200):
            t = time.perf_counter()
            for grid in grids:
                grid._lines = None
                for y in range(grid.size.height):
                    grid.render_line(y)
            times.append(time.perf_counter() - t)
        figures["redraw_ms"] = statistics.median(times) * 1000
        # fast-forward with keys pressed while it runs
        before = app.simulation.total_steps
        await pilot.press("f")
        started = time.perf_counter()
        latencies = []
        handled = _time_the_view_key(app)
        while time.perf_counter() - started < seconds:
            sent = time.perf_counter()
            await pilot.press("v")
            if handled:
                latencies.append(handled.pop() - sent)
            await pilot.pause(0.05)
        elapsed = time.perf_counter() - started
        await pilot.press("f")
        figures["fast_rate"] = (app.simulation.total_steps - before) / elapsed
        figures["key_ms_median"] = statistics.median(latencies) * 1000
        figures["key_ms_max"] = max(latencies) * 1000
    return figures


NOPATH = "name = \"No path\"\ngrid = '''\nS.#..\n..#.G\n'''\n"


async def keys_behind_a_long_episode(seconds: float) -> dict[str, float]:
    """Keys during fast-forward on the Python path (the engine not loaded yet) where every
    episode runs 100,000 steps (no path reaches the goal): from a key posted to its action,
    and from f (stop) to the simulation back in the app's hands."""
    import tempfile
    from pathlib import Path

    from textual import events

    import agents.batch
    from tui.lab.config import ExperimentConfig
    from tui.lab.simulation import Simulation
    from tui.ui.app import TabrlApp

    folder = Path(tempfile.mkdtemp())
    (folder / "nopath.toml").write_text(NOPATH, encoding="utf-8")
    ready, warm = agents.batch.ready, agents.batch.warm_up
    agents.batch.ready = lambda template=None: False  # type: ignore[assignment]
    agents.batch.warm_up = lambda *templates: None  # type: ignore[assignment]
    try:
        app = TabrlApp(Simulation(ExperimentConfig(env=f"map:{folder / 'nopath.toml'}")),
                       paused=True, show_rates=False)
        async with app.run_test(size=(120, 40)) as pilot:
            handled = _time_the_view_key(app)
            stops, latencies = [], []
            started = time.perf_counter()
            while time.perf_counter() - started < seconds:
                await pilot.press("f")
                await asyncio.sleep(0.3)  # well inside a 100,000-step episode
                for _ in range(5):
                    sent = time.perf_counter()
                    app.post_message(events.Key("v", "v"))
                    while not handled:
                        await asyncio.sleep(0.0005)
                    latencies.append(handled.pop() - sent)
                    await asyncio.sleep(0.05)
                sent = time.perf_counter()
                app.post_message(events.Key("f", "f"))
                while app.lab.fast or app.lab.fast_running:
                    await asyncio.sleep(0.0005)
                stops.append(time.perf_counter() - sent)
        episode = app.simulation.lanes[0].history.steps / max(app.simulation.lanes[0].episode, 1)
    finally:
        agents.batch.ready, agents.batch.warm_up = ready, warm  # type: ignore[assignment]
    return {"key_ms_median": statistics.median(latencies) * 1000,
            "key_ms_max": max(latencies) * 1000, "stop_ms_median": statistics.median(stops) * 1000,
            "stop_ms_max": max(stops) * 1000, "keys": len(latencies), "episode": episode}


async def keys_during_an_average(runs: int) -> dict[str, float]:
    """The background average (A): the process's CPU seconds per wall second while it runs
    and after it ends (the app running at its normal speed), and how long a key waits
    while it runs."""
    import agents
    from agents.batch import warm_up
    from tui.lab.config import ExperimentConfig
    from tui.lab.scenario import About
    from tui.lab.simulation import Simulation
    from tui.ui.app import TabrlApp

    warm_up(*(agents.make_agent(n, 1, 1) for n in ("q-learning", "sarsa")))
    app = TabrlApp(Simulation(ExperimentConfig()), paused=False, show_rates=False,
                   about=About(episodes=500))
    figures: dict[str, float] = {}
    async with app.run_test(size=(120, 40)) as pilot:
        await pilot.pause(0.5)
        cpu, wall = time.process_time(), time.perf_counter()
        await pilot.pause(1.0)
        figures["cpu_idle"] = (time.process_time() - cpu) / (time.perf_counter() - wall)
        app.lab.average = runs
        handled = _time_the_view_key(app)
        latencies, lags = [], []
        cpu, wall = time.process_time(), time.perf_counter()
        while len(app.lab.plots.averages) < 2 and time.perf_counter() - wall < 120:
            sent = time.perf_counter()
            await pilot.press("v")
            if handled:
                latencies.append(handled.pop() - sent)
            for _ in range(5):  # how late the event loop wakes from a 10 ms sleep
                t = time.perf_counter()
                await asyncio.sleep(0.01)
                lags.append(time.perf_counter() - t - 0.01)
        figures["average_s"] = time.perf_counter() - wall
        figures["lag_ms_median"] = statistics.median(lags) * 1000
        figures["lag_ms_max"] = max(lags) * 1000
        figures["cpu_during"] = (time.process_time() - cpu) / figures["average_s"]
        cpu, wall = time.process_time(), time.perf_counter()
        await pilot.pause(1.0)
        figures["cpu_after"] = (time.process_time() - cpu) / (time.perf_counter() - wall)
    figures["key_ms_median"] = statistics.median(latencies) * 1000 if latencies else 0.0
    figures["key_ms_max"] = max(latencies) * 1000 if latencies else 0.0
    figures["keys"] = len(latencies)
    return figures


#: each key the lab answers, measured paused at 120x40: (key, the key that undoes it)
KEYS = (("n", ""), ("e", ""), ("v", ""), ("m", ""), ("h", ""), ("g", "g"), ("o", "o"),
        ("tab", ""), ("down", ""), ("k", "k"), ("z", "z"), ("s", "escape"),
        ("question_mark", "escape"), ("i", "escape"), ("a", "escape"), ("d", "escape"),
        ("space", "space"), ("plus", "minus"), ("A", "A"), ("r", ""))


async def each_key(repeats: int) -> list[tuple[str, float, float, float]]:
    """(key, first time ms, median ms, max ms) from a key posted to the first frame drawn
    after it (its first visible effect: Textual's display hooked), for each of KEYS (the
    key that undoes it between, not timed), paused on the cliff after 100 episodes of
    Q-learning and SARSA, at 120x40. The first time a dialog opens it is composed; later
    it is shown again."""
    from textual import events

    from tui.lab.config import ExperimentConfig
    from tui.lab.simulation import Simulation
    from tui.ui.app import TabrlApp

    app = TabrlApp(Simulation(ExperimentConfig()), paused=True, show_rates=False)
    frames: list[float] = []  # (toasts shown: d's answer on the cliff is one)
    display = app._display

    def timed_display(screen: Any, renderable: Any) -> None:
        if renderable is not None:
            frames.append(time.perf_counter())
        display(screen, renderable)

    app._display = timed_display  # type: ignore[method-assign]
    out = []
    async with app.run_test(size=(120, 40), notifications=True) as pilot:
        app.simulation.fast_forward(100)
        app.lab.refresh_all()
        await pilot.pause()
        for key, undo in KEYS:
            times = []
            for _ in range(repeats):
                await pilot.pause(0.1)
                frames.clear()
                sent = time.perf_counter()
                app.post_message(events.Key(key, key if len(key) == 1 else None))
                while not frames and time.perf_counter() - sent < 5:
                    await asyncio.sleep(0.0005)
                times.append(((frames[0] if frames else time.perf_counter()) - sent) * 1000)
                await pilot.pause(0.2)
                if undo:
                    await pilot.press(undo)
                    await pilot.pause()
            out.append((key, times[0], statistics.median(times), max(times)))
    return out


def main() -> None:
    keys = asyncio.run(each_key(7))
    print("each key, paused at 120x40 (Cliff Walking, Q-learning and SARSA): from the key to "
          "the first frame drawn after it, 7 times (target < 100 ms)")
    for key, first_time, median, most in sorted(keys, key=lambda k: -k[2]):
        print(f"  {key:<14} median {median:6.1f} ms   max {most:6.1f} ms   (first time "
              f"{first_time:6.1f} ms)")
    slowest = max(keys, key=lambda k: k[2])
    print(f"  the slowest: {slowest[0]}, median {slowest[2]:.1f} ms")
    bare, imports, first = startup(5)
    print("start-up, median of 5 launches")
    print(f"  python -c pass                     {bare * 1000:7.0f} ms")
    print(f"  import textual.app, gymnasium      {imports * 1000:7.0f} ms")
    print(f"  tabrl-tui to its first full frame  {first * 1000:7.0f} ms"
          f"   ({first / imports:.2f}x the imports; target < 1000 ms)")
    f = asyncio.run(in_app(3.0))
    print("in the app at 120x40 (Cliff Walking, Q-learning and SARSA)")
    print(f"  redraw both grids                  {f['redraw_ms']:7.2f} ms   (target < 5 ms)")
    print(f"  agents.train alone, 10-episode chunks {f['train_rate']:10,.0f} steps/s   1.00x")
    print(f"  fast-forward in the app (batch)    {f['fast_rate']:10,.0f} steps/s"
          f"   {f['fast_rate'] / f['train_rate']:.2f}x   (target >= 100,000)")
    print(f"  key handled during fast-forward    median {f['key_ms_median']:.0f} ms,"
          f" max {f['key_ms_max']:.0f} ms   (target < 100 ms)")
    k = asyncio.run(keys_behind_a_long_episode(4.0))
    print("fast-forward in Python where no path reaches the goal (a mean episode of "
          f"{k['episode']:,.0f} steps: 100,000, or cut by f)")
    print(f"  key handled ({k['keys']:.0f} keys)            median {k['key_ms_median']:.1f} ms,"
          f" max {k['key_ms_max']:.1f} ms   (target < 100 ms)")
    print(f"  f: the simulation back in the app  median {k['stop_ms_median']:.1f} ms,"
          f" max {k['stop_ms_max']:.1f} ms   (target < 100 ms)")
    runs = 20_000
    a = asyncio.run(keys_during_an_average(runs))
    print(f"the background average (A): {runs:,} runs x 500 episodes of each agent, the app "
          f"running at 20 steps/s")
    print(f"  CPU before it (the app alone)      {a['cpu_idle']:.2f} s per s   1.00x")
    print(f"  CPU while it runs ({a['average_s']:.1f} s)        {a['cpu_during']:.2f} s per s"
          f"   {a['cpu_during'] / max(a['cpu_idle'], 1e-9):.1f}x")
    print(f"  CPU after it                       {a['cpu_after']:.2f} s per s"
          f"   {a['cpu_after'] / max(a['cpu_idle'], 1e-9):.1f}x")
    print(f"  key handled while it runs ({a['keys']:.0f} keys)  median "
          f"{a['key_ms_median']:.1f} ms, max {a['key_ms_max']:.1f} ms   (target < 100 ms)")
    print(f"  the event loop's lag while it runs  median {a['lag_ms_median']:.1f} ms,"
          f" max {a['lag_ms_max']:.1f} ms   (target < 100 ms)")


if __name__ == "__main__":
    main()
