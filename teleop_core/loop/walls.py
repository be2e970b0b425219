"""The walls of a ``Teleoperator``: adding, editing and removing them, the stacked forms
the compiled tick reads (``_rebuild_walls``), and the ramp of a wall placed into the arm.

A mixin of ``Teleoperator`` (``teleop_core.loop.teleoperator``), which owns the state these
methods read and write; here are the commands and the bookkeeping that concern walls.
As in ``loop_commands``, a public method checks its wall on the caller's thread and its
``@command`` places it at the next tick boundary (checking again what may have changed
meanwhile: whether the wall is still there, a free slot).
"""

from __future__ import annotations

import dataclasses

import numpy as np

from teleop_core.arms.figures import reach
from teleop_core.errors import ConfigError
from teleop_core.kernel.evaluation import Shapes, WallBoxes
from teleop_core.law.fixtures import ACTIVE_SIZE, Fixture, FixtureArrays
from teleop_core.law.walls import Wall
from teleop_core.loop.owner import command
from teleop_core.loop.state import Names, arm_rows

__all__ = ["GUARD_DAMPING", "WALL_RAMP", "WORKING_VOLUME", "WallCommands"]

GUARD_DAMPING = 1.0  # the slave-side guard of artificial walls damps at m_slave / T (N s/m)
WALL_RAMP = 0.5  # s over which a wall placed into the slave ramps its stiffness in
# The working volume: hand targets lie within 3 master reaches of the master's base, wall
# centres within 5 slave reaches of the slave's base (``arm_figures.reach``: 0.79 m and 1.70 m, so
# 2.37 m and 8.50 m).
WORKING_VOLUME = {"hand": 3.0, "wall": 5.0}


