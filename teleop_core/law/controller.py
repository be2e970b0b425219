"""The bilateral stiffness controllers, the redundancy torque and the hand (Jansen et al. 1990).

Every pose here is already in the slave's base frame: the master's tool pose and
Jacobian have been through ``WorkspaceMapping`` (docs/design.md, The workspace mapping).

    e     = [x_s - x_m; de]                                 eqs 11-12, 16-17
    e_dot = J_s qd_s - J_m qd_m,  J = blockdiag(I3, W) J_fr    eqs 20-21
    tau_m =  alpha J_m^T (K_ps e + K_vs e_dot)                eq 16, K_pm = alpha K_ps
    tau_s = -J_s^T (K_ps e + K_vs e_dot) + tau_s_grav + tau_red   eq 17
    tau_red = J_red^T K_pselb (x_elb_des - x_elb) - k_damp qd_s   eq 15

Both controller torques are the exact gradient of the coupling potential
``1/2 e^T K_pm e`` (the slave's scaled by 1/alpha) plus damping on ``e_dot``.
``W`` takes the sign of the reported ``de``: flipping both leaves every torque
unchanged (docs/design.md, eq 21).

The two controllers run on their own sides of a ``Channel`` (``teleop_core.channel.link``).
The master's side sends its command: the mapped tool's pose ``(x_c, q_c)`` and velocity
``(v_c, w_c) = (G J_c[:3] qd_m, J_c[3:] qd_m)``. The slave's side closes the error on it
(``slave_coupling``: eqs 17 and 20) and sends back the coupling's wrench on the
command, ``[F_pos; W^T F_rot]``; the master's side turns that into its torque
(``master_torque``: eq 16, ``J_c^T`` of that wrench times alpha). Composed with no
delay, they are eqs 16-17 exactly (``composed.coupling``).

Compiled with numba (``teleop_core.compiled``): the loop runs these functions.
"""

from __future__ import annotations

import numpy as np
from numpy.typing import ArrayLike

from teleop_core.compiled import jit, mm, mtv, mv, solve
from teleop_core.law.modes import EULER_ANGLES, EULER_PARAMETERS
from teleop_core.math import euler_angles as ea
from teleop_core.math import euler_parameters as ep
from teleop_core.math import mapping

__all__ = [
    "EULER_ANGLES",
    "EULER_PARAMETERS",
    "damper_share",
    "error_and_W",
    "hand",
    "hand_energy",
    "held_spring",
    "master_torque",
    "null_space_projection",
    "null_space_torque",
    "orientation_error",
    "orientation_gains",
    "redundancy_torque",
    "slave_coupling",
    "spring_energy",
]

ANGLE_GAIN = 0.25  # Euler angles: per rad of angle error, a quarter of the per-de gain
# the coupling's results (``slave_coupling``): e, e_dot, F (6,), the slave's torque (n,)
# and the wrench on the command (6,)
CouplingParts = tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray, np.ndarray]
# the master's side (``master_torque``): its torque (n,), the reflected wrench and the
# artificial walls' part of it (6,)
Reflection = tuple[np.ndarray, np.ndarray, np.ndarray]


