"""The bilateral stiffness controllers, the redundancy torque and the hand (Jansen et al. 1990).

Pure numpy. Every pose here is already in the slave's base frame: the master's tool
pose and Jacobian have been through ``WorkspaceMapping`` (DESIGN.md section 2).

    e     = [x_s - x_m; de]                                 eqs 11-12, 16-17
    e_dot = J_s qd_s - J_m qd_m,  J = blockdiag(I3, W) J_fr    eqs 20-21
    tau_m =  alpha J_m^T (K_ps e + K_vs e_dot)                eq 16, K_pm = alpha K_ps
    tau_s = -J_s^T (K_ps e + K_vs e_dot) + tau_s_grav + tau_red   eq 17
    tau_red = J_red^T K_pselb (x_elb_des - x_elb) - k_damp qd_s   eq 15

Both controller torques are the exact gradient of the coupling potential
``1/2 e^T K_pm e`` (the slave's scaled by 1/alpha) plus damping on ``e_dot``.
``W`` takes the sign of the reported ``de``: flipping both leaves every torque
unchanged (DESIGN.md, eq 21).
"""

from __future__ import annotations

from typing import NamedTuple

import numpy as np

from teleop_core import euler_parameters as ep

__all__ = ["Coupling", "coupling", "hand_wrench", "redundancy_torque"]


class Coupling(NamedTuple):
    error: np.ndarray  # (6,) e = [x_s - x_m' (m); de]
    error_rate: np.ndarray  # (6,) e_dot (m/s; 1/s)
    wrench: np.ndarray  # (6,) K_ps e + K_vs e_dot, task coordinates (N; N m)
    tau_master: np.ndarray  # (n_m,) N m, eq 16
    tau_slave: np.ndarray  # (n_s,) N m, eq 17 without gravity and redundancy terms
    W: np.ndarray  # (3, 3) eq 21


def error_and_W(q_m, q_s) -> tuple[np.ndarray, np.ndarray]:
    """The orientation error ``(de4, de)`` (eqs 11-12, short way round) and its W (eq 21)."""
    de = ep.relative(q_m, q_s)
    W = ep.w_matrix(q_m, q_s)
    # relative() flips to de4 >= 0; flip W with it so d(de)/dt = W (w_s - w_m) still holds.
    eM4, eS4 = q_m[0], q_s[0]
    if eM4 * eS4 + np.dot(q_m[1:], q_s[1:]) < 0.0:
        W = -W
    return de, W


def coupling(x_m, q_m, J_mfr, qd_m, x_s, q_s, J_sfr, qd_s, K_p, K_v, alpha: float) -> Coupling:
    """Master and slave stiffness-control torques (eqs 16-17, 20-21).

    ``x_m`` (3,) m, ``q_m`` (4,) wxyz, ``J_mfr`` (6, n_m): the master's mapped tool pose
    and force-reflecting Jacobian; likewise the slave's. ``K_p``, ``K_v``: (6,) slave
    gains (N/m, N m; N s/m, N m s); the master's are ``alpha`` times these.
    """
    de, W = error_and_W(q_m, q_s)
    e = np.concatenate((x_s - x_m, de[1:]))
    J_m = np.vstack((J_mfr[:3], W @ J_mfr[3:]))
    J_s = np.vstack((J_sfr[:3], W @ J_sfr[3:]))
    e_dot = J_s @ qd_s - J_m @ qd_m
    F = K_p * e + K_v * e_dot
    return Coupling(e, e_dot, F, alpha * (J_m.T @ F), -(J_s.T @ F), W)


def redundancy_torque(J_elb, x_elb_des, x_elb, K_pselb, k_damp: float, qd_s) -> np.ndarray:
    """Eq 15: ``J_red^T K_pselb (x_elb_des - x_elb) - k_damp qd_s``.

    ``J_elb`` (3, n) the elbow point's position Jacobian (the paper's ``J_red``
    without its zero rows), ``K_pselb`` (3,) N/m the diagonal of a positive
    semi-definite stiffness, ``k_damp`` N m s/rad. Returns (n,) N m.
    """
    return J_elb.T @ (np.asarray(K_pselb) * (x_elb_des - x_elb)) - k_damp * qd_s


def hand_wrench(x_des, q_des, x_m, q_m, twist_m, K, B) -> tuple[np.ndarray, np.ndarray]:
    """The operator's hand as a spring/dashpot on the master tool (eq 24).

    Returns the wrench the hand applies to the master at its tool, in the master's
    base frame, ``[K (x_des - x_m) - B v; W_h^T K_rot de_h - B_rot omega]``, and the hand
    error ``e_h = [x_des - x_m; de_h]`` with ``de_h`` the Euler-parameter error of the
    target relative to the master (eq 11). The moment is the exact gradient of
    ``1/2 K_rot |de_h|^2``. ``twist_m`` (6,) is the tool's ``[v; omega]``; ``K``, ``B`` (6,).
    The master feels it through ``J_mfr^T`` (eq 23).
    """
    de, W = error_and_W(q_m, q_des)
    e_h = np.concatenate((x_des - x_m, de[1:]))
    spring = K * e_h
    wrench = np.concatenate((spring[:3], W.T @ spring[3:])) - B * twist_m
    return wrench, e_h
