"""Euler parameters (unit quaternions) for orientation, after Jansen et al. 1990, eqs 1-12, 21.

Storage order, said once for the whole project: an Euler-parameter set is a numpy
array ``wxyz = [e4, e1, e2, e3]``, the paper's ``(e4, e)`` with the scalar first, the
same order as MuJoCo and viser. ``e = k sin(theta/2)``, ``e4 = cos(theta/2)`` (eqs 1-4)
for a rotation by ``theta`` about the unit axis ``k``. ``q`` and ``-q`` are the same
orientation; the canonical set has ``e4 >= 0``, which is unique for |theta| < 180 deg.

Angular velocities ``omega`` are expressed in the base frame {0}.

The paper's OCR garbles eq 21; ``w_matrix`` implements the corrected form of
``shared/DESIGN.md``: with ``de`` the vector part of eq 11,
``d(de)/dt = W (omega_s - omega_m)`` and

    W = 1/2 [eS eM^T + (eS4 I - skew(eS)) (eM4 I - skew(eM))] = 1/2 (de4 I - skew(de)) R_M^T.

Every public function checks its input and raises ``ValueError`` naming the argument
when the shape is wrong or a value is not finite or has zero norm. A finite,
nonzero quaternion that is not of unit norm is normalized.
"""

from __future__ import annotations

import numpy as np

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
]

_EYE3 = np.eye(3)


def _vector(v, name: str, size: int) -> np.ndarray:
    a = np.asarray(v, dtype=float)
    if a.shape != (size,):
        raise ValueError(f"{name} must have shape ({size},), got {a.shape}")
    if not np.all(np.isfinite(a)):
        raise ValueError(f"{name} must be finite, got {a.tolist()}")
    return a


def _quaternion(q, name: str) -> np.ndarray:
    a = _vector(q, name, 4)
    norm = np.sqrt(a @ a)
    if norm < 1e-12:
        raise ValueError(
            f"{name} must have nonzero norm (a unit quaternion wxyz), got {a.tolist()}"
        )
    return a / norm


def skew(v) -> np.ndarray:
    """Cross-product matrix, ``skew(a) @ b == cross(a, b)``. (3,) -> (3, 3)."""
    x, y, z = _vector(v, "v", 3)
    return np.array([[0.0, -z, y], [z, 0.0, -x], [-y, x, 0.0]])


def canonical(q) -> np.ndarray:
    """Unit Euler parameters with ``e4 >= 0`` (Jansen et al. 1990, section II). (4,) -> (4,)."""
    q = _quaternion(q, "q")
    return -q if q[0] < 0.0 else q


def conjugate(q) -> np.ndarray:
    """Inverse rotation ``(e4, -e)``. (4,) -> (4,)."""
    q = _quaternion(q, "q")
    return np.array([q[0], -q[1], -q[2], -q[3]])


def multiply(p, q) -> np.ndarray:
    """Composition ``R(p) R(q)`` as Euler parameters (Hamilton product). (4,), (4,) -> (4,)."""
    p = _quaternion(p, "p")
    q = _quaternion(q, "q")
    pw, pv = p[0], p[1:]
    qw, qv = q[0], q[1:]
    return np.concatenate(([pw * qw - pv @ qv], pw * qv + qw * pv + np.cross(pv, qv)))


def to_matrix(q) -> np.ndarray:
    """Rotation matrix of Euler parameters (Jansen et al. 1990, eq 5).

    ``R = (e4^2 - e.e) I + 2 e e^T + 2 e4 skew(e)``. ``q``: (4,) wxyz -> R: (3, 3).
    """
    q = _quaternion(q, "q")
    e4, e = q[0], q[1:]
    return (e4 * e4 - e @ e) * _EYE3 + 2.0 * np.outer(e, e) + 2.0 * e4 * skew(e)


