"""Eq 28 on the slave's own shapes: every capsule and sphere against every wall.

The slave's collision geometry is a chain of capsules (and spheres); a wall is a box
(a half-space is a large one, ``walls.PLANE_BOX``). For each shape near a wall the
deepest point of its axis is found, the wall's force (``walls.contact_force``, eq 28)
acts at the shape's surface there, and it reaches the joints through that point's
Jacobian (eq 25). The torque is the gradient of ``1/2 K d^2``, so the energy argument
of the paper holds for every contact (``tests/test_contact_gradient.py``). Compiled
(``teleop_core.compiled``): the loop runs ``environment``.
"""

from __future__ import annotations

import math

import numpy as np

from teleop_core.compiled import jit
from teleop_core.law.walls import (
    box_distance,
    box_distance_local,
    box_normal,
    contact_force,
    in_box_axes,
)

__all__ = ["KINK_STEP", "environment"]

KINK_STEP = 1e-4  # of a capsule's axis: where ``_ridge`` looks either side of its minimum
Vec3 = tuple[float, float, float]  # a point as scalars (no allocation)
# ``environment``'s arguments: the slave's shapes (geoms, half_length, radius, moving), the
# walls (box_center, box_rotation, box_half, stiffness, damping, covers) and its buffers
# (walls, found, points, forces, depths), as the tick hands them on
ShapeArrays = tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]
WallArrays = tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray, np.ndarray, np.ndarray]
ContactBuffers = tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray, np.ndarray]


@jit
def _face_distance(
    x: np.ndarray, n: np.ndarray, center: np.ndarray, R: np.ndarray, half: np.ndarray
) -> float:
    """The signed distance of point ``x`` to the plane of the box face with outward unit
    normal ``n`` (one of ``+-R[:, i]``)."""
    h = 0.0
    for i in range(3):
        h += half[i] * abs(R[0, i] * n[0] + R[1, i] * n[1] + R[2, i] * n[2])
    return (n[0] * (x[0] - center[0]) + n[1] * (x[1] - center[1]) + n[2] * (x[2] - center[2])) - h


@jit
def _beyond(
    geom_xpos: np.ndarray,
    g: int,
    box_center: np.ndarray,
    box_half: np.ndarray,
    w: int,
    reach: float,
) -> bool:
    """Whether geom ``g``'s centre is farther than ``reach`` from the ball around box ``w``:
    then no point of the shape is near the box. It reads the stacked arrays in place, as
    the many pairs far apart are rejected on every tick (a view per pair cost a
    microsecond a tick)."""
    d, r = 0.0, 0.0
    for i in range(3):
        d += (geom_xpos[g, i] - box_center[w, i]) ** 2
        r += box_half[w, i] ** 2
    return math.sqrt(d) - math.sqrt(r) > reach


@jit
def _deepest(
    a: Vec3, ex: float, ey: float, ez: float, center: np.ndarray, R: np.ndarray, half: np.ndarray
) -> float:
    """Where on a capsule's axis ``a + t e`` (t in [0, 1]) a box's signed distance is least:
    the middle of the golden-section search's last bracket, 4e-6 of the axis wide (the
    distance is convex along a line). The axis in the box's axes is affine in t,
    ``A + t B``, so each look costs three products, not a rotation."""
    A0, A1, A2 = in_box_axes(R, a[0] - center[0], a[1] - center[1], a[2] - center[2])
    B0, B1, B2 = in_box_axes(R, ex, ey, ez)
    h0, h1, h2 = half[0], half[1], half[2]
    golden = 0.5 * (math.sqrt(5.0) - 1.0)
    lo, hi = 0.0, 1.0
    t1, t2 = hi - golden * (hi - lo), lo + golden * (hi - lo)
    f1 = _along(t1, A0, A1, A2, B0, B1, B2, h0, h1, h2)
    f2 = _along(t2, A0, A1, A2, B0, B1, B2, h0, h1, h2)
    for _ in range(26):  # the bracket shrinks to 4e-6 of the segment
        if f1 < f2:  # one new point per step: the other is the last one's
            hi, t2, f2 = t2, t1, f1
            t1 = hi - golden * (hi - lo)
            f1 = _along(t1, A0, A1, A2, B0, B1, B2, h0, h1, h2)
        else:
            lo, t1, f1 = t1, t2, f2
            t2 = lo + golden * (hi - lo)
            f2 = _along(t2, A0, A1, A2, B0, B1, B2, h0, h1, h2)
    return 0.5 * (lo + hi)


