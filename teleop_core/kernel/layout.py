"""Where the compiled tick keeps its numbers: offsets into its flat float64 arrays.

One call of ``tick.evaluate`` reads one parameter array (``P_*``, filled by
``parameters.pack``) and writes one output array (``O_*``); ``safety.enforce`` reads the packed
limits (``L_*``, ``Limits.pack``). A handful of flat arrays, rather than dozens of
small ones, is what lets one call do a whole tick.

The arms' sizes come from their models (``parameters.integers``: ``I_N_M``, ``I_N_S``); the
layout has room for ``MAX_JOINTS`` joints an arm. A per-arm vector (``O_TAU_M``) holds
its arm's n joints first; a vector of both arms' joints (``O_LAW``, ``L_TAU``) holds the
master's n_m, then the slave's n_s: joint j of the slave at ``n_m + j``.
"""

from __future__ import annotations

from teleop_core.arms.limits import (  # the packed limits' layout is the limits' own
    L_DAMP,
    L_FORCE,
    L_PORT,
    L_QD,
    L_RATE,
    L_SIZE,
    L_TAU,
    MAX_JOINTS,
)
from teleop_core.channel.link import COMMAND_SIZE, WRENCH_SIZE

__all__ = ["L_DAMP", "L_FORCE", "L_PORT", "L_QD", "L_RATE", "L_SIZE", "L_TAU", "MAX_JOINTS"]
_A, _B = MAX_JOINTS, 2 * MAX_JOINTS  # room for one arm's joints, for both arms'


def _consecutive(*sizes: int) -> tuple[int, ...]:
    """The offsets of blocks of these sizes laid end to end, then their total."""
    offsets = [0]
    for size in sizes:
        offsets.append(offsets[-1] + size)
    return tuple(offsets)


# fmt: off
# The tables below read best aligned, name by name against its size.
# The output of ``tick.evaluate`` (and ``safety.enforce``): torques N m, wrenches N and N m.
# The law's, the hand's and the walls' torques; the coupling's error and rate; the hand's
# wrench and error; the reflected and the artificial walls' wrenches; the mapped master's
# pose, the elbow's error, both arms' joint speeds, the command's point; the gravity
# torques inside O_TAU_M and O_TAU_S; ``safety.enforce``'s flags, port work, the law's
# torques before the limits and the joint angles (see there); the null-space elbow torque
# inside O_TAU_S (left out of the port work); 1.0 when the hand's bound acted; the
# artificial walls' energy and count, the contacts' count; each arm's tool (m; wxyz) and
# the slave's elbow point (m), in its base frame; eq 22's potential terms (J): coupling,
# hand, elbow, contact (``lyapunov.potential``). Then what the tick's functions hand on
# (written there, as their ``out``, so that a tick makes few new arrays): the master
# tool's twist [v; w] (its base frame) and the mapped one's, the mapped tool's rotation
# (3, 3), the artificial walls' G (3, 3) and force on the command (N), the coupling's
# wrench F and the slave's coupling torque, the coupling's wrench on the command (the
# message back, ``channel.WRENCH_SIZE``), the command (``channel.COMMAND_SIZE``); the
# slave's tool as the wrench received says it was (m; wxyz). The channel's scheme's: the
# wrench the master's side feels (``wave``, ``tdpa``), the wave the slave's side used,
# the desired pose's twist and its step (``wave``; the step is ``tdpa``'s too), what the
# channel's network holds (J, weighted by alpha as the slave's energies are), the slave
# tool's twist, and the master's side's coupling (``tdpa``: the command's twist, e,
# e_dot, F, the wrench on its desired pose, its step). The top of the elbow's swivel
# circle's gradients (3, 3; ``reach.swivel_top``, in the in-reach mode, ``law.modes.IN_REACH``).
(O_TAU_M, O_TAU_S, O_TAU_H, O_TAU_ENV, O_E, O_EDOT, O_FH, O_EH, O_REFL, O_ART, O_XMAP,
 O_QMAP, O_EELB, O_QDM, O_QDS, O_XCMD, O_GRAV_M, O_GRAV_S, O_FLAGS, O_PORT, O_LAW, O_Q,
 O_TAU_NS, O_HAND_HELD, O_FIX_ENERGY, O_FIX_COUNT, O_CONTACTS, O_XM, O_QM, O_XS, O_QS,
 O_XELB, O_V, O_TWIST_M, O_TWIST, O_RMAP, O_G, O_FIX_F, O_F, O_TAU_C, O_WRENCH, O_COMMAND,
 O_XSEEN, O_QSEEN, O_FELT, O_WAVE_U, O_XDSD, O_STEP, O_CH_ENERGY, O_TWIST_S,
 O_MASTER_SIDE, O_REACH, O_SIZE) = _consecutive(
    _A, _A, _A, _A, 6, 6, 6, 6, 6, 6, 3, 4, 3, _A, _A, 3, _A, _A, 1, 1, _B, _B, _A, 1, 1, 1,
    1, 3, 4, 3, 4, 3, 4, 6, 6, 9, 9, 3, 6, _A, WRENCH_SIZE, COMMAND_SIZE, 3, 4, 6, 6, 6, 6, 1,
    6, 36, 9)

