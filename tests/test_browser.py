"""The demo in a real browser: Debian's Chromium driven by Playwright (software WebGL).

Needs /usr/bin/chromium (``apt-get install chromium``); ``.ci/run`` installs it.
"""

from __future__ import annotations

import os
import re
import shutil
import time
from pathlib import Path

import numpy as np
import pytest

from app.cli import running_locally

CHROMIUM = "/usr/bin/chromium"
ARGS = [
    "--no-sandbox",
    "--disable-gpu",
    "--disable-background-networking",
    "--disable-component-update",
    "--disable-sync",
    "--no-first-run",
]
# TELEOP_SCREENSHOT=1 refreshes the README's picture from this test (python -m app.screenshot
# makes it and the animation, as test_the_readme_pictures_are_made_by_a_script does)
SCREENSHOT = Path(__file__).resolve().parents[1] / "docs" / "screenshot.png"

pytestmark = [
    pytest.mark.slow,
    pytest.mark.skipif(
        shutil.which(CHROMIUM) is None,
        reason="Debian's chromium is not installed (apt-get install chromium)",
    ),
]


def master_pixels(image: np.ndarray) -> np.ndarray:
    """Row/column of pixels of the master's steel blue, as lit (not the gizmo's vivid blue)."""
    r, g, b = (image[..., i].astype(int) for i in range(3))
    return np.argwhere((b - r > 30) & (b - r < 120) & (b > g + 10))


def slave_pixels(image: np.ndarray) -> np.ndarray:
    """Row/column of pixels of the slave's orange, as lit."""
    r, g, b = (image[..., i].astype(int) for i in range(3))
    return np.argwhere((r - b > 80) & (r > 150) & (g > 100))


def gizmo_green_pixels(image: np.ndarray) -> np.ndarray:
    """Row/column of pixels of the gizmo's y-axis arrow (vivid green)."""
    r, g, b = (image[..., i].astype(int) for i in range(3))
    return np.argwhere((g - r > 60) & (g - b > 30) & (g > 150))


def scene_region(image: np.ndarray) -> np.ndarray:
    """The 3D view: left of the control panel, below the browser's orange-edged notice
    that WebGL runs in software."""
    return image[170:, : int(image.shape[1] * 0.7)]


def screenshot(page) -> np.ndarray:
    from io import BytesIO

    from PIL import Image

    # software WebGL on a busy 2-core machine can take tens of seconds for one frame
    return np.asarray(Image.open(BytesIO(page.screenshot(timeout=120_000))).convert("RGB"))


@pytest.fixture(scope="module")
def demo():
    with running_locally() as (tele, _, _, app, port):
        yield tele, app, f"http://127.0.0.1:{port}"


@pytest.fixture(scope="module")
def page(demo):
    from playwright.sync_api import sync_playwright

    _, _, url = demo
    with sync_playwright() as p:
        browser = p.chromium.launch(executable_path=CHROMIUM, args=ARGS, headless=True)
        page = browser.new_page(viewport={"width": 1400, "height": 850})
        page.goto(url)
        page.wait_for_selector("canvas", timeout=60_000)
        deadline = time.time() + 60
        while time.time() < deadline:  # software WebGL takes a while for the first frame
            image = scene_region(screenshot(page))
            if len(slave_pixels(image)) > 400 and len(master_pixels(image)) > 150:
                break
            time.sleep(1.0)
        yield page
        browser.close()


def test_the_page_shows_both_arms(page, tmp_path):
    image = screenshot(page)
    height, width, _ = image.shape
    scene = scene_region(image)
    master, slave = master_pixels(scene), slave_pixels(scene)
    assert len(master) > 150, f"{len(master)} master-blue pixels"
    assert len(slave) > 400, f"{len(slave)} slave-orange pixels"
    # the operator's station is left of the remote site, as the scene places them
    assert np.median(master[:, 1]) < np.median(slave[:, 1])
    page.screenshot(
        path=str(SCREENSHOT if os.environ.get("TELEOP_SCREENSHOT") else tmp_path / "page.png"),
        timeout=120_000,
    )


