"""The browser app without a browser: CLI, server, and its callbacks driven server-side."""

from __future__ import annotations

import json
import logging
import re
import signal
import subprocess
import sys
import time
import urllib.request

import numpy as np
import pytest
from viser._gui_handles import GuiEvent
from viser._scene_handles import TransformControlsEvent

from app.cli import build
from app.presets import PRESETS
from app.viser_private import input_handles
from conftest import Client, free_port, wait_for
from teleop_core.law.gains import Gains


@pytest.fixture(scope="module")
def running():
    port = free_port()
    tele, server, loop, app = build("127.0.0.1", port)
    loop.start()
    app.start()
    yield tele, server, loop, app, port
    app.stop()
    loop.stop()
    server.stop()


def pushing(app) -> None:
    """The "Push into a wall" preset, the slave on the table after 3 s, and a frame drawn."""
    app.apply_preset("Push into a wall")
    time.sleep(3.0)
    app.render()


def click(button) -> None:
    for callback in list(button._impl.update_cb):
        callback(GuiEvent(client=None, client_id=None, target=button))


def drag(gizmo, position, wxyz=None) -> None:
    """What viser does when a browser drags a gizmo: set its pose, fire its callbacks."""
    gizmo._impl.position = np.array(position, dtype=float)  # a fresh array, as viser makes
    if wxyz is not None:
        gizmo._impl.wxyz = np.array(wxyz, dtype=float)
    for phase in ("start", "update", "end"):
        for callback in list(gizmo._impl_aux.update_cb):
            callback(TransformControlsEvent(client=None, client_id=None, target=gizmo, phase=phase))


def test_the_server_serves_the_page_on_loopback(running):
    _, server, _, _, port = running
    assert server.get_host() == "127.0.0.1"
    with urllib.request.urlopen(f"http://127.0.0.1:{port}/", timeout=5) as response:
        assert response.status == 200
        assert b"<html" in response.read().lower()


def test_the_loop_keeps_real_time(running):
    tele, _, loop, _, _ = running
    time.sleep(3.0)  # past start-up: the first frames and any first-use compilation
    t0, w0 = tele.time, time.perf_counter()
    time.sleep(3.0)
    rtf = (tele.time - t0) / (time.perf_counter() - w0)
    assert 0.9 < rtf < 1.1
    assert loop.status().control_rate > 800  # ticks/s at T = 1 ms


def test_the_add_wall_button_adds_a_wall_to_the_simulation(running):
    tele, _, _, app, _ = running
    before = set(tele.walls)
    click(app.walls.add_environment_button)
    click(app.walls.add_artificial_button)
    added = {i: w for i, w in tele.walls.items() if i not in before}
    assert sorted(w.kind for w in added.values()) == ["artificial", "environment"]
    assert set(added) <= set(app.walls.shown)  # each has its box, gizmo and folder
    for wall_id in added:
        tele.remove_wall(wall_id)
    app.walls.sync()
    assert not set(app.walls.shown) - set(tele.walls)


def test_dragging_the_gizmo_moves_the_master_and_the_slave(running):
    tele, _, _, app, _ = running
    s0 = tele.state
    goal = s0.hand_target_position + [0.0, 0.04, 0.0]
    drag(app.gizmo, goal, s0.hand_target_wxyz)
    np.testing.assert_allclose(tele.state.hand_target_position, goal)
    time.sleep(2.5)
    s = tele.state
    assert s.master.tool_position[1] - s0.master.tool_position[1] > 0.03
    assert s.slave.tool_position[1] - s0.slave.tool_position[1] > 0.06  # scale 2
    app.home_target()


def test_the_gizmo_is_clamped_to_the_masters_workspace(running):
    tele, _, _, app, _ = running
    far = tele.state.hand_target_position + [3.0, 0.0, 0.0]
    drag(app.gizmo, far)
    target = tele.state.hand_target_position
    assert np.linalg.norm(target - app.scene.shoulder) <= 0.6 + 1e-9
    np.testing.assert_allclose(app.gizmo.position, target)
    app.home_target()


