"""Manipulator Jacobians of Jansen et al. 1990, eqs 18-20, from joint axes and anchor points.

All inputs are in the arm's base frame: ``axes`` (n, 3) are the unit joint axes
``z_{i-1}``, ``anchors`` (n, 3) points on those axes (m), ``p_tool`` (3,) the tool
point (m). Columns follow the joint order. Rows are ``[linear (m/s); angular (rad/s)]``
per unit joint rate (rad/s for revolute joints, m/s for prismatic ones).
"""

from __future__ import annotations

import numpy as np
from numpy.typing import ArrayLike

from teleop_core.errors import ConfigError

__all__ = ["force_reflecting_jacobian", "point_jacobian", "task_jacobian"]


def _joint_frames(axes: ArrayLike, anchors: ArrayLike) -> tuple[np.ndarray, np.ndarray]:
    axes = np.asarray(axes, dtype=float)
    anchors = np.asarray(anchors, dtype=float)
    if axes.ndim != 2 or axes.shape[1] != 3:
        raise ConfigError(f"axes must have shape (n, 3), got {axes.shape}")
    if anchors.shape != axes.shape:
        raise ConfigError(f"anchors must have the shape of axes {axes.shape}, got {anchors.shape}")
    if not (np.all(np.isfinite(axes)) and np.all(np.isfinite(anchors))):
        raise ConfigError("axes and anchors must be finite")
    if not np.allclose(np.linalg.norm(axes, axis=1), 1.0, atol=1e-9):
        raise ConfigError("axes must be unit vectors")
    return axes, anchors


def _point(p: ArrayLike, name: str) -> np.ndarray:
    p = np.asarray(p, dtype=float)
    if p.shape != (3,):
        raise ConfigError(f"{name} must have shape (3,), got {p.shape}")
    if not np.all(np.isfinite(p)):
        raise ConfigError(f"{name} must be finite, got {p.tolist()}")
    return p


def force_reflecting_jacobian(
    axes: ArrayLike, anchors: ArrayLike, p_tool: ArrayLike, prismatic: ArrayLike | None = None
) -> np.ndarray:
    """The force-reflecting Jacobian ``J_fr`` (Jansen et al. 1990, eq 18).

    Column i is ``[cross(z_i, p_tool - p_i); z_i]`` for a revolute joint and
    ``[z_i; 0]`` for a prismatic one, so ``J_fr q_dot = [x_dot; omega]`` (eq 19).
    ``prismatic``: optional (n,) bools, default all revolute. Returns (6, n).
    """
    axes, anchors = _joint_frames(axes, anchors)
    p_tool = _point(p_tool, "p_tool")
    J = np.empty((6, axes.shape[0]))
    J[:3] = np.cross(axes, p_tool - anchors).T
    J[3:] = axes.T
    if prismatic is not None:
        prismatic = np.asarray(prismatic, dtype=bool)
        if prismatic.shape != (axes.shape[0],):
            raise ConfigError(
                f"prismatic must have shape ({axes.shape[0]},), got {prismatic.shape}"
            )
        J[:3, prismatic] = axes[prismatic].T
        J[3:, prismatic] = 0.0
    return J


def task_jacobian(J_fr: ArrayLike, W: ArrayLike) -> np.ndarray:
    """The Euler-parameter task Jacobian (Jansen et al. 1990, eq 20).

    ``J = blockdiag(I3, W) J_fr``: position rows unchanged, orientation rows ``W J_fr[3:]``,
    so that ``J q_dot = [x_dot; d(de)/dt]`` for the W of eq 21. ``J_fr``: (6, n), ``W``:
    (3, 3) -> (6, n).
    """
    J_fr = np.asarray(J_fr, dtype=float)
    W = np.asarray(W, dtype=float)
    if J_fr.ndim != 2 or J_fr.shape[0] != 6:
        raise ConfigError(f"J_fr must have shape (6, n), got {J_fr.shape}")
    if W.shape != (3, 3):
        raise ConfigError(f"W must have shape (3, 3), got {W.shape}")
    if not (np.all(np.isfinite(J_fr)) and np.all(np.isfinite(W))):
        raise ConfigError("J_fr and W must be finite")
    return np.vstack((J_fr[:3], W @ J_fr[3:]))


def point_jacobian(
    axes: ArrayLike, anchors: ArrayLike, point: ArrayLike, n_moving: int | None = None
) -> np.ndarray:
    """Position Jacobian of a point carried by the arm: the top rows of eq 18.

    Used for the elbow (``J_red`` of eq 15, unpadded) and for contact points. Only
    the first ``n_moving`` joints (those before the point's link) move the point;
    the other columns are zero. Column i is ``cross(z_i, point - p_i)``.
    ``point``: (3,) m; returns (3, n).
    """
    axes, anchors = _joint_frames(axes, anchors)
    point = _point(point, "point")
    n = axes.shape[0]
    if n_moving is None:
        n_moving = n
    if not 0 <= n_moving <= n:
        raise ConfigError(f"n_moving must be in [0, {n}], got {n_moving}")
    J = np.zeros((3, n))
    J[:, :n_moving] = np.cross(axes[:n_moving], point - anchors[:n_moving]).T
    return J
