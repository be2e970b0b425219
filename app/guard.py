"""A guard in front of viser 1.1.1's handling of what browsers send.

viser trusts its clients more than a public demo can. ``install(server)`` wraps the
server's (and every connection's) incoming-message dispatch, so that a message the
browser's own client never sends is dropped before viser acts on it. It covers these
behaviours of viser 1.1.1 (``_gui_api.py``, ``_scene_api.py``; see
``docs/upstream-viser.md`` for each with its reproduction):

1. ``GuiUpdateMessage`` may name any attribute of a control (``_handle_gui_updates``
   does ``setattr(handle._impl, name, value)`` for every key): ``{"update_cb": []}``
   detaches the control's callbacks, ``{"props": ...}`` or ``{"is_button": ...}``
   break it. The guard passes only updates whose sole key is ``value``.
2. A ``value`` is cast with ``type(current)(value)`` and nothing else: no min/max, so
   NaN, inf, 1e308, ``"5"`` (a string) or ``true`` reach the callbacks and are
   re-broadcast to every client. The guard passes a number only if it is a real
   (not bool, not text), finite and inside the control's min/max (per component for
   vectors); a bool only to checkboxes and buttons; text only if it is one of a
   dropdown's options (or, for a text box, at most ``MAX_TEXT`` characters).
3. A ``GuiUpdateMessage`` to an upload button sets its value to whatever was sent.
   The guard refuses it: an upload button's value comes only from an upload.
4. ``FileTransferStartUpload`` may name any input as its target, and the finished
   upload then becomes that control's value (an ``UploadedFile`` in a slider). The
   guard passes uploads only to upload buttons, and only up to ``max_upload_bytes``.
5. ``TransformControlsUpdateMessage`` poses are stored unchecked; the guard drops
   one whose position or wxyz is not three or four finite numbers.
6. viser counts a client as connected only after its first ``ViewerCameraMessage``,
   but applies and re-broadcasts a GUI update from a client that never sent one, and
   only then finds no client to run the callbacks for: every visitor's control then
   shows a value the app never heard of. The guard drops GUI updates, uploads and
   gizmo moves from a client that has not finished connecting.

A refused update is answered, to its sender only, with the value in force, so its
control shows the truth; the other clients never saw it. Each kind of refusal is
logged once and counted in ``Guard.refused``. A control made with ``client.gui`` (one
tab's own, such as the app's View controls) is looked up in that client's registry and
checked the same way; another client cannot reach it (viser ignores the uuid there).
The guard reaches viser's dispatch and its controls' state through ``app.viser_private``.
"""

from __future__ import annotations

import logging
import math
from collections import Counter
from numbers import Real
from typing import Any

import viser
from viser import GuiButtonHandle, GuiUploadButtonHandle, UploadedFile

from app import viser_private as vp
from app.viser_private import ACTS, Dispatch

log = logging.getLogger(__name__)

MAX_TEXT = 10_000  # characters in a text box
MAX_UPLOAD_BYTES = 10 * 1024 * 1024


def _finite(x: Any, lo: float | None = None, hi: float | None = None) -> bool:
    if isinstance(x, bool) or not isinstance(x, Real) or not math.isfinite(x):
        return False
    x = float(x)
    return (lo is None or x >= lo) and (hi is None or x <= hi)


def check_value(handle: Any, value: Any) -> str | None:
    """Why ``value`` may not become ``handle``'s value (None: it may)."""
    current = vp.stored_value(handle)
    if isinstance(handle, GuiUploadButtonHandle) or isinstance(current, UploadedFile):
        return "a value for an upload button"
    if isinstance(current, bool):
        if not isinstance(value, bool):
            return "a non-bool for a checkbox or button"
        if isinstance(handle, GuiButtonHandle) and value is not True:
            return "a button press that is not true"
        return None
    lo, hi = getattr(handle, "min", None), getattr(handle, "max", None)
    if isinstance(current, Real):
        return None if _finite(value, lo, hi) else "a number out of range or not finite"
    if isinstance(current, str):
        options = getattr(handle, "options", None)
        if not isinstance(value, str):
            return "a non-string for a text control"
        if options is not None and value not in options:
            return "a choice that is not an option"
        return None if len(value) <= MAX_TEXT else "text too long"
    if isinstance(current, tuple):
        if not isinstance(value, (list, tuple)) or len(value) != len(current):
            return "a vector of the wrong length"
        los = lo if isinstance(lo, tuple) else (lo,) * len(current)
        his = hi if isinstance(hi, tuple) else (hi,) * len(current)
        if all(_finite(x, a, b) for x, a, b in zip(value, los, his)):
            return None
        return "a vector out of range or not finite"
    return "a value for a control of an unknown kind"


