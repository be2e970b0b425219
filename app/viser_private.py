"""Everything the app takes from viser beyond its public API, in one module.

viser 1.1.1 (the version ``pyproject.toml`` pins, ``PINNED``) gives no public way to do
what ``app.guard`` and ``app.controls`` must: read the value a control holds without
viser's cast, write one back over a value of another type, find a control by its uuid,
tell whether a client has finished connecting, answer one client alone, and put a check
in front of the dispatch of what clients send. Each function here is one of those, on
viser's private names (``_impl``, ``_messages``, ``_gui_input_handle_from_uuid``,
``_connected_clients``, ``_websock_server``, ``_websock_connection``,
``_handle_incoming_message``); nothing else in ``app`` touches a name of viser's that
starts with an underscore. ``tests/test_viser_private.py`` checks every one of them
against the viser installed, and fails naming the attribute and ``PINNED`` when an
upgrade has moved or reshaped it.
"""

from __future__ import annotations

from collections.abc import Awaitable, Callable
from typing import Any

import viser
from viser import _messages

PINNED = "1.1.1"  # the viser these names were read from

# the messages by which a client acts on the app (``app.guard`` checks each)
GuiUpdateMessage = _messages.GuiUpdateMessage
FileTransferStartUpload = _messages.FileTransferStartUpload
FileTransferPart = _messages.FileTransferPart
TransformControlsUpdateMessage = _messages.TransformControlsUpdateMessage
ACTS = (GuiUpdateMessage, FileTransferStartUpload, FileTransferPart, TransformControlsUpdateMessage)

Dispatch = Callable[[int, Any], Awaitable[None]]  # (client id, message): viser's handling


def uuid(handle: Any) -> str:
    """A control's uuid, as its messages name it (``handle._impl.uuid``)."""
    return handle._impl.uuid


def stored_value(handle: Any) -> Any:
    """The value a control holds, as a client left it (``handle._impl.value``): unlike
    ``handle.value`` it is not cast, and may be of another type than the control's."""
    return handle._impl.value


def force_value(handle: Any, value: Any) -> None:
    """Make ``value`` a control's value and send it to every client, whatever the type of
    the value it holds (viser's setter would cast ``value`` to that type). Runs no
    callback."""
    handle._impl.value = value
    handle._impl.gui_api._websock_interface.queue_message(
        GuiUpdateMessage(handle._impl.uuid, {"value": value})
    )


def input_handle(gui: Any, uid: str) -> Any | None:
    """The input control ``uid`` of a GUI API (``server.gui`` or one client's ``client.gui``),
    or None (``GuiApi._gui_input_handle_from_uuid``)."""
    return gui._gui_input_handle_from_uuid.get(uid)


def input_handles(gui: Any) -> list[Any]:
    """Every input control of a GUI API, in the order they were made."""
    return list(gui._gui_input_handle_from_uuid.values())


def has_connected(server: viser.ViserServer, client_id: Any) -> bool:
    """Whether client ``client_id`` has finished connecting (viser counts a client only
    after its first camera message: ``ViserServer._connected_clients``)."""
    return client_id in server._connected_clients


def send_value(client: viser.ClientHandle, handle: Any, value: Any) -> None:
    """Show ``value`` in ``handle`` to ``client`` alone (``client._websock_connection``)."""
    client._websock_connection.queue_message(GuiUpdateMessage(uuid(handle), {"value": value}))


def guard_dispatch(interface: Any, guarded: Callable[[Dispatch], Dispatch]) -> None:
    """Put ``guarded(dispatch)`` in the place of ``interface``'s handling of incoming
    messages (``_handle_incoming_message``: the server's websocket interface, or one
    connection's); ``dispatch`` is viser's own, for the messages that pass."""
    interface._handle_incoming_message = guarded(interface._handle_incoming_message)


def guard_server(
    server: viser.ViserServer, guarded: Callable[[Dispatch], Dispatch], on_each: Callable
) -> None:
    """``guard_dispatch`` on ``server``'s websocket interface (``_websock_server``), and
    ``on_each(connection)`` for each connection made from now on."""
    websock = server._websock_server
    guard_dispatch(websock, guarded)
    websock.on_client_connect(on_each)


__all__ = [
    "ACTS",
    "PINNED",
    "FileTransferPart",
    "FileTransferStartUpload",
    "GuiUpdateMessage",
    "TransformControlsUpdateMessage",
    "force_value",
    "guard_dispatch",
    "guard_server",
    "has_connected",
    "input_handle",
    "input_handles",
    "send_value",
    "stored_value",
    "uuid",
]