def test_a_broken_scene_file_is_refused_and_changes_nothing(running):
    tele, _, _, app, _ = running
    wall = tele.add_wall(tele.state.slave.tool_position + [1.0, 0, 0], [0.1, 0.1, 0.1])
    gains, walls = tele.gains, dict(tele.walls)
    bad = [
        b"{not json",
        b'{"walls": [{"center": [0, 0], "size": [1, 1, 1]}]}',
        b'{"gains": {"K_ps": -5}}',
        b"[1, 2, 3]",
        b'{"walls": "many"}',
        json.dumps({"walls": [{"center": [0, 0, 0], "size": [1, 1, 1]}] * 40}).encode(),
        b"\xff\xfe",
    ]
    for content in bad:
        assert app.load_scene_bytes(content) is False
        assert tele.gains == gains and tele.walls.keys() == walls.keys()
    good = json.dumps({"gains": {"alpha": 1.0}, "walls": []}).encode()
    assert app.load_scene_bytes(good) is True
    assert tele.gains.alpha == 1.0 and wall not in tele.walls
    tele.set_gains(alpha=0.5)


def test_share_links_are_refused(running):
    _, server, _, _, _ = running
    assert server.request_share_url() is None
    assert server._share_tunnel is None


def test_a_frame_draws_arrows_for_every_force(running):
    tele, _, _, app, port = running
    client = Client(port)
    try:
        pushing(app)
        counts = client.tab(app).counts
        assert counts["contact"] >= 1
        assert counts["reflected"] == 1 and counts["hand"] == 1
    finally:
        client.close()
    assert "real-time factor" in app.status_line(tele.state)
    app.apply_preset("Free motion")


@pytest.mark.parametrize("name", PRESETS)
def test_every_preset_applies_and_runs(running, name):
    tele, _, loop, app, _ = running
    app.apply_preset(name)
    time.sleep(0.3)
    assert loop.status().error is None
    assert np.all(np.isfinite(tele.state.slave.q))
    app.apply_preset("Free motion")


def test_reset_and_every_preset_leave_the_status_line_true(running):
    """The loop's clock restarts with the simulation's: no 'fell 762945 ms behind', no
    real-time factor of -9.12 after a Reset or a preset (issue 11, item 5)."""
    tele, _, loop, app, _ = running
    for action in ["Reset", *PRESETS, "Reset"]:
        time.sleep(0.7)  # longer than the loop's MAX_LAG since its clock last started
        start = time.perf_counter()
        app.reset() if action == "Reset" else app.apply_preset(action)
        end = time.monotonic() + 1.0
        while time.monotonic() < end:
            line = app.status_line(tele.state)
            since = (time.perf_counter() - start) * 1e3 + 50.0  # ms: no lag can be longer
            # A busy machine may make the loop really fall behind: then the figure is true.
            behind = re.search(r"fell (\d+) ms behind", line)
            assert behind is None or float(behind.group(1)) <= since, (action, line)
            assert float(re.search(r"lag ([-\d.]+) ms", line).group(1)) <= since, (action, line)
            factor = re.search(r"real-time factor (\S+)", line).group(1)
            assert factor == "(measuring)" or 0.0 <= float(factor) < 2.0, (action, line)
            time.sleep(0.05)
    assert loop.status().error is None
    app.apply_preset("Free motion")


def test_the_render_loop_survives_a_bad_frame(running, caplog, monkeypatch):
    """A frame that fails is logged once and shown; the next frames are drawn."""
    tele, _, _, app, _ = running

    def broken():
        raise RuntimeError("a bad frame")

    with caplog.at_level(logging.ERROR, logger="app.viewer"):
        monkeypatch.setattr(tele, "body_poses", broken)
        time.sleep(1.0)  # some 30 frames fail
        shown = app.status.content
        monkeypatch.undo()
    errors = [r for r in caplog.records if r.levelno >= logging.ERROR]
    assert len(errors) == 1 and "a bad frame" in errors[0].getMessage()  # logged once
    assert "a bad frame" in shown
    frames = app.frames
    time.sleep(1.0)
    assert app.frames > frames + 5


def test_the_first_start_says_it_is_compiling(capsys):
    """A cold numba cache compiles for 20 s or more: the CLI says so at once, and then how
    long it took; a warm start says nothing unless it is slow (issue 11, item 5)."""
    from app import cli

    with cli._said_if_slow(cli.COMPILING, after=0.0, every=0.1):
        time.sleep(0.35)
    out = capsys.readouterr().out
    assert out.startswith("compiling the control law") and "still compiling" in out
    assert "compiled in" in out
    with cli._said_if_slow(cli.COMPILING, after=5.0):
        pass
    assert capsys.readouterr().out == ""
    assert isinstance(cli._kernels_cached(), bool)  # where the cache lies depends on the install


