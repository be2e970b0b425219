"""The callbacks every panel's controls are made with, and the notifications they send.

A GUI callback only checks what it was sent and writes it into state or calls a
``Teleoperator`` command (viser's habit); ``Callbacks`` makes that safe. ``action(do)`` is
a button's callback, ``input(apply, write_back)`` a control's: an error in either becomes
a notification to the client that acted (``notify``), and the server runs on; after an
input, the value in force goes back into its control, so that every client sees the
truth (``app.controls``). ``command`` runs one Teleoperator command the same way.
"""

from __future__ import annotations

import contextlib
import logging
import threading
from collections.abc import Callable
from typing import Any

import viser

from app import controls as c

log = logging.getLogger(__name__)

TOAST_SECONDS = (4.0, 8.0)  # how long a notification stays: news, an error

WriteBack = Callable[..., None]  # write_back(only=control): the value in force into it


def nothing(only: Any = None) -> None:
    """A write-back for a control whose value the app does not keep (the timeline's)."""


class Callbacks:
    """Notifications to a server's clients, one at a time each, and the GUI callbacks that
    report their errors through them."""

    def __init__(self, server: viser.ViserServer):
        self._server = server
        self.last_notification: tuple[str, str] | None = None  # (title, body), for tests
        self._toasts: dict[int, Any] = {}  # each client's notification showing, if any
        self._lock = threading.Lock()

    def notify(self, event: Any, title: str, body: str, error: bool = True) -> None:
        """Tell the client that acted (``event.client``), or every client, what happened."""
        client = getattr(event, "client", None)
        clients = [client] if client is not None else list(self._server.get_clients().values())
        (log.warning if error else log.info)("%s: %s", title, body)
        self.last_notification = (title, body)
        with self._lock:  # one at a time: the new one replaces what a client shows
            for cl in clients:
                with contextlib.suppress(Exception):  # gone already, or its client
                    self._toasts.pop(cl.client_id).remove()
                self._toasts[cl.client_id] = cl.add_notification(
                    title,
                    body,
                    color="red" if error else "green",
                    auto_close_seconds=TOAST_SECONDS[error],
                )

    def refused(self, event: Any, title: str, err: Exception) -> None:
        """Report an exception to the client that caused it; the server runs on."""
        if not isinstance(err, ValueError):  # not a refusal the code expected: keep the trace
            log.exception("%s", title)
        self.notify(
            event,
            title,
            str(err) if isinstance(err, ValueError) else f"{type(err).__name__}: {err}",
        )

    def command(
        self, call: Callable[..., Any], *args: Any, event: Any = None, **kwargs: Any
    ) -> Any:
        """Run one Teleoperator command; any error becomes a notification, nothing else
        (None is returned then)."""
        try:
            return call(*args, **kwargs)
        except Exception as err:  # noqa: BLE001 - one client's bad value must not stop the demo
            self.refused(event, "Not applied", err)
            return None

    def action(self, do: Callable[[Any], Any]) -> Callable[[Any], None]:
        """A button's callback: ``do(event)``, any error reported to the client that pressed."""

        def callback(event: Any) -> None:
            try:
                do(event)
            except Exception as err:  # noqa: BLE001
                self.refused(event, "Not done", err)

        return callback

    def input(self, apply: Callable[[Any], Any], write_back: WriteBack) -> Callable[[Any], None]:
        """A control's callback: ``apply(value sent)`` checks and commands it; then the value
        in force goes back into that control, so every client sees the truth
        (``write_back(only=control)``)."""

        def callback(event: Any) -> None:
            if c.writing():  # the app's own write-back: nothing to do
                return
            self.command(apply, event.target.value, event=event)
            write_back(only=event.target)

        return callback


__all__ = ["TOAST_SECONDS", "Callbacks", "WriteBack", "nothing"]
