"""``python -m app.measure``: the demo's real-time figures with a browser connected.

Starts the app on a free port, connects one headless Chromium (Playwright, Debian's
``/usr/bin/chromium``), lets it run with the plots streaming, and prints the
real-time factor over the run, the worst lag behind wall time, and the rate at which
the scene was published. ``--seconds`` (default 60) and ``--control-period``.
"""

from __future__ import annotations

import argparse
import json
import socket
import sys
import time

ARGS = ["--no-sandbox", "--disable-gpu", "--disable-background-networking",
        "--disable-component-update", "--disable-sync", "--no-first-run"]  # fmt: skip


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(prog="python -m app.measure", description=__doc__.split("\n")[0])
    p.add_argument("--seconds", type=float, default=60.0, help="how long to measure (default 60)")
    p.add_argument(
        "--control-period", type=float, default=1e-3, help="T in seconds (default 0.001)"
    )
    args = p.parse_args(argv)
    from playwright.sync_api import sync_playwright

    from app.cli import build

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
        time.sleep(args.seconds)
        frames, sim, wall = app.frames - frames0, tele.time - sim0, time.perf_counter() - wall0
        status = loop.status()
        browser.close()
    app.stop()
    loop.stop()
    server.stop()
    result = {"seconds": wall, "control_period_s": args.control_period,
              "real_time_factor": sim / wall, "max_lag_ms": status.max_lag * 1e3,
              "publish_hz": frames / wall, "control_rate_hz": status.control_rate}  # fmt: skip
    print(json.dumps(result, indent=2))
    return 0


if __name__ == "__main__":
    sys.exit(main())
