"""A hostile client against the running app, speaking viser's protocol as a browser does.

Each attack of issue 11 item 6 is repeated over a loopback websocket (msgpack frames,
viser's versioned subprotocol, as ``app.load`` speaks it), with a second, honest client
watching. After each: the simulation still advances, its state is what it was (or, for
a request that is valid once normalised, exactly that request), and the observer's
copy of every control shows the value in force.
"""

from __future__ import annotations

import json
import math
import threading
import time
import uuid

import numpy as np
import pytest

import app.studies as studies
from app.cli import build
from conftest import Client, free_port, wait_for
from teleop_core.record.scene_file import scene_to_json


def study_stub(tele, **_options):
    """The stability study's shape at a fraction of its cost (its result is not tested here)."""
    time.sleep(2.0)
    return [1.0, 2.0], [1000.0, 500.0], [2000.0, 1000.0]


@pytest.fixture(scope="module")
def running():
    port = free_port()
    tele, server, loop, app = build("127.0.0.1", port)
    loop.start()
    app.start()
    real_study, studies.WORK["Stability map"] = studies.WORK["Stability map"], study_stub
    hostile, observer = Client(port), Client(port)
    time.sleep(2.0)  # both have had the scene
    yield tele, server, loop, app, hostile, observer
    hostile.close()
    observer.close()
    studies.WORK["Stability map"] = real_study
    app.stop()
    loop.stop()
    server.stop()


def uid(handle) -> str:
    return handle._impl.uuid


def button(server, label: str):
    return next(
        h
        for h in server.gui._gui_input_handle_from_uuid.values()
        if getattr(h, "label", None) == label
    )


def snapshot(tele) -> tuple:
    s = tele.state
    walls = sorted(
        (w.kind, tuple(np.round(w.center, 9)), tuple(np.round(w.size, 9)), w.stiffness, w.damping)
        for w in tele.walls.values()
    )
    return (
        tele.gains,
        walls,
        tuple(np.round(s.hand_target_position, 9)),
        tuple(np.round(s.hand_target_wxyz, 9)),
        tele.control_period,
        tele.mapping.scale,
        tele.orientation,
        tele.redundancy,
        tele.clutched,
        tele.limits,
    )


def assert_still_running(tele, loop, app) -> None:
    t0, frames0 = tele.time, app.frames
    assert wait_for(lambda: tele.time > t0 + 0.2 and app.frames > frames0 + 3, 5.0), (
        f"stalled: t {t0} -> {tele.time}, frames {frames0} -> {app.frames}, {loop.status()}"
    )
    assert loop.status().error is None and not loop.paused
    assert np.all(np.isfinite(tele.state.slave.q))


def assert_sees(client: Client, handle, in_force) -> None:
    """The client's copy of ``handle`` comes to show ``in_force`` (it may lag a little)."""
    assert wait_for(lambda: client.value(uid(handle)) == in_force), (
        f"{handle.label}: the client shows {client.value(uid(handle))!r}, in force {in_force!r}"
    )


@pytest.mark.parametrize("wxyz", ["scaled", [1e200, 0.0, 0.0, 0.0]])
def test_a_quaternion_that_overflows(running, wxyz):
    tele, server, loop, app, hostile, observer = running
    before = snapshot(tele)
    s = tele.state
    sent = np.asarray(s.hand_target_wxyz) * 1e200 if wxyz == "scaled" else np.asarray(wxyz)
    hostile.send(
        "TransformControlsUpdateMessage",
        name="/hand_target",
        owner="",
        position=s.hand_target_position.tolist(),
        wxyz=sent.tolist(),
    )
    time.sleep(0.5)
    target = tele.state.hand_target_wxyz
    asked = sent / np.max(np.abs(sent))
    np.testing.assert_allclose(target, asked / np.linalg.norm(asked), atol=1e-12)
    if wxyz == "scaled":
        assert snapshot(tele) == before
    # the next gain change must not halt the simulation
    app.callbacks.command(tele.set_gains, K_vs=tele.gains.K_vs)
    assert_still_running(tele, loop, app)
    seen = observer.orientation("/hand_target")
    assert seen is not None and np.all(np.isfinite(seen))
    assert np.allclose(seen, target) or np.allclose(seen, -target), (seen, target)
    app.home_target()


