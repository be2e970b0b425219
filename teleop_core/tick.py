"""One control period of the whole loop, in every mode, as one compiled call.

``evaluate`` reads the plant (MuJoCo's arrays), runs both sides of the loop and
writes every torque and every number the snapshot needs into one output array
(``layout.O_*``):

1. the master's side: its tool in its base frame, mapped into the slave's workspace
   (``mapping.map_pose``), moved out of the artificial walls (``fixtures.project_walls``)
   or held by the clutch: the command, sent through the ``Channel``;
2. the slave's side, from the command it received: the coupling (``controller.
   slave_coupling``, eqs 17 and 20-21, Euler parameters or angles), the elbow (eq 15, or
   its null-space projection, ``controller.null_space_projection``), gravity
   (``gravity.holding_torque``, eqs 13-14) and the walls' contact (``contact.environment``,
   eq 28); its wrench on the command goes back;
3. the master's side again, from the wrench it received: its torque (``controller.
   master_torque``, eq 16) and the operator's hand (``controller.hand``, eq 24);
4. the limits and the safe stop (``safety.enforce``).

No mode takes another path: a mode is a number in the parameters (``layout.P_*``,
``parameters.pack``). The conventions are the readable modules': Euler parameters ``wxyz``,
positions in m, each arm's vectors in its base frame.
"""

from __future__ import annotations

import numpy as np

from teleop_core import layout as lo
from teleop_core.channel import (
    C_HOLD,
    C_Q,
    C_V,
    C_W,
    C_X,
    COMMAND_SIZE,
    W_Q,
    W_X,
    WRENCH_SIZE,
    transmit,
)
from teleop_core.compiled import jit, mtv, mv
from teleop_core.contact import environment
from teleop_core.controller import (
    hand,
    master_torque,
    null_space_projection,
    redundancy_torque,
    slave_coupling,
)
from teleop_core.euler_parameters import from_matrix_unchecked
from teleop_core.fixtures import project_walls
from teleop_core.gravity import holding_torque
from teleop_core.lyapunov import potential
from teleop_core.mapping import map_pose
from teleop_core.safety import enforce

__all__ = ["ELBOW", "NULL_SPACE", "OFF", "evaluate"]

ELBOW, NULL_SPACE, OFF = 0, 1, 2  # the redundancy resolution, as ``P_REDUNDANCY`` holds it


@jit
def _arm_pose(site_xpos, site_xmat, jac, site, rows, dof, n, P, p_base, rot_base, aligned, x):
    """An arm's tool point (into ``x`` (3,)), rotation (3, 3) and force-reflecting Jacobian
    (6, n) in its base frame, from MuJoCo's world-frame site pose and Jacobian rows
    ``rows:rows + 6`` (the rotation and the Jacobian views of MuJoCo's when the base is the
    world's)."""
    for i in range(3):
        x[i] = site_xpos[site, i] - P[p_base + i]
    R = site_xmat[site].reshape(3, 3)
    J = _rows_in_base(jac[rows : rows + 6], dof, n, P, rot_base, aligned)
    if P[aligned] == 0.0:
        R_b = P[rot_base : rot_base + 9].reshape(3, 3)
        x[:] = mtv(R_b, x)
        R = _rotate_back(R_b, R)
    return x, R, J


@jit
def _rows_in_base(rows, dof, n, P, rot_base, aligned):
    """Six Jacobian-like rows (world axes: 3 of position, 3 of rotation), an arm's columns
    ``dof:dof + n``, in its base frame: a view of them if its base is the world's, else a
    new array."""
    J = rows[:, dof : dof + n]
    if P[aligned] == 0.0:
        R_b = P[rot_base : rot_base + 9].reshape(3, 3)
        rotated = np.empty((6, n))
        rotated[:3] = _rotate_back(R_b, J[:3])
        rotated[3:] = _rotate_back(R_b, J[3:])
        return rotated
    return J


@jit
def _rotate_back(R_b, A):
    """``R_b^T A`` for A (3, k)."""
    out = np.empty(A.shape)
    for i in range(3):
        for j in range(A.shape[1]):
            out[i, j] = R_b[0, i] * A[0, j] + R_b[1, i] * A[1, j] + R_b[2, i] * A[2, j]
    return out