def test_add_environment_wall_creates_it_in_the_simulation(page, demo):
    tele, _, _ = demo
    before = len(tele.walls)
    page.get_by_text("Walls", exact=True).click()
    page.get_by_role("button", name="Add environment wall").click()
    deadline = time.time() + 10
    while len(tele.walls) == before and time.time() < deadline:
        time.sleep(0.1)
    assert len(tele.walls) == before + 1
    assert next(reversed(tele.walls.values())).kind == "environment"
    page.get_by_text("Control", exact=True).click()


def open_tab(page, app, url: str, width: int = 1400, height: int = 850):
    """Another tab in ``page``'s browser, at ``url``: (its page, its client id once viser
    has it, within 60 s)."""
    tab = page.context.browser.new_page(viewport={"width": width, "height": height})
    before = set(app.server.get_clients())
    tab.goto(url)
    tab.wait_for_selector("canvas", timeout=60_000)
    deadline = time.time() + 60
    while time.time() < deadline and not set(app.server.get_clients()) - before:
        time.sleep(0.5)
    return tab, max(set(app.server.get_clients()) - before)


def project(camera, points, width: int, height: int) -> np.ndarray:
    """World points (k, 3) to pixel (column, row), with viser's OpenCV camera convention."""
    from teleop_core.math.euler_parameters import to_matrix

    R = to_matrix(camera.wxyz)  # camera to world; +z looks forward, +y is down
    local = (np.asarray(points) - camera.position) @ R
    focal = 0.5 * height / np.tan(0.5 * camera.fov)
    return np.stack(
        [
            width / 2 + focal * local[:, 0] / local[:, 2],
            height / 2 + focal * local[:, 1] / local[:, 2],
        ],
        axis=1,
    )


def test_dragging_the_gizmo_with_the_mouse_moves_the_master(page, demo):
    from teleop_core.math.euler_parameters import to_matrix

    tele, app, _ = demo
    app.home_target()
    time.sleep(1.0)
    start = tele.state
    image = screenshot(page)
    height, width, _ = image.shape
    camera = next(iter(app.server.get_clients().values())).camera
    # the gizmo's green (y) arrow, from its centre out along the target's local y axis
    centre = np.asarray(app.gizmo.position)
    axis = to_matrix(app.gizmo.wxyz)[:, 1]
    (c0, r0), (c1, r1) = project(camera, [centre, centre + 0.3 * axis], width, height)
    green = gizmo_green_pixels(image)
    along = (green[:, 1] - c0) * (c1 - c0) + (green[:, 0] - r0) * (r1 - r0)
    length = np.hypot(c1 - c0, r1 - r0)
    t = along / length**2
    off = np.abs((green[:, 1] - c0) * (r1 - r0) - (green[:, 0] - r0) * (c1 - c0)) / length
    on_arrow = green[(t > 0.3) & (t < 1.2) & (off < 8)]
    assert len(on_arrow) > 5, "the gizmo's y arrow is not where the camera says it is"
    row, col = np.median(on_arrow, axis=0)
    step = np.array([c1 - c0, r1 - r0]) / length
    page.mouse.move(col, row)
    page.mouse.down()
    for k in range(1, 13):
        page.mouse.move(col + step[0] * 5 * k, row + step[1] * 5 * k, steps=2)
        time.sleep(0.05)
    page.mouse.up()
    time.sleep(2.0)
    s = tele.state
    moved_target = np.linalg.norm(s.hand_target_position - start.hand_target_position)
    moved_master = np.linalg.norm(s.master.tool_position - start.master.tool_position)
    moved_slave = np.linalg.norm(s.slave.tool_position - start.slave.tool_position)
    assert moved_target > 0.01, f"the target moved {moved_target * 1e3:.1f} mm"
    assert moved_master > 0.005 and moved_slave > 0.01


