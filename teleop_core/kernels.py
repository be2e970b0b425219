"""The control law of one tick, compiled with numba: the hot path of ``Teleoperator``.

The same equations as the readable modules, which stay the reference and are tested
against these (``tests/test_kernels.py``): eqs 5, 11-12 and 21 (``euler_parameters``),
20 and 16-17 (``controller.coupling``), 15 (``controller.redundancy_torque``), 24
(``controller.hand_wrench``), the workspace mapping (``mapping``) and eq 28
(``walls.contact_force``). Written as explicit loops over 3-vectors so that one call
does what would otherwise be some forty small numpy calls; the Python overhead of
those calls, not the arithmetic, was what a tick cost. Conventions as everywhere:
Euler parameters ``wxyz``, positions in m, the error in the slave's base frame.
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

__all__ = ["contact", "environment", "gravity", "law", "map_master", "quat_from_matrix"]


@njit(cache=True)
def _mv(A, x):
    """A @ x by loops (numba's @ would need scipy's BLAS; these are tiny)."""
    out = np.zeros(A.shape[0])
    for i in range(A.shape[0]):
        for j in range(A.shape[1]):
            out[i] += A[i, j] * x[j]
    return out


@njit(cache=True)
def _mtv(A, x):
    """A.T @ x."""
    out = np.zeros(A.shape[1])
    for i in range(A.shape[0]):
        for j in range(A.shape[1]):
            out[j] += A[i, j] * x[i]
    return out


@njit(cache=True)
def _mm(A, B):
    """A @ B."""
    out = np.zeros((A.shape[0], B.shape[1]))
    for i in range(A.shape[0]):
        for k in range(A.shape[1]):
            a = A[i, k]
            for j in range(B.shape[1]):
                out[i, j] += a * B[k, j]
    return out


@njit(cache=True)
def quat_from_matrix(R):
    """Canonical Euler parameters of a rotation matrix, Shepperd's method (inverse of eq 5)."""
    q = np.empty(4)
    trace = R[0, 0] + R[1, 1] + R[2, 2]
    if trace >= R[0, 0] and trace >= R[1, 1] and trace >= R[2, 2]:
        w = 0.5 * math.sqrt(max(1.0 + trace, 0.0))
        f = 0.25 / w
        q[0], q[1], q[2], q[3] = (
            w,
            (R[2, 1] - R[1, 2]) * f,
            (R[0, 2] - R[2, 0]) * f,
            (R[1, 0] - R[0, 1]) * f,
        )
    elif R[0, 0] >= R[1, 1] and R[0, 0] >= R[2, 2]:
        x = 0.5 * math.sqrt(max(1.0 + 2.0 * R[0, 0] - trace, 0.0))
        f = 0.25 / x
        q[0], q[1], q[2], q[3] = (
            (R[2, 1] - R[1, 2]) * f,
            x,
            (R[1, 0] + R[0, 1]) * f,
            (R[2, 0] + R[0, 2]) * f,
        )
    elif R[1, 1] >= R[2, 2]:
        y = 0.5 * math.sqrt(max(1.0 + 2.0 * R[1, 1] - trace, 0.0))
        f = 0.25 / y
        q[0], q[1], q[2], q[3] = (
            (R[0, 2] - R[2, 0]) * f,
            (R[1, 0] + R[0, 1]) * f,
            y,
            (R[2, 1] + R[1, 2]) * f,
        )
    else:
        z = 0.5 * math.sqrt(max(1.0 + 2.0 * R[2, 2] - trace, 0.0))
        f = 0.25 / z
        q[0], q[1], q[2], q[3] = (
            (R[1, 0] - R[0, 1]) * f,
            (R[2, 0] + R[0, 2]) * f,
            (R[2, 1] + R[1, 2]) * f,
            z,
        )
    n = math.sqrt(q[0] * q[0] + q[1] * q[1] + q[2] * q[2] + q[3] * q[3])
    if q[0] < 0.0:
        n = -n
    for i in range(4):
        q[i] /= n
    return q


