"""The demo's one server and what runs on it now: a ``Teleoperator``, its real-time loop
and the app over them. ``Session.switch`` replaces all three with another pair of arms
(``teleop_core.record.scene_file.with_arms``: the walls, channel, period and orientation mode
kept where they fit; gains, mapping and redundancy derived for the new pair), and redraws
the browser's scene and panels for it.
"""

from __future__ import annotations

import logging
import threading
from typing import Any

import viser

from app.guard import Guard
from app.realtime import RealTimeLoop
from app.replay_session import REFUSAL, ReplaySession
from app.viewer import TeleopApp
from teleop_core import Teleoperator
from teleop_core.errors import ConfigError
from teleop_core.record.replay import Replayer
from teleop_core.record.scene_file import with_arms

log = logging.getLogger(__name__)

__all__ = ["Session"]


class Session(ReplaySession):
    def __init__(self, server: viser.ViserServer, guard: Guard | None, tele: Teleoperator) -> None:
        self.server, self.guard = server, guard
        self._lock = threading.Lock()  # one switch at a time
        self.switches = 0  # switches done, for tests and scripts that wait on one
        self.recording = None  # the last recording made in this session (to download)
        self.replay = None  # (Replayer, file name) while a recording is replayed
        self.replays = 0  # replays started (a load, or a seek back), for tests and scripts
        self.tele, self.loop, self.app = self._over(tele)

    def _over(
        self, tele: Teleoperator, replayer: Replayer | None = None
    ) -> tuple[Teleoperator, RealTimeLoop, TeleopApp]:
        loop = RealTimeLoop(tele)
        loop.replayer = replayer
        app = TeleopApp(tele, self.server, loop, session=self, guard=self.guard)
        return tele, loop, app

    def _redraw(self, tele: Teleoperator, replayer: Replayer | None = None) -> None:
        """The browser's scene and panels cleared, and drawn again over ``tele`` (stepped by
        ``replayer`` if given)."""
        with self.server.atomic():
            self.server.scene.reset()
            self.server.gui.reset()
        self.tele, self.loop, self.app = self._over(tele, replayer)

    def start(self) -> None:
        self.loop.start()
        self.app.start()

    def stop(self) -> None:
        self.app.stop()
        self.loop.stop()

    def switch_later(self, master: str, slave: str, event: Any = None) -> None:
        """``switch`` on a thread of its own: for a GUI callback, which must return soon."""
        threading.Thread(
            target=self.switch, args=(master, slave, event), name="switch-arms", daemon=True
        ).start()

    def switch(self, master: str, slave: str, event: Any = None) -> bool:
        """Run another pair of arms. A pair that cannot be made is refused with a message
        and the session runs on unchanged. Returns whether it switched."""
        with self._lock:
            old_app = self.app
            try:
                if self.replay is not None:
                    raise ConfigError(REFUSAL)
                tele, left_out = with_arms(self.tele, master, slave)
            except Exception as err:  # noqa: BLE001 - a bad arm file must not stop the demo
                old_app.callbacks.refused(event, "Arms not changed", err)
                old_app.control.arms.show()
                return False
            paused, old = self.loop.paused, self.tele
            self.stop()
            try:
                self._redraw(tele)
            except Exception:  # noqa: BLE001 - a drawing failure: back to the pair before
                log.exception(
                    "the app for %s failed; the session runs on with %s", tele.arms, old.arms
                )
                self._redraw(old)
                self.start()
                self.app.callbacks.notify(
                    None,
                    "Arms not changed",
                    "drawing the new pair failed (see the "
                    "server's log); the session runs on as it was",
                )
                return False
            if paused:
                self.loop.pause()
            self.start()
            self.switches += 1
        kept = len(tele.walls)
        body = (
            f"Master: {tele.arm_titles[0]}. Slave: {tele.arm_titles[1]}. Gains, scale "
            f"({tele.mapping.scale:g}) and redundancy ({tele.redundancy}) derived for the "
            f"pair; {kept} wall{'s' * (kept != 1)} kept."
        )
        if left_out:
            body += " Left out: " + "; ".join(left_out)
        self.app.callbacks.notify(None, "Arms changed", body, error=bool(left_out))
        log.info("arms switched to %s", tele.arms)
        return True