def test_help_documents_every_option():
    out = subprocess.run(
        [sys.executable, "-m", "app", "--help"], capture_output=True, text=True, check=True
    ).stdout
    for option in ("--host", "--port", "--scene", "--control-period"):
        assert option in out


@pytest.mark.parametrize(
    ("args", "message"),
    [
        (["--port", "70000"], "port"),
        (["--port", "http"], "port"),
        (["--control-period", "0.5"], "control period"),
        (["--scene", "/no/such.json"], "scene"),
    ],
)
def test_bad_flags_are_refused(args, message):
    out = subprocess.run([sys.executable, "-m", "app", *args], capture_output=True, text=True)
    assert out.returncode == 2 and message in out.stderr


def wait_for_url(proc) -> str:
    """Read the demo's output until it prints its URL (viser prints a banner first)."""
    for _ in range(50):
        line = proc.stdout.readline()
        if "Teleoperation demo at" in line or not line:
            return line
    return ""


@pytest.mark.parametrize("sig", [signal.SIGINT, signal.SIGTERM])
def test_the_demo_prints_its_url_and_stops_cleanly(sig):
    port = free_port()
    proc = subprocess.Popen(
        [sys.executable, "-m", "app", "--port", str(port)],
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
    )
    try:
        assert f"http://127.0.0.1:{port}" in wait_for_url(proc)
        proc.send_signal(sig)
        start = time.perf_counter()
        assert proc.wait(timeout=5) == 0
        assert time.perf_counter() - start < 2.0
    finally:
        proc.kill()


def test_a_non_loopback_host_is_warned_about():
    port = free_port()
    proc = subprocess.Popen(
        [sys.executable, "-m", "app", "--host", "0.0.0.0", "--port", str(port)],
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
    )
    try:
        wait_for_url(proc)
        proc.send_signal(signal.SIGINT)
        proc.wait(timeout=5)
        assert "anyone who can reach this machine" in proc.stderr.read()
    finally:
        proc.kill()


def test_the_plots_are_in_seconds_with_a_floor_under_each_y_axis(running):
    """Every live plot's x is the seconds before now, fixed at the last 10 s, not a date;
    its y always spans a set range from zero, so micro-noise draws as a flat line; each
    arm has a torque plot in % of its joints' limits, the limits drawn at +-100%."""
    from app.plots import PLOT_SECONDS

    tele, _, _, app, _ = running
    app.apply_preset("Free motion")  # the arms come to rest at home
    time.sleep(2.5)
    plots = app.plots
    live = [plots.plot_error, plots.plot_force, plots.plot_energy, *plots.plot_torque.values()]
    for plot in live:
        assert plot.scales["x"] == {"time": False, "range": (-PLOT_SECONDS, 0.0)}
        y = plot.scales["y"]["range"]
        assert y["max"]["mode"] == 1 and y["max"]["soft"] > 0 and y["min"]["soft"] <= 0
        x = plot.data[0]
        assert x[-1] == 0.0 and -PLOT_SECONDS <= x[0] < -0.5 and np.all(np.diff(x) > 0)
    for arm, plot in plots.plot_torque.items():
        n = getattr(tele.plant, arm).n
        assert len(plot.data) == n + 3 and len(plot.series) == n + 3
        np.testing.assert_array_equal(plot.data[-2], 100.0)
        limit = np.array(getattr(tele.limits, f"torque_{arm}"))
        torque = getattr(tele.state, arm).torque
        latest = np.array([d[-1] for d in plot.data[1 : n + 1]])
        # the plotted percentages are the commanded torques over the limits (the arms
        # are at rest: the last frame's and now's agree to a fraction of a per cent)
        np.testing.assert_allclose(
            latest, 100 * torque / np.where(limit > 0, limit, np.inf), atol=2.0
        )
        if arm == "slave":  # it holds itself up (the master is counterbalanced)
            assert np.any(np.abs(latest) > 2.0), latest
    stability = plots.plot_stability.scales
    assert stability["x"]["distr"] == 3 and stability["y"]["distr"] == 3  # log-log


