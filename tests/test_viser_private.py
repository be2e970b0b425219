"""``app.viser_private``: each private name of viser's that the app leans on, checked
against the viser installed, and each function of the module run on a live server.

viser gives no promise about its underscore names. ``pyproject.toml`` pins the version
the module was read from (``viser_private.PINNED``); when an upgrade moves or reshapes one
of those names, a test here fails naming the attribute, and ``app/viser_private.py`` is
the one module to update. The tests' own private names (``_impl.update_cb`` and the
gizmo's ``_impl_aux.update_cb``, by which they run a control's callbacks) are checked
here too, so that they fail as loudly.
"""

from __future__ import annotations

import dataclasses
import time
from pathlib import Path
from typing import Any

import numpy as np
import pytest
import viser

from app import viser_private as vp
from conftest import Client, free_port, wait_for

ROOT = Path(__file__).resolve().parents[1]


def require(obj: Any, path: str, where: str) -> Any:
    """``obj``'s attribute ``path`` (dotted); a test failure naming the first part that is
    missing, and the viser the module was written for, if there is none."""
    for part in path.split("."):
        if not hasattr(obj, part):
            pytest.fail(
                f"viser {viser.__version__}: {where} has no attribute {part!r} (of {path!r}); "
                f"app/viser_private.py was written for viser {vp.PINNED} and must be updated",
                pytrace=False,
            )
        obj = getattr(obj, part)
    return obj


def test_the_installed_viser_is_the_pinned_one():
    assert viser.__version__ == vp.PINNED, (
        f"viser {viser.__version__} is installed, app/viser_private.py was read from "
        f"viser {vp.PINNED}: check every name it uses (this file's tests), then PINNED"
    )
    assert f'"viser=={vp.PINNED}"' in (ROOT / "pyproject.toml").read_text()


FIELDS = {  # what app.guard reads of each message a client acts by
    vp.GuiUpdateMessage: ("uuid", "updates"),
    vp.FileTransferStartUpload: ("source_component_uuid", "part_count", "size_bytes"),
    vp.FileTransferPart: ("source_component_uuid", "transfer_uuid", "part_index", "content"),
    vp.TransformControlsUpdateMessage: ("name", "wxyz", "position"),
}


@pytest.mark.parametrize("message", list(FIELDS), ids=lambda m: m.__name__)
def test_the_messages_a_client_acts_by_have_the_fields_the_guard_reads(message):
    names = {f.name for f in dataclasses.fields(message)}
    for field in FIELDS[message]:
        assert field in names, (
            f"viser {viser.__version__}: {message.__name__} has no field {field!r}; "
            f"app/viser_private.py was written for viser {vp.PINNED}"
        )
    assert set(vp.ACTS) == set(FIELDS)


@pytest.fixture(scope="module")
def live():
    """A server with a slider, a checkbox, an upload button and a gizmo, guarded by a
    recorder (``guard_server``) before one client connects."""
    server = viser.ViserServer(host="127.0.0.1", port=free_port(), verbose=False)
    gui = server.gui
    controls = {
        "slider": gui.add_slider("s", 0.0, 10.0, 0.5, 2.0),
        "checkbox": gui.add_checkbox("c", False),
        "upload": gui.add_upload_button("u"),
    }
    gizmo = server.scene.add_transform_controls("/g")
    seen: list[tuple[str, Any]] = []  # (where, message) of each message the guard saw
    connections: list[Any] = []
    drop: set[str] = set()  # the uuids whose updates the guard drops

    def recorder(where: str):
        def guarded(dispatch: vp.Dispatch) -> vp.Dispatch:
            async def checked(client_id: Any, message: Any) -> None:
                seen.append((where, message))
                if getattr(message, "uuid", None) not in drop:
                    await dispatch(client_id, message)

            return checked

        return guarded

    def each(connection: Any) -> None:
        connections.append(connection)
        vp.guard_dispatch(connection, recorder("connection"))

    vp.guard_server(server, recorder("server"), each)
    client = Client(server.get_port())
    assert wait_for(lambda: len(server.get_clients()) == 1, 10.0), "no client connected"
    handle = next(iter(server.get_clients().values()))
    yield {
        "server": server,
        "client": client,
        "handle": handle,
        "gizmo": gizmo,
        "seen": seen,
        "connections": connections,
        "drop": drop,
        **controls,
    }
    client.close()
    server.stop()


