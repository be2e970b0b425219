"""The immutable snapshot of the loop that ``Teleoperator.state`` returns.

Positions are in the world frame (m), orientations wxyz, wrenches ``[force (N);
moment (N m)]`` in world axes. The error ``e`` is in the slave's base frame, where
the paper takes it (after the workspace mapping). Arrays are read-only: a snapshot is
safe to keep while the simulation runs on.

A snapshot's numbers are one read-only array, its own copy of the tick's output
(``layout.O_*``) followed by the same in the world frame, the kinetic energies, the
contacts and the artificial walls' (``layout.W_*``, ``C_*``, ``A_*``); each field computed from them (an array, the
contacts, the Lyapunov terms) is made the first time it is read, from that copy. Building
a snapshot is then one copy and one compiled pass (``world.numbers``), whatever a
reader reads of it.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from functools import cached_property
from typing import NamedTuple, cast

import numpy as np
from numpy.typing import ArrayLike

from teleop_core.channel.link import ChannelFigures
from teleop_core.kernel import layout as lo
from teleop_core.kernel.evaluation import lyapunov_terms
from teleop_core.kernel.safety import active_limits
from teleop_core.law.lyapunov import LyapunovTerms
from teleop_core.law.modes import IN_REACH, ORIENTATIONS, REDUNDANCIES
from teleop_core.law.walls import Contact

__all__ = ["ArmRows", "ArmState", "Names", "State", "arm_rows", "frozen"]


def frozen(a: ArrayLike) -> np.ndarray:
    """A read-only float copy of ``a``."""
    out = np.array(a, dtype=float)
    out.setflags(write=False)
    return out


W = lo.O_SIZE  # where the world-frame rows (``layout.W_*``) start in a snapshot's numbers


def _view(start: int, size: int) -> cached_property[np.ndarray]:
    """A field of a snapshot: ``size`` numbers from ``start``, a read-only view."""
    return cached_property(lambda self: self.numbers[start : start + size])


def _optional_arm_view(name: str) -> cached_property[np.ndarray | None]:
    """An arm's field: its rows (``ArmRows``) in the snapshot's numbers, a read-only view;
    None for an arm that has not the field (size 0)."""

    def read(self: ArmState) -> np.ndarray | None:
        start, size = getattr(self.rows, name)
        return None if size == 0 else self.numbers[start : start + size]

    return cached_property(read)


def _arm_view(name: str) -> cached_property[np.ndarray]:
    """A field every arm has (its size is never 0): ``_optional_arm_view``, never None."""
    return cast("cached_property[np.ndarray]", _optional_arm_view(name))


class ArmRows(NamedTuple):
    """Where one arm's fields are in a snapshot's numbers: (start, size) each, size 0 for a
    field it has not."""

    q: tuple[int, int]
    qd: tuple[int, int]
    tool_position: tuple[int, int]
    tool_wxyz: tuple[int, int]
    torque: tuple[int, int]
    elbow_position: tuple[int, int]
    applied_torque: tuple[int, int]


def arm_rows(nm: int, ns: int) -> tuple[ArmRows, ArmRows]:
    """Where the master's (``nm`` joints) and the slave's (``ns``) fields are in a
    snapshot's numbers (``layout``: a vector of both arms' joints holds the master's first)."""

    def rows(first: int, n: int, qd: int, x: int, q: int, tau: int, elbow: int) -> ArmRows:
        return ArmRows(
            (lo.O_Q + first, n),
            (qd, n),
            (W + x, 3),
            (W + q, 4),
            (lo.O_LAW + first, n),
            (W + elbow, 3 if elbow >= 0 else 0),
            (tau, n),
        )

    return (
        rows(0, nm, lo.O_QDM, lo.W_XM, lo.W_QM, lo.O_TAU_M, -1),
        rows(nm, ns, lo.O_QDS, lo.W_XS, lo.W_QS, lo.O_TAU_S, lo.W_XELB),
    )


@dataclass(frozen=True)
class ArmState:
    """One arm at a snapshot's instant; its fields are views of the snapshot's numbers."""

    numbers: np.ndarray  # the snapshot's numbers (read-only)
    rows: ArmRows  # where this arm's fields are in them

    q = _arm_view("q")  # (n,) rad
    qd = _arm_view("qd")  # (n,) rad/s
    tool_position = _arm_view("tool_position")  # (3,) m, world
    tool_wxyz = _arm_view("tool_wxyz")  # (4,)
    torque = _arm_view("torque")  # (n,) N m, the control law's command, before the limits
    elbow_position = _optional_arm_view(
        "elbow_position"
    )  # (3,) m, world; slave only (None: master)
    # (n,) N m, what the motors apply: after the limits (teleop_core.kernel.safety) and, in a
    # safe stop, the stop's ramp and damping
    applied_torque = _arm_view("applied_torque")

    def __repr__(self) -> str:
        return f"ArmState(tool_position={self.tool_position}, q={self.q})"


class Names(NamedTuple):
    """What a snapshot's rows name: its contacts', by the rows the contact kernel numbers
    them with, and where each arm's fields are (``arm_rows``)."""

    walls: tuple[int, ...]  # the wall id of each wall row
    environment: tuple[bool, ...]  # whether each wall row is an environment wall
    geoms: tuple[str, ...]  # the slave geom of each shape row
    artificial: tuple[int, ...]  # the wall id of each artificial wall's row
    arms: tuple[ArmRows, ArmRows]  # the master's fields, the slave's