def test_the_stability_map_shows_only_what_a_log_axis_can():
    from app.plots import log_points

    T, bound, sim = log_points([0.5, 1, 8], [3e5, 1.5e5, 0.0], [8e5, 4e5, 0.0])
    np.testing.assert_array_equal(T, [0.5, 1])
    np.testing.assert_array_equal(sim, [8e5, 4e5])


def test_the_status_box_keeps_its_height_and_reads_the_numbers(running):
    from app.viewer import STATUS_LINES, status_box

    tele, _, _, app, _ = running
    line = app.status_line(tele.state)
    assert len(line.splitlines()) < STATUS_LINES
    for word in ("real-time factor", "felt", "contact", "force_ratio", "error", "mm", "L "):
        assert word in line, word
    short, long = status_box("one"), status_box("many words\n" * 20)
    height = re.compile(r"height: ([\d.]+)em;.*overflow: hidden")
    assert height.search(short).group(1) == height.search(long).group(1)
    assert "<b>t" in status_box(line) and "**" not in status_box(line)


def test_one_toast_at_a_time(running):
    """A new notification replaces the one a client shows; each closes by itself."""
    _, server, _, app, port = running
    client = Client(port)
    try:
        time.sleep(1.0)
        event = type("Event", (), {"client": next(iter(server.get_clients().values()))})()
        app.callbacks.notify(event, "First", "one", error=False)
        app.callbacks.notify(event, "Second", "two")
        time.sleep(1.0)
        with client._lock:
            kinds = [m["type"] for m in client.messages if "Notification" in m["type"]]
            shown = [m for m in client.messages if m["type"] == "NotificationShowMessage"]
        assert "RemoveNotificationMessage" in kinds, kinds
        assert all(m["props"]["auto_close_seconds"] for m in shown)
    finally:
        client.close()


def test_force_arrows_grow_with_the_log_of_the_force_and_say_their_value(running):
    """Up to 5 N an arrow is as long as its force at the set scale, above it grows with
    the logarithm (a 180 N contact stays on the screen); each drawn arrow has its value in
    newtons beside it; a wall's push on the slave ends at the slave, coming out of the wall."""
    from app.tab_view import arrow_lengths, arrows, forces

    lengths = arrow_lengths(np.array([0.0, 2.0, 5.0, 5.0 + 1e-9, 8.7, 180.0]), 10.0)
    np.testing.assert_allclose(lengths[:4], [0.0, 0.02, 0.05, 0.05], atol=1e-9)
    assert 0.05 < lengths[4] < 0.087 and 0.2 < lengths[5] < 0.25
    assert np.all(np.diff(lengths) >= 0)
    tele, _, _, app, port = running
    client = Client(port)
    try:
        pushing(app)
        s = tele.state
        contact = forces(s, {"handle": 0.05})["contact"]
        drawn = arrows(*contact, 10.0, ending=True)
        assert len(drawn) >= 1
        np.testing.assert_allclose(drawn[0, 1], s.contacts[0].point)  # ends at the slave
        assert drawn[0, 0][2] < drawn[0, 1][2]  # from below: the table pushes up
        labels = client.tab(app)._labels["contact"]
        shown = labels[0][1]
        assert labels[0][0].visible and shown.endswith(" N")
        assert abs(float(shown[:-2]) - np.linalg.norm(s.contacts[0].force)) < 0.5
    finally:
        client.close()
    app.apply_preset("Free motion")