# A snapshot's numbers (``teleop_core.loop.state``), after its copy of the tick's output: each
# arm's tool (m; wxyz), the slave's elbow, the mapped master's pose, the command's point,
# the elbow's error (m), and the hand's, the reflected and the artificial walls' wrenches
# (N; N m), all in the world frame (``world.in_world``); the hand's target (m; wxyz), in
# the world frame already; the arms' kinetic energies (J, ``world.kinetic``); the slave's
# tool as the master's side knows it (m; wxyz). Then, per
# contact, its point, force, depth, wall row and shape row; and per artificial wall the
# command is in, its row, the surface point and its force (world: ``world.numbers``).
W_XM, W_QM, W_XS, W_QS, W_XELB, W_XMAP, W_QMAP, W_XCMD = 0, 3, 7, 10, 14, 17, 20, 24
W_EELB, W_FH, W_REFL, W_ART, W_XDES, W_QDES, W_KINETIC, W_XSEEN, W_QSEEN, W_SIZE = (
    27, 30, 36, 42, 48, 51, 55, 57, 60, 64)
C_POINT, C_FORCE, C_DEPTH, C_WALL, C_SHAPE, C_SIZE = 0, 3, 6, 7, 8, 9  # per contact
A_ROW, A_POINT, A_FORCE, A_SIZE = 0, 1, 4, 7  # per artificial wall the command is in

# The packed limits of ``safety.enforce`` (``L_*``) are ``arms.limits``' own, imported above.
# The bits of ``safety.enforce``'s result: which limits acted.
LIMIT_TORQUE_MASTER, LIMIT_TORQUE_SLAVE, LIMIT_TORQUE_RATE = 1, 2, 4
LIMIT_REFLECTED_FORCE, LIMIT_VELOCITY, LIMIT_HAND = 8, 16, 32

# The parameters of ``tick.evaluate`` (``parameters.pack``): the bases and the mapping; the
# gains; the targets, gravity and the hand's bound; the base rotations and whether each is
# the identity; the clutch (1.0 when held, the pose held); the modes (``controller.
# EULER_*``; ``tick.ELBOW``, ...); each arm's gravity (``gravity.NONE``, ``PLAIN`` or
# ``MIXED``), subtree masses and weights; the master's stiffness K_pm = alpha K_ps (eq 16);
# a redundant master's self-motion damping (``controller.self_motion_damping``).
(P_BASE_M, P_BASE_S, P_OFFSET, P_SR, P_RO, P_RT, P_KP, P_KV, P_ALPHA, P_KH, P_BH, P_KELB,
 P_KDAMP, P_ELB_DES, P_XDES, P_QDES, P_G, P_PEAK_H, P_ROT_M, P_ROT_S, P_ALIGNED_M,
 P_ALIGNED_S, P_HOLD, P_XHOLD, P_QHOLD, P_ORIENTATION, P_REDUNDANCY, P_GRAVITY_M,
 P_GRAVITY_S, P_MASS_M, P_MASS_S, P_WEIGHT_M, P_WEIGHT_S, P_KPM, P_KDAMP_M, P_SIZE) = _consecutive(
    3, 3, 3, 9, 9, 9, 6, 6, 1, 6, 6, 3, 1, 3, 3, 4, 3, 2, 9, 9, 1, 1, 1, 3, 4, 1, 1, 1, 1,
    _A, _A, _A, _A, 6, 1)

# The integers of ``tick.evaluate``: site ids, dof ranges and sizes, then each arm's joint
# and body ids.
# The slave's shoulder and wrist sites and how many joints move each (``reach``), after.
(I_SITE_M, I_SITE_S, I_SITE_E, I_DOF_M, I_N_M, I_DOF_S, I_N_S, I_N_ELB, I_SITE_SH, I_SITE_WR,
 I_N_SH, I_N_WR) = range(12)
I_JOINTS_M, I_BODIES_M, I_JOINTS_S, I_BODIES_S, I_SIZE = _consecutive(12, _A, _A, _A, _A)[1:]
# fmt: on
