"""Euler parameters (unit quaternions) for orientation, after Jansen et al. 1990, eqs 1-12, 21.

Storage order, said once for the whole project: an Euler-parameter set is a numpy
array ``wxyz = [e4, e1, e2, e3]``, the paper's ``(e4, e)`` with the scalar first, the
same order as MuJoCo and viser. ``e = k sin(theta/2)``, ``e4 = cos(theta/2)`` (eqs 1-4)
for a rotation by ``theta`` about the unit axis ``k``. ``q`` and ``-q`` are the same
orientation; the canonical set has ``e4 >= 0``, which is unique for |theta| < 180 deg.

Angular velocities ``omega`` are expressed in the base frame {0}.

The paper's OCR garbles eq 21; ``w_matrix`` implements the corrected form of
``docs/design.md``: with ``de`` the vector part of eq 11,
``d(de)/dt = W (omega_s - omega_m)`` and

    W = 1/2 [eS eM^T + (eS4 I - skew(eS)) (eM4 I - skew(eM))] = 1/2 (de4 I - skew(de)) R_M^T.

Every public function checks its input and raises ``ValueError`` naming the argument
when the shape is wrong or a value is not finite or has zero norm. A finite,
nonzero quaternion that is not of unit norm is normalized.
"""

from __future__ import annotations

import math

import numpy as np
from numpy.typing import ArrayLike

from teleop_core.compiled import jit
from teleop_core.errors import ConfigError

__all__ = [
    "canonical",
    "conjugate",
    "from_matrix",
    "multiply",
    "rates",
    "relative",
    "skew",
    "to_matrix",
    "w_matrix",
]  # and, for the control loop, *_unchecked variants of the same equations

_EYE3 = np.eye(3)


def _vector(v: ArrayLike, name: str, size: int) -> np.ndarray:
    a = np.asarray(v, dtype=float)
    if a.shape != (size,):
        raise ConfigError(f"{name} must have shape ({size},), got {a.shape}")
    if not np.all(np.isfinite(a)):
        raise ConfigError(f"{name} must be finite, got {a.tolist()}")
    return a


def _quaternion(q: ArrayLike, name: str) -> np.ndarray:
    """``q`` as unit Euler parameters. The largest component is divided out first, so that
    neither a huge (1e200) nor a tiny (1e-200) but finite set over- or underflows."""
    a = _vector(q, name, 4)
    largest = float(np.max(np.abs(a)))
    if largest == 0.0:
        raise ConfigError(
            f"{name} must have nonzero norm (a unit quaternion wxyz), got {a.tolist()}"
        )
    a = a / largest
    return a / np.sqrt(a @ a)


def skew(v: ArrayLike) -> np.ndarray:
    """Cross-product matrix, ``skew(a) @ b == cross(a, b)``. (3,) -> (3, 3)."""
    x, y, z = _vector(v, "v", 3)
    return np.array([[0.0, -z, y], [z, 0.0, -x], [-y, x, 0.0]])


def canonical(q: ArrayLike) -> np.ndarray:
    """Unit Euler parameters with ``e4 >= 0`` (Jansen et al. 1990, section II). (4,) -> (4,)."""
    q = _quaternion(q, "q")
    return -q if q[0] < 0.0 else q


def conjugate(q: ArrayLike) -> np.ndarray:
    """Inverse rotation ``(e4, -e)``. (4,) -> (4,)."""
    q = _quaternion(q, "q")
    return np.array([q[0], -q[1], -q[2], -q[3]])


def multiply(p: ArrayLike, q: ArrayLike) -> np.ndarray:
    """Composition ``R(p) R(q)`` as Euler parameters (Hamilton product). (4,), (4,) -> (4,)."""
    p = _quaternion(p, "p")
    q = _quaternion(q, "q")
    pw, pv = p[0], p[1:]
    qw, qv = q[0], q[1:]
    return np.concatenate(([pw * qw - pv @ qv], pw * qv + qw * pv + np.cross(pv, qv)))


def to_matrix(q: ArrayLike) -> np.ndarray:
    """Rotation matrix of Euler parameters (Jansen et al. 1990, eq 5).

    ``R = (e4^2 - e.e) I + 2 e e^T + 2 e4 skew(e)``. ``q``: (4,) wxyz -> R: (3, 3).
    """
    return matrix_unchecked(_quaternion(q, "q"))


def from_matrix(R: ArrayLike) -> np.ndarray:
    """Canonical Euler parameters (``e4 >= 0``) of a rotation matrix (inverse of eq 5).

    Shepperd's method: the largest of ``4 e4^2, 4 e1^2, 4 e2^2, 4 e3^2`` (read off the
    trace and the diagonal) is taken as the pivot, so no division by a small number
    occurs for any rotation, 180 deg included. ``R``: (3, 3) -> (4,) wxyz.
    """
    R = np.asarray(R, dtype=float)
    if R.shape != (3, 3):
        raise ConfigError(f"R must have shape (3, 3), got {R.shape}")
    if not np.all(np.isfinite(R)):
        raise ConfigError("R must be finite")
    if not np.allclose(R.T @ R, _EYE3, atol=1e-6) or np.linalg.det(R) < 0.0:
        raise ConfigError("R must be a rotation matrix (orthonormal, det +1)")
    return from_matrix_unchecked(R)