def test_the_presets_do_what_their_notes_say(running):
    """The Euler-angle singularity's torques chatter until the limit watchdog stops the
    loop near 2.8 s, while Euler parameters pass; the limit cycle trips the energy
    watchdog at once, runs bounded with the watchdog off (the motor limits on), and Reset
    returns to the default gains, period and watchdog."""
    from app.presets import preset

    tele, _, _, app, _ = running

    def run(name, seconds):
        app.apply_preset(name)
        end, stopped = time.monotonic() + seconds, None
        while time.monotonic() < end and stopped is None:
            s = tele.state
            stopped = (s.time, s.safe_stop) if s.safe_stop else None
            time.sleep(0.02)
        return stopped

    assert "2.8 s" in preset("Singularity: Euler angles", np.zeros(3), tele.defaults).note
    stopped = run("Singularity: Euler angles", 8.0)
    assert stopped is not None and 2.0 < stopped[0] < 4.0 and "limit watchdog" in stopped[1]  # s
    assert run("Singularity: Euler parameters", 6.0) is None
    stopped = run("Limit cycle at high gain", 3.0)
    assert stopped is not None and stopped[0] < 0.2 and "energy watchdog" in stopped[1]  # s
    app.apply_preset("Limit cycle at high gain")
    app.control.set_watchdog_off(True)
    assert app.control.watchdog_off.value is False  # the control shows what is in force when asked
    app.control.show_in_force()
    assert app.control.watchdog_off.value is True
    errors, end = [], time.monotonic() + 3.0
    while time.monotonic() < end:
        s = tele.state
        assert s.safe_stop is None
        errors.append(np.linalg.norm(s.error[:3]))
        time.sleep(0.02)
    late = np.array(errors[len(errors) // 2 :])
    assert late.max() < 0.05 and late.max() - late.min() > 1e-3  # m: bounded, and oscillating
    assert "Watchdog off" in app.control.safety_line(tele.state)
    app.reset()
    assert tele.gains.K_ps == Gains().K_ps and tele.control_period == 1e-3
    assert tele.limits.watchdog and app.control.watchdog_off.value is False
    app.apply_preset("Free motion")


def test_export_3d_scene_downloads_a_glb_of_the_instant(running):
    """ "Export 3-D scene" sends a glTF binary that trimesh loads back: both arms' links in
    their pose, the furniture, each wall, and the force arrows this tab draws."""
    import io

    import trimesh

    tele, server, _, app, port = running
    client = Client(port)
    try:
        pushing(app)
        handle = next(
            h
            for h in input_handles(server.gui)
            if getattr(h, "label", None) == "Export 3-D scene (.glb)"
        )
        mine = client.tab(app).client
        with client._lock:
            client.messages.clear()
        for callback in list(handle._impl.update_cb):
            callback(GuiEvent(client=mine, client_id=mine.client_id, target=handle))
        deadline, parts = time.monotonic() + 10, []
        while time.monotonic() < deadline:
            with client._lock:
                start = [m for m in client.messages if m["type"] == "FileTransferStartDownload"]
                parts = [m for m in client.messages if m["type"] == "FileTransferPart"]
            if start and len(parts) == start[0]["part_count"]:
                break
            time.sleep(0.1)
        assert start and start[0]["filename"] == "teleop_instant.glb"
        content = b"".join(m["content"] for m in sorted(parts, key=lambda m: m["part_index"]))
        scene = trimesh.load(io.BytesIO(content), file_type="glb")
        names = set(scene.geometry)
        assert {"furniture", "master_link6", "slave_link7"} <= names
        assert any(n.startswith("wall ") for n in names) and any(
            n.startswith("contact") for n in names
        )
        for arm in ("master", "slave"):  # the tool where the arm is now
            tool = getattr(tele.state, arm).tool_position
            link = scene.geometry[f"{arm}_link{6 if arm == 'master' else 7}"]
            T, _ = scene.graph[f"{arm}_link{6 if arm == 'master' else 7}"]
            centre = trimesh.transform_points(link.vertices, T).mean(axis=0)
            assert np.linalg.norm(centre - tool) < 0.25, (arm, centre, tool)
    finally:
        client.close()
    app.apply_preset("Free motion")


def test_the_channel_folder_and_the_delay_preset(running):
    """The delay preset's note holds (the energy watchdog stops the loop within 0.2 s, and
    Safety says why and what to lower); the folder reads what the channel did; the slave's
    tool as the master's side knows it is drawn; the sliders set the channel together;
    Reset returns to the direct link."""
    from app.channel_panel import channel_line
    from app.presets import preset

    tele, _, _, app, _ = running
    assert "0.2 s" in preset("Delay 100 ms, no compensation", np.zeros(3), tele.defaults).note
    app.apply_preset("Delay 100 ms, no compensation")
    assert tele.channel["delay"] == 0.1 and app.control.channel.delay.value == 100.0
    end = time.monotonic() + 3.0
    while time.monotonic() < end and tele.state.safe_stop is None:
        time.sleep(0.02)
    s = tele.state
    assert s.safe_stop is not None and s.time < 0.2 and "energy watchdog" in s.safe_stop  # s
    assert "delay" in app.control.safety_line(s)
    assert channel_line(s.channel).startswith("Last second: commands")
    assert "at most 100)" in channel_line(s.channel)  # ms: the delay, exactly
    time.sleep(0.2)  # a frame or two: the slave as the master's side knows it, drawn
    assert app.scene.seen.visible
    latest = tele.latest()[0]  # (the arms settle as the safe stop holds them)
    np.testing.assert_allclose(app.scene.seen.position, latest.slave_as_seen_position, atol=5e-3)
    app.reset()
    assert tele.channel["delay"] == 0.0 and app.control.channel.delay.value == 0.0
    time.sleep(0.2)
    assert not app.scene.seen.visible
    assert channel_line(tele.state.channel) == channel_line(None)
    for handle, value in ((app.control.channel.delay, 20.0), (app.control.channel.loss, 5.0)):
        handle._impl.value = value
        for callback in list(handle._impl.update_cb):
            callback(GuiEvent(client=None, client_id=None, target=handle))
    assert tele.channel == {
        "delay": 0.02,
        "jitter": 0.0,
        "loss": 0.05,
        "scheme": "none",
        "seed": 0,
        "impedance": None,
        "drift_rate": 2.0,
    }
    app.reset()
    app.apply_preset("Free motion")


@pytest.mark.parametrize("name", ["Delay 100 ms with TDPA", "Delay 100 ms with wave variables"])
def test_the_passive_delay_presets_press_without_a_stop(running, name):
    """The passivity schemes' presets do what their notes say: the same push across
    100 ms, and nothing stops the loop (3 s of it, in real time); the Channel folder's
    plots draw the observers' energy, never below -1 mJ, and the drift."""
    from app.channel_panel import channel_line

    tele, _, _, app, _ = running
    app.apply_preset(name)
    assert tele.channel["delay"] == 0.1 and tele.channel["scheme"] in ("tdpa", "wave")
    end, pressed, lowest = time.monotonic() + 3.0, 0.0, 0.0
    while time.monotonic() < end:
        time.sleep(0.05)
        s = tele.state
        assert s.safe_stop is None, s.safe_stop
        pressed = max(pressed, float(np.linalg.norm(s.contact_force)))
        lowest = min(lowest, *s.channel.observed)
    assert s.time > 2.0 and pressed > 5.0 and lowest > -1e-3  # s, N, J
    assert "Observed" in channel_line(s.channel)
    time.sleep(0.6)  # the folder's plots redraw at the status line's pace
    t, *observed = app.control.channel.plot_channel_energy.data
    assert len(t) > 30 and t[-1] == 0.0 and np.isfinite(observed).all()
    t, drift = app.control.channel.plot_drift.data
    assert len(t) > 30 and np.all((drift >= 0.0) & (drift < 100.0))
    app.reset()
    app.apply_preset("Free motion")


def test_the_studies_run_in_the_background_show_progress_and_can_be_cancelled(running, monkeypatch):
    """Z-width (a 3 x 2 grid here) shows its progress, then its picture and summary; a
    press while it runs starts nothing; a cancelled transparency study says so."""
    import app.studies as studies

    tele, _, _, app, _ = running
    monkeypatch.setattr(studies, "ZWIDTH_GRID", (3, 2))
    monkeypatch.setattr(studies, "ZWIDTH_SECONDS", 0.5)
    s = app.plots.studies
    assert not s.images["Z-width"].visible
    click(s.buttons["Z-width"])
    assert s.running
    assert wait_for(lambda: s.progress_line.visible and s.cancel_button.visible)
    click(s.buttons["Transparency"])  # one at a time
    assert "being computed already" in app.last_notification[1]
    assert wait_for(lambda: not s.running, 120.0)
    assert app.last_notification[0] == "Z-width ready", app.last_notification
    assert s.images["Z-width"].visible and s.images["Z-width"].image.shape[2] == 3
    assert s.images["Z-width"].image.shape[0] > 200  # the map, not the 2 x 2 placeholder
    assert "of 6 walls decay" in s.summaries["Z-width"].content
    assert not s.progress_line.visible and not s.cancel_button.visible
    click(s.buttons["Transparency"])
    assert wait_for(lambda: "of 12 runs" in s.progress_line.content or not s.running, 60.0)
    click(s.cancel_button)
    assert wait_for(lambda: not s.running, 30.0)
    assert app.last_notification[0] == "Transparency cancelled", app.last_notification
    assert not s.images["Transparency"].visible
