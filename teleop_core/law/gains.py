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

from teleop_core.arms.arm import Arm
from teleop_core.arms.figures import elbow_height_mass, lightest_cartesian_mass
from teleop_core.errors import ConfigError

__all__ = ["Gains", "RULE", "for_arms"]

# The rule that derives a pair's default gains (``for_arms``): each loop's natural
# frequency (rad/s) and damping ratio, those of the gains tuned for the default pair
# (``assets.DEFAULT_PAIR``: the class defaults below, which the rule gives back for it).
RULE = {
    "slave": (22.2, 0.355),  # x: sqrt(K_ps / m_s), K_vs / (2 sqrt(K_ps m_s))
    "slave_rot": (65.6, 0.82),  # the same with K_ps_rot per unit de, on I_s
    "hand": (28.58, 1.715),  # on the master's lightest mass m_m
    "hand_rot": (33.4, 0.418),  # on the master's lightest rotational inertia I_m
    "elbow": (5.17, None),  # K_pselb's height on the elbow's vertical mass
}
ALPHA = 0.5  # the force scale a pair gets unless its master is too light for it
NOMINAL_PERIOD = 1e-3  # s, the period the defaults are derived for
K_DAMP_RATE = 18.8  # 1/s: eq 15's k_damp over the slave's lightest joint inertia, the tuned pair's
SAMPLED = 0.1  # no loop's frequency times the control period above this
DAMPED = 0.5  # no loop's damping times T over its inertia above this (2 is unstable)
ELBOW_SHARE = 0.4  # the elbow's height stiffness at most this share of K_ps (the tuned pair's)

# Allowed ranges: (low, high, unit). Zero is allowed where a term may be switched off.
_RANGES = {
    "K_ps": (1.0, 1e6, "N/m"),
    "K_ps_rot": (0.01, 1e5, "N m"),
    "K_vs": (0.0, 1e5, "N s/m"),
    "K_vs_rot": (0.0, 1e4, "N m s"),
    "alpha": (0.001, 100.0, ""),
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

    def __post_init__(self) -> None:
        for f in fields(self):
            value = getattr(self, f.name)
            low, high, unit = _RANGES[f.name]
            if f.name == "K_pselb":
                if np.shape(value) != (3,):
                    raise ConfigError(
                        f"K_pselb must be 3 diagonal entries (x, y, z), got {value!r}"
                    )
                values = tuple(value)
            else:
                values = (value,)
            for v in values:
                if isinstance(v, bool) or not isinstance(v, (int, float, np.floating, np.integer)):
                    raise ConfigError(f"gain {f.name} must be a number, got {v!r}")
                if not math.isfinite(v) or not low <= v <= high:
                    raise ConfigError(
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


def _round(value: float) -> float:
    """Two significant figures."""
    return float(f"{value:.2g}") if value > 0 else 0.0


def for_arms(
    master: Arm,
    slave: Arm,
    scale: float,
    control_period: float = NOMINAL_PERIOD,
    alpha: float = ALPHA,
) -> Gains:
    """The default gains of a pair of arms (``teleop_core.Arm``, at their home pose), for
    the mapping's position scale s and a control period T (s): the product's 1 ms unless
    asked, so that a loop run at another period runs the same gains (what the stability
    studies vary is the period, not the gains).

    1. Each loop gets the natural frequency and damping ratio of ``RULE`` on its arm's
       lightest Cartesian inertia at home (``arm_figures.lightest_cartesian_mass``): the slave's
       coupling on the slave's (m_s, I_s), the operator's hand on the master's (m_m, I_m),
       the elbow's height on the elbow's vertical mass.
    2. No loop's frequency may pass ``SAMPLED / T`` rad/s, and no damping B may pass
       ``DAMPED`` times its inertia over T (a damper held over a period is unstable from
       2 M / T on). The elbow's stiffness is at most ``ELBOW_SHARE`` of the tool
       coupling's (eq 15 acts on the tool too). ``k_damp`` is ``K_DAMP_RATE`` times the
       slave's lightest joint inertia at home, as for the tuned pair (more holds a light
       slave back, none leaves its heavy directions ringing); it is far under the
       sampled bound (2 M_jj / T is 2000 /s at 1 ms).
    3. The master feels ``alpha K_ps s^2`` and ``alpha K_vs s^2`` on m_m, ``alpha K_ps_rot``
       and ``alpha K_vs_rot`` on I_m (eqs 13-14 through the mapping). ``alpha``, the force
       scale, is ``ALPHA`` (0.5) unless those break the bounds of 2 on the master: then
       it is lowered until they hold, so a light master feels a scaled-down slave.

    Values are rounded to two significant figures. For the default pair
    (``assets.DEFAULT_PAIR``) this gives the class defaults back.
    """
    m_s, I_s = lightest_cartesian_mass(slave), lightest_cartesian_mass(slave, slice(3, 6))
    m_m, I_m = lightest_cartesian_mass(master), lightest_cartesian_mass(master, slice(3, 6))
    T = control_period
    w_max = SAMPLED / T

    def loop(mass: float, rule: str, cap: float = math.inf) -> tuple[float, float]:
        w, zeta = RULE[rule]
        K = _round(min(mass * min(w, w_max) ** 2, cap))
        B = min(2.0 * zeta * math.sqrt(K * mass), DAMPED * mass / T) if zeta else 0.0
        return K, _round(B)

    K_ps, K_vs = loop(m_s, "slave")
    K_ps_rot, K_vs_rot = loop(I_s, "slave_rot")
    K_phand, K_vhand = loop(m_m, "hand")
    K_phand_rot, K_vhand_rot = loop(I_m, "hand_rot")
    K_elb, _ = (
        loop(elbow_height_mass(slave), "elbow", ELBOW_SHARE * K_ps)
        if slave.has_elbow
        else (0.0, 0.0)
    )
    k_damp = _round(K_DAMP_RATE * slave.home_inertia)
    alpha = min(
        alpha,
        m_m * w_max**2 / (K_ps * scale**2),
        I_m * w_max**2 / K_ps_rot,
        DAMPED * m_m / (K_vs * scale**2 * T),
        DAMPED * I_m / (K_vs_rot * T),
    )
    return Gains(
        K_ps=K_ps,
        K_ps_rot=K_ps_rot,
        K_vs=K_vs,
        K_vs_rot=K_vs_rot,
        alpha=_round(alpha),
        K_pselb=(0.0, 0.0, K_elb),
        k_damp=k_damp,
        K_phand=K_phand,
        K_phand_rot=K_phand_rot,
        K_vhand=K_vhand,
        K_vhand_rot=K_vhand_rot,
    )
