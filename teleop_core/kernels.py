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

__all__ = [
    "actuate",
    "environment",
    "evaluate",
    "gravity",
    "law",
    "limit",
    "map_master",
    "pack",
    "quat_from_matrix",
]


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
    # W = 1/2 [eS eM^T + A B], A = eS4 I - skew(eS), B = eM4 I - skew(eM), written out
    A00, A01, A02, A10, A11, A12, A20, A21, A22 = s4, s3, -s2, -s3, s4, s1, s2, -s1, s4
    B00, B01, B02, B10, B11, B12, B20, B21, B22 = m4, m3, -m2, -m3, m4, m1, m2, -m1, m4
    h = 0.5 if de4 >= 0.0 else -0.5  # the short-way flip of de flips W too
    W = np.empty((3, 3))
    W[0, 0] = h * (s1 * m1 + A00 * B00 + A01 * B10 + A02 * B20)
    W[0, 1] = h * (s1 * m2 + A00 * B01 + A01 * B11 + A02 * B21)
    W[0, 2] = h * (s1 * m3 + A00 * B02 + A01 * B12 + A02 * B22)
    W[1, 0] = h * (s2 * m1 + A10 * B00 + A11 * B10 + A12 * B20)
    W[1, 1] = h * (s2 * m2 + A10 * B01 + A11 * B11 + A12 * B21)
    W[1, 2] = h * (s2 * m3 + A10 * B02 + A11 * B12 + A12 * B22)
    W[2, 0] = h * (s3 * m1 + A20 * B00 + A21 * B10 + A22 * B20)
    W[2, 1] = h * (s3 * m2 + A20 * B01 + A21 * B11 + A22 * B21)
    W[2, 2] = h * (s3 * m3 + A20 * B02 + A21 * B12 + A22 * B22)
    if de4 < 0.0:
        de[0], de[1], de[2] = -de[0], -de[1], -de[2]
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
        x_m, q_m, J_mfr, x_des, q_des, K_h, B_h, peak_h, J_elb, x_elb, x_elb_des, K_elb, k_damp,
        grav_m, grav_s, sR, R_o):  # fmt: skip
    """Both controllers (eqs 16-17, 20-21), the elbow (eq 15) and the hand (eq 24), held to
    ``peak_h`` (force N, moment N m) as ``controller.hand_wrench`` holds it.

    ``x_c, q_c, J_c``: the command (the mapped master, moved out of the artificial walls
    by G, or the clutch's hold when ``hold``); ``fix_force`` the walls' force on it.
    Returns tau_master, tau_slave, tau_hand, e, e_dot, F_hand, e_h, reflected, artificial,
    and 1.0 if the hand's bound acted (else 0.0).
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
    force, held_f = _held(K_h[:3] * e_h[:3], peak_h[0])
    spring_rot, held_m = _held(K_h[3:] * e_h[3:], 2.0 * peak_h[1])
    moment = _mtv(W_h, spring_rot)
    damper = -B_h * _mv(J_mfr, qd_m)
    share_f = _damper_share(force, damper[:3], peak_h[0])
    share_m = _damper_share(moment, damper[3:], peak_h[1])
    F_hand = np.empty(6)
    F_hand[:3] = force + share_f * damper[:3]
    F_hand[3:] = moment + share_m * damper[3:]
    tau_hand = _mtv(J_mfr, F_hand)
    limited = 1.0 if held_f or held_m or share_f < 1.0 or share_m < 1.0 else 0.0
    return tau_master, tau_slave, tau_hand, e, e_dot, F_hand, e_h, reflected, artificial, limited


@njit(cache=True)
def _held(force, peak):
    """``controller.held_spring``: ``force`` held to the magnitude ``peak``, and whether."""
    size = math.sqrt(force[0] * force[0] + force[1] * force[1] + force[2] * force[2])
    if size <= peak:
        return force, False
    return force * (peak / size), True


@njit(cache=True)
def _damper_share(spring, damper, peak):
    """``controller.damper_share``: the share of ``damper`` that fits under ``peak``."""
    total = spring + damper
    a = damper[0] * damper[0] + damper[1] * damper[1] + damper[2] * damper[2]
    if total[0] * total[0] + total[1] * total[1] + total[2] * total[2] <= peak * peak or a == 0.0:
        return 1.0
    b = spring[0] * damper[0] + spring[1] * damper[1] + spring[2] * damper[2]
    c = spring[0] * spring[0] + spring[1] * spring[1] + spring[2] * spring[2] - peak * peak
    return max(0.0, (-b + math.sqrt(max(b * b - a * c, 0.0))) / a)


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


KINK_STEP = 1e-4  # of a capsule's axis: where ``_ridge`` looks either side of its minimum


@njit(cache=True)
def _face_distance(x, n, center, R, half):
    """The signed distance of point ``x`` to the plane of the box face with outward unit
    normal ``n`` (one of ``+-R[:, i]``)."""
    h = 0.0
    for i in range(3):
        h += half[i] * abs(R[0, i] * n[0] + R[1, i] * n[1] + R[2, i] * n[2])
    return (n[0] * (x[0] - center[0]) + n[1] * (x[1] - center[1]) + n[2] * (x[2] - center[2])) - h


@njit(cache=True)
def _ridge(a, ex, ey, ez, t, center, R, half):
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
    ``_box_normal`` gives, flipping from tick to tick with the search's last digits, is
    not that gradient: the force was not conservative there, and the sampled loop made
    energy at each flip, however short the period.
    """
    lo, hi = max(t - KINK_STEP, 0.0), min(t + KINK_STEP, 1.0)
    none = np.zeros(3)
    p_lo = np.array([a[0] + lo * ex, a[1] + lo * ey, a[2] + lo * ez])
    p_hi = np.array([a[0] + hi * ex, a[1] + hi * ey, a[2] + hi * ez])
    if _box_sdf(p_lo[0], p_lo[1], p_lo[2], center, R, half) >= 0.0:
        return False, t, none
    if _box_sdf(p_hi[0], p_hi[1], p_hi[2], center, R, half) >= 0.0:
        return False, t, none
    n_lo, n_hi = _box_normal(p_lo, center, R, half), _box_normal(p_hi, center, R, half)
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


