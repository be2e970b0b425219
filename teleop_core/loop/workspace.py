"""``Workspace``: the mapping between a ``Teleoperator``'s two workspaces, the elbow's
target, and the clutch that re-indexes the mapping.

A part given the pair, the loop's data, the law (``snapshot.Snapshots``: each change
counts the jump of the Lyapunov function it causes as energy put in, ``accounting``) and
the walls (re-indexing lets go of the faces the artificial walls hold). The mapping, the
offset being ramped in, the clutch's hold and the elbow's target are settings in force,
so they live in the data, where the law reads them; this part is how they change. As in
``commands``, the ``Teleoperator`` checks a command's input on the caller's thread
(``check_mapping``, ``check_offset``) and its ``@command`` calls ``put_mapping``,
``put_elbow_target`` or ``put_clutch`` at the next tick boundary. A new offset is ramped
in at ``OFFSET_RATE``, a tick at a time (``ramp_offset``, from ``stepping.Stepper``).
"""

from __future__ import annotations

import dataclasses

import numpy as np
from numpy.typing import ArrayLike

from teleop_core.arms.plant import Plant
from teleop_core.checks import finite_vector
from teleop_core.errors import ConfigError
from teleop_core.loop.data import LoopData
from teleop_core.loop.pair import Pair
from teleop_core.loop.snapshot import Snapshots
from teleop_core.loop.walls import Walls
from teleop_core.math import euler_parameters as ep
from teleop_core.math.mapping import WorkspaceMapping

__all__ = ["OFFSET_RATE", "Workspace", "home_mapping"]

OFFSET_RATE = 0.1  # m/s: how fast a new mapping offset is ramped in, so nothing jumps


def home_mapping(plant: Plant, scale: float) -> WorkspaceMapping:
    """The mapping that makes the two tools' poses coincide now (the arms at home)."""
    master, slave = plant.master, plant.slave
    x_m, q_m = master.tool_pose()
    x_s, q_s = slave.tool_pose()
    R = slave.base_rotation.T @ master.base_rotation  # master base axes into slave base axes
    return WorkspaceMapping.aligning(x_m, q_m, x_s, q_s, scale=scale, rotation=ep.from_matrix(R))


class Workspace:
    """The mapping, the elbow's target and the clutch (the module docstring)."""

    def __init__(self, pair: Pair, data: LoopData, snapshots: Snapshots, walls: Walls) -> None:
        self._pair, self._data, self._snapshots, self._walls = pair, data, snapshots, walls

    def check_mapping(self, scale: float | None, offset: ArrayLike | None) -> np.ndarray | None:
        """``set_mapping``'s input checked; returns the offset as an array (or None)."""
        if scale is not None:
            dataclasses.replace(self._data.mapping, scale=scale)  # validates scale, here
        if offset is not None:
            offset = finite_vector(offset, "offset", 3)
            self.check_offset(offset)
        return offset

    def check_offset(self, goal: np.ndarray) -> None:
        """Refuse an offset more than 10 m from the one in force."""
        if np.linalg.norm(goal - self._data.mapping.offset) > 10.0:
            raise ConfigError(f"offset must move by at most 10 m at once, got {goal.tolist()}")

    def put_mapping(self, scale: float | None, goal: np.ndarray | None) -> None:
        """``set_mapping``'s body: a new scale re-indexed at once, a new offset ramped in."""
        data = self._data
        mapping = data.mapping
        if goal is not None:  # from the offset at the boundary
            self.check_offset(goal)
        if scale is not None:
            x_m, _ = self._pair.plant.master.tool_pose()
            here = mapping.position(x_m)
            trial = dataclasses.replace(mapping, scale=scale)  # validates scale
            R = ep.to_matrix(trial.rotation)
            mapping = dataclasses.replace(trial, offset=here - trial.scale * R @ x_m)
        with self._snapshots.accounting():
            data.mapping = mapping
        if goal is not None:
            data.offset_goal = goal
        elif scale is not None:
            data.offset_goal = None

    def ramp_offset(self) -> None:
        """Move the mapping's offset one tick's worth toward a requested one."""
        data = self._data
        if data.offset_goal is None:
            return
        gap = data.offset_goal - data.mapping.offset
        distance = float(np.linalg.norm(gap))
        stride = OFFSET_RATE * data.control_period
        arrived = distance <= stride
        offset = data.offset_goal if arrived else data.mapping.offset + gap * (stride / distance)
        with self._snapshots.accounting():
            data.mapping = dataclasses.replace(data.mapping, offset=offset)
        if arrived:
            data.offset_goal = None

    def master_direction(self, direction: ArrayLike) -> np.ndarray:
        """The master's world direction (unit) that the mapping takes to ``direction``
        (the slave's world): where the master moves for the slave to move that way."""
        d = finite_vector(direction, "direction", 3)
        if not np.any(d):
            raise ConfigError("direction must be a nonzero vector, got [0, 0, 0]")
        plant, m = self._pair.plant, self._data.mapping
        move = plant.master.base_rotation @ m.rotation_matrix.T @ plant.slave.base_rotation.T @ d
        return move / np.linalg.norm(move)

    def put_elbow_target(self, p: np.ndarray) -> None:
        """``set_elbow_target``'s body: ``p`` (world m) into the slave's base frame."""
        slave = self._pair.plant.slave
        with self._snapshots.accounting():
            self._data.elbow_target = slave.base_rotation.T @ (p - slave.base_position)

    def put_clutch(self, engaged: bool) -> None:
        data = self._data
        if engaged == data.clutched:
            return
        ev = self._snapshots.current()
        if engaged:
            with self._snapshots.accounting():
                data.hold = (ev.commanded_position.copy(), ev.mapped_wxyz.copy())
            return
        assert data.hold is not None
        self.index_onto(*data.hold)

    def index_onto(self, x_hold: np.ndarray, q_hold: np.ndarray) -> None:
        """Re-index the mapping so that the master's pose maps onto ``x_hold, q_hold`` (the
        slave's base frame), and let go of any hold."""
        data = self._data
        x_m, q_m = self._pair.plant.master.tool_pose()
        R_o = ep.to_matrix(data.mapping.rotation)
        tool = ep.from_matrix(ep.to_matrix(q_m).T @ R_o.T @ ep.to_matrix(q_hold))
        offset = x_hold - data.mapping.scale * R_o @ x_m
        with self._snapshots.accounting():
            data.mapping = dataclasses.replace(data.mapping, offset=offset, tool_rotation=tool)
            data.offset_goal = None
            data.hold = None
            self._walls.faces = {}
