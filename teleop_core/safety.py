"""What keeps the loop safe: actuator and operator limits, and the energy watchdog.

``Limits`` are the numbers the compiled ``kernels.limit`` enforces on every tick:
joint torques (ROBOTS.md's ``tau_peak`` of the Kraft-style master, ``tau_max`` of
the CESARm-style slave), how fast a torque may change (from zero to full in
``torque_rise_time``; Franka allows 1 N m/ms), the force reflected to the operator's
hand (25 N, a Kraft-class peak), and joint speeds (the slave's ``qd_max`` from
ROBOTS.md; the master's, which ROBOTS.md does not give, are an assumption in
``assets/kraft.json``).

``Watchdog`` is a passivity observer in the style of Hannaford and Ryu (2002) on the
control law's port, built from the potential terms of the Lyapunov function of the
paper's proof (eqs 22 and 28). The law is a set of virtual springs and dampers: the
energy stored in its springs, plus the work its held torques have done on the arms
(``kernels.limit``'s port work), less the energy the operator's commands put in, is
the excess X; a passive law never raises it. The port is every joint the law computes
a torque for, the Kraft's passive wrist roll too: the plant drops that torque, after
the law, but the coupling spring's energy still changes as the roll turns, by the work
of the torque the law computed there. The watchdog keeps a reference that follows X
down at once and creeps up at ``leak`` W (slow numerical drift); the law
has made energy it was not given when X rises more than ``threshold`` J, plus
``relative`` times the stored energy, above the reference. A sampled loop past its
stability bound (paper section XI) does that within a few periods. The limits act
after the law, on the torques applied, so they do not enter this check.
"""

from __future__ import annotations

import json
import math
from dataclasses import dataclass, fields

import numpy as np

from teleop_core import kernels

__all__ = ["LIMIT_NAMES", "Limits", "Watchdog", "active_limits"]

# The limits that can act, by the bit ``kernels.limit`` sets, in the order they are shown.
LIMIT_NAMES = {
    kernels.LIMIT_TORQUE_MASTER: "master torque",
    kernels.LIMIT_TORQUE_SLAVE: "slave torque",
    kernels.LIMIT_TORQUE_RATE: "torque rate",
    kernels.LIMIT_REFLECTED_FORCE: "reflected force",
    kernels.LIMIT_VELOCITY: "joint velocity",
    kernels.LIMIT_HAND: "hand force",
}


def active_limits(flags: int) -> tuple[str, ...]:
    """The names of the limits whose bits are set in ``flags``."""
    return tuple(name for bit, name in LIMIT_NAMES.items() if int(flags) & bit)


def _positive_vector(value, name: str, size: int) -> tuple[float, ...]:
    a = np.asarray(value, dtype=float) if not isinstance(value, str) else None
    if a is None or a.shape != (size,):
        raise ValueError(f"{name} must be {size} numbers, got {value!r}")
    if not np.all(np.isfinite(a)) or np.any(a <= 0.0):
        raise ValueError(f"{name} must be positive and finite, got {a.tolist()}")
    return tuple(float(v) for v in a)


def _model_table(name: str) -> dict:
    from teleop_core.assets import path

    return json.loads(path(f"{name}.json").read_text())


