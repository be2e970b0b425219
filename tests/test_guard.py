"""``app.guard``: which of the messages a client may send reach viser, one behaviour each."""

from __future__ import annotations

import math

import pytest
import viser
from viser import _messages

from app.guard import Guard, install
from conftest import free_port


@pytest.fixture(scope="module")
def controls():
    server = viser.ViserServer(host="127.0.0.1", port=free_port(), verbose=False)
    gui = server.gui
    made = {
        "slider": gui.add_slider("s", 1.0, 50.0, 1.0, 10.0),
        "number": gui.add_number("n", 1.0),  # no min or max
        "checkbox": gui.add_checkbox("c", False),
        "dropdown": gui.add_dropdown("d", ("a", "b")),
        "text": gui.add_text("t", "hello"),
        "vector": gui.add_vector3("v", (1.0, 1.0, 1.0), min=(0.0,) * 3, max=(2.0,) * 3),
        "button": gui.add_button("b"),
        "upload": gui.add_upload_button("u"),
    }
    yield Guard(server), made
    server.stop()


def update(handle, **updates):
    return _messages.GuiUpdateMessage(handle._impl.uuid, updates)


ACCEPTED = [
    ("slider", 25.0),
    ("slider", 50),
    ("number", -1e6),
    ("checkbox", True),
    ("dropdown", "b"),
    ("text", "x" * 100),
    ("vector", [0.5, 2.0, 0.0]),
    ("button", True),
]
REFUSED = [
    ("slider", math.nan),
    ("slider", math.inf),
    ("slider", -math.inf),
    ("slider", 1e308),
    ("slider", 0.5),
    ("slider", "5"),
    ("slider", True),
    ("slider", None),
    ("number", math.nan),
    ("number", [1.0]),
    ("checkbox", 1),
    ("checkbox", "yes"),
    ("dropdown", "c"),
    ("dropdown", 0),
    ("text", 5),
    ("text", "x" * 20_000),
    ("vector", [1.0, 1.0]),
    ("vector", [1.0, 1.0, 3.0]),
    ("vector", [1.0, math.nan, 1.0]),
    ("vector", "abc"),
    ("button", False),
    ("upload", {"name": "f", "content": b""}),
]


@pytest.mark.parametrize(("kind", "value"), ACCEPTED)
def test_a_value_in_range_passes(controls, kind, value):
    guard, made = controls
    assert guard.check(update(made[kind], value=value)) == (None, made[kind])


@pytest.mark.parametrize(("kind", "value"), REFUSED)
def test_a_value_of_the_wrong_type_or_out_of_range_is_refused(controls, kind, value):
    guard, made = controls
    why, handle = guard.check(update(made[kind], value=value))
    assert why is not None and handle is made[kind]


@pytest.mark.parametrize(
    "updates",
    [{"update_cb": []}, {"value": 5.0, "update_cb": []}, {"props": None}, {"is_button": True}, {}],
)
def test_only_value_updates_pass(controls, updates):
    guard, made = controls
    why, _ = guard.check(update(made["slider"], **updates))
    assert why == "a GUI update of something other than value"


def start_upload(target, size: int = 10, parts: int = 1):
    return _messages.FileTransferStartUpload(
        target._impl.uuid, "t1", "f.json", "application/json", parts, size
    )


def test_uploads_go_only_to_upload_buttons(controls):
    guard, made = controls
    assert guard.check(start_upload(made["upload"]))[0] is None
    for kind in ("slider", "checkbox", "text", "button"):
        assert "not an upload button" in guard.check(start_upload(made[kind]))[0]
    assert "too large" in guard.check(start_upload(made["upload"], size=10**9))[0]
    assert "too large" in guard.check(start_upload(made["upload"], size=-1))[0]


@pytest.mark.parametrize(
    ("position", "wxyz", "passes"),
    [
        ((0.0, 0.0, 0.0), (1.0, 0.0, 0.0, 0.0), True),
        ((0.0, 0.0, 0.0), (1e200, 0.0, 0.0, 0.0), True),  # finite: the app normalises it
        ((math.nan, 0.0, 0.0), (1.0, 0.0, 0.0, 0.0), False),
        ((0.0, 0.0, 0.0), (math.inf, 0.0, 0.0, 0.0), False),
        ((0.0, 0.0), (1.0, 0.0, 0.0, 0.0), False),
    ],
)
def test_gizmo_poses_must_be_finite(controls, position, wxyz, passes):
    guard, _ = controls
    message = _messages.TransformControlsUpdateMessage("/g", wxyz, position)
    assert (guard.check(message)[0] is None) == passes


def test_other_messages_pass(controls):
    guard, _ = controls
    assert guard.check(_messages.GuiUpdateMessage("no-such-control", {"value": 1.0})) == (
        None,
        None,
    )


def test_install_wraps_the_servers_dispatch():
    server = viser.ViserServer(host="127.0.0.1", port=free_port(), verbose=False)
    try:
        dispatch = server._websock_server._handle_incoming_message
        guard = install(server)
        assert server._websock_server._handle_incoming_message is not dispatch
        assert guard.refused == {}
    finally:
        server.stop()
