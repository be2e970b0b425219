"""The Control tab: the Run, View, Safety, Gains and Loop and modes folders, the hand's
gizmo, and the Teleoperator commands behind them; the tab's Presets, Channel and Scene
file folders are ``SceneFiles``' (``app.scene_files``) and ``ChannelPanel``'s
(``app.channel_panel``), built here in their places.

A mixin of ``TeleopApp``, as ``WallsPanel`` is (it uses the app's ``tele``, ``server``,
``loop``, ``scene``, ``_home``, ``_script``, ``preset_name`` and its callbacks
``_command``, ``_action``, ``_input``, ``_notify`` and ``_refused``). Each callback checks
what it was sent and writes the value in force back into its control (``app.controls``).
The View folder is only a place: each tab puts its own View controls in it
(``app.tab_view``).
"""

from __future__ import annotations

import contextlib
import dataclasses
import time

import numpy as np

from app import controls as c
from app.controls import GAIN_SLIDERS
from app.tab_view import TabViews
from teleop_core.law.modes import ORIENTATIONS, REDUNDANCIES
from teleop_core.math import euler_parameters as ep

DEFAULT_PERIOD = 1e-3  # what Reset returns to, with the pair's own gains
WATCHDOG_OFF = (
    "Nothing will safe-stop the loop when it makes energy (the energy and limit "
    "watchdogs are off); the motors' torque and speed limits still act. For "
    "watching an instability, such as the limit cycle at high gain. Reset turns "
    "the watchdog back on."
)


def _quat_y(degrees: float) -> np.ndarray:
    half = np.radians(degrees) / 2
    return np.array([np.cos(half), 0.0, np.sin(half), 0.0])


