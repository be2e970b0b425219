"""The actuator and operator limits the loop keeps to.

``Limits`` are the numbers the compiled ``enforce`` enforces on every tick:
joint torques (each arm's motors', from its table or MJCF), how fast a torque may
change (from zero to full in ``torque_rise_time``; Franka allows 1 N m/ms), the force
reflected to the operator's hand (by default the master's peak force at home,
``arm_figures.peak_force``), and joint speeds (each arm's ``qd_max``: the scene carries them as
``<numeric name="{prefix}qd_max">``, which ``Arm.velocity_limit`` reads).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, fields
from typing import Any

import numpy as np
from numpy.typing import ArrayLike

from teleop_core.arms.arm import Arm
from teleop_core.arms.figures import peak_force
from teleop_core.errors import ConfigError

__all__ = [
    "L_DAMP",
    "L_FORCE",
    "L_PORT",
    "L_QD",
    "L_RATE",
    "L_SIZE",
    "L_TAU",
    "MAX_JOINTS",
    "Limits",
]

MAX_JOINTS = 12  # an arm's joints the loop has room for (``kernel.layout``)
# The packed limits (``Limits.pack``) that ``kernel.safety.enforce`` reads, each over both
# arms' joints (the master's, then the slave's): torque, torque rate, speed, the brakes'
# damping; the reflected force's bound; the weights of the port work, the Lyapunov
# function's: 1 (master), alpha (slave).
_B = 2 * MAX_JOINTS
L_TAU, L_RATE, L_QD, L_DAMP, L_FORCE, L_PORT, L_SIZE = (
    0,
    _B,
    2 * _B,
    3 * _B,
    4 * _B,
    4 * _B + 1,
    5 * _B + 1,
)


def _positive_vector(value: ArrayLike, name: str) -> tuple[float, ...]:
    """``value`` as 1 to ``MAX_JOINTS`` positive finite numbers (one per joint)."""
    a = np.asarray(value, dtype=float) if not isinstance(value, str) else None
    if a is None or a.ndim != 1 or not 1 <= a.size <= MAX_JOINTS:
        raise ConfigError(f"{name} must be 1 to {MAX_JOINTS} numbers, got {value!r}")
    if not np.all(np.isfinite(a)) or np.any(a <= 0.0):
        raise ConfigError(f"{name} must be positive and finite, got {a.tolist()}")
    return tuple(float(v) for v in a)


@dataclass(frozen=True)
class Limits:
    """Joint torques (N m) and speeds (rad/s) per joint, master then slave; the time a
    torque takes to rise from zero to its limit (s); the reflected force (N); the
    operator's hand: its peak force (N) and moment (N m); whether the energy and limit
    watchdogs may safe-stop the loop (``watchdog=False`` lets a loop past its stability
    bound show what it does: ``teleop_core.studies.stability`` and demonstrations).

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

    def __post_init__(self) -> None:
        if not isinstance(self.watchdog, (bool, np.bool_)):
            raise ConfigError(f"watchdog must be True or False, got {self.watchdog!r}")
        object.__setattr__(self, "watchdog", bool(self.watchdog))
        for arm in ("master", "slave"):  # a torque and a speed per joint
            tau = _positive_vector(getattr(self, f"torque_{arm}"), f"torque_{arm}")
            qd = _positive_vector(getattr(self, f"velocity_{arm}"), f"velocity_{arm}")
            if len(tau) != len(qd):
                raise ConfigError(
                    f"torque_{arm} and velocity_{arm} must have a number per "
                    f"joint each, got {len(tau)} and {len(qd)}"
                )
            object.__setattr__(self, f"torque_{arm}", tau)
            object.__setattr__(self, f"velocity_{arm}", qd)
        for name, (low, high, unit) in (
            ("torque_rise_time", (1e-4, 10.0, "s")),
            ("reflected_force", (0.1, 1000.0, "N")),
            ("hand_force", (0.1, 1000.0, "N")),
            ("hand_moment", (0.01, 100.0, "N m")),
        ):
            v = getattr(self, name)
            if isinstance(v, bool) or not isinstance(v, (int, float, np.floating, np.integer)):
                raise ConfigError(f"{name} must be a number, got {v!r}")
            if not math.isfinite(v) or not low <= v <= high:
                raise ConfigError(f"{name} must be in [{low:g}, {high:g}] {unit}, got {v!r}")
            object.__setattr__(self, name, float(v))

    @classmethod
    def of(cls, master: Arm, slave: Arm, **fields: Any) -> Limits:
        """The defaults for the plant's arms: their motors' torque limits (a passive joint
        gets its arm's smallest), their joints' speed limits (``Arm.velocity_limit``, from
        the model), and the master's peak force at home as the reflected force's bound
        (``arm_figures.peak_force``)."""

        def torques(arm: Arm) -> tuple[float, ...]:
            tau = np.array(arm.torque_limit, dtype=float)
            tau[tau <= 0.0] = tau[tau > 0.0].min()
            return tuple(tau.tolist())

        fields.setdefault("reflected_force", peak_force(master))
        return cls(
            torques(master),
            torques(slave),
            tuple(master.velocity_limit.tolist()),
            tuple(slave.velocity_limit.tolist()),
            **fields,
        )

    @classmethod
    def field_names(cls) -> tuple[str, ...]:
        return tuple(f.name for f in fields(cls))

    def pack(self) -> np.ndarray:
        """The array ``enforce`` reads (layout ``L_*``)."""
        tau = np.concatenate((self.torque_master, self.torque_slave))
        qd = np.concatenate((self.velocity_master, self.velocity_slave))
        out, n = np.zeros(L_SIZE), tau.size  # both arms' joints, the master's first
        out[L_TAU : L_TAU + n] = tau
        out[L_RATE : L_RATE + n] = tau / self.torque_rise_time
        out[L_QD : L_QD + n] = qd
        # N m s/rad: the safe stop's damping meets the torque limit at the speed limit, a
        # speed brake (acting on the speed above the limit) at twice it
        out[L_DAMP : L_DAMP + n] = tau / qd
        out[L_FORCE] = self.reflected_force
        return out
