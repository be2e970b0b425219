"""Artificial walls (virtual fixtures) on the commanded motion: the paper's closing claim.

"The control algorithm could easily be modified to create artificial walls and
surfaces in Cartesian space" (Jansen et al. 1990, section XII). Here an artificial
wall is a box or a half-space in the slave's workspace that the *commanded* tool
point, the mapped master position ``x`` (docs/design.md), may not enter. Each wall the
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

``project_walls`` is the compiled form the loop runs, on the walls stacked as arrays
(``FixtureArrays``); ``project`` is the same for a tuple of ``Fixture``.
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import NamedTuple

import numpy as np
from numpy.typing import ArrayLike

from teleop_core.compiled import jit, mtv, mv

__all__ = ["ACTIVE_SIZE", "Fixture", "FixtureArrays", "Projection", "project", "project_walls"]

ACTIVE_SIZE = 11  # a row of ``project_walls``' ``active``: wall row, depth, n, point, force
# wall id -> (axis, sign) of the face an engaged box is held on (``Projection.faces``)
Faces = dict[int, tuple[int, float]]
# an engaged wall: its id, depth (m), normal (3,), surface point (3,) and force (N, (3,))
Engaged = tuple[int, float, np.ndarray, np.ndarray, np.ndarray]


class Fixture(NamedTuple):
    """One artificial wall in the slave's base frame (internal form)."""

    wall_id: int
    center: np.ndarray  # (3,) m; a point on the plane for a half-space
    rotation: np.ndarray  # (3, 3) box axes; for a half-space, column 2 is the outward normal
    half: np.ndarray | None  # (3,) m half edge lengths; None for a half-space
    stiffness: float  # N/m
    damping: float  # N s/m


class FixtureArrays(NamedTuple):
    """Fixtures stacked for ``project_walls`` (k walls, in order)."""

    center: np.ndarray  # (k, 3) m
    rotation: np.ndarray  # (k, 3, 3)
    half: np.ndarray  # (k, 3) m; ignored for a half-space
    plane: np.ndarray  # (k,) bool: a half-space
    stiffness: np.ndarray  # (k,) N/m
    damping: np.ndarray  # (k,) N s/m

    @classmethod
    def of(cls, fixtures: Sequence[Fixture]) -> FixtureArrays:
        k = len(fixtures)
        return cls(
            np.array([f.center for f in fixtures], dtype=float).reshape(k, 3),
            np.array([f.rotation for f in fixtures], dtype=float).reshape(k, 3, 3),
            np.array(
                [np.zeros(3) if f.half is None else f.half for f in fixtures], dtype=float
            ).reshape(k, 3),
            np.array([f.half is None for f in fixtures], dtype=np.bool_).reshape(k),
            np.array([f.stiffness for f in fixtures], dtype=float).reshape(k),
            np.array([f.damping for f in fixtures], dtype=float).reshape(k),
        )


class Projection(NamedTuple):
    point: np.ndarray  # (3,) x_c, the command moved out of every wall (m)
    G: np.ndarray | None  # (3, 3) d x_c / d x; None when no wall moved it (the identity)
    force: np.ndarray  # (3,) N, the walls' force on the commanded point (acts on the master)
    energy: float  # J, sum alpha/2 K_i d_i^2
    faces: Faces  # wall id -> (axis, sign) of the face each engaged box is held on
    active: tuple[
        Engaged, ...
    ]  # (wall_id, depth m, normal (3,), surface point (3,), wall force N) per wall


@jit
def _penetration(
    x: np.ndarray,
    center: np.ndarray,
    R: np.ndarray,
    half: np.ndarray,
    plane: bool,
    face: np.ndarray,
) -> tuple[float, np.ndarray, int, float]:
    """(depth, outward normal, face axis, face sign) of the command in one wall; depth <= 0
    outside. ``face`` (2,): the held face's (axis, sign), axis -1 for none.

    A held face holds the command until its depth is back to zero, also past the face's
    side extent: letting it go deeper would make the command jump out by the depth, the
    wall's spring vanish and the coupling's stretch by as much (the soak at 177 s: 41 mm
    behind a face, the box's edge passed, 0.87 J made in one tick at any control period).
    Held, the command is the projection onto the face's plane, continuous, and its force
    the gradient of the wall's energy."""
    local = mtv(R, x - center)
    if plane:
        return -local[2], R[:, 2].copy(), -1, 0.0
    axis, sign = int(face[0]), face[1]
    if axis < 0:
        best = np.inf
        for i in range(3):
            margin = half[i] - abs(local[i])
            if margin <= 0.0:
                return 0.0, np.zeros(3), -1, 0.0
            if margin < best:
                best, axis = margin, i
        sign = 1.0 if local[axis] >= 0.0 else -1.0
    return half[axis] - sign * local[axis], sign * R[:, axis], axis, sign


