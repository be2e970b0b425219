"""Every entry point refuses bad input with a message naming the field, and nothing changes.

One table: the ``Teleoperator`` API, the GUI controls (driven server-side as viser
would), scene files and the command line. After each row the state is compared with
the one before, and the simulation must still step.
"""

from __future__ import annotations

import contextlib
import io
import json

import numpy as np
import pytest
from viser._gui_handles import GuiEvent
from viser._scene_handles import TransformControlsEvent

from app.cli import build, parser
from conftest import free_port
from teleop_core.record.scene_file import MAX_BYTES


def api(method, *args, **kwargs):
    def run(tele, app):
        with pytest.raises(ValueError) as err:
            getattr(tele, method)(*args, **kwargs)
        return str(err.value)

    return run


def scene(content: bytes):
    def run(tele, app):
        assert app.load_scene_bytes(content) is False
        return app.last_notification[1]

    return run


def gui(control, value):
    """Set a GUI control to ``value`` and fire its callbacks, as a browser's edit does."""

    def run(tele, app):
        handle = control(app)
        handle._impl.value = value
        app.callbacks.last_notification = None
        for callback in list(handle._impl.update_cb):
            callback(GuiEvent(client=None, client_id=None, target=handle))
        return app.last_notification[1]

    return run


def gizmo(which, position):
    def run(tele, app):
        handle = which(app)
        handle._impl.position = np.asarray(position, dtype=float)
        app.callbacks.last_notification = None
        for callback in list(handle._impl_aux.update_cb):
            callback(
                TransformControlsEvent(client=None, client_id=None, target=handle, phase="update")
            )
        return app.last_notification[1]

    return run


def cli(*argv):
    def run(tele, app):
        err = io.StringIO()
        with contextlib.redirect_stderr(err), pytest.raises(SystemExit) as code:
            parser().parse_args(list(argv))
        assert code.value.code == 2
        return err.getvalue()

    return run


def wall_gizmo(app):
    return app.walls.gizmo(min(app.walls.shown))