@njit(cache=True)
def environment(geom_xpos, geom_xmat, shapes, half_length, radius, moving, xaxis, xanchor, joints, qd_s,
                box_center, box_rotation, box_half, stiffness, damping, covers, walls, found,
                points, forces, depths, tau):  # fmt: skip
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
    n = joints.shape[0]
    axes, anchors = xaxis[joints], xanchor[joints]
    tau[:] = 0.0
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
                t1, t2 = hi - golden * (hi - lo), lo + golden * (hi - lo)
                f1 = _box_sdf(a[0] + t1 * ex, a[1] + t1 * ey, a[2] + t1 * ez, C, Rw, H)
                f2 = _box_sdf(a[0] + t2 * ex, a[1] + t2 * ey, a[2] + t2 * ez, C, Rw, H)
                for _ in range(26):  # the bracket shrinks to 4e-6 of the segment
                    if f1 < f2:  # one new point per step: the other is the last one's
                        hi, t2, f2 = t2, t1, f1
                        t1 = hi - golden * (hi - lo)
                        f1 = _box_sdf(a[0] + t1 * ex, a[1] + t1 * ey, a[2] + t1 * ez, C, Rw, H)
                    else:
                        lo, t1, f1 = t1, t2, f2
                        t2 = lo + golden * (hi - lo)
                        f2 = _box_sdf(a[0] + t2 * ex, a[1] + t2 * ey, a[2] + t2 * ez, C, Rw, H)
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
            if sdf < 0.0 and 0.0 < t < 1.0:  # inside: on a ridge of the distance?
                ridge, t_ridge, n_ridge = _ridge(a, ex, ey, ez, t, C, Rw, H)
                if ridge:
                    p = a + t_ridge * (b - a)
                    depth = radius[k] - _box_sdf(p[0], p[1], p[2], C, Rw, H)
                    normal = n_ridge
            size = math.sqrt(normal[0] ** 2 + normal[1] ** 2 + normal[2] ** 2)
            if size > 1e-12:
                point = p - (radius[k] / size) * normal
            else:  # through a slab between opposite faces: the depth does not change
                point = p - radius[k] * _box_normal(p, C, Rw, H)
            J = np.zeros((3, n))
            for j in range(moving[k]):
                r = point - anchors[j]
                J[0, j] = axes[j, 1] * r[2] - axes[j, 2] * r[1]
                J[1, j] = axes[j, 2] * r[0] - axes[j, 0] * r[2]
                J[2, j] = axes[j, 0] * r[1] - axes[j, 1] * r[0]
            v = _mv(J, qd_s)
            v_n = normal[0] * v[0] + normal[1] * v[1] + normal[2] * v[2]  # = -d(depth)/dt
            push = max(stiffness[w] * depth - damping[w, k] * v_n, 0.0)
            force = push * normal
            tau += _mtv(J, force)
            walls[count], found[count], depths[count] = w, k, depth
            points[count], forces[count] = point, force
            count += 1
    return count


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
        np.ones(2), J3, f3, f3, f3, 1.0, f6, f7, f33, f33)  # fmt: skip
    gravity(np.zeros((7, 3)), np.zeros((7, 3)), np.zeros((7, 3)), f7, f3)
    environment(np.zeros((2, 3)), np.tile(f33.ravel(), (2, 1)), np.zeros(1, np.int64), np.zeros(1),
                np.ones(1), np.ones(1, np.int64), np.zeros((7, 3)), np.zeros((7, 3)),
                np.arange(7, dtype=np.int64), f7,
                np.zeros((1, 3)), np.zeros((1, 3, 3)), np.ones((1, 3)), np.ones(1), np.ones((1, 1)),
                np.ones((1, 1), dtype=np.bool_), np.zeros(1, np.int64), np.zeros(1, np.int64),
                np.zeros((1, 3)), np.zeros((1, 3)), np.zeros(1), np.zeros(7))  # fmt: skip
    out = np.zeros(O_SIZE)
    write_law(out, f6, f7, f6, f6, f6, f6, f6, f6, f6, 0.0)
    limit(out, np.zeros(O_SIZE), True, np.ones(L_SIZE), 1e-3, 1.0, np.zeros(13),
          np.array([0, 0, 0, 0, 6, 6, 7], np.int64))  # fmt: skip
    actuate(out, np.zeros(12), np.zeros(13), np.array([0, 0, 0, 0, 6, 6, 7], np.int64),
            np.ones(6, np.bool_), False)  # fmt: skip
    ints = np.zeros(22, np.int64)
    ints[4], ints[6] = 6, 7
    evaluate(np.zeros((3, 3)), np.tile(f33.ravel(), (3, 1)), np.zeros(13), np.zeros((15, 13)),
             np.zeros((13, 3)), np.zeros((13, 3)), np.zeros((20, 3)), ints, np.zeros(P_SIZE), out)  # fmt: skip
    _WARM = True


