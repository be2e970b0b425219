"""The simulation thread: keeps simulated time equal to wall time at the control period
(times ``speed``, and stepping a ``replayer`` instead of the loop, while a recording
replays: ``app.replay_session``).

It steps the ``Teleoperator`` in small batches whenever the simulation has fallen
behind the wall clock, and sleeps otherwise. It measures the real-time factor, the
control rate achieved and how far behind it is, for the status line. It owns the loop
(``Teleoperator.own``): the commands the browser's callbacks give run here, between two
batches or while it waits, and the renderer reads the snapshot it publishes. If it ever falls
more than ``MAX_LAG`` behind (the machine was busy), it lets that time go and says so,
rather than racing to catch up. An exception in a tick pauses the loop and is kept
for the UI; the server stays up. No control law lives here.

The loop's clock follows the simulation's: whenever simulated time is not what the
loop's own steps made it (a reset sent it back to 0, a preset changed the period), the
loop starts its clock afresh from the new time and forgets the rates it measured, so
the status line never shows a lag or a real-time factor that did not happen.
"""

from __future__ import annotations

import contextlib
import logging
import os
import threading
import time
import traceback
from collections import deque
from collections.abc import Callable
from typing import TYPE_CHECKING, NamedTuple

if TYPE_CHECKING:  # (the simulation thread only steps what it is given)
    from teleop_core import Teleoperator
    from teleop_core.record.replay import Replayer

log = logging.getLogger(__name__)

MAX_LAG = 0.5  # s behind wall time before the loop gives up catching up
MAX_BATCH = 0.005  # s of simulation per batch, so commands are never held up long
WINDOW = 2.0  # s of wall time over which the rates are measured
MIN_WINDOW = 0.25  # s: over less, a rate says nothing (status: 0, "measuring")
WARNING_SECONDS = 10.0  # how long a warning stays on the status line


class LoopStatus(NamedTuple):
    real_time_factor: float  # simulated seconds per wall second, over the last WINDOW (0: not yet)
    control_rate: float  # ticks per wall second, over the last WINDOW (0: not measured yet)
    lag: float  # s the simulation is behind wall time now
    max_lag: float  # s, the largest lag seen since the last reset of the counters
    paused: bool
    error: str | None  # why the loop stopped, if it did
    warning: str | None