@njit(cache=True)
def _error_and_W(qm, qs):
    """Eqs 11-12 (short way round) and eq 21 with the matching sign: (de (3,), W (3, 3))."""
    m4, m1, m2, m3 = qm[0], qm[1], qm[2], qm[3]
    s4, s1, s2, s3 = qs[0], qs[1], qs[2], qs[3]
    de4 = m4 * s4 + m1 * s1 + m2 * s2 + m3 * s3
    de = np.empty(3)
    de[0] = m4 * s1 - s4 * m1 - (m2 * s3 - m3 * s2)
    de[1] = m4 * s2 - s4 * m2 - (m3 * s1 - m1 * s3)
    de[2] = m4 * s3 - s4 * m3 - (m1 * s2 - m2 * s1)
    A = np.array([[s4, s3, -s2], [-s3, s4, s1], [s2, -s1, s4]])
    B = np.array([[m4, m3, -m2], [-m3, m4, m1], [m2, -m1, m4]])
    es, em = (s1, s2, s3), (m1, m2, m3)
    W = np.empty((3, 3))
    for i in range(3):
        for j in range(3):
            W[i, j] = 0.5 * (
                es[i] * em[j] + A[i, 0] * B[0, j] + A[i, 1] * B[1, j] + A[i, 2] * B[2, j]
            )
    if de4 < 0.0:
        for i in range(3):
            de[i] = -de[i]
            for j in range(3):
                W[i, j] = -W[i, j]
    return de, W


@njit(cache=True)
def map_master(x_m, R_m, J_mfr, qd_m, offset, sR, R_o, R_tool):
    """The mapping of DESIGN.md: ``x' = o + s R_o x``, ``R' = R_o R R_t``, Jacobian rows
    ``s R_o`` and ``R_o``; returns (x', R', q', J', v' = J'[:3] qd)."""
    x = offset + _mv(sR, x_m)
    R = _mm(_mm(R_o, R_m), R_tool)
    J = np.empty(J_mfr.shape)
    J[:3] = _mm(sR, J_mfr[:3])
    J[3:] = _mm(R_o, J_mfr[3:])
    return x, R, quat_from_matrix(R), J, _mv(J[:3], qd_m)


@njit(cache=True)
def law(x_c, q_c, J_c, G, hold, fix_force, qd_m, x_s, q_s, J_s, qd_s, K_p, K_v, alpha,
        x_m, q_m, J_mfr, x_des, q_des, K_h, B_h, J_elb, x_elb, x_elb_des, K_elb, k_damp,
        grav_m, grav_s, sR, R_o):  # fmt: skip
    """Both controllers (eqs 16-17, 20-21), the elbow (eq 15) and the hand (eq 24).

    ``x_c, q_c, J_c``: the command (the mapped master, moved out of the artificial walls
    by G, or the clutch's hold when ``hold``); ``fix_force`` the walls' force on it.
    Returns tau_master, tau_slave, tau_hand, e, e_dot, F_hand, e_h, reflected, artificial.
    """
    de, W = _error_and_W(q_c, q_s)
    e = np.empty(6)
    e[:3] = x_s - x_c
    e[3:] = de
    Jc = np.empty(J_c.shape)
    if hold:
        Jc[:] = 0.0
    else:
        Jc[:3] = _mm(G, J_c[:3])
        Jc[3:] = _mm(W, J_c[3:])
    Js = np.empty(J_s.shape)
    Js[:3] = J_s[:3]
    Js[3:] = _mm(W, J_s[3:])
    e_dot = _mv(Js, qd_s) - _mv(Jc, qd_m)
    F = K_p * e + K_v * e_dot

    on_master = np.zeros(6)  # the wrench on the mapped master tool
    if not hold:
        on_master[:3] = alpha * _mtv(G, F[:3]) + fix_force
        on_master[3:] = alpha * _mtv(W, F[3:])
    reflected = np.empty(6)  # the same on the master's own tool (power kept)
    reflected[:3] = _mtv(sR, on_master[:3])
    reflected[3:] = _mtv(R_o, on_master[3:])
    artificial = np.zeros(6)
    if not hold:
        artificial[:3] = _mtv(sR, fix_force)
    tau_master = _mtv(J_mfr, reflected) + grav_m

    tau_red = _mtv(J_elb, K_elb * (x_elb_des - x_elb)) - k_damp * qd_s
    tau_slave = grav_s + tau_red - _mtv(Js, F)

    de_h, W_h = _error_and_W(q_m, q_des)
    e_h = np.empty(6)
    e_h[:3] = x_des - x_m
    e_h[3:] = de_h
    spring = K_h * e_h
    F_hand = np.empty(6)
    F_hand[:3] = spring[:3]
    F_hand[3:] = _mtv(W_h, spring[3:])
    F_hand -= B_h * _mv(J_mfr, qd_m)
    tau_hand = _mtv(J_mfr, F_hand)
    return tau_master, tau_slave, tau_hand, e, e_dot, F_hand, e_h, reflected, artificial