@jit
def _along(
    t: float,
    A0: float,
    A1: float,
    A2: float,
    B0: float,
    B1: float,
    B2: float,
    h0: float,
    h1: float,
    h2: float,
) -> float:
    """``walls.box_distance`` at the point ``A + t B`` given in the box's own axes."""
    return box_distance_local(A0 + t * B0, A1 + t * B1, A2 + t * B2, h0, h1, h2)


@jit
def _ridge(
    a: Vec3,
    ex: float,
    ey: float,
    ez: float,
    t: float,
    center: np.ndarray,
    R: np.ndarray,
    half: np.ndarray,
) -> tuple[bool, float, np.ndarray]:
    """Where a capsule's axis ``a + t e`` (``e = b - a``) is deepest in a box when that point
    lies inside on a ridge of the box's signed distance, the plane where two faces are
    equally near; returns (found, t, normal).

    Along the axis the distance is there the larger of two faces', falling on one side of
    the minimum (slope ``s_L = n_L . e < 0``) and rising on the other (``s_R > 0``), so the
    minimum stays on the ridge as the arm moves: it is the crossing of the two faces'
    distances, found exactly here (the golden-section search leaves it some microns off,
    where the V-shaped distance is already microns deeper), and the depth is a smooth
    function of the pose whose gradient is the blend ``lam n_L + (1 - lam) n_R``,
    ``lam = s_R / (s_R - s_L)``, the one normal to the axis (the envelope theorem with the
    minimum kept on the ridge; its length is below 1). Either face's normal alone, which
    ``walls.box_normal`` gives, flipping from tick to tick with the search's last digits, is
    not that gradient: the force was not conservative there, and the sampled loop made
    energy at each flip, however short the period.
    """
    lo, hi = max(t - KINK_STEP, 0.0), min(t + KINK_STEP, 1.0)
    none = np.zeros(3)
    p_lo = np.array([a[0] + lo * ex, a[1] + lo * ey, a[2] + lo * ez])
    p_hi = np.array([a[0] + hi * ex, a[1] + hi * ey, a[2] + hi * ez])
    if box_distance(p_lo[0], p_lo[1], p_lo[2], center, R, half) >= 0.0:
        return False, t, none
    if box_distance(p_hi[0], p_hi[1], p_hi[2], center, R, half) >= 0.0:
        return False, t, none
    n_lo, n_hi = box_normal(p_lo, center, R, half), box_normal(p_hi, center, R, half)
    if n_lo[0] * n_hi[0] + n_lo[1] * n_hi[1] + n_lo[2] * n_hi[2] > 0.5:  # the same face
        return False, t, none
    s_lo = n_lo[0] * ex + n_lo[1] * ey + n_lo[2] * ez
    s_hi = n_hi[0] * ex + n_hi[1] * ey + n_hi[2] * ez
    if not (s_lo < 0.0 < s_hi):
        return False, t, none
    # the two faces' distances are affine in t: where they cross
    gap = _face_distance(p_lo, n_lo, center, R, half) - _face_distance(p_lo, n_hi, center, R, half)
    t_ridge = min(max(lo + gap / (s_hi - s_lo), lo), hi)
    lam = s_hi / (s_hi - s_lo)
    return True, t_ridge, lam * n_lo + (1.0 - lam) * n_hi


