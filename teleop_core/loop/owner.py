"""``Ownership``: who runs the loop: one owner thread, commands from the others queued to
its tick boundary; and ``command``, the decorator that makes a ``Teleoperator`` method one.

A thread that steps a ``Teleoperator`` for good (the app's simulation thread,
``app.realtime``) calls ``own()``. From then on:

- a command's input is checked on the calling thread (``commands``, ``workspace``,
  ``walls``: bad input raises there, and nothing is queued); its ``@command`` part,
  called from another thread, is queued; the owner runs it at its next tick boundary
  (between two stretches of ``step``, or in ``serve()`` while it does not step), and the
  caller waits for it and gets its result, or its error (what depends on the state then:
  a wall removed meanwhile). The law, and the energy bookkeeping of a command
  (``Snapshots.accounting``), run only on the owner;
- the owner publishes an immutable snapshot, the ``State`` and the body poses of one
  instant, after each command it ran and every ``PUBLISH_PERIOD`` of wall time it steps;
  ``latest()`` returns it, and ``state`` read from another thread returns its ``State``.

Without an owner (a script stepping on its own thread) everything runs on the caller's
thread under the loop's lock, as it is given. Inside ``batch()`` the commands run at once
on the thread that holds the batch: the loop is held at a tick boundary meanwhile.

The part owns the loop's lock, the owner's ident, the queue and the published snapshot.
It is given ``instant`` (the ``State`` and body poses of this instant, which it publishes) and
``journal`` (``Journal.record``: where a command that ran is journaled); it knows no
other part.
"""

from __future__ import annotations

import contextlib
import functools
import threading
import time
from collections import deque
from collections.abc import Callable, Iterator
from concurrent.futures import Future
from typing import Any, Protocol

from teleop_core.errors import ConfigError

__all__ = ["PUBLISH_PERIOD", "Ownership", "command"]

PUBLISH_PERIOD = 1.0 / 60.0  # s of wall time between two snapshots the owner publishes
WAIT = 0.05  # s a queued command's caller waits before it looks whether the owner left


class _Commanded(Protocol):
    """What a ``command``'s method is bound to: an object whose loop an ``Ownership`` runs
    (a ``Teleoperator``)."""

    _ownership: Ownership


def command(method: Callable) -> Callable:
    """Mark a ``Teleoperator`` method a command: run at the next tick boundary by the
    loop's owner if another thread owns it (the caller waits for it), else here. Either way
    it runs with the loop's lock held, so its body takes no lock of its own. A command
    that succeeds, and was not called by another, is journaled by its method's name with
    the tick it ran at (``journal``): a recording replays it by that name."""
    name = method.__name__

    @functools.wraps(method)
    def run(self: _Commanded, *args: Any) -> Any:
        return self._ownership.call(name, method.__get__(self), args)

    return run


