"""The Lyapunov function of the stability proof (Jansen et al. 1990, eqs 22 and 28, DESIGN.md).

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

from teleop_core.controller import hand_energy

__all__ = ["LyapunovTerms", "lyapunov"]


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


def lyapunov(
    qd_m,
    M_m,
    qd_s,
    M_s,
    e,
    K_pm,
    e_h,
    K_phand,
    e_elb,
    K_pselb,
    depths,
    K_env,
    alpha: float,
    artificial: float = 0.0,
    hand_peak=(np.inf, np.inf),
) -> LyapunovTerms:
    """Eq 22 with eq 28's contact terms. Gains as (6,) or (3,) diagonals; depths, K_env (k,);
    ``artificial`` the artificial walls' energy (J, already weighted); ``hand_peak`` the
    hand's (force N, moment N m), beyond which its springs' potential grows linearly
    (``controller.hand_energy``)."""
    depths = np.asarray(depths, dtype=float)
    return LyapunovTerms(
        0.5 * float(qd_m @ M_m @ qd_m),
        0.5 * alpha * float(qd_s @ M_s @ qd_s),
        0.5 * float(e @ (K_pm * e)),
        hand_energy(e_h, K_phand, hand_peak),
        0.5 * alpha * float(e_elb @ (np.asarray(K_pselb) * e_elb)),
        0.5 * alpha * float(np.sum(np.asarray(K_env) * depths**2)),
        float(artificial),
    )
