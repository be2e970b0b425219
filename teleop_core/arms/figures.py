"""What an arm's pose makes of it, as the pair's defaults are derived from it.

Each figure is read at the arm's current state (``Plant`` has it at home when the
defaults are made): its reach, the lightest Cartesian inertia at its tool, its elbow's
inertia against a vertical force, the force its motors can push its tool with, and
whether its tool is at a singularity. ``gains.for_arms``, ``Limits.of`` and
``arms.reach_scale`` read them.
"""

from __future__ import annotations

import functools

import numpy as np
from numpy.typing import ArrayLike

from teleop_core.arms.arm import Arm
from teleop_core.errors import ConfigError

__all__ = [
    "cartesian_mass",
    "check_not_singular",
    "elbow_height_mass",
    "lightest_cartesian_mass",
    "lightest_joint_inertia",
    "peak_force",
    "reach",
]


@functools.lru_cache(maxsize=64)  # per arm (its model does not change): asked per command
def reach(arm: Arm) -> float:
    """How far the tool can be from the base at most (m): the lengths of the chain's links
    (each body's offset from its parent, from the base out) and the tool's offset on the
    last, added up."""
    m = arm.model
    links = m.body_pos[arm.body_ids]
    return float(np.linalg.norm(links, axis=1).sum() + np.linalg.norm(m.site_pos[arm.tool_site_id]))


def lightest_cartesian_mass(arm: Arm, rows: slice = slice(0, 3)) -> float:
    """The smallest eigenvalue of the tool's inertia ``(J M^-1 J^T)^-1`` on the Jacobian's
    ``rows``: translational (kg) by default, ``slice(3, 6)`` rotational (kg m^2)."""
    J = arm.tool_jacobian()[rows]
    return float(1.0 / np.linalg.eigvalsh(J @ np.linalg.solve(arm.mass_matrix(), J.T))[-1])


def cartesian_mass(arm: Arm, direction: ArrayLike) -> float:
    """The tool's inertia (kg) against a force along a world ``direction`` (unit):
    ``1 / (n^T J M^-1 J^T n)``, with n in the arm's base frame."""
    J = arm.tool_jacobian()[:3]
    n = arm.base_rotation.T @ np.asarray(direction, dtype=float)
    return float(1.0 / (n @ J @ np.linalg.solve(arm.mass_matrix(), J.T) @ n))


def lightest_joint_inertia(arm: Arm) -> float:
    """The smallest diagonal entry of the joint-space mass matrix (kg m^2)."""
    return float(np.diag(arm.mass_matrix()).min())


def elbow_height_mass(arm: Arm) -> float:
    """The elbow's inertia (kg) against a vertical force: ``1 / (J M^-1 J^T)_zz`` of the
    elbow point's Jacobian (eq 15's ``J_red``); 0 for an arm without an elbow."""
    if not arm.has_elbow:
        return 0.0
    J = arm.elbow_jacobian()
    return float(1.0 / (J @ np.linalg.solve(arm.mass_matrix(), J.T))[2, 2])


def peak_force(arm: Arm) -> float:
    """The force (N) the arm's motors can push its tool with along every axis of its base:
    for each axis, the force whose ``J^T f`` (eq 18) first meets a motor's torque limit;
    the smallest of the three, to two significant figures."""
    tau = np.where(arm.torque_limit > 0.0, arm.torque_limit, np.inf)
    loads = np.abs(arm.tool_jacobian()[:3].T) / tau[:, None]  # per unit force, per axis
    return float(f"{1.0 / loads.max(axis=0).max():.2g}")


def check_not_singular(arm: Arm) -> None:
    """Refuse a 6- or 7-joint arm whose tool is at a singularity (at home: its gains could
    not be derived, nor its tool held in every direction)."""
    if arm.n >= 6:
        sigma = np.linalg.svd(arm.tool_jacobian(), compute_uv=False)
        if sigma[-1] <= 1e-6 * sigma[0]:
            raise ConfigError(
                f"arm {arm.prefix!r}: its tool is at a singularity at home (its "
                "Jacobian has lost rank): give it a home pose away from "
                "singularities"
            )
