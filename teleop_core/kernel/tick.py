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

Across a channel with a passivity scheme (``Channel``'s ``scheme``) the sides change
what they exchange, not how the tick runs: with wave variables (``schemes.WAVE``) the master sends a wave and
feels the wave it gets back, and the slave's coupling pulls to a desired pose the waves
move (``teleop_core.channel.wave``); with TDPA (``schemes.TDPA``) each side runs the coupling to a desired
pose that follows the other's, cut by its passivity controller (``teleop_core.channel.tdpa``).

No mode takes another path: a mode is a number in the parameters (``layout.P_*``,
``parameters.pack``). The conventions are the readable modules': Euler parameters ``wxyz``,
positions in m, each arm's vectors in its base frame.
"""

from __future__ import annotations

import numpy as np

from teleop_core.channel.damping import impedance as damping_impedance
from teleop_core.channel.damping import master_port as damping_master
from teleop_core.channel.damping import slave_port as damping_slave
from teleop_core.channel.link import (
    C_E,
    C_HOLD,
    C_Q,
    C_U,
    C_V,
    C_W,
    C_X,
    COMMAND_SIZE,
    E_M_IN,
    E_S_IN,
    W_E,
    W_Q,
    W_V,
    W_X,
    WRENCH_SIZE,
    Z_E,
    Z_SCHEME,
    Z_X,
    Z_XM,
    ChannelArrays,
    arrived,
    transmit,
)
from teleop_core.channel.schemes import DAMPING, TDPA, WAVE
from teleop_core.channel.tdpa import EYE6
from teleop_core.channel.tdpa import held as tdpa_held
from teleop_core.channel.tdpa import port as tdpa_port
from teleop_core.channel.wave import held as wave_held
from teleop_core.channel.wave import impedance as wave_impedance
from teleop_core.channel.wave import master_port as wave_master
from teleop_core.channel.wave import slave_port, slave_return
from teleop_core.compiled import jit, mtv, mv
from teleop_core.kernel import layout as lo
from teleop_core.kernel.safety import enforce
from teleop_core.kernel.sensing import arm_pose, gravity, point_gradient, rotate_back, rows_in_base
from teleop_core.law.contact import ContactBuffers, ShapeArrays, WallArrays, environment
from teleop_core.law.controller import (
    hand,
    master_torque,
    null_space_projection,
    redundancy_torque,
    self_motion_damping,
    slave_coupling,
)
from teleop_core.law.fixtures import FixtureArrays, project_walls
from teleop_core.law.lyapunov import potential
from teleop_core.law.modes import ELBOW, IN_REACH, NULL_SPACE, OFF
from teleop_core.law.reach import BAND, swivel_top, within_reach
from teleop_core.math.euler_parameters import from_matrix_unchecked
from teleop_core.math.mapping import map_pose

__all__ = ["ELBOW", "IN_REACH", "NULL_SPACE", "OFF", "evaluate"]


@jit(inline=True)  # into ``run.run``'s one call of it
def evaluate(
    site_xpos: np.ndarray,
    site_xmat: np.ndarray,
    qvel: np.ndarray,
    qpos: np.ndarray,
    jac: np.ndarray,
    xaxis: np.ndarray,
    xanchor: np.ndarray,
    subtree_com: np.ndarray,
    xipos: np.ndarray,
    geom_xpos: np.ndarray,
    geom_xmat: np.ndarray,
    jac_minv: np.ndarray,
    ints: np.ndarray,
    P: np.ndarray,
    fixtures: FixtureArrays,
    faces: np.ndarray,
    held: np.ndarray,
    active: np.ndarray,
    shapes: ShapeArrays,
    walls: WallArrays,
    contacts: ContactBuffers,
    channel: ChannelArrays,
    previous: np.ndarray,
    has_previous: bool,
    lim: np.ndarray,
    T: float,
    stop_scale: float,
    out: np.ndarray,
) -> None:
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
    x_m, R_m, J_mfr = arm_pose(
        site_xpos,
        site_xmat,
        jac,
        ints[lo.I_SITE_M],
        0,
        m0,
        nm,
        P,
        lo.P_BASE_M,
        lo.P_ROT_M,
        lo.P_ALIGNED_M,
        out[lo.O_XM : lo.O_XM + 3],
    )
    q_m = from_matrix_unchecked(R_m, out[lo.O_QM : lo.O_QM + 4])
    twist_m = mv(J_mfr, qd_m, out[lo.O_TWIST_M : lo.O_TWIST_M + 6])  # [v; w], its base frame
    x_map, _, q_map, twist = map_pose(
        x_m,
        R_m,
        twist_m,
        P[lo.P_OFFSET : lo.P_OFFSET + 3],
        sR,
        R_o,
        P[lo.P_RT : lo.P_RT + 9].reshape(3, 3),
        (
            out[lo.O_XMAP : lo.O_XMAP + 3],
            out[lo.O_RMAP : lo.O_RMAP + 9].reshape(3, 3),
            out[lo.O_QMAP : lo.O_QMAP + 4],
            out[lo.O_TWIST : lo.O_TWIST + 6],
        ),
    )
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
            x_map,
            twist[:3],
            fixtures[0],
            fixtures[1],
            fixtures[2],
            fixtures[3],
            fixtures[4],
            fixtures[5],
            alpha,
            faces,
            held,
            active,
            (command[C_X : C_X + 3], G, fix_force),
        )
        command[C_Q : C_Q + 4] = q_map
        for i in range(3):  # [G v; w]: the command's velocity, out of the walls as its point
            command[C_W + i] = twist[3 + i]
            for k in range(3):
                command[C_V + i] += G[i, k] * twist[k]
    ports = channel[10]  # the channel's scheme's (``schemes``)
    scheme = ports[Z_SCHEME]
    wave, tdpa, damped = scheme == WAVE, scheme == TDPA, scheme == DAMPING
    K_p, K_v, orientation = (
        P[lo.P_KP : lo.P_KP + 6],
        P[lo.P_KV : lo.P_KV + 6],
        int(P[lo.P_ORIENTATION]),
    )
    b = damping_impedance(ports, channel[7], K_p, T) if damped else wave_impedance(ports, K_v)
    felt = out[lo.O_FELT : lo.O_FELT + 6]  # the wrench the master's side feels, if a scheme's
    if wave:  # the master's wave, from the wave it has received
        wave_master(ports, command[C_V : C_V + 6], b, T, command[C_U : C_U + 6], felt)
    elif tdpa:  # the energy the master's port has put in, for the slave's observer
        command[C_E] = ports[Z_E + E_M_IN]
    received = transmit(channel, 0, command)

    # 2. The slave's side, from the command received.
    x_s, R_s, J_sfr = arm_pose(
        site_xpos,
        site_xmat,
        jac,
        ints[lo.I_SITE_S],
        6,
        s0,
        ns,
        P,
        lo.P_BASE_S,
        lo.P_ROT_S,
        lo.P_ALIGNED_S,
        out[lo.O_XS : lo.O_XS + 3],
    )
    q_s = from_matrix_unchecked(R_s, out[lo.O_QS : lo.O_QS + 4])
    coupling = (
        out[lo.O_E : lo.O_E + 6],
        out[lo.O_EDOT : lo.O_EDOT + 6],
        out[lo.O_F : lo.O_F + 6],
        out[lo.O_TAU_C : lo.O_TAU_C + ns],
        out[lo.O_WRENCH : lo.O_WRENCH + 6],
    )
    x_c, q_c, xd_c = received[C_X : C_X + 3], received[C_Q : C_Q + 4], received[C_V : C_V + 6]
    u_s = out[lo.O_WAVE_U : lo.O_WAVE_U + 6]
    if tdpa:  # the coupling to a desired pose that follows the command, and the PC
        tdpa_port(
            ports,
            Z_X,
            received[C_X : C_X + 7],
            xd_c,
            received[C_E],
            x_s,
            q_s,
            J_sfr,
            qd_s,
            out[lo.O_TWIST_S : lo.O_TWIST_S + 6],
            K_p,
            K_v,
            orientation,
            E_S_IN,
            T,
            coupling,
            out[lo.O_STEP : lo.O_STEP + 6],
        )
    else:
        if wave:  # the coupling to x_sd, which the wave received moves
            x_c, q_c, xd_c = slave_port(
                received,
                arrived(channel, 0),
                ports,
                x_s,
                q_s,
                J_sfr,
                qd_s,
                out[lo.O_TWIST_S : lo.O_TWIST_S + 6],
                K_p,
                K_v,
                orientation,
                b,
                u_s,
                out[lo.O_XDSD : lo.O_XDSD + 6],
            )
        slave_coupling(
            x_c, q_c, xd_c[:3], xd_c[3:], x_s, q_s, J_sfr, qd_s, K_p, K_v, orientation, coupling
        )
        if damped:  # the slave's damper on its tool's twist, added to the coupling's torque
            twist_s = mv(J_sfr, qd_s, out[lo.O_TWIST_S : lo.O_TWIST_S + 6])
            damping_slave(ports, J_sfr, twist_s, b, T, coupling[3])
    e, tau_coupling, on_command = coupling[0], coupling[3], coupling[4]
    elbow = out[lo.O_XELB : lo.O_XELB + 3]
    for i in range(3):
        elbow[i] = site_xpos[ints[lo.I_SITE_E], i] - P[lo.P_BASE_S + i]
    J_elb = jac[12:15, s0 : s0 + ns].copy()
    if P[lo.P_ALIGNED_S] == 0.0:
        elbow[:] = mtv(P[lo.P_ROT_S : lo.P_ROT_S + 9].reshape(3, 3), elbow)
        J_elb = rotate_back(P[lo.P_ROT_S : lo.P_ROT_S + 9].reshape(3, 3), J_elb)
    J_elb[:, ints[lo.I_N_ELB] :] = 0.0
    elbow_des = P[lo.P_ELB_DES : lo.P_ELB_DES + 3]
    K_elb = P[lo.P_KELB : lo.P_KELB + 3]
    goal = out[lo.O_EELB : lo.O_EELB + 3]  # eq 15's target (held within reach in that mode),
    goal[:] = elbow_des  # then, in 3., the elbow's error from it
    tau_null = out[lo.O_TAU_NS : lo.O_TAU_NS + ns]
    tau_s = out[lo.O_TAU_S : lo.O_TAU_S + ns]  # the slave's torque (eq 17), eq 15's part first
    if int(P[lo.P_REDUNDANCY]) == NULL_SPACE:
        J_Minv = rows_in_base(jac_minv, s0, ns, P, lo.P_ROT_S, lo.P_ALIGNED_S)  # J_sfr M^-1
        tau_null[:] = null_space_projection(mtv(J_elb, K_elb * (elbow_des - elbow)), J_sfr, J_Minv)
        for j in range(ns):
            tau_s[j] = tau_null[j] - P[lo.P_KDAMP] * qd_s[j]
    elif int(P[lo.P_REDUNDANCY]) == IN_REACH:  # eq 15, its height target held within reach
        tau_null[:] = 0.0
        eq15_in_reach(
            site_xpos,
            xaxis,
            xanchor,
            ints,
            P,
            J_elb,
            goal,
            elbow,
            K_elb,
            qd_s,
            tau_s,
            out[lo.O_REACH : lo.O_REACH + 9].reshape(3, 3),
        )
    else:  # eq 15 (K_elb is zero when the redundancy is off)
        tau_null[:] = 0.0
        redundancy_torque(J_elb, goal, elbow, K_elb, P[lo.P_KDAMP], qd_s, tau_s)
    grav_s = gravity(
        xaxis,
        xanchor,
        subtree_com,
        xipos,
        ints,
        lo.I_JOINTS_S,
        lo.I_BODIES_S,
        ns,
        P,
        lo.P_GRAVITY_S,
        lo.P_MASS_S,
        lo.P_WEIGHT_S,
        out[lo.O_GRAV_S : lo.O_GRAV_S + ns],
    )
    for j in range(ns):  # plus gravity (eqs 13-14) and the coupling
        tau_s[j] = grav_s[j] + tau_s[j] + tau_coupling[j]
    message = out[lo.O_WRENCH : lo.O_WRENCH + WRENCH_SIZE]  # on_command, and the tool
    message[W_X : W_X + 3], message[W_Q : W_Q + 4] = x_s, q_s
    if wave:  # the slave's wave back, the drift correction, and the next x_sd
        slave_return(
            received,
            ports,
            u_s,
            xd_c,
            e,
            on_command,
            q_s,
            K_p,
            orientation,
            b,
            T,
            message[W_V : W_V + 6],
            out[lo.O_STEP : lo.O_STEP + 6],
        )
    elif tdpa:  # the slave's tool's twist and the energy into its port, for the master's side
        message[W_V : W_V + 6] = out[lo.O_TWIST_S : lo.O_TWIST_S + 6]
        message[W_E] = ports[Z_E + E_S_IN]
    wrench = transmit(channel, 1, message)
    out[lo.O_XSEEN : lo.O_XSEEN + 3] = wrench[W_X : W_X + 3]  # the slave as the master's
    out[lo.O_QSEEN : lo.O_QSEEN + 4] = wrench[W_Q : W_Q + 4]  # side knows it, delayed

    # 3. The master's side, from the wrench received; and the operator's hand.
    if tdpa:  # the master's side's coupling to the slave's tool received, and its PC
        m = lo.O_MASTER_SIDE
        tdpa_port(
            ports,
            Z_XM,
            wrench[W_X : W_X + 7],
            wrench[W_V : W_V + 6],
            wrench[W_E],
            command[C_X : C_X + 3],
            command[C_Q : C_Q + 4],
            EYE6,
            command[C_V : C_V + 6],
            out[m : m + 6],
            K_p,
            K_v,
            orientation,
            E_M_IN,
            T,
            (
                out[m + 6 : m + 12],
                out[m + 12 : m + 18],
                out[m + 18 : m + 24],
                felt,
                out[m + 24 : m + 30],
            ),
            out[m + 30 : m + 36],
        )
    elif damped:  # the wrench received less the master's side's damper on the command
        damping_master(ports, wrench[:6], command[C_V : C_V + 6], b, T, felt)
    elif not wave:
        felt = wrench[:6]
    tau_law_m, _, _ = master_torque(
        felt,
        G,
        fix_force,
        alpha,
        sR,
        R_o,
        J_mfr,
        hold,
        (
            out[lo.O_TAU_M : lo.O_TAU_M + nm],
            out[lo.O_REFL : lo.O_REFL + 6],
            out[lo.O_ART : lo.O_ART + 6],
        ),
    )
    if nm > 6:  # a redundant master: its self-motion damped, its tool left to the hand
        tau_law_m += self_motion_damping(J_mfr, qd_m, P[lo.P_KDAMP_M])
    grav_m = gravity(
        xaxis,
        xanchor,
        subtree_com,
        xipos,
        ints,
        lo.I_JOINTS_M,
        lo.I_BODIES_M,
        nm,
        P,
        lo.P_GRAVITY_M,
        lo.P_MASS_M,
        lo.P_WEIGHT_M,
        out[lo.O_GRAV_M : lo.O_GRAV_M + nm],
    )
    F_hand, e_h, hand_held = hand(
        P[lo.P_XDES : lo.P_XDES + 3],
        P[lo.P_QDES : lo.P_QDES + 4],
        x_m,
        q_m,
        twist_m,
        P[lo.P_KH : lo.P_KH + 6],
        P[lo.P_BH : lo.P_BH + 6],
        P[lo.P_PEAK_H : lo.P_PEAK_H + 2],
        (out[lo.O_FH : lo.O_FH + 6], out[lo.O_EH : lo.O_EH + 6]),
    )

    for j in range(nm):  # the master's torque, and the hand's on it (J_mfr^T F_hand)
        out[lo.O_TAU_M + j] = tau_law_m[j] + grav_m[j]
        out[lo.O_TAU_H + j] = 0.0
        for i in range(6):
            out[lo.O_TAU_H + j] += J_mfr[i, j] * F_hand[i]
    for i in range(3):  # the elbow's error, from the target in force (L's elbow term)
        goal[i] -= elbow[i]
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
            geom_xpos,
            geom_xmat,
            shapes[0],
            shapes[1],
            shapes[2],
            shapes[3],
            xaxis,
            xanchor,
            ints[lo.I_JOINTS_S : lo.I_JOINTS_S + ns],
            qd_s,
            walls[0],
            walls[1],
            walls[2],
            walls[3],
            walls[4],
            walls[5],
            contacts[0],
            contacts[1],
            contacts[2],
            contacts[3],
            contacts[4],
            tau_env,
        )

    # The springs' energy (eq 22's potential terms), for the watchdog and the snapshot.
    count = int(out[lo.O_CONTACTS])
    out[lo.O_V], out[lo.O_V + 1], out[lo.O_V + 2], out[lo.O_V + 3] = potential(
        e,
        P[lo.P_KPM : lo.P_KPM + 6],
        e_h,
        P[lo.P_KH : lo.P_KH + 6],
        P[lo.P_PEAK_H : lo.P_PEAK_H + 2],
        out[lo.O_EELB : lo.O_EELB + 3],
        K_elb,
        contacts[4][:count],
        walls[3][contacts[0][:count]],
        alpha,
    )
    out[lo.O_CH_ENERGY] = 0.0  # what the channel's network holds, weighted by alpha
    if wave:
        out[lo.O_CH_ENERGY] = alpha * wave_held(ports)
    elif tdpa:  # the couplings are inside TDPA's network: its energy stands for their springs'
        out[lo.O_CH_ENERGY] = alpha * tdpa_held(ports) - out[lo.O_V]

    # 4. The limits and the safe stop.
    enforce(out, previous, has_previous, lim, T, stop_scale, qpos, ints)


@jit
def eq15_in_reach(
    site_xpos: np.ndarray,
    xaxis: np.ndarray,
    xanchor: np.ndarray,
    ints: np.ndarray,
    P: np.ndarray,
    J_elb: np.ndarray,
    goal: np.ndarray,
    elbow: np.ndarray,
    K_elb: np.ndarray,
    qd_s: np.ndarray,
    tau: np.ndarray,
    grads: np.ndarray,
) -> None:
    """The in-reach mode (``law.modes.IN_REACH``, ``teleop_core.law.reach``): eq 15 into ``tau`` with the
    height of its target ``goal`` (3,), base frame, held within the top of the elbow's
    swivel circle (``goal[2] = h*``, written), plus the torque that the moving top adds,
    so that the two are the exact gradient of ``1/2 k (h - h*)^2``:
    ``-k (h* - h) dh*/dtop grad top``, ``grad top`` through the three points' Jacobians
    (``grads`` (3, 3) holds the top's with respect to the points, then scaled)."""
    R_b = P[lo.P_ROT_S : lo.P_ROT_S + 9].reshape(3, 3)
    up, base = R_b[:, 2], P[lo.P_BASE_S : lo.P_BASE_S + 3]  # the base's z axis, in the world
    points = (ints[lo.I_SITE_SH], ints[lo.I_SITE_E], ints[lo.I_SITE_WR])
    top = swivel_top(
        site_xpos[points[0]], site_xpos[points[1]], site_xpos[points[2]], up, grads
    ) - (up[0] * base[0] + up[1] * base[1] + up[2] * base[2])
    goal[2], slope = within_reach(goal[2], top, BAND)
    redundancy_torque(J_elb, goal, elbow, K_elb, P[lo.P_KDAMP], qd_s, tau)
    if slope > 0.0:
        grads *= -K_elb[2] * (goal[2] - elbow[2]) * slope
        ns, joints = ints[lo.I_N_S], ints[lo.I_JOINTS_S :]
        moving = (ints[lo.I_N_SH], ints[lo.I_N_ELB], ints[lo.I_N_WR])
        for i in range(3):
            point_gradient(
                xaxis, xanchor, joints[:ns], moving[i], site_xpos[points[i]], grads[i], tau
            )
