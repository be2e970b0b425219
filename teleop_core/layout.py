"""Where the compiled tick keeps its numbers: offsets into its flat float64 arrays.

One call of ``tick.evaluate`` reads one parameter array (``P_*``, filled by
``tick.pack``) and writes one output array (``O_*``); ``safety.enforce`` reads the packed
limits (``L_*``, ``Limits.pack``). A handful of flat arrays, rather than dozens of
small ones, is what lets one call do a whole tick. The arms are a 6-joint master and
a 7-joint slave (``NM``, ``NS``): the layout is sized for them.
"""

from __future__ import annotations

NM, NS = 6, 7  # joints of the master and of the slave
NJ = NM + NS

# The output of ``tick.evaluate`` (and ``safety.enforce``): torques N m, wrenches N and N m
O_TAU_M, O_TAU_S, O_TAU_H, O_TAU_ENV = 0, 6, 13, 19  # the law's, the hand's, the walls'
O_E, O_EDOT, O_FH, O_EH, O_REFL, O_ART = 26, 32, 38, 44, 50, 56
O_XMAP, O_QMAP, O_EELB, O_QDM, O_QDS, O_XCMD = 62, 65, 69, 72, 78, 85
O_GRAV_M, O_GRAV_S = 88, 94  # the gravity torques inside O_TAU_M and O_TAU_S
O_FLAGS, O_PORT, O_LAW, O_Q = 101, 102, 103, 116  # ``safety.enforce``'s: see there
O_TAU_NS = 129  # 7: the null-space elbow torque inside O_TAU_S, left out of the port work
O_HAND_HELD = 136  # 1.0 when the hand's bound acted
O_FIX_ENERGY, O_FIX_COUNT, O_CONTACTS = 137, 138, 139  # artificial walls' energy, counts
# each arm's tool (m; wxyz) and the slave's elbow point (m), in its base frame
O_XM, O_QM, O_XS, O_QS, O_XELB = 140, 143, 147, 150, 154
O_V = 157  # 4: eq 22's potential terms (J): coupling, hand, elbow, contact (``lyapunov.potential``)
O_SIZE = 161

# A snapshot's numbers (``teleop_core.state``), after its copy of the tick's output: each
# arm's tool (m; wxyz), the slave's elbow, the mapped master's pose, the command's point,
# the elbow's error (m), and the hand's, the reflected and the artificial walls' wrenches
# (N; N m), all in the world frame (``world.in_world``); the hand's target (m; wxyz), in
# the world frame already; the arms' kinetic energies (J, ``world.kinetic``). Then, per
# contact, its point, force, depth, wall row and shape row; and per artificial wall the
# command is in, its row, the surface point and its force (world: ``world.numbers``).
W_XM, W_QM, W_XS, W_QS, W_XELB, W_XMAP, W_QMAP, W_XCMD = 0, 3, 7, 10, 14, 17, 20, 24
W_EELB, W_FH, W_REFL, W_ART, W_XDES, W_QDES, W_KINETIC, W_SIZE = 27, 30, 36, 42, 48, 51, 55, 57
C_POINT, C_FORCE, C_DEPTH, C_WALL, C_SHAPE, C_SIZE = 0, 3, 6, 7, 8, 9  # per contact
A_ROW, A_POINT, A_FORCE, A_SIZE = 0, 1, 4, 7  # per artificial wall the command is in

# The packed limits of ``safety.enforce`` (13 = the master's 6 joints, then the slave's 7).
L_TAU, L_RATE, L_QD, L_DAMP, L_FORCE = 0, 13, 26, 39, 52
L_PORT = 53  # 13 weights of the port work, the Lyapunov function's: 1 (master), alpha (slave)
L_SIZE = 66
# The bits of ``safety.enforce``'s result: which limits acted.
LIMIT_TORQUE_MASTER, LIMIT_TORQUE_SLAVE, LIMIT_TORQUE_RATE = 1, 2, 4
LIMIT_REFLECTED_FORCE, LIMIT_VELOCITY, LIMIT_HAND = 8, 16, 32

# The parameters of ``tick.evaluate`` (``tick.pack``).
P_BASE_M, P_BASE_S, P_OFFSET, P_SR, P_RO, P_RT = 0, 3, 6, 9, 18, 27  # bases, the mapping
P_KP, P_KV, P_ALPHA, P_KH, P_BH, P_KELB, P_KDAMP = 36, 42, 48, 49, 55, 61, 64  # gains
P_ELB_DES, P_XDES, P_QDES, P_G, P_PEAK_H = 65, 68, 71, 75, 78  # targets, gravity, hand bound
P_ROT_M, P_ROT_S, P_ALIGNED_M, P_ALIGNED_S = 80, 89, 98, 99  # base rotations, and if identity
P_HOLD, P_XHOLD, P_QHOLD = 100, 101, 104  # the clutch: 1.0 when held, the pose held
P_ORIENTATION, P_REDUNDANCY = 108, 109  # ``controller.EULER_*``; ``tick.ELBOW``, ...
P_GRAVITY_M, P_GRAVITY_S = 110, 111  # ``gravity.NONE``, ``PLAIN`` or ``MIXED``
P_MASS_M, P_MASS_S, P_WEIGHT_M, P_WEIGHT_S = 112, 118, 125, 131  # subtree masses, weights
P_SIZE = 138

# The integers of ``tick.evaluate``: site ids, dof ranges, joints and bodies.
I_SITE_M, I_SITE_S, I_SITE_E, I_DOF_M, I_N_M, I_DOF_S, I_N_S, I_N_ELB = range(8)
I_JOINTS_M, I_BODIES_M = 8, 8 + NM
I_JOINTS_S, I_BODIES_S = 8 + 2 * NM, 8 + 2 * NM + NS
I_SIZE = 8 + 2 * NJ