@jit(inline=True)  # into tick.evaluate
def environment(
    geom_xpos: np.ndarray,
    geom_xmat: np.ndarray,
    shapes: np.ndarray,
    half_length: np.ndarray,
    radius: np.ndarray,
    moving: np.ndarray,
    xaxis: np.ndarray,
    xanchor: np.ndarray,
    joints: np.ndarray,
    qd_s: np.ndarray,
    box_center: np.ndarray,
    box_rotation: np.ndarray,
    box_half: np.ndarray,
    stiffness: np.ndarray,
    damping: np.ndarray,
    covers: np.ndarray,
    walls: np.ndarray,
    found: np.ndarray,
    points: np.ndarray,
    forces: np.ndarray,
    depths: np.ndarray,
    tau: np.ndarray,
) -> int:
    """Eq 28 for every slave shape (sphere or capsule) in every wall, and its joint torque.

    The deepest point of a capsule's axis in a box minimises the box's signed distance,
    a convex function, along the segment (golden-section search); the penetration is
    ``d = radius - sdf`` there, the normal the distance's gradient (where the deepest point
    lies on a ridge of the distance inside the box, the blend of the two faces' normals
    that is its gradient, ``_ridge``: not unit, and the force is ``push`` times it),
    and the force acts at
    the shape's surface point ``p - radius n`` through that point's Jacobian, eq 18's
    position rows over the ``moving`` joints before the shape. This is the gradient of
    ``1/2 K d^2`` (the envelope theorem), so the energy argument holds; MuJoCo's
    ``mj_geomDistance`` is the test's oracle for d. World frame throughout.
    Fills, for each contact, the wall index, shape index, point, force on the slave and
    depth (arrays with room for every wall and shape), sets ``tau`` (n,) to the summed
    joint torque, and returns the number of contacts.
    """
    tau[:] = 0.0
    count = 0
    for k in range(shapes.shape[0]):
        g = shapes[k]
        reach = half_length[k] + radius[k]
        for w in range(box_center.shape[0]):
            if not covers[w, k] or _beyond(geom_xpos, g, box_center, box_half, w, reach):
                continue
            c = geom_xpos[g]
            C, Rw, H = box_center[w], box_rotation[w], box_half[w]
            if box_distance(c[0], c[1], c[2], C, Rw, H) > reach:  # no point of the shape is near
                continue
            # the axis's end points (scalars while searching: no allocation per pair)
            h, zx, zy, zz = half_length[k], geom_xmat[g, 2], geom_xmat[g, 5], geom_xmat[g, 8]
            a = (c[0] - h * zx, c[1] - h * zy, c[2] - h * zz)
            b = (c[0] + h * zx, c[1] + h * zy, c[2] + h * zz)
            ex, ey, ez = b[0] - a[0], b[1] - a[1], b[2] - a[2]
            f_a = box_distance(a[0], a[1], a[2], C, Rw, H)  # m, at the axis's ends
            f_b = box_distance(a[0] + ex, a[1] + ey, a[2] + ez, C, Rw, H)
            # the distance changes at most as fast as the point moves, so no point of the
            # axis is nearer than this: a shape whose ends are far enough (by more than
            # 1 nm, for rounding) has no contact
            if 0.5 * (f_a + f_b - math.sqrt(ex * ex + ey * ey + ez * ez)) > radius[k] + 1e-9:
                continue
            t, sdf = 0.0, f_a  # a sphere's axis is a point
            if half_length[k] > 0.0:
                t = _deepest(a, ex, ey, ez, C, Rw, H)
                sdf = box_distance(a[0] + t * ex, a[1] + t * ey, a[2] + t * ez, C, Rw, H)
            if f_a <= sdf:  # the minimum is often an end point: take it exactly
                t, sdf = 0.0, f_a
            if f_b <= sdf:
                t, sdf = 1.0, f_b
            depth = radius[k] - sdf
            if depth <= 0.0:
                continue
            p = points[count]  # a + t (b - a), in the contact's row
            p[0], p[1], p[2] = a[0] + t * ex, a[1] + t * ey, a[2] + t * ez
            normal = box_normal(p, C, Rw, H)
            if sdf < 0.0 and 0.0 < t < 1.0:  # inside: on a ridge of the distance?
                ridge, t_ridge, n_ridge = _ridge(a, ex, ey, ez, t, C, Rw, H)
                if ridge:
                    p[0], p[1], p[2] = a[0] + t_ridge * ex, a[1] + t_ridge * ey, a[2] + t_ridge * ez
                    depth = radius[k] - box_distance(p[0], p[1], p[2], C, Rw, H)
                    normal = n_ridge
            size = math.sqrt(normal[0] ** 2 + normal[1] ** 2 + normal[2] ** 2)
            if size > 1e-12:  # the surface point p - radius n / |n|, in place
                scale, towards = radius[k] / size, normal
            else:  # through a slab between opposite faces: the depth does not change
                scale, towards = radius[k], box_normal(p, C, Rw, H)
            point = p
            for i in range(3):
                point[i] -= scale * towards[i]
            J = np.zeros((3, moving[k]))  # the point's, over the joints before the shape
            v = (0.0, 0.0, 0.0)  # its velocity, J qd_s
            for j in range(moving[k]):  # axis x (point - anchor), column by column
                axis, anchor = xaxis[joints[j]], xanchor[joints[j]]
                rx, ry, rz = point[0] - anchor[0], point[1] - anchor[1], point[2] - anchor[2]
                J[0, j] = axis[1] * rz - axis[2] * ry
                J[1, j] = axis[2] * rx - axis[0] * rz
                J[2, j] = axis[0] * ry - axis[1] * rx
                v = (v[0] + J[0, j] * qd_s[j], v[1] + J[1, j] * qd_s[j], v[2] + J[2, j] * qd_s[j])
            v_n = normal[0] * v[0] + normal[1] * v[1] + normal[2] * v[2]  # = -d(depth)/dt
            force = contact_force(depth, v_n, normal, stiffness[w], damping[w, k], forces[count])
            for j in range(moving[k]):  # J^T force
                tau[j] += J[0, j] * force[0] + J[1, j] * force[1] + J[2, j] * force[2]
            walls[count], found[count], depths[count] = w, k, depth
            count += 1
    return count
