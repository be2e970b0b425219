"""``Walls``: a ``Teleoperator``'s walls, the slots they take in the plant, the stacked
forms the compiled tick reads (``rebuild``), and the ramp of a wall placed into the arm.

A part that owns the walls by id (``placed``), their slots, the next id, the ramps in
progress and the slave's shapes; it is given the pair, the loop's data and the law
(``snapshot.Snapshots``: a wall placed counts the jump of L it causes as energy put in,
and asks whether the arm is inside it). It writes what the law and the compiled loop
read of the walls into the data as one ``data.WallForms`` (``rebuild``), and the faces
the artificial boxes hold live there, in the loop's array (``faces``). As with the other
commands, the ``Teleoperator`` checks a wall on the caller's thread (``check``,
``edited``, ``known``) and its ``@command`` calls ``add``, ``put`` or ``remove`` at the
next tick boundary, which check again what may have changed meanwhile (whether the wall
is still there, a free slot).
"""

from __future__ import annotations

import dataclasses

import numpy as np
from numpy.typing import ArrayLike

from teleop_core.arms.arm import Arm
from teleop_core.arms.figures import lightest_cartesian_mass, reach
from teleop_core.errors import ConfigError
from teleop_core.kernel.evaluation import Shapes, WallBoxes
from teleop_core.law.fixtures import ACTIVE_SIZE, Fixture, FixtureArrays
from teleop_core.law.walls import Wall
from teleop_core.loop.data import LoopData, WallForms
from teleop_core.loop.pair import Pair
from teleop_core.loop.snapshot import Snapshots
from teleop_core.loop.state import Names, arm_rows

__all__ = ["GUARD_DAMPING", "WALL_RAMP", "WORKING_VOLUME", "Walls", "check_in_volume"]

GUARD_DAMPING = 1.0  # the slave-side guard of artificial walls damps at m_slave / T (N s/m)
WALL_RAMP = 0.5  # s over which a wall placed into the slave ramps its stiffness in
# The working volume: hand targets lie within 3 master reaches of the master's base, wall
# centres within 5 slave reaches of the slave's base (``arm_figures.reach``: 0.79 m and 1.70 m, so
# 2.37 m and 8.50 m).
WORKING_VOLUME = {"hand": 3.0, "wall": 5.0}


def check_in_volume(point: ArrayLike, arm: Arm, kind: str, name: str) -> None:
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


def _pose(wall: Wall) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    center, size = wall.box()
    return center, wall.wxyz, size


