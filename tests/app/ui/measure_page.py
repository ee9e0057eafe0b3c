"""Measure the maze page: frames per second a headless browser receives, and the server's CPU.

Not a test (speed is measured, not asserted). Starts `romeo-maze play ARGS` on a free port, opens
the page in Debian's headless Chromium (software WebGL: no GPU), waits `--warmup` seconds, then
for `--seconds` counts the eye-view image updates the page receives and reads the server
process's CPU time from /proc/PID/stat (user + system, all threads):

    python -m tests.app.ui.measure_page [--width 1200 --height 800] [--seconds 10] -- --no-robot

Prints one JSON object: browser_fps, server_cpu_percent_of_one_core, load_average_1min, args.
"""

from __future__ import annotations

import argparse
import json
import os
import tempfile
import time
from pathlib import Path

from tests.app.ui.conftest import CHROMIUM, start_play
from tests.app.ui.page import COUNT_FRAMES


def cpu_seconds(pid: int) -> float:
    """User + system CPU time (s) of process `pid`, all threads."""
    with open(f"/proc/{pid}/stat") as f:
        fields = f.read().rsplit(")", 1)[1].split()
    return (int(fields[11]) + int(fields[12])) / os.sysconf("SC_CLK_TCK")


def measure(play_args: list[str], *, width: int, height: int, seconds: float, warmup: float) -> dict:
    from playwright.sync_api import sync_playwright

    play = start_play(Path(tempfile.mkdtemp()), *play_args, timeout=120)
    try:
        with sync_playwright() as p:
            browser = p.chromium.launch(executable_path=CHROMIUM, args=[
                "--headless", "--no-sandbox", "--disable-gpu", "--disable-background-networking"])
            page = browser.new_page(viewport={"width": width, "height": height})
            page.goto(play.url, timeout=60_000)
            page.get_by_text("asked tilt:").first.wait_for(timeout=60_000)
            time.sleep(warmup)
            page.evaluate(COUNT_FRAMES)
            c0, t0 = cpu_seconds(play.proc.pid), time.perf_counter()
            time.sleep(seconds)
            dt = time.perf_counter() - t0
            frames = page.evaluate("window.__frames")
            cpu = cpu_seconds(play.proc.pid) - c0
            browser.close()
    finally:
        play.interrupt(30)
    return {"browser_fps": round(frames / dt, 1), "server_cpu_percent_of_one_core": round(100 * cpu / dt),
            "load_average_1min": round(os.getloadavg()[0], 2), "viewport": f"{width}x{height}", "args": play_args}


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--width", type=int, default=1200)
    parser.add_argument("--height", type=int, default=800)
    parser.add_argument("--seconds", type=float, default=10.0)
    parser.add_argument("--warmup", type=float, default=8.0)
    parser.add_argument("play_args", nargs="*", help="arguments of romeo-maze play (after --)")
    args = parser.parse_args()
    print(json.dumps(measure(args.play_args, width=args.width, height=args.height, seconds=args.seconds,
                             warmup=args.warmup)))


if __name__ == "__main__":
    main()