def rates(q: ArrayLike, omega: ArrayLike) -> np.ndarray:
    """Euler-parameter rates (Jansen et al. 1990, eqs 9-10).

    ``de4/dt = -1/2 e.omega``, ``de/dt = 1/2 (e4 I - skew(e)) omega``, with ``omega``
    (rad/s) in the base frame. ``q``: (4,) wxyz, ``omega``: (3,) -> (4,) per second.
    """
    q = _quaternion(q, "q")
    omega = _vector(omega, "omega", 3)
    e4, e = q[0], q[1:]
    return np.concatenate(([-0.5 * e @ omega], 0.5 * (e4 * omega - np.cross(e, omega))))


def relative(q_m: ArrayLike, q_s: ArrayLike) -> np.ndarray:
    """Relative orientation of the slave seen from the master (Jansen et al. 1990, eqs 11-12).

    The Euler parameters of ``R_M^T R_S``:
    ``de = eM4 eS - eS4 eM - cross(eM, eS)`` (eq 11), ``de4 = eM4 eS4 + eM.eS`` (eq 12),
    negated when ``de4 < 0`` so the error takes the short way round.
    ``q_m``, ``q_s``: (4,) wxyz -> (4,) wxyz ``[de4, de]``, ``de`` in the master frame {M}.
    """
    return relative_unchecked(_quaternion(q_m, "q_m"), _quaternion(q_s, "q_s"))[0]


def w_matrix(q_m: ArrayLike, q_s: ArrayLike) -> np.ndarray:
    """The matrix W of Jansen et al. 1990, eq 21, as corrected in docs/design.md.

    ``W = 1/2 [eS eM^T + (eS4 I - skew(eS)) (eM4 I - skew(eM))]``, so that the vector
    part ``de`` of eq 11 moves as ``d(de)/dt = W (omega_s - omega_m)``; one W serves
    both arms (eq 20). W is polynomial in the parameters, so it has no artificial
    singularity; at alignment ``W = R^T / 2``. Like ``de``, W is taken with the sign
    of eq 11 as written (no short-way flip); ``-q`` for either arm flips both.
    ``q_m``, ``q_s``: (4,) wxyz -> (3, 3), per radian.
    """
    return w_matrix_unchecked(_quaternion(q_m, "q_m"), _quaternion(q_s, "q_s"))


# The same equations without input checks, compiled: the code the control loop runs
# (``teleop_core.kernel.tick``). Unit quaternions ((4,) arrays) and rotation matrices are trusted.


@jit
def matrix_unchecked(q: np.ndarray) -> np.ndarray:
    """Eq 5 written out entry by entry (as printed in the paper); q must be unit."""
    w, x, y, z = q[0], q[1], q[2], q[3]
    return np.array(  # rows as tuples: numba builds a nested list literal on the heap
        (
            (1.0 - 2.0 * (y * y + z * z), 2.0 * (x * y - z * w), 2.0 * (x * z + y * w)),
            (2.0 * (x * y + z * w), 1.0 - 2.0 * (x * x + z * z), 2.0 * (y * z - x * w)),
            (2.0 * (x * z - y * w), 2.0 * (y * z + x * w), 1.0 - 2.0 * (x * x + y * y)),
        )
    )


@jit
def from_matrix_unchecked(R: np.ndarray, out: np.ndarray | None = None) -> np.ndarray:
    """Shepperd's method on a trusted rotation matrix; canonical (w >= 0); into ``out``
    (4,) if given."""
    r00, r01, r02 = float(R[0, 0]), float(R[0, 1]), float(R[0, 2])
    r10, r11, r12 = float(R[1, 0]), float(R[1, 1]), float(R[1, 2])
    r20, r21, r22 = float(R[2, 0]), float(R[2, 1]), float(R[2, 2])
    trace = r00 + r11 + r22
    if trace >= r00 and trace >= r11 and trace >= r22:
        w = 0.5 * math.sqrt(max(1.0 + trace, 0.0))
        f = 0.25 / w
        q = (w, (r21 - r12) * f, (r02 - r20) * f, (r10 - r01) * f)
    elif r00 >= r11 and r00 >= r22:
        x = 0.5 * math.sqrt(max(1.0 + 2.0 * r00 - trace, 0.0))
        f = 0.25 / x
        q = ((r21 - r12) * f, x, (r10 + r01) * f, (r20 + r02) * f)
    elif r11 >= r22:
        y = 0.5 * math.sqrt(max(1.0 + 2.0 * r11 - trace, 0.0))
        f = 0.25 / y
        q = ((r02 - r20) * f, (r10 + r01) * f, y, (r21 + r12) * f)
    else:
        z = 0.5 * math.sqrt(max(1.0 + 2.0 * r22 - trace, 0.0))
        f = 0.25 / z
        q = ((r10 - r01) * f, (r20 + r02) * f, (r21 + r12) * f, z)
    n = math.sqrt(q[0] * q[0] + q[1] * q[1] + q[2] * q[2] + q[3] * q[3])
    if q[0] < 0.0:
        n = -n
    if out is None:
        out = np.empty(4)
    out[0], out[1], out[2], out[3] = q[0] / n, q[1] / n, q[2] / n, q[3] / n
    return out


