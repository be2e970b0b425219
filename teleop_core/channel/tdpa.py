"""The time-domain passivity approach: the channel's scheme ``schemes.TDPA``.

Sources: B. Hannaford and J.-H. Ryu, "Time-domain passivity control of haptic
interfaces", IEEE Trans. Robotics and Automation 18(1), 2002; J.-H. Ryu, D.-S. Kwon and
B. Hannaford, "Stable teleoperation with time-domain passivity control", IEEE Trans.
Robotics and Automation 20(2), 2004; J. Artigas, J.-H. Ryu and C. Preusche, "Time domain
passivity control for position-position teleoperation architectures", Presence 19(5),
2010; for the drift, V. Chawda and M. K. O'Malley, "Position synchronization in
bilateral teleoperation under time-varying communication delays", IEEE/ASME Trans.
Mechatronics 20(1), 2015.

**The network.** Both sides run the coupling (eq 17) against the other's pose across
the channel: the slave's side pulls its arm to a desired pose that follows the
command it received, and the master's side pulls the command's point (the mapped
master) to a desired pose that follows the slave's tool it received, so at no delay
the master feels the paper's wrench. The couplings and the channel are one two-port
network between the two arms; each side measures its arm's port:

    P = tau . qd                      the network's power into the arm (W)
    E_out(k) = T sum max(P, 0),       E_in(k) = T sum max(-P, 0)

and sends its E_in with its message. A passive network never gives out more than it
was given, so each side keeps its observer

    W_s(k) = E_in_m(k - d) - E_out_s(k) >= 0,   W_m(k) = E_in_s(k - d) - E_out_m(k) >= 0

with its passivity controller (PC): when this tick's P T would take W below zero,
a damper ``-mu J^T J qd`` on the arm's twist takes out just the excess,

    mu = (P - W / T) / |J qd|^2,

so the torque is never more than the coupling's own along the motion (a PC that adds
a damper to the arm instead needs torques without bound as qd goes to zero). The
energy it takes out, ``mu |J qd|^2 T``, is the controller's dissipation (``E_PC_*``).

**Position-based.** The cut is kept: the desired pose moves by ``mu K_p^-1 J qd``
against the motion, so that the spring pulls less next tick too (``shift``) rather
than springing back. What the PCs cut is the drift between the two sides' poses;
each desired pose follows the twist it receives and moves ``lambda T`` of the way to
the pose it receives each tick (the drift compensation): the PC cuts that too when
there is no energy for it, so the drift closes as fast as energy arrives, and no
faster.

Lost and late messages hold the last energy received, which only delays the energy's
arrival: the observers stay conservative.
"""

from __future__ import annotations

import numpy as np

from teleop_core.channel.link import (
    E_M_IN,
    E_M_OUT,
    E_PC_M,
    E_PC_S,
    E_S_IN,
    E_S_OUT,
    E_SIZE,
    Z_DE,
    Z_E,
    Z_INIT,
    Z_LAMBDA,
)
from teleop_core.compiled import jit, mv, solve3
from teleop_core.law.controller import CouplingParts, orientation_error, slave_coupling
from teleop_core.math.euler_parameters import rotation_between_unchecked, turned_unchecked

__all__ = ["EYE6", "cut", "follow", "held", "port", "shift"]

EYE6 = np.eye(6)  # the master's side's "Jacobian": its port is the command's twist itself


@jit
def cut(
    tau: np.ndarray, qd: np.ndarray, twist: np.ndarray, W: float, T: float, J: np.ndarray
) -> tuple[float, float, float, float]:
    """The PC on one arm's port (see the module): ``tau`` (n,), the network's torque on the
    arm, cut in place so that its energy this tick, ``tau . qd T``, leaves the observer
    ``W`` (J) at zero or above; ``twist`` = ``J qd`` (6,). Returns ``(mu, energy out,
    energy in, dissipated)``: the damper on the twist (N s/m on its rows of position,
    N m s/rad on those of orientation) and the energies of this tick (J)."""
    P = 0.0
    for j in range(qd.shape[0]):
        P += tau[j] * qd[j]
    twist2 = 0.0
    for i in range(6):
        twist2 += twist[i] * twist[i]
    mu = 0.0
    allowed = max(W, 0.0) / T
    if P > allowed and twist2 > 0.0:
        mu = (P - allowed) / twist2
        for j in range(qd.shape[0]):
            s = 0.0
            for i in range(6):
                s += J[i, j] * twist[i]
            tau[j] -= mu * s
        P = 0.0
        for j in range(qd.shape[0]):
            P += tau[j] * qd[j]
    return mu, T * max(P, 0.0), T * max(-P, 0.0), mu * twist2 * T


