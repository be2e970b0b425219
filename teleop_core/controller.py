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

from teleop_core import euler_angles as ea
from teleop_core import euler_parameters as ep

__all__ = [
    "Coupling",
    "coupling",
    "coupling_euler_angles",
    "damper_share",
    "hand_energy",
    "hand_wrench",
    "held_spring",
    "null_space_torque",
    "redundancy_torque",
    "spring_energy",
]


class Coupling(NamedTuple):
    error: np.ndarray  # (6,) e = [x_s - x_m' (m); de]
    error_rate: np.ndarray  # (6,) e_dot (m/s; 1/s)
    wrench: np.ndarray  # (6,) K_ps e + K_vs e_dot, task coordinates (N; N m)
    tau_master: np.ndarray  # (n_m,) N m, eq 16
    tau_slave: np.ndarray  # (n_s,) N m, eq 17 without gravity and redundancy terms
    W: np.ndarray  # (3, 3) eq 21
    master_wrench: np.ndarray  # (6,) the wrench tau_master exerts at the master's tool point


def error_and_W(q_m, q_s) -> tuple[np.ndarray, np.ndarray]:
    """The orientation error ``(de4, de)`` (eqs 11-12, short way round) and its W (eq 21).

    ``relative`` flips to ``de4 >= 0``; W flips with it, so ``d(de)/dt = W (w_s - w_m)``
    still holds. Unit quaternions are trusted (this is the control loop's hot path).
    """
    de, sign = ep.relative_unchecked(q_m, q_s)
    W = ep.w_matrix_unchecked(q_m, q_s)
    return de, (W if sign > 0 else -W)


def _task_jacobian(J_fr: np.ndarray, W: np.ndarray, G=None) -> np.ndarray:
    """Eq 20, ``blockdiag(I3, W) J_fr``, with the position rows optionally through G."""
    J = np.empty_like(J_fr)
    if G is None:
        J[:3] = J_fr[:3]
    else:
        np.matmul(G, J_fr[:3], out=J[:3])
    np.matmul(W, J_fr[3:], out=J[3:])
    return J


def _couple(e, J_m, qd_m, J_s, qd_s, K_p, K_v, alpha, W, G) -> Coupling:
    e_dot = J_s @ qd_s - J_m @ qd_m
    F = K_p * e + K_v * e_dot
    master_wrench = np.empty(6)
    master_wrench[:3] = F[:3] if G is None else G.T @ F[:3]
    master_wrench[3:] = W.T @ F[3:]
    master_wrench *= alpha
    return Coupling(e, e_dot, F, alpha * (J_m.T @ F), -(J_s.T @ F), W, master_wrench)


def coupling(x_m, q_m, J_mfr, qd_m, x_s, q_s, J_sfr, qd_s, K_p, K_v, alpha: float,
             G=None) -> Coupling:  # fmt: skip
    """Master and slave stiffness-control torques (eqs 16-17, 20-21).

    ``x_m`` (3,) m, ``q_m`` (4,) wxyz, ``J_mfr`` (6, n_m): the master's mapped tool pose
    and force-reflecting Jacobian; likewise the slave's. ``K_p``, ``K_v``: (6,) slave
    gains (N/m, N m; N s/m, N m s); the master's are ``alpha`` times these. ``G``
    (3, 3): when the commanded point ``x_m`` has been moved out of artificial walls
    (``fixtures.project``), the Jacobian of that move; the master's position rows
    become ``G J_mfr[:3]`` so the torque stays the gradient of the potential.
    """
    de, W = error_and_W(q_m, q_s)
    e = np.empty(6)
    e[:3] = x_s - x_m
    e[3:] = de[1:]
    return _couple(e, _task_jacobian(J_mfr, W, G), qd_m, _task_jacobian(J_sfr, W), qd_s,
                   K_p, K_v, alpha, W, G)  # fmt: skip


def coupling_euler_angles(x_m, R_m, J_mfr, qd_m, x_s, R_s, J_sfr, qd_s, K_p, K_v, alpha: float,
                          G=None) -> Coupling:  # fmt: skip
    """The same stiffness controllers with a ZYX Euler-angle orientation error, for comparison.

    ``e = [x_s - x_m; phi_s - phi_m]`` and each arm's orientation rows are its own
    analytic Jacobian ``E(phi)^-1 J_omega``, singular at pitch +-90 deg (see
    ``euler_angles``). ``R_m``, ``R_s``: (3, 3) rotations; otherwise as ``coupling``.
    The ``W`` field holds the master's ``E^-1``.
    """
    phi_m, phi_s = ea.from_matrix(R_m), ea.from_matrix(R_s)
    Ei_m, Ei_s = ea.rate_matrix_inverse(phi_m), ea.rate_matrix_inverse(phi_s)
    e = np.concatenate((x_s - x_m, ea.angle_error(phi_m, phi_s)))
    return _couple(e, _task_jacobian(J_mfr, Ei_m, G), qd_m, _task_jacobian(J_sfr, Ei_s), qd_s,
                   K_p, K_v, alpha, Ei_m, G)  # fmt: skip


