"""``Settings``: the settings commands of a ``Teleoperator``: the hand's target, gains,
limits, resuming from a safe stop, the timing, the channel and the modes (the mapping,
the elbow's target and the clutch are ``workspace``'s, the walls ``walls``'s, the stop
``safety``'s).

A part given the pair, the loop's data, the law (``snapshot.Snapshots``), the walls,
the workspace and the safety part; the settings it changes are the data's, where the
law reads them. Each command is two steps: a ``check_*`` that validates the input in
full on the caller's thread (bad input raises ``ValueError`` there, and nothing is
queued or changed), and a ``put_*``, the body of the ``Teleoperator``'s ``@command``
(``owner``), that runs at the next tick boundary with the loop's lock held, checks only
what depends on the state then, and counts the jump of the Lyapunov function it causes as
energy put in (``Snapshots.accounting``).
"""

from __future__ import annotations

import dataclasses

import numpy as np
from numpy.typing import ArrayLike

from teleop_core.arms.limits import Limits
from teleop_core.arms.plant import Plant
from teleop_core.channel.link import Channel
from teleop_core.checks import (
    choice,
    finite_vector,
    timing,
)
from teleop_core.errors import ConfigError
from teleop_core.kernel import layout as lo
from teleop_core.law import modes
from teleop_core.law.gains import Gains
from teleop_core.law.modes import ORIENTATIONS, REDUNDANCIES
from teleop_core.loop.data import LoopData
from teleop_core.loop.pair import Pair
from teleop_core.loop.safety import Safety
from teleop_core.loop.snapshot import Snapshots
from teleop_core.loop.walls import Walls, check_in_volume
from teleop_core.loop.workspace import Workspace
from teleop_core.math import euler_parameters as ep

__all__ = ["Settings", "set_timing"]


def set_timing(data: LoopData, plant: Plant, control_period: float, substeps: int | None) -> None:
    """Put T (s) and the physics substeps per tick in force, and the plant's timestep."""
    control_period, substeps = timing(control_period, substeps)
    data.control_period, data.substeps = control_period, substeps
    data.timestep = data.control_period / data.substeps  # s, one physics step
    plant.model.opt.timestep = data.timestep