class RealTimeLoop:
    """Runs ``tele.step`` on its own thread so that simulated time tracks wall time."""

    def __init__(self, tele: Teleoperator, clock: Callable[[], float] = time.perf_counter) -> None:
        self.tele = tele
        self._clock = clock
        self._thread: threading.Thread | None = None
        self._stop = threading.Event()
        self._paused = threading.Event()
        self._samples: deque = deque()  # (wall time, sim time, ticks)
        self._ticks = 0
        self._lag = 0.0
        self._max_lag = 0.0
        self._error: str | None = None
        self._warning: str | None = None
        self._warning_at = 0.0
        self._reanchor = True
        self.replayer: Replayer | None = (
            None  # a ``teleop_core.record.replay.Replayer`` to step instead, if any
        )
        self.speed = 1.0  # simulated seconds per wall second
        self._seek: int | None = None  # a tick the replay should step on to, now

    def start(self) -> None:
        self._stop.clear()
        self._thread = threading.Thread(target=self._run, name="simulation", daemon=True)
        self._thread.start()

    def stop(self, timeout: float = 2.0) -> None:
        self._stop.set()
        if self._thread is not None:
            self._thread.join(timeout)

    def pause(self) -> None:
        self._paused.set()

    def resume(self) -> None:
        self._error = None
        self.restart_clock()
        self._paused.clear()

    def restart_clock(self) -> None:
        """Start the clock afresh at the simulation's time (after a reset or a preset), and
        forget the figures of the run before (``status`` reports none until it has)."""
        self._warning = None
        self._reanchor = True

    def set_speed(self, speed: float) -> None:
        """Run ``speed`` simulated seconds per wall second (a replay's 0.25 to 4)."""
        self.speed = float(speed)
        self._reanchor = True

    def seek(self, tick: int) -> None:
        """Step the replay on to ``tick`` at once (on this loop's thread), playing or not."""
        self._seek = int(tick)

    @property
    def paused(self) -> bool:
        return self._paused.is_set()

    def reset_counters(self) -> None:
        self._max_lag = 0.0
        self._samples.clear()

    def status(self) -> LoopStatus:
        if self._reanchor:  # the clock is about to restart: no figure of the last run holds
            return LoopStatus(0.0, 0.0, 0.0, self._max_lag, self.paused, self._error, None)
        samples: list = []
        for _ in range(3):  # the loop's thread may append while this copies: read it again
            try:
                samples = list(self._samples)
                break
            except RuntimeError:  # "deque mutated during iteration"
                continue
        rtf = rate = 0.0
        if len(samples) >= 2:
            (w0, s0, k0), (w1, s1, k1) = samples[0], samples[-1]
            if w1 - w0 >= MIN_WINDOW:
                rtf, rate = (s1 - s0) / (w1 - w0), (k1 - k0) / (w1 - w0)
        warning = self._warning if self._clock() - self._warning_at < WARNING_SECONDS else None
        return LoopStatus(rtf, rate, self._lag, self._max_lag, self.paused, self._error, warning)

    @staticmethod
    def _raise_priority() -> None:
        """Ask the OS to run this thread ahead of the browser and the rest, where allowed
        (a real-time loop's usual privilege); without it the loop still runs."""
        try:
            os.setpriority(os.PRIO_PROCESS, threading.get_native_id(), -10)
        except (OSError, AttributeError):
            pass

    def _run(self) -> None:
        self._raise_priority()
        self.tele.own()  # commands from other threads run here, at a tick boundary
        try:
            self._loop()
        finally:
            self.tele.disown()

    def _advance(self, n: int) -> bool:
        """Run n ticks, of the replay if there is one; False at the replay's end (paused)."""
        replayer = self.replayer
        if replayer is None:
            self.tele.step(n)
            return True
        left = replayer.end - replayer.tick
        if left <= 0:
            self.tele.publish()  # the replay's last instant is what the browser shows
            self._paused.set()
            return False
        replayer.run_to(replayer.tick + min(n, left))
        return True

    def _loop(self) -> None:
        wall0 = sim0 = expected = 0.0
        while not self._stop.is_set():
            if self._seek is not None and self.replayer is not None:
                tick, self._seek = self._seek, None
                self.replayer.run_to(tick)
                self.tele.publish()
                self._reanchor = True
            if self._paused.is_set():
                self._reanchor = True
                self._samples.clear()
                self.tele.serve()
                time.sleep(0.002)
                continue
            T = self.tele.control_period
            sim = self.tele.time
            if self._reanchor or abs(sim - expected) > 0.5 * T:  # someone else moved time
                wall0, sim0, expected = self._clock(), sim, sim
                self._lag = 0.0
                self._warning = None  # it was about the run before
                self._samples.clear()
                self._reanchor = False  # last: until here, status() reports nothing
            now = self._clock()
            lag = (now - wall0) * self.speed - (sim - sim0)  # s of simulated time
            self._lag = max(lag, 0.0)
            if lag > MAX_LAG:
                self._warning = f"fell {lag * 1e3:.0f} ms behind wall time; skipped ahead"
                self._warning_at = now
                log.warning(self._warning)
                wall0, sim0 = now, sim
                continue
            if lag < T:
                self.tele.serve()
                time.sleep(min(T - lag, 0.002))
                continue
            self._max_lag = max(self._max_lag, lag)
            n = max(1, min(int(lag / T), int(MAX_BATCH / T) or 1))
            try:
                if not self._advance(n):
                    continue
            except Exception as err:  # noqa: BLE001 - the server must stay up
                self._error = f"{type(err).__name__}: {err}"
                log.error("simulation paused: %s\n%s", self._error, traceback.format_exc())
                self._paused.set()
                continue
            self._ticks += n
            expected = self.tele.time
            if abs(expected - (sim + n * T)) > 0.5 * T:  # reset or re-timed during the batch
                self._reanchor = True
                continue
            samples = self._samples
            samples.append((self._clock(), expected, self._ticks))
            with contextlib.suppress(IndexError):  # reset_counters may empty it meanwhile
                while samples[-1][0] - samples[0][0] > WINDOW:
                    samples.popleft()
