"""The Walls tab: one box, gizmo and settings folder per wall of the Teleoperator.

A half-space is drawn as a plate ``PLANE_DRAWN`` m square at its surface (a slab of it
would cut through the arm it stops), and each wall's gizmo sits beside the wall, past its
edge along its own x axis (``handle_offset``), not on the tool it is placed at; it moves
and turns the wall about itself.

``WallsPanel`` is given the server, the Teleoperator, its state at the start (a new
wall goes under the slave's tool there) and the callbacks. As everywhere in the app, each
callback checks what it was sent and writes the wall in force back into the wall's
controls and gizmo.
"""

from __future__ import annotations

import functools
import threading
from typing import Any

import numpy as np
import viser

from app import controls as c
from app.callbacks import Callbacks
from app.scene import furniture_box
from teleop_core import State, Teleoperator, Wall
from teleop_core.math.euler_parameters import to_matrix

COLORS = {"environment": (150, 120, 90), "artificial": (120, 90, 230)}
PLANE_DRAWN = 1.0  # m: a half-space's plate, square, about the point it was placed at
GIZMO_BESIDE = 0.1  # m past the wall's edge
CLEARANCE = 0.05  # m a new table keeps from the slave's pedestal


def drawn_box(wall: Wall) -> tuple[np.ndarray, np.ndarray]:
    """Where a wall is drawn: (centre, dimensions) of its box, a half-space's as a plate
    1 cm thick just inside its surface."""
    if wall.is_plane:
        normal = to_matrix(wall.wxyz)[:, 2]  # outward: the half-space is behind it
        return np.asarray(wall.center) - 0.005 * normal, np.array([PLANE_DRAWN, PLANE_DRAWN, 0.01])
    center, size = wall.box()
    return np.asarray(center), np.minimum(size, 4.0)


def handle_offset(wall: Wall) -> np.ndarray:
    """The gizmo's place in the wall's frame: past its +x edge by ``GIZMO_BESIDE``."""
    half = PLANE_DRAWN / 2 if wall.size is None else wall.size[0] / 2
    return np.array([half + GIZMO_BESIDE, 0.0, 0.0])


def handle_position(wall: Wall) -> np.ndarray:
    """The gizmo's place in the world (``handle_offset``)."""
    return np.asarray(wall.center) + to_matrix(wall.wxyz) @ handle_offset(wall)


def _same_pose(handle: Any, position: np.ndarray, wxyz: np.ndarray) -> bool:
    q, p = np.asarray(handle.wxyz, dtype=float), np.asarray(handle.position, dtype=float)
    return bool(np.allclose(p, position) and (np.allclose(q, wxyz) or np.allclose(q, -wxyz)))


