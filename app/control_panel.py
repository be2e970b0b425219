"""The Control tab: the Run, View, Safety, Presets, Gains, Loop and modes and Scene file
folders, the hand's gizmo, and the Teleoperator commands behind them.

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
import json
import time

import numpy as np
from viser._gui_handles import UploadedFile

from app import controls as c
from app.controls import GAIN_SLIDERS
from app.meshes import instant_glb
from app.presets import PRESETS, preset
from app.tab_view import TabViews
from teleop_core import euler_parameters as ep
from teleop_core.channel import SCHEMES
from teleop_core.gains import Gains
from teleop_core.scene_file import MAX_BYTES, apply_scene, parse_scene, scene_to_json
from teleop_core.teleoperator import ORIENTATIONS, REDUNDANCIES

DEFAULT_GAINS, DEFAULT_PERIOD = Gains(), 1e-3  # what Reset returns to
SCHEME_HINT = ("What the channel's ends do about the delay. none: the paper's coupling, "
               "messages only delayed; it is not passive across a delay, and the energy "
               "watchdog stops it. The passivity schemes (TDPA, wave variables) are not "
               "built yet.")  # fmt: skip


def channel_line(figures) -> str:
    """The Channel folder's text: what the channel did over the last second
    (``State.channel``), or that the link is direct."""
    if figures is None:
        return "Direct link: each message arrives in the tick it is sent."
    (mean_s, most_s), (mean_m, most_m) = figures.delay_to_slave, figures.delay_to_master
    return (f"Last second: commands {mean_s * 1e3:.0f} ms old (at most {most_s * 1e3:.0f}), "
            f"wrenches {mean_m * 1e3:.0f} ms (at most {most_m * 1e3:.0f}); lost "
            f"{figures.loss[0] * 100:.1f}% and {figures.loss[1] * 100:.1f}%.")
WATCHDOG_OFF = ("Nothing will safe-stop the loop when it makes energy (the energy and limit "
                "watchdogs are off); the motors' torque and speed limits still act. For "
                "watching an instability, such as the limit cycle at high gain. Reset turns "
                "the watchdog back on.")  # fmt: skip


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
            self.clutch.on_update(self._input(
                lambda v: self.tele.clutch(c.flag(v, "engaged"))))  # fmt: skip
        # each tab's own View controls (its camera, its arrows) go in here as it connects
        self.tabs = TabViews(self.server, gui.add_folder("View (this tab only)"),
                             self.scene.workspace_outline, self._input,
                             lambda client, view: self._command(self.scene.view, client, view),
                             self.scene.clearance())  # fmt: skip
        with gui.add_folder("Safety"):
            self.safety = gui.add_markdown("Running; no limit acting.")
            self.stop_button = gui.add_button("Safe stop", color="red")
            self.stop_button.on_click(act(lambda _: self.tele.stop("stopped from the browser")))
            self.resume_button = gui.add_button("Resume from the safe stop")
            self.resume_button.on_click(act(lambda _: self._resume()))
            lim = self.tele.limits
            self.force_limit = gui.add_slider("Reflected force limit (N)", 1.0, 100.0, 1.0,
                                              lim.reflected_force)  # fmt: skip
            self.force_limit.on_update(self._input(lambda v: self.tele.set_limits(
                reflected_force=c.number(v, "reflected_force"))))  # fmt: skip
            self.watchdog_off = gui.add_checkbox("Watchdog off (demonstration)", False,
                                                 hint=WATCHDOG_OFF)  # fmt: skip
            self.watchdog_off.on_update(self._input(self._set_watchdog_off))
        with gui.add_folder("Presets"):
            self.preset = gui.add_dropdown("Preset", PRESETS, initial_value=PRESETS[0])
            self.preset.on_update(self._input(
                lambda v: setattr(self, "preset_name", c.choice(v, "preset", PRESETS))))  # fmt: skip
            gui.add_button("Apply preset").on_click(
                act(lambda _: self._apply_preset(self.preset_name))
            )
            self.preset_note = gui.add_markdown("")
        with gui.add_folder("Gains"):
            g = self.tele.gains
            self.gain_inputs = {}
            for name, (label, lo, hi, step) in GAIN_SLIDERS.items():
                value = g.K_pselb[2] if name == "K_pselb" else getattr(g, name)
                self.gain_inputs[name] = handle = gui.add_slider(label, lo, hi, step, value)
                handle.on_update(self._input(lambda v, n=name: self._set_gain(n, v)))
        with gui.add_folder("Loop and modes"):
            self.period = gui.add_number("Control period (ms)", 1.0, min=0.2, max=20.0, step=0.1)
            self.period.on_update(self._input(lambda v: self.tele.set_control_period(
                c.number(v, "control_period_ms") * 1e-3)))  # fmt: skip
            self.orientation = gui.add_dropdown("Orientation", ("euler_parameters", "euler_angles"))
            self.redundancy = gui.add_dropdown("Redundancy", ("elbow", "null_space", "off"))
            self.orientation.on_update(self._input(
                lambda v: self.tele.set_mode(orientation=c.choice(v, "orientation", ORIENTATIONS))))  # fmt: skip
            self.redundancy.on_update(self._input(
                lambda v: self.tele.set_mode(redundancy=c.choice(v, "redundancy", REDUNDANCIES))))  # fmt: skip
            self.scale = gui.add_slider("Position scale s", 0.5, 4.0, 0.1, self.tele.mapping.scale)
            self.scale.on_update(self._input(self._set_scale))
        with gui.add_folder("Channel (time delay)"):
            ch = self.tele.channel
            self.delay = gui.add_slider("One-way delay (ms)", 0.0, 2000.0, 5.0, ch["delay"] * 1e3)
            self.jitter = gui.add_slider("Jitter (ms)", 0.0, 100.0, 1.0, ch["jitter"] * 1e3)
            self.loss = gui.add_slider("Loss (%)", 0.0, 50.0, 1.0, ch["loss"] * 100.0)
            self.scheme = gui.add_dropdown("Scheme", SCHEMES, initial_value=ch["scheme"],
                                           hint=SCHEME_HINT)  # fmt: skip
            for handle in (self.delay, self.jitter, self.loss, self.scheme):
                handle.on_update(self._input(lambda _: self._set_channel()))
            self.channel_line = gui.add_markdown(channel_line(None))
        with gui.add_folder("Scene file"):
            gui.add_button("Download scene (JSON)").on_click(act(self._download_scene))
            gui.add_button("Export 3-D scene (.glb)").on_click(act(self._export_glb))
            self.upload = gui.add_upload_button("Load scene (JSON)", mime_type="application/json")
            self.upload.on_upload(act(self._load_scene_upload))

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
            self.tele.set_gains(**dataclasses.asdict(DEFAULT_GAINS))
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
        _, lo, hi, _ = GAIN_SLIDERS[name]
        value = c.number(value, name, lo, hi)
        self.tele.set_gains(**{name: (0.0, 0.0, value) if name == "K_pselb" else value})

    def _set_channel(self) -> None:
        """The Channel folder's four controls, read together, as ``set_channel``."""
        self.tele.set_channel(delay=c.number(self.delay.value, "delay_ms", 0.0, 2000.0) * 1e-3,
                              jitter=c.number(self.jitter.value, "jitter_ms", 0.0, 100.0) * 1e-3,
                              loss=c.number(self.loss.value, "loss_percent", 0.0, 50.0) / 100.0,
                              scheme=c.choice(self.scheme.value, "scheme", SCHEMES),
                              seed=self.tele.channel["seed"])  # fmt: skip

    def _set_scale(self, value) -> None:
        self.tele.set_mapping(scale=c.number(value, "scale"))
        self.tabs.move_outline()

    def _show_in_force(self, only=None) -> None:
        """Write the settings in force into every control, or ``only`` that one (a no-op
        where they agree)."""
        tele, g = self.tele, self.tele.gains
        gains = [(handle, float(g.K_pselb[2] if name == "K_pselb" else getattr(g, name)))
                 for name, handle in self.gain_inputs.items()]  # fmt: skip
        c.show_in_force(gains + [
            (self.force_limit, float(tele.limits.reflected_force)),
            (self.period, round(tele.control_period * 1e3, 3)),
            (self.orientation, tele.orientation),
            (self.redundancy, tele.redundancy),
            (self.scale, float(tele.mapping.scale)),
            (self.clutch, bool(tele.clutched)),
            (self.watchdog_off, not tele.limits.watchdog),
            (self.delay, round(tele.channel["delay"] * 1e3, 3)),
            (self.jitter, round(tele.channel["jitter"] * 1e3, 3)),
            (self.loss, round(tele.channel["loss"] * 100.0, 3)),
            (self.scheme, tele.channel["scheme"]),
            (self.preset, self.preset_name),
        ], only)  # fmt: skip

    def _sync_controls(self) -> None:
        """Show the Teleoperator's settings in the GUI (after a preset or a scene file)."""
        self._show_in_force()
        self.tabs.move_outline()
        self._sync_walls()

    # ----------------------------------------------------- presets and scene files
    def _apply_scene(self, scene) -> None:
        """``apply_scene``, all or nothing: if it fails part-way, the scene before is restored."""
        before = scene_to_json(self.tele)
        try:
            apply_scene(self.tele, scene)
        except Exception:
            if scene_to_json(self.tele) != before:
                apply_scene(self.tele, parse_scene(before, max_walls=self.tele.plant.max_walls))
            raise
        finally:
            self._sync_controls()

    def _apply_preset(self, name: str, event=None) -> None:
        p = preset(name, self._home.slave.tool_position)
        scene = parse_scene(json.dumps(p.scene))
        home = self._home
        start_wxyz = home.hand_target_wxyz
        with self._loop_held(resume=True):
            self.tele.reset()
            self._apply_scene(scene)
            self._restart()
            self.set_hand_target(home.hand_target_position + p.target, start_wxyz)
        if p.sweep > 0:
            self._script = (time.perf_counter(), home.hand_target_position + p.target, start_wxyz,
                            p.pitch, p.sweep)  # fmt: skip
        self.preset_note.content = p.note

    def _download_scene(self, event) -> None:
        content = scene_to_json(self.tele).encode()
        target = event.client if event.client is not None else self.server
        target.send_file_download("teleop_scene.json", content, save_immediately=True)

    def _export_glb(self, event) -> None:
        """This instant as a glTF binary (``app.meshes.instant_glb``), its arrows as the tab
        that asked draws them."""
        client = event.client
        view = self.tabs[client.client_id] if client is not None else None
        content = instant_glb(self.tele, view.drawn if view is not None else {})
        (client or self.server).send_file_download("teleop_instant.glb", content,
                                                   save_immediately=True)  # fmt: skip

    def _load_scene_upload(self, event) -> None:
        uploaded = event.target.value
        if not isinstance(uploaded, UploadedFile) or not isinstance(uploaded.content, bytes):
            raise ValueError("the upload is not a file")
        self.load_scene_bytes(uploaded.content, event)

    def load_scene_bytes(self, content: bytes, event=None) -> bool:
        """Parse and apply a scene file; a bad one is refused with a message, changing nothing."""
        if len(content) > MAX_BYTES:
            self._notify(
                event, "Scene not loaded", f"file of {len(content)} bytes is over the limit"
            )
            return False
        try:
            scene = parse_scene(content, max_walls=self.tele.plant.max_walls)
            with self._loop_held(resume=False):
                self._apply_scene(scene)
        except Exception as err:  # noqa: BLE001 - any failure leaves the scene as it was
            self._refused(event, "Scene not loaded", err)
            return False
        self._notify(event, "Scene loaded", f"{len(scene.walls or ())} walls", error=False)
        return True


__all__ = ["ControlPanel"]