class ControlPanel:
    def _build_control_panel(self) -> None:
        gui, act = self.server.gui, self._action
        with gui.add_folder("Run"):
            self.pause_button = gui.add_button("Pause")
            self.pause_button.on_click(act(lambda _: self._toggle_pause()))
            gui.add_button("Reset").on_click(act(lambda _: self._reset()))
            gui.add_button("Home (hand back to start)").on_click(act(lambda _: self._home_target()))
            self.clutch = gui.add_checkbox("Clutch (hold the slave, free the master)", False)
            self.clutch.on_update(self._input(lambda v: self.tele.clutch(c.flag(v, "engaged"))))
        # each tab's own View controls (its camera, its arrows) go in here as it connects
        self.tabs = TabViews(
            self.server,
            gui.add_folder("View (this tab only)"),
            self.scene.workspace_outline,
            self._input,
            lambda client, view: self._command(self.scene.view, client, view),
            self.scene.clearance(),
        )
        with gui.add_folder("Safety"):
            self.safety = gui.add_markdown("Running; no limit acting.")
            self.stop_button = gui.add_button("Safe stop", color="red")
            self.stop_button.on_click(act(lambda _: self.tele.stop("stopped from the browser")))
            self.resume_button = gui.add_button("Resume from the safe stop")
            self.resume_button.on_click(act(lambda _: self._resume()))
            lim = self.tele.limits
            top = min(1000.0, max(100.0, 2.0 * lim.reflected_force))  # a strong master's too
            self.force_limit = gui.add_slider(
                "Reflected force limit (N)", 1.0, top, 1.0, lim.reflected_force
            )
            self.force_limit.on_update(
                self._input(
                    lambda v: self.tele.set_limits(
                        reflected_force=c.number(v, "reflected_force", 1.0, top)
                    )
                )
            )
            self.watchdog_off = gui.add_checkbox(
                "Watchdog off (demonstration)", False, hint=WATCHDOG_OFF
            )
            self.watchdog_off.on_update(self._input(self._set_watchdog_off))
        self._build_arms_folder(gui)
        self._build_presets_folder(gui, act)
        with gui.add_folder("Gains"):
            g = self.tele.gains
            self.gain_inputs, self._gain_ranges = {}, {}
            for name in GAIN_SLIDERS:
                value = g.K_pselb[2] if name == "K_pselb" else getattr(g, name)
                label, lo, hi, step = c.gain_slider(name, value)  # around the pair's own
                self._gain_ranges[name] = (lo, hi)
                self.gain_inputs[name] = handle = gui.add_slider(label, lo, hi, step, value)
                handle.on_update(self._input(lambda v, n=name: self._set_gain(n, v)))
        with gui.add_folder("Loop and modes"):
            self.period = gui.add_number("Control period (ms)", 1.0, min=0.2, max=20.0, step=0.1)
            self.period.on_update(
                self._input(
                    lambda v: self.tele.set_control_period(c.number(v, "control_period_ms") * 1e-3)
                )
            )
            self.orientation = gui.add_dropdown("Orientation", ORIENTATIONS.names)
            self.redundancy = gui.add_dropdown("Redundancy", REDUNDANCIES)
            self.orientation.on_update(
                self._input(
                    lambda v: self.tele.set_mode(
                        orientation=c.choice(v, "orientation", ORIENTATIONS)
                    )
                )
            )
            self.redundancy.on_update(
                self._input(
                    lambda v: self.tele.set_mode(redundancy=c.choice(v, "redundancy", REDUNDANCIES))
                )
            )
            self.scale = gui.add_slider(
                "Position scale s", *c.RANGES["scale"], 0.1, self.tele.mapping.scale
            )
            self.scale.on_update(self._input(self._set_scale))
        self._build_channel_folder(gui)
        self._build_scene_file_folder(gui, act)
        self._build_recording_folder(gui, act)

    # ------------------------------------------------------------- the hand target
    def _on_gizmo(self, event) -> None:
        self._script = None
        target = event.target
        try:
            p = self.scene.clamp_target(c.numbers(tuple(target.position), "position", 3))
            q = c.unit_wxyz(target.wxyz)
            self.tele.set_hand_target(p, q)
        except Exception as err:  # noqa: BLE001
            self._refused(event, "Not applied", err)
            self._show_target()
            return
        if not (np.allclose(p, target.position) and np.allclose(q, target.wxyz)):
            self.gizmo.position, self.gizmo.wxyz = p, q  # clamped or normalised: show it

    def _show_target(self) -> None:
        """Put the gizmo where the hand's target is (unless it is there already)."""
        s = self.tele.state
        p, q = s.hand_target_position, s.hand_target_wxyz
        g_p, g_q = np.asarray(self.gizmo.position), np.asarray(self.gizmo.wxyz)
        if not (np.allclose(g_p, p) and (np.allclose(g_q, q) or np.allclose(g_q, -q))):
            self.gizmo.position, self.gizmo.wxyz = p, q

    def set_hand_target(self, position, wxyz) -> None:
        """Move the target and the gizmo together (presets, home, scripts)."""
        self.tele.set_hand_target(self.scene.clamp_target(position), wxyz)
        self._show_target()

    def _run_script(self) -> None:
        """A preset's sweep: the hand target turned about y, ``pitch`` degrees in ``sweep`` s."""
        if self._script is None:
            return
        start, position, wxyz, pitch, sweep = self._script
        fraction = min(1.0, (time.perf_counter() - start) / sweep)
        self.tele.set_hand_target(position, ep.multiply(_quat_y(pitch * fraction), wxyz))
        if fraction >= 1.0:
            self._script = None

    # ------------------------------------------------------------------------- Run
    def _toggle_pause(self) -> None:
        if self.loop.paused:
            self.loop.resume()
            self.pause_button.label = "Pause"
        else:
            self.loop.pause()
            self.pause_button.label = "Resume"

    @contextlib.contextmanager
    def _loop_held(self, resume: bool):
        """Hold the loop while the block changes the simulation, so that the time it takes
        is not counted as lag; then run it (``resume``) or leave it as it was."""
        was_paused = self.loop.paused
        self.loop.pause()
        try:
            yield
        finally:
            if resume or not was_paused:
                self.loop.resume()  # its clock restarts at the simulation's time
                self.pause_button.label = "Pause"

    def _restart(self) -> None:
        """After a reset: no script, the clutch off, the gizmo on the target."""
        self._script = None
        if self.tele.clutched:
            self.tele.clutch(False)
        self._show_target()

    def _reset(self) -> None:
        """The arms home at rest, and the defaults of what a preset changes: the gains, the
        control period, the direct link, the watchdog on (the walls stay)."""
        with self._loop_held(resume=True):
            self.tele.reset()
            self.tele.set_gains(**dataclasses.asdict(self.tele.defaults["gains"]))
            if self.tele.control_period != DEFAULT_PERIOD:
                self.tele.set_control_period(DEFAULT_PERIOD)
            self.tele.set_channel()
            self.tele.set_limits(watchdog=True)
            self._restart()
            self._show_in_force()

    def _set_watchdog_off(self, value) -> None:
        off = c.flag(value, "watchdog off")
        self.tele.set_limits(watchdog=not off)
        if off:
            self._notify(None, "Watchdog off (demonstration)", WATCHDOG_OFF)

    def _resume(self) -> None:
        """Leave a safe stop where the arms are; the gizmo goes to the hand's new target."""
        self._script = None
        self.tele.resume()
        self._show_target()

    def _home_target(self) -> None:
        self._script = None
        self.set_hand_target(self._home.hand_target_position, self._home.hand_target_wxyz)

    # -------------------------------------------------------------------- settings
    def _set_gain(self, name: str, value) -> None:
        lo, hi = self._gain_ranges[name]
        value = c.number(value, name, lo, hi)
        self.tele.set_gains(**{name: (0.0, 0.0, value) if name == "K_pselb" else value})

    def _set_scale(self, value) -> None:
        self.tele.set_mapping(scale=c.number(value, "scale"))
        self.tabs.move_outline()

    def _show_in_force(self, only=None) -> None:
        """Write the settings in force into every control, or ``only`` that one (a no-op
        where they agree)."""
        tele, g = self.tele, self.tele.gains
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
                (self.preset, self.preset_name),
                *self._channel_in_force(),
            ],
            only,
        )

    def _sync_controls(self) -> None:
        """Show the Teleoperator's settings in the GUI (after a preset or a scene file)."""
        self._show_in_force()
        self.tabs.move_outline()
        self._sync_walls()


__all__ = ["ControlPanel"]
