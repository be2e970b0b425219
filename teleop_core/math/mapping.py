"""The workspace mapping from the master's base frame into the slave's (docs/design.md, The workspace mapping).

The desk-sized master (0.64 m reach) drives a larger slave (1.35 m), so its tool pose
is mapped before the error is taken:

    x_m' = o + s R_o x_m        R_m' = R_o R_m R_t

with an offset ``o`` (m), a rotation ``R_o`` between the two base frames, a position
scale ``s`` and a fixed tool-frame rotation ``R_t`` that makes the two home
orientations coincide (the master's handle is horizontal, the slave's tool points
down). ``R_t`` acts on the master's tool frame, so angular velocities map through
``R_o`` alone. The master's Jacobian then carries ``s R_o`` on its position rows and
``R_o`` on its orientation rows, and ``e_dot = J_s qd_s - J_m qd_m`` still holds
exactly, so the master torque stays the gradient of the coupling potential. A
wrench on the mapped tool is, on the master's own tool, ``[s R_o^T F; R_o^T M]``: the
transpose of the same rows, so power is kept.

The default scale is 2: the ratio of the reaches (1.35 / 0.64 = 2.1), rounded down so
the slave's whole workspace is reached near the master's comfortable middle.
"""

from __future__ import annotations

import functools
import math
from dataclasses import dataclass, field

import numpy as np
from numpy.typing import ArrayLike

from teleop_core.compiled import jit
from teleop_core.errors import ConfigError
from teleop_core.math import euler_parameters as ep

__all__ = ["DEFAULT_SCALE", "WorkspaceMapping", "map_pose", "unmap_wrench"]

DEFAULT_SCALE = 2.0
SCALE_RANGE = (0.1, 10.0)


@dataclass(frozen=True)
class WorkspaceMapping:
    """``x_m' = offset + scale R(rotation) x_m``, ``R_m' = R(rotation) R_m R(tool_rotation)``."""

    offset: np.ndarray = field(default_factory=lambda: np.zeros(3))
    scale: float = DEFAULT_SCALE
    rotation: np.ndarray = field(default_factory=lambda: np.array([1.0, 0, 0, 0]))
    tool_rotation: np.ndarray = field(default_factory=lambda: np.array([1.0, 0, 0, 0]))

    def __post_init__(self) -> None:
        offset = np.asarray(self.offset, dtype=float)
        if offset.shape != (3,) or not np.all(np.isfinite(offset)):
            raise ConfigError(f"mapping offset must be 3 finite numbers (m), got {self.offset!r}")
        if not isinstance(self.scale, (int, float)) or not math.isfinite(self.scale):
            raise ConfigError(f"position scale s must be a finite number, got {self.scale!r}")
        if not SCALE_RANGE[0] <= self.scale <= SCALE_RANGE[1]:
            raise ConfigError(f"position scale s must be in {list(SCALE_RANGE)}, got {self.scale}")
        object.__setattr__(self, "offset", offset)
        object.__setattr__(self, "scale", float(self.scale))
        object.__setattr__(self, "rotation", ep.canonical(self.rotation))
        object.__setattr__(self, "tool_rotation", ep.canonical(self.tool_rotation))

    @classmethod
    def aligning(
        cls,
        x_m: ArrayLike,
        q_m: ArrayLike,
        x_s: ArrayLike,
        q_s: ArrayLike,
        scale: float = DEFAULT_SCALE,
        rotation: ArrayLike = (1.0, 0, 0, 0),
    ) -> WorkspaceMapping:
        """The mapping that takes the master pose (x_m, q_m) onto the slave pose (x_s, q_s)."""
        R_o = ep.to_matrix(rotation)
        tool = ep.from_matrix(ep.to_matrix(q_m).T @ R_o.T @ ep.to_matrix(q_s))
        offset = np.asarray(x_s, dtype=float) - scale * R_o @ np.asarray(x_m, dtype=float)
        return cls(
            offset=offset, scale=scale, rotation=np.asarray(rotation, float), tool_rotation=tool
        )

    # computed once, on first use (a frozen instance's own cache: not fields)
    @functools.cached_property
    def rotation_matrix(self) -> np.ndarray:
        """``R_o``, (3, 3)."""
        return ep.to_matrix(self.rotation)

    @functools.cached_property
    def scaled_rotation(self) -> np.ndarray:
        """``s R_o``, (3, 3)."""
        return self.scale * self.rotation_matrix

    @functools.cached_property
    def tool_rotation_matrix(self) -> np.ndarray:
        """``R_t``, (3, 3)."""
        return ep.to_matrix(self.tool_rotation)

    def position(self, x_m: ArrayLike) -> np.ndarray:
        """Master tool point (m, master base frame) in the slave's base frame."""
        return self.offset + self.scaled_rotation @ x_m

    def orientation_matrix(self, R_m: np.ndarray) -> np.ndarray:
        return self.rotation_matrix @ R_m @ self.tool_rotation_matrix

    def jacobian(self, J_mfr: np.ndarray) -> np.ndarray:
        """The master's force-reflecting Jacobian (6, n) expressed in the mapped coordinates."""
        J = np.empty_like(J_mfr)
        np.matmul(self.scaled_rotation, J_mfr[:3], out=J[:3])
        np.matmul(self.rotation_matrix, J_mfr[3:], out=J[3:])
        return J