class Guard:
    """Checks each incoming message against the server's controls; see the module."""

    def __init__(self, server: viser.ViserServer, max_upload_bytes: int = MAX_UPLOAD_BYTES):
        self.server = server
        self.max_upload_bytes = max_upload_bytes
        self.refused: Counter[str] = Counter()

    def _control(self, client_id: Any, uid: str) -> Any:
        """The control ``uid`` as client ``client_id`` sees it: the server's or its own."""
        handle = vp.input_handle(self.server.gui, uid)
        if handle is None:
            client = self.server.get_clients().get(client_id)
            if client is not None:
                handle = vp.input_handle(client.gui, uid)
        return handle

    def check(self, message: Any, client_id: Any = None) -> tuple[str | None, Any]:
        """(why the message must be dropped or None, the control it aimed at or None)."""
        kind = type(message)
        if kind is vp.GuiUpdateMessage:
            handle = self._control(client_id, message.uuid)
            updates = message.updates
            if not isinstance(updates, dict) or set(updates) != {"value"}:
                return "a GUI update of something other than value", handle
            if handle is None:
                return None, None  # viser ignores it
            return check_value(handle, updates["value"]), handle
        if kind is vp.FileTransferStartUpload:
            handle = self._control(client_id, message.source_component_uuid)
            if not isinstance(handle, GuiUploadButtonHandle):
                return "an upload to a control that is not an upload button", None
            size, parts = message.size_bytes, message.part_count
            if not (_finite(size, 0, self.max_upload_bytes) and _finite(parts, 0, size + 1)):
                return "an upload too large or of a bad size", None
            return None, handle
        if kind is vp.TransformControlsUpdateMessage:
            pose = (message.position, message.wxyz)
            if not all(isinstance(v, (list, tuple)) for v in pose) or not (
                len(pose[0]) == 3 and len(pose[1]) == 4 and all(map(_finite, (*pose[0], *pose[1])))
            ):
                return "a gizmo pose that is not finite", None
        return None, None

    def guarded(self, dispatch: Dispatch, answer: bool) -> Dispatch:
        """``dispatch`` (viser's handling of an incoming message, the server's or one
        connection's) behind the check; ``answer``: count, log and answer a refusal (the
        server's copy of each message does, a connection's does not)."""

        async def checked(client_id: Any, message: Any) -> None:
            why, handle = self.check(message, client_id)
            if (
                why is None
                and type(message) in ACTS
                and not vp.has_connected(self.server, client_id)
            ):
                why = "a message from a client that has not finished connecting"
            if why is None:
                await dispatch(client_id, message)
                return
            if answer:
                self._refuse(client_id, why, handle)

        return checked

    def wrap(self, connection: Any) -> None:
        """Put the check in front of one connection's dispatch."""
        vp.guard_dispatch(connection, lambda dispatch: self.guarded(dispatch, answer=False))

    def _refuse(self, client_id: Any, why: str, handle: Any) -> None:
        self.refused[why] += 1
        if self.refused[why] == 1:
            log.warning("refused a client's message: %s (logged once)", why)
        client = self.server.get_clients().get(client_id)
        if client is None or handle is None or isinstance(handle, GuiButtonHandle):
            return
        value = vp.stored_value(handle)
        if not isinstance(value, UploadedFile):
            vp.send_value(client, handle, value)


def install(server: viser.ViserServer, max_upload_bytes: int = MAX_UPLOAD_BYTES) -> Guard:
    """Guard ``server`` and each connection made to it from now on."""
    guard = Guard(server, max_upload_bytes)
    vp.guard_server(server, lambda dispatch: guard.guarded(dispatch, answer=True), guard.wrap)
    return guard


__all__ = ["Guard", "check_value", "install"]
