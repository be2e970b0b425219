"""Gain selection (Jansen et al. 1990, section XI): stiff, but free of limit cycles.

"The positional gain matrices for both the master and slave K_pm and K_ps will be set
to large values while avoiding a limit cycle phenomenon." How large depends on the
control period T. The estimate starts from the sampled-data passivity bound of
Colgate and Schenkel (1997) for a virtual spring K and damper B held over T on a
device with physical damping b:

    b > K T / 2 + B.

Their B is a damper on a differentiated position, which costs passivity. Here the
controllers damp the measured velocity, which adds to b instead (for a mass under a
sampled spring and damper the exact discrete condition is ``K T / 2 < b + B``, with
``B < 2 m / T`` as well). The light master dominates: through the mapping it sees
``alpha s^2 K_ps`` and ``alpha s^2 K_vs``, its effective mass m is its lightest
Cartesian inertia, and the hand supplies b. So

    K_ps_max = 2 (K_vs + K_vhand / (alpha s^2)) / T,
    and none at all if (alpha s^2 K_vs + K_vhand) T / m >= 2.

``max_stable_stiffness`` then confirms the estimate by short simulations, bisecting
between a stable and an unstable run; ``stability_map`` grids (K_ps, T) for a plot.
A run is unstable when L climbs above twice the energy it was given.
"""

from __future__ import annotations

import dataclasses
import math
from typing import NamedTuple

import numpy as np

from teleop_core.gains import Gains

__all__ = [
    "StabilityEstimate",
    "StabilityMap",
    "energy_gain",
    "max_stable_stiffness",
    "passivity_bound",
    "stability_map",
]

UNSTABLE = 2.0  # a run whose L peaks above this many times its energy budget is unstable


class StabilityEstimate(NamedTuple):
    control_period: float  # s
    bound: float  # N/m, the analytic estimate of K_ps_max (0 when damping alone is unstable)
    stable: float  # N/m, the stiffest K_ps seen stable in simulation
    unstable: float  # N/m, the softest K_ps seen unstable in simulation

    @property
    def confirmed(self) -> float:
        """The boundary the simulations bracket (geometric mean of the two), N/m."""
        return math.sqrt(self.stable * self.unstable)


class StabilityMap(NamedTuple):
    stiffness: np.ndarray  # (k,) K_ps values, N/m
    control_period: np.ndarray  # (t,) s
    gain: np.ndarray  # (t, k) peak L over energy budget of each run
    bound: np.ndarray  # (t,) the analytic K_ps_max at each T

    @property
    def stable(self) -> np.ndarray:
        return self.gain < UNSTABLE


def _with_stiffness(gains: Gains, K_ps: float) -> Gains:
    """The gains with K_ps set and the rotational stiffness scaled with it."""
    return dataclasses.replace(gains, K_ps=K_ps, K_ps_rot=gains.K_ps_rot * K_ps / gains.K_ps)


def passivity_bound(control_period: float, gains: Gains | None = None, scale: float = 2.0,
                    master_mass: float | None = None) -> float:  # fmt: skip
    """The analytic K_ps_max (N/m) at control period T (s); see the module docstring."""
    g = gains or Gains()
    if master_mass is None:
        from teleop_core.teleoperator import Teleoperator

        master_mass = Teleoperator().plant.master.lightest_cartesian_mass()
    reflect = g.alpha * scale**2
    if (reflect * g.K_vs + g.K_vhand) * control_period / master_mass >= 2.0:
        return 0.0
    return 2.0 * (g.K_vs + g.K_vhand / reflect) / control_period


def energy_gain(gains: Gains, control_period: float, seconds: float = 1.5) -> float:
    """Peak of L over the energy the run was given (L(0) + energy_in), after a 1 cm nudge.

    Below 1 the loop only dissipated; far above it, it made energy: a limit cycle.
    """
    from teleop_core.teleoperator import Teleoperator

    tele = Teleoperator(gains=gains, control_period=control_period)
    s = tele.state
    tele.set_hand_target(s.hand_target_position + [0.01, 0.0, 0.0], s.hand_target_wxyz)
    budget = s.lyapunov + tele.state.energy_in
    peak, every = 0.0, max(1, int(round(0.005 / control_period)))
    for _ in range(int(round(seconds / control_period / every))):
        tele.step(every)
        L = tele.state.lyapunov
        if not math.isfinite(L):
            return math.inf
        peak = max(peak, L)
        if peak > 10 * UNSTABLE * budget:
            break
    return peak / budget


def max_stable_stiffness(control_period: float, gains: Gains | None = None,
                         seconds: float = 1.5, rtol: float = 0.1) -> StabilityEstimate:  # fmt: skip
    """The highest stable K_ps at T: the passivity bound, confirmed by bisection in simulation."""
    g = gains or Gains()
    bound = passivity_bound(control_period, g)
    guess = bound if bound > 0 else g.K_ps

    def stable(K: float) -> bool:
        return energy_gain(_with_stiffness(g, K), control_period, seconds) < UNSTABLE

    lo, hi = guess / 2, guess * 2
    while not stable(lo):
        if lo < 1.0:  # the damping alone is unstable at this T: no stiffness is
            return StabilityEstimate(control_period, bound, 0.0, lo)
        hi, lo = lo, lo / 4
    while stable(hi) and hi < 1e6:
        lo, hi = hi, hi * 4
    while hi / lo > 1 + rtol:
        mid = math.sqrt(lo * hi)
        lo, hi = (mid, hi) if stable(mid) else (lo, mid)
    return StabilityEstimate(control_period, bound, lo, hi)


def stability_map(stiffness, control_period, gains: Gains | None = None,
                  seconds: float = 1.0) -> StabilityMap:  # fmt: skip
    """Energy gain of short runs over a grid of K_ps (N/m) and T (s), for a stability plot."""
    g = gains or Gains()
    K = np.asarray(stiffness, dtype=float)
    T = np.asarray(control_period, dtype=float)
    gain = np.array([[energy_gain(_with_stiffness(g, k), t, seconds) for k in K] for t in T])
    bound = np.array([passivity_bound(t, g) for t in T])
    return StabilityMap(K, T, gain, bound)