# Where ``evaluate`` writes its results in one float64 array (6-joint master, 7-joint slave).
O_TAU_M, O_TAU_S, O_TAU_H, O_TAU_ENV = 0, 6, 13, 19
O_E, O_EDOT, O_FH, O_EH, O_REFL, O_ART = 26, 32, 38, 44, 50, 56
O_XMAP, O_QMAP, O_EELB, O_QDM, O_QDS, O_XCMD = 62, 65, 69, 72, 78, 85
O_GRAV_M, O_GRAV_S = 88, 94  # the gravity torques inside O_TAU_M and O_TAU_S
O_FLAGS, O_PORT, O_LAW, O_Q = 101, 102, 103, 116  # ``limit``'s: see there
O_TAU_NS = 129  # 7: the null-space elbow torque inside O_TAU_S, left out of the port work
O_HAND_HELD = 136  # 1.0 when the hand's bound acted (``law``)
O_SIZE = 137

# The packed limits of ``limit`` (13 = the master's 6 joints, then the slave's 7).
L_TAU, L_RATE, L_QD, L_DAMP, L_FORCE = 0, 13, 26, 39, 52
L_PORT = 53  # 13 weights of the port work, the Lyapunov function's: 1 (master), alpha (slave)
L_SIZE = 66
# The bits of ``limit``'s result: which limits acted.
LIMIT_TORQUE_MASTER, LIMIT_TORQUE_SLAVE, LIMIT_TORQUE_RATE = 1, 2, 4
LIMIT_REFLECTED_FORCE, LIMIT_VELOCITY, LIMIT_HAND = 8, 16, 32

