"""``python -m app.measure``: the demo's real-time figures with a browser connected.

Starts the app on a free port, connects one headless Chromium (Playwright, Debian's
``/usr/bin/chromium``), lets it run with the plots streaming, and prints the
real-time factor over the run, the worst lag behind wall time, and the rate at which
the scene was published. ``--seconds`` (default 60) and ``--control-period``. With
``--study NAME`` ("Stability map", "Transparency" or "Z-width") the run is instead the
time that study takes, started as its button starts it: the loop's figures while it runs.

First, for comparison, it measures the machine itself: a process that does nothing but
wake every control period (``--baseline-seconds``, default 20) and records how far
behind its schedule the OS let it fall. The demo's lag cannot be smaller than that.
"""

from __future__ import annotations

import argparse
import json
import socket
import subprocess
import sys
import time

from app.cli import build

ARGS = [
    "--no-sandbox",
    "--disable-gpu",
    "--disable-background-networking",
    "--disable-component-update",
    "--disable-sync",
    "--no-first-run",
]


_IDLE_LOOP = """
import sys, time
period, seconds = float(sys.argv[1]), float(sys.argv[2])
start = time.perf_counter(); tick = 0; worst = 0.0
while tick * period < seconds:
    tick += 1
    delay = start + tick * period - time.perf_counter()
    if delay > 0:
        time.sleep(delay)
    worst = max(worst, time.perf_counter() - (start + tick * period))
print(worst)
"""


def machine_lag(period: float, seconds: float) -> float:
    """The worst lag (s) behind a fixed schedule of a process that does nothing else."""
    run = subprocess.run(
        [sys.executable, "-c", _IDLE_LOOP, str(period), str(seconds)],
        capture_output=True,
        text=True,
        check=True,
    )
    return float(run.stdout)


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(prog="python -m app.measure", description=__doc__.split("\n")[0])
    p.add_argument("--seconds", type=float, default=60.0, help="how long to measure (default 60)")
    p.add_argument(
        "--control-period", type=float, default=1e-3, help="T in seconds (default 0.001)"
    )
    p.add_argument(
        "--baseline-seconds",
        type=float,
        default=20.0,
        help="how long to measure the idle machine's own lag first (0: skip)",
    )
    p.add_argument(
        "--study",
        choices=["Stability map", "Transparency", "Z-width"],
        help="measure while this study of the Plots tab runs",
    )
    args = p.parse_args(argv)
    idle_lag = (
        machine_lag(args.control_period, args.baseline_seconds)
        if args.baseline_seconds > 0
        else None
    )
    from playwright.sync_api import sync_playwright

    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        port = s.getsockname()[1]
    tele, server, loop, app = build("127.0.0.1", port, control_period=args.control_period)
    loop.start()
    app.start()
    with sync_playwright() as pw:
        browser = pw.chromium.launch(executable_path="/usr/bin/chromium", args=ARGS, headless=True)
        page = browser.new_page(viewport={"width": 1400, "height": 850})
        page.goto(f"http://127.0.0.1:{port}")
        page.get_by_text("Plots", exact=True).click()  # the plots stream to this client
        time.sleep(5.0)  # the page has the scene; the loop has settled
        loop.reset_counters()
        frames0, sim0, wall0 = app.frames, tele.time, time.perf_counter()
        if args.study:
            studies = app.plots.studies
            studies.start(args.study, None)
            while studies.running and time.perf_counter() - wall0 < 600:
                time.sleep(0.05)
        else:
            time.sleep(args.seconds)
        frames, sim, wall = app.frames - frames0, tele.time - sim0, time.perf_counter() - wall0
        status = loop.status()
        browser.close()
    app.stop()
    loop.stop()
    server.stop()
    result = {
        "seconds": wall,
        "control_period_s": args.control_period,
        "real_time_factor": sim / wall,
        "max_lag_ms": status.max_lag * 1e3,
        "publish_hz": frames / wall,
        "control_rate_hz": status.control_rate,
        "idle_process_max_lag_ms": None if idle_lag is None else idle_lag * 1e3,
        "study": args.study,
        "notification": app.last_notification,
    }
    print(json.dumps(result, indent=2))
    return 0


if __name__ == "__main__":
    sys.exit(main())
