"""What ``tick.evaluate`` is handed besides MuJoCo's arrays, made in Python once per command:
its integers (``layout.I_*``: the arms' sites, dofs, joints and bodies, read from the
model) and its parameters (``layout.P_*``: the bases, the mapping, the gains, the
targets and the modes)."""

from __future__ import annotations

import numpy as np
from numpy.typing import ArrayLike

from teleop_core.arms.plant import Plant
from teleop_core.errors import ConfigError
from teleop_core.kernel import layout as lo
from teleop_core.kernel.tick import OFF
from teleop_core.law.controller import orientation_gains
from teleop_core.law.gains import NOMINAL_PERIOD, SAMPLED, Gains
from teleop_core.math.mapping import WorkspaceMapping

__all__ = ["integers", "pack"]

Pose = tuple[ArrayLike, ArrayLike]  # (x m, q wxyz)


def integers(plant: Plant) -> np.ndarray:
    """``tick.evaluate``'s integers (``layout.I_*``) for a plant's two arms, their sizes and ids
    read from the model."""
    master, slave = plant.master, plant.slave
    for arm in (master, slave):
        if not 1 <= arm.n <= lo.MAX_JOINTS:
            raise ConfigError(
                f"arm {arm.prefix!r} has {arm.n} joints; the loop has room for 1 "
                f"to {lo.MAX_JOINTS} (layout.MAX_JOINTS)"
            )
        for ids, what in (
            (arm.dof_adr, "dofs"),
            (arm.joint_ids, "joint ids"),
            (arm.body_ids, "body ids"),
        ):
            if np.any(np.diff(ids) != 1):
                raise ConfigError(f"arm {arm.prefix!r}: its joints' {what} must be consecutive")
    if slave.elbow_site_id is None:  # a plant's slave names one (its tool's if it has none)
        raise ConfigError(f"arm {slave.prefix!r} has no elbow site")
    ints = np.zeros(lo.I_SIZE, dtype=np.int64)
    ints[: lo.I_JOINTS_M] = (
        master.tool_site_id,
        slave.tool_site_id,
        slave.elbow_site_id,
        master.dof_adr[0],
        master.n,
        slave.dof_adr[0],
        slave.n,
        slave.elbow_joints,
        *slave.swivel_site_ids,
        *slave.swivel_joints,
    )
    for at, ids in (
        (lo.I_JOINTS_M, master.joint_ids),
        (lo.I_BODIES_M, master.body_ids),
        (lo.I_JOINTS_S, slave.joint_ids),
        (lo.I_BODIES_S, slave.body_ids),
    ):
        ints[at : at + len(ids)] = ids
    return ints


def pack(
    plant: Plant,
    mapping: WorkspaceMapping,
    gains: Gains,
    orientation: int,
    redundancy: int,
    target: Pose,
    elbow_target: ArrayLike,
    hand_peak: ArrayLike,
    hold: Pose | None = None,
) -> np.ndarray:
    """``tick.evaluate``'s parameters (``layout.P_*``): the arms' bases and gravity, the mapping,
    the gains (``controller.orientation_gains`` of the slave's), the hand's ``target``
    (x_des, q_des in the master's base frame) and bound ``hand_peak`` (force N, moment N m),
    the elbow's target, the modes, and the pose ``hold`` (x, q) the clutch holds, or None."""
    master, slave = plant.master, plant.slave
    P = np.zeros(lo.P_SIZE)

    def put(at: int, value: ArrayLike) -> None:
        value = np.ravel(np.asarray(value, dtype=float))
        P[at : at + value.size] = value

    put(lo.P_BASE_M, master.base_position)
    put(lo.P_BASE_S, slave.base_position)
    put(lo.P_ROT_M, master.base_rotation)
    put(lo.P_ROT_S, slave.base_rotation)
    put(lo.P_ALIGNED_M, float(master.aligned))
    put(lo.P_ALIGNED_S, float(slave.aligned))
    put(lo.P_OFFSET, mapping.offset)
    put(lo.P_SR, mapping.scaled_rotation)
    put(lo.P_RO, mapping.rotation_matrix)
    put(lo.P_RT, mapping.tool_rotation_matrix)
    put(lo.P_KP, orientation_gains(gains.stiffness_slave(), orientation))
    put(lo.P_KV, orientation_gains(gains.damping_slave(), orientation))
    put(lo.P_ALPHA, gains.alpha)
    put(lo.P_KPM, gains.alpha * P[lo.P_KP : lo.P_KP + 6])
    put(lo.P_KH, gains.stiffness_hand())
    put(lo.P_BH, gains.damping_hand())
    put(lo.P_KELB, np.zeros(3) if redundancy == OFF or not slave.has_elbow else gains.K_pselb)
    put(lo.P_KDAMP, gains.k_damp)
    # a redundant master's self-motion damping (N m s/rad): k_damp, at most ``SAMPLED`` times
    # the master's lightest joint inertia over the nominal period (a damper held over a
    # period is unstable from 2 M / T)
    put(lo.P_KDAMP_M, min(gains.k_damp, SAMPLED * master.home_inertia / NOMINAL_PERIOD))
    put(lo.P_ELB_DES, elbow_target)
    put(lo.P_XDES, target[0])
    put(lo.P_QDES, target[1])
    put(lo.P_G, plant.model.opt.gravity)
    put(lo.P_PEAK_H, hand_peak)
    if hold is not None:
        put(lo.P_HOLD, 1.0)
        put(lo.P_XHOLD, hold[0])
        put(lo.P_QHOLD, hold[1])
    put(lo.P_ORIENTATION, orientation)
    put(lo.P_REDUNDANCY, redundancy)
    put(lo.P_GRAVITY_M, master.gravity_code)
    put(lo.P_GRAVITY_S, slave.gravity_code)
    put(lo.P_MASS_M, master.subtree_mass)
    put(lo.P_MASS_S, slave.subtree_mass)
    put(lo.P_WEIGHT_M, master.gravity_weight)
    put(lo.P_WEIGHT_S, slave.gravity_weight)
    return P
