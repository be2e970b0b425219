"""An independent reference of one tick's control law, for the tests: plain numpy, written
from the equations (Jansen et al. 1990 and docs/design.md), sharing no code with the package.

Where the package writes W of eq 21 as ``1/2 [eS eM^T + (eS4 I - skew(eS)) (eM4 I -
skew(eM))]``, this uses the other form of docs/design.md, ``1/2 (de4 I - skew(de)) R_M^T``;
the error de is taken from the rotation matrices ``R_M^T R_S`` rather than from eq 11.
"""

from __future__ import annotations

import numpy as np


def skew(v):
    return np.array([[0.0, -v[2], v[1]], [v[2], 0.0, -v[0]], [-v[1], v[0], 0.0]])


def matrix(q):
    w, v = q[0], np.asarray(q[1:])
    return (w * w - v @ v) * np.eye(3) + 2.0 * np.outer(v, v) + 2.0 * w * skew(v)


def quaternion(R):
    """wxyz with w >= 0, from the axis and angle of R."""
    angle = np.arccos(np.clip((np.trace(R) - 1.0) / 2.0, -1.0, 1.0))
    if angle < 1e-9:
        return np.array([1.0, 0.0, 0.0, 0.0])
    if np.pi - angle < 1e-6:  # half a turn: the axis from R + I
        axis = np.linalg.eigh(R + np.eye(3))[1][:, -1]
    else:
        axis = np.array([R[2, 1] - R[1, 2], R[0, 2] - R[2, 0], R[1, 0] - R[0, 1]])
        axis /= np.linalg.norm(axis)
    return np.concatenate(([np.cos(angle / 2)], np.sin(angle / 2) * axis))


def error_and_W(q_m, q_s):
    """de (3,) of eqs 11-12, short way round, and W with the matching sign."""
    d = quaternion(matrix(q_m).T @ matrix(q_s))  # e4 >= 0: the short way
    return d[1:], 0.5 * (d[0] * np.eye(3) - skew(d[1:])) @ matrix(q_m).T


def euler_angles(R):
    return np.array(
        [
            np.arctan2(R[1, 0], R[0, 0]),
            -np.arcsin(np.clip(R[2, 0], -1, 1)),
            np.arctan2(R[2, 1], R[2, 2]),
        ]
    )


def rate_inverse(phi, cos_min=0.02):
    """E(phi)^-1 for ZYX angles, |cos pitch| held at cos_min or more."""
    yaw, pitch = phi[0], phi[1]
    E = np.array(
        [
            [0.0, -np.sin(yaw), np.cos(yaw) * np.cos(pitch)],
            [0.0, np.cos(yaw), np.sin(yaw) * np.cos(pitch)],
            [1.0, 0.0, -np.sin(pitch)],
        ]
    )
    if abs(np.cos(pitch)) < cos_min:
        c = np.copysign(cos_min, np.cos(pitch))
        E[0, 2], E[1, 2] = np.cos(yaw) * c, np.sin(yaw) * c
    return np.linalg.inv(E)


def held(f, peak):
    n = np.linalg.norm(f)
    return (f, False) if n <= peak else (f * peak / n, True)


def share(spring, damper, peak):
    """The largest c in [0, 1] with |spring + c damper| <= peak, by bisection."""
    if np.linalg.norm(spring + damper) <= peak or not np.any(damper):
        return 1.0
    lo, hi = 0.0, 1.0
    for _ in range(200):
        mid = 0.5 * (lo + hi)
        lo, hi = (mid, hi) if np.linalg.norm(spring + mid * damper) <= peak else (lo, mid)
    return lo


def law(
    x_c,
    q_c,
    J_c,
    G,
    hold,
    fix_force,
    qd_m,
    x_s,
    q_s,
    J_s,
    qd_s,
    K_p,
    K_v,
    alpha,
    x_m,
    q_m,
    J_mfr,
    x_des,
    q_des,
    K_h,
    B_h,
    peak_h,
    J_elb,
    x_elb,
    x_elb_des,
    K_elb,
    k_damp,
    grav_m,
    grav_s,
    sR,
    R_o,
    orientation="euler_parameters",
):
    """One tick's law: the command (mapped pose ``x_c, q_c``, its Jacobian ``J_c``, moved
    out of artificial walls by ``G`` with their force ``fix_force``, or held), both arms,
    the hand, the elbow (eq 15) and gravity. Returns tau_master, tau_slave, tau_hand, e,
    e_dot, F_hand, e_h, reflected, artificial, whether the hand's bound acted."""
    J_c = np.zeros_like(J_c) if hold else J_c
    if orientation == "euler_parameters":
        de, W = error_and_W(q_c, q_s)
        W_c = W_s = W
        K_p, K_v = np.asarray(K_p), np.asarray(K_v)
    else:
        phi_c, phi_s = euler_angles(matrix(q_c)), euler_angles(matrix(q_s))
        de = (phi_s - phi_c + np.pi) % (2 * np.pi) - np.pi
        W_c, W_s = rate_inverse(phi_c), rate_inverse(phi_s)
        quarter = np.r_[1, 1, 1, 0.25, 0.25, 0.25]
        K_p, K_v = np.asarray(K_p) * quarter, np.asarray(K_v) * quarter
    e = np.concatenate((x_s - x_c, de))
    Jm = np.vstack((G @ J_c[:3], W_c @ J_c[3:]))
    Js = np.vstack((J_s[:3], W_s @ J_s[3:]))
    e_dot = Js @ qd_s - Jm @ qd_m
    F = K_p * e + K_v * e_dot
    on_master = np.zeros(6)
    if not hold:
        on_master = alpha * np.concatenate((G.T @ F[:3], W_c.T @ F[3:]))
        on_master[:3] += fix_force
    reflected = np.concatenate((sR.T @ on_master[:3], R_o.T @ on_master[3:]))
    artificial = np.zeros(6)
    if not hold:
        artificial[:3] = sR.T @ fix_force
    tau_master = J_mfr.T @ reflected + grav_m
    tau_slave = -Js.T @ F + grav_s + J_elb.T @ (K_elb * (x_elb_des - x_elb)) - k_damp * qd_s
    de_h, W_h = error_and_W(q_m, q_des)
    e_h = np.concatenate((x_des - x_m, de_h))
    force, held_f = held(K_h[:3] * e_h[:3], peak_h[0])
    spring_rot, held_m = held(K_h[3:] * e_h[3:], 2.0 * peak_h[1])
    moment = W_h.T @ spring_rot
    damper = -B_h * (J_mfr @ qd_m)
    c_f, c_m = share(force, damper[:3], peak_h[0]), share(moment, damper[3:], peak_h[1])
    F_hand = np.concatenate((force + c_f * damper[:3], moment + c_m * damper[3:]))
    limited = held_f or held_m or c_f < 1.0 or c_m < 1.0
    return (
        tau_master,
        tau_slave,
        J_mfr.T @ F_hand,
        e,
        e_dot,
        F_hand,
        e_h,
        reflected,
        artificial,
        limited,
    )


def null_space(tau0, J, M):
    """Khatib's dynamically consistent projection, by the pseudoinverse of the weighted J."""
    Minv = np.linalg.inv(M)
    J_bar = Minv @ J.T @ np.linalg.pinv(J @ Minv @ J.T)
    return (np.eye(M.shape[0]) - J.T @ J_bar.T) @ tau0