@jit
def map_pose(
    x_m: np.ndarray,
    R_m: np.ndarray,
    twist_m: np.ndarray,
    offset: np.ndarray,
    sR: np.ndarray,
    R_o: np.ndarray,
    R_tool: np.ndarray,
    out: tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray] | None = None,
) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """The master's tool in the slave's workspace: ``x' = o + s R_o x``, ``R' = R_o R R_t``
    and the tool's twist ``[v; w]`` as ``[s R_o v; R_o w]`` (the Jacobian's rows of
    ``WorkspaceMapping.jacobian`` times ``qd``); returns ``(x', R', q', twist')`` (``q'``
    the canonical Euler parameters of ``R'``), into ``out`` (arrays of those shapes) if
    given."""
    if out is None:
        x, R, q, twist = np.empty(3), np.empty((3, 3)), np.empty(4), np.empty(6)
    else:
        x, R, q, twist = out
    for i in range(3):
        x[i], twist[i], twist[3 + i] = offset[i], 0.0, 0.0
        for k in range(3):
            x[i] += sR[i, k] * x_m[k]
            twist[i] += sR[i, k] * twist_m[k]
            twist[3 + i] += R_o[i, k] * twist_m[3 + k]
    for i in range(3):  # (R_o R_m) R_t, a row of R_o R_m at a time
        r0, r1, r2 = 0.0, 0.0, 0.0
        for k in range(3):
            r0 += R_o[i, k] * R_m[k, 0]
            r1 += R_o[i, k] * R_m[k, 1]
            r2 += R_o[i, k] * R_m[k, 2]
        for j in range(3):
            R[i, j] = r0 * R_tool[0, j] + r1 * R_tool[1, j] + r2 * R_tool[2, j]
    ep.from_matrix_unchecked(R, q)
    return x, R, q, twist


@jit
def unmap_wrench(
    wrench: np.ndarray, sR: np.ndarray, R_o: np.ndarray, out: np.ndarray | None = None
) -> np.ndarray:
    """A wrench (6,) on the mapped tool as the same on the master's own tool,
    ``[s R_o^T F; R_o^T M]``: the transpose of ``map_pose``'s Jacobian rows, so power is
    kept; into ``out`` (6,) if given."""
    if out is None:
        out = np.empty(6)
    out[:] = 0.0  # [sR^T F; R_o^T M], summed in place
    for i in range(3):
        for j in range(3):
            out[j] += sR[i, j] * wrench[i]
            out[3 + j] += R_o[i, j] * wrench[3 + i]
    return out
