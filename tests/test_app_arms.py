"""The browser app's Arms folder and scene files with their arms, driven server-side: a
switch rebuilds the session for the new pair, keeping the walls that fit."""

from __future__ import annotations

import json
import subprocess
import sys
import time

from viser._gui_handles import GuiEvent

from teleop_core import Teleoperator
from teleop_core.record.scene_file import scene_to_json


def choose(handle, value) -> None:
    """What viser does when a browser picks ``value`` in a dropdown."""
    handle._impl.value = value
    for callback in list(handle._impl.update_cb):
        callback(GuiEvent(client=None, client_id=None, target=handle))


def wait_for(predicate, seconds=30.0) -> None:
    end = time.monotonic() + seconds
    while not predicate():
        assert time.monotonic() < end, "timed out"
        time.sleep(0.05)


def test_the_arms_dropdown_switches_the_pair_and_keeps_the_walls(session):
    tele = session.tele
    tele.add_wall(tele.state.slave.tool_position - [0, 0, 0.07], [0.4, 0.4, 0.1])
    choose(session.app.control.arms.arm_slave, "panda")
    wait_for(lambda: session.switches == 1)
    new, app = session.tele, session.app
    assert new is not tele and new.arms == ("kraft", "panda")
    assert len(new.walls) == 1 and new.redundancy == "elbow"
    assert (app.control.arms.arm_master.value, app.control.arms.arm_slave.value) == (
        "kraft",
        "panda",
    )
    assert app.last_notification[0] == "Arms changed"
    assert "1 wall kept" in app.last_notification[1]
    t0 = new.time
    wait_for(lambda: new.time > t0 + 0.2)  # the new loop runs
    wait_for(lambda: app.frames > 3)  # and the new app draws
    wait_for(lambda: len(app.walls.shown) == 1)  # the wall it kept among what it draws
    studies = app.plots.studies  # the stability tools know the paper's pair only: refused
    studies.start("Stability map", None)
    wait_for(lambda: not studies.running)
    assert app.last_notification[0] == "Stability map failed"
    assert "paper's pair ('kraft', 'cesarm') only" in app.last_notification[1]


def test_a_pair_that_cannot_be_made_changes_nothing(session, tmp_path):
    tele = session.tele
    broken = tmp_path / "arm.xml"
    broken.write_text("<mujoco><worldbody/></mujoco>")
    assert not session.switch(str(broken), "cesarm")
    assert session.tele is tele and session.switches == 0
    assert session.app.last_notification[0] == "Arms not changed"
    assert "arm MJCF arm.xml" in session.app.last_notification[1]
    choose(session.app.control.arms.arm_master, "no_such_arm")  # not an option: refused at once
    assert session.app.last_notification[0] == "Not applied"
    assert session.app.control.arms.arm_master.value == "kraft" and session.tele is tele


def test_a_scene_file_for_other_arms_switches_to_them_then_loads(session):
    other = Teleoperator(master="puma560", slave="iiwa14")
    other.add_wall(
        other.state.slave.tool_position - [0, 0, 0.07], [0.3, 0.3, 0.1], stiffness=3000.0
    )
    content = scene_to_json(other).encode()
    assert json.loads(content)["arms"] == {"master": "puma560", "slave": "iiwa14"}
    assert session.app.load_scene_bytes(content)
    wait_for(lambda: session.switches == 1 and len(session.tele.walls) == 1)
    assert session.tele.arms == ("puma560", "iiwa14")
    (wall,) = session.tele.walls.values()
    assert wall.stiffness == 3000.0


def test_the_command_line_takes_the_arms_and_refuses_a_bad_one(tmp_path):
    out = subprocess.run(
        [sys.executable, "-m", "app", "--help"], capture_output=True, text=True, check=True
    ).stdout
    assert "--master" in out and "--slave" in out and "puma560" in out
    bad = subprocess.run(
        [sys.executable, "-m", "app", "--master", "no_such_arm"], capture_output=True, text=True
    )
    assert bad.returncode == 2 and "no arm 'no_such_arm'" in bad.stderr
    scene = tmp_path / "scene.json"
    scene.write_text(scene_to_json(Teleoperator(slave="panda")))
    clash = subprocess.run(
        [sys.executable, "-m", "app", "--scene", str(scene), "--slave", "iiwa14"],
        capture_output=True,
        text=True,
    )
    assert clash.returncode == 2 and "the scene file is for the slave panda" in clash.stderr
