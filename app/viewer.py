"""The browser app: both arms in viser, the hand's target as a gizmo, walls, arrows, plots.

A thin view over ``teleop_core.Teleoperator``; no control law lives here. Data flow
(DESIGN.md section 3): GUI callbacks only call the Teleoperator's commands; the
``RealTimeLoop`` thread steps it; ``render`` runs at 30 Hz on its own thread and, from
the latest snapshot, moves viser nodes inside ``server.atomic()``.
"""

from __future__ import annotations

import json
import logging
import threading
import time
from collections import deque

import numpy as np
import viser
from mjviser import ViserMujocoScene

from app.presets import PRESETS, preset
from app.realtime import RealTimeLoop
from teleop_core import euler_parameters as ep
from teleop_core.scene_file import MAX_BYTES, apply_scene, parse_scene, scene_to_json
from teleop_core.stability import max_stable_stiffness, passivity_bound

log = logging.getLogger(__name__)

RENDER_HZ = 30.0
CATCH_UP = 8  # late frames the render loop makes up for (a quarter of a second)
PLOT_EVERY = 3  # frames between plot updates: 10 Hz is smooth, and a third of the traffic
PLOT_SECONDS = 10.0
MIN_ARROW = 0.005  # m: arrows shorter than this on screen are hidden
MASTER_REACH = (0.12, 0.60)  # m from the master's shoulder: where the gizmo may go
COLORS = {
    "reflected": (220, 40, 40),
    "hand": (40, 110, 230),
    "contact": (240, 150, 20),
    "artificial": (150, 60, 220),
    "environment": (150, 120, 90),
    "artificial_wall": (120, 90, 230),
}
ABOUT = """\
**Stiffness control of teleoperators with redundant, dissimilar kinematics**

J. F. Jansen, R. Kress, S. Babcock and W. Hamel, Oak Ridge National Laboratory,
CONF-9008103-1, IEEE International Conference on Systems Engineering, 1990.

A 6-DOF Kraft-style master and a 7-DOF CESARm-style slave, both under Cartesian
stiffness control with an Euler-parameter orientation error. Drag the handle's gizmo:
it is the target of a spring/dashpot hand that pulls the master; the slave follows.

**The arm models are approximations.** The real dimensions and masses of the Kraft
KMC 9100-MC and the CESARm are not public; see `assets/README.md`.
"""


def _quat_y(degrees: float) -> np.ndarray:
    half = np.radians(degrees) / 2
    return np.array([np.cos(half), 0.0, np.sin(half), 0.0])