def test_the_plots_tab_is_in_seconds_with_a_torque_plot_per_arm(page):
    """In the browser's uPlot charts (viser's test points): no x axis is a time scale, and
    each arm's joint torques are plotted against their limits."""
    page.get_by_text("Plots", exact=True).click()
    deadline, charts = time.time() + 30, []
    while time.time() < deadline and len(charts) < 5:
        time.sleep(1.0)
        charts = page.evaluate("""() => Object.values(window.__viserTestpoints?.uplots ?? {})
            .map(({chart}) => ({title: chart.root.querySelector('.u-title')?.textContent ?? '',
                                time: chart.scales.x.time, xmin: chart.scales.x.min,
                                xmax: chart.scales.x.max, ymax: chart.scales.y.max}))""")
    page.get_by_text("Control", exact=True).click()
    titles = [c["title"] for c in charts]
    assert sum("joint torques" in t for t in titles) == 2, titles
    for chart in charts:
        assert chart["time"] is False, chart
        assert chart["xmin"] == -10 and chart["xmax"] == 0, chart  # the last 10 s
        assert chart["ymax"] >= 0.01, chart  # a floor under y: micro-noise is not magnified


def test_the_z_width_button_shows_progress_then_its_picture(page, demo, monkeypatch):
    """In the Plots tab, "Z-width" (a 3 x 2 grid here) runs in the background: the page
    shows its progress line, then the map as an image, and its summary."""
    import app.studies as studies

    monkeypatch.setattr(studies, "ZWIDTH_GRID", (3, 2))
    monkeypatch.setattr(studies, "ZWIDTH_SECONDS", 0.5)
    _, app, _ = demo
    page.get_by_text("Plots", exact=True).click()
    try:
        page.get_by_role("button", name="Z-width", exact=True).click()
        page.get_by_text("Cancel study").wait_for(timeout=30_000)  # shown while it runs
        page.get_by_text(re.compile(r"of 6 walls decay")).wait_for(timeout=120_000)
        sizes = page.evaluate("""() => [...document.querySelectorAll('img')]
            .map(i => [i.naturalWidth, i.naturalHeight])""")
        assert any(w >= 500 and h >= 300 for w, h in sizes), sizes  # the map's PNG
        assert app.last_notification[0] == "Z-width ready"
    finally:
        page.get_by_text("Control", exact=True).click()


@pytest.mark.parametrize("size", [(1400, 850)])  # 1920 x 1080 left out: CI's 15 minutes
def test_the_start_view_frames_both_arms_clear_of_the_panel(page, demo, size, tmp_path):
    """At the window size, every corner of both arms' bounding boxes (and of their
    furniture) projects inside the canvas and left of the control panel; the screenshot
    shows both arms' colours there."""
    from app.scene import site_corners

    tele, app, url = demo
    width, height = size
    opened, client_id = open_tab(page, app, url, width, height)
    try:
        page, client = opened, app.server.get_clients()[client_id]
        deadline = time.time() + 60
        while time.time() < deadline:  # software WebGL takes a while for the first frame
            image = screenshot(page)
            seen = image[int(0.2 * height) :, : int(0.6 * width)]
            if len(slave_pixels(seen)) > 400 and len(master_pixels(seen)) > 150:
                break
            time.sleep(1.0)
        panel = page.evaluate("""() => {  // the control panel's left edge, page px
            const boxes = Array.from(document.querySelectorAll('.mantine-Paper-root'))
                .map(e => e.getBoundingClientRect()).filter(r => r.height > 300);
            return Math.min(...boxes.map(r => r.left));
        }""")
        from PIL import Image

        Image.fromarray(image).save(tmp_path / f"start-{width}.png")  # the frame judged
    finally:
        opened.close()
    assert width * 0.6 < panel < width, panel
    camera = client.camera
    to_css = width / camera.image_width  # the canvas's drawing pixels to the page's
    _, poses = tele.latest()
    for site in ("operator", "remote"):
        uv = (
            project(
                camera,
                site_corners(tele.plant.model, poses, site),
                camera.image_width,
                camera.image_height,
            )
            * to_css
        )
        assert uv[:, 0].min() >= 0 and uv[:, 0].max() <= panel, (
            site,
            uv[:, 0].min(),
            uv[:, 0].max(),
        )
        assert uv[:, 1].min() >= 0 and uv[:, 1].max() <= height, (
            site,
            uv[:, 1].min(),
            uv[:, 1].max(),
        )
    seen = image[int(0.2 * height) :, : int(panel)]
    assert len(master_pixels(seen)) > 150 and len(slave_pixels(seen)) > 400


