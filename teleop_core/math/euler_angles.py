"""ZYX Euler angles: the orientation error the paper argues against, kept for the comparison.

"With the Euler parameter formulation, no artificial singularities were present as
with the Euler angle formulation" (Jansen et al. 1990, section XII). With
``R = Rz(yaw) Ry(pitch) Rx(roll)`` and angles ``phi = (yaw, pitch, roll)`` (rad), the
base-frame angular velocity is ``omega = E(phi) phi_dot`` with

    E = [[0, -sin(yaw), cos(yaw) cos(pitch)],
         [0,  cos(yaw), sin(yaw) cos(pitch)],
         [1,  0,        -sin(pitch)        ]],   det E = -cos(pitch),

singular at pitch = +-90 deg (gimbal lock): there the analytic Jacobian
``E^-1 J_omega`` of the error ``phi_s - phi_m`` blows up, and so do the torques of a
stiffness controller built on it. ``rate_matrix_inverse`` saturates ``|cos(pitch)|``
at ``COS_PITCH_MIN`` so the simulation stays finite; the torques still grow by
``1 / COS_PITCH_MIN`` there. Compiled (``teleop_core.compiled``): the loop runs these;
they take (3, 3) and (3,) float arrays.
"""

from __future__ import annotations

import math

import numpy as np

from teleop_core.compiled import jit

__all__ = ["COS_PITCH_MIN", "angle_error", "from_matrix", "rate_matrix", "rate_matrix_inverse"]

COS_PITCH_MIN = 0.02  # the documented saturation: |cos(pitch)| >= 0.02, i.e. within 1.15 deg of 90


@jit
def from_matrix(R: np.ndarray) -> np.ndarray:
    """ZYX angles ``(yaw, pitch, roll)`` (rad) of a rotation matrix, pitch in [-90, 90] deg."""
    pitch = -math.asin(min(1.0, max(-1.0, R[2, 0])))
    yaw = math.atan2(R[1, 0], R[0, 0])
    roll = math.atan2(R[2, 1], R[2, 2])
    return np.array([yaw, pitch, roll])


@jit
def rate_matrix(phi: np.ndarray) -> np.ndarray:
    """``E(phi)`` with ``omega = E phi_dot`` (base frame)."""
    yaw, pitch = phi[0], phi[1]
    cy, sy, cp, sp = math.cos(yaw), math.sin(yaw), math.cos(pitch), math.sin(pitch)
    return np.array(((0.0, -sy, cy * cp), (0.0, cy, sy * cp), (1.0, 0.0, -sp)))


@jit
def rate_matrix_inverse(phi: np.ndarray) -> np.ndarray:
    """``E(phi)^-1`` (``phi_dot = E^-1 omega``), ``|cos(pitch)|`` saturated at COS_PITCH_MIN."""
    yaw, pitch = phi[0], phi[1]
    cy, sy, cp, sp = math.cos(yaw), math.sin(yaw), math.cos(pitch), math.sin(pitch)
    cp = math.copysign(max(abs(cp), COS_PITCH_MIN), cp)
    return np.array(((cy * sp / cp, sy * sp / cp, 1.0), (-sy, cy, 0.0), (cy / cp, sy / cp, 0.0)))


@jit
def angle_error(phi_m: np.ndarray, phi_s: np.ndarray) -> np.ndarray:
    """``phi_s - phi_m``, each angle wrapped into [-pi, pi) (rad)."""
    d = phi_s - phi_m
    return (d + np.pi) % (2 * np.pi) - np.pi
