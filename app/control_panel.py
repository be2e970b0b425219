"""The Control tab: its Run, View, Safety, Gains and Loop and modes folders and the
Teleoperator commands behind them, and the folders it holds in their places: Arms
(``app.arms_panel``), Presets and Scene file (``app.scene_files``), Channel
(``app.channel_panel``) and Recording (``app.recording_panel``).

``ControlPanel`` owns those folders' parts and gives them what they need: the
Teleoperator, the hand's target (``app.hand``), the callbacks (``app.callbacks``), and its
own ``loop_held``, ``restart`` and ``apply_scene``. Each callback checks what it was sent
and writes the value in force back into its control (``app.controls``). The View folder
is only a place: each tab puts its own View controls in it (``app.tab_view``).
"""

from __future__ import annotations

import contextlib
import dataclasses
import functools
from collections.abc import Callable, Iterator
from typing import Any

import viser

from app import controls as c
from app.arms_panel import ArmsPanel
from app.callbacks import Callbacks
from app.channel_panel import ChannelPanel
from app.controls import GAIN_SLIDERS
from app.hand import HandTarget
from app.realtime import RealTimeLoop
from app.recording_panel import RecordingPanel
from app.scene import Scene
from app.scene_files import PresetsPanel, SceneFilePanel
from app.tab_view import TabViews
from teleop_core import State, Teleoperator
from teleop_core.law.modes import ORIENTATIONS, REDUNDANCIES
from teleop_core.record.scene_file import apply_scene, parse_scene, scene_to_json

DEFAULT_PERIOD = 1e-3  # what Reset returns to, with the pair's own gains
WATCHDOG_OFF = (
    "Nothing will safe-stop the loop when it makes energy (the energy and limit "
    "watchdogs are off); the motors' torque and speed limits still act. For "
    "watching an instability, such as the limit cycle at high gain. Reset turns "
    "the watchdog back on."
)