def redundancy_torque(J_elb, x_elb_des, x_elb, K_pselb, k_damp: float, qd_s) -> np.ndarray:
    """Eq 15: ``J_red^T K_pselb (x_elb_des - x_elb) - k_damp qd_s``.

    ``J_elb`` (3, n) the elbow point's position Jacobian (the paper's ``J_red``
    without its zero rows), ``K_pselb`` (3,) N/m the diagonal of a positive
    semi-definite stiffness, ``k_damp`` N m s/rad. Returns (n,) N m.
    """
    return J_elb.T @ (K_pselb * (x_elb_des - x_elb)) - k_damp * qd_s


def null_space_torque(tau0, J, M) -> np.ndarray:
    """The dynamically consistent null-space projection of a joint torque (Khatib 1987).

    ``N^T tau0`` with ``N^T = I - J^T Jbar^T``, ``Jbar = M^-1 J^T (J M^-1 J^T)^-1``: the
    part of ``tau0`` that makes no acceleration at the task ``J`` (6, n). The paper
    avoids this construction (a pseudoinverse); it is here for comparison.
    """
    Minv_JT = np.linalg.solve(M, J.T)
    J_bar = Minv_JT @ np.linalg.inv(J @ Minv_JT)
    return tau0 - J.T @ (J_bar.T @ tau0)


def held_spring(force, peak: float) -> tuple[np.ndarray, bool]:
    """An isotropic spring's force ``f = k x`` (N, (3,)) held to the magnitude ``peak``
    along its own direction; and whether that bound acted.

    Held radially, ``f`` stays the exact gradient of a potential (``spring_energy``), so
    the bounded spring is as passive as the linear one.
    """
    size = float(np.sqrt(force @ force))
    if size <= peak:
        return force, False
    return force * (peak / size), True


def spring_energy(k: float, x, peak: float) -> float:
    """The potential (J) of an isotropic spring of stiffness ``k`` stretched by ``x`` whose
    force is held to ``peak`` (``held_spring``): ``1/2 k |x|^2`` up to ``|x| = peak / k``,
    then ``peak (|x| - peak / 2k)``."""
    r = float(np.sqrt(np.dot(x, x)))
    if k * r <= peak:
        return 0.5 * k * r * r
    return peak * (r - 0.5 * peak / k)


def damper_share(spring, damper, peak: float) -> float:
    """The largest ``c`` in [0, 1] with ``|spring + c damper| <= peak`` (given
    ``|spring| <= peak``): how much of a damper's force fits under the bound. A damper
    scaled by any such ``c`` still only dissipates."""
    total = spring + damper
    a = damper @ damper
    if total @ total <= peak * peak or a == 0.0:
        return 1.0
    b, c = spring @ damper, spring @ spring - peak * peak
    return float(max(0.0, (-b + np.sqrt(max(b * b - a * c, 0.0))) / a))


def hand_wrench(x_des, q_des, x_m, q_m, twist_m, K, B,
                peak=(np.inf, np.inf)) -> tuple[np.ndarray, np.ndarray]:  # fmt: skip
    """The operator's hand as a spring/dashpot on the master tool (eq 24), as strong as a
    human's at most.

    Returns the wrench the hand applies to the master at its tool, in the master's
    base frame, ``[K (x_des - x_m) - B v; W_h^T K_rot de_h - B_rot omega]``, and the hand
    error ``e_h = [x_des - x_m; de_h]`` with ``de_h`` the Euler-parameter error of the
    target relative to the master (eq 11). The moment is the exact gradient of
    ``1/2 K_rot |de_h|^2``. ``twist_m`` (6,) is the tool's ``[v; omega]``; ``K``, ``B`` (6,)
    (isotropic: the same for x, y and z, as ``Gains`` makes them).
    ``peak`` = (force N, moment N m): a person pushes with some 100-200 N. Each spring is
    held to its peak (``held_spring``; the moment's spring acts on ``de_h``, and
    ``|W_h| = 1/2``, so it is held to twice the peak there), and its damper keeps the
    share that fits under it (``damper_share``), so the bounded hand is still a passive
    spring and damper. The master feels it through ``J_mfr^T`` (eq 23).
    """
    de, W = error_and_W(q_m, q_des)
    e_h = np.empty(6)
    e_h[:3] = x_des - x_m
    e_h[3:] = de[1:]
    force, _ = held_spring(K[:3] * e_h[:3], peak[0])
    spring_rot, _ = held_spring(K[3:] * e_h[3:], 2.0 * peak[1])
    moment = W.T @ spring_rot
    damper = -B * twist_m
    wrench = np.empty(6)
    wrench[:3] = force + damper_share(force, damper[:3], peak[0]) * damper[:3]
    wrench[3:] = moment + damper_share(moment, damper[3:], peak[1]) * damper[3:]
    return wrench, e_h