@jit(inline=True)  # into tick.evaluate
def project_walls(
    x: np.ndarray,
    velocity: np.ndarray,
    center: np.ndarray,
    rotation: np.ndarray,
    half: np.ndarray,
    plane: np.ndarray,
    stiffness: np.ndarray,
    damping: np.ndarray,
    alpha: float,
    faces: np.ndarray,
    held: np.ndarray,
    active: np.ndarray,
    out: tuple[np.ndarray, np.ndarray, np.ndarray] | None = None,
) -> tuple[np.ndarray, np.ndarray, np.ndarray, float, int]:
    """Move the commanded point ``x`` (m, (3,)) out of every artificial wall, in order.

    ``velocity`` (m/s, (3,)) is the command's, for the walls' damping; walls as
    ``FixtureArrays``; ``faces`` (k, 2) the faces held since the last tick (axis -1: none),
    ``held`` (k, 2) receives this tick's; ``active`` (k, ACTIVE_SIZE) receives a row per
    wall the command is in: its row, depth, normal, surface point and wall force (N).
    Returns ``(x_c, G, force on the command (N), energy (J), rows of active)``; the first
    three into ``out`` ((3,), (3, 3), (3,)) if given.
    """
    if out is None:
        point, G, force = np.empty(3), np.empty((3, 3)), np.empty(3)
    else:
        point, G, force = out
    energy, count = 0.0, 0
    for i in range(3):
        point[i], force[i] = x[i], 0.0
        for j in range(3):
            G[i, j] = 1.0 if i == j else 0.0
    held[:, 0] = -1.0
    held[:, 1] = 0.0
    for w in range(center.shape[0]):
        depth, n, axis, sign = _penetration(
            point, center[w], rotation[w], half[w], plane[w], faces[w]
        )
        if depth <= 0.0:
            continue
        v = mv(G, velocity)
        v_n = n[0] * v[0] + n[1] * v[1] + n[2] * v[2]
        push = max(0.0, stiffness[w] * depth - damping[w] * v_n)  # N, in the slave's workspace
        Gn = mtv(G, n)
        energy += 0.5 * alpha * stiffness[w] * depth * depth
        held[w, 0], held[w, 1] = axis, sign
        active[count, 0], active[count, 1] = w, depth
        for i in range(3):  # in place: force += alpha push G^T n, x += depth n, G -= n (G^T n)^T
            force[i] += alpha * push * Gn[i]
            point[i] += depth * n[i]
            for j in range(3):
                G[i, j] -= n[i] * Gn[j]
            active[count, 2 + i], active[count, 5 + i] = n[i], point[i]
            active[count, 8 + i] = push * n[i]
        count += 1
    return point, G, force, energy, count


def project(
    x: ArrayLike,
    velocity: ArrayLike | None,
    fixtures: Sequence[Fixture],
    alpha: float,
    faces: Faces | None = None,
) -> Projection:
    """``project_walls`` on a tuple of ``Fixture``: the command ``x`` (m, (3,)) moved out of
    every artificial wall, in order; ``faces`` the faces held since the last tick
    (``Projection.faces`` of the previous call)."""
    if not fixtures:
        return Projection(np.asarray(x, dtype=float), None, np.zeros(3), 0.0, {}, ())
    faces = faces or {}
    k = len(fixtures)
    given = np.array([faces.get(f.wall_id, (-1, 0.0)) for f in fixtures], dtype=float)
    held, active = np.zeros((k, 2)), np.zeros((k, ACTIVE_SIZE))
    velocity = np.zeros(3) if velocity is None else np.asarray(velocity, dtype=float)
    point, G, force, energy, count = project_walls(
        np.asarray(x, dtype=float),
        velocity,
        *FixtureArrays.of(fixtures),
        float(alpha),
        given,
        held,
        active,
    )
    faces_out = {
        f.wall_id: (int(held[i, 0]), float(held[i, 1]))
        for i, f in enumerate(fixtures)
        if held[i, 0] >= 0
    }
    rows = tuple(
        (fixtures[int(a[0])].wall_id, float(a[1]), a[2:5].copy(), a[5:8].copy(), a[8:11].copy())
        for a in active[:count]
    )
    return Projection(point, G if count else None, force, energy, faces_out, rows)
