"""What each arm's side of the tick reads of the plant: its tool's pose and Jacobian
and its gravity torque, in its base frame, from MuJoCo's world-frame arrays (``tick``).
"""

from __future__ import annotations

import numpy as np

from teleop_core.arms.gravity import holding_torque
from teleop_core.compiled import jit, mtv
from teleop_core.kernel import layout as lo

__all__ = ["arm_pose", "gravity", "point_gradient", "rotate_back", "rows_in_base"]


@jit
def arm_pose(
    site_xpos: np.ndarray,
    site_xmat: np.ndarray,
    jac: np.ndarray,
    site: int,
    rows: int,
    dof: int,
    n: int,
    P: np.ndarray,
    p_base: int,
    rot_base: int,
    aligned: int,
    x: np.ndarray,
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """An arm's tool point (into ``x`` (3,)), rotation (3, 3) and force-reflecting Jacobian
    (6, n) in its base frame, from MuJoCo's world-frame site pose and Jacobian rows
    ``rows:rows + 6`` (the rotation and the Jacobian views of MuJoCo's when the base is the
    world's)."""
    for i in range(3):
        x[i] = site_xpos[site, i] - P[p_base + i]
    R = site_xmat[site].reshape(3, 3)
    J = rows_in_base(jac[rows : rows + 6], dof, n, P, rot_base, aligned)
    if P[aligned] == 0.0:
        R_b = P[rot_base : rot_base + 9].reshape(3, 3)
        x[:] = mtv(R_b, x)
        R = rotate_back(R_b, R)
    return x, R, J


@jit
def rows_in_base(
    rows: np.ndarray, dof: int, n: int, P: np.ndarray, rot_base: int, aligned: int
) -> np.ndarray:
    """Six Jacobian-like rows (world axes: 3 of position, 3 of rotation), an arm's columns
    ``dof:dof + n``, in its base frame: a view of them if its base is the world's, else a
    new array."""
    J = rows[:, dof : dof + n]
    if P[aligned] == 0.0:
        R_b = P[rot_base : rot_base + 9].reshape(3, 3)
        rotated = np.empty((6, n))
        rotated[:3] = rotate_back(R_b, J[:3])
        rotated[3:] = rotate_back(R_b, J[3:])
        return rotated
    return J


@jit
def rotate_back(R_b: np.ndarray, A: np.ndarray) -> np.ndarray:
    """``R_b^T A`` for A (3, k)."""
    out = np.empty(A.shape)
    for i in range(3):
        for j in range(A.shape[1]):
            out[i, j] = R_b[0, i] * A[0, j] + R_b[1, i] * A[1, j] + R_b[2, i] * A[2, j]
    return out


@jit
def gravity(
    xaxis: np.ndarray,
    xanchor: np.ndarray,
    subtree_com: np.ndarray,
    xipos: np.ndarray,
    ints: np.ndarray,
    joints: int,
    bodies: int,
    n: int,
    P: np.ndarray,
    kind: int,
    mass: int,
    weight: int,
    out: np.ndarray,
) -> np.ndarray:
    """An arm's holding torque, into ``out`` (n,); its joints and bodies are consecutive
    (``parameters.integers``), the first of each at ``ints[joints]`` and ``ints[bodies]``."""
    j, b = ints[joints], ints[bodies]
    return holding_torque(
        int(P[kind]),
        xaxis[j : j + n],
        xanchor[j : j + n],
        subtree_com[b : b + n],
        P[mass : mass + n],
        xipos[b : b + n],
        P[weight : weight + n],
        P[lo.P_G : lo.P_G + 3],
        out,
    )


@jit
def point_gradient(
    xaxis: np.ndarray,
    xanchor: np.ndarray,
    joints: np.ndarray,
    n_moving: int,
    point: np.ndarray,
    g: np.ndarray,
    out: np.ndarray,
) -> np.ndarray:
    """Add ``J^T g`` into ``out`` (n,): ``J`` the world-frame position Jacobian of a
    point (3,) that the arm's first ``n_moving`` joints move (``joints`` their ids), whose
    column j is ``axis_j x (point - anchor_j)`` (eq 18's top rows); ``g`` (3,) world.
    ``jacobians.point_jacobian(...).T @ g``, without making the (3, n) array in the tick."""
    for j in range(n_moving):
        a, c = xaxis[joints[j]], xanchor[joints[j]]
        d0, d1, d2 = point[0] - c[0], point[1] - c[1], point[2] - c[2]
        out[j] += (
            (a[1] * d2 - a[2] * d1) * g[0]
            + (a[2] * d0 - a[0] * d2) * g[1]
            + (a[0] * d1 - a[1] * d0) * g[2]
        )
    return out