class Walls:
    """The walls and their bookkeeping (the module docstring)."""

    def __init__(self, pair: Pair, data: LoopData, snapshots: Snapshots, max_walls: int) -> None:
        self._pair, self._data, self._snapshots = pair, data, snapshots
        plant = pair.plant
        slave = plant.slave
        self.placed: dict[int, Wall] = {}  # wall id: the wall
        self.ramps: dict[int, float] = {}  # wall id: when it started ramping in (s)
        self._slot: dict[int, int] = {}  # wall id: its slot in the plant
        self._next_id = 0
        self._built = False  # whether ``rebuild`` has made the data's ``wall_forms``
        room = slave.collision_geoms.size * max_walls  # every shape in every wall
        self._contact_buffers = (
            np.zeros(room, np.int64),
            np.zeros(room, np.int64),
            np.zeros((room, 3)),
            np.zeros((room, 3)),
            np.zeros(room),
        )
        self._slave_mass = lightest_cartesian_mass(slave)
        self._geom_names = [plant.geom_name(g) for g in slave.collision_geoms]
        self._shapes = Shapes(slave.collision_geoms.astype(np.int64), *slave.collision_shapes())

    # ------------------------------------------------------------ the caller's checks
    def check(self, wall: Wall) -> None:
        """Refuse a wall this loop cannot hold: its centre (a half-space's point) must lie in
        the slave's working volume (5 times its reach about its base, ``WORKING_VOLUME``)."""
        if not isinstance(wall, Wall):
            raise ConfigError(f"wall must be a teleop_core.Wall, got {type(wall).__name__}")
        check_in_volume(wall.center, self._pair.plant.slave, "wall", "wall center")

    def checked(self, wall: Wall) -> Wall:
        self.check(wall)
        return wall

    def known(self, wall_id: int) -> Wall:
        """Wall ``wall_id``, or the error that names the walls there are."""
        try:
            return self.placed[wall_id]
        except (KeyError, TypeError):
            raise ConfigError(
                f"no wall with id {wall_id!r}; walls: {sorted(self.placed)}"
            ) from None

    def edited(self, wall_id: int, fields: dict) -> Wall:
        """Wall ``wall_id`` with ``fields`` changed, checked."""
        old = self.known(wall_id)
        if old.is_plane and fields.get("size") is not None:
            raise ConfigError("size: a half-space wall has no size")
        return self.checked(dataclasses.replace(old, **fields))

    # ------------------------------------------------------- the commands' bodies
    def add(self, wall: Wall) -> int:
        """Place ``wall`` (checked) in a free slot; returns its id."""
        plant = self._pair.plant
        free = sorted(set(range(plant.max_walls)) - set(self._slot.values()))
        if not free:
            raise ConfigError(f"at most {plant.max_walls} walls; remove one first")
        wall_id = self._next_id
        self._next_id += 1
        with self._snapshots.accounting():
            self.placed[wall_id], self._slot[wall_id] = wall, free[0]
            plant.set_wall(free[0], *_pose(wall))
            self.rebuild()
            self._ramp_if_inside(wall_id)
        return wall_id

    def put(self, wall_id: int, fields: dict) -> Wall:
        """Change wall ``wall_id``'s ``fields``; returns the wall."""
        wall = self.edited(wall_id, fields)  # the wall may have changed since
        with self._snapshots.accounting():
            self.placed[wall_id] = wall
            self._pair.plant.set_wall(self._slot[wall_id], *_pose(wall))
            self.rebuild()
            self._ramp_if_inside(wall_id)
        return wall

    def remove(self, wall_id: int) -> None:
        self.known(wall_id)  # it may have gone since
        with self._snapshots.accounting():
            self._pair.plant.park_wall(self._slot.pop(wall_id))
            del self.placed[wall_id]
            self.ramps.pop(wall_id, None)
            self.rebuild()

    # ------------------------------------------------------------- the stacked forms
    @property
    def faces(self) -> dict:
        """Wall id -> (axis, sign) of the face each artificial box holds (in the loop's
        array, ``WallForms.faces``)."""
        forms = self._data.wall_forms
        faces = forms.faces
        return {
            i: (int(faces[r, 0]), float(faces[r, 1]))
            for r, i in enumerate(forms.fixture_ids)
            if faces[r, 0] >= 0
        }

    @faces.setter
    def faces(self, faces: dict) -> None:
        forms = self._data.wall_forms
        for r, i in enumerate(forms.fixture_ids):
            forms.faces[r] = faces.get(i, (-1, 0.0))

    def rebuild(self) -> None:
        """The walls in the forms the control law reads: the artificial ones in the slave's
        base frame, where the command lives, and every box for the contact broad phase."""
        data, plant = self._data, self._pair.plant
        walls = list(self.placed.items())
        shapes = plant.slave.collision_geoms
        boxes = [w.box() for _, w in walls]
        guard = GUARD_DAMPING * self._slave_mass / data.control_period
        wall_boxes = WallBoxes(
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
        s = self._shapes
        shape_args = (s.geoms, s.half_length, s.radius, s.moving)
        wall_args = (
            wall_boxes.center,
            wall_boxes.rotation,
            wall_boxes.half,
            wall_boxes.stiffness,
            wall_boxes.damping,
            wall_boxes.covers,
        )
        slave = plant.slave
        R_b, p_b = slave.base_rotation, slave.base_position
        fixtures = tuple(
            Fixture(
                wall_id,
                R_b.T @ (w.center - p_b),
                R_b.T @ w.rotation,
                None if w.size is None else 0.5 * w.size,
                w.stiffness * self._ramp(wall_id),
                w.damping,
            )
            for wall_id, w in self.placed.items()
            if w.kind == "artificial"
        )
        faces = self.faces if self._built else {}  # carried over, by wall id
        fixture_ids = [f.wall_id for f in fixtures]
        environment = tuple(w.kind == "environment" for _, w in walls)
        names = Names(
            tuple(wall_boxes.ids),
            environment,
            tuple(self._geom_names),
            tuple(fixture_ids),
            arm_rows(plant.master.n, plant.slave.n),
        )
        k = len(fixtures)
        loop_walls = (
            FixtureArrays.of(fixtures),
            np.zeros((k, 2)),  # the faces held, the compiled loop's copy
            np.zeros((k, 2)),
            np.zeros((k, ACTIVE_SIZE)),
            shape_args,
            wall_args,
            self._contact_buffers,
            data.channel.arrays(),
        )
        data.wall_forms = WallForms(wall_boxes.ids, fixtures, fixture_ids, loop_walls, names)
        self._built = True
        self.faces, data.bag = faces, None  # the loop's parts anew

    # --------------------------------------------------------------------- the ramps
    def _ramp(self, wall_id: int) -> float:
        """How far a wall placed into the slave has ramped its stiffness in (0 to 1)."""
        start = self.ramps.get(wall_id)
        return 1.0 if start is None else min(1.0, (self._pair.plant.time - start) / WALL_RAMP)

    def _ramp_if_inside(self, wall_id: int) -> None:
        """Start ramping a wall in if it was placed into the slave (its command, for an
        artificial wall), unless it is ramping already."""
        if wall_id in self.ramps:
            return
        data = self._data
        data.invalidate()
        ev = self._snapshots.current()
        row = data.wall_forms.ids.index(wall_id)
        inside = row in ev.contact_walls[: ev.count].tolist()
        inside |= any(f[0] == wall_id for f in ev.fixtures)
        if inside:
            self.ramps[wall_id] = self._pair.plant.time
            self.rebuild()
            data.invalidate()

    def advance_ramps(self) -> None:
        """One tick of the walls' ramps; the stiffness they add counts as energy put in."""
        with self._snapshots.accounting():
            for wall_id in [i for i in self.ramps if self._ramp(i) >= 1.0]:
                del self.ramps[wall_id]
            self.rebuild()