@njit(cache=True)
def gravity(axes, anchors, subtree_com, subtree_mass, g):
    """Holding torque of a serial arm: ``tau_j = -z_j . ((c_j - p_j) x M_j g)``, with
    ``c_j, M_j`` the centre of mass and mass of everything from joint j on."""
    n = axes.shape[0]
    tau = np.empty(n)
    for j in range(n):
        lx = subtree_mass[j] * (subtree_com[j, 0] - anchors[j, 0])
        ly = subtree_mass[j] * (subtree_com[j, 1] - anchors[j, 1])
        lz = subtree_mass[j] * (subtree_com[j, 2] - anchors[j, 2])
        cx = axes[j, 1] * lz - axes[j, 2] * ly  # z x l
        cy = axes[j, 2] * lx - axes[j, 0] * lz
        cz = axes[j, 0] * ly - axes[j, 1] * lx
        tau[j] = -(cx * g[0] + cy * g[1] + cz * g[2])
    return tau


@njit(cache=True)
def contact(a, b, dist, center, R, half, J_c, qd_s, stiffness, damping):
    """Eq 28 at one penetration that MuJoCo's distance query found (``dist < 0``).

    ``a, b``: its two surface points (world); the one deeper in the box (centre, axes R,
    half sizes) is on the slave. Returns (point on the slave, force on it (world, N),
    its joint torque ``J_c^T F`` with ``J_c`` the point's position Jacobian in world axes).
    """
    la = _mtv(R, a - center)
    lb = _mtv(R, b - center)
    ma = np.min(half - np.abs(la))
    mb = np.min(half - np.abs(lb))
    deep, surface, local = (a, b, la) if ma >= mb else (b, a, lb)
    gap = surface - deep
    length = math.sqrt(gap[0] * gap[0] + gap[1] * gap[1] + gap[2] * gap[2])
    if length > 1e-9:
        normal = gap / length
    else:  # touching: the face nearest the point
        margin = half - np.abs(local)
        k = np.argmin(margin)
        normal = R[:, k] * (1.0 if local[k] >= 0.0 else -1.0)
    velocity = _mv(J_c, qd_s)
    v_n = normal[0] * velocity[0] + normal[1] * velocity[1] + normal[2] * velocity[2]
    push = max(stiffness * (-dist) - damping * v_n, 0.0)
    force = push * normal
    return deep.copy(), force, _mtv(J_c, force)


@njit(cache=True)
def _box_sdf(px, py, pz, center, R, half):
    """Signed distance (m) of a point to a box (negative inside); no allocation."""
    dx, dy, dz = px - center[0], py - center[1], pz - center[2]
    worst, s = -1e300, 0.0
    for i in range(3):
        q = abs(R[0, i] * dx + R[1, i] * dy + R[2, i] * dz) - half[i]
        worst = max(worst, q)
        if q > 0.0:
            s += q * q
    return worst if worst <= 0.0 else math.sqrt(s)


@njit(cache=True)
def _box_normal(p, center, R, half):
    """The outward gradient of the box's signed distance at a point (unit, world)."""
    local = np.empty(3)
    for i in range(3):
        local[i] = (
            R[0, i] * (p[0] - center[0])
            + R[1, i] * (p[1] - center[1])
            + R[2, i] * (p[2] - center[2])
        )
    q = np.abs(local) - half
    grad = np.zeros(3)
    if q[0] <= 0.0 and q[1] <= 0.0 and q[2] <= 0.0:
        k = np.argmax(q)  # inside: the nearest face
        grad[k] = 1.0 if local[k] >= 0.0 else -1.0
    else:
        for i in range(3):
            if q[i] > 0.0:
                grad[i] = q[i] * (1.0 if local[i] >= 0.0 else -1.0)
        grad /= math.sqrt(grad[0] ** 2 + grad[1] ** 2 + grad[2] ** 2)
    return _mv(R, grad)