class ControlPanel:
    """The Control tab over ``tele`` and its real-time ``loop``.

    ``home`` is the Teleoperator's state at the start; ``session`` the ``app.session.Session``
    that switches arms and replays (or None); ``walls_changed()`` redraws the walls after a
    preset or a scene file changed them."""

    def __init__(
        self,
        server: viser.ViserServer,
        tele: Teleoperator,
        loop: RealTimeLoop,
        scene: Scene,
        hand: HandTarget,
        callbacks: Callbacks,
        home: State,
        session: Any,
        walls_changed: Callable[[], None],
    ):
        self._tele, self._loop, self._hand = tele, loop, hand
        self._walls_changed, self._notify = walls_changed, callbacks.notify
        gui, act, put = server.gui, callbacks.action, callbacks.input
        with gui.add_folder("Run"):
            self.pause_button = gui.add_button("Pause")
            self.pause_button.on_click(act(lambda _: self._toggle_pause()))
            gui.add_button("Reset").on_click(act(lambda _: self.reset()))
            gui.add_button("Home (hand back to start)").on_click(act(lambda _: hand.home()))
            self.clutch = gui.add_checkbox("Clutch (hold the slave, free the master)", False)
            self.clutch.on_update(
                put(lambda v: tele.clutch(c.flag(v, "engaged")), self.show_in_force)
            )
        # each tab's own View controls (its camera, its arrows) go in here as it connects
        self.tabs = TabViews(
            server,
            gui.add_folder("View (this tab only)"),
            scene.workspace_outline,
            put,
            lambda client, view: callbacks.command(scene.view, client, view),
            scene.clearance(),
        )
        with gui.add_folder("Safety"):
            self.safety = gui.add_markdown("Running; no limit acting.")
            self.stop_button = gui.add_button("Safe stop", color="red")
            self.stop_button.on_click(act(lambda _: tele.stop("stopped from the browser")))
            self.resume_button = gui.add_button("Resume from the safe stop")
            self.resume_button.on_click(act(lambda _: self._resume()))
            lim = tele.limits
            top = min(1000.0, max(100.0, 2.0 * lim.reflected_force))  # a strong master's too
            self.force_limit = gui.add_slider(
                "Reflected force limit (N)", 1.0, top, 1.0, lim.reflected_force
            )
            self.force_limit.on_update(
                put(
                    lambda v: tele.set_limits(
                        reflected_force=c.number(v, "reflected_force", 1.0, top)
                    ),
                    self.show_in_force,
                )
            )
            self.watchdog_off = gui.add_checkbox(
                "Watchdog off (demonstration)", False, hint=WATCHDOG_OFF
            )
            self.watchdog_off.on_update(put(self.set_watchdog_off, self.show_in_force))
        self.arms = ArmsPanel(gui, tele, callbacks, session)
        self.presets = PresetsPanel(
            gui, tele, hand, callbacks, home, self.loop_held, self.restart, self.apply_scene
        )
        with gui.add_folder("Gains"):
            g = tele.gains
            self.gain_inputs: dict[str, Any] = {}
            self._gain_ranges: dict[str, tuple[float, float]] = {}
            for name in GAIN_SLIDERS:
                value = g.K_pselb[2] if name == "K_pselb" else getattr(g, name)
                label, lo, hi, step = c.gain_slider(name, value)  # around the pair's own
                self._gain_ranges[name] = (lo, hi)
                self.gain_inputs[name] = handle = gui.add_slider(label, lo, hi, step, value)
                handle.on_update(put(functools.partial(self._set_gain, name), self.show_in_force))
        with gui.add_folder("Loop and modes"):
            self.period = gui.add_number("Control period (ms)", 1.0, min=0.2, max=20.0, step=0.1)
            self.period.on_update(
                put(
                    lambda v: tele.set_control_period(c.number(v, "control_period_ms") * 1e-3),
                    self.show_in_force,
                )
            )
            self.orientation = gui.add_dropdown("Orientation", ORIENTATIONS.names)
            self.redundancy = gui.add_dropdown("Redundancy", REDUNDANCIES.names)
            self.orientation.on_update(
                put(
                    lambda v: tele.set_mode(orientation=c.choice(v, "orientation", ORIENTATIONS)),
                    self.show_in_force,
                )
            )
            self.redundancy.on_update(
                put(
                    lambda v: tele.set_mode(redundancy=c.choice(v, "redundancy", REDUNDANCIES)),
                    self.show_in_force,
                )
            )
            self.scale = gui.add_slider(
                "Position scale s", *c.RANGES["scale"], 0.1, tele.mapping.scale
            )
            self.scale.on_update(put(self._set_scale, self.show_in_force))
        self.channel = ChannelPanel(gui, tele, callbacks)
        self.scene_file = SceneFilePanel(
            server,
            tele,
            callbacks,
            self.tabs,
            self.loop_held,
            self.apply_scene,
            self.arms.load_with_arms,
        )
        self.recording = RecordingPanel(server, tele, loop, session, callbacks, hand)

    # ------------------------------------------------------------------ each frame
    def record(self, s: State) -> None:
        """Record snapshot ``s`` (each frame): the Channel folder's history."""
        self.channel.record(s)

    def show(self, s: State) -> None:
        """The tab's lines and plots for snapshot ``s`` (every half second)."""
        self.safety.content = self.safety_line(s)
        self.channel.show(s)
        self.recording.show()

    def safety_line(self, s: State) -> str:
        """The safety folder's text: a safe stop and why (or that the watchdog is off), and
        the limits acting now."""
        if s.safe_stop:
            head = f"**Safe-stopped:** {s.safe_stop}. Both arms are held; *Resume* or *Reset*."
        elif not self._tele.limits.watchdog:
            head = (
                "**Watchdog off (demonstration):** nothing will safe-stop the loop; the "
                f"motor limits act. Excess {s.watchdog_excess * 1e3:.1f} mJ."
            )
        else:
            head = f"Running; energy watchdog at {s.watchdog_excess * 1e3:.1f} mJ."
        acting = ", ".join(s.limits_active) if s.limits_active else "none"
        return f"{head}  \nLimits acting: {acting}."

    # ------------------------------------------------------------------------- Run
    def _toggle_pause(self) -> None:
        if self._loop.paused:
            self._loop.resume()
            self.pause_button.label = "Pause"
        else:
            self._loop.pause()
            self.pause_button.label = "Resume"

    @contextlib.contextmanager
    def loop_held(self, resume: bool) -> Iterator[None]:
        """Hold the loop while the block changes the simulation, so that the time it takes
        is not counted as lag; then run it (``resume``) or leave it as it was."""
        was_paused = self._loop.paused
        self._loop.pause()
        try:
            yield
        finally:
            if resume or not was_paused:
                self._loop.resume()  # its clock restarts at the simulation's time
                self.pause_button.label = "Pause"

    def restart(self) -> None:
        """After a reset: no sweep, the clutch off, the gizmo on the target."""
        self._hand.stop()
        if self._tele.clutched:
            self._tele.clutch(False)
        self._hand.show()

    def reset(self) -> None:
        """The arms home at rest, and the defaults of what a preset changes: the gains, the
        control period, the direct link, the watchdog on (the walls stay)."""
        tele = self._tele
        with self.loop_held(resume=True):
            tele.reset()
            tele.set_gains(**dataclasses.asdict(tele.defaults["gains"]))
            if tele.control_period != DEFAULT_PERIOD:
                tele.set_control_period(DEFAULT_PERIOD)
            tele.set_channel()
            tele.set_limits(watchdog=True)
            self.restart()
            self.show_in_force()

    def set_watchdog_off(self, value: Any) -> None:
        """The watchdog off (``value`` true: a demonstration, announced) or on again."""
        off = c.flag(value, "watchdog off")
        self._tele.set_limits(watchdog=not off)
        if off:
            self._notify(None, "Watchdog off (demonstration)", WATCHDOG_OFF)

    def _resume(self) -> None:
        """Leave a safe stop where the arms are; the gizmo goes to the hand's new target."""
        self._hand.stop()
        self._tele.resume()
        self._hand.show()

    # -------------------------------------------------------------------- settings
    def _set_gain(self, name: str, value: Any) -> None:
        lo, hi = self._gain_ranges[name]
        value = c.number(value, name, lo, hi)
        self._tele.set_gains(**{name: (0.0, 0.0, value) if name == "K_pselb" else value})

    def _set_scale(self, value: Any) -> None:
        self._tele.set_mapping(scale=c.number(value, "scale"))
        self.tabs.move_outline()

    def show_in_force(self, only: Any = None) -> None:
        """Write the settings in force into every control of the tab, or ``only`` that one (a
        no-op where they agree)."""
        tele, g = self._tele, self._tele.gains
        gains = [
            (handle, float(g.K_pselb[2] if name == "K_pselb" else getattr(g, name)))
            for name, handle in self.gain_inputs.items()
        ]
        c.show_in_force(
            gains
            + [
                (self.force_limit, float(tele.limits.reflected_force)),
                (self.period, round(tele.control_period * 1e3, 3)),
                (self.orientation, tele.orientation),
                (self.redundancy, tele.redundancy),
                (self.scale, float(tele.mapping.scale)),
                (self.clutch, bool(tele.clutched)),
                (self.watchdog_off, not tele.limits.watchdog),
                *self.presets.in_force(),
                *self.channel.in_force(),
            ],
            only,
        )

    def apply_scene(self, scene: Any) -> None:
        """``apply_scene``, all or nothing: if it fails part-way, the scene before is
        restored. Then every control, the outline and the walls show what is in force."""
        tele = self._tele
        before = scene_to_json(tele)
        try:
            apply_scene(tele, scene)
        except Exception:
            if scene_to_json(tele) != before:
                apply_scene(tele, parse_scene(before, max_walls=tele.plant.max_walls))
            raise
        finally:
            self.show_in_force()
            self.tabs.move_outline()
            self._walls_changed()


__all__ = ["DEFAULT_PERIOD", "WATCHDOG_OFF", "ControlPanel"]
