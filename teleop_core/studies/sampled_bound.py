"""The sampled-data stability bound of the loop's gains (Jansen et al. 1990, section XI).

The loop, linearised at the home pose, is two rigid arms
(joint mass matrices ``M_m``, ``M_s``) under the torques of eqs 15-17 and 24 held over
each period: ``tau = -K q - D v`` with the joint-space stiffness and damping

    K = A C^T diag(K_p) C + H^T diag(K_h) H + J_elb^T K_pselb J_elb,
    D = A C^T diag(K_v) C + H^T diag(B_h) H + k_damp,

where ``C = [-J_m, J_s]`` maps joint motion to the error e (rotation rows halved:
``de = 1/2 dtheta`` near alignment, docs/design.md eq 21), ``A = diag(alpha, 1)`` weights
the master's share (eq 16), ``H`` is the master's ``J_mfr`` and a master's joint
without a motor feels only the hand. The exact zero-order-hold step of
``M qdd = tau`` is

    q+ = q + T v - T^2/2 M^-1 (K q + D v),    v+ = v - T M^-1 (K q + D v),

and the sampled loop is stable when every eigenvalue of that step lies inside the
unit circle. For one mass this is Colgate and Schenkel's (1997) pair ``K T / 2 < B``
and ``B T / m < 2``; here the second one binds first at long T: the master's light
wrist under the hand's damping and the reflected ``alpha s^2 K_vs`` rings at the
Nyquist rate from about 5 ms at the defaults, whatever K_ps is (the limits then hold
it in a small limit cycle). ``passivity_bound`` returns the largest K_ps (with
K_ps_rot scaled alike) for which the step is stable at a period ``1 + MARGIN`` times
T (the torque-rate limit and the plant's own lag are not in the model), and 0 where
the damping alone is unstable there.
``teleop_core.studies.stability`` checks this bound against simulated runs.
"""

from __future__ import annotations

import dataclasses
import functools
import math

import numpy as np

from teleop_core.errors import ConfigError
from teleop_core.law.gains import _RANGES, Gains
from teleop_core.loop.teleoperator import Teleoperator

__all__ = ["MARGIN", "passivity_bound", "sampled_step_radius"]

MARGIN = 0.1  # the analytic bound is that of a period this much longer than T
K_MAX = 1e6  # N/m, the stiffest K_ps a Gains allows
PERIOD_RANGE = (0.2e-3, 20e-3)  # s, as Teleoperator's control_period
K_PS_ROT_MAX = _RANGES["K_ps_rot"][1]  # N m, the largest K_ps_rot a Gains allows


def _period(control_period: object) -> float:
    lo, hi = PERIOD_RANGE
    if isinstance(control_period, bool) or not isinstance(control_period, (int, float)):
        raise ConfigError(f"control_period must be a number of seconds, got {control_period!r}")
    if not math.isfinite(control_period) or not lo <= control_period <= hi:
        raise ConfigError(
            f"control_period must be in [{lo * 1e3:g}, {hi * 1e3:g}] ms, got {control_period!r} s"
        )
    return float(control_period)


def with_stiffness(gains: Gains, K_ps: float) -> Gains:
    """The gains with K_ps set and the rotational stiffness scaled with it (within its range)."""
    K_rot = min(gains.K_ps_rot * K_ps / gains.K_ps, K_PS_ROT_MAX)
    return dataclasses.replace(gains, K_ps=K_ps, K_ps_rot=K_rot)


@functools.lru_cache(maxsize=8)
def _home_geometry(
    scale: float,
) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray, np.ndarray, int]:
    """The Jacobians and mass matrices of the loop at its home pose (see the module text)."""
    tele = Teleoperator(scale=scale)
    master, slave = tele.plant.master, tele.plant.slave
    J_mfr = master.tool_jacobian()
    C = np.hstack((-tele.mapping.jacobian(J_mfr), slave.tool_jacobian()))
    C[3:] *= 0.5
    M = np.zeros((master.n + slave.n,) * 2)
    M[: master.n, : master.n] = master.mass_matrix()
    M[master.n :, master.n :] = slave.mass_matrix()
    drive = np.concatenate((master.actuated, np.ones(slave.n, bool)))
    return C, J_mfr, slave.elbow_jacobian(), np.linalg.inv(M), drive, master.n


def _stiffness_damping(g: Gains, scale: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Joint-space K and D (N m/rad, N m s/rad) of the linearised loop, and M^-1."""
    C, J_mfr, J_elb, M_inv, drive, nm = _home_geometry(scale)
    share = np.where(np.arange(C.shape[1]) < nm, g.alpha, 1.0) * drive  # eq 16's alpha
    K = share[:, None] * (C.T @ (np.repeat([g.K_ps, g.K_ps_rot], 3)[:, None] * C))
    D = share[:, None] * (C.T @ (np.repeat([g.K_vs, g.K_vs_rot], 3)[:, None] * C))
    H_k = J_mfr.copy()
    H_k[3:] *= 0.5  # the hand's spring acts on de_h, its damper on omega (eq 24)
    K[:nm, :nm] += H_k.T @ (g.stiffness_hand()[:, None] * H_k)
    D[:nm, :nm] += J_mfr.T @ (g.damping_hand()[:, None] * J_mfr)
    K[nm:, nm:] += J_elb.T @ (np.asarray(g.K_pselb)[:, None] * J_elb)
    D[nm:, nm:] += g.k_damp * np.eye(K.shape[0] - nm)
    return K, D, M_inv


def sampled_step_radius(
    control_period: float, gains: Gains | None = None, scale: float = 2.0
) -> float:
    """Spectral radius of the linearised loop's zero-order-hold step over T (s); below 1
    is stable (see the module text)."""
    K, D, M_inv = _stiffness_damping(gains or Gains(), scale)
    T, n = control_period, K.shape[0]
    a, b = M_inv @ K, M_inv @ D
    step = np.eye(2 * n)
    step[:n, :n] -= 0.5 * T * T * a
    step[:n, n:] = T * np.eye(n) - 0.5 * T * T * b
    step[n:, :n] = -T * a
    step[n:, n:] -= T * b
    return float(np.abs(np.linalg.eigvals(step)).max())


def passivity_bound(control_period: float, gains: Gains | None = None, scale: float = 2.0) -> float:
    """The analytic K_ps_max (N/m) at control period T (s): the largest K_ps whose
    linearised sampled loop is stable at ``(1 + MARGIN) T``; 0 where the damping alone
    is not. Never above the simulated boundary for T in 0.5-20 ms at the defaults."""
    T = _period(control_period) * (1.0 + MARGIN)
    g = gains or Gains()

    def stable(K: float) -> bool:
        return sampled_step_radius(T, with_stiffness(g, K), scale) < 1.0

    lo, hi = 1.0, K_MAX
    if not stable(lo):
        return 0.0
    if stable(hi):
        return hi
    while hi / lo > 1.001:
        mid = math.sqrt(lo * hi)
        lo, hi = (mid, hi) if stable(mid) else (lo, mid)
    return lo