@jit
def error_and_W(q_m: np.ndarray, q_s: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """The orientation error ``de`` (3,) (eqs 11-12, short way round) and its W (eq 21).

    ``relative`` flips to ``de4 >= 0``; W flips with it, so ``d(de)/dt = W (w_s - w_m)``
    still holds. Unit quaternions are trusted.
    """
    de, sign = ep.relative_unchecked(q_m, q_s)
    W = ep.w_matrix_unchecked(q_m, q_s)
    if sign < 0.0:
        W *= -1.0
    return de[1:], W


@jit
def orientation_error(
    q_c: np.ndarray, q_s: np.ndarray, orientation: int
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """The orientation rows of ``e`` and each arm's rate matrix: ``(de, W_c, W_s)``.

    ``EULER_PARAMETERS``: ``de`` of eq 11 and one W (eq 21) for both arms.
    ``EULER_ANGLES`` (the comparison): ``phi_s - phi_c`` (ZYX) and each arm's own
    ``E(phi)^-1``, singular at pitch +-90 deg (``euler_angles``).
    """
    if orientation == EULER_PARAMETERS:
        de, W = error_and_W(q_c, q_s)
        return de, W, W
    phi_c = ea.from_matrix(ep.matrix_unchecked(q_c))
    phi_s = ea.from_matrix(ep.matrix_unchecked(q_s))
    return (
        ea.angle_error(phi_c, phi_s),
        ea.rate_matrix_inverse(phi_c),
        ea.rate_matrix_inverse(phi_s),
    )


@jit(inline=True)  # into tick.evaluate
def slave_coupling(
    x_c: np.ndarray,
    q_c: np.ndarray,
    v_c: np.ndarray,
    w_c: np.ndarray,
    x_s: np.ndarray,
    q_s: np.ndarray,
    J_sfr: np.ndarray,
    qd_s: np.ndarray,
    K_p: np.ndarray,
    K_v: np.ndarray,
    orientation: int,
    out: CouplingParts | None = None,
) -> CouplingParts:
    """Eq 17's coupling on the slave's side, against the command it received.

    ``e = [x_s - x_c; de]``, ``e_dot = J_s qd_s - [v_c; W_c w_c]`` (eq 20, ``J_s`` =
    ``blockdiag(I3, W_s) J_sfr``), ``F = K_p e + K_v e_dot`` (N; N m; gains (6,), as
    ``orientation_gains`` gives them). Returns ``e``, ``e_dot``, ``F``,
    the slave's torque ``-J_s^T F`` (n,) and the coupling's wrench on the command,
    ``[F_pos; W_c^T F_rot]`` (6,), for the master's side; into ``out`` (arrays of those
    shapes) if given.
    """
    de, W_c, W_s = orientation_error(q_c, q_s, orientation)
    n = qd_s.shape[0]
    if out is None:
        e, e_dot, F, on_command = np.empty(6), np.empty(6), np.empty(6), np.empty(6)
        tau = np.empty(n)
    else:
        e, e_dot, F, tau, on_command = out
    for i in range(6):  # J_sfr qd_s: the slave tool's twist [v_s; w_s]
        e_dot[i] = 0.0
        for j in range(n):
            e_dot[i] += J_sfr[i, j] * qd_s[j]
    w_s = (e_dot[3], e_dot[4], e_dot[5])
    for i in range(3):  # e, and e_dot = [v_s - v_c; W_s w_s - W_c w_c]
        e[i], e[3 + i] = x_s[i] - x_c[i], de[i]
        e_dot[i] -= v_c[i]
        e_dot[3 + i] = 0.0
        for k in range(3):
            e_dot[3 + i] += W_s[i, k] * w_s[k] - W_c[i, k] * w_c[k]
    for i in range(6):
        F[i] = K_p[i] * e[i] + K_v[i] * e_dot[i]
    on_command[:3] = F[:3]
    mtv(W_c, F[3:], on_command[3:])
    # -J_s^T F = -(J_sfr[:3]^T F_pos + J_sfr[3:]^T W_s^T F_rot); with Euler parameters
    # W_s is W_c, and W_s^T F_rot the moment just sent
    moment = on_command[3:] if orientation == EULER_PARAMETERS else mtv(W_s, F[3:])
    for j in range(n):
        t = 0.0
        for i in range(3):
            t += J_sfr[i, j] * F[i] + J_sfr[3 + i, j] * moment[i]
        tau[j] = -t
    return e, e_dot, F, tau, on_command


@jit(inline=True)  # into tick.evaluate
def master_torque(
    on_command: np.ndarray,
    G: np.ndarray,
    fix_force: np.ndarray,
    alpha: float,
    sR: np.ndarray,
    R_o: np.ndarray,
    J_mfr: np.ndarray,
    hold: bool,
    out: Reflection | None = None,
) -> Reflection:
    """Eq 16 on the master's side, from the coupling's wrench on the command (received).

    The wrench on the mapped tool is ``alpha [G^T f; m]`` plus the artificial walls'
    force ``fix_force`` (``fixtures``; ``G`` the Jacobian of their projection); on the
    master's own tool it is ``mapping.unmap_wrench`` of that, and the torque ``J_mfr^T``
    of it (n,). While ``hold`` (the clutch) the master feels nothing. Returns the torque,
    the reflected wrench and the artificial walls' part of it, both (6,) on the
    master's tool in its base frame; into ``out`` (arrays of those shapes) if given.
    """
    if out is None:
        tau, reflected, artificial = np.empty(J_mfr.shape[1]), np.empty(6), np.empty(6)
    else:
        tau, reflected, artificial = out
    on_master = np.zeros(6)  # [alpha G^T f + fix_force; alpha m]
    artificial[:] = 0.0
    if not hold:
        for i in range(3):
            for k in range(3):
                on_master[i] += alpha * G[k, i] * on_command[k]  # alpha G^T f
                artificial[i] += sR[k, i] * fix_force[k]  # the walls' force on the master
            on_master[i] += fix_force[i]
            on_master[3 + i] = alpha * on_command[3 + i]
    mapping.unmap_wrench(on_master, sR, R_o, reflected)
    return mtv(J_mfr, reflected, tau), reflected, artificial


@jit
def redundancy_torque(
    J_elb: np.ndarray,
    x_elb_des: np.ndarray,
    x_elb: np.ndarray,
    K_pselb: np.ndarray,
    k_damp: float,
    qd_s: np.ndarray,
    out: np.ndarray | None = None,
) -> np.ndarray:
    """Eq 15: ``J_red^T K_pselb (x_elb_des - x_elb) - k_damp qd_s``.

    ``J_elb`` (3, n) the elbow point's position Jacobian (the paper's ``J_red``
    without its zero rows), ``K_pselb`` (3,) N/m the diagonal of a positive
    semi-definite stiffness, ``k_damp`` N m s/rad. Returns (n,) N m, into ``out`` if given.
    """
    force = np.empty(3)  # K_pselb (x_elb_des - x_elb), N
    for i in range(3):
        force[i] = K_pselb[i] * (x_elb_des[i] - x_elb[i])
    tau = mtv(J_elb, force, out)
    for j in range(tau.shape[0]):
        tau[j] -= k_damp * qd_s[j]
    return tau


@jit
def null_space_torque(tau0: np.ndarray, J: np.ndarray, M: np.ndarray) -> np.ndarray:
    """The dynamically consistent null-space projection of a joint torque (Khatib 1987).

    ``N^T tau0`` with ``N^T = I - J^T Jbar^T``, ``Jbar = M^-1 J^T (J M^-1 J^T)^-1``: the
    part of ``tau0`` that makes no acceleration at the task ``J`` (6, n). The paper
    avoids this construction (a pseudoinverse); it is here for comparison.
    """
    return null_space_projection(tau0, J, solve(M, J.T.copy()).T.copy())


@jit
def null_space_projection(tau0: np.ndarray, J: np.ndarray, J_Minv: np.ndarray) -> np.ndarray:
    """``null_space_torque`` given ``J M^-1`` (6, n) (the loop has it from MuJoCo's own
    factorisation of M): ``tau0 - J^T (J M^-1 J^T)^-1 J M^-1 tau0``."""
    Lambda_inv = mm(J_Minv, J.T)
    z = solve(Lambda_inv, mv(J_Minv, tau0).reshape(-1, 1))
    return tau0 - mtv(J, z[:, 0])


@jit
def self_motion_damping(J: np.ndarray, qd: np.ndarray, k: float) -> np.ndarray:
    """The damping of a redundant arm's self-motion alone: ``-k (I - J^T (J J^T)^-1 J) qd``
    (N m, (n,)), with J the tool's (6, n) Jacobian. The projector is symmetric and positive
    semi-definite, so the torque only takes energy out (``qd . tau <= 0``), and it makes
    no static force at the tool (``(J J^T)^-1 J tau = 0``). A redundant master's
    counterpart of eq 15's damping: the hand holds its tool, this holds the rest."""
    z = solve(mm(J, J.T), mv(J, qd).reshape(-1, 1))
    return -k * (qd - mtv(J, z[:, 0]))


@jit
def held_spring(force: np.ndarray, peak: float) -> tuple[np.ndarray, bool]:
    """An isotropic spring's force ``f = k x`` (N, (3,)) held to the magnitude ``peak``
    along its own direction; and whether that bound acted.

    Held radially, ``f`` stays the exact gradient of a potential (``spring_energy``), so
    the bounded spring is as passive as the linear one.
    """
    size = np.sqrt(force[0] * force[0] + force[1] * force[1] + force[2] * force[2])
    if size <= peak:
        return force, False
    return force * (peak / size), True


@jit
def spring_energy(k: float, x: np.ndarray, peak: float) -> float:
    """The potential (J) of an isotropic spring of stiffness ``k`` stretched by ``x`` whose
    force is held to ``peak`` (``held_spring``): ``1/2 k |x|^2`` up to ``|x| = peak / k``,
    then ``peak (|x| - peak / 2k)``."""
    r = np.sqrt(x[0] * x[0] + x[1] * x[1] + x[2] * x[2])
    if k * r <= peak:
        return 0.5 * k * r * r
    return peak * (r - 0.5 * peak / k)


@jit
def damper_share(spring: np.ndarray, damper: np.ndarray, peak: float) -> float:
    """The largest ``c`` in [0, 1] with ``|spring + c damper| <= peak`` (given
    ``|spring| <= peak``): how much of a damper's force fits under the bound. A damper
    scaled by any such ``c`` still only dissipates."""
    t0, t1, t2 = spring[0] + damper[0], spring[1] + damper[1], spring[2] + damper[2]
    a = damper[0] * damper[0] + damper[1] * damper[1] + damper[2] * damper[2]
    if t0 * t0 + t1 * t1 + t2 * t2 <= peak * peak or a == 0.0:
        return 1.0
    b = spring[0] * damper[0] + spring[1] * damper[1] + spring[2] * damper[2]
    c = spring[0] * spring[0] + spring[1] * spring[1] + spring[2] * spring[2] - peak * peak
    return max(0.0, (-b + np.sqrt(max(b * b - a * c, 0.0))) / a)


@jit(inline=True)  # into tick.evaluate
def hand(
    x_des: np.ndarray,
    q_des: np.ndarray,
    x_m: np.ndarray,
    q_m: np.ndarray,
    twist_m: np.ndarray,
    K: np.ndarray,
    B: np.ndarray,
    peak: np.ndarray,
    out: tuple[np.ndarray, np.ndarray] | None = None,
) -> tuple[np.ndarray, np.ndarray, bool]:
    """The operator's hand as a spring/dashpot on the master tool (eq 24), as strong as a
    human's at most.

    Returns the wrench the hand applies to the master at its tool, in the master's
    base frame, ``[K (x_des - x_m) - B v; W_h^T K_rot de_h - B_rot omega]``; the hand
    error ``e_h = [x_des - x_m; de_h]`` with ``de_h`` the Euler-parameter error of the
    target relative to the master (eq 11); and whether the bound acted. The moment is
    the exact gradient of ``1/2 K_rot |de_h|^2``. ``twist_m`` (6,) is the tool's
    ``[v; omega]``; ``K``, ``B`` (6,) (isotropic, as ``Gains`` makes them).
    ``peak`` (2,) = (force N, moment N m): a person pushes with some 100-200 N. Each
    spring is held to its peak (``held_spring``; the moment's spring acts on ``de_h``,
    and ``|W_h| = 1/2``, so it is held to twice the peak there), and its damper keeps
    the share that fits under it (``damper_share``), so the bounded hand is still a
    passive spring and damper. The master feels it through ``J_mfr^T`` (eq 23). The wrench
    and ``e_h`` into ``out`` (two (6,) arrays) if given.
    """
    de, W = error_and_W(q_m, q_des)
    if out is None:
        wrench, e_h = np.empty(6), np.empty(6)
    else:
        wrench, e_h = out
    spring, damper = np.empty(6), np.empty(6)
    for i in range(3):
        e_h[i], e_h[3 + i] = x_des[i] - x_m[i], de[i]
    for i in range(6):
        spring[i], damper[i] = K[i] * e_h[i], -B[i] * twist_m[i]
    force, held_f = held_spring(spring[:3], peak[0])
    spring_rot, held_m = held_spring(spring[3:], 2.0 * peak[1])
    moment = mtv(W, spring_rot)
    share_f = damper_share(force, damper[:3], peak[0])
    share_m = damper_share(moment, damper[3:], peak[1])
    for i in range(3):  # [force + share_f damper_f; moment + share_m damper_m]
        wrench[i] = force[i] + share_f * damper[i]
        wrench[3 + i] = moment[i] + share_m * damper[3 + i]
    return wrench, e_h, held_f or held_m or share_f < 1.0 or share_m < 1.0


@jit
def hand_energy(e_h: np.ndarray, K: np.ndarray, peak: np.ndarray) -> float:
    """The hand springs' potential (J) at the hand error ``e_h`` (6,), with their forces held
    to ``peak`` (2,) as in ``hand``: the hand's term of the Lyapunov function (eq 22)."""
    return spring_energy(K[0], e_h[:3], peak[0]) + spring_energy(K[3], e_h[3:], 2.0 * peak[1])


def orientation_gains(K: ArrayLike, orientation: int) -> np.ndarray:
    """A (6,) gain as the loop applies it in ``orientation``: for Euler angles, a quarter
    on the orientation rows, so that per radian of angle error it matches the gain per
    unit of ``de`` (``|de| ~ angle / 2``) for small angles."""
    K = np.array(K, dtype=float)
    if orientation == EULER_ANGLES:
        K[3:] *= ANGLE_GAIN
    return K
