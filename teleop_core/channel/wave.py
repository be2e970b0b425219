"""Wave variables: the channel's scheme ``schemes.WAVE`` (G. Niemeyer and J.-J. E. Slotine,
"Stable adaptive teleoperation", IEEE J. Oceanic Engineering 16(1), 1991; and
"Telemanipulation with time delays", Int. J. Robotics Research 23(9), 2004).

Each side turns its port's velocity and force into a wave, which the channel carries;
a wave carries energy one way only, so a delay (or a lost message) cannot make any.
With wave impedance b, at the master's side (its command's twist xd_m, the force F_m
it feels back, opposite the coupling's wrench on the command):

    u_m = sqrt(2b) xd_m - v_m,       F_m = b xd_m - sqrt(2b) v_m

and at the slave's, with u_s the wave received and F_s the coupling's force on its
desired pose x_sd (the wrench on the command, opposite):

    xd_sd = (sqrt(2b) u_s - F_s) / b,    v_s = u_s - sqrt(2/b) F_s.

Then ``F_m . xd_m = (u_m^2 - v_m^2) / 2`` and ``F_s . xd_sd = (u_s^2 - v_s^2) / 2``
exactly, each tick, so the energy the master's port puts in less what the slave's
takes out is the energy of the waves sent and not (yet) used: never negative. The
slave's coupling (eq 17) pulls its arm to x_sd, which integrates xd_sd, and F_s
depends on xd_sd through its damper: ``slave_velocity`` solves that (linear) loop.

**The six-vector.** The port's velocity is the command's twist [v; w] (m/s; rad/s,
the slave's base frame) and its force the wrench dual to it, [f; m] (N; N m): the
coupling's ``[F_pos; W_c^T F_rot]``, whose power against [v; w] is the spring's and
damper's. Each of the six rows is its own wave, with b (N s/m) on the three of
position and b_rot (N m s/rad) on the three of orientation; the desired orientation
q_sd integrates w_sd (``euler_parameters.turned_unchecked``).

**The impedance.** b is the coupling's own damper by default (``K_vs`` and ``K_vs_rot``):
the operator feels the master's side as that damper in free space, the slave's side
sees the same damper behind the wave, and over a one-way delay d the channel looks
like a spring of stiffness ``b / d`` in series with the coupling (and a mass ``b d``;
Niemeyer and Slotine 2004): soft at long delays, the loss of transparency the delay
study measures (``python -m teleop_core.studies.delay``).

**The drift.** x_sd integrates velocities, so it wanders from the master's pose when
the force each side feels differs (in contact, through the delay). Each tick x_sd
moves ``lambda T`` of the way to the master's pose the command carries (``drift``),
less any part of that step that would put energy into the coupling's spring: the
correction can only take energy out, so the scheme stays passive.

A wave is used once, on the tick it arrives; a tick with no new wave (a delay's
start, a lost or late message) uses a zero wave: that side then sees the damper b
alone. Holding the last wave would make its energy twice. The master's side uses the
wave that arrived by the end of the last tick (its u_m needs v_m before it sends),
one tick more of delay.
"""

from __future__ import annotations

import math

import numpy as np

from teleop_core.channel.link import (
    C_Q,
    C_U,
    C_X,
    E_M_IN,
    E_PC_S,
    E_S_OUT,
    Z_B,
    Z_DE,
    Z_E,
    Z_INIT,
    Z_LAMBDA,
    Z_Q,
    Z_QN,
    Z_VM,
    Z_X,
    Z_XN,
)
from teleop_core.compiled import jit, mv, solve3
from teleop_core.law.controller import orientation_error
from teleop_core.math.euler_parameters import rotation_between_unchecked, turned_unchecked

__all__ = [
    "drift",
    "held",
    "impedance",
    "master_port",
    "master_wave",
    "returned_wave",
    "slave_port",
    "slave_return",
    "slave_velocity",
]

# the wave impedance (b N s/m, b_rot N m s/rad): ``impedance``
Impedance = tuple[float, float]