@dataclass(frozen=True)
class State:
    numbers: np.ndarray = field(repr=False)  # read-only: what the fields below are made of
    names: Names = field(repr=False)  # what its contacts' rows name, where the arms' are
    time: float  # s, simulated
    power_in: float  # W, put in by moving the hand target over the last tick
    energy_in: float  # J, put in since the start (or the last reset)
    clutched: bool = False
    orientation: str = ORIENTATIONS.default
    redundancy: str = REDUNDANCIES.name(IN_REACH)
    safe_stop: str | None = None  # why the loop is safe-stopped, or None while it runs
    watchdog_excess: float = 0.0  # J the loop has made that it was not given, lately
    channel: ChannelFigures | None = None  # what the channel did lately; None: a direct link

    master = cached_property(lambda self: ArmState(self.numbers, self.names.arms[0]))
    slave = cached_property(lambda self: ArmState(self.numbers, self.names.arms[1]))
    error = _view(lo.O_E, 6)  # (6,) e = [x_s - x_m' (m); de], slave base frame
    error_rate = _view(lo.O_EDOT, 6)  # (6,) e_dot
    # (3,) m, world: the master's tool mapped to the slave site; its (4,) wxyz
    mapped_master_position = _view(W + lo.W_XMAP, 3)
    mapped_master_wxyz = _view(W + lo.W_QMAP, 4)
    # (3,) m, world: the mapped master moved out of artificial walls
    commanded_position = _view(W + lo.W_XCMD, 3)
    # (3,) m, world; (4,) wxyz: the slave's tool as the master's side knows it, a delay ago
    slave_as_seen_position = _view(W + lo.W_XSEEN, 3)
    slave_as_seen_wxyz = _view(W + lo.W_QSEEN, 4)
    hand_target_position = _view(W + lo.W_XDES, 3)  # (3,) m, world: x_des
    hand_target_wxyz = _view(W + lo.W_QDES, 4)  # (4,)
    hand_wrench = _view(W + lo.W_FH, 6)  # (6,) what the hand applies to the master, at its tool
    reflected_wrench = _view(
        W + lo.W_REFL, 6
    )  # (6,) what the master applies to the operator's hand
    artificial_wrench = _view(
        W + lo.W_ART, 6
    )  # (6,) the artificial walls' part of reflected_wrench
    elbow_error = _view(W + lo.W_EELB, 3)  # (3,) m, x_elb_des - x_elb

    @cached_property
    def _contact_rows(self) -> np.ndarray:
        """(k, ``layout.C_SIZE``): each contact's point, force, depth, wall and shape rows."""
        start = W + lo.W_SIZE
        return self.numbers[start : start + lo.C_SIZE * int(self.numbers[lo.O_CONTACTS])].reshape(
            -1, lo.C_SIZE
        )

    @cached_property
    def artificial_contacts(self) -> tuple[Contact, ...]:
        """(wall_id, surface point m, wall force N), world, per artificial wall the command
        presses on; the operator feels force_ratio times it."""
        start = W + lo.W_SIZE + lo.C_SIZE * int(self.numbers[lo.O_CONTACTS])
        rows = self.numbers[start:].reshape(-1, lo.A_SIZE)
        ids = self.names.artificial
        return tuple(
            Contact(
                ids[int(a[lo.A_ROW])],
                a[lo.A_POINT : lo.A_POINT + 3],
                a[lo.A_FORCE : lo.A_FORCE + 3],
            )
            for a in rows
        )

    @cached_property
    def contacts(self) -> tuple[Contact, ...]:
        """Every slave-wall contact: (wall_id, point m, force N on the slave), world; an
        artificial wall's contacts are its guard on the slave."""
        walls = self.names.walls
        return tuple(
            Contact(
                walls[int(c[lo.C_WALL])],
                c[lo.C_POINT : lo.C_POINT + 3],
                c[lo.C_FORCE : lo.C_FORCE + 3],
            )
            for c in self._contact_rows
        )

    @cached_property
    def contact_depths(self) -> tuple[float, ...]:
        """m, the penetration of each contact."""
        return tuple(self._contact_rows[:, lo.C_DEPTH].tolist())

    @cached_property
    def contact_geoms(self) -> tuple[str, ...]:
        """The slave geom of each contact."""
        return tuple(self.names.geoms[int(k)] for k in self._contact_rows[:, lo.C_SHAPE])

    @cached_property
    def contact_force(self) -> np.ndarray:
        """(3,) N, the sum of the environment walls' forces on the slave."""
        total = np.zeros(3)
        for c in self._contact_rows:
            if self.names.environment[int(c[lo.C_WALL])]:
                total += c[lo.C_FORCE : lo.C_FORCE + 3]
        total.setflags(write=False)
        return total

    @cached_property
    def separation(self) -> float:
        """m, the mapped master's distance from the slave's tool: how far apart the two
        sides are (at rest, the drift a delay leaves)."""
        return float(np.linalg.norm(self.mapped_master_position - self.slave.tool_position))

    @cached_property
    def lyapunov_terms(self) -> LyapunovTerms:
        """Eq 22's terms (J) at this instant (``lyapunov.LyapunovTerms``)."""
        n, k = self.numbers, W + lo.W_KINETIC
        return lyapunov_terms(n, n[k], n[k + 1])

    @cached_property
    def lyapunov(self) -> float:
        """J, eq 22 + 28: the sum of ``lyapunov_terms``."""
        return self.lyapunov_terms.total

    @cached_property
    def limits_active(self) -> tuple[str, ...]:
        """The limits acting now (``teleop_core.kernel.safety``)."""
        return active_limits(int(self.numbers[lo.O_FLAGS]))

    def __repr__(self) -> str:
        return (
            f"State(time={self.time}, lyapunov={self.lyapunov}, error={self.error}, "
            f"contacts={len(self.contacts)}, safe_stop={self.safe_stop!r})"
        )
