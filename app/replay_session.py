"""A ``Session``'s replays: a recording loaded in the browser, played on a timeline, and
taken over live from any instant.

A mixin of ``app.session.Session``. Loading a recording makes its loop again
(``teleop_core.record.replay.Replayer``) and runs the session over it: the real-time loop steps
the replay (``RealTimeLoop.replayer``) at the timeline's speed, and every command from
the browser is refused meanwhile (``Teleoperator.refuse_commands``). Seeking forward
steps the replay on at once; seeking back makes it again from its start, at the compiled
loop's speed. "Take over here" lets the commands in
again and runs on live from that instant. A file that cannot be replayed is refused with
a message, and the session runs on unchanged.
"""

from __future__ import annotations

import logging
import threading
from typing import Any

from app.realtime import RealTimeLoop
from app.viewer import TeleopApp
from teleop_core import Teleoperator
from teleop_core.record.recording import Recording
from teleop_core.record.replay import Replayer

log = logging.getLogger(__name__)

__all__ = ["REFUSAL", "ReplaySession"]

REFUSAL = "a recording is replaying: press Take over here to drive from this instant"


class ReplaySession:
    """``Session``'s replays (a mixin): what it uses of ``Session`` is declared here."""

    app: TeleopApp
    loop: RealTimeLoop
    tele: Teleoperator
    replay: tuple[Replayer, str] | None  # while a recording is replayed, and its file's name
    replays: int
    _lock: threading.Lock

    def start(self) -> None:
        raise NotImplementedError  # ``Session``'s

    def stop(self) -> None:
        raise NotImplementedError  # ``Session``'s

    def _redraw(self, tele: Teleoperator, replayer: Replayer | None = None) -> None:
        raise NotImplementedError  # ``Session``'s

    def play_later(self, recording: Recording, name: str, event: Any = None) -> None:
        """``play`` on a thread of its own: for a GUI callback, which must return soon."""
        threading.Thread(
            target=self.play, args=(recording, name, event), name="replay", daemon=True
        ).start()

    def play(
        self,
        recording: Recording,
        name: str,
        event: Any = None,
        at_tick: int | None = None,
        paused: bool = False,
    ) -> bool:
        """Replay ``recording`` (named ``name``) from its start, or from ``at_tick``.
        Returns whether it did; a recording that cannot be replayed changes nothing."""
        with self._lock:
            old_app = self.app
            try:
                replayer = Replayer(recording)
                replayer.run_to(replayer.start if at_tick is None else at_tick)
            except Exception as err:  # noqa: BLE001 - a bad file must not stop the demo
                old_app.callbacks.refused(event, "Recording not loaded", err)
                return False
            replayer.tele.refuse_commands(REFUSAL)
            self.stop()
            self.replay = (replayer, name)
            self._redraw(replayer.tele, replayer)
            if paused:
                self.loop.pause()
            self.start()
            self.replays += 1
        if at_tick is None:
            self.app.callbacks.notify(
                None,
                "Replaying",
                f"{name}: {recording.seconds:.1f} s. Live "
                "commands are off until you press Take over here.",
                error=False,
            )
        return True

    def seek(self, seconds: float, event: Any = None) -> None:
        """Move the replay to ``seconds`` into the recording."""
        if self.replay is None:
            return
        replayer, name = self.replay
        tick = replayer.tick_at(seconds)
        if tick >= replayer.tick:
            self.loop.seek(tick)
        else:
            threading.Thread(
                target=self.play,
                args=(replayer.recording, name, event, tick, self.loop.paused),
                daemon=True,
            ).start()

    def take_over(self, event: Any = None) -> None:
        """Run on live from the replay's instant: the browser's commands drive again."""
        with self._lock:
            if self.replay is None:
                return
            tele = self.tele
            paused = self.loop.paused
            self.stop()
            self.replay = None
            tele.refuse_commands(None)
            self._redraw(tele)
            if paused:
                self.loop.pause()
            self.start()
        self.app.callbacks.notify(
            event, "Live", f"taken over at t = {tele.time:.2f} s: the hand is yours", error=False
        )
        log.info("replay taken over at t = %.3f s", tele.time)