@jit
def master_wave(
    twist: np.ndarray, v_m: np.ndarray, b: Impedance, u_m: np.ndarray, felt: np.ndarray
) -> float:
    """The master's side: the wave it sends, ``u_m`` (6,), and the coupling's wrench as
    it feels it, ``felt`` = -F_m (6,), from the command's twist and the wave ``v_m``
    received; returns the power its port puts in, ``F_m . xd_m`` (W)."""
    power = 0.0
    for i in range(6):
        r = math.sqrt(2.0 * b[i // 3])
        u_m[i] = r * twist[i] - v_m[i]
        F = b[i // 3] * twist[i] - r * v_m[i]
        felt[i] = -F
        power += F * twist[i]
    return power


@jit
def slave_velocity(
    u_s: np.ndarray,
    x_sd: np.ndarray,
    q_sd: np.ndarray,
    x_s: np.ndarray,
    q_s: np.ndarray,
    twist_s: np.ndarray,
    K_p: np.ndarray,
    K_v: np.ndarray,
    orientation: int,
    b: Impedance,
    out: np.ndarray,
) -> np.ndarray:
    """The slave's side: the desired pose's twist ``xd_sd`` (6,) into ``out``, solving
    ``b xd_sd = sqrt(2b) u_s - F_s`` with the coupling's ``F_s = A + D xd_sd`` (the
    force on x_sd: ``-K_p e - K_v twist_s``, the slave tool's twist ``J_sfr qd_s``, and
    the damper ``D``, ``W_c^T K_v W_c`` on the rotation rows)."""
    for i in range(3):
        A = -K_p[i] * (x_s[i] - x_sd[i]) - K_v[i] * twist_s[i]
        out[i] = (math.sqrt(2.0 * b[0]) * u_s[i] - A) / (b[0] + K_v[i])
    de, W_c, W_s = orientation_error(q_sd, q_s, orientation)
    M = np.empty((3, 3))
    r = math.sqrt(2.0 * b[1])
    for k in range(3):  # the rotation rows' right-hand side, into out[3:], then solved there
        out[3 + k] = (
            K_v[3 + k] * (W_s[k, 0] * twist_s[3] + W_s[k, 1] * twist_s[4] + W_s[k, 2] * twist_s[5])
            + K_p[3 + k] * de[k]
        )
    rhs = (
        r * u_s[3] + W_c[0, 0] * out[3] + W_c[1, 0] * out[4] + W_c[2, 0] * out[5],
        r * u_s[4] + W_c[0, 1] * out[3] + W_c[1, 1] * out[4] + W_c[2, 1] * out[5],
        r * u_s[5] + W_c[0, 2] * out[3] + W_c[1, 2] * out[4] + W_c[2, 2] * out[5],
    )
    for i in range(3):
        out[3 + i] = rhs[i]
        for j in range(3):
            M[i, j] = (
                (b[1] if i == j else 0.0)
                + W_c[0, i] * K_v[3] * W_c[0, j]
                + W_c[1, i] * K_v[4] * W_c[1, j]
                + W_c[2, i] * K_v[5] * W_c[2, j]
            )
    solve3(M, out[3:], out[3:])
    return out


@jit
def returned_wave(
    u_s: np.ndarray, on_command: np.ndarray, xd_sd: np.ndarray, b: Impedance, v_s: np.ndarray
) -> float:
    """The wave the slave's side sends back, ``v_s = u_s - sqrt(2/b) F_s`` (6,) with
    ``F_s = -on_command``; returns the power its port takes out, ``F_s . xd_sd`` (W)."""
    power = 0.0
    for i in range(6):
        v_s[i] = u_s[i] + math.sqrt(2.0 / b[i // 3]) * on_command[i]
        power -= on_command[i] * xd_sd[i]
    return power


@jit
def drift(
    x_sd: np.ndarray,
    q_sd: np.ndarray,
    x_c: np.ndarray,
    q_c: np.ndarray,
    e: np.ndarray,
    q_s: np.ndarray,
    K_p: np.ndarray,
    orientation: int,
    rate: float,
    step: np.ndarray,
) -> float:
    """The drift correction (see the module): ``step`` (6,), the desired pose's move
    toward the command's pose ``x_c``, ``q_c`` (``rate`` = lambda T of the way), less its
    part that would put energy into the coupling's spring (whose error is ``e``);
    returns the energy the step puts in (J, never positive)."""
    rotation_between_unchecked(q_sd, q_c, step[3:])
    # the spring's pull on x_sd is -g: moving x_sd by the step puts -g . step into it
    _, W_c, _ = orientation_error(q_sd, q_s, orientation)
    g = np.empty(6)
    for i in range(3):
        step[i] = rate * (x_c[i] - x_sd[i])
        step[3 + i] *= rate
        g[i] = K_p[i] * e[i]
        g[3 + i] = W_c[0, i] * K_p[3] * e[3] + W_c[1, i] * K_p[4] * e[4] + W_c[2, i] * K_p[5] * e[5]
    energy = 0.0
    for part in range(2):  # force, then moment: each part takes energy out, or none
        a, gg = 0.0, 0.0
        for i in range(3 * part, 3 * part + 3):
            a -= g[i] * step[i]
            gg += g[i] * g[i]
        if a > 0.0 and gg > 0.0:
            for i in range(3 * part, 3 * part + 3):
                step[i] += a / gg * g[i]
        else:
            energy += a
    return energy


@jit
def slave_port(
    received: np.ndarray,
    new: bool,
    ports: np.ndarray,
    x_s: np.ndarray,
    q_s: np.ndarray,
    J_sfr: np.ndarray,
    qd_s: np.ndarray,
    twist_s: np.ndarray,
    K_p: np.ndarray,
    K_v: np.ndarray,
    orientation: int,
    b: Impedance,
    u_s: np.ndarray,
    xd_sd: np.ndarray,
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """The slave's side before its coupling: the wave ``u_s`` used this tick (the one
    received if ``new``, else none), and the desired pose (x_sd, q_sd) and its twist
    ``xd_sd`` (``slave_velocity``; the tool's twist into ``twist_s``) the coupling pulls the
    arm to (``ports``: the channel's; x_sd starts at the first command's pose)."""
    if ports[Z_INIT] == 0.0:
        ports[Z_X : Z_X + 7] = received[C_X : C_X + 7]
    u_s[:] = 0.0
    if new:
        u_s[:] = received[C_U : C_U + 6]
    x_sd, q_sd = ports[Z_X : Z_X + 3], ports[Z_Q : Z_Q + 4]
    mv(J_sfr, qd_s, twist_s)
    slave_velocity(u_s, x_sd, q_sd, x_s, q_s, twist_s, K_p, K_v, orientation, b, xd_sd)
    return x_sd, q_sd, xd_sd


@jit
def slave_return(
    received: np.ndarray,
    ports: np.ndarray,
    u_s: np.ndarray,
    xd_sd: np.ndarray,
    e: np.ndarray,
    on_command: np.ndarray,
    q_s: np.ndarray,
    K_p: np.ndarray,
    orientation: int,
    b: Impedance,
    T: float,
    v_s: np.ndarray,
    step: np.ndarray,
) -> None:
    """The slave's side after its coupling: the wave back ``v_s``, the drift step, the next
    tick's x_sd, and the energies (J) its port and its drift correction took out this
    tick (``ports``: ``Z_XN``, ``Z_QN``, ``Z_DE``)."""
    x_sd, q_sd = ports[Z_X : Z_X + 3], ports[Z_Q : Z_Q + 4]
    corrected = drift(
        x_sd,
        q_sd,
        received[C_X : C_X + 3],
        received[C_Q : C_Q + 4],
        e,
        q_s,
        K_p,
        orientation,
        ports[Z_LAMBDA] * T,
        step,
    )
    ports[Z_DE + E_S_OUT] = T * returned_wave(u_s, on_command, xd_sd, b, v_s) + corrected
    ports[Z_DE + E_PC_S] = -corrected
    for i in range(3):
        ports[Z_XN + i] = x_sd[i] + T * xd_sd[i] + step[i]
        step[3 + i] += T * xd_sd[3 + i]
    turned_unchecked(q_sd, step[3:], ports[Z_QN : Z_QN + 4])


@jit
def impedance(ports: np.ndarray, K_v: np.ndarray) -> Impedance:
    """The wave impedance (b, b_rot): the channel's setting, or the coupling's dampers."""
    if ports[Z_B] > 0.0:
        return ports[Z_B], ports[Z_B + 1]
    return K_v[0], K_v[3]


@jit
def master_port(
    ports: np.ndarray, twist: np.ndarray, b: Impedance, T: float, u_m: np.ndarray, felt: np.ndarray
) -> None:
    """The master's side before it sends: its wave ``u_m`` and the wrench it feels
    (``master_wave``) from the wave that arrived by the last tick's end (``Z_VM``), and
    the energy (J) its port puts in this tick, into ``ports``' ``Z_DE``."""
    ports[Z_DE + E_M_IN] = T * master_wave(twist, ports[Z_VM : Z_VM + 6], b, u_m, felt)


@jit
def held(ports: np.ndarray) -> float:
    """What the channel holds (J): the energy put in at the master's port less what the
    slave's took out; never negative (see the module)."""
    return ports[Z_E + E_M_IN] - ports[Z_E + E_S_OUT]
