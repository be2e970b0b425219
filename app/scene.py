"""The 3D scene: both arms (mjviser), the grid, the labels, the hand's gizmo, ghost and
spring, the command marker, and the master's reach (where the gizmo may go, and its
outline at the slave).

``Scene.draw`` moves every node from one snapshot and the bodies' poses of the same
tick, inside one ``server.atomic()``: a client never shows the arms of one tick with
the arrows or the ghost of another. The gizmo's callback is the Control tab's
(``app.control_panel``): the scene only shows where the target is.
"""

from __future__ import annotations

import numpy as np
import viser
from mjviser import ViserMujocoScene

MASTER_REACH = (0.12, 0.60)  # m from the master's shoulder: where the gizmo may go


class Scene:
    """The scene nodes over one ``Teleoperator``'s plant, and the master's reach."""

    def __init__(self, server: viser.ViserServer, tele, home):
        self.server, self.tele = server, tele
        self.master_base = tele.plant.master.base_position
        self.shoulder = self.master_base + [0.0, 0.0, 0.15]
        s = server.scene
        self.mj_scene = ViserMujocoScene(server, tele.plant.model, num_envs=1)
        self.mj_scene.camera_tracking_enabled = False
        s.add_grid("/grid", width=8.0, height=8.0, cell_size=0.25, section_size=1.0,
                   position=(0.0, 0.0, 0.001))  # fmt: skip
        slave_base = tele.plant.slave.base_position
        s.add_label("/labels/master", "Master (Kraft-style, approximate)",
                    position=self.master_base + [0.0, 0.0, 0.75])  # fmt: skip
        s.add_label("/labels/slave", "Slave (CESARm-style, approximate)",
                    position=slave_base + [0.0, 0.0, 1.45])  # fmt: skip
        self.gizmo = s.add_transform_controls(
            "/hand_target", scale=0.3, position=np.array(home.hand_target_position),
            wxyz=np.array(home.hand_target_wxyz), depth_test=False,  # copies: viser writes into them
        )  # fmt: skip
        self.ghost = s.add_icosphere("/hand_ghost", radius=0.025, color=(40, 110, 230),
                                     opacity=0.35, position=home.hand_target_position)  # fmt: skip
        self.spring = s.add_line_segments("/hand_spring", np.zeros((1, 2, 3)), (40, 110, 230),
                                          thickness=0.004)  # fmt: skip
        self.command = s.add_icosphere("/commanded", radius=0.02, color=(120, 90, 230),
                                       opacity=0.4, position=home.commanded_position)  # fmt: skip
        # From in front of both arms, the operator's station on the left, aimed a little
        # right of centre so the control panel does not cover the slave.
        server.initial_camera.position = (2.9, 0.8, 1.7)
        server.initial_camera.look_at = (0.25, 0.8, 0.75)

    def workspace_outline(self) -> np.ndarray:
        """The master's reach (a sphere about its shoulder) mapped to the slave site: 3 circles."""
        tele = self.tele
        mapping, master, slave = tele.mapping, tele.plant.master, tele.plant.slave
        centre_base = mapping.position(
            master.base_rotation.T @ (self.shoulder - master.base_position)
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

    def clamp_target(self, position) -> np.ndarray:
        """Keep the hand target inside the master's reach: a shell about its shoulder,
        above its desk."""
        p = np.array(position, dtype=float)
        offset = p - self.shoulder
        r = float(np.linalg.norm(offset))
        lo, hi = MASTER_REACH
        if r > hi:
            p = self.shoulder + offset * (hi / r)
        elif 1e-9 < r < lo:
            p = self.shoulder + offset * (lo / r)
        p[2] = max(p[2], self.master_base[2] + 0.02)
        return p

    def draw(self, s, poses, *others) -> None:
        """Move every node to snapshot ``s`` and ``poses``, the bodies' poses at the same
        tick (``Teleoperator.body_poses()``: positions, rotation matrices, mocap positions
        and quaternions), in one ``server.atomic()``. Each of ``others`` (the plots, each
        tab's arrows) draws ``s`` in the same block."""
        xpos, xmat, mocap_pos, mocap_quat = poses
        handle = s.master.tool_position
        with self.server.atomic():
            self.mj_scene.update_from_arrays(xpos[None], xmat[None], mocap_pos[None],
                                             mocap_quat[None])  # fmt: skip
            self.ghost.position = s.hand_target_position
            self.spring.points = np.array([[handle, s.hand_target_position]], dtype=np.float32)
            self.command.position = s.commanded_position
            for other in others:
                other.draw(s)


__all__ = ["MASTER_REACH", "Scene"]