def test_the_readme_pictures_are_made_by_a_script(page, demo, tmp_path):
    """``app.screenshot.capture`` (``python -m app.screenshot``) makes the README's picture
    and animation: both arms, the slave on the table, the arrows with their values, and
    no notice or warning over the scene."""
    from PIL import Image

    from app.screenshot import capture

    tele, app, _ = demo
    png, gif = capture(app, tele, page, tmp_path, frames=2)
    assert page.locator(".mantine-Notification-root").count() == 0  # the notices dismissed
    assert "warning" not in app.status_line(tele.state)
    image = np.asarray(Image.open(png).convert("RGB"))
    seen = image[:, : int(image.shape[1] * 0.7)]
    assert len(master_pixels(seen)) > 150 and len(slave_pixels(seen)) > 400
    assert tele.state.contacts and np.linalg.norm(tele.state.contact_force) > 5
    with Image.open(gif) as animation:
        assert animation.n_frames == 2 + 3
    app.apply_preset("Free motion")


ARROW_INPUT = (
    "xpath=//label[text()='Arrow length (mm per N)']"
    "/ancestor::div[contains(@class, 'mantine-Flex-root')][1]//input"
)  # its number


def test_one_tabs_arrow_length_leaves_another_tabs_alone(page, demo):
    """Two browser tabs: the arrow length typed into one is that tab's own; the other's
    control and arrows keep theirs."""
    tele, app, url = demo
    other, client_id = open_tab(page, app, url)
    try:
        mine = app.tabs[client_id]
        field = other.locator(ARROW_INPUT).last
        field.fill("30")
        field.press("Enter")
        deadline = time.time() + 20
        while time.time() < deadline and mine.state.arrow_mm_per_N != 30.0:
            time.sleep(0.2)
        assert mine.state.arrow_mm_per_N == 30.0
        others = [v for v in app.tabs.all() if v is not mine]
        assert others and all(v.state.arrow_mm_per_N == 10.0 for v in others)
        assert page.locator(ARROW_INPUT).last.input_value() == "10"
    finally:
        other.close()


def test_record_download_and_load_in_a_new_server_replays_it_exactly(page, demo, tmp_path):
    """Last in this module (the replay replaces the demo's loop): Record and Stop in the
    browser, Download recording, then Load recording in another server's page; played to
    its end, its joints are the recording's own, to the bit."""
    from app.cli import running_locally
    from teleop_core.record.recording import Recording

    tele, app, _ = demo
    page.get_by_text("Control", exact=True).click()
    page.get_by_role("button", name="Record", exact=True).click()
    deadline = time.time() + 20
    while tele.recording is None and time.time() < deadline:
        time.sleep(0.1)
    t0 = tele.time
    while tele.time < t0 + 1.0:
        time.sleep(0.1)
    page.get_by_role("button", name="Stop recording").click()
    with page.expect_download(timeout=30_000) as download:
        page.get_by_role("button", name="Download recording").click()
    path = tmp_path / "session.json"
    download.value.save_as(path)
    recording = Recording.load(path)
    assert recording.seconds >= 1.0
    browser = page.context.browser
    page.close()  # the last test here: one page at a time rendering in software
    with running_locally() as (_, _, _, other, port):
        tab = browser.new_page(viewport={"width": 1000, "height": 700})
        tab.goto(f"http://127.0.0.1:{port}")
        tab.wait_for_selector("canvas", timeout=60_000)
        with tab.expect_file_chooser(timeout=30_000) as chooser:
            tab.get_by_role("button", name="Load recording", exact=True).click()
        chooser.value.set_files(str(path))
        session = other.session
        deadline = time.time() + 60
        while time.time() < deadline and not (session.replay and session.loop.paused):
            time.sleep(0.2)
        replayer = session.replay[0]
        assert replayer.tick == recording.header["end_tick"]
        assert replayer.deviation() == 0.0
        tab.get_by_role("button", name="Take over here").wait_for(timeout=30_000)
        tab.close()
