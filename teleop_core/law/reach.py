"""Eq 15 with its elbow height held within reach: the redundancy mode
``law.modes.IN_REACH``.

The paper's elbow term (eq 15) pulls the elbow point toward a desired height
``h_des``. An S-R-S arm (a spherical shoulder S, a revolute elbow E, a spherical wrist
W: the CESARm, the iiwa) keeps its tool still while the elbow swivels on a circle
about the shoulder-wrist axis, and the highest point of that circle, ``top``, moves
with the wrist. Where the tool's pose puts ``top`` below ``h_des``, no pose of the
self-motion meets the target, and eq 15 pulls on the tool instead: a steady tracking
and force-reflection error (the paper's trade-off, ``tests/test_comparisons.py``).

This mode pulls toward ``h* = smooth_min(h_des, top)`` instead: eq 15 itself wherever
the target is a ``BAND`` or more under the top, the top where it is out of reach, a
quadratic blend between (``within_reach``). The potential

    V_elb(q) = 1/2 k (h(q) - h*(q))^2,   h* = within_reach(h_des, top(q))

is a function of the joint angles alone, and the torque is its exact gradient, eq 15's
``K (h* - h) grad h`` plus the moving target's ``-k (h* - h) dh*/dtop grad top``
(``tick.eq15_in_reach``), so the Lyapunov argument of eq 22 holds as it does for eq 15.
At rest the elbow sits at ``h*``, which the self-motion can reach, so the elbow term
leaves no force on the tool.

``top`` is a function of the three points only, so it and its gradient are exact for
any arm that names them (``shoulder``, ``elbow`` and ``wrist`` sites); on an S-R-S arm
it is the top of the swivel circle. Heights are along ``up``, the slave base's z axis,
as eq 15's ``K_pselb`` is diagonal in the base frame; the x and y rows of ``K_pselb``
act as in eq 15.
"""

from __future__ import annotations

import numpy as np

from teleop_core.compiled import jit

__all__ = ["BAND", "swivel_top", "within_reach"]

BAND = 0.01  # m: within this of the top, the target blends into it (C1 at both ends)
_TINY = 1e-9  # m or 1: below it a direction is undefined and its term is left out


@jit
def swivel_top(
    S: np.ndarray, E: np.ndarray, W: np.ndarray, up: np.ndarray, grads: np.ndarray
) -> float:
    """The height (along the unit ``up``) of the highest point of the circle the elbow
    point ``E`` swivels on about the axis from the shoulder ``S`` to the wrist ``W``
    (all (3,), m, one frame), and its gradients with respect to S, E and W into the rows
    of ``grads`` (3, 3).

    With ``a = W - S``, ``n = a / |a|``, ``e = E - S``, ``t = e.n`` (where the circle's
    centre is along the axis), ``p = e - t n`` (the elbow off the axis, ``r = |p|``),
    ``n_z = n.up`` and ``s = sqrt(1 - n_z^2)``:

        top = up.S + t n_z + r s

    (the centre's height plus the radius times how far the circle's plane leans from
    horizontal). Its differential, with ``v = up - n_z n`` (``|v| = s``):

        d top / dE = n_z n + s p/r
        d top / dW = (n_z p + (t - r n_z / s) v - s t p/r) / |a|
        d top / dS = up - d top / dE - d top / dW   (moving all three lifts it by up.dS)

    ``p/r`` and ``v/s`` are left out where their size is under 1e-9 (the arm stretched
    straight, or its shoulder-wrist axis vertical): the height is continuous there and
    its gradient bounded, only its direction undefined.
    """
    length = np.sqrt(_dot(W, S, W, S))
    t = _dot(E, S, W, S) / length
    n_z = _dot(W, S, up, None) / length
    s = np.sqrt(max(0.0, 1.0 - n_z * n_z))
    r = 0.0
    for i in range(3):
        p = E[i] - S[i] - t * (W[i] - S[i]) / length
        r += p * p
    r = np.sqrt(r)
    to_p = 1.0 / r if r > _TINY else 0.0  # p/r's scale, left out where p has no direction
    to_v = 1.0 / s if s > _TINY else 0.0
    for i in range(3):  # (written out by component, so that the tick makes no new array)
        n = (W[i] - S[i]) / length
        p, v = E[i] - S[i] - t * n, up[i] - n_z * n
        grads[1, i] = n_z * n + s * p * to_p
        grads[2, i] = (n_z * p + t * v - r * n_z * v * to_v - s * t * p * to_p) / length
        grads[0, i] = up[i] - grads[1, i] - grads[2, i]
    return _dot(S, None, up, None) + t * n_z + r * s


@jit(inline=True)
def _dot(a: np.ndarray, a0: np.ndarray | None, b: np.ndarray, b0: np.ndarray | None) -> float:
    """``(a - a0) . (b - b0)`` of (3,) vectors, ``None`` for a zero ``a0`` or ``b0``."""
    total = 0.0
    for i in range(3):
        x = a[i] if a0 is None else a[i] - a0[i]
        y = b[i] if b0 is None else b[i] - b0[i]
        total += x * y
    return total


@jit
def within_reach(h_des: float, top: float, band: float) -> tuple[float, float]:
    """The elbow's height target held within reach, and its derivative with respect to
    ``top``: ``(h*, dh*/dtop)``. ``h*`` is ``h_des`` where ``top - h_des >= band``, ``top``
    where ``h_des - top >= band``, and between them the quadratic smooth minimum

        h* = (h_des + top) / 2 - (h_des - top)^2 / (4 band) - band / 4,
        dh*/dtop = 1/2 + (h_des - top) / (2 band),

    which meets both ends with their value and slope (C1)."""
    d = h_des - top
    if d <= -band:
        return h_des, 0.0
    if d >= band:
        return top, 1.0
    return 0.5 * (h_des + top) - d * d / (4.0 * band) - 0.25 * band, 0.5 + d / (2.0 * band)