class WallCommands:
    """``Teleoperator``'s wall commands and their bookkeeping (a mixin)."""

    def add_wall(
        self,
        center,
        size,
        wxyz=(1.0, 0.0, 0.0, 0.0),
        stiffness: float = 5000.0,
        damping: float = 200.0,
        kind: str = "environment",
        covers: str = "tool",
    ) -> int:
        """Add a box wall (world center m, full edge lengths m, wxyz), stiffness N/m, damping
        N s/m; ``kind`` ``"environment"`` (the slave touches it, eq 28) or ``"artificial"``
        (the commanded motion may not enter it; ``covers="arm"`` keeps the slave's links
        out too). Returns its id."""
        wall = Wall(center, size, wxyz, stiffness, damping, kind, covers)
        return self._add(self._checked(wall))

    def add_plane(
        self,
        point,
        normal,
        stiffness: float = 5000.0,
        damping: float = 200.0,
        kind: str = "environment",
        covers: str = "tool",
    ) -> int:
        """Add a half-space wall: everything behind the plane through ``point`` (m, world)
        with outward ``normal``. Otherwise as ``add_wall``. Returns its id."""
        plane = Wall.plane(
            point, normal, stiffness=stiffness, damping=damping, kind=kind, covers=covers
        )
        return self._add(self._checked(plane))

    def set_wall(self, wall_id: int, **fields) -> Wall:
        """Move, resize or retune a wall: any of ``center``, ``size``, ``wxyz``,
        ``stiffness``, ``damping``, ``covers`` (a half-space keeps ``size=None``)."""
        allowed = {"center", "size", "wxyz", "stiffness", "damping", "covers"}
        unknown = sorted(set(fields) - allowed)
        if unknown:
            raise ConfigError(f"unknown wall field(s) {unknown}; valid: {sorted(allowed)}")
        self._edited(wall_id, fields)  # checked here, against the wall as it is now
        return self._put_wall(wall_id, fields)

    def _edited(self, wall_id: int, fields: dict) -> Wall:
        """Wall ``wall_id`` with ``fields`` changed, checked."""
        old = self._known(wall_id)
        if old.is_plane and fields.get("size") is not None:
            raise ConfigError("size: a half-space wall has no size")
        return self._checked(dataclasses.replace(old, **fields))

    @command
    def _put_wall(self, wall_id: int, fields: dict) -> Wall:
        wall = self._edited(wall_id, fields)  # the wall may have changed since
        with self._accounting():
            self._walls[wall_id] = wall
            self._plant.set_wall(self._wall_slot[wall_id], *self._wall_pose(wall))
            self._rebuild_walls()
            self._ramp_if_inside(wall_id)
        return wall

    def remove_wall(self, wall_id: int) -> None:
        self._known(wall_id)
        self._put_removal(wall_id)

    def _known(self, wall_id) -> Wall:
        """Wall ``wall_id``, or the error that names the walls there are."""
        try:
            return self._walls[wall_id]
        except (KeyError, TypeError):
            raise ConfigError(
                f"no wall with id {wall_id!r}; walls: {sorted(self._walls)}"
            ) from None

    @command
    def _put_removal(self, wall_id: int) -> None:
        self._known(wall_id)  # it may have gone since
        with self._accounting():
            self._plant.park_wall(self._wall_slot.pop(wall_id))
            del self._walls[wall_id]
            self._wall_ramps.pop(wall_id, None)
            self._rebuild_walls()

    def _check_in_volume(self, point, arm, kind: str, name: str) -> None:
        """Refuse a point (m, world) outside ``arm``'s working volume for ``kind``: the ball
        of ``WORKING_VOLUME[kind]`` times its reach about its base."""
        radius = WORKING_VOLUME[kind] * reach(arm)
        distance = float(np.linalg.norm(point - arm.base_position))
        if not distance <= radius:
            raise ConfigError(
                f"{name} must lie in the {arm.prefix.rstrip('_')}'s working volume, within "
                f"{radius:.2f} m of its base at {np.round(arm.base_position, 3).tolist()} "
                f"({WORKING_VOLUME[kind]:g} x its reach); got {np.asarray(point).tolist()}, "
                f"{distance:.3g} m away"
            )

    def check_wall(self, wall: Wall) -> None:
        """Refuse a wall this loop cannot hold: its centre (a half-space's point) must lie in
        the slave's working volume (5 times its reach about its base, ``WORKING_VOLUME``)."""
        if not isinstance(wall, Wall):
            raise ConfigError(f"wall must be a teleop_core.Wall, got {type(wall).__name__}")
        self._check_in_volume(wall.center, self._plant.slave, "wall", "wall center")

    def _checked(self, wall: Wall) -> Wall:
        self.check_wall(wall)
        return wall

    @command
    def _add(self, wall: Wall) -> int:
        """Place ``wall`` (checked) in a free slot; returns its id."""
        free = sorted(set(range(self._plant.max_walls)) - set(self._wall_slot.values()))
        if not free:
            raise ConfigError(f"at most {self._plant.max_walls} walls; remove one first")
        wall_id = self._next_wall_id
        self._next_wall_id += 1
        with self._accounting():
            self._walls[wall_id], self._wall_slot[wall_id] = wall, free[0]
            self._plant.set_wall(free[0], *self._wall_pose(wall))
            self._rebuild_walls()
            self._ramp_if_inside(wall_id)
        return wall_id

    @staticmethod
    def _wall_pose(wall: Wall):
        center, size = wall.box()
        return center, wall.wxyz, size

    def _slave_shapes(self) -> Shapes:
        slave = self._plant.slave
        return Shapes(slave.collision_geoms.astype(np.int64), *slave.collision_shapes())

    def _rebuild_walls(self) -> None:
        """The walls in the forms the control law reads: the artificial ones in the slave's
        base frame, where the command lives, and every box for the contact broad phase."""
        walls = list(self._walls.items())
        shapes = self._plant.slave.collision_geoms
        boxes = [w.box() for _, w in walls]
        guard = GUARD_DAMPING * self._slave_mass / self._control_period
        self._wall_boxes = WallBoxes(
            ids=[i for i, _ in walls],
            center=np.array([c for c, _ in boxes]).reshape(-1, 3),
            rotation=np.array([w.rotation for _, w in walls]).reshape(-1, 3, 3),
            half=0.5 * np.array([s for _, s in boxes]).reshape(-1, 3),
            covers=np.array(
                [  # bool with no wall too: the compiled loop's types stay the same
                    [
                        w.kind == "environment" or w.covers == "arm" or g == shapes[-1]
                        for g in shapes
                    ]
                    for _, w in walls
                ],
                dtype=bool,
            ).reshape(-1, shapes.size),
            stiffness=np.array([w.stiffness * self._ramp(i) for i, w in walls], dtype=float),
            damping=np.array(
                [
                    [guard if w.kind == "artificial" else w.damping for _ in shapes]
                    for _, w in walls
                ],
                dtype=float,
            ).reshape(-1, shapes.size),
        )
        shapes, boxes = self._shapes, self._wall_boxes
        self._shape_args = (shapes.geoms, shapes.half_length, shapes.radius, shapes.moving)
        self._wall_args = (
            boxes.center,
            boxes.rotation,
            boxes.half,
            boxes.stiffness,
            boxes.damping,
            boxes.covers,
        )
        slave = self._plant.slave
        R_b, p_b = slave.base_rotation, slave.base_position
        self._fixtures = tuple(
            Fixture(
                wall_id,
                R_b.T @ (w.center - p_b),
                R_b.T @ w.rotation,
                None if w.is_plane else 0.5 * w.size,
                w.stiffness * self._ramp(wall_id),
                w.damping,
            )
            for wall_id, w in self._walls.items()
            if w.kind == "artificial"
        )
        faces = self._faces if hasattr(self, "_faces_now") else {}  # carried over, by wall id
        self._fixture_arrays = (
            FixtureArrays.of(self._fixtures),
            [f.wall_id for f in self._fixtures],
        )
        environment = tuple(w.kind == "environment" for _, w in walls)
        self._contact_names = Names(
            tuple(boxes.ids),
            environment,
            tuple(self._geom_names),
            tuple(self._fixture_arrays[1]),
            arm_rows(self._plant.master.n, self._plant.slave.n),
        )
        k, channel = len(self._fixtures), self._channel
        self._faces_now = np.zeros((k, 2))  # the faces held, the compiled loop's copy
        self._loop_walls = (
            self._fixture_arrays[0],
            self._faces_now,
            np.zeros((k, 2)),
            np.zeros((k, ACTIVE_SIZE)),
            self._shape_args,
            self._wall_args,
            self._contact_buffers,
            channel.arrays(),
        )
        self._faces, self._bag = faces, None  # the loop's parts anew

    def _ramp(self, wall_id: int) -> float:
        """How far a wall placed into the slave has ramped its stiffness in (0 to 1)."""
        start = self._wall_ramps.get(wall_id)
        return 1.0 if start is None else min(1.0, (self._plant.time - start) / WALL_RAMP)

    def _ramp_if_inside(self, wall_id: int) -> None:
        """Start ramping a wall in if it was placed into the slave (its command, for an
        artificial wall), unless it is ramping already."""
        if wall_id in self._wall_ramps:
            return
        self._invalidate()
        ev = self._current()
        row = self._wall_boxes.ids.index(wall_id)
        inside = row in ev.contact_walls[: ev.count].tolist()
        inside |= any(f[0] == wall_id for f in ev.fixtures)
        if inside:
            self._wall_ramps[wall_id] = self._plant.time
            self._rebuild_walls()
            self._invalidate()

    def _advance_ramps(self) -> None:
        """One tick of the walls' ramps; the stiffness they add counts as energy put in."""
        with self._accounting():
            for wall_id in [i for i in self._wall_ramps if self._ramp(i) >= 1.0]:
                del self._wall_ramps[wall_id]
            self._rebuild_walls()