@jit
def _gravity(xaxis, xanchor, subtree_com, xipos, ints, joints, bodies, n, P, kind, mass, weight,
             out):  # fmt: skip
    """An arm's holding torque, into ``out`` (n,); its joints and bodies are consecutive
    (``parameters.integers``), the first of each at ``ints[joints]`` and ``ints[bodies]``."""
    j, b = ints[joints], ints[bodies]
    return holding_torque(int(P[kind]), xaxis[j : j + n], xanchor[j : j + n],
                          subtree_com[b : b + n], P[mass : mass + n], xipos[b : b + n],
                          P[weight : weight + n], P[lo.P_G : lo.P_G + 3], out)  # fmt: skip


@jit(inline=True)  # into ``run.run``'s one call of it
def evaluate(site_xpos, site_xmat, qvel, qpos, jac, xaxis, xanchor, subtree_com, xipos,
             geom_xpos, geom_xmat, jac_minv, ints, P, fixtures, faces, held, active, shapes,
             walls, contacts, channel, previous, has_previous, lim, T, stop_scale, out):  # fmt: skip
    """One tick: every torque, wrench and error of the loop into ``out`` (``O_SIZE``).

    MuJoCo's arrays as its ``MjData`` holds them (``jac`` (15, nv): the master's tool
    Jacobian rows 0-5, the slave's 6-11, the slave's elbow 12-14); ``jac_minv`` (6, nv)
    the slave tool's Jacobian rows times M^-1 (read in the null-space mode only);
    ``ints`` ``layout.I_*``; ``P`` ``parameters.pack``'s; ``fixtures`` (``fixtures.
    FixtureArrays``), ``faces``, ``held``
    and ``active`` as ``project_walls`` reads and fills them; ``shapes`` and ``walls``
    the arguments of ``contact.environment`` and ``contacts`` its buffers; ``channel``
    ``Channel.arrays()``; ``previous``, ``has_previous``, ``lim``, ``T`` and
    ``stop_scale`` as ``safety.enforce`` reads them.
    """
    m0, nm, s0, ns = ints[lo.I_DOF_M], ints[lo.I_N_M], ints[lo.I_DOF_S], ints[lo.I_N_S]
    qd_m, qd_s = qvel[m0 : m0 + nm], qvel[s0 : s0 + ns]  # views: the tick writes no qvel
    sR = P[lo.P_SR : lo.P_SR + 9].reshape(3, 3)
    R_o = P[lo.P_RO : lo.P_RO + 9].reshape(3, 3)
    alpha = P[lo.P_ALPHA]

    # 1. The master's side: its tool, mapped, out of the artificial walls, or held. Each
    # function writes its results into their slots of ``out`` (``layout.O_*``).
    x_m, R_m, J_mfr = _arm_pose(site_xpos, site_xmat, jac, ints[lo.I_SITE_M], 0, m0, nm, P,
                                lo.P_BASE_M, lo.P_ROT_M, lo.P_ALIGNED_M,
                                out[lo.O_XM : lo.O_XM + 3])  # fmt: skip
    q_m = from_matrix_unchecked(R_m, out[lo.O_QM : lo.O_QM + 4])
    twist_m = mv(J_mfr, qd_m, out[lo.O_TWIST_M : lo.O_TWIST_M + 6])  # [v; w], its base frame
    x_map, _, q_map, twist = map_pose(
        x_m, R_m, twist_m, P[lo.P_OFFSET : lo.P_OFFSET + 3], sR, R_o,
        P[lo.P_RT : lo.P_RT + 9].reshape(3, 3),
        (out[lo.O_XMAP : lo.O_XMAP + 3], out[lo.O_RMAP : lo.O_RMAP + 9].reshape(3, 3),
         out[lo.O_QMAP : lo.O_QMAP + 4], out[lo.O_TWIST : lo.O_TWIST + 6]),
    )  # fmt: skip
    command = out[lo.O_COMMAND : lo.O_COMMAND + COMMAND_SIZE]
    command[:] = 0.0
    G, fix_force = out[lo.O_G : lo.O_G + 9].reshape(3, 3), out[lo.O_FIX_F : lo.O_FIX_F + 3]
    hold = P[lo.P_HOLD] > 0.0
    if hold:
        fix_energy, fix_count = 0.0, 0
        for i in range(3):
            fix_force[i] = 0.0
            for k in range(3):
                G[i, k] = 1.0 if i == k else 0.0
        command[C_X : C_X + 3] = P[lo.P_XHOLD : lo.P_XHOLD + 3]
        command[C_Q : C_Q + 4] = P[lo.P_QHOLD : lo.P_QHOLD + 4]
        command[C_HOLD] = 1.0
    else:
        _, _, _, fix_energy, fix_count = project_walls(
            x_map, twist[:3], fixtures[0], fixtures[1], fixtures[2], fixtures[3],
            fixtures[4], fixtures[5], alpha, faces, held, active,
            (command[C_X : C_X + 3], G, fix_force),
        )  # fmt: skip
        command[C_Q : C_Q + 4] = q_map
        for i in range(3):  # [G v; w]: the command's velocity, out of the walls as its point
            command[C_W + i] = twist[3 + i]
            for k in range(3):
                command[C_V + i] += G[i, k] * twist[k]
    received = transmit(channel, 0, command)

    # 2. The slave's side, from the command received.
    x_s, R_s, J_sfr = _arm_pose(site_xpos, site_xmat, jac, ints[lo.I_SITE_S], 6, s0, ns, P,
                                lo.P_BASE_S, lo.P_ROT_S, lo.P_ALIGNED_S,
                                out[lo.O_XS : lo.O_XS + 3])  # fmt: skip
    q_s = from_matrix_unchecked(R_s, out[lo.O_QS : lo.O_QS + 4])
    e, e_dot, _, tau_coupling, on_command = slave_coupling(
        received[C_X : C_X + 3], received[C_Q : C_Q + 4], received[C_V : C_V + 3],
        received[C_W : C_W + 3], x_s, q_s, J_sfr, qd_s,
        P[lo.P_KP : lo.P_KP + 6], P[lo.P_KV : lo.P_KV + 6], int(P[lo.P_ORIENTATION]),
        (out[lo.O_E : lo.O_E + 6], out[lo.O_EDOT : lo.O_EDOT + 6], out[lo.O_F : lo.O_F + 6],
         out[lo.O_TAU_C : lo.O_TAU_C + ns], out[lo.O_WRENCH : lo.O_WRENCH + 6]),
    )  # fmt: skip
    elbow = out[lo.O_XELB : lo.O_XELB + 3]
    for i in range(3):
        elbow[i] = site_xpos[ints[lo.I_SITE_E], i] - P[lo.P_BASE_S + i]
    J_elb = jac[12:15, s0 : s0 + ns].copy()
    if P[lo.P_ALIGNED_S] == 0.0:
        elbow[:] = mtv(P[lo.P_ROT_S : lo.P_ROT_S + 9].reshape(3, 3), elbow)
        J_elb = _rotate_back(P[lo.P_ROT_S : lo.P_ROT_S + 9].reshape(3, 3), J_elb)
    J_elb[:, ints[lo.I_N_ELB] :] = 0.0
    elbow_des = P[lo.P_ELB_DES : lo.P_ELB_DES + 3]
    K_elb = P[lo.P_KELB : lo.P_KELB + 3]
    tau_null = out[lo.O_TAU_NS : lo.O_TAU_NS + ns]
    tau_s = out[lo.O_TAU_S : lo.O_TAU_S + ns]  # the slave's torque (eq 17), eq 15's part first
    if int(P[lo.P_REDUNDANCY]) == NULL_SPACE:
        J_Minv = _rows_in_base(jac_minv, s0, ns, P, lo.P_ROT_S, lo.P_ALIGNED_S)  # J_sfr M^-1
        tau_null[:] = null_space_projection(mtv(J_elb, K_elb * (elbow_des - elbow)), J_sfr, J_Minv)
        for j in range(ns):
            tau_s[j] = tau_null[j] - P[lo.P_KDAMP] * qd_s[j]
    else:  # eq 15 (K_elb is zero when the redundancy is off)
        tau_null[:] = 0.0
        redundancy_torque(J_elb, elbow_des, elbow, K_elb, P[lo.P_KDAMP], qd_s, tau_s)
    grav_s = _gravity(xaxis, xanchor, subtree_com, xipos, ints, lo.I_JOINTS_S, lo.I_BODIES_S,
                      ns, P, lo.P_GRAVITY_S, lo.P_MASS_S, lo.P_WEIGHT_S,
                      out[lo.O_GRAV_S : lo.O_GRAV_S + ns])  # fmt: skip
    for j in range(ns):  # plus gravity (eqs 13-14) and the coupling
        tau_s[j] = grav_s[j] + tau_s[j] + tau_coupling[j]
    message = out[lo.O_WRENCH : lo.O_WRENCH + WRENCH_SIZE]  # on_command, and the tool
    message[W_X : W_X + 3], message[W_Q : W_Q + 4] = x_s, q_s
    wrench = transmit(channel, 1, message)
    out[lo.O_XSEEN : lo.O_XSEEN + 3] = wrench[W_X : W_X + 3]  # the slave as the master's
    out[lo.O_QSEEN : lo.O_QSEEN + 4] = wrench[W_Q : W_Q + 4]  # side knows it, delayed

    # 3. The master's side, from the wrench received; and the operator's hand.
    tau_law_m, _, _ = master_torque(wrench, G, fix_force, alpha, sR, R_o, J_mfr, hold,
                                    (out[lo.O_TAU_M : lo.O_TAU_M + nm],
                                     out[lo.O_REFL : lo.O_REFL + 6],
                                     out[lo.O_ART : lo.O_ART + 6]))  # fmt: skip
    grav_m = _gravity(xaxis, xanchor, subtree_com, xipos, ints, lo.I_JOINTS_M, lo.I_BODIES_M,
                      nm, P, lo.P_GRAVITY_M, lo.P_MASS_M, lo.P_WEIGHT_M,
                      out[lo.O_GRAV_M : lo.O_GRAV_M + nm])  # fmt: skip
    F_hand, e_h, hand_held = hand(
        P[lo.P_XDES : lo.P_XDES + 3], P[lo.P_QDES : lo.P_QDES + 4], x_m, q_m, twist_m,
        P[lo.P_KH : lo.P_KH + 6], P[lo.P_BH : lo.P_BH + 6], P[lo.P_PEAK_H : lo.P_PEAK_H + 2],
        (out[lo.O_FH : lo.O_FH + 6], out[lo.O_EH : lo.O_EH + 6]),
    )  # fmt: skip

    for j in range(nm):  # the master's torque, and the hand's on it (J_mfr^T F_hand)
        out[lo.O_TAU_M + j] = tau_law_m[j] + grav_m[j]
        out[lo.O_TAU_H + j] = 0.0
        for i in range(6):
            out[lo.O_TAU_H + j] += J_mfr[i, j] * F_hand[i]
    for i in range(3):
        out[lo.O_EELB + i] = elbow_des[i] - elbow[i]
    out[lo.O_QDM : lo.O_QDM + nm], out[lo.O_QDS : lo.O_QDS + ns] = qd_m, qd_s
    out[lo.O_XCMD : lo.O_XCMD + 3] = command[C_X : C_X + 3]
    out[lo.O_HAND_HELD] = 1.0 if hand_held else 0.0
    out[lo.O_FIX_ENERGY], out[lo.O_FIX_COUNT] = fix_energy, fix_count

    # The environment's contact on the slave (eq 28), in the world frame.
    tau_env = out[lo.O_TAU_ENV : lo.O_TAU_ENV + ns]
    if walls[0].shape[0] == 0:
        tau_env[:] = 0.0
        out[lo.O_CONTACTS] = 0
    else:
        out[lo.O_CONTACTS] = environment(
            geom_xpos, geom_xmat, shapes[0], shapes[1], shapes[2], shapes[3], xaxis, xanchor,
            ints[lo.I_JOINTS_S : lo.I_JOINTS_S + ns], qd_s, walls[0], walls[1], walls[2],
            walls[3], walls[4], walls[5], contacts[0], contacts[1], contacts[2], contacts[3],
            contacts[4], tau_env,
        )  # fmt: skip

    # The springs' energy (eq 22's potential terms), for the watchdog and the snapshot.
    count = int(out[lo.O_CONTACTS])
    out[lo.O_V], out[lo.O_V + 1], out[lo.O_V + 2], out[lo.O_V + 3] = potential(
        e, P[lo.P_KPM : lo.P_KPM + 6], e_h, P[lo.P_KH : lo.P_KH + 6],
        P[lo.P_PEAK_H : lo.P_PEAK_H + 2], out[lo.O_EELB : lo.O_EELB + 3], K_elb, contacts[4][:count],
        walls[3][contacts[0][:count]], alpha,
    )  # fmt: skip

    # 4. The limits and the safe stop.
    enforce(out, previous, has_previous, lim, T, stop_scale, qpos, ints)