@njit(cache=True)
def environment(geom_xpos, geom_xmat, shapes, half_length, radius, moving, axes, anchors, qd_s,
                box_center, box_rotation, box_half, stiffness, damping, covers):  # fmt: skip
    """Eq 28 for every slave shape (sphere or capsule) in every wall, and its joint torque.

    The deepest point of a capsule's axis in a box minimises the box's signed distance,
    a convex function, along the segment (golden-section search); the penetration is
    ``d = radius - sdf`` there, the normal the distance's gradient, and the force acts at
    the shape's surface point ``p - radius n`` through that point's Jacobian, eq 18's
    position rows over the ``moving`` joints before the shape. This is the gradient of
    ``1/2 K d^2`` (the envelope theorem), so the energy argument holds; MuJoCo's
    ``mj_geomDistance`` is the test's oracle for d. World frame throughout.
    Returns (count, wall index, shape index, point, force on the slave, depth, tau (n,)),
    the per-contact arrays filled up to ``count``.
    """
    n = axes.shape[0]
    tau = np.zeros(n)
    room = shapes.shape[0] * box_center.shape[0]
    walls, found = np.empty(room, np.int64), np.empty(room, np.int64)
    points, forces, depths = np.empty((room, 3)), np.empty((room, 3)), np.empty(room)
    count = 0
    golden = 0.5 * (math.sqrt(5.0) - 1.0)
    for k in range(shapes.shape[0]):
        g = shapes[k]
        c = geom_xpos[g]
        axis_z = np.array([geom_xmat[g, 2], geom_xmat[g, 5], geom_xmat[g, 8]])
        a, b = c - half_length[k] * axis_z, c + half_length[k] * axis_z
        reach = half_length[k] + radius[k]
        for w in range(box_center.shape[0]):
            if not covers[w, k]:
                continue
            C, Rw, H = box_center[w], box_rotation[w], box_half[w]
            if _box_sdf(c[0], c[1], c[2], C, Rw, H) > reach:  # no point of the shape is near
                continue
            lo, hi = 0.0, 1.0
            ex, ey, ez = b[0] - a[0], b[1] - a[1], b[2] - a[2]
            if half_length[k] > 0.0:
                for _ in range(36):  # the bracket shrinks to 3e-8 of the segment
                    t1 = hi - golden * (hi - lo)
                    t2 = lo + golden * (hi - lo)
                    f1 = _box_sdf(a[0] + t1 * ex, a[1] + t1 * ey, a[2] + t1 * ez, C, Rw, H)
                    f2 = _box_sdf(a[0] + t2 * ex, a[1] + t2 * ey, a[2] + t2 * ez, C, Rw, H)
                    if f1 < f2:
                        hi = t2
                    else:
                        lo = t1
            t = 0.5 * (lo + hi)
            sdf = _box_sdf(a[0] + t * ex, a[1] + t * ey, a[2] + t * ez, C, Rw, H)
            for end in (0.0, 1.0):  # the minimum is often an end point: take it exactly
                f = _box_sdf(a[0] + end * ex, a[1] + end * ey, a[2] + end * ez, C, Rw, H)
                if f <= sdf:
                    t, sdf = end, f
            p = a + t * (b - a)
            depth = radius[k] - sdf
            if depth <= 0.0:
                continue
            normal = _box_normal(p, C, Rw, H)
            point = p - radius[k] * normal
            J = np.zeros((3, n))
            for j in range(moving[k]):
                r = point - anchors[j]
                J[0, j] = axes[j, 1] * r[2] - axes[j, 2] * r[1]
                J[1, j] = axes[j, 2] * r[0] - axes[j, 0] * r[2]
                J[2, j] = axes[j, 0] * r[1] - axes[j, 1] * r[0]
            v = _mv(J, qd_s)
            v_n = normal[0] * v[0] + normal[1] * v[1] + normal[2] * v[2]
            push = max(stiffness[w] * depth - damping[w, k] * v_n, 0.0)
            force = push * normal
            tau += _mtv(J, force)
            walls[count], found[count], depths[count] = w, k, depth
            points[count], forces[count] = point, force
            count += 1
    return count, walls, found, points, forces, depths, tau


_WARM = False


def warm_up() -> None:
    """Compile (or load from numba's cache) every kernel now, with the types the loop uses,
    so that the first tick, or the first wall, does not stall a real-time loop."""
    global _WARM
    if _WARM:
        return
    f3, f33, f6, f7 = np.zeros(3), np.eye(3), np.zeros(6), np.zeros(7)
    J6, J7, J3 = np.zeros((6, 6)), np.zeros((6, 7)), np.zeros((3, 7))
    q = np.array([1.0, 0.0, 0.0, 0.0])
    quat_from_matrix(f33)
    map_master(f3, f33, J6, f6, f3, f33, f33, f33)
    law(f3, q, J6, f33, False, f3, f6, f3, q, J7, f7, f6, f6, 1.0, f3, q, J6, f3, q, f6, f6,
        J3, f3, f3, f3, 1.0, f6, f7, f33, f33)  # fmt: skip
    gravity(np.zeros((7, 3)), np.zeros((7, 3)), np.zeros((7, 3)), f7, f3)
    contact(f3, f3, -0.001, f3, f33, np.ones(3), J3, f7, 1.0, 1.0)
    environment(np.zeros((2, 3)), np.tile(f33.ravel(), (2, 1)), np.zeros(1, np.int64), np.zeros(1),
                np.ones(1), np.ones(1, np.int64), np.zeros((7, 3)), np.zeros((7, 3)), f7,
                np.zeros((1, 3)), np.zeros((1, 3, 3)), np.ones((1, 3)), np.ones(1), np.ones((1, 1)),
                np.ones((1, 1), dtype=np.bool_))  # fmt: skip
    _WARM = True
