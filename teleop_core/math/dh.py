"""Standard Denavit-Hartenberg kinematics: what the arm models are built from and checked against.

Convention of ``docs/arms.md``: ``A_i = Rz(theta_i + offset_i) Tz(d_i) Tx(a_i) Rx(alpha_i)``,
SI units, radians, base z up. Frame {i} is attached to link i; joint i turns about
``z_{i-1}`` through the origin of frame {i-1}; the tool point is the origin of frame {n}.
A table's offsets and twists may be written exactly, as text: ``"pi/2"``, ``"-pi/2"``,
``"pi"``, ``"3*pi/4"`` (``angle``), so that a right angle is a right angle to the last bit.
"""

from __future__ import annotations

import json
import math
import re
from collections.abc import Iterable
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
from numpy.typing import ArrayLike

from teleop_core.errors import ConfigError

__all__ = ["DHTable", "angle", "link_transform"]

_PI_TEXT = re.compile(r"^([+-]?)(?:(\d+(?:\.\d*)?)\*)?pi(?:/(\d+(?:\.\d*)?))?$")


def angle(value: float | int | str) -> float:
    """An angle of a table (rad): a number, or an exact multiple of pi written as text,
    ``"[-][k*]pi[/m]"`` (``"pi/2"``, ``"-pi/2"``, ``"3*pi/4"``); refused otherwise."""
    if isinstance(value, str):
        match = _PI_TEXT.match(value.replace(" ", ""))
        if match is None:
            raise ConfigError(f"an angle is a number (rad) or text such as 'pi/2', got {value!r}")
        sign, k, m = match.groups()
        result = math.pi * float(k or 1.0) / float(m or 1.0)
        return -result if sign == "-" else result
    if isinstance(value, bool) or not isinstance(value, (int, float)):
        raise ConfigError(f"an angle is a number (rad) or text such as 'pi/2', got {value!r}")
    return float(value)


def _angles(values: Iterable[float | str]) -> np.ndarray:
    try:
        return np.array([angle(v) for v in values], dtype=float)
    except TypeError:
        raise ConfigError(f"a DH column of angles must be a list, got {values!r}") from None


def link_transform(theta: float, d: float, a: float, alpha: float) -> np.ndarray:
    """``Rz(theta) Tz(d) Tx(a) Rx(alpha)`` as a (4, 4) homogeneous transform."""
    ct, st = np.cos(theta), np.sin(theta)
    ca, sa = np.cos(alpha), np.sin(alpha)
    return np.array(
        [
            [ct, -st * ca, st * sa, a * ct],
            [st, ct * ca, -ct * sa, a * st],
            [0.0, sa, ca, d],
            [0.0, 0.0, 0.0, 1.0],
        ]
    )


@dataclass(frozen=True)
class DHTable:
    """One arm's table: joint names and the four DH columns, plus its mass properties.

    ``inertia`` holds each link's moments about its centre of mass along the axes of its
    DH frame, ``products`` its products of inertia there (Ixy, Ixz, Iyz; zero unless the
    table gives ``inertia_products_com_link_frame``): ``inertia_tensor(i)`` is the whole."""

    joints: tuple[str, ...]
    offset: np.ndarray
    d: np.ndarray
    a: np.ndarray
    alpha: np.ndarray
    mass: np.ndarray
    com: np.ndarray  # (n, 3) m, centre of mass of link i in frame {i}
    inertia: np.ndarray  # (n, 3) kg m^2, Ixx, Iyy, Izz at the COM along frame {i}'s axes
    # (n, 3) kg m^2, Ixy, Ixz, Iyz likewise; none given: zero
    products: np.ndarray = field(default_factory=lambda: np.zeros((0, 3)))

    def __post_init__(self) -> None:
        n = len(self.joints)
        if np.size(self.products) == 0:
            object.__setattr__(self, "products", np.zeros((n, 3)))
        for name in ("offset", "d", "a", "alpha", "mass"):
            if np.shape(getattr(self, name)) != (n,):
                raise ConfigError(f"DH column {name!r} must have {n} entries")
        for name in ("com", "inertia", "products"):
            if np.shape(getattr(self, name)) != (n, 3):
                raise ConfigError(f"DH field {name!r} must have shape ({n}, 3)")

    @property
    def n(self) -> int:
        return len(self.joints)

    @classmethod
    def from_dict(cls, table: dict[str, Any]) -> DHTable:
        n = len(table["joints"])
        return cls(
            joints=tuple(table["joints"]),
            offset=_angles(table["offset"]),
            d=np.asarray(table["d"], dtype=float),
            a=np.asarray(table["a"], dtype=float),
            alpha=_angles(table["alpha"]),
            mass=np.asarray(table["mass"], dtype=float),
            com=np.asarray(table["com_in_link_frame"], dtype=float),
            inertia=np.asarray(table["inertia_diag_com_link_frame"], dtype=float),
            products=np.asarray(
                table.get("inertia_products_com_link_frame", np.zeros((n, 3))), dtype=float
            ),
        )

    @classmethod
    def from_json(cls, path: str | Path) -> DHTable:
        return cls.from_dict(json.loads(Path(path).read_text())["dh"])

    def inertia_tensor(self, i: int) -> np.ndarray:
        """Link i's (0-based) inertia tensor about its centre of mass in its DH frame (3, 3)."""
        (ixx, iyy, izz), (ixy, ixz, iyz) = self.inertia[i], self.products[i]
        return np.array([[ixx, ixy, ixz], [ixy, iyy, iyz], [ixz, iyz, izz]])

    def link(self, i: int, theta: float = 0.0) -> np.ndarray:
        """``A_i`` at joint angle ``theta`` (rad), for 0-based link index i."""
        return link_transform(theta + self.offset[i], self.d[i], self.a[i], self.alpha[i])

    def frames(self, q: ArrayLike) -> np.ndarray:
        """Frames ``T_0 .. T_n`` of the base and every link at joint angles q: (n + 1, 4, 4)."""
        q = np.asarray(q, dtype=float)
        if q.shape != (self.n,):
            raise ConfigError(f"q must have shape ({self.n},), got {q.shape}")
        T = np.empty((self.n + 1, 4, 4))
        T[0] = np.eye(4)
        for i in range(self.n):
            T[i + 1] = T[i] @ self.link(i, q[i])
        return T
