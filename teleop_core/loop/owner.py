"""Who runs the loop: one owner thread, commands from the others queued to its tick boundary.

A thread that steps a ``Teleoperator`` for good (the app's simulation thread,
``app.realtime``) calls ``own()``. From then on:

- a command's input is checked on the calling thread (``loop_commands``, ``loop_walls``:
  bad input raises there, and nothing is queued); its ``@command`` part, called from
  another thread, is queued; the owner runs it at its next tick boundary (between two
  stretches of ``step``, or in ``serve()`` while it does not step), and the caller waits
  for it and gets its result, or its error (what depends on the state then: a wall
  removed meanwhile). The law, and the energy bookkeeping of a command
  (``_accounting``), run only on the owner;
- the owner publishes an immutable snapshot, the ``State`` and the body poses of one
  instant, after each command it ran and every ``PUBLISH_PERIOD`` of wall time it steps;
  ``latest()`` returns it, and ``state`` read from another thread returns its ``State``.

Without an owner (a script stepping on its own thread) everything runs on the caller's
thread under the loop's lock, as it is given. Inside ``batch()`` the commands run at once
on the thread that holds the batch: the loop is held at a tick boundary meanwhile.
"""

from __future__ import annotations

import functools
import threading
import time
from collections import deque
from concurrent.futures import Future

from teleop_core.errors import ConfigError

__all__ = ["PUBLISH_PERIOD", "Ownership", "command"]

PUBLISH_PERIOD = 1.0 / 60.0  # s of wall time between two snapshots the owner publishes
WAIT = 0.05  # s a queued command's caller waits before it looks whether the owner left


def command(method):
    """Mark a ``Teleoperator`` method a command: run at the next tick boundary by the
    loop's owner if another thread owns it (the caller waits for it), else here. Either way
    it runs with the loop's lock held, so its body takes no lock of its own. A command
    that succeeds, and was not called by another, is journaled with the tick it ran at
    (``loop_recording``)."""
    name = method.__name__

    @functools.wraps(method)
    def journaled(self, *args):
        depth = self._command_depth
        self._command_depth = depth + 1
        try:
            result = method(self, *args)
        finally:
            self._command_depth = depth
        if depth == 0:
            self._journal_command(name, args)
        return result

    @functools.wraps(method)
    def run(self, *args):
        self._check_accepted()
        if self._runs_here():
            with self._lock:
                return journaled(self, *args)
        return self._submit(journaled, args, {})

    return run


class Ownership:
    """``Teleoperator``'s owner thread, its queue of commands and its published snapshot
    (a mixin)."""

    def _init_ownership(self) -> None:
        self._owner: int | None = None  # the owner thread's ident, or None
        self._queue: deque = deque()  # (method, args, kwargs, Future) waiting for the owner
        self._published = None  # (State, body poses) the owner published last
        self._published_at = -float("inf")  # its perf_counter time
        self._held = threading.local()  # .depth: this thread's batch() nesting
        self._command_depth = 0  # how deep in commands the loop's lock holder is
        self._refusal: str | None = None  # why commands from other threads are refused

    def own(self) -> None:
        """Make the calling thread the loop's owner (see ``teleop_core.loop.owner``)."""
        with self._lock:
            self._owner = threading.get_ident()
            self._publish()

    def disown(self) -> None:
        """Let go of the loop (the owner only): every thread runs its own commands again;
        the commands still queued are run now."""
        with self._lock:
            if self._owner != threading.get_ident():
                raise ConfigError("only the thread that owns the loop can let it go")
            self._owner, self._published = None, None
            self._serve()

    def refuse_commands(self, why: str | None) -> None:
        """Refuse every command from a thread other than the owner's with ``ValueError(why)``
        (a replay drives the loop meanwhile); None accepts them again."""
        self._refusal = why

    def _check_accepted(self) -> None:
        """ValueError if commands from this thread are refused (``refuse_commands``)."""
        if self._refusal is not None and self._owner != threading.get_ident():
            raise ConfigError(self._refusal)

    def publish(self) -> None:
        """Publish this instant's snapshot now (the owner, before it stops stepping a while)."""
        if self._owner == threading.get_ident():
            with self._lock:
                self._publish()

    def serve(self) -> None:
        """Run the queued commands now (the owner, while it does not step)."""
        if self._owner == threading.get_ident() and self._queue:
            with self._lock:
                self._serve()

    def latest(self):
        """``(state, body_poses)`` of one instant: what the owner published last, or, without
        an owner (or on the owner's thread), the current ones."""
        published = self._published
        if published is not None and not self._runs_here():
            return published
        with self._lock:
            return self._snapshot(self._current()), self.body_poses()

    # ------------------------------------------------------------------- internals
    def _runs_here(self) -> bool:
        """Whether a command called now runs on this thread: no owner, the owner itself, or
        inside a ``batch()`` (the loop held at a tick boundary)."""
        owner = self._owner
        return (
            owner is None or owner == threading.get_ident() or getattr(self._held, "depth", 0) > 0
        )

    def _submit(self, method, args, kwargs):
        done: Future = Future()
        self._queue.append((method, args, kwargs, done))
        while True:
            try:
                return done.result(timeout=WAIT)
            except TimeoutError:
                if self._owner is None:  # the owner let go meanwhile: run what is left here
                    with self._lock:
                        self._serve()

    def _serve(self) -> None:
        """Run the queued commands, in order, at this tick boundary (the lock held), then
        publish what they did before their callers learn that they are done."""
        served = []
        while self._queue:
            method, args, kwargs, done = self._queue.popleft()
            try:
                served.append((done, method(self, *args, **kwargs), None))
            except BaseException as err:  # noqa: BLE001 - the caller gets it, the loop goes on
                served.append((done, None, err))
        if not served:
            return
        if self._owner is not None:
            self._publish()
        for done, result, err in served:
            if err is None:
                done.set_result(result)
            else:
                done.set_exception(err)

    def _publish(self) -> None:
        """The owner's snapshot of this instant, with the body poses (the lock held)."""
        self._published = self._snapshot(self._current()), self.body_poses()
        self._published_at = time.perf_counter()

    def _publish_if_due(self) -> None:
        if time.perf_counter() - self._published_at >= PUBLISH_PERIOD:
            with self._lock:
                self._publish()
