"""The arms: an arm's table or MJCF, the library of arms, the plant, gravity and limits.

Owns the arm models as the loop reads them (``arm.Arm``: joint axes and anchors, the
tool and elbow points, the mass matrix, at the plant's state), the library of named arms
and the scene of any pair (``library``: ``available()``, ``resolve(name)``), the MuJoCo
plant of both arms (``plant.Plant``), the holding torque against gravity (``gravity``),
what a pose makes of an arm (``figures``: its reach, the lightest inertia at its tool) and
the actuator and operator limits (``limits.Limits``, with the layout of their packed form).
It imports ``math``, the models in ``teleop_core.assets`` and the base; MuJoCo first
appears here.

The library's public names (``available()``, ``resolve()``, ``pair``, ``scene``,
``reach_scale``, ``check_pair``) are gathered here, as the old ``teleop_core.arms`` module
had them; the slave's default redundancy mode is now ``teleop_core.law.modes.redundancy``.
"""

from teleop_core.arms.library import (
    DEFAULT_MASTER,
    DEFAULT_SLAVE,
    ArmSource,
    available,
    check_pair,
    pair,
    reach_scale,
    resolve,
    scene,
)

__all__ = [
    "DEFAULT_MASTER",
    "DEFAULT_SLAVE",
    "ArmSource",
    "available",
    "check_pair",
    "pair",
    "reach_scale",
    "resolve",
    "scene",
]