@dataclass(frozen=True)
class Limits:
    """Joint torques (N m) and speeds (rad/s) per joint, master then slave; the time a
    torque takes to rise from zero to its limit (s); the reflected force (N); the
    operator's hand: its peak force (N) and moment (N m); whether the energy and limit
    watchdogs may safe-stop the loop (``watchdog=False`` lets a loop past its stability
    bound show what it does: ``teleop_core.stability`` and demonstrations).

    The hand is a human's: a person pushes with some 100-200 N, and twists a handle with
    10-20 N m at the wrist and some 30 N m with the whole arm in a firm grip, so the hand
    model's springs and dampers (eq 24) are held to ``hand_force`` and ``hand_moment``
    however far its target is (``controller.hand_wrench``).
    """

    torque_master: tuple[float, ...]
    torque_slave: tuple[float, ...]
    velocity_master: tuple[float, ...]
    velocity_slave: tuple[float, ...]
    torque_rise_time: float = 0.01
    reflected_force: float = 25.0
    hand_force: float = 150.0
    hand_moment: float = 30.0
    watchdog: bool = True

    def __post_init__(self):
        if not isinstance(self.watchdog, (bool, np.bool_)):
            raise ValueError(f"watchdog must be True or False, got {self.watchdog!r}")
        object.__setattr__(self, "watchdog", bool(self.watchdog))
        for name, size in (("torque_master", 6), ("torque_slave", 7), ("velocity_master", 6),
                           ("velocity_slave", 7)):  # fmt: skip
            object.__setattr__(self, name, _positive_vector(getattr(self, name), name, size))
        for name, (low, high, unit) in (("torque_rise_time", (1e-4, 10.0, "s")),
                                        ("reflected_force", (0.1, 1000.0, "N")),
                                        ("hand_force", (0.1, 1000.0, "N")),
                                        ("hand_moment", (0.01, 100.0, "N m"))):  # fmt: skip
            v = getattr(self, name)
            if isinstance(v, bool) or not isinstance(v, (int, float, np.floating, np.integer)):
                raise ValueError(f"{name} must be a number, got {v!r}")
            if not math.isfinite(v) or not low <= v <= high:
                raise ValueError(f"{name} must be in [{low:g}, {high:g}] {unit}, got {v!r}")
            object.__setattr__(self, name, float(v))

    @classmethod
    def of(cls, master, slave, **fields) -> Limits:
        """The defaults for the plant's arms: their motors' torque limits (a passive joint
        gets its arm's smallest), the speeds of the model tables."""

        def torques(arm):
            tau = np.array(arm.torque_limit, dtype=float)
            tau[tau <= 0.0] = tau[tau > 0.0].min()
            return tau

        speeds_m = _model_table("kraft")["model"]["qd_max"]
        speeds_s = _model_table("cesarm")["dh"]["qd_max"]
        return cls(torques(master), torques(slave), speeds_m, speeds_s, **fields)

    @classmethod
    def field_names(cls) -> tuple[str, ...]:
        return tuple(f.name for f in fields(cls))

    def pack(self) -> np.ndarray:
        """The array ``kernels.limit`` reads (layout ``kernels.L_*``)."""
        tau = np.concatenate((self.torque_master, self.torque_slave))
        qd = np.concatenate((self.velocity_master, self.velocity_slave))
        out = np.empty(kernels.L_SIZE)
        out[kernels.L_TAU : kernels.L_TAU + 13] = tau
        out[kernels.L_RATE : kernels.L_RATE + 13] = tau / self.torque_rise_time
        out[kernels.L_QD : kernels.L_QD + 13] = qd
        # N m s/rad: the safe stop's damping meets the torque limit at the speed limit, a
        # speed brake (acting on the speed above the limit) at twice it
        out[kernels.L_DAMP : kernels.L_DAMP + 13] = tau / qd
        out[kernels.L_FORCE] = self.reflected_force
        return out


class Watchdog:
    """Notices a loop that gains energy it was not given (see the module's text)."""

    def __init__(self, threshold: float = 0.02, relative: float = 0.02, leak: float = 0.02):
        self.threshold = threshold  # J the loop may make before it is stopped, plus
        self.relative = relative  # this fraction of the energy stored in the law's springs
        self.leak = leak  # W the reference creeps up by: numerical drift, not instability
        self.limit = threshold  # J, the limit at the last check
        self.reference: float | None = None
        self.excess = 0.0  # J, X above the reference at the last check

    def rearm(self) -> None:
        """Start afresh (after a reset, a resume or a change of timing)."""
        self.reference = None
        self.excess = 0.0

    def check(self, X: float, dt: float, energy: float = 0.0) -> bool:
        """One look at the excess ``X`` (J) ``dt`` s after the last, with ``energy`` (J)
        stored in the law's springs now; True means stop."""
        if not math.isfinite(X):
            self.excess = math.inf
            return True
        if self.reference is None:
            self.reference = X
        self.reference = min(self.reference + self.leak * dt, X)
        self.excess = X - self.reference
        self.limit = self.threshold + self.relative * max(energy, 0.0)
        return self.excess > self.limit
