"""The immutable snapshot of the loop that ``Teleoperator.state`` returns.

Positions are in the world frame (m), orientations wxyz, wrenches ``[force (N);
moment (N m)]`` in world axes. The error ``e`` is in the slave's base frame, where
the paper takes it (after the workspace mapping). Arrays are read-only copies: a
snapshot is safe to keep while the simulation runs on.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from teleop_core.lyapunov import LyapunovTerms
from teleop_core.walls import Contact

__all__ = ["ArmState", "State", "frozen"]


def frozen(a) -> np.ndarray:
    """A read-only float copy of ``a``."""
    out = np.array(a, dtype=float)
    out.setflags(write=False)
    return out


@dataclass(frozen=True)
class ArmState:
    q: np.ndarray  # (n,) rad
    qd: np.ndarray  # (n,) rad/s
    tool_position: np.ndarray  # (3,) m, world
    tool_wxyz: np.ndarray  # (4,)
    torque: np.ndarray  # (n,) N m, the control law's command, before the limits
    elbow_position: np.ndarray | None = None  # (3,) m, world; slave only
    applied_torque: np.ndarray | None = None  # (n,) N m, what the motors apply: after the
    # limits (teleop_core.safety) and, in a safe stop, the stop's ramp and damping


@dataclass(frozen=True)
class State:
    time: float  # s, simulated
    master: ArmState
    slave: ArmState
    error: np.ndarray  # (6,) e = [x_s - x_m' (m); de], slave base frame
    error_rate: np.ndarray  # (6,) e_dot
    mapped_master_position: np.ndarray  # (3,) m, world: the master's tool mapped to the slave site
    mapped_master_wxyz: np.ndarray  # (4,)
    commanded_position: np.ndarray  # (3,) m, world: the mapped master moved out of artificial walls
    hand_target_position: np.ndarray  # (3,) m, world: x_des
    hand_target_wxyz: np.ndarray  # (4,)
    hand_wrench: np.ndarray  # (6,) what the hand applies to the master, at its tool
    reflected_wrench: np.ndarray  # (6,) what the master applies to the operator's hand
    artificial_wrench: np.ndarray  # (6,) the artificial walls' part of reflected_wrench
    contacts: tuple[Contact, ...]  # every slave-wall contact: (wall_id, point, force); an
    # artificial wall's contacts are its guard on the slave
    contact_depths: tuple[float, ...]  # m, the penetration of each contact
    contact_geoms: tuple[str, ...]  # the slave geom of each contact
    contact_force: np.ndarray  # (3,) N, the sum of the environment walls' forces on the slave
    artificial_contacts: tuple[Contact, ...]  # (wall_id, surface point, wall force N) per
    # artificial wall the command presses on; the operator feels force_ratio times it
    elbow_error: np.ndarray  # (3,) m, x_elb_des - x_elb
    lyapunov: float  # J, eq 22 + 28
    lyapunov_terms: LyapunovTerms
    power_in: float  # W, put in by moving the hand target over the last tick
    energy_in: float  # J, put in since the start (or the last reset)
    clutched: bool = False
    orientation: str = "euler_parameters"
    redundancy: str = "elbow"
    limits_active: tuple[str, ...] = ()  # the limits acting now (``teleop_core.safety``)
    safe_stop: str | None = None  # why the loop is safe-stopped, or None while it runs
    watchdog_excess: float = 0.0  # J the loop has made that it was not given, lately
