"""The Control tab's Arms folder: which arm is the master and which the slave. Picking
another in either dropdown rebuilds the session for the new pair (``app.session``): the
scene and panels are drawn again, the walls kept where they fit, and a message says what
was derived and what was left out.

A mixin of ``TeleopApp``, as ``ControlPanel`` is (it uses the app's ``tele``, ``session``,
``_input`` and ``_refused``).
"""

from __future__ import annotations

import threading

from app import controls as c
from teleop_core.arms.library import available
from teleop_core.errors import ConfigError


class ArmsPanel:
    def _arm_options(self) -> tuple[str, ...]:
        """The library's arms, and the session's own where it is a file."""
        return tuple(dict.fromkeys((*available(), *self.tele.arms)))

    def _build_arms_folder(self, gui) -> None:
        if self.tele.arms is None:  # a loop made from a scene of its own: nothing to switch
            return
        with gui.add_folder("Arms"):
            options = self._arm_options()
            master, slave = self.tele.arms
            self.arm_master = gui.add_dropdown("Master", options, initial_value=master)
            self.arm_slave = gui.add_dropdown("Slave", options, initial_value=slave)
            m, s = self.tele.arm_titles
            gui.add_markdown(
                f"Master: {m}.  \nSlave: {s}.  \nAnother arm rebuilds the scene "
                "for the pair, keeping the walls that fit."
            )
            self.arm_master.on_update(
                self._input(lambda v: self._choose_arms(v, None), self._show_arms)
            )
            self.arm_slave.on_update(
                self._input(lambda v: self._choose_arms(None, v), self._show_arms)
            )

    def _choose_arms(self, master: str | None, slave: str | None) -> None:
        options = self._arm_options()
        now = self.tele.arms
        pair = (
            now[0] if master is None else c.choice(master, "master", options),
            now[1] if slave is None else c.choice(slave, "slave", options),
        )
        if pair == now:
            return
        session = getattr(self, "session", None)
        if session is None:
            raise ConfigError("this app has no session to switch the arms of")
        session.switch_later(*pair)

    def _show_arms(self, only=None) -> None:
        """The dropdowns back to the arms in force (a switch redraws them when it is done)."""
        if self.tele.arms is None:
            return
        with c.writing_back():
            for handle, arm in (
                (self.arm_master, self.tele.arms[0]),
                (self.arm_slave, self.tele.arms[1]),
            ):
                if only is None or only is handle:
                    handle.value = arm

    def _load_with_arms(self, scene, content: bytes, event) -> None:
        """A scene file for other arms: switch to them, then load it into the new session."""
        session = getattr(self, "session", None)
        if session is None:
            raise ConfigError("the scene file is for other arms, and this app cannot switch")

        def switch_then_load() -> None:
            if session.switch(*scene.arms, event=event):
                session.app.load_scene_bytes(content, event)

        threading.Thread(target=switch_then_load, name="load-scene-arms", daemon=True).start()


__all__ = ["ArmsPanel"]