# The packed parameters of ``evaluate``: offsets into one float64 array (see ``pack``).
P_BASE_M, P_BASE_S, P_OFFSET, P_SR, P_RO, P_RT = 0, 3, 6, 9, 18, 27
P_KP, P_KV, P_ALPHA, P_KH, P_BH, P_KELB, P_KDAMP = 36, 42, 48, 49, 55, 61, 64
P_ELB_DES, P_XDES, P_QDES, P_MASS, P_G, P_PEAK_H = 65, 68, 71, 75, 82, 85
P_SIZE = 87


def pack(p_base_m, p_base_s, mapping, K_p, K_v, alpha, K_h, B_h, peak_h, K_elb, k_damp, x_elb_des,
         x_des, q_des, subtree_mass, gravity) -> np.ndarray:  # fmt: skip
    """Every number ``evaluate`` needs besides the plant's state, in one array."""
    out = np.empty(P_SIZE)
    out[P_BASE_M : P_BASE_M + 3], out[P_BASE_S : P_BASE_S + 3] = p_base_m, p_base_s
    out[P_OFFSET : P_OFFSET + 3] = mapping.offset
    out[P_SR : P_SR + 9] = mapping.scaled_rotation.ravel()
    out[P_RO : P_RO + 9] = mapping.rotation_matrix.ravel()
    out[P_RT : P_RT + 9] = mapping.tool_rotation_matrix.ravel()
    out[P_KP : P_KP + 6], out[P_KV : P_KV + 6], out[P_ALPHA] = K_p, K_v, alpha
    out[P_KH : P_KH + 6], out[P_BH : P_BH + 6], out[P_PEAK_H : P_PEAK_H + 2] = K_h, B_h, peak_h
    out[P_KELB : P_KELB + 3], out[P_KDAMP] = K_elb, k_damp
    out[P_ELB_DES : P_ELB_DES + 3], out[P_XDES : P_XDES + 3] = x_elb_des, x_des
    out[P_QDES : P_QDES + 4], out[P_MASS : P_MASS + 7], out[P_G : P_G + 3] = (
        q_des,
        subtree_mass,
        gravity,
    )
    return out


@njit(cache=True)
def evaluate(site_xpos, site_xmat, qvel, jac, xaxis, xanchor, subtree_com, ints, params, out):
    """The whole default tick from MuJoCo's arrays: ``map_master``, ``law`` and ``gravity``
    in one call, for the common case (Euler parameters, no artificial wall, no clutch,
    bases aligned with the world, the master counterbalanced, a 7-joint slave).

    ``jac`` (15, nv): MuJoCo's site Jacobians, rows 0-5 the master's tool, 6-11 the
    slave's, 12-14 the slave's elbow; ``ints``: tool and elbow site ids, the first dof
    and dof count of each arm, the elbow's joint count, the slave's joint and body ids;
    ``params``: see ``pack``. Writes into ``out`` (``O_SIZE``, layout ``O_*``): ``law``'s
    results, the mapped master's position and Euler parameters, the elbow's error
    ``x_elb_des - x_elb``, both arms' joint rates and the command (the mapped master).
    Returning one array rather than fourteen is what makes this call cheap.
    """
    site_m, site_s, site_e = ints[0], ints[1], ints[2]
    m0, nm, s0, ns, n_elb = ints[3], ints[4], ints[5], ints[6], ints[7]
    joints, bodies = ints[8 : 8 + ns], ints[8 + ns : 8 + 2 * ns]
    P = params
    x_m = site_xpos[site_m] - P[P_BASE_M : P_BASE_M + 3]
    x_s = site_xpos[site_s] - P[P_BASE_S : P_BASE_S + 3]
    x_elb = site_xpos[site_e] - P[P_BASE_S : P_BASE_S + 3]
    R_m = site_xmat[site_m].reshape(3, 3)
    R_s = site_xmat[site_s].reshape(3, 3)
    q_m, q_s = quat_from_matrix(R_m), quat_from_matrix(R_s)
    qd_m, qd_s = qvel[m0 : m0 + nm].copy(), qvel[s0 : s0 + ns].copy()
    J_mfr = jac[0:6, m0 : m0 + nm].copy()
    J_sfr = jac[6:12, s0 : s0 + ns].copy()
    J_elb = jac[12:15, s0 : s0 + ns].copy()
    J_elb[:, n_elb:] = 0.0
    sR = P[P_SR : P_SR + 9].reshape(3, 3)
    R_o = P[P_RO : P_RO + 9].reshape(3, 3)
    x_c, _, q_c, J_c, _ = map_master(x_m, R_m, J_mfr, qd_m, P[P_OFFSET : P_OFFSET + 3], sR, R_o,
                                     P[P_RT : P_RT + 9].reshape(3, 3))  # fmt: skip
    grav_s = gravity(xaxis[joints], xanchor[joints], subtree_com[bodies], P[P_MASS : P_MASS + ns],
                     P[P_G : P_G + 3])  # fmt: skip
    law_out = law(x_c, q_c, J_c, np.eye(3), False, np.zeros(3), qd_m, x_s, q_s, J_sfr, qd_s,
              P[P_KP : P_KP + 6], P[P_KV : P_KV + 6], P[P_ALPHA], x_m, q_m, J_mfr,
              P[P_XDES : P_XDES + 3], P[P_QDES : P_QDES + 4], P[P_KH : P_KH + 6],
              P[P_BH : P_BH + 6], P[P_PEAK_H : P_PEAK_H + 2], J_elb, x_elb,
              P[P_ELB_DES : P_ELB_DES + 3],
              P[P_KELB : P_KELB + 3], P[P_KDAMP], np.zeros(nm), grav_s, sR, R_o)  # fmt: skip
    write_law(out, *law_out)
    out[O_XMAP : O_XMAP + 3], out[O_QMAP : O_QMAP + 4] = x_c, q_c
    out[O_EELB : O_EELB + 3] = P[P_ELB_DES : P_ELB_DES + 3] - x_elb
    out[O_QDM : O_QDM + 6], out[O_QDS : O_QDS + 7], out[O_XCMD : O_XCMD + 3] = qd_m, qd_s, x_c
    out[O_GRAV_M : O_GRAV_M + 6], out[O_GRAV_S : O_GRAV_S + 7] = 0.0, grav_s
    out[O_TAU_NS : O_TAU_NS + 7] = 0.0


