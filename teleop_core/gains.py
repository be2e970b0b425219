"""Controller, hand and elbow gains (Jansen et al. 1990, eqs 14-17, 24), named as in the paper.

Gains are isotropic within each block: a translational stiffness ``K`` (N/m) and a
rotational one ``K_rot`` (N m per unit of the Euler-parameter error ``de``, which has
no unit); dampings likewise in N s/m and N m s. The stiffness matrices of the paper
are ``diag(K, K, K, K_rot, K_rot, K_rot)``.

The master's gains are not free: ``K_pm = alpha K_ps`` and ``K_vm = alpha K_vs``
(eqs 13-14 and the proof of section VIII), so ``alpha`` is the force scale.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, fields

import numpy as np

__all__ = ["Gains"]

# Allowed ranges: (low, high, unit). Zero is allowed where a term may be switched off.
_RANGES = {
    "K_ps": (1.0, 1e6, "N/m"),
    "K_ps_rot": (0.01, 1e5, "N m"),
    "K_vs": (0.0, 1e5, "N s/m"),
    "K_vs_rot": (0.0, 1e4, "N m s"),
    "alpha": (0.01, 100.0, ""),
    "K_pselb": (0.0, 1e5, "N/m"),
    "k_damp": (0.0, 1e3, "N m s/rad"),
    "K_phand": (0.0, 1e5, "N/m"),
    "K_phand_rot": (0.0, 1e3, "N m"),
    "K_vhand": (0.0, 1e4, "N s/m"),
    "K_vhand_rot": (0.0, 1e2, "N m s"),
}


@dataclass(frozen=True)
class Gains:
    """All gains of the loop. Defaults track well and are stable at T = 1 ms.

    Slave stiffness controller (eq 17): ``K_ps``, ``K_ps_rot``, ``K_vs``, ``K_vs_rot``.
    Master (eq 16): ``alpha`` times the slave's. Redundancy (eq 15): ``K_pselb`` is the
    diagonal (x, y, z) of the positive semi-definite elbow stiffness, by default the
    height alone; ``k_damp`` damps every slave joint. Hand (eq 24): ``K_phand``,
    ``K_phand_rot``, ``K_vhand``, ``K_vhand_rot``.
    """

    K_ps: float = 2500.0
    K_ps_rot: float = 200.0
    K_vs: float = 80.0
    K_vs_rot: float = 5.0
    alpha: float = 0.5
    K_pselb: tuple[float, float, float] = (0.0, 0.0, 1000.0)
    k_damp: float = 1.0
    K_phand: float = 500.0
    K_phand_rot: float = 20.0
    K_vhand: float = 60.0
    K_vhand_rot: float = 0.5

    def __post_init__(self):
        for f in fields(self):
            value = getattr(self, f.name)
            low, high, unit = _RANGES[f.name]
            if f.name == "K_pselb":
                if np.shape(value) != (3,):
                    raise ValueError(f"K_pselb must be 3 diagonal entries (x, y, z), got {value!r}")
                values = tuple(value)
            else:
                values = (value,)
            for v in values:
                if isinstance(v, bool) or not isinstance(v, (int, float, np.floating, np.integer)):
                    raise ValueError(f"gain {f.name} must be a number, got {v!r}")
                if not math.isfinite(v) or not low <= v <= high:
                    raise ValueError(
                        f"gain {f.name} must be in [{low:g}, {high:g}] {unit}, got {v!r}"
                    )
            clean = tuple(float(v) for v in values)
            object.__setattr__(self, f.name, clean if f.name == "K_pselb" else clean[0])

    @property
    def K_pm(self) -> float:
        """Master translational stiffness, N/m: ``alpha K_ps``."""
        return self.alpha * self.K_ps

    @property
    def K_pm_rot(self) -> float:
        return self.alpha * self.K_ps_rot

    @property
    def K_vm(self) -> float:
        return self.alpha * self.K_vs

    @property
    def K_vm_rot(self) -> float:
        return self.alpha * self.K_vs_rot

    def stiffness_slave(self) -> np.ndarray:
        """``diag(K_ps)`` of eq 17 as a (6,) vector."""
        return np.repeat([self.K_ps, self.K_ps_rot], 3)

    def damping_slave(self) -> np.ndarray:
        return np.repeat([self.K_vs, self.K_vs_rot], 3)

    def stiffness_hand(self) -> np.ndarray:
        return np.repeat([self.K_phand, self.K_phand_rot], 3)

    def damping_hand(self) -> np.ndarray:
        return np.repeat([self.K_vhand, self.K_vhand_rot], 3)

    @classmethod
    def field_names(cls) -> tuple[str, ...]:
        return tuple(f.name for f in fields(cls))