def hand_energy(e_h, K, peak=(np.inf, np.inf)) -> float:
    """The hand springs' potential (J) at the hand error ``e_h`` (6,), with their forces held
    to ``peak`` as in ``hand_wrench``: the hand's term of the Lyapunov function (eq 22)."""
    return spring_energy(K[0], e_h[:3], peak[0]) + spring_energy(K[3], e_h[3:], 2.0 * peak[1])


def law_reference(x_c, q_c, J_c, G, hold, fix_force, qd_m, x_s, q_s, J_s, qd_s, K_p, K_v, alpha,
                  x_m, q_m, J_mfr, x_des, q_des, K_h, B_h, peak_h, J_elb, x_elb, x_elb_des, K_elb,
                  k_damp, grav_m, grav_s, sR, R_o,
                  orientation: str = "euler_parameters"):  # fmt: skip
    """One tick's control law composed from the functions above: the reference that
    ``kernels.law`` is tested against, and the path for ``orientation="euler_angles"``.

    Arguments and results as ``kernels.law``: the command (mapped, moved out of the
    artificial walls by G, or held by the clutch), both arms, the hand's target, the
    elbow and the gravity torques; ``peak_h`` the hand's (force N, moment N m). Returns
    tau_master, tau_slave, tau_hand, e, e_dot, F_hand, e_h, reflected, artificial
    (wrenches on the master's tool, its base frame) and whether the hand's bound acted.
    """
    J_cmd = np.zeros_like(J_c) if hold else J_c
    if orientation == "euler_parameters":
        c = coupling(x_c, q_c, J_cmd, qd_m, x_s, q_s, J_s, qd_s, K_p, K_v, alpha, G)
    else:  # rad of angle error: a quarter of the per-de gain matches for small angles
        K_p, K_v = K_p.copy(), K_v.copy()
        K_p[3:] *= 0.25
        K_v[3:] *= 0.25
        c = coupling_euler_angles(x_c, ep.matrix_unchecked(q_c), J_cmd, qd_m, x_s,
                                  ep.matrix_unchecked(q_s), J_s, qd_s, K_p, K_v, alpha, G)  # fmt: skip
    on_master = np.zeros(6)
    if not hold:
        on_master = c.master_wrench.copy()
        on_master[:3] += fix_force
    reflected = np.concatenate((sR.T @ on_master[:3], R_o.T @ on_master[3:]))
    artificial = np.zeros(6)
    if not hold:
        artificial[:3] = sR.T @ fix_force
    tau_master = J_mfr.T @ reflected + grav_m
    tau_red = redundancy_torque(J_elb, x_elb_des, x_elb, K_elb, k_damp, qd_s)
    tau_slave = c.tau_slave + grav_s + tau_red
    F_hand, e_h = hand_wrench(x_des, q_des, x_m, q_m, J_mfr @ qd_m, K_h, B_h, peak_h)
    return (tau_master, tau_slave, J_mfr.T @ F_hand, c.error, c.error_rate, F_hand, e_h,
            reflected, artificial, hand_limited(F_hand, e_h, K_h, peak_h))  # fmt: skip


def hand_limited(F_hand, e_h, K, peak) -> bool:
    """Whether ``hand_wrench``'s bound acted: a spring held, or its wrench at the peak."""
    at_peak = (np.linalg.norm(F_hand[:3]) >= peak[0] * (1.0 - 1e-12)
               or np.linalg.norm(F_hand[3:]) >= peak[1] * (1.0 - 1e-12))  # fmt: skip
    held = (np.linalg.norm(K[:3] * e_h[:3]) > peak[0]
            or np.linalg.norm(K[3:] * e_h[3:]) > 2.0 * peak[1])  # fmt: skip
    return bool(at_peak or held)
