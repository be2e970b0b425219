"""Standard Denavit-Hartenberg kinematics: what the arm models are built from and checked against.

Convention of ``docs/arms.md``: ``A_i = Rz(theta_i + offset_i) Tz(d_i) Tx(a_i) Rx(alpha_i)``,
SI units, radians, base z up. Frame {i} is attached to link i; joint i turns about
``z_{i-1}`` through the origin of frame {i-1}; the tool point is the origin of frame {n}.
"""

from __future__ import annotations

import json
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
from numpy.typing import ArrayLike

from teleop_core.errors import ConfigError

__all__ = ["DHTable", "link_transform"]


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
    """One arm's table: joint names and the four DH columns, plus its mass properties."""

    joints: tuple[str, ...]
    offset: np.ndarray
    d: np.ndarray
    a: np.ndarray
    alpha: np.ndarray
    mass: np.ndarray
    com: np.ndarray  # (n, 3) m, centre of mass of link i in frame {i}
    inertia: np.ndarray  # (n, 3) kg m^2, principal moments at the COM along frame {i}'s axes

    def __post_init__(self) -> None:
        n = len(self.joints)
        for name in ("offset", "d", "a", "alpha", "mass"):
            if np.shape(getattr(self, name)) != (n,):
                raise ConfigError(f"DH column {name!r} must have {n} entries")
        for name in ("com", "inertia"):
            if np.shape(getattr(self, name)) != (n, 3):
                raise ConfigError(f"DH field {name!r} must have shape ({n}, 3)")

    @property
    def n(self) -> int:
        return len(self.joints)

    @classmethod
    def from_dict(cls, table: dict[str, Any]) -> DHTable:
        return cls(
            joints=tuple(table["joints"]),
            offset=np.asarray(table["offset"], dtype=float),
            d=np.asarray(table["d"], dtype=float),
            a=np.asarray(table["a"], dtype=float),
            alpha=np.asarray(table["alpha"], dtype=float),
            mass=np.asarray(table["mass"], dtype=float),
            com=np.asarray(table["com_in_link_frame"], dtype=float),
            inertia=np.asarray(table["inertia_diag_com_link_frame"], dtype=float),
        )

    @classmethod
    def from_json(cls, path: str | Path) -> DHTable:
        return cls.from_dict(json.loads(Path(path).read_text())["dh"])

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
