"""Walls: boxes and half-spaces in the slave's workspace, and the environment's contact law (eq 28).

A wall is of one of two kinds. An ``"environment"`` wall is a physical object the
slave touches: its force acts on the slave's geometry (this module). An
``"artificial"`` wall is a virtual fixture on the commanded motion (``fixtures``); with
``covers="arm"`` it also keeps the slave's elbow and links out, with the same law as
an environment wall.

An environment wall is a spring/damper on the penetration depth ``d >= 0`` along the
outward surface normal ``n`` (Jansen et al. 1990, eq 28):

    F = max(0, K_env d - B_env v_n) n,    v_n = n . v = -d(d)/dt

with ``v`` the velocity of the slave's contact point: the damper resists going in and
eases coming out, so it dissipates ``B_env v_n^2``. It only pushes. It acts on the
slave at the contact point through that point's Jacobian (eq 25), and adds
``alpha/2 K_env d^2`` to the Lyapunov function.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass
from typing import TYPE_CHECKING, Any, NamedTuple

import numpy as np
from numpy.typing import ArrayLike

from teleop_core.compiled import jit
from teleop_core.errors import ConfigError
from teleop_core.math import euler_parameters as ep
from teleop_core.registry import Registry

__all__ = [
    "ARTIFICIAL",
    "ENVIRONMENT",
    "Contact",
    "Wall",
    "box_distance",
    "box_distance_local",
    "box_normal",
    "table_under",
    "from_box_axes",
    "in_box_axes",
    "contact_force",
    "point_in_box",
]

KINDS = Registry("wall kind")  # (a wall's kind is its name; the codes order the kinds only)
ENVIRONMENT = KINDS.register(
    "environment", "Environment", "a physical object the slave touches (eq 28)"
)
ARTIFICIAL = KINDS.register(
    "artificial", "Artificial", "a virtual fixture on the commanded motion (law.fixtures)"
)
COVERS = ("tool", "arm")
SIZE_RANGE = (0.001, 20.0)  # m, each full edge length
PLANE_BOX = np.array([200.0, 200.0, 100.0])  # m: a half-space is drawn and queried as this box
STIFFNESS_RANGE = (1.0, 1e6)  # N/m
DAMPING_RANGE = (0.0, 1e5)  # N s/m


def _number(value: object, name: str, low: float, high: float, unit: str) -> float:
    if isinstance(value, bool) or not isinstance(value, (int, float, np.floating, np.integer)):
        raise ConfigError(f"wall {name} must be a number, got {value!r}")
    if not math.isfinite(value) or not low <= value <= high:
        raise ConfigError(f"wall {name} must be in [{low:g}, {high:g}] {unit}, got {value!r}")
    return float(value)


@dataclass(frozen=True)
class Wall:
    """A box, ``center`` (m, world), full edge lengths ``size`` (m) and orientation ``wxyz``;
    or, with ``size=None``, the half-space below the plane through ``center`` whose outward
    normal is the z axis of ``wxyz`` (see ``Wall.plane``).
    """

    center: np.ndarray
    size: np.ndarray | None
    # the default as given; __post_init__ makes each of the three an array
    wxyz: np.ndarray = (1.0, 0.0, 0.0, 0.0)  # type: ignore[assignment]
    stiffness: float = 5000.0  # N/m
    damping: float = 200.0  # N s/m
    kind: str = "environment"
    covers: str = "tool"  # artificial walls: "tool" (the commanded tool point) or "arm"

    if TYPE_CHECKING:  # what the dataclass's __init__ takes: anything __post_init__ checks

        def __init__(
            self,
            center: ArrayLike,
            size: ArrayLike | None,
            wxyz: ArrayLike = (1.0, 0.0, 0.0, 0.0),
            stiffness: float = 5000.0,
            damping: float = 200.0,
            kind: str = "environment",
            covers: str = "tool",
        ) -> None: ...

    def __post_init__(self) -> None:
        center = np.asarray(self.center, dtype=float)
        if center.shape != (3,) or not np.all(np.isfinite(center)):
            raise ConfigError(f"wall center must be 3 finite numbers (m), got {self.center!r}")
        if self.size is not None:
            size = np.asarray(self.size, dtype=float)
            if size.shape != (3,) or not np.all(np.isfinite(size)):
                raise ConfigError(f"wall size must be 3 finite edge lengths (m), got {self.size!r}")
            if np.any(size < SIZE_RANGE[0]) or np.any(size > SIZE_RANGE[1]):
                raise ConfigError(
                    f"wall size: each edge must be in {list(SIZE_RANGE)} m, got {size.tolist()}"
                )
            size.flags.writeable = False
            object.__setattr__(self, "size", size)
        try:
            wxyz = ep.canonical(self.wxyz)
        except ValueError as err:
            raise ConfigError(f"wall wxyz: {err}") from None
        KINDS.check(self.kind)
        if self.covers not in COVERS:
            raise ConfigError(f"wall covers must be one of {list(COVERS)}, got {self.covers!r}")
        stiffness = _number(self.stiffness, "stiffness", *STIFFNESS_RANGE, "N/m")
        damping = _number(self.damping, "damping", *DAMPING_RANGE, "N s/m")
        center.flags.writeable = False
        wxyz.flags.writeable = False
        object.__setattr__(self, "center", center)
        object.__setattr__(self, "wxyz", wxyz)
        object.__setattr__(self, "stiffness", stiffness)
        object.__setattr__(self, "damping", damping)

    @classmethod
    def plane(cls, point: ArrayLike, normal: ArrayLike, **kwargs: Any) -> Wall:
        """The half-space behind the plane through ``point`` (m) with outward ``normal``."""
        n = np.asarray(normal, dtype=float) if not isinstance(normal, str) else np.zeros(0)
        if n.shape != (3,) or not np.all(np.isfinite(n)) or np.linalg.norm(n) < 1e-9:
            raise ConfigError(
                f"plane normal must be 3 finite numbers, not all zero, got {normal!r}"
            )
        n = n / np.linalg.norm(n)
        z = np.array([0.0, 0.0, 1.0])
        c = float(z @ n)
        if c < -1 + 1e-12:  # straight down: half a turn about x
            wxyz = np.array([0.0, 1.0, 0.0, 0.0])
        else:  # the shortest rotation taking z onto n
            wxyz = np.concatenate(([1.0 + c], np.cross(z, n)))
        return cls(point, None, wxyz, **kwargs)

    @property
    def is_plane(self) -> bool:
        return self.size is None

    @property
    def normal(self) -> np.ndarray:
        """The outward normal of a half-space (the z axis of ``wxyz``)."""
        return self.rotation[:, 2]

    def box(self) -> tuple[np.ndarray, np.ndarray]:
        """Centre and full size (m) of the box that stands for this wall in distance queries."""
        if self.size is not None:  # not is_plane
            return self.center, self.size
        return self.center - 0.5 * PLANE_BOX[2] * self.normal, PLANE_BOX

    @property
    def rotation(self) -> np.ndarray:
        return ep.to_matrix(self.wxyz)


class Contact(NamedTuple):
    """One contact between the slave and a wall: which wall, where, and the force on the slave."""

    wall_id: int
    point: np.ndarray  # (3,) m, world, on the slave's surface
    force: np.ndarray  # (3,) N, world, acting on the slave


def table_under(
    point: ArrayLike, gap: float, size: Sequence[float] = (0.2, 0.2, 0.1)
) -> tuple[np.ndarray, tuple[float, ...]]:
    """The center and size (m, world) of an axis-aligned table whose top is ``gap`` below
    ``point`` (a slave's tool): ``add_wall(*table_under(tool, gap), ...)``."""
    return np.asarray(point, dtype=float) - [0.0, 0.0, gap + 0.5 * size[2]], tuple(size)


@jit
def contact_force(
    depth: float,
    normal_velocity: float,
    normal: np.ndarray,
    stiffness: float,
    damping: float,
    out: np.ndarray | None = None,
) -> np.ndarray:
    """Eq 28: ``max(0, K d - B v_n) n`` (N) on the slave, pushing out along the unit normal only.

    ``depth`` d (m), ``normal_velocity`` v_n = n . v (m/s, positive moving out of the
    wall), ``normal`` (3,), ``stiffness`` K (N/m), ``damping`` B (N s/m). Into ``out``
    (3,) if given.
    """
    push = max(stiffness * depth - damping * normal_velocity, 0.0)
    if out is None:
        out = np.empty(3)
    for i in range(3):
        out[i] = push * normal[i]
    return out


@jit
def in_box_axes(R: np.ndarray, x: float, y: float, z: float) -> tuple[float, float, float]:
    """The vector ``(x, y, z)`` (world) in the axes ``R`` (3, 3) of a box: ``R^T v``, as a
    tuple (no allocation)."""
    return (
        R[0, 0] * x + R[1, 0] * y + R[2, 0] * z,
        R[0, 1] * x + R[1, 1] * y + R[2, 1] * z,
        R[0, 2] * x + R[1, 2] * y + R[2, 2] * z,
    )


@jit
def from_box_axes(R: np.ndarray, x: float, y: float, z: float) -> tuple[float, float, float]:
    """``in_box_axes`` undone: the vector ``(x, y, z)`` given in a box's axes ``R`` (3, 3),
    in the world, ``R v``, as a tuple (no allocation)."""
    return (
        R[0, 0] * x + R[0, 1] * y + R[0, 2] * z,
        R[1, 0] * x + R[1, 1] * y + R[1, 2] * z,
        R[2, 0] * x + R[2, 1] * y + R[2, 2] * z,
    )


@jit
def box_distance(
    px: float, py: float, pz: float, center: np.ndarray, R: np.ndarray, half: np.ndarray
) -> float:
    """Signed distance (m) of the point ``(px, py, pz)`` to a box's surface, negative inside
    (``center`` (3,), axes ``R`` (3, 3), half edge lengths ``half`` (3,)); no allocation."""
    x, y, z = in_box_axes(R, px - center[0], py - center[1], pz - center[2])
    return box_distance_local(x, y, z, half[0], half[1], half[2])


@jit
def box_distance_local(x: float, y: float, z: float, h0: float, h1: float, h2: float) -> float:
    """``box_distance`` of a point ``(x, y, z)`` given in the box's own axes, from its centre,
    for half edge lengths ``(h0, h1, h2)``."""
    q0, q1, q2 = abs(x) - h0, abs(y) - h1, abs(z) - h2
    worst = max(max(max(-1e300, q0), q1), q2)
    if worst <= 0.0:
        return worst
    return math.sqrt(
        max(q0, 0.0) * max(q0, 0.0) + max(q1, 0.0) * max(q1, 0.0) + max(q2, 0.0) * max(q2, 0.0)
    )


@jit
def box_normal(p: np.ndarray, center: np.ndarray, R: np.ndarray, half: np.ndarray) -> np.ndarray:
    """The outward gradient of a box's signed distance at ``p`` (unit, (3,)): inside, the
    nearest face's normal, the direction in which the point leaves the box soonest."""
    local = in_box_axes(R, p[0] - center[0], p[1] - center[1], p[2] - center[2])
    q = (abs(local[0]) - half[0], abs(local[1]) - half[1], abs(local[2]) - half[2])
    side = (
        1.0 if local[0] >= 0.0 else -1.0,
        1.0 if local[1] >= 0.0 else -1.0,
        1.0 if local[2] >= 0.0 else -1.0,
    )
    if q[0] <= 0.0 and q[1] <= 0.0 and q[2] <= 0.0:  # inside: the nearest face (the first)
        k = 0 if q[0] >= q[1] and q[0] >= q[2] else 1 if q[1] >= q[2] else 2
        g = (side[0] if k == 0 else 0.0, side[1] if k == 1 else 0.0, side[2] if k == 2 else 0.0)
    else:  # the box's axes (scalars: one array, the result)
        g = (max(q[0], 0.0) * side[0], max(q[1], 0.0) * side[1], max(q[2], 0.0) * side[2])
        size = math.sqrt(g[0] ** 2 + g[1] ** 2 + g[2] ** 2)
        g = (g[0] / size, g[1] / size, g[2] / size)
    return np.array(from_box_axes(R, g[0], g[1], g[2]))


@jit
def point_in_box(
    point: np.ndarray, center: np.ndarray, rotation: np.ndarray, half: np.ndarray
) -> tuple[float, np.ndarray]:
    """``(box_distance, box_normal)`` of a point (3,)."""
    return (
        box_distance(point[0], point[1], point[2], center, rotation, half),
        box_normal(point, center, rotation, half),
    )