def upload(client: Client, target_uid: str, content: bytes, name: str = "scene.json") -> None:
    transfer = str(uuid.uuid4())
    client.send(
        "FileTransferStartUpload",
        source_component_uuid=target_uid,
        transfer_uuid=transfer,
        filename=name,
        mime_type="application/json",
        part_count=1,
        size_bytes=len(content),
    )
    client.send(
        "FileTransferPart",
        source_component_uuid=target_uid,
        transfer_uuid=transfer,
        part_index=0,
        content=content,
    )


def test_a_scene_file_that_half_applies_is_all_or_nothing(running):
    tele, server, loop, app, hostile, observer = running
    tele.add_wall(tele.state.slave.tool_position + [1.0, 0, 0], [0.1, 0.1, 0.1])
    app.walls.sync()
    before, scene_before = snapshot(tele), scene_to_json(tele)
    wall = {"center": [1.0, 0.0, 0.3], "size": [0.1, 0.1, 0.1], "wxyz": [1e200, 0, 0, 0]}
    content = json.dumps({"gains": {"K_ps": 3210.0}, "walls": [wall]}).encode()
    told = len(hostile.notifications())
    upload(hostile, uid(app.control.scene_file.upload), content)
    assert wait_for(lambda: len(hostile.notifications()) > told), "the client was told nothing"
    note = hostile.notifications()[-1]
    after = snapshot(tele)
    if note.startswith("Scene loaded"):  # valid once normalised: then all of it
        assert tele.gains.K_ps == 3210.0 and len(tele.walls) == 1
        (w,) = tele.walls.values()
        np.testing.assert_allclose(w.wxyz, [1.0, 0, 0, 0])
    else:
        assert note.startswith("Scene not loaded"), note
        assert after == before  # nothing changed
    assert_still_running(tele, loop, app)
    assert_sees(observer, app.control.gain_inputs["K_ps"], tele.gains.K_ps)
    assert app.load_scene_bytes(scene_before.encode())


@pytest.mark.parametrize("value", [math.nan, math.inf, -math.inf, 1e308, 1e5, "5", True, None])
def test_sliders_that_lie(running, value):
    tele, server, loop, app, hostile, observer = running
    before = snapshot(tele)
    handle = app.control.gain_inputs["K_ps"]
    hostile.send("GuiUpdateMessage", uuid=uid(handle), updates={"value": value})
    time.sleep(0.3)
    assert snapshot(tele) == before
    assert_still_running(tele, loop, app)
    for client in (observer, hostile):  # every client shows the value in force
        assert_sees(client, handle, tele.gains.K_ps)


def test_an_upload_aimed_at_a_slider(running):
    tele, server, loop, app, hostile, observer = running
    mine = hostile.tab(app)
    before, view = snapshot(tele), mine.state.arrow_mm_per_N
    upload(hostile, uid(mine.arrow_scale), b'{"walls": []}')
    time.sleep(0.5)
    assert mine.state.arrow_mm_per_N == view and mine.arrow_scale.value == view
    assert snapshot(tele) == before
    assert_still_running(tele, loop, app)  # frames are drawn
    assert_sees(hostile, mine.arrow_scale, view)


def test_each_tab_has_its_own_view_settings(running):
    """One tab's arrow length and outline are its own: the other tab's settings, controls
    and arrows do not change, and one client cannot reach another's controls."""
    tele, server, loop, app, hostile, observer = running
    mine, theirs = hostile.tab(app), observer.tab(app)
    assert mine is not theirs and uid(mine.arrow_scale) != uid(theirs.arrow_scale)
    hostile.send("GuiUpdateMessage", uuid=uid(mine.arrow_scale), updates={"value": 40.0})
    hostile.send("GuiUpdateMessage", uuid=uid(mine.show_outline), updates={"value": True})
    hostile.send("GuiUpdateMessage", uuid=uid(theirs.arrow_scale), updates={"value": 2.0})
    hostile.send("GuiUpdateMessage", uuid=uid(mine.arrow_scale), updates={"value": math.nan})
    assert wait_for(lambda: mine.state.arrow_mm_per_N == 40.0 and mine.state.show_outline)
    time.sleep(0.3)
    assert theirs.state.arrow_mm_per_N == 10.0 and not theirs.state.show_outline
    assert mine.outline.visible and not theirs.outline.visible
    assert_sees(hostile, mine.arrow_scale, 40.0)
    assert_sees(observer, theirs.arrow_scale, 10.0)
    assert observer.value(uid(mine.arrow_scale)) is None  # never even told of it
    # the same hand force, drawn 4 times as long in the tab that asked for it
    tele.set_hand_target(
        tele.state.hand_target_position + [0.0, 0.0, 0.1], tele.state.hand_target_wxyz
    )
    time.sleep(0.5)
    app.render()
    length = {}
    for name, view in (("mine", mine), ("theirs", theirs)):
        (arrow,) = view._arrows["hand"].points
        length[name] = np.linalg.norm(arrow[1] - arrow[0])
    assert length["theirs"] > 0.01
    assert length["mine"] == pytest.approx(4.0 * length["theirs"], rel=0.02), length
    app.home_target()
    hostile.send("GuiUpdateMessage", uuid=uid(mine.arrow_scale), updates={"value": 10.0})
    hostile.send("GuiUpdateMessage", uuid=uid(mine.show_outline), updates={"value": False})
    assert wait_for(lambda: mine.state.arrow_mm_per_N == 10.0 and not mine.state.show_outline), (
        mine.state,
        mine.show_outline._impl.value,
    )


