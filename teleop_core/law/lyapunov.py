"""The Lyapunov function of the stability proof (Jansen et al. 1990, eqs 22 and 28, docs/design.md).

With ``K_pm = alpha K_ps``, ``K_vm = alpha K_vs``, ``K_elb = alpha K_pselb`` and
``K_p3 = alpha K_env``:

    L = 1/2 qd_m^T M_m qd_m + alpha/2 qd_s^T M_s qd_s
      + 1/2 e^T K_pm e + 1/2 e_h^T K_phand e_h   (linear beyond the hand's peak force)
      + alpha/2 e_elb^T K_pselb e_elb + alpha/2 sum K_env d^2
      + alpha/2 sum K_i d_i^2                  (artificial walls, ``fixtures``)

in joules. With the hand target still, ``dL/dt <= 0``; when the operator moves it,
``L(t) - L(0) <= energy put in``.
"""

from __future__ import annotations

from typing import NamedTuple

import numpy as np
from numpy.typing import ArrayLike

from teleop_core.compiled import jit
from teleop_core.law.controller import hand_energy

__all__ = ["LyapunovTerms", "lyapunov", "potential"]


class LyapunovTerms(NamedTuple):
    kinetic_master: float  # J
    kinetic_slave: float  # J, weighted by alpha
    coupling: float  # J
    hand: float  # J
    elbow: float  # J, weighted by alpha
    contact: float  # J, weighted by alpha
    artificial: float = 0.0  # J, the artificial walls' springs, weighted by alpha

    @property
    def total(self) -> float:
        return float(sum(self))


@jit(inline=True)  # into tick.evaluate
def potential(
    e: np.ndarray,
    K_pm: np.ndarray,
    e_h: np.ndarray,
    K_phand: np.ndarray,
    hand_peak: np.ndarray,
    e_elb: np.ndarray,
    K_pselb: np.ndarray,
    depths: np.ndarray,
    K_env: np.ndarray,
    alpha: float,
) -> tuple[float, float, float, float]:
    """The springs' terms of L (J): coupling, hand (held to ``hand_peak``), elbow (weighted
    by alpha) and contact (weighted by alpha); the watchdog's stored energy (with the
    artificial walls' ``fixtures`` energy)."""
    coupling, elbow, contact = 0.0, 0.0, 0.0
    for i in range(6):
        coupling += e[i] * K_pm[i] * e[i]
    for i in range(3):
        elbow += e_elb[i] * K_pselb[i] * e_elb[i]
    for i in range(depths.shape[0]):
        contact += K_env[i] * depths[i] * depths[i]
    return (
        0.5 * coupling,
        hand_energy(e_h, K_phand, hand_peak),
        0.5 * alpha * elbow,
        0.5 * alpha * contact,
    )


def lyapunov(
    qd_m: np.ndarray,
    M_m: np.ndarray,
    qd_s: np.ndarray,
    M_s: np.ndarray,
    e: ArrayLike,
    K_pm: ArrayLike,
    e_h: ArrayLike,
    K_phand: ArrayLike,
    e_elb: ArrayLike,
    K_pselb: ArrayLike,
    depths: ArrayLike,
    K_env: ArrayLike,
    alpha: float,
    artificial: float = 0.0,
    hand_peak: ArrayLike = (np.inf, np.inf),
) -> LyapunovTerms:
    """Eq 22 with eq 28's contact terms. Gains as (6,) or (3,) diagonals; depths, K_env (k,);
    ``artificial`` the artificial walls' energy (J, already weighted); ``hand_peak`` the
    hand's (force N, moment N m), beyond which its springs' potential grows linearly
    (``controller.hand_energy``)."""

    def array(x: ArrayLike, size: int | None = None) -> np.ndarray:
        a = np.ascontiguousarray(x, dtype=float)
        return a if size is None else a.reshape(size)

    coupling, hand, elbow, contact = potential(
        array(e),
        array(K_pm),
        array(e_h),
        array(K_phand),
        array(hand_peak),
        array(e_elb),
        array(K_pselb),
        array(depths, -1),
        array(K_env, -1),
        float(alpha),
    )
    return LyapunovTerms(
        0.5 * float(qd_m @ M_m @ qd_m),
        0.5 * alpha * float(qd_s @ M_s @ qd_s),
        coupling,
        hand,
        elbow,
        contact,
        float(artificial),
    )
