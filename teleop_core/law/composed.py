"""The controllers composed for scripts and tests: both sides of eqs 16-17 with no channel
between them (``coupling``, and ``coupling_euler_angles`` for the comparison), and the
hand's wrench (eq 24) for any array-likes (``hand_wrench``).

The loop does not call these: it runs the pieces (``controller.slave_coupling``,
``master_torque``, ``hand``) in ``tick.evaluate``. These compose the very same compiled
functions, so what a script computes here is what the loop computes.
"""

from __future__ import annotations

from typing import NamedTuple

import numpy as np
from numpy.typing import ArrayLike

from teleop_core.compiled import mv
from teleop_core.law.controller import (
    EULER_ANGLES,
    EULER_PARAMETERS,
    hand,
    master_torque,
    orientation_error,
    slave_coupling,
)
from teleop_core.math import euler_parameters as ep

__all__ = ["Coupling", "coupling", "coupling_euler_angles", "hand_wrench"]


class Coupling(NamedTuple):
    error: np.ndarray  # (6,) e = [x_s - x_m' (m); de]
    error_rate: np.ndarray  # (6,) e_dot (m/s; 1/s)
    wrench: np.ndarray  # (6,) K_ps e + K_vs e_dot, task coordinates (N; N m)
    tau_master: np.ndarray  # (n_m,) N m, eq 16
    tau_slave: np.ndarray  # (n_s,) N m, eq 17 without gravity and redundancy terms
    W: np.ndarray  # (3, 3) eq 21
    master_wrench: np.ndarray  # (6,) the wrench tau_master exerts at the master's tool point


def _array(x: ArrayLike, shape: int | tuple[int, ...] | None = None) -> np.ndarray:
    a = np.ascontiguousarray(x, dtype=float)
    return a if shape is None else a.reshape(shape)


def _coupling(
    x_m: ArrayLike,
    q_m: ArrayLike,
    J_mfr: ArrayLike,
    qd_m: ArrayLike,
    x_s: ArrayLike,
    q_s: ArrayLike,
    J_sfr: ArrayLike,
    qd_s: ArrayLike,
    K_p: ArrayLike,
    K_v: ArrayLike,
    alpha: float,
    G: ArrayLike | None,
    orientation: int,
) -> Coupling:
    x_m, q_m, J_mfr, qd_m = _array(x_m), _array(q_m), _array(J_mfr), _array(qd_m)
    G = np.eye(3) if G is None else _array(G)
    twist = mv(J_mfr, qd_m)
    e, e_dot, F, tau_s, on_command = slave_coupling(
        x_m,
        q_m,
        mv(G, twist[:3]),
        twist[3:].copy(),
        _array(x_s),
        _array(q_s),
        _array(J_sfr),
        _array(qd_s),
        _array(K_p),
        _array(K_v),
        orientation,
    )
    identity = np.eye(3)  # the pose is already mapped: no scale, no rotation back
    tau_m, wrench, _ = master_torque(
        on_command, G, np.zeros(3), float(alpha), identity, identity, J_mfr, False
    )
    W = orientation_error(q_m, _array(q_s), orientation)[1]
    return Coupling(e, e_dot, F, tau_m, tau_s, W, wrench)


def coupling(
    x_m: ArrayLike,
    q_m: ArrayLike,
    J_mfr: ArrayLike,
    qd_m: ArrayLike,
    x_s: ArrayLike,
    q_s: ArrayLike,
    J_sfr: ArrayLike,
    qd_s: ArrayLike,
    K_p: ArrayLike,
    K_v: ArrayLike,
    alpha: float,
    G: ArrayLike | None = None,
) -> Coupling:
    """Master and slave stiffness-control torques (eqs 16-17, 20-21): both sides with no
    channel between them.

    ``x_m`` (3,) m, ``q_m`` (4,) wxyz, ``J_mfr`` (6, n_m): the master's mapped tool pose
    and force-reflecting Jacobian; likewise the slave's. ``K_p``, ``K_v``: (6,) slave
    gains (N/m, N m; N s/m, N m s); the master's are ``alpha`` times these. ``G``
    (3, 3): when the commanded point ``x_m`` has been moved out of artificial walls
    (``fixtures.project``), the Jacobian of that move; the master's position rows
    become ``G J_mfr[:3]`` so the torque stays the gradient of the potential.
    """
    return _coupling(
        x_m, q_m, J_mfr, qd_m, x_s, q_s, J_sfr, qd_s, K_p, K_v, alpha, G, EULER_PARAMETERS
    )


def coupling_euler_angles(
    x_m: ArrayLike,
    R_m: ArrayLike,
    J_mfr: ArrayLike,
    qd_m: ArrayLike,
    x_s: ArrayLike,
    R_s: ArrayLike,
    J_sfr: ArrayLike,
    qd_s: ArrayLike,
    K_p: ArrayLike,
    K_v: ArrayLike,
    alpha: float,
    G: ArrayLike | None = None,
) -> Coupling:
    """The same stiffness controllers with a ZYX Euler-angle orientation error, for comparison.

    ``e = [x_s - x_m; phi_s - phi_m]`` and each arm's orientation rows are its own
    analytic Jacobian ``E(phi)^-1 J_omega``, singular at pitch +-90 deg (see
    ``euler_angles``). ``R_m``, ``R_s``: (3, 3) rotations; otherwise as ``coupling``,
    with the gains used as given (the loop passes them through ``orientation_gains``).
    The ``W`` field holds the master's ``E^-1``.
    """
    return _coupling(
        x_m,
        ep.from_matrix(R_m),
        J_mfr,
        qd_m,
        x_s,
        ep.from_matrix(R_s),
        J_sfr,
        qd_s,
        K_p,
        K_v,
        alpha,
        G,
        EULER_ANGLES,
    )


def hand_wrench(
    x_des: ArrayLike,
    q_des: ArrayLike,
    x_m: ArrayLike,
    q_m: ArrayLike,
    twist_m: ArrayLike,
    K: ArrayLike,
    B: ArrayLike,
    peak: ArrayLike = (np.inf, np.inf),
) -> tuple[np.ndarray, np.ndarray]:
    """``hand`` for any array-likes (unit quaternions): the hand's wrench and its error."""
    wrench, e_h, _ = hand(
        _array(x_des),
        _array(q_des),
        _array(x_m),
        _array(q_m),
        _array(twist_m),
        _array(K),
        _array(B),
        _array(peak),
    )
    return wrench, e_h