def test_attribute_injection_does_not_detach_a_control(running):
    tele, server, loop, app, hostile, observer = running
    handle, k_vs = app.control.gain_inputs["K_vs"], tele.gains.K_vs
    hostile.send("GuiUpdateMessage", uuid=uid(handle), updates={"update_cb": []})
    hostile.send("GuiUpdateMessage", uuid=uid(handle), updates={"value": 45.0, "update_cb": []})
    time.sleep(0.3)
    assert tele.gains.K_vs == k_vs
    hostile.send("GuiUpdateMessage", uuid=uid(handle), updates={"value": 45.0})  # still attached
    assert wait_for(lambda: tele.gains.K_vs == 45.0), "the K_vs slider was detached"
    assert_sees(observer, handle, 45.0)
    hostile.send("GuiUpdateMessage", uuid=uid(handle), updates={"value": k_vs})
    assert wait_for(lambda: tele.gains.K_vs == k_vs)


def test_attribute_injection_on_the_clutch_does_not_break_reset(running):
    tele, server, loop, app, hostile, observer = running
    hostile.send("GuiUpdateMessage", uuid=uid(app.control.clutch), updates={"update_cb": []})
    hostile.send("GuiUpdateMessage", uuid=uid(app.control.clutch), updates={"value": True})
    assert wait_for(lambda: tele.clutched), "the clutch was detached"
    t_before = tele.time
    hostile.send("GuiUpdateMessage", uuid=uid(button(server, "Reset")), updates={"value": True})
    assert wait_for(lambda: tele.time < t_before and not tele.clutched)
    assert_still_running(tele, loop, app)
    assert "warning" not in app.status_line(tele.state)
    assert_sees(observer, app.control.clutch, False)


def test_twenty_presses_of_the_stability_map_start_one_study(running):
    tele, server, loop, app, hostile, observer = running
    press = uid(button(server, "Stability map"))
    for _ in range(20):
        hostile.send("GuiUpdateMessage", uuid=press, updates={"value": True})
    most, end = 0, time.monotonic() + 1.5
    while time.monotonic() < end:
        most = max(most, sum(t.name == "study" for t in threading.enumerate()))
        time.sleep(0.02)
    assert most == 1
    # told so (one toast at a time: each replaces the last, and viser may drop the ones
    # replaced before they were sent)
    assert wait_for(lambda: any("being computed already" in n for n in hostile.notifications()))
    assert_still_running(tele, loop, app)
    assert wait_for(lambda: "Stability map ready" in " ".join(hostile.notifications()), 10.0)


def test_a_client_that_never_finished_connecting_changes_nothing(running):
    """viser applies and re-broadcasts its GUI updates, but runs no callback for it."""
    tele, server, loop, app, hostile, observer = running
    silent = Client(server.get_port(), camera=False)
    try:
        handle, before = app.control.gain_inputs["K_ps"], snapshot(tele)
        silent.send("GuiUpdateMessage", uuid=uid(handle), updates={"value": 4300.0})
        time.sleep(0.5)
        assert snapshot(tele) == before and handle.value == tele.gains.K_ps
        assert_sees(observer, handle, tele.gains.K_ps)
        assert_still_running(tele, loop, app)
    finally:
        silent.close()
