"""The workspace commands of a ``Teleoperator``: the mapping between the two arms'
workspaces, the elbow's target, and the clutch that re-indexes the mapping.

A mixin of ``Teleoperator``, as ``loop_commands.SettingCommands`` is, and written the
same way: each public method validates its input in full on the caller's thread, then
hands the checked values to its ``@command``, which runs at the next tick boundary and
counts the jump of the Lyapunov function it causes as energy put in (``_accounting``).
"""

from __future__ import annotations

import dataclasses

import numpy as np

from teleop_core.checks import finite_vector
from teleop_core.errors import ConfigError
from teleop_core.loop.owner import command
from teleop_core.math import euler_parameters as ep
from teleop_core.math.mapping import WorkspaceMapping

__all__ = ["WorkspaceCommands"]


class WorkspaceCommands:
    """``Teleoperator``'s workspace commands (a mixin)."""

    def _home_mapping(self, scale: float) -> WorkspaceMapping:
        """The mapping that makes the two tools' poses coincide now (the arms at home)."""
        master, slave = self._plant.master, self._plant.slave
        x_m, q_m = master.tool_pose()
        x_s, q_s = slave.tool_pose()
        R = slave.base_rotation.T @ master.base_rotation  # master base axes into slave base axes
        return WorkspaceMapping.aligning(
            x_m, q_m, x_s, q_s, scale=scale, rotation=ep.from_matrix(R)
        )

    def set_mapping(self, scale: float | None = None, offset=None) -> None:
        """Change the position scale s or the offset o of the workspace mapping, without a jump.

        A new ``scale`` re-indexes the offset so that the mapped master stays where it is;
        a new ``offset`` (m, in the slave's base frame) is ramped in at 0.1 m/s, and may
        move by 10 m at most.
        """
        if scale is not None:
            dataclasses.replace(self._mapping, scale=scale)  # validates scale, here
        if offset is not None:
            offset = finite_vector(offset, "offset", 3)
            self._check_offset(offset)
        self._put_mapping(scale, offset)

    def _check_offset(self, goal) -> None:
        if np.linalg.norm(goal - self._mapping.offset) > 10.0:
            raise ConfigError(f"offset must move by at most 10 m at once, got {goal.tolist()}")

    @command
    def _put_mapping(self, scale: float | None, goal) -> None:
        mapping = self._mapping
        if goal is not None:  # from the offset at the boundary
            self._check_offset(goal)
        if scale is not None:
            x_m, _ = self._plant.master.tool_pose()
            here = mapping.position(x_m)
            trial = dataclasses.replace(mapping, scale=scale)  # validates scale
            R = ep.to_matrix(trial.rotation)
            mapping = dataclasses.replace(trial, offset=here - trial.scale * R @ x_m)
        with self._accounting():
            self._mapping = mapping
        if goal is not None:
            self._offset_goal = goal
        elif scale is not None:
            self._offset_goal = None

    def master_direction(self, direction) -> np.ndarray:
        """The master's world direction (unit) that the mapping takes to ``direction``
        (the slave's world): where the master moves for the slave to move that way."""
        d = finite_vector(direction, "direction", 3)
        if not np.any(d):
            raise ConfigError("direction must be a nonzero vector, got [0, 0, 0]")
        plant, m = self._plant, self._mapping
        move = plant.master.base_rotation @ m.rotation_matrix.T @ plant.slave.base_rotation.T @ d
        return move / np.linalg.norm(move)

    def set_elbow_target(self, position) -> None:
        """Set the desired elbow position ``x_elb_des`` of eq 15 (m, world).

        Only the components that ``K_pselb`` weights matter (by default the height).
        """
        self._put_elbow_target(finite_vector(position, "position", 3))

    @command
    def _put_elbow_target(self, p) -> None:
        slave = self._plant.slave
        with self._accounting():
            self._elbow_target = slave.base_rotation.T @ (p - slave.base_position)

    def clutch(self, engaged: bool) -> None:
        """Index the master (Jansen et al.'s position-position systems call it a clutch).

        Engaged: the slave holds its commanded pose and the master moves freely, feeling
        nothing. Released: the mapping is re-indexed so that the master's new pose maps
        onto the pose the slave holds, and nothing jumps.
        """
        if not isinstance(engaged, bool):
            raise ConfigError(f"engaged must be True or False, got {engaged!r}")
        self._put_clutch(engaged)

    @command
    def _put_clutch(self, engaged: bool) -> None:
        if engaged == self.clutched:
            return
        ev = self._current()
        if engaged:
            with self._accounting():
                self._hold = (ev.commanded_position.copy(), ev.mapped_wxyz.copy())
            return
        self._index_onto(*self._hold)

    def _index_onto(self, x_hold, q_hold) -> None:
        """Re-index the mapping so that the master's pose maps onto ``x_hold, q_hold`` (the
        slave's base frame), and let go of any hold."""
        x_m, q_m = self._plant.master.tool_pose()
        R_o = ep.to_matrix(self._mapping.rotation)
        tool = ep.from_matrix(ep.to_matrix(q_m).T @ R_o.T @ ep.to_matrix(q_hold))
        offset = x_hold - self._mapping.scale * R_o @ x_m
        with self._accounting():
            self._mapping = dataclasses.replace(self._mapping, offset=offset, tool_rotation=tool)
            self._offset_goal = None
            self._hold = None
            self._faces = {}