class Settings:
    """The settings commands' checks and bodies (the module docstring)."""

    def __init__(
        self,
        pair: Pair,
        data: LoopData,
        snapshots: Snapshots,
        walls: Walls,
        workspace: Workspace,
        safety: Safety,
    ) -> None:
        self._pair, self._data, self._snapshots = pair, data, snapshots
        self._walls, self._workspace, self._safety = walls, workspace, safety

    # ------------------------------------------------------------ the hand's target
    def check_hand_target(
        self, position: ArrayLike, wxyz: ArrayLike
    ) -> tuple[np.ndarray, np.ndarray]:
        """The target checked: in the master's working volume, a nonzero wxyz; returns it
        (the quaternion canonical)."""
        p = finite_vector(position, "position", 3)
        q = finite_vector(wxyz, "wxyz", 4)
        if not np.any(q):
            raise ConfigError(f"wxyz must have nonzero norm (a unit quaternion), got {q.tolist()}")
        q = ep.canonical(q)  # overflow-safe; checked in full before anything is stored
        check_in_volume(p, self._pair.plant.master, "hand", "position")
        return p, q

    def put_hand_target(self, p: np.ndarray, q: np.ndarray) -> None:
        """Put the checked target ``p, q`` in force (``set_hand_target``'s body)."""
        data, snapshots = self._data, self._snapshots
        before = snapshots.hand_potential()
        data.target_position, data.target_wxyz = p, q
        # Moving x_des does work on the hand's spring: exactly this jump of L.
        added = snapshots.hand_potential() - before
        data.energy_in += added
        data.energy_since_tick += added
        if data.params is None:
            data.invalidate()
            return
        # The compiled loop reads x_des and q_des from its parameters by reference: they
        # move in place, and the loop's parts stay built (a tick after a target command
        # cost 440 us with the rebuild, 158 us without: the bench's recording line).
        x, q = snapshots.target_in_master_base()
        data.params[lo.P_XDES : lo.P_XDES + 3] = x
        data.params[lo.P_QDES : lo.P_QDES + 4] = q
        data.cache = None
        data.ready = False

    # --------------------------------------------------------------- gains, limits
    def check_gains(self, fields: dict) -> None:
        unknown = sorted(set(fields) - set(Gains.field_names()))
        if unknown:
            raise ConfigError(f"unknown gain(s) {unknown}; valid: {list(Gains.field_names())}")
        dataclasses.replace(self._data.gains, **fields)  # each value checked, here

    def put_gains(self, fields: dict) -> Gains:
        data = self._data
        gains = dataclasses.replace(data.gains, **fields)  # with the gains at the boundary
        with self._snapshots.accounting():
            data.gains = gains
            self._safety.pack_limits()
        return gains

    def check_limits(self, fields: dict) -> None:
        unknown = sorted(set(fields) - set(Limits.field_names()))
        if unknown:
            raise ConfigError(f"unknown limit(s) {unknown}; valid: {list(Limits.field_names())}")
        self._fitting(dataclasses.replace(self._data.limits, **fields))  # each value checked

    def _fitting(self, limits: Limits) -> None:
        """Refuse limits with a number per joint for other arms than the plant's."""
        plant = self._pair.plant
        for arm, name in ((plant.master, "master"), (plant.slave, "slave")):
            if len(getattr(limits, f"torque_{name}")) != arm.n:
                raise ConfigError(
                    f"torque_{name} and velocity_{name} must be {arm.n} numbers "
                    f"(the {name}'s joints)"
                )

    def put_limits(self, fields: dict) -> Limits:
        data = self._data
        limits = dataclasses.replace(data.limits, **fields)
        with self._snapshots.accounting():  # the hand's peak shapes its springs' potential
            data.limits = limits
            self._safety.pack_limits()
        if "watchdog" in fields:  # its looks start afresh from here
            data.rearm()
            data.watch_at = self._pair.plant.time
        return limits

    # ------------------------------------------------------------------- resume
    def resume(self) -> None:
        """Leave a safe stop where the arms are (the ``resume`` command's body)."""
        data = self._data
        if data.stop is None:
            return
        data.stop = None
        data.hold = None
        self._snapshots.ensure_sensed()
        master, slave = self._pair.plant.master, self._pair.plant.slave
        x_s, q_s = slave.tool_pose()
        self._workspace.index_onto(x_s, q_s)
        x_m, q_m = master.tool_pose()
        R_b = master.base_rotation
        self.put_hand_target(
            *self.check_hand_target(
                master.base_position + R_b @ x_m, ep.from_matrix(R_b @ ep.to_matrix(q_m))
            )
        )
        data.rearm()
        data.invalidate()

    # --------------------------------------------------------- timing, channel, modes
    def put_control_period(self, control_period: float, substeps: int) -> None:
        data = self._data
        set_timing(data, self._pair.plant, control_period, substeps)
        data.channel = Channel(**data.channel.settings, control_period=control_period)
        self._walls.rebuild()  # the artificial walls' guard damping depends on T
        self._safety.pack_limits()  # and so does the largest stable damping

    def put_channel(self, settings: dict) -> None:
        data = self._data
        with self._snapshots.accounting():
            data.channel = Channel(**settings, control_period=data.control_period)
            self._walls.rebuild()  # the compiled loop's bag holds the channel's arrays
            data.watchdog.rearm()

    def check_mode(self, orientation: str | None, redundancy: str | None) -> None:
        if orientation is not None:
            choice(orientation, "orientation", ORIENTATIONS)
        if redundancy is not None:
            modes.redundancy(self._pair.plant.slave, REDUNDANCIES.check(redundancy))

    def put_mode(self, orientation: str | None, redundancy: str | None) -> None:
        data = self._data
        with self._snapshots.accounting():
            data.orientation = orientation or data.orientation
            data.redundancy = redundancy or data.redundancy
            # What the watchdog counts as stored depends on the modes: start it afresh.
            data.rearm()