@njit(cache=True)
def limit(out, previous, has_previous, lim, T, scale, qpos, ints):
    """The actuator and operator limits, and the safe stop, on one tick's torques in ``out``.

    In this order, each on what the one before left:

    1. the force reflected to the operator (``O_REFL``): at most ``lim[L_FORCE]`` N; the
       master's law torque (``O_TAU_M`` less gravity) and the reflected wrench are scaled
       down together, so the operator feels at most that and the direction is kept;
    2. the safe stop: the law's torques of both arms and the hand's scaled by ``scale``
       (1 running, ramped to 0 when stopping), and damping ``-lim[L_DAMP] qd`` added
       while ``scale < 1``; gravity is always held;
    3. joint velocities: above ``lim[L_QD]`` a braking torque
       ``-lim[L_DAMP] (qd - qd_max sign qd)``;
    4. joint torques: at most ``lim[L_TAU]``;
    5. torque rate: at most ``lim[L_RATE] T`` from the torques applied last tick (the
       ``out`` of that tick, ``previous``), when ``has_previous``.

    Writes the torques applied into ``out`` (the law's into ``O_LAW``), the bits
    ``LIMIT_*`` of the limits that acted into ``out[O_FLAGS]``, the joint angles into
    ``O_Q``, and into ``out[O_PORT]`` the work (J) that the last tick's virtual elements
    (the law less gravity and any null-space elbow torque, the hand, the walls) did on
    the arms through their held torques: ``sum_j w_j (tau_law - g + tau_ext)_j (q_j -
    q_j,last)``, exact for torques held over the tick, with the weights ``lim[L_PORT]``
    of the Lyapunov function (1 on the master, alpha on the slave). ``tau_law`` is the
    law's torque before the limits, on every joint, the passive wrist roll's too (the
    plant drops it, after the law): the coupling spring's energy changes with every
    joint, so its port does too. The energy watchdog is built on it. ``ints`` as for
    ``evaluate``.
    """
    m0, s0 = ints[3], ints[5]
    port = 0.0
    for j in range(13):
        if j < 6:
            i, g, x, w_ext = m0 + j, O_GRAV_M + j, O_TAU_H + j, 1.0
        else:
            i, g, x, w_ext = s0 + j - 6, O_GRAV_S + j - 6, O_TAU_ENV + j - 6, lim[L_PORT + j]
        out[O_Q + j] = qpos[i]
        if has_previous:
            own = previous[O_LAW + j] - previous[g]
            if j >= 6:
                own -= previous[O_TAU_NS + j - 6]
            held = lim[L_PORT + j] * own + w_ext * previous[x]
            port += held * (qpos[i] - previous[O_Q + j])
    out[O_PORT] = port
    flags = 0
    F = out[O_REFL : O_REFL + 3]
    f = math.sqrt(F[0] * F[0] + F[1] * F[1] + F[2] * F[2])
    c = 1.0
    if f > lim[L_FORCE]:
        c = lim[L_FORCE] / f
        flags |= LIMIT_REFLECTED_FORCE
    out[O_REFL : O_REFL + 6] *= c * scale
    out[O_ART : O_ART + 6] *= c * scale
    for j in range(6):
        out[O_TAU_H + j] *= scale
    for j in range(13):
        if j < 6:
            k, g, qd, c_j = O_TAU_M + j, out[O_GRAV_M + j], out[O_QDM + j], c
        else:
            k, g, qd, c_j = O_TAU_S + j - 6, out[O_GRAV_S + j - 6], out[O_QDS + j - 6], 1.0
        law = out[k]
        out[O_LAW + j] = law
        tau = g + c_j * scale * (law - g)
        if scale < 1.0:
            tau -= lim[L_DAMP + j] * qd
        qd_max = lim[L_QD + j]
        if qd > qd_max:
            tau -= lim[L_DAMP + j] * (qd - qd_max)
            flags |= LIMIT_VELOCITY
        elif qd < -qd_max:
            tau -= lim[L_DAMP + j] * (qd + qd_max)
            flags |= LIMIT_VELOCITY
        tau_max = lim[L_TAU + j]
        if tau > tau_max or tau < -tau_max:
            tau = max(-tau_max, min(tau_max, tau))
            flags |= LIMIT_TORQUE_MASTER if j < 6 else LIMIT_TORQUE_SLAVE
        if has_previous:
            step = lim[L_RATE + j] * T
            low, high = previous[k] - step, previous[k] + step
            if tau > high or tau < low:
                tau = max(low, min(high, tau))
                flags |= LIMIT_TORQUE_RATE
        out[k] = tau
    if out[O_HAND_HELD] > 0.0:
        flags |= LIMIT_HAND
    out[O_FLAGS] = flags