WALL = {"center": [1.0, 0, 0.3], "size": [0.1, 0.1, 0.1]}
BAD = {
    # the API
    "target NaN": (api("set_hand_target", [np.nan, 0, 0], [1, 0, 0, 0]), "position"),
    "target inf": (api("set_hand_target", [np.inf, 0, 0], [1, 0, 0, 0]), "position"),
    "target shape": (api("set_hand_target", [0, 0], [1, 0, 0, 0]), "position"),
    "target text": (api("set_hand_target", "abc", [1, 0, 0, 0]), "position"),
    "quaternion zero": (api("set_hand_target", [0, 0, 0], [0, 0, 0, 0]), "wxyz"),
    "quaternion shape": (api("set_hand_target", [0, 0, 0], [1, 0, 0]), "wxyz"),
    "quaternion NaN": (api("set_hand_target", [0, 0, 0], [np.nan, 0, 0, 0]), "wxyz"),
    "gain negative": (api("set_gains", K_ps=-1.0), "K_ps"),
    "gain absurd": (api("set_gains", K_ps=1e12), "K_ps"),
    "gain NaN": (api("set_gains", K_vs=np.nan), "K_vs"),
    "gain inf": (api("set_gains", alpha=np.inf), "alpha"),
    "gain text": (api("set_gains", K_ps="high"), "K_ps"),
    "gain unknown": (api("set_gains", stiffness=5.0), "unknown gain"),
    "elbow gain shape": (api("set_gains", K_pselb=5.0), "K_pselb"),
    "wall zero size": (api("add_wall", [0, 0, 0], [0, 1, 1]), "size"),
    "wall negative size": (api("add_wall", [0, 0, 0], [-1, 1, 1]), "size"),
    "wall kilometre": (api("add_wall", [0, 0, 0], [1, 1, 1000]), "size"),
    "wall NaN center": (api("add_wall", [0, np.nan, 0], [1, 1, 1]), "center"),
    "wall zero quaternion": (api("add_wall", [0, 0, 0], [1, 1, 1], [0, 0, 0, 0]), "wxyz"),
    "wall negative stiffness": (
        api("add_wall", [0, 0, 0], [1, 1, 1], stiffness=-10.0),
        "stiffness",
    ),
    "wall unknown kind": (api("add_wall", [0, 0, 0], [1, 1, 1], kind="lava"), "kind"),
    "plane zero normal": (api("add_plane", [0, 0, 0], [0, 0, 0]), "normal"),
    "no such wall": (api("remove_wall", 12345), "no wall"),
    "set_wall unknown field": (api("set_wall", 0, colour="red"), "unknown wall field"),
    "steps negative": (api("step", -1), "n must be"),
    "steps fractional": (api("step", 1.5), "n must be"),
    "period too long": (api("set_control_period", 0.1), "control_period"),
    "period NaN": (api("set_control_period", np.nan), "control_period"),
    "period zero substeps": (api("set_control_period", 1e-3, 0), "substeps"),
    "mode unknown": (api("set_mode", orientation="rodrigues"), "orientation"),
    "redundancy unknown": (api("set_mode", redundancy="magic"), "redundancy"),
    "delay negative": (api("set_channel", delay=-0.01), "delay"),
    "delay too long": (api("set_channel", delay=5.0), "delay"),
    "delay NaN": (api("set_channel", delay=np.nan), "delay"),
    "delay text": (api("set_channel", delay="50 ms"), "delay"),
    "jitter negative": (api("set_channel", delay=0.05, jitter=-1e-3), "jitter"),
    "loss above half": (api("set_channel", loss=0.9), "loss"),
    "scheme unknown": (api("set_channel", delay=0.05, scheme="magic"), "scheme"),
    "seed negative": (api("set_channel", seed=-1), "seed"),
    "seed float": (api("set_channel", seed=1.5), "seed"),
    "impedance zero": (api("set_channel", scheme="wave", impedance=(0.0, 5.0)), "impedance"),
    "impedance one number": (api("set_channel", scheme="wave", impedance=80.0), "impedance"),
    "impedance NaN": (api("set_channel", scheme="wave", impedance=(np.nan, 5.0)), "impedance"),
    "drift rate negative": (api("set_channel", scheme="tdpa", drift_rate=-1.0), "drift_rate"),
    "scale negative": (api("set_mapping", scale=-2.0), "scale"),
    "offset NaN": (api("set_mapping", offset=[np.nan, 0, 0]), "offset"),
    "elbow target shape": (api("set_elbow_target", [0, 0]), "position"),
    "clutch not bool": (api("clutch", "yes"), "engaged"),
    "limit negative": (api("set_limits", reflected_force=-1.0), "reflected_force"),
    "limit NaN torque": (api("set_limits", torque_slave=[np.nan] * 7), "torque_slave"),
    "limit unknown": (api("set_limits", speed=3.0), "unknown limit"),
    # scene files
    "scene not JSON": (scene(b"{not json"), "JSON"),
    "scene truncated": (scene(b'{"walls": [{"center": [0, 0, 0], "si'), "JSON"),
    "scene huge": (scene(b" " * (MAX_BYTES + 1)), "limit"),
    "scene not UTF-8": (scene(b"\xff\xfe"), "UTF-8"),
    "scene top level list": (scene(b"[1, 2, 3]"), "object"),
    "scene wrong-typed walls": (scene(b'{"walls": "many"}'), "walls"),
    "scene wall shape": (scene(b'{"walls": [{"center": [0, 0], "size": [1, 1, 1]}]}'), "center"),
    "scene gain negative": (scene(b'{"gains": {"K_ps": -5}}'), "K_ps"),
    "scene gain text": (scene(b'{"gains": {"alpha": "big"}}'), "alpha"),
    "scene too many walls": (scene(json.dumps({"walls": [WALL] * 40}).encode()), "walls"),
    "scene kilometre wall": (
        scene(json.dumps({"walls": [{**WALL, "size": [1, 1, 2000]}]}).encode()),
        "size",
    ),
    "scene unknown section": (scene(b'{"colours": {}}'), "unknown section"),
    "scene NaN period": (scene(b'{"control_period": NaN}'), "control_period"),
    "scene channel delay": (scene(b'{"channel": {"delay": 9}}'), "delay"),
    "scene channel key": (scene(b'{"channel": {"lag": 0.1}}'), "channel"),
    "scene channel impedance": (
        scene(b'{"channel": {"scheme": "wave", "impedance": "big"}}'),
        "impedance",
    ),
    # the GUI
    "gui period": (gui(lambda a: a.control.period, 50.0), "control_period"),
    "gui delay negative": (gui(lambda a: a.control.channel.delay, -5.0), "delay_ms"),
    "gui delay NaN": (gui(lambda a: a.control.channel.delay, float("nan")), "delay_ms"),
    "gui loss too high": (gui(lambda a: a.control.channel.loss, 80.0), "loss_percent"),
    "gui scheme unknown": (gui(lambda a: a.control.channel.scheme, "magic"), "scheme"),
    "gui gain negative": (gui(lambda a: a.control.gain_inputs["K_ps"], -100.0), "K_ps"),
    "gui alpha zero": (gui(lambda a: a.control.gain_inputs["alpha"], 0.0), "alpha"),
    "gui damping NaN": (gui(lambda a: a.control.gain_inputs["k_damp"], float("nan")), "k_damp"),
    "gui scale negative": (gui(lambda a: a.control.scale, -1.0), "scale"),
    "gui force limit": (gui(lambda a: a.control.force_limit, -5.0), "reflected_force"),
    "gui gizmo NaN": (gizmo(lambda a: a.gizmo, [np.nan, 0, 0]), "position"),
    "gui wall gizmo NaN": (gizmo(wall_gizmo, [0, np.inf, 0]), "center"),
    # the command line
    "cli port too big": (cli("--port", "70000"), "port"),
    "cli port zero": (cli("--port", "0"), "port"),
    "cli port negative": (cli("--port", "-1"), "port"),
    "cli port text": (cli("--port", "http"), "port"),
    "cli period": (cli("--control-period", "0.5"), "control period"),
    "cli period NaN": (cli("--control-period", "nan"), "control period"),
    "cli scene missing": (cli("--scene", "/no/such.json"), "scene"),
}


