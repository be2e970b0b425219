"""The 3D scene: both arms (mjviser), the grid, the labels, the hand's gizmo, ghost and
spring, the command's ghost (a faint copy of the slave's tool where the master commands
it), the master's reach (where the gizmo may go, and its
outline at the slave), and the camera's views of the two sites (``Scene.view``).

``Scene.draw`` moves every node from one snapshot and the bodies' poses of the same
tick, inside one ``server.atomic()``: a client never shows the arms of one tick with
the arrows or the ghost of another. The gizmo's callback is the Control tab's
(``app.control_panel``): the scene only shows where the target is.
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import Protocol

import mujoco
import numpy as np
import trimesh
import viser
from mjviser import ViserMujocoScene
from numpy.typing import ArrayLike

from app.meshes import body_mesh, pose
from teleop_core import State, Teleoperator
from teleop_core.loop.snapshot import BodyPoses

MASTER_REACH = (0.12, 0.60)  # m from the master's shoulder: where the gizmo may go
PANEL_PX = 400  # CSS px at the canvas's right that viser's control panel covers (384 + margin)
# A browser reports its canvas in drawing pixels, which its adaptive resolution (0.75 to 1
# times the device's) and a high-density screen (2x) make differ from CSS pixels: the
# panel's share of the canvas is taken as PANEL_PX over what it reports, within this.
PANEL_SHARE = (0.22, 0.4)
MARGIN = 0.07  # of the canvas's width and height, kept clear around a framed site
GIZMO_REACH = 0.3  # m: the gizmo's arrows about the hand's target
# The camera's views (azimuth, elevation in degrees, of the camera seen from what it
# frames): the start view, from in front and to the operator's side, both sites; each
# site from in front of it. "both" frames both sites from the camera's own direction.
VIEWS = {"start": (-30.0, 28.0), "operator": (-35.0, 25.0), "remote": (25.0, 25.0)}
SITES = {"operator": ("master_", "master_furniture"), "remote": ("slave_", "slave_furniture")}
GHOST = (120, 90, 230)  # the command's ghost: the artificial walls' purple, faint
SEEN = (90, 90, 90)  # the slave's tool as the master's side knows it across a delay, grey
CORNERS = (
    np.array(np.meshgrid([-1, 1], [-1, 1], [-1, 1])).reshape(3, -1).T
)  # a box's, in half sizes


class Drawer(Protocol):
    """What ``Scene.draw`` draws a snapshot with besides the scene (the plots, each tab's
    arrows)."""

    def draw(self, s: State) -> None: ...


def tool_mesh(model: mujoco.MjModel, site: int) -> trimesh.Trimesh:
    """The drawn geoms of the body that carries ``site`` as one trimesh, in the site's
    frame: the tool as its arm draws it."""
    to_site = np.linalg.inv(pose(model.site_pos[site], model.site_quat[site]))
    return body_mesh(model, model.site_bodyid[site], to_site)


def geom_corners(model: mujoco.MjModel, g: int, xpos: np.ndarray, xmat: np.ndarray) -> np.ndarray:
    """The corners (8, 3) of geom ``g``'s bounding box in the world, its body at ``xpos``
    (3,) turned by ``xmat`` (9,) (any geom: a mesh's frame is MuJoCo's, at its centroid)."""
    T = pose(xpos, matrix=xmat) @ pose(model.geom_pos[g], model.geom_quat[g])
    aabb = model.geom_aabb[g]  # centre, half sizes, in the geom's frame
    return (aabb[:3] + CORNERS * aabb[3:]) @ T[:3, :3].T + T[:3, 3]


def furniture_box(
    model: mujoco.MjModel, data: mujoco.MjData, site: str
) -> tuple[np.ndarray, np.ndarray]:
    """The world box (lowest, highest corner; m) around a site's furniture (``SITES``)."""
    g = model.geom(SITES[site][1]).id
    b = model.geom_bodyid[g]
    corners = geom_corners(model, g, data.xpos[b], data.xmat[b])
    return corners.min(0), corners.max(0)


def site_corners(
    model: mujoco.MjModel,
    poses: Sequence[np.ndarray],
    site: str,
    furniture_top: float | None = None,
) -> np.ndarray:
    """The corners (k, 3) of the bounding boxes of a site's geoms in the bodies' ``poses``
    (``Teleoperator.latest()``'s: positions, rotation matrices): its arm's (bodies named
    with its prefix) and its furniture (``SITES``), or only the furniture's top
    ``furniture_top`` m."""
    xpos, xmat = poses[0], poses[1].reshape(-1, 9)
    prefix, furniture = SITES[site]
    corners = []
    for g in range(model.ngeom):
        b = model.geom_bodyid[g]
        furnishing = model.geom(g).name == furniture
        if model.body(b).name.startswith(prefix) or furnishing:
            box = geom_corners(model, g, xpos[b], xmat[b])
            if furnishing and furniture_top is not None:
                box[:, 2] = np.maximum(box[:, 2], box[:, 2].max() - furniture_top)
            corners.append(box)
    return np.concatenate(corners)