def test_every_private_name_the_app_reads_is_there(live):
    server, handle, slider = live["server"], live["handle"], live["slider"]
    for control in ("slider", "checkbox", "upload"):
        where = f"a {control}'s handle ({type(live[control]).__name__})"
        for path in ("_impl.uuid", "_impl.value", "_impl.gui_api._websock_interface.queue_message"):
            require(live[control], path, where)
    for gui, where in ((server.gui, "server.gui"), (handle.gui, "client.gui")):
        table = require(gui, "_gui_input_handle_from_uuid", where)
        assert isinstance(table, dict), f"{where}._gui_input_handle_from_uuid is not a dict"
    assert isinstance(require(server, "_connected_clients", "ViserServer"), dict)
    require(handle, "_websock_connection.queue_message", "ClientHandle")
    require(server, "_websock_server._handle_incoming_message", "ViserServer")
    require(server, "_websock_server.on_client_connect", "ViserServer")
    assert live["connections"], "on_client_connect never gave the guard the connection"
    for connection in live["connections"]:
        require(connection, "_handle_incoming_message", "a client's websocket connection")
    assert vp.uuid(slider) == slider._impl.uuid


def test_the_private_names_the_tests_lean_on_are_there(live):
    for control in ("slider", "checkbox", "upload"):
        assert isinstance(require(live[control], "_impl.update_cb", control), list)
    assert isinstance(require(live["gizmo"], "_impl_aux.update_cb", "a gizmo's handle"), list)


def test_controls_are_found_by_uuid_in_order(live):
    gui, slider, checkbox = live["server"].gui, live["slider"], live["checkbox"]
    assert isinstance(vp.uuid(slider), str)
    assert vp.input_handle(gui, vp.uuid(slider)) is slider
    assert vp.input_handle(gui, "no such control") is None
    handles = vp.input_handles(gui)
    assert handles.index(slider) < handles.index(checkbox) < handles.index(live["upload"])


def test_a_client_is_counted_once_it_has_connected(live):
    server, handle = live["server"], live["handle"]
    assert vp.has_connected(server, handle.client_id)
    assert not vp.has_connected(server, -1)


def test_a_value_of_another_type_is_kept_uncast_and_forced_back(live):
    slider, client = live["slider"], live["client"]
    uid = vp.uuid(slider)
    slider._impl.value = "a client's string"  # what a hostile client leaves (no cast)
    assert vp.stored_value(slider) == "a client's string"
    vp.force_value(slider, 3.5)
    assert type(vp.stored_value(slider)) is float and slider.value == 3.5
    assert wait_for(lambda: client.value(uid) == 3.5), "the forced value was not sent"


def test_a_value_sent_to_one_client_alone_changes_nothing_else(live):
    slider, client, handle = live["slider"], live["client"], live["handle"]
    before = vp.stored_value(slider)
    vp.send_value(handle, slider, 7.0)
    assert wait_for(lambda: client.value(vp.uuid(slider)) == 7.0), "the client was not told"
    assert vp.stored_value(slider) == before


def test_the_guarded_dispatch_sees_each_message_and_may_drop_it(live):
    slider, checkbox, client = live["slider"], live["checkbox"], live["client"]
    seen, drop = live["seen"], live["drop"]
    drop.add(vp.uuid(checkbox))
    try:
        client.send("GuiUpdateMessage", uuid=vp.uuid(checkbox), updates={"value": True})
        client.send("GuiUpdateMessage", uuid=vp.uuid(slider), updates={"value": 4.5})
        assert wait_for(lambda: slider.value == 4.5), "a message the guard passed was lost"
        time.sleep(0.2)
        assert checkbox.value is False  # dropped before viser acted on it
        for where in ("server", "connection"):
            got = [m for w, m in seen if w == where and type(m) is vp.GuiUpdateMessage]
            assert {m.uuid for m in got} >= {vp.uuid(slider), vp.uuid(checkbox)}, where
    finally:
        drop.clear()


def test_a_gizmo_pose_reaches_the_guard_as_the_message_class(live):
    client, gizmo, seen = live["client"], live["gizmo"], live["seen"]
    client.send(
        "TransformControlsUpdateMessage",
        name="/g",
        owner="",
        wxyz=[1.0, 0, 0, 0],
        position=[1, 2, 3],
    )
    assert wait_for(lambda: np.allclose(gizmo.position, [1, 2, 3])), "the pose never arrived"
    assert any(type(m) is vp.TransformControlsUpdateMessage for w, m in seen if w == "server")