class Ownership:
    """The owner thread, its queue of commands and its published snapshot (the module
    docstring)."""

    def __init__(
        self,
        instant: Callable[[], tuple],
        journal: Callable[[str, tuple], None],
    ) -> None:
        self.lock = threading.RLock()  # the loop's: held by whoever runs it now
        self.owner: int | None = None  # the owner thread's ident, or None
        self.queue: deque = deque()  # (name, run, args, Future) waiting for the owner
        self.published: tuple | None = None  # (State, body poses) the owner published last
        self._published_at = -float("inf")  # its perf_counter time
        self._held = threading.local()  # .depth: this thread's batch() nesting
        self._depth = 0  # how deep in commands the loop's lock holder is
        self._refusal: str | None = None  # why commands from other threads are refused
        self._instant, self._journal = instant, journal

    def call(self, name: str, run: Callable, args: tuple) -> Any:
        """Run the command ``name`` (``run(*args)``) here or on the owner, journaled."""
        self.check_accepted()
        if self.runs_here():
            with self.lock:
                return self._journaled(name, run, args)
        return self._submit(name, run, args)

    def _journaled(self, name: str, run: Callable, args: tuple) -> Any:
        depth = self._depth
        self._depth = depth + 1
        try:
            result = run(*args)
        finally:
            self._depth = depth
        if depth == 0:
            self._journal(name, args)
        return result

    def own(self) -> None:
        """Make the calling thread the owner, and publish this instant."""
        with self.lock:
            self.owner = threading.get_ident()
            self._publish()

    def disown(self) -> None:
        """Let go (the owner only); the commands still queued run now."""
        with self.lock:
            if self.owner != threading.get_ident():
                raise ConfigError("only the thread that owns the loop can let it go")
            self.owner, self.published = None, None
            self._serve()

    def refuse_commands(self, why: str | None) -> None:
        """Refuse other threads' commands with ``ValueError(why)``; None accepts them."""
        self._refusal = why

    def check_accepted(self) -> None:
        """ValueError if commands from this thread are refused (``refuse_commands``)."""
        if self._refusal is not None and self.owner != threading.get_ident():
            raise ConfigError(self._refusal)

    @contextlib.contextmanager
    def batch(self) -> Iterator[None]:
        """The commands given inside run at once on this thread, the loop held meanwhile."""
        self.check_accepted()
        with self.lock:
            self._held.depth = getattr(self._held, "depth", 0) + 1
            try:
                yield
            finally:
                self._held.depth -= 1

    def publish(self) -> None:
        """Publish this instant now (the owner only; a no-op elsewhere)."""
        if self.owner == threading.get_ident():
            with self.lock:
                self._publish()

    def serve(self) -> None:
        """Run the queued commands now (the owner only, taking the lock)."""
        if self.owner == threading.get_ident() and self.queue:
            with self.lock:
                self._serve()

    def latest(self) -> tuple:
        """What the owner published last, or, on the owner's thread or without one, this
        instant's ``instant()``."""
        published = self.published
        if published is not None and not self.runs_here():
            return published
        with self.lock:
            return self._instant()

    def runs_here(self) -> bool:
        """Whether a command called now runs on this thread: no owner, the owner itself, or
        inside a ``batch()`` (the loop held at a tick boundary)."""
        owner = self.owner
        return (
            owner is None or owner == threading.get_ident() or getattr(self._held, "depth", 0) > 0
        )

    def _submit(self, name: str, run: Callable, args: tuple) -> Any:
        done: Future = Future()
        self.queue.append((name, run, args, done))
        while True:
            try:
                return done.result(timeout=WAIT)
            except TimeoutError:
                if self.owner is None:  # the owner let go meanwhile: run what is left here
                    with self.lock:
                        self._serve()

    def serve_now(self) -> None:
        """Run the queued commands at this tick boundary (the lock held: ``step``'s)."""
        self._serve()

    def _serve(self) -> None:
        """Run the queued commands, in order, at this tick boundary (the lock held), then
        publish what they did before their callers learn that they are done."""
        served: list[tuple[Future, Any, BaseException | None]] = []
        while self.queue:
            name, run, args, done = self.queue.popleft()
            try:
                served.append((done, self._journaled(name, run, args), None))
            except BaseException as err:  # noqa: BLE001 - the caller gets it, the loop goes on
                served.append((done, None, err))
        if not served:
            return
        if self.owner is not None:
            self._publish()
        for done, result, error in served:
            if error is None:
                done.set_result(result)
            else:
                done.set_exception(error)

    def _publish(self) -> None:
        """The owner's snapshot of this instant, with the body poses (the lock held)."""
        self.published = self._instant()
        self._published_at = time.perf_counter()

    def publish_if_due(self) -> None:
        """Publish if ``PUBLISH_PERIOD`` of wall time has passed since the last."""
        if time.perf_counter() - self._published_at >= PUBLISH_PERIOD:
            with self.lock:
                self._publish()