class WallsPanel:
    """The Walls tab over ``tele``'s walls: their boxes, gizmos and settings folders."""

    def __init__(
        self, server: viser.ViserServer, tele: Teleoperator, home: State, callbacks: Callbacks
    ):
        self._server, self._tele, self._home, self._callbacks = server, tele, home, callbacks
        gui = server.gui
        self._parts: dict[int, dict] = {}  # each wall's box, gizmo, folder and inputs, by id
        self._walls_drawn: dict[int, int] | None = None  # the walls drawn last, by identity
        # the render thread and the callbacks' both draw walls: one at a time (a box one
        # removed while the other wrote into it raised in viser)
        self._walls_lock = threading.RLock()
        self.add_environment_button = gui.add_button("Add environment wall")
        self.add_environment_button.on_click(
            callbacks.action(lambda e: self._add_wall("environment", e))
        )
        self.add_artificial_button = gui.add_button("Add artificial wall")
        self.add_artificial_button.on_click(
            callbacks.action(lambda e: self._add_wall("artificial", e))
        )
        self.wall_list = gui.add_markdown("No walls.")
        self.wall_folder_parent = gui.add_folder("Wall settings")

    @property
    def shown(self) -> set[int]:
        """The ids of the walls drawn now (each with its box, gizmo and folder)."""
        with self._walls_lock:
            return set(self._parts)

    def gizmo(self, wall_id: int) -> Any:
        """The gizmo that moves wall ``wall_id`` (a KeyError if it is not drawn)."""
        with self._walls_lock:
            return self._parts[wall_id]["gizmo"]

    def _add_wall(self, kind: str, event: Any = None) -> None:
        tool = self._home.slave.tool_position
        if kind == "environment":  # a table under the slave's tool, clear of its pedestal
            size = np.array([0.5, 0.5, 0.1])
            center = tool - [0.0, 0.0, 0.08]
            axis, radius = self._pedestal()
            outward = tool[:2] - axis
            distance = max(float(np.linalg.norm(outward)), 1e-9)
            gap = distance - radius - CLEARANCE - 0.5 * size[0]  # m, the table's edge to it
            if gap < 0:  # the table's near edge would be over the pedestal: move it out
                center[:2] -= gap * outward / distance
            wall_id = self._callbacks.command(self._tele.add_wall, center, size, event=event)
        else:  # a virtual floor just under it
            wall_id = self._callbacks.command(
                self._tele.add_wall,
                tool - [0.0, 0.0, 0.03],
                [0.4, 0.4, 0.02],
                kind="artificial",
                event=event,
            )
        if wall_id is not None:
            self.sync()

    def _pedestal(self) -> tuple[np.ndarray, float]:
        """The slave's pedestal: its axis (x, y) in the world (m) and its half-width (m)."""
        lo, hi = furniture_box(self._tele.plant.model, self._tele.plant.data, "remote")
        return 0.5 * (lo[:2] + hi[:2]), float(0.5 * max(hi[:2] - lo[:2]))

    def draw_if_changed(self) -> None:
        """Draw the walls anew when the loop's are not those drawn last: walls that came with
        the loop (a switch of arms kept them, a replay added them), not through this panel."""
        with self._walls_lock:
            walls = {wall_id: id(wall) for wall_id, wall in self._tele.walls.items()}
            if walls != self._walls_drawn:
                self.sync()

    def sync(self) -> None:
        """One box, gizmo and settings folder per wall, each showing the wall in force."""
        with self._walls_lock:
            self._sync_walls_locked()

    def _sync_walls_locked(self) -> None:
        walls = self._tele.walls
        self._walls_drawn = {wall_id: id(wall) for wall_id, wall in walls.items()}
        for wall_id in list(self._parts):
            if wall_id not in walls:
                for handle in self._parts.pop(wall_id).values():
                    if not isinstance(handle, dict):
                        handle.remove()
        for wall_id, wall in walls.items():
            if wall_id not in self._parts:
                self._parts[wall_id] = self._make_wall(wall_id, wall)
            self._show_wall(wall_id)
        lines = [
            f"- wall {i}: {w.kind}, {'half-space' if w.is_plane else 'box'}, {w.stiffness:.0f} N/m"
            for i, w in walls.items()
        ]
        self.wall_list.content = "\n".join(lines) if lines else "No walls."

    def _show_wall(self, wall_id: int, only: Any = None) -> None:
        """Write the wall in force into its box, gizmo and controls (or ``only`` that control)."""
        with self._walls_lock:
            self._show_wall_locked(wall_id, only)

    def _show_wall_locked(self, wall_id: int, only: Any) -> None:
        wall, parts = self._tele.walls.get(wall_id), self._parts.get(wall_id)
        if wall is None or parts is None:
            return
        center, dimensions = drawn_box(wall)
        box, gizmo, inputs = parts["box"], parts["gizmo"], parts["inputs"]
        box.position, box.wxyz = center, wall.wxyz
        box.dimensions = tuple(dimensions)
        grip = handle_position(wall)
        if not _same_pose(gizmo, grip, wall.wxyz):
            gizmo.position, gizmo.wxyz = grip, wall.wxyz
        c.show_in_force(
            [
                (
                    handle,
                    tuple(map(float, getattr(wall, field)))
                    if field == "size"
                    else float(getattr(wall, field)),
                )
                for field, handle in inputs.items()
            ],
            only,
        )

    def _make_wall(self, wall_id: int, wall: Wall) -> dict:
        s, gui = self._server.scene, self._server.gui
        center, dimensions = drawn_box(wall)
        box = s.add_box(
            f"/walls/{wall_id}/box",
            color=COLORS[wall.kind],
            dimensions=tuple(dimensions),
            opacity=0.6 if wall.kind == "environment" else 0.35,  # arrows show
            position=np.array(center),
            wxyz=np.array(wall.wxyz),
        )
        # copies: viser writes later poses into these arrays
        gizmo = s.add_transform_controls(
            f"/walls/{wall_id}/gizmo",
            scale=0.2,
            position=handle_position(wall),
            wxyz=np.array(wall.wxyz),
        )

        def moved(event: Any) -> None:
            try:
                grip = np.array(c.numbers(tuple(event.target.position), "center", 3))
                wxyz = c.unit_wxyz(event.target.wxyz)
                wall = self._tele.walls.get(wall_id)
                if wall is None:  # deleted meanwhile
                    return
                center = grip - to_matrix(np.asarray(wxyz)) @ handle_offset(wall)
            except ValueError as err:
                self._callbacks.notify(event, "Not applied", str(err))
            else:
                self._callbacks.command(
                    self._tele.set_wall, wall_id, center=np.array(center), wxyz=wxyz, event=event
                )
            self._show_wall(wall_id)

        gizmo.on_update(moved)
        with self.wall_folder_parent:
            folder = gui.add_folder(f"Wall {wall_id} ({wall.kind})")
        with folder:
            inputs: dict[str, Any] = {}
            if wall.size is not None:  # a box (a half-space has no size)
                inputs["size"] = gui.add_vector3(
                    "Size (m)", tuple(wall.size), min=(0.001,) * 3, max=(20.0,) * 3, step=0.01
                )
            inputs["stiffness"] = gui.add_number(
                "Stiffness (N/m)", wall.stiffness, min=1.0, max=1e6, step=100.0
            )
            inputs["damping"] = gui.add_number(
                "Damping (N s/m)", wall.damping, min=0.0, max=1e5, step=10.0
            )
            delete = gui.add_button("Delete wall")

        def edit(field: str, value: Any) -> None:
            checked = (
                np.array(c.numbers(value, "wall_size", 3))
                if field == "size"
                else c.number(value, field)
            )
            self._tele.set_wall(wall_id, **{field: checked})

        for field, handle in inputs.items():
            handle.on_update(
                self._callbacks.input(
                    functools.partial(edit, field),
                    write_back=lambda only: self._show_wall(wall_id, only),
                )
            )

        def remove(event: Any) -> None:
            self._callbacks.command(self._tele.remove_wall, wall_id, event=event)
            self.sync()

        delete.on_click(self._callbacks.action(remove))
        return {"box": box, "gizmo": gizmo, "folder": folder, "inputs": inputs}


__all__ = ["WallsPanel"]