def from_matrix(R) -> np.ndarray:
    """Canonical Euler parameters (``e4 >= 0``) of a rotation matrix (inverse of eq 5).

    Shepperd's method: the largest of ``4 e4^2, 4 e1^2, 4 e2^2, 4 e3^2`` (read off the
    trace and the diagonal) is taken as the pivot, so no division by a small number
    occurs for any rotation, 180 deg included. ``R``: (3, 3) -> (4,) wxyz.
    """
    R = np.asarray(R, dtype=float)
    if R.shape != (3, 3):
        raise ValueError(f"R must have shape (3, 3), got {R.shape}")
    if not np.all(np.isfinite(R)):
        raise ValueError("R must be finite")
    if not np.allclose(R.T @ R, _EYE3, atol=1e-6) or np.linalg.det(R) < 0.0:
        raise ValueError("R must be a rotation matrix (orthonormal, det +1)")
    trace = R[0, 0] + R[1, 1] + R[2, 2]
    pivots = np.array([trace, R[0, 0], R[1, 1], R[2, 2]])
    k = int(np.argmax(pivots))
    if k == 0:
        w = 0.5 * np.sqrt(max(1.0 + trace, 0.0))
        q = np.array([w, R[2, 1] - R[1, 2], R[0, 2] - R[2, 0], R[1, 0] - R[0, 1]])
        q[1:] /= 4.0 * w
    else:
        i = k - 1
        j, m = (i + 1) % 3, (i + 2) % 3
        v = 0.5 * np.sqrt(max(1.0 + 2.0 * R[i, i] - trace, 0.0))
        q = np.empty(4)
        q[0] = (R[m, j] - R[j, m]) / (4.0 * v)
        q[1 + i] = v
        q[1 + j] = (R[j, i] + R[i, j]) / (4.0 * v)
        q[1 + m] = (R[m, i] + R[i, m]) / (4.0 * v)
    q /= np.sqrt(q @ q)
    return -q if q[0] < 0.0 else q


def rates(q, omega) -> np.ndarray:
    """Euler-parameter rates (Jansen et al. 1990, eqs 9-10).

    ``de4/dt = -1/2 e.omega``, ``de/dt = 1/2 (e4 I - skew(e)) omega``, with ``omega``
    (rad/s) in the base frame. ``q``: (4,) wxyz, ``omega``: (3,) -> (4,) per second.
    """
    q = _quaternion(q, "q")
    omega = _vector(omega, "omega", 3)
    e4, e = q[0], q[1:]
    return np.concatenate(([-0.5 * e @ omega], 0.5 * (e4 * omega - np.cross(e, omega))))


def relative(q_m, q_s) -> np.ndarray:
    """Relative orientation of the slave seen from the master (Jansen et al. 1990, eqs 11-12).

    The Euler parameters of ``R_M^T R_S``:
    ``de = eM4 eS - eS4 eM - cross(eM, eS)`` (eq 11), ``de4 = eM4 eS4 + eM.eS`` (eq 12),
    negated when ``de4 < 0`` so the error takes the short way round.
    ``q_m``, ``q_s``: (4,) wxyz -> (4,) wxyz ``[de4, de]``, ``de`` in the master frame {M}.
    """
    q_m = _quaternion(q_m, "q_m")
    q_s = _quaternion(q_s, "q_s")
    eM4, eM = q_m[0], q_m[1:]
    eS4, eS = q_s[0], q_s[1:]
    de = eM4 * eS - eS4 * eM - np.cross(eM, eS)
    de4 = eM4 * eS4 + eM @ eS
    out = np.concatenate(([de4], de))
    return -out if de4 < 0.0 else out


def w_matrix(q_m, q_s) -> np.ndarray:
    """The matrix W of Jansen et al. 1990, eq 21, as corrected in DESIGN.md.

    ``W = 1/2 [eS eM^T + (eS4 I - skew(eS)) (eM4 I - skew(eM))]``, so that the vector
    part ``de`` of eq 11 moves as ``d(de)/dt = W (omega_s - omega_m)``; one W serves
    both arms (eq 20). W is polynomial in the parameters, so it has no artificial
    singularity; at alignment ``W = R^T / 2``. Like ``de``, W is taken with the sign
    of eq 11 as written (no short-way flip); ``-q`` for either arm flips both.
    ``q_m``, ``q_s``: (4,) wxyz -> (3, 3), per radian.
    """
    q_m = _quaternion(q_m, "q_m")
    q_s = _quaternion(q_s, "q_s")
    eM4, eM = q_m[0], q_m[1:]
    eS4, eS = q_s[0], q_s[1:]
    return 0.5 * (np.outer(eS, eM) + (eS4 * _EYE3 - skew(eS)) @ (eM4 * _EYE3 - skew(eM)))
