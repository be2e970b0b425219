"""The Control tab's Arms folder: which arm is the master and which the slave. Picking
another in either dropdown rebuilds the session for the new pair (``app.session``): the
scene and panels are drawn again, the walls kept where they fit, and a message says what
was derived and what was left out.

``ArmsPanel`` is given the Teleoperator, the callbacks and the session that switches (or
None: then a switch is refused).
"""

from __future__ import annotations

import threading
from typing import Any

from app import controls as c
from app.callbacks import Callbacks
from teleop_core import Teleoperator
from teleop_core.arms.library import available
from teleop_core.errors import ConfigError


class ArmsPanel:
    """The Arms folder (none for a loop made from a scene of its own: nothing to switch)."""

    def __init__(self, gui: Any, tele: Teleoperator, callbacks: Callbacks, session: Any):
        self._tele, self._session = tele, session
        self.arm_master: Any = None
        self.arm_slave: Any = None
        if tele.arms is None:
            return
        with gui.add_folder("Arms"):
            options = self._options()
            master, slave = tele.arms
            self.arm_master = gui.add_dropdown("Master", options, initial_value=master)
            self.arm_slave = gui.add_dropdown("Slave", options, initial_value=slave)
            m, s = tele.arm_titles
            gui.add_markdown(
                f"Master: {m}.  \nSlave: {s}.  \nAnother arm rebuilds the scene "
                "for the pair, keeping the walls that fit."
            )
            self.arm_master.on_update(callbacks.input(lambda v: self._choose(v, None), self.show))
            self.arm_slave.on_update(callbacks.input(lambda v: self._choose(None, v), self.show))

    def _pair(self) -> tuple[str, str]:
        """The arms in force (the folder exists only for a loop made of two arms)."""
        arms = self._tele.arms
        if arms is None:
            raise ConfigError("this loop was made from a scene of its own: no arms to switch")
        return arms

    def _options(self) -> tuple[str, ...]:
        """The library's arms, and the session's own where it is a file."""
        return tuple(dict.fromkeys((*available(), *self._pair())))

    def _choose(self, master: str | None, slave: str | None) -> None:
        options = self._options()
        now = self._pair()
        pair = (
            now[0] if master is None else c.choice(master, "master", options),
            now[1] if slave is None else c.choice(slave, "slave", options),
        )
        if pair == now:
            return
        if self._session is None:
            raise ConfigError("this app has no session to switch the arms of")
        self._session.switch_later(*pair)

    def show(self, only: Any = None) -> None:
        """The dropdowns back to the arms in force (a switch redraws them when it is done)."""
        arms = self._tele.arms
        if arms is None:
            return
        with c.writing_back():
            for handle, arm in ((self.arm_master, arms[0]), (self.arm_slave, arms[1])):
                if only is None or only is handle:
                    handle.value = arm

    def load_with_arms(self, scene: Any, content: bytes, event: Any) -> None:
        """A scene file for other arms: switch to them, then load it into the new session."""
        session = self._session
        if session is None:
            raise ConfigError("the scene file is for other arms, and this app cannot switch")

        def switch_then_load() -> None:
            if session.switch(*scene.arms, event=event):
                session.app.load_scene_bytes(content, event)

        threading.Thread(target=switch_then_load, name="load-scene-arms", daemon=True).start()


__all__ = ["ArmsPanel"]