@jit
def relative_unchecked(q_m: np.ndarray, q_s: np.ndarray) -> tuple[np.ndarray, float]:
    """Eqs 11-12 on trusted unit quaternions: ``([de4, de], sign)``, with ``sign = -1``
    when the short way round flipped eq 11's result (so W must flip with it)."""
    m4, m1, m2, m3 = q_m[0], q_m[1], q_m[2], q_m[3]
    s4, s1, s2, s3 = q_s[0], q_s[1], q_s[2], q_s[3]
    de4 = m4 * s4 + m1 * s1 + m2 * s2 + m3 * s3
    d1 = m4 * s1 - s4 * m1 - (m2 * s3 - m3 * s2)
    d2 = m4 * s2 - s4 * m2 - (m3 * s1 - m1 * s3)
    d3 = m4 * s3 - s4 * m3 - (m1 * s2 - m2 * s1)
    if de4 < 0.0:
        return np.array([-de4, -d1, -d2, -d3]), -1.0
    return np.array([de4, d1, d2, d3]), 1.0


@jit
def w_matrix_unchecked(q_m: np.ndarray, q_s: np.ndarray) -> np.ndarray:
    """Eq 21 (corrected) on trusted unit quaternions, without the short-way flip."""
    m4, m1, m2, m3 = q_m[0], q_m[1], q_m[2], q_m[3]
    s4, s1, s2, s3 = q_s[0], q_s[1], q_s[2], q_s[3]
    A = ((s4, s3, -s2), (-s3, s4, s1), (s2, -s1, s4))  # eS4 I - skew(eS)
    B = ((m4, m3, -m2), (-m3, m4, m1), (m2, -m1, m4))  # eM4 I - skew(eM)
    e_s, e_m = (s1, s2, s3), (m1, m2, m3)
    W = np.empty((3, 3))  # 1/2 (eS eM^T + A B), entry by entry: one array, not eight
    for i in range(3):
        for j in range(3):
            AB = A[i][0] * B[0][j] + A[i][1] * B[1][j] + A[i][2] * B[2][j]
            W[i, j] = 0.5 * (e_s[i] * e_m[j] + AB)
    return W


@jit
def rotation_between_unchecked(q_from: np.ndarray, q_to: np.ndarray, out: np.ndarray) -> np.ndarray:
    """The rotation vector (rad, (3,) into ``out``, the base frame) that turns ``q_from``
    into ``q_to`` the short way: the axis and angle of ``q_to q_from^-1``."""
    a, b = q_to, q_from
    r0 = a[0] * b[0] + a[1] * b[1] + a[2] * b[2] + a[3] * b[3]
    r1 = -a[0] * b[1] + a[1] * b[0] - a[2] * b[3] + a[3] * b[2]
    r2 = -a[0] * b[2] + a[1] * b[3] + a[2] * b[0] - a[3] * b[1]
    r3 = -a[0] * b[3] - a[1] * b[2] + a[2] * b[1] + a[3] * b[0]
    if r0 < 0.0:
        r0, r1, r2, r3 = -r0, -r1, -r2, -r3
    s = math.sqrt(r1 * r1 + r2 * r2 + r3 * r3)
    k = 2.0 * math.atan2(s, r0) / s if s > 0.0 else 2.0
    out[0], out[1], out[2] = k * r1, k * r2, k * r3
    return out


@jit
def turned_unchecked(q: np.ndarray, rotation: np.ndarray, out: np.ndarray) -> np.ndarray:
    """``q`` turned by the rotation vector ``rotation`` (rad, (3,), the base frame): the
    unit ``exp(rotation / 2) q``, into ``out`` (4,)."""
    angle = math.sqrt(rotation[0] ** 2 + rotation[1] ** 2 + rotation[2] ** 2)
    c = math.cos(0.5 * angle)
    k = math.sin(0.5 * angle) / angle if angle > 0.0 else 0.5
    p = (c, k * rotation[0], k * rotation[1], k * rotation[2])
    w = p[0] * q[0] - p[1] * q[1] - p[2] * q[2] - p[3] * q[3]
    x = p[0] * q[1] + p[1] * q[0] + p[2] * q[3] - p[3] * q[2]
    y = p[0] * q[2] - p[1] * q[3] + p[2] * q[0] + p[3] * q[1]
    z = p[0] * q[3] + p[1] * q[2] - p[2] * q[1] + p[3] * q[0]
    n = math.sqrt(w * w + x * x + y * y + z * z)
    out[0], out[1], out[2], out[3] = w / n, x / n, y / n, z / n
    return out