class TeleopApp:
    """The viser scene and GUI over one ``Teleoperator`` and its real-time loop."""

    def __init__(self, tele, server: viser.ViserServer, loop: RealTimeLoop):
        self.tele, self.server, self.loop = tele, server, loop
        self._stop = threading.Event()
        self._syncing = False
        self._script: tuple[float, np.ndarray, np.ndarray, float, float] | None = None
        self._walls: dict[int, dict] = {}
        self._arrow_counts: dict[str, int] = {}
        self._arrows: dict[str, viser.ArrowsHandle] = {}
        self._history = deque(maxlen=int(PLOT_SECONDS * RENDER_HZ))
        self._status_at = 0.0
        self.frames = 0  # scene updates published, for the real-time measurement
        self.last_notification: tuple[str, str] | None = None
        home = tele.state
        self._home = home
        self._master_base = tele.plant.master.base_position
        self._shoulder = self._master_base + [0.0, 0.0, 0.15]
        self._build_scene(home)
        self._build_gui(home)
        self._thread = threading.Thread(target=self._render_loop, name="render", daemon=True)

    # ------------------------------------------------------------------ life cycle
    def start(self) -> None:
        self._thread.start()

    def stop(self) -> None:
        self._stop.set()
        self._thread.join(2.0)

    # ----------------------------------------------------------------------- scene
    def _build_scene(self, home) -> None:
        s = self.server.scene
        self.mj_scene = ViserMujocoScene(self.server, self.tele.plant.model, num_envs=1)
        self.mj_scene.camera_tracking_enabled = False
        s.add_grid("/grid", width=8.0, height=8.0, cell_size=0.25, section_size=1.0,
                   position=(0.0, 0.0, 0.001))  # fmt: skip
        master_base = self.tele.plant.master.base_position
        slave_base = self.tele.plant.slave.base_position
        s.add_label("/labels/master", "Master (Kraft-style, approximate)",
                    position=master_base + [0.0, 0.0, 0.75])  # fmt: skip
        s.add_label("/labels/slave", "Slave (CESARm-style, approximate)",
                    position=slave_base + [0.0, 0.0, 1.45])  # fmt: skip
        self.gizmo = s.add_transform_controls(
            "/hand_target", scale=0.3, position=home.hand_target_position,
            wxyz=home.hand_target_wxyz, depth_test=False,
        )  # fmt: skip
        self.gizmo.on_update(self._on_gizmo)
        self.ghost = s.add_icosphere("/hand_ghost", radius=0.025, color=(40, 110, 230),
                                     opacity=0.35, position=home.hand_target_position)  # fmt: skip
        self.spring = s.add_line_segments("/hand_spring", np.zeros((1, 2, 3)), (40, 110, 230),
                                          thickness=0.004)  # fmt: skip
        self.command = s.add_icosphere("/commanded", radius=0.02, color=(120, 90, 230),
                                       opacity=0.4, position=home.commanded_position)  # fmt: skip
        self.outline = s.add_line_segments("/workspace", self._workspace_outline(),
                                           (120, 120, 140), thickness=0.003, visible=False)  # fmt: skip
        for name in ("reflected", "hand", "contact", "artificial"):
            self._set_arrows(name, np.zeros((0, 2, 3)))
        # From in front of both arms, the operator's station on the left, aimed a little
        # right of centre so the control panel does not cover the slave.
        self.server.initial_camera.position = (2.9, 0.8, 1.7)
        self.server.initial_camera.look_at = (0.25, 0.8, 0.75)

    def _workspace_outline(self) -> np.ndarray:
        """The master's reach (a sphere about its shoulder) mapped to the slave site: 3 circles."""
        tele = self.tele
        mapping, master, slave = tele.mapping, tele.plant.master, tele.plant.slave
        centre_base = mapping.position(
            master.base_rotation.T @ (self._shoulder - master.base_position)
        )
        centre = slave.base_position + slave.base_rotation @ centre_base
        radius = MASTER_REACH[1] * mapping.scale
        t = np.linspace(0, 2 * np.pi, 65)
        c, s_ = np.cos(t), np.sin(t)
        zero = np.zeros_like(t)
        segments = []
        for ring in (
            np.stack([c, s_, zero], 1),
            np.stack([c, zero, s_], 1),
            np.stack([zero, c, s_], 1),
        ):
            pts = centre + radius * ring
            segments.append(np.stack([pts[:-1], pts[1:]], 1))
        return np.concatenate(segments)

    def _set_arrows(self, name: str, points: np.ndarray) -> None:
        """Show arrows (N, 2, 3); a new handle only when N changes."""
        n = len(points)
        handle = self._arrows.get(name)
        if handle is not None and self._arrow_counts.get(name) == n:
            if n:
                handle.points = points
            return
        if handle is not None:
            handle.remove()
        shown = points if n else np.zeros((1, 2, 3)) + [[[0, 0, 0], [0, 0, 1e-6]]]
        self._arrows[name] = self.server.scene.add_arrows(
            f"/forces/{name}", shown.astype(np.float32), COLORS[name], shaft_radius=0.006,
            head_radius=0.016, head_length=0.035, visible=bool(n),
        )  # fmt: skip
        self._arrow_counts[name] = n

    # ------------------------------------------------------------------------- GUI
    def _build_gui(self, home) -> None:
        gui = self.server.gui
        self.status = gui.add_markdown("Starting...")
        tabs = gui.add_tab_group()
        with tabs.add_tab("Control"):
            self._build_control_panel()
        with tabs.add_tab("Walls"):
            self._build_walls_panel()
        with tabs.add_tab("Plots"):
            self._build_plots()
        with tabs.add_tab("About"):
            gui.add_markdown(ABOUT)

    def _build_control_panel(self) -> None:
        gui = self.server.gui
        with gui.add_folder("Run"):
            self.pause_button = gui.add_button("Pause")
            self.pause_button.on_click(lambda _: self._toggle_pause())
            gui.add_button("Reset").on_click(lambda _: self._reset())
            gui.add_button("Home (hand back to start)").on_click(lambda _: self._home_target())
            self.clutch = gui.add_checkbox("Clutch (hold the slave, free the master)", False)
            self.clutch.on_update(
                lambda _: self._command(self.tele.clutch, bool(self.clutch.value))
            )
        with gui.add_folder("Safety"):
            self.safety = gui.add_markdown("Running; no limit acting.")
            self.stop_button = gui.add_button("Safe stop", color="red")
            self.stop_button.on_click(lambda _: self.tele.stop("stopped from the browser"))
            self.resume_button = gui.add_button("Resume from the safe stop")
            self.resume_button.on_click(lambda _: self._resume())
            lim = self.tele.limits
            self.force_limit = gui.add_slider("Reflected force limit (N)", 1.0, 100.0, 1.0,
                                              lim.reflected_force)  # fmt: skip
            self.force_limit.on_update(lambda e: self._command(
                self.tele.set_limits, reflected_force=float(self.force_limit.value), event=e))  # fmt: skip
        with gui.add_folder("Presets"):
            self.preset = gui.add_dropdown("Preset", PRESETS, initial_value=PRESETS[0])
            gui.add_button("Apply preset").on_click(
                lambda e: self._apply_preset(self.preset.value, e)
            )
            self.preset_note = gui.add_markdown("")
        with gui.add_folder("Gains"):
            g = self.tele.gains
            self.gain_inputs = {
                "K_ps": gui.add_slider("K_ps (N/m)", 100.0, 20000.0, 100.0, g.K_ps),
                "K_vs": gui.add_slider("K_vs (N s/m)", 0.0, 300.0, 5.0, g.K_vs),
                "K_ps_rot": gui.add_slider("K_ps rot (N m)", 1.0, 1000.0, 1.0, g.K_ps_rot),
                "K_vs_rot": gui.add_slider("K_vs rot (N m s)", 0.0, 30.0, 0.5, g.K_vs_rot),
                "alpha": gui.add_slider("alpha (force scale)", 0.1, 4.0, 0.05, g.alpha),
                "K_phand": gui.add_slider("Hand K (N/m)", 50.0, 3000.0, 10.0, g.K_phand),
                "K_vhand": gui.add_slider("Hand B (N s/m)", 0.0, 200.0, 1.0, g.K_vhand),
                "K_phand_rot": gui.add_slider("Hand K rot (N m)", 0.0, 500.0, 1.0, g.K_phand_rot),
                "K_vhand_rot": gui.add_slider("Hand B rot (N m s)", 0.0, 5.0, 0.05, g.K_vhand_rot),
                "K_pselb": gui.add_slider("Elbow height K (N/m)", 0.0, 3000.0, 10.0, g.K_pselb[2]),
                "k_damp": gui.add_slider("k_damp (N m s/rad)", 0.0, 20.0, 0.1, g.k_damp),
            }
            for name, handle in self.gain_inputs.items():
                handle.on_update(lambda _, n=name: self._on_gain(n))
        with gui.add_folder("Loop and modes"):
            self.period = gui.add_number("Control period (ms)", 1.0, min=0.2, max=20.0, step=0.1)
            self.period.on_update(lambda _: self._on_period())
            self.orientation = gui.add_dropdown("Orientation", ("euler_parameters", "euler_angles"))
            self.redundancy = gui.add_dropdown("Redundancy", ("elbow", "null_space", "off"))
            self.orientation.on_update(lambda _: self._on_mode())
            self.redundancy.on_update(lambda _: self._on_mode())
            self.scale = gui.add_slider("Position scale s", 0.5, 4.0, 0.1, self.tele.mapping.scale)
            self.scale.on_update(lambda _: self._on_scale())
        with gui.add_folder("View"):
            self.arrow_scale = gui.add_slider("Arrow length (mm per N)", 1.0, 50.0, 1.0, 10.0)
            self.show_outline = gui.add_checkbox("Show the master's workspace at the slave", False)
            self.show_outline.on_update(
                lambda _: setattr(self.outline, "visible", self.show_outline.value)
            )
        with gui.add_folder("Scene file"):
            gui.add_button("Download scene (JSON)").on_click(self._download_scene)
            self.upload = gui.add_upload_button("Load scene (JSON)", mime_type="application/json")
            self.upload.on_upload(self._load_scene_upload)

    def _build_walls_panel(self) -> None:
        gui = self.server.gui
        self.add_environment_button = gui.add_button("Add environment wall")
        self.add_environment_button.on_click(lambda e: self._add_wall("environment", e))
        self.add_artificial_button = gui.add_button("Add artificial wall")
        self.add_artificial_button.on_click(lambda e: self._add_wall("artificial", e))
        self.wall_list = gui.add_markdown("No walls.")
        self.wall_folder_parent = gui.add_folder("Wall settings")

    def _build_plots(self) -> None:
        gui = self.server.gui
        empty = (np.zeros(1), np.zeros(1), np.zeros(1))
        self.plot_error = gui.add_uplot(
            empty, ({"label": "t (s)"}, {"label": "|e| position (mm)", "stroke": "red"},
                    {"label": "orientation (deg)", "stroke": "blue"}),
            title="Tracking error, slave vs mapped master", aspect=1.6,
        )  # fmt: skip
        self.plot_force = gui.add_uplot(
            empty, ({"label": "t (s)"}, {"label": "felt by operator (N)", "stroke": "red"},
                    {"label": "force_ratio x contact (N)", "stroke": "orange"}),
            title="Force reflection", aspect=1.6,
        )  # fmt: skip
        self.plot_energy = gui.add_uplot(
            (np.zeros(1),) * 4, ({"label": "t (s)"}, {"label": "L (J)", "stroke": "green"},
                                 {"label": "energy in (J)", "stroke": "gray"},
                                 {"label": "power in (W)", "stroke": "purple"}),
            title="Lyapunov function (eq 22) and the energy put in", aspect=1.6,
        )  # fmt: skip
        gui.add_button("Compute stability map (about 20 s)").on_click(self._stability_map)
        self.plot_stability = gui.add_uplot(
            (np.array([1.0, 2.0]), np.zeros(2), np.zeros(2), np.zeros(2)),
            ({"label": "T (ms)"}, {"label": "passivity bound K_ps (N/m)", "stroke": "gray"},
             {"label": "simulated boundary (N/m)", "stroke": "red"},
             {"label": "current K_ps (N/m)", "stroke": "blue"}),
            title="Highest stable K_ps against the control period", aspect=1.6, visible=False,
        )  # fmt: skip

    # ------------------------------------------------------------------- callbacks
    def _notify(self, event, title: str, body: str, error: bool = True) -> None:
        """Tell the client that acted (or every client) what happened."""
        client = getattr(event, "client", None)
        clients = [client] if client is not None else list(self.server.get_clients().values())
        (log.warning if error else log.info)("%s: %s", title, body)
        self.last_notification = (title, body)
        for c in clients:
            c.add_notification(title, body, color="red" if error else "green",
                               auto_close_seconds=None if error else 4.0)  # fmt: skip

    def _command(self, call, *args, event=None, **kwargs):
        """Run one Teleoperator command; a bad value becomes a notification, nothing else."""
        try:
            return call(*args, **kwargs)
        except ValueError as err:
            self._notify(event, "Not applied", str(err))
            return None

    def clamp_target(self, position) -> np.ndarray:
        """Keep the hand target inside the master's reach: a shell about its shoulder,
        above its desk."""
        p = np.array(position, dtype=float)
        offset = p - self._shoulder
        r = float(np.linalg.norm(offset))
        lo, hi = MASTER_REACH
        if r > hi:
            p = self._shoulder + offset * (hi / r)
        elif 1e-9 < r < lo:
            p = self._shoulder + offset * (lo / r)
        p[2] = max(p[2], self._master_base[2] + 0.02)
        return p

    def _on_gizmo(self, event) -> None:
        self._script = None
        target = event.target
        clamped = self.clamp_target(target.position)
        if not np.allclose(clamped, target.position):
            target.position = clamped
        self._command(self.tele.set_hand_target, clamped, np.asarray(target.wxyz), event=event)

    def set_hand_target(self, position, wxyz) -> None:
        """Move the target and the gizmo together (presets, home, scripts)."""
        p = self.clamp_target(position)
        self.tele.set_hand_target(p, wxyz)
        self.gizmo.position, self.gizmo.wxyz = p, wxyz

    def _toggle_pause(self) -> None:
        if self.loop.paused:
            self.loop.resume()
            self.pause_button.label = "Pause"
        else:
            self.loop.pause()
            self.pause_button.label = "Resume"

    def _reset(self) -> None:
        self._script = None
        self.tele.reset()
        self.clutch.value = False
        home = self.tele.state
        self.gizmo.position, self.gizmo.wxyz = home.hand_target_position, home.hand_target_wxyz
        self.loop.resume()
        self.pause_button.label = "Pause"

    def _resume(self) -> None:
        """Leave a safe stop where the arms are; the gizmo goes to the hand's new target."""
        self._script = None
        self.tele.resume()
        s = self.tele.state
        self.gizmo.position, self.gizmo.wxyz = s.hand_target_position, s.hand_target_wxyz

    def _home_target(self) -> None:
        self._script = None
        self.set_hand_target(self._home.hand_target_position, self._home.hand_target_wxyz)

    def _on_gain(self, name: str) -> None:
        if self._syncing:
            return
        value = float(self.gain_inputs[name].value)
        if name == "K_pselb":
            value = (0.0, 0.0, value)
        self._command(self.tele.set_gains, **{name: value})

    def _on_period(self) -> None:
        if not self._syncing:
            self._command(self.tele.set_control_period, float(self.period.value) * 1e-3)

    def _on_mode(self) -> None:
        if not self._syncing:
            self._command(self.tele.set_mode, orientation=self.orientation.value,
                          redundancy=self.redundancy.value)  # fmt: skip

    def _on_scale(self) -> None:
        if not self._syncing:
            self._command(self.tele.set_mapping, scale=float(self.scale.value))
            self.outline.points = self._workspace_outline()

    def _sync_controls(self) -> None:
        """Show the Teleoperator's settings in the GUI (after a preset or a scene file)."""
        self._syncing = True
        try:
            g = self.tele.gains
            for name, handle in self.gain_inputs.items():
                handle.value = g.K_pselb[2] if name == "K_pselb" else getattr(g, name)
            self.period.value = round(self.tele.control_period * 1e3, 3)
            self.orientation.value = self.tele.orientation
            self.redundancy.value = self.tele.redundancy
            self.scale.value = self.tele.mapping.scale
            self.outline.points = self._workspace_outline()
        finally:
            self._syncing = False
        self._sync_walls()

    def _apply_preset(self, name: str, event=None) -> None:
        p = preset(name, self._home.slave.tool_position)
        self.tele.reset()
        self.clutch.value = False
        apply_scene(self.tele, parse_scene(json.dumps(p.scene)))
        home = self._home
        start_wxyz = home.hand_target_wxyz
        self.set_hand_target(home.hand_target_position + p.target, start_wxyz)
        self._script = None
        if p.sweep > 0:
            self._script = (time.perf_counter(), home.hand_target_position + p.target, start_wxyz,
                            p.pitch, p.sweep)  # fmt: skip
        self.preset_note.content = p.note
        self._sync_controls()
        self.loop.resume()

    def _add_wall(self, kind: str, event=None) -> None:
        tool = self._home.slave.tool_position
        if kind == "environment":  # a table under the slave's tool
            wall_id = self._command(self.tele.add_wall, tool - [0.0, 0.0, 0.08], [0.5, 0.5, 0.1],
                                    event=event)  # fmt: skip
        else:  # a virtual floor just under it
            wall_id = self._command(self.tele.add_wall, tool - [0.0, 0.0, 0.03], [0.4, 0.4, 0.02],
                                    kind="artificial", event=event)  # fmt: skip
        if wall_id is not None:
            self._sync_walls()

    def _sync_walls(self) -> None:
        """One box, gizmo and settings folder per wall of the Teleoperator."""
        walls = self.tele.walls
        for wall_id in list(self._walls):
            if wall_id not in walls:
                for handle in self._walls.pop(wall_id).values():
                    handle.remove()
        for wall_id, wall in walls.items():
            if wall_id not in self._walls:
                self._walls[wall_id] = self._make_wall(wall_id, wall)
        lines = [f"- wall {i}: {w.kind}, {'half-space' if w.is_plane else 'box'}, "
                 f"{w.stiffness:.0f} N/m" for i, w in walls.items()]  # fmt: skip
        self.wall_list.content = "\n".join(lines) if lines else "No walls."

    def _make_wall(self, wall_id: int, wall) -> dict:
        s, gui = self.server.scene, self.server.gui
        color = COLORS["environment"] if wall.kind == "environment" else COLORS["artificial_wall"]
        center, size = wall.box()
        size = np.minimum(size, 4.0)  # draw a half-space as a 4 m slab
        box = s.add_box(f"/walls/{wall_id}/box", color=color, dimensions=tuple(size),
                        opacity=0.85 if wall.kind == "environment" else 0.35,
                        position=center, wxyz=wall.wxyz)  # fmt: skip
        gizmo = s.add_transform_controls(f"/walls/{wall_id}/gizmo", scale=0.25,
                                         position=wall.center, wxyz=wall.wxyz)  # fmt: skip

        def moved(event, wall_id=wall_id, box=box) -> None:
            w = self._command(self.tele.set_wall, wall_id, center=np.asarray(event.target.position),
                              wxyz=np.asarray(event.target.wxyz), event=event)  # fmt: skip
            if w is not None:
                c, _ = w.box()
                box.position, box.wxyz = c, w.wxyz

        gizmo.on_update(moved)
        with self.wall_folder_parent:
            folder = gui.add_folder(f"Wall {wall_id} ({wall.kind})")
        with folder:
            handles = {}
            if not wall.is_plane:
                handles["size"] = gui.add_vector3("Size (m)", tuple(wall.size), min=(0.001,) * 3,
                                                  max=(20.0,) * 3, step=0.01)  # fmt: skip
            handles["stiffness"] = gui.add_number("Stiffness (N/m)", wall.stiffness, min=1.0,
                                                  max=1e6, step=100.0)  # fmt: skip
            handles["damping"] = gui.add_number("Damping (N s/m)", wall.damping, min=0.0, max=1e5,
                                                step=10.0)  # fmt: skip
            delete = gui.add_button("Delete wall")

        def edited(event, wall_id=wall_id, field=None) -> None:
            value = handles[field].value
            w = self._command(self.tele.set_wall, wall_id, event=event,
                              **{field: np.asarray(value) if field == "size" else float(value)})  # fmt: skip
            if w is not None and field == "size":
                box.dimensions = tuple(w.size)

        for field, handle in handles.items():
            handle.on_update(lambda e, f=field: edited(e, field=f))
        delete.on_click(lambda e, wall_id=wall_id: (self._command(self.tele.remove_wall, wall_id,
                                                                   event=e), self._sync_walls()))  # fmt: skip
        return {"box": box, "gizmo": gizmo, "folder": folder}

    def _download_scene(self, event) -> None:
        content = scene_to_json(self.tele).encode()
        target = event.client if event.client is not None else self.server
        target.send_file_download("teleop_scene.json", content)

    def _load_scene_upload(self, event) -> None:
        uploaded = self.upload.value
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
        except ValueError as err:
            self._notify(event, "Scene not loaded", str(err))
            return False
        apply_scene(self.tele, scene)
        self._sync_controls()
        self._notify(event, "Scene loaded", f"{len(scene.walls or ())} walls", error=False)
        return True

    def _stability_map(self, event) -> None:
        def work() -> None:
            gains = self.tele.gains
            periods = np.array([1.0, 2.0, 4.0, 8.0])
            bound = [passivity_bound(T * 1e-3, gains) for T in periods]
            sim = [max_stable_stiffness(T * 1e-3, gains, seconds=0.8, rtol=0.2).confirmed
                   for T in periods]  # fmt: skip
            self.plot_stability.data = (periods, np.array(bound), np.array(sim),
                                        np.full(periods.size, gains.K_ps))  # fmt: skip
            self.plot_stability.visible = True
            self._notify(event, "Stability map ready", "see the Plots tab", error=False)

        threading.Thread(target=work, name="stability-map", daemon=True).start()

    # ---------------------------------------------------------------------- render
    def _render_loop(self) -> None:
        period = 1.0 / RENDER_HZ
        next_frame = time.perf_counter()
        while not self._stop.is_set():
            try:
                self.render()
            except Exception:  # noqa: BLE001 - a drawing error must not stop the server
                log.exception("render failed")
            # A fixed schedule: a frame the machine made late is made up at once (so the
            # rate holds at RENDER_HZ), but never more than CATCH_UP frames' worth.
            next_frame = max(next_frame + period, time.perf_counter() - CATCH_UP * period)
            delay = next_frame - time.perf_counter()
            if delay > 0:
                time.sleep(delay)

    def _run_script(self) -> None:
        if self._script is None:
            return
        start, position, wxyz, pitch, sweep = self._script
        fraction = min(1.0, (time.perf_counter() - start) / sweep)
        self.tele.set_hand_target(position, ep.multiply(_quat_y(pitch * fraction), wxyz))
        if fraction >= 1.0:
            self._script = None

    def render(self) -> None:
        """One frame: move every node to the latest snapshot."""
        self._run_script()
        s = self.tele.state
        xpos, xmat, mocap_pos, mocap_quat = self.tele.body_poses()
        self.mj_scene.update_from_arrays(xpos[None], xmat[None], mocap_pos[None], mocap_quat[None])
        per_newton = float(self.arrow_scale.value) * 1e-3
        handle = s.master.tool_position

        def arrows(origins, forces) -> np.ndarray:
            origins, forces = np.reshape(origins, (-1, 3)), np.reshape(forces, (-1, 3)) * per_newton
            keep = np.linalg.norm(forces, axis=1) >= MIN_ARROW
            return np.stack([origins[keep], origins[keep] + forces[keep]], axis=1)

        with self.server.atomic():
            self.ghost.position = s.hand_target_position
            self.spring.points = np.array([[handle, s.hand_target_position]], dtype=np.float32)
            self.command.position = s.commanded_position
            self._set_arrows("reflected", arrows(handle, s.reflected_wrench[:3]))
            self._set_arrows("hand", arrows(handle, s.hand_wrench[:3]))
            self._set_arrows("contact", arrows([c.point for c in s.contacts] or np.zeros((0, 3)),
                                               [c.force for c in s.contacts] or np.zeros((0, 3))))  # fmt: skip
            art = s.artificial_contacts
            self._set_arrows("artificial", arrows([c.point for c in art] or np.zeros((0, 3)),
                                                  [c.force for c in art] or np.zeros((0, 3))))  # fmt: skip
            self._record(s)
            if self.frames % PLOT_EVERY == 0:
                self._update_plots()
        self.frames += 1
        now = time.perf_counter()
        if now - self._status_at > 0.5:
            self._status_at = now
            self.status.content = self.status_line(s)
            self.safety.content = self.safety_line(s)

    def _record(self, s) -> None:
        ratio = self.tele.force_ratio
        self._history.append((
            s.time, np.linalg.norm(s.error[:3]) * 1e3,
            np.degrees(2 * np.arcsin(min(1.0, np.linalg.norm(s.error[3:])))),
            np.linalg.norm(s.reflected_wrench[:3]), ratio * np.linalg.norm(s.contact_force),
            s.lyapunov, s.energy_in, s.power_in,
        ))  # fmt: skip

    def _update_plots(self) -> None:
        h = np.array(self._history).T
        self.plot_error.data = (h[0], h[1], h[2])
        self.plot_force.data = (h[0], h[3], h[4])
        self.plot_energy.data = (h[0], h[5], h[6], h[7])

    @staticmethod
    def safety_line(s) -> str:
        """The safety folder's text: a safe stop and why, and the limits acting now."""
        if s.safe_stop:
            head = f"**Safe-stopped:** {s.safe_stop}. Both arms are held; *Resume* or *Reset*."
        else:
            head = f"Running; energy watchdog at {s.watchdog_excess * 1e3:.1f} mJ."
        acting = ", ".join(s.limits_active) if s.limits_active else "none"
        return f"{head}  \nLimits acting: {acting}."

    def status_line(self, s) -> str:
        st = self.loop.status()
        parts = [f"**t = {s.time:.1f} s** · real-time factor {st.real_time_factor:.2f}",
                 f"{st.control_rate:.0f} ticks/s (T = {self.tele.control_period * 1e3:g} ms)",
                 f"lag {st.lag * 1e3:.1f} ms"]  # fmt: skip
        if st.paused:
            parts.append("**paused**")
        if s.clutched:
            parts.append("clutch held")
        if s.safe_stop:
            parts.append("**safe-stopped** (see Safety)")
        if s.limits_active:
            parts.append("limits: " + ", ".join(s.limits_active))
        if st.error:
            parts.append(f"**stopped: {st.error}**")
        elif st.warning:
            parts.append(f"warning: {st.warning}")
        return " · ".join(parts)


__all__ = ["TeleopApp"]
