"""What one pass of the control law computed, and the walls and shapes it read (internal).

``Evaluation`` wraps the output array of ``tick.evaluate`` (``layout.O_*``) with named
views, and the contacts the environment found; ``WallBoxes`` and ``Shapes`` are the
walls and the slave's collision shapes stacked as the compiled code reads them.
"""

from __future__ import annotations

from typing import Any, NamedTuple, Protocol, overload

import numpy as np

from teleop_core.kernel import layout as lo
from teleop_core.law.fixtures import Engaged, Faces
from teleop_core.law.lyapunov import LyapunovTerms

__all__ = ["Evaluation", "Shapes", "WallBoxes", "lyapunov_terms"]


def lyapunov_terms(
    out: np.ndarray, kinetic_master: float = 0.0, kinetic_slave: float = 0.0
) -> LyapunovTerms:
    """Eq 22's terms from a tick's output ``out`` (``layout.O_V``: the springs' potential as
    ``lyapunov.potential`` gave them; ``O_FIX_ENERGY``: the artificial walls') and the
    kinetic terms (J)."""
    coupling, hand, elbow, contact = out[lo.O_V : lo.O_V + 4].tolist()
    return LyapunovTerms(
        float(kinetic_master),
        float(kinetic_slave),
        coupling,
        hand,
        elbow,
        contact,
        float(out[lo.O_FIX_ENERGY]),
    )


class _View(Protocol):
    """What ``_view`` makes: a property that reads as a view of ``out``."""

    @overload
    def __get__(self, instance: None, owner: type, /) -> _View: ...
    @overload
    def __get__(self, instance: Evaluation, owner: type | None = None, /) -> np.ndarray: ...
    def __get__(self, instance: Any, owner: type | None = None, /) -> Any: ...


def _view(start: int, size: int | str) -> _View:
    """``out[start : start + size]``; ``size`` a number, or the attribute that holds it (an
    arm's joints, ``nm`` or ``ns``)."""
    if isinstance(size, str):
        return property(lambda self: self.out[start : start + getattr(self, size)])
    return property(lambda self: self.out[start : start + size])


class Evaluation:
    """Everything one pass of the control law computes at one instant (internal).

    ``nm`` and ``ns`` are the arms' joints. The vectors live in one array in ``layout``'s
    ``O_*`` (the compiled tick writes them in one go); the contacts' walls (``count`` of them) and the artificial
    walls' rows are the kernels' buffers, read before the next evaluation (a snapshot
    copies what it keeps: ``world.numbers``).
    """

    __slots__ = (
        "out",
        "nm",
        "ns",
        "count",
        "contact_walls",
        "fixture_ids",
        "held",
        "active",
        "fixture_energy",
    )
    out: np.ndarray  # the tick's output (``layout.O_*``)
    nm: int
    ns: int
    count: int  # the contacts found
    contact_walls: np.ndarray  # their walls' rows (the contact kernel's buffer)
    fixture_ids: list[int]  # the artificial walls' ids, in row order
    held: np.ndarray  # (k, 2): the face each holds, for the next tick
    active: np.ndarray  # (k, ACTIVE_SIZE): the rows of those the command is in
    fixture_energy: float  # J

    tau_master, tau_slave = _view(lo.O_TAU_M, "nm"), _view(lo.O_TAU_S, "ns")
    tau_hand, tau_env = _view(lo.O_TAU_H, "nm"), _view(lo.O_TAU_ENV, "ns")
    error, error_rate = _view(lo.O_E, 6), _view(lo.O_EDOT, 6)
    hand_wrench, hand_error = _view(lo.O_FH, 6), _view(lo.O_EH, 6)
    reflected_wrench, artificial_wrench = _view(lo.O_REFL, 6), _view(lo.O_ART, 6)
    mapped_position, mapped_wxyz = _view(lo.O_XMAP, 3), _view(lo.O_QMAP, 4)
    elbow_error, commanded_position = _view(lo.O_EELB, 3), _view(lo.O_XCMD, 3)
    qd_master, qd_slave = _view(lo.O_QDM, "nm"), _view(lo.O_QDS, "ns")
    law_master = _view(lo.O_LAW, "nm")

    @property
    def law_slave(self) -> np.ndarray:
        return self.out[lo.O_LAW + self.nm : lo.O_LAW + self.nm + self.ns]  # after the master's

    @property
    def limit_flags(self) -> int:
        return int(self.out[lo.O_FLAGS])

    @property
    def port_work(self) -> float:
        return float(self.out[lo.O_PORT])

    @property
    def fixtures(self) -> tuple[Engaged, ...]:
        """(wall_id, depth, normal, surface point, force) per artificial wall the command is
        in (``fixtures.project_walls``' rows, in the slave's base frame)."""
        active, ids = self.active, self.fixture_ids
        return tuple(
            (ids[int(a[0])], float(a[1]), a[2:5].copy(), a[5:8].copy(), a[8:11].copy())
            for a in active[: int(self.out[lo.O_FIX_COUNT])]
        )

    @property
    def faces(self) -> Faces:
        """Wall id -> (axis, sign) of the face each artificial wall holds, for the next tick."""
        held = self.held
        return {
            i: (int(held[r, 0]), float(held[r, 1]))
            for r, i in enumerate(self.fixture_ids)
            if held[r, 0] >= 0
        }


class WallBoxes(NamedTuple):
    """Every wall as a box, stacked for the vectorised broad phase (internal)."""

    ids: list[int]  # wall ids, in row order
    center: np.ndarray  # (k, 3) m, world
    rotation: np.ndarray  # (k, 3, 3)
    half: np.ndarray  # (k, 3) m
    covers: np.ndarray  # (k, n_shapes) bool: which slave shapes each wall acts on
    stiffness: np.ndarray  # (k,) N/m
    damping: np.ndarray  # (k, n_shapes) N s/m: the wall's, or an artificial wall's guard


class Shapes(NamedTuple):
    """The slave's collision shapes as the contact kernel reads them (internal)."""

    geoms: np.ndarray  # (n,) geom ids
    half_length: np.ndarray  # (n,) m, 0 for a sphere
    radius: np.ndarray  # (n,) m
    moving: np.ndarray  # (n,) how many joints, from the base, move each shape
