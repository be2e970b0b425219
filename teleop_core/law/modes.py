"""The control law's modes, registered: the orientation error and the redundancy resolution.

Each is declared once here, with its label and the code the compiled tick switches on
(``kernel.layout.P_ORIENTATION``, ``P_REDUNDANCY``); what checks, offers or records a
mode reads its name from these registries (``teleop_core.registry``).
"""

from __future__ import annotations

from typing import TYPE_CHECKING

from teleop_core.errors import ModelError
from teleop_core.registry import Registry

if TYPE_CHECKING:  # (the law's modes load no MuJoCo: ``tests/test_imports.py``)
    from teleop_core.arms.arm import Arm
    from teleop_core.arms.library import ArmSource

__all__ = [
    "ELBOW",
    "EULER_ANGLES",
    "EULER_PARAMETERS",
    "IN_REACH",
    "NULL_SPACE",
    "OFF",
    "ORIENTATIONS",
    "REDUNDANCIES",
    "redundancy",
]

ORIENTATIONS = Registry("orientation")
EULER_PARAMETERS = ORIENTATIONS.register(
    "euler_parameters", "Euler parameters", "the paper's: eqs 11-12 and W of eq 21"
)
EULER_ANGLES = ORIENTATIONS.register(
    "euler_angles", "Euler angles (ZYX)", "the comparison of section XII: singular at +-90 deg"
)

# (the names in the order offered; the codes as the compiled tick has always held them)
REDUNDANCIES = Registry("redundancy")
ELBOW = REDUNDANCIES.register("elbow", "Eq 15", "eq 15: the elbow held at a height", code=0)
IN_REACH = REDUNDANCIES.register(
    "elbow_in_reach",
    "Eq 15 within reach",
    "eq 15 with its height target held within the elbow's reach (law.reach)",
    code=3,
)
NULL_SPACE = REDUNDANCIES.register(
    "null_space",
    "Null space",
    "eq 15's torque projected into the null space (Khatib 1987), or the self-motion damped",
    code=1,
)
OFF = REDUNDANCIES.register("off", "Off", "no redundancy torque", code=2)


def redundancy(slave: Arm, requested: str | None, source: ArmSource | None = None) -> str:
    """The slave's redundancy resolution: ``requested``, checked against the arm, or by
    default its table's ``model.redundancy`` if it names one, else the in-reach mode
    (``IN_REACH``: eq 15 with its height target held within reach) for a redundant arm
    with shoulder, elbow and wrist points, eq 15 (``ELBOW``) for one with an elbow point
    only, the null space (``NULL_SPACE``: its self-motion damped, no elbow target) for one
    without, ``OFF`` for a 6-DOF arm."""
    name = REDUNDANCIES.name
    redundant = slave.n > 6
    if requested is None and source is not None and source.spec is not None:
        requested = source.spec["model"].get("redundancy")
        if requested is not None and requested not in REDUNDANCIES:
            raise ModelError(
                f"the slave's table names model.redundancy {requested!r}: it must be one "
                f"of {list(REDUNDANCIES)}"
            )
    if requested is None:
        if not redundant:
            return name(OFF)
        if slave.has_swivel:
            return name(IN_REACH)
        return name(ELBOW) if slave.has_elbow else name(NULL_SPACE)
    code = REDUNDANCIES.code(requested)
    if code != OFF and not redundant:
        raise ModelError(
            f"the slave has {slave.n} joints: no redundancy to resolve, so "
            f"redundancy must be {name(OFF)!r}, got {requested!r}"
        )
    if code == IN_REACH and slave.has_elbow and not slave.has_swivel:
        raise ModelError(
            f"redundancy={requested!r} holds the elbow's height within the "
            "top of its swivel circle, which needs 'shoulder' and 'wrist' sites "
            "on the slave beside its 'elbow': add them, or use "
            f"redundancy={name(ELBOW)!r} (eq 15)"
        )
    if code in (ELBOW, IN_REACH) and not slave.has_elbow:
        raise ModelError(
            "the slave is redundant but has no 'elbow' site for eq 15's elbow "
            f"term: add one, or use redundancy={name(NULL_SPACE)!r} (its self-motion "
            f"damped) or {name(OFF)!r}"
        )
    return requested