@pytest.fixture(scope="module")
def app():
    tele, server, loop, app = build("127.0.0.1", free_port())  # the loop is not started
    tele.add_wall(*WALL.values())
    app.walls.sync()
    yield tele, app
    server.stop()


def snapshot(tele):
    s = tele.state
    return (
        s.time,
        s.slave.q.copy(),
        s.master.q.copy(),
        s.hand_target_position.copy(),
        tele.gains,
        dict(tele.walls),
        tele.control_period,
        tele.limits,
        tele.mapping.scale,
        tele.orientation,
        tele.redundancy,
        tele.clutched,
        tele.channel,
    )


def test_the_table_is_long_enough():
    assert len(BAD) >= 40


@pytest.mark.parametrize("row", list(BAD))
def test_bad_input_is_refused_and_changes_nothing(app, row):
    tele, application = app
    run, field = BAD[row]
    tele.step(5)
    before = snapshot(tele)
    message = run(tele, application)
    assert field in message, message
    after = snapshot(tele)
    assert after[0] == before[0] and after[4:] == before[4:]
    for a, b in zip(before[1:4], after[1:4]):
        np.testing.assert_array_equal(a, b)
    tele.step(20)  # and it still runs
    s = tele.state
    assert np.all(np.isfinite(s.slave.q)) and s.safe_stop is None