@njit(cache=True)
def write_law(out, tau_m, tau_s, tau_h, e, e_dot, F_hand, e_h, reflected, artificial, held):
    """Put ``law``'s results into ``evaluate``'s output layout."""
    out[O_HAND_HELD] = held
    out[O_TAU_M : O_TAU_M + 6], out[O_TAU_S : O_TAU_S + 7], out[O_TAU_H : O_TAU_H + 6] = (
        tau_m,
        tau_s,
        tau_h,
    )
    out[O_E : O_E + 6], out[O_EDOT : O_EDOT + 6], out[O_FH : O_FH + 6] = e, e_dot, F_hand
    out[O_EH : O_EH + 6], out[O_REFL : O_REFL + 6], out[O_ART : O_ART + 6] = (
        e_h,
        reflected,
        artificial,
    )


@njit(cache=True)
def actuate(out, ctrl, qfrc_applied, ints, actuated_m, drive_passive):
    """Hold one tick's torques: the controllers' through the motors (``ctrl``, clamped by
    MuJoCo to their ranges), the hand's and the walls' as external joint torques
    (``qfrc_applied``), and the passive wrist roll's only when ``drive_passive``.

    ``ints`` as for ``evaluate``; ``actuated_m`` (6,) bool. The master's motors come
    first in ``ctrl``, then the slave's seven.
    """
    m0, nm, s0, ns = ints[3], ints[4], ints[5], ints[6]
    qfrc_applied[:] = 0.0
    a = 0
    for j in range(nm):
        tau = out[O_TAU_M + j]
        if actuated_m[j]:
            ctrl[a] = tau
            a += 1
        elif drive_passive:
            qfrc_applied[m0 + j] = tau
        qfrc_applied[m0 + j] += out[O_TAU_H + j]
    for j in range(ns):
        ctrl[a + j] = out[O_TAU_S + j]
        qfrc_applied[s0 + j] += out[O_TAU_ENV + j]