def framed(
    points: ArrayLike, azimuth: float, elevation: float, width: int, height: int, fov: float
) -> tuple[np.ndarray, np.ndarray]:
    """A camera (position, look-at) seeing ``points`` (k, 3) from the direction (azimuth,
    elevation, degrees) as large as they fit in the canvas (``width`` x ``height`` px)
    left of the control panel (``PANEL_PX``, ``PANEL_SHARE``), with a ``MARGIN``; the
    look-at moved right so that their centre is the middle of what the panel leaves
    (viser's camera: vertical ``fov`` rad)."""
    points = np.asarray(points, dtype=float)
    centre = 0.5 * (points.min(0) + points.max(0))
    az, el = np.radians(azimuth), np.radians(elevation)
    back = np.array([np.cos(el) * np.cos(az), np.cos(el) * np.sin(az), np.sin(el)])
    right = np.cross(-back, [0.0, 0.0, 1.0])
    right /= np.linalg.norm(right)
    down = np.cross(-back, right)
    focal = 0.5 * height / np.tan(0.5 * fov)  # px per unit of lateral over depth
    panel = width * min(max(PANEL_PX / width, PANEL_SHARE[0]), PANEL_SHARE[1])
    left, right_edge = -width / 2 + MARGIN * width, width / 2 - panel - MARGIN * width
    half_h = height / 2 - MARGIN * height

    def camera(distance: float, du: float, dv: float) -> tuple[np.ndarray, np.ndarray]:
        """Back ``distance`` from the centre, moved so that it is drawn ``du``, ``dv`` px left
        and up of the canvas's middle."""
        shift = distance * (du * right + dv * down) / focal
        return centre + distance * back + shift, centre + shift

    def drawn(distance: float, du: float, dv: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        rel = points - camera(distance, du, dv)[0]
        depth = -rel @ back
        return depth, focal * (rel @ right) / depth, focal * (rel @ down) / depth

    def fits(distance: float, du: float, dv: float) -> bool:
        depth, u, v = drawn(distance, du, dv)
        return bool(
            np.all(depth > 0.05)
            and np.all((u >= left) & (u <= right_edge))
            and np.all(np.abs(v) <= half_h)
        )

    def nearest(du: float, dv: float) -> float:
        """The nearest distance (m, to 1 mm) at which everything fits: a bisection."""
        near, far = 0.1, 50.0
        while far - near > 1e-3:
            middle = 0.5 * (near + far)
            near, far = (near, middle) if fits(middle, du, dv) else (middle, far)
        return far

    du, dv = panel / 2, 0.0  # the centre at the free part's middle, then what is drawn
    for _ in range(4):
        _, u, v = drawn(nearest(du, dv), du, dv)
        du += 0.5 * (u.min() + u.max()) - 0.5 * (left + right_edge)
        dv += 0.5 * (v.min() + v.max())
    return camera(nearest(du, dv), du, dv)


class Scene:
    """The scene nodes over one ``Teleoperator``'s plant, and the master's reach."""

    def __init__(self, server: viser.ViserServer, tele: Teleoperator, home: State) -> None:
        self.server, self.tele = server, tele
        self.master_base = tele.plant.master.base_position
        self.shoulder = self.master_base + [0.0, 0.0, 0.15]
        s = server.scene
        self.mj_scene = ViserMujocoScene(server, tele.plant.model, num_envs=1)
        self.mj_scene.camera_tracking_enabled = False
        s.add_grid(
            "/grid",
            width=8.0,
            height=8.0,
            cell_size=0.25,
            section_size=1.0,
            position=(0.0, 0.0, 0.001),
        )
        # each label on the front of its arm's furniture, drawn over the geometry
        m, d = tele.plant.model, tele.plant.data
        for site, text in (
            ("operator", f"Master: {tele.arm_labels[0]}"),
            ("remote", f"Slave: {tele.arm_labels[1]}"),
        ):
            lo, hi = furniture_box(m, d, site)
            front = np.array([hi[0], 0.5 * (lo[1] + hi[1]), hi[2] - 0.04])
            s.add_label(
                f"/labels/{site}", text, position=front, anchor="top-center", depth_test=False
            )
        self.gizmo = s.add_transform_controls(
            "/hand_target",
            scale=0.3,
            position=np.array(home.hand_target_position),
            wxyz=np.array(home.hand_target_wxyz),
            depth_test=False,  # copies: viser writes into them
        )
        self.ghost = s.add_icosphere(
            "/hand_ghost",
            radius=0.025,
            color=(40, 110, 230),
            opacity=0.35,
            position=home.hand_target_position,
        )
        self.spring = s.add_line_segments(
            "/hand_spring", np.zeros((1, 2, 3)), (40, 110, 230), thickness=0.004
        )
        ghost = tool_mesh(tele.plant.model, tele.plant.slave.tool_site_id)
        self.command = s.add_mesh_simple(
            "/commanded",
            ghost.vertices,
            ghost.faces,
            color=GHOST,
            opacity=0.3,
            position=home.commanded_position,
            wxyz=home.mapped_master_wxyz,
        )
        # across a delayed channel: the slave's tool as the master's side knows it
        self.seen = s.add_mesh_simple(
            "/slave_as_seen", ghost.vertices, ghost.faces, color=SEEN, opacity=0.35, visible=False
        )
        # both sites, framed left of the control panel of a 1400 x 850 window (the start
        # view of every tab; its Camera buttons frame for its own size: ``view``)
        position, look_at = self.camera("start", 1400, 850, np.radians(75.0))
        server.initial_camera.position, server.initial_camera.look_at = position, look_at

    def camera(
        self,
        view: str,
        width: int,
        height: int,
        fov: float,
        direction: tuple[float, float] | None = None,
    ) -> tuple[np.ndarray, np.ndarray]:
        """The camera (position, look-at) of ``view`` ("start", "operator", "remote" or
        "both") for a canvas of this size: its site (both for "start" and "both") as it is
        now, with the gizmo's reach about the hand's target, framed (``framed``) from the
        view's direction or ``direction`` (azimuth, elevation)."""
        s, poses = self.tele.latest()  # one instant's, as the simulation thread published it
        target = s.hand_target_position
        top = 0.15 if view in SITES else None  # a site alone: its arm, on its furniture's top
        sites = {site: site_corners(self.tele.plant.model, poses, site, top) for site in SITES}
        sites["operator"] = np.vstack(
            [sites["operator"], target - GIZMO_REACH, target + GIZMO_REACH]
        )
        points = sites[view] if view in SITES else np.vstack(list(sites.values()))
        azimuth, elevation = direction if direction is not None else VIEWS.get(view, VIEWS["start"])
        return framed(points, azimuth, elevation, width, height, fov)

    def view(self, client: viser.ClientHandle, view: str) -> None:
        """Move ``client``'s camera to ``view`` (``camera``), "both" seen from where the
        camera looks from now, its up +z again."""
        cam = client.camera
        direction = None
        if view == "both":
            back = np.asarray(cam.position) - np.asarray(cam.look_at)
            direction = (
                np.degrees(np.arctan2(back[1], back[0])),
                np.degrees(np.arctan2(back[2], np.hypot(back[0], back[1]))),
            )
        width, height = cam.image_width or 1400, cam.image_height or 850
        position, look_at = self.camera(view, width, height, cam.fov, direction)
        with client.atomic():  # position first: viser moves the look-at with it (its docs)
            cam.up_direction = (0.0, 0.0, 1.0)
            cam.position = position
            cam.look_at = look_at

    def clearance(self) -> dict[str, float]:
        """What the force arrows keep clear of (m): the master's handle (its tool's bounding
        radius)."""
        m, master = self.tele.plant.model, self.tele.plant.master
        handle = max(
            (
                m.geom_rbound[g]
                for g in range(m.ngeom)
                if m.geom_bodyid[g] == m.site_bodyid[master.tool_site_id]
            ),
            default=0.0,
        )
        return {"handle": float(handle)}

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

    def clamp_target(self, position: ArrayLike) -> np.ndarray:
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

    def draw(self, s: State, poses: BodyPoses, *others: Drawer) -> None:
        """Move every node to snapshot ``s`` and ``poses``, the bodies' poses at the same
        tick (``Teleoperator.body_poses()``: positions, rotation matrices, mocap positions
        and quaternions), in one ``server.atomic()``. Each of ``others`` (the plots, each
        tab's arrows) draws ``s`` in the same block."""
        xpos, xmat, mocap_pos, mocap_quat = poses
        handle = s.master.tool_position
        with self.server.atomic():
            self.mj_scene.update_from_arrays(
                xpos[None], xmat[None], mocap_pos[None], mocap_quat[None]
            )
            self.ghost.position = s.hand_target_position
            self.spring.points = np.array([[handle, s.hand_target_position]], dtype=np.float32)
            self.command.position = s.commanded_position
            self.command.wxyz = s.mapped_master_wxyz
            delayed = s.channel is not None
            if self.seen.visible != delayed:
                self.seen.visible = delayed
            if delayed:
                self.seen.position, self.seen.wxyz = s.slave_as_seen_position, s.slave_as_seen_wxyz
            for other in others:
                other.draw(s)


__all__ = [
    "MASTER_REACH",
    "PANEL_PX",
    "SITES",
    "VIEWS",
    "Scene",
    "framed",
    "furniture_box",
    "geom_corners",
    "site_corners",
    "tool_mesh",
]
