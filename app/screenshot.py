"""``python -m app.screenshot``: the README's picture and animation, made in a real browser.

Starts the demo on a free port and opens Debian's Chromium (``/usr/bin/chromium``,
software WebGL) at 1400 x 850, dismisses the browser's notice that WebGL runs in
software, and applies "Push into a wall". Once the slave presses on the table it saves
``docs/screenshot.png``; then ``docs/drag_into_wall.gif``: the hand's target lifted 4 cm
and brought down into the table in steps, a frame a step (``--frames``), the status box,
the arrows and their values in every frame. ``--out DIR`` writes elsewhere;
``tests/test_browser.py`` runs it into a temporary directory and checks the pictures.
"""

from __future__ import annotations

import argparse
import time
from collections.abc import Callable
from io import BytesIO
from pathlib import Path
from typing import Any

import numpy as np

from app.cli import running_locally
from app.viewer import TeleopApp
from teleop_core import State, Teleoperator

CHROMIUM = "/usr/bin/chromium"
ARGS = [
    "--no-sandbox",
    "--disable-gpu",
    "--disable-background-networking",
    "--disable-component-update",
    "--disable-sync",
    "--no-first-run",
]
SIZE = (1400, 850)
DOCS = Path(__file__).resolve().parents[1] / "docs"
LIFT, PRESS = 0.04, 0.03  # m: the target above its home at the start, and below it at the end


def image(page: Any) -> Any:
    """The page as a PIL image (software WebGL can take seconds for a frame)."""
    from PIL import Image

    return Image.open(BytesIO(page.screenshot(timeout=120_000))).convert("RGB")


def dismiss_notices(page: Any) -> int:
    """Close every notification the page shows (the software-WebGL notice); how many."""
    buttons = page.locator(".mantine-Notification-closeButton")
    count = buttons.count()
    for _ in range(count):
        buttons.nth(0).click()
        time.sleep(0.3)
    return count


def settle(tele: Teleoperator, until: Callable[[State], Any], seconds: float = 10.0) -> bool:
    """Wait up to ``seconds`` for ``until(state)``."""
    end = time.monotonic() + seconds
    while time.monotonic() < end:
        if until(tele.state):
            return True
        time.sleep(0.1)
    return False


def capture(
    app: TeleopApp, tele: Teleoperator, page: Any, out: Path, frames: int = 12
) -> tuple[Path, Path]:
    """The screenshot and the animation of a push into a wall (see the module)."""
    out.mkdir(parents=True, exist_ok=True)
    time.sleep(2.0)
    dismiss_notices(page)
    app.apply_preset("Push into a wall")
    if not settle(tele, lambda s: len(s.contacts) > 0 and np.linalg.norm(s.contact_force) > 5):
        raise RuntimeError("the slave did not press on the table")
    time.sleep(3.0)  # the arms at rest on it, a few frames drawn
    dismiss_notices(page)
    png = out / "screenshot.png"
    image(page).save(png)
    home = app.home
    down = np.linspace(LIFT, -PRESS, frames)
    shots = []
    for k, dz in enumerate(np.concatenate([[LIFT], down, [-PRESS, -PRESS]])):
        app.set_hand_target(home.hand_target_position + [0.0, 0.0, dz], home.hand_target_wxyz)
        time.sleep(1.5 if k == 0 else 0.4)
        shot = image(page)
        shots.append(shot.resize((shot.width // 2, shot.height // 2)))
    gif = out / "drag_into_wall.gif"
    shots[0].save(gif, save_all=True, append_images=shots[1:], duration=300, loop=0, optimize=True)
    return png, gif


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(
        prog="python -m app.screenshot", description=__doc__.split("\n")[0]
    )
    parser.add_argument("--out", type=Path, default=DOCS, help="where to write (default docs/)")
    parser.add_argument("--frames", type=int, default=12, help="frames of the push (12)")
    args = parser.parse_args(argv)
    from playwright.sync_api import sync_playwright

    with running_locally() as (tele, _, _, app, port), sync_playwright() as p:
        browser = p.chromium.launch(executable_path=CHROMIUM, args=ARGS, headless=True)
        page = browser.new_page(viewport={"width": SIZE[0], "height": SIZE[1]})
        page.goto(f"http://127.0.0.1:{port}")
        page.wait_for_selector("canvas", timeout=60_000)
        time.sleep(8.0)  # the first frames, drawn in software
        for path in capture(app, tele, page, args.out, args.frames):
            print(f"wrote {path}")
        browser.close()
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