@jit
def shift(
    q_ref: np.ndarray,
    q_arm: np.ndarray,
    mu: float,
    twist: np.ndarray,
    K_p: np.ndarray,
    orientation: int,
    step: np.ndarray,
) -> np.ndarray:
    """The PC's cut kept in the desired pose (see the module): added into ``step`` (6,),
    the desired pose's move that changes the spring's wrench on the arm by ``-mu twist``:
    ``-mu twist / K_p`` in position, ``-mu (W_s^T K W_c)^-1 w`` in orientation (to first
    order: W moves with the pose too). Only the cut of this tick must be exact (``cut``
    applies it to the torque); the shift only keeps it."""
    if mu == 0.0:
        return step
    for i in range(3):
        step[i] -= mu * twist[i] / K_p[i]
    _, W_c, W_s = orientation_error(q_ref, q_arm, orientation)
    M = np.empty((3, 3))
    for i in range(3):
        for j in range(3):
            M[i, j] = (
                W_s[0, i] * K_p[3] * W_c[0, j]
                + W_s[1, i] * K_p[4] * W_c[1, j]
                + W_s[2, i] * K_p[5] * W_c[2, j]
            )
    w = (-mu * twist[3], -mu * twist[4], -mu * twist[5])
    turn = solve3(M, w, np.empty(3))
    for i in range(3):
        step[3 + i] += turn[i]
    return step


@jit
def follow(
    x_ref: np.ndarray,
    q_ref: np.ndarray,
    x_recv: np.ndarray,
    q_recv: np.ndarray,
    twist_recv: np.ndarray,
    rate: float,
    T: float,
    step: np.ndarray,
) -> np.ndarray:
    """The desired pose's move this tick before the PC's (see the module), into ``step``
    (6,): the twist received over T, and ``rate`` (lambda T) of the way to the pose
    received."""
    rotation_between_unchecked(q_ref, q_recv, step[3:])
    for i in range(3):
        step[i] = T * twist_recv[i] + rate * (x_recv[i] - x_ref[i])
        step[3 + i] = T * twist_recv[3 + i] + rate * step[3 + i]
    return step


@jit
def port(
    ports: np.ndarray,
    at: int,
    pose_recv: np.ndarray,
    twist_recv: np.ndarray,
    energy_recv: float,
    x_arm: np.ndarray,
    q_arm: np.ndarray,
    J: np.ndarray,
    qd: np.ndarray,
    twist: np.ndarray,
    K_p: np.ndarray,
    K_v: np.ndarray,
    orientation: int,
    energy_at: int,
    T: float,
    parts: CouplingParts,
    step: np.ndarray,
) -> np.ndarray:
    """One side's coupling and PC (see the module), the slave's or the master's.

    The coupling (eq 17, ``controller.slave_coupling``, its results into ``parts``) pulls
    the arm (its pose ``x_arm``, ``q_arm``, Jacobian ``J`` (6, n) and joint speeds ``qd``;
    its twist into ``twist``; ``step`` (6,) its scratch) to the desired pose
    ``ports[at : at + 7]`` (m; wxyz), at the twist received; the PC cuts it against the
    other side's E_in received, less this side's E_out. ``energy_at``: this side's ``E_*_IN`` (its ``E_*_OUT`` follows it).
    Writes this tick's energies and the next desired pose into ``ports`` (``Z_DE``; ``at
    + 7``); the desired pose starts at the first pose received. Returns the cut torque.
    """
    if ports[Z_INIT] == 0.0:
        ports[at : at + 7] = pose_recv
    ref, next_ref = ports[at : at + 7], ports[at + 7 : at + 14]
    mv(J, qd, twist)
    tau = slave_coupling(
        ref[:3],
        ref[3:],
        twist_recv[:3],
        twist_recv[3:],
        x_arm,
        q_arm,
        J,
        qd,
        K_p,
        K_v,
        orientation,
        parts,
    )[3]
    mu, e_out, e_in, dissipated = cut(
        tau, qd, twist, energy_recv - ports[Z_E + energy_at + 1], T, J
    )
    ports[Z_DE + energy_at], ports[Z_DE + energy_at + 1] = e_in, e_out
    ports[Z_DE + (E_PC_M if energy_at == E_M_IN else E_PC_S)] = dissipated
    follow(ref[:3], ref[3:], pose_recv[:3], pose_recv[3:], twist_recv, ports[Z_LAMBDA] * T, T, step)
    shift(ref[3:], q_arm, mu, twist, K_p, orientation, step)
    for i in range(3):
        next_ref[i] = ref[i] + step[i]
    turned_unchecked(ref[3:], step[3:], next_ref[3:])
    return tau


@jit
def held(ports: np.ndarray) -> float:
    """What the network holds (J, in the slave's workspace), as its observers measure
    it: the energy put in at both ports less what they gave out. It holds the couplings'
    springs, and what the controllers dissipated."""
    E = ports[Z_E : Z_E + E_SIZE]
    return E[E_M_IN] + E[E_S_IN] - E[E_M_OUT] - E[E_S_OUT]
