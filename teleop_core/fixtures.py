"""Artificial walls (virtual fixtures) on the commanded motion: the paper's closing claim.

"The control algorithm could easily be modified to create artificial walls and
surfaces in Cartesian space" (Jansen et al. 1990, section XII). Here an artificial
wall is a box or a half-space in the slave's workspace that the *commanded* tool
point, the mapped master position ``x`` (DESIGN.md), may not enter. Each wall the
command is inside is undone in turn:

    x_c = Pi_k(... Pi_1(x)),    Pi_i(x) = x + d_i n_i

with ``d_i`` the depth of the command inside wall i and ``n_i`` the outward normal of
the face it came in through (the plane of a half-space). The slave is then coupled to
``x_c`` instead of ``x`` (eq 17 with ``e = x_s - x_c``), so it stops at the surface, and
the master carries, besides the coupling, the wall's own spring and damper:

    V = 1/2 e^T K_pm e + sum_i alpha/2 K_i d_i^2,     F_i = alpha max(0, K_i d_i - B_i v_i) n_i

Inside a face each ``Pi_i`` is the projection onto a half-space, a convex set, so
``x_c`` is a continuous, piecewise-linear function of ``x`` with Jacobian
``G = prod (I - n_i n_i^T)``. The master's torque is the exact gradient of V by the chain
rule (``J_c = G J_m`` on the position rows), the damping only dissipates, and the
Lyapunov function gains the terms ``alpha/2 K_i d_i^2``: the energy argument holds as
is. ``alpha`` weights the walls like the environment (eq 28), so an artificial wall of
stiffness K feels, through the master, like an environment wall of stiffness K: the
operator feels ``alpha s K`` per metre of commanded penetration.

A command is kept on the face it entered through, like a god-object proxy (Zilles and
Salisbury 1995), so it cannot pop through a thin box however hard the hand pushes;
the face is let go when the command backs out of it (depth 0), not sooner, so that the
command never jumps (past the box's side the held face acts as its plane).
Pure numpy.
"""

from __future__ import annotations

from typing import NamedTuple

import numpy as np

__all__ = ["Fixture", "Projection", "project"]


class Fixture(NamedTuple):
    """One artificial wall in the slave's base frame (internal form)."""

    wall_id: int
    center: np.ndarray  # (3,) m; a point on the plane for a half-space
    rotation: np.ndarray  # (3, 3) box axes; for a half-space, column 2 is the outward normal
    half: np.ndarray | None  # (3,) m half edge lengths; None for a half-space
    stiffness: float  # N/m
    damping: float  # N s/m


class Projection(NamedTuple):
    point: np.ndarray  # (3,) x_c, the command moved out of every wall (m)
    G: np.ndarray | None  # (3, 3) d x_c / d x; None when no wall moved it (the identity)
    force: np.ndarray  # (3,) N, the walls' force on the commanded point (acts on the master)
    energy: float  # J, sum alpha/2 K_i d_i^2
    faces: dict  # wall id -> (axis, sign) of the face each engaged box is held on
    active: tuple  # (wall_id, depth m, normal (3,), surface point (3,), wall force N) per wall


def _box_face(local: np.ndarray, half: np.ndarray, face):
    """Depth of a box-local point behind a held face, or None once it has backed out.

    The face holds the command until its depth is back to zero, also past the face's side
    extent: letting it go deeper would make the command jump out by the depth, the wall's
    spring vanish and the coupling's stretch by as much (the soak at 177 s: 41 mm behind a
    face, the box's edge passed, 0.87 J made in one tick at any control period). Held, the
    command is the projection onto the face's plane, continuous, and its force the
    gradient of the wall's energy."""
    axis, sign = face
    depth = half[axis] - sign * local[axis]
    return depth if depth > 0.0 else None


def _penetration(x: np.ndarray, f: Fixture, face):
    """(depth, outward normal, face) of the command in one wall, or None outside."""
    local = f.rotation.T @ (x - f.center)
    if f.half is None:
        depth = -local[2]
        return (depth, f.rotation[:, 2], None) if depth > 0.0 else None
    if face is None:
        if np.any(np.abs(local) >= f.half):
            return None
        axis = int(np.argmin(f.half - np.abs(local)))
        face = (axis, 1.0 if local[axis] >= 0.0 else -1.0)
    depth = _box_face(local, f.half, face)
    if depth is None:
        return None
    return depth, face[1] * f.rotation[:, face[0]], face


def project(x, velocity, fixtures, alpha: float, faces: dict | None = None) -> Projection:
    """Move the commanded point ``x`` (m, (3,)) out of every artificial wall, in order.

    ``velocity`` (m/s, (3,)) is the command's, for the walls' damping; ``faces`` the
    faces held since the last tick (``Projection.faces`` of the previous call).
    """
    if not fixtures:
        return Projection(x, None, np.zeros(3), 0.0, {}, ())
    faces = faces or {}
    point, G = np.array(x, dtype=float), np.eye(3)
    force, energy = np.zeros(3), 0.0
    held, active = {}, []
    for f in fixtures:
        hit = _penetration(point, f, faces.get(f.wall_id))
        if hit is None:
            continue
        depth, n, face = hit
        v_n = n @ (G @ velocity)
        push = max(0.0, f.stiffness * depth - f.damping * v_n)  # N, in the slave's workspace
        force += alpha * push * (G.T @ n)
        energy += 0.5 * alpha * f.stiffness * depth * depth
        point = point + depth * n
        G = G - np.outer(n, n @ G)
        if face is not None:
            held[f.wall_id] = face
        active.append((f.wall_id, depth, n, point.copy(), push * n))
    return Projection(point, G if active else None, force, energy, held, tuple(active))
