"""The demo's presets: each a scene (``teleop_core.record.scene_file``) plus where the hand goes.

Walls are placed relative to the slave's home tool point, so the presets follow the
models if their numbers change. ``target`` is the hand target's offset from the
master's home handle (m, world) and ``pitch`` an optional rotation of the handle
about the world y axis (deg) that the app sweeps in over ``sweep`` seconds.
"""

from __future__ import annotations

from typing import Any, NamedTuple

import numpy as np
from numpy.typing import ArrayLike

from teleop_core.errors import ConfigError
from teleop_core.law.gains import Gains

__all__ = ["PRESETS", "Preset", "preset"]


class Preset(NamedTuple):
    scene: dict  # a scene file's contents
    target: np.ndarray  # (3,) m, hand target offset from the master's home
    pitch: float = 0.0  # deg about world y, swept in
    sweep: float = 0.0  # s
    note: str = ""


def _gains(defaults: dict, **changes: Any) -> dict:
    g = defaults["gains"]
    out = {name: getattr(g, name) for name in Gains.field_names()}
    out["K_pselb"] = list(g.K_pselb)
    out.update(changes)
    return out


def _base(defaults: dict, **changes: Any) -> dict:
    scene = {
        "gains": _gains(defaults),
        "mapping": {"scale": defaults["scale"]},
        "modes": {"orientation": "euler_parameters", "redundancy": defaults["redundancy"]},
        "control_period": 0.001,
        "channel": {"delay": 0.0, "jitter": 0.0, "loss": 0.0, "scheme": "none", "seed": 0},
        "walls": [],
    }
    scene.update(changes)
    return scene


def preset(name: str, slave_tool: ArrayLike, defaults: dict) -> Preset:
    """The preset ``name`` with its walls placed about the slave's home tool point (m, world),
    from the pair's ``defaults`` (``Teleoperator.defaults``).
    Its gains are the pair's own, as changed by the preset (4 times their stiffness for
    the limit cycle)."""
    tool = np.asarray(slave_tool, dtype=float)
    d = defaults
    floor = {
        "kind": "environment",
        "center": (tool - [0, 0, 0.07]).tolist(),
        "size": [0.5, 0.5, 0.1],
        "stiffness": 5000.0,
        "damping": 200.0,
    }
    if name == "Free motion":
        return Preset(
            _base(d),
            np.zeros(3),
            note="Drag the handle's gizmo: the slave follows at scale 2 (Plots: tracking error).",
        )
    if name == "Push into a wall":
        return Preset(
            _base(d, walls=[floor]),
            np.array([0.0, 0.0, -0.03]),
            note="The slave presses on a table: the operator feels force_ratio times "
            "the contact force (the arrows' values; Plots: force reflection).",
        )
    if name == "Artificial wall":
        plane = {
            "kind": "artificial",
            "plane": True,
            "center": (tool - [0, 0, 0.02]).tolist(),
            "normal": [0, 0, 1],
            "stiffness": 5000.0,
            "damping": 200.0,
        }
        return Preset(
            _base(d, walls=[plane]),
            np.array([0.0, 0.0, -0.06]),
            note="The hand pushes the command 10 cm past a virtual floor: the slave "
            "stops on it and the operator feels it (the orange arrow at the "
            "handle).",
        )
    if name.startswith("Singularity"):
        angles = "euler_angles" if "angles" in name else "euler_parameters"
        scene = _base(
            d,
            gains=_gains(d, K_phand_rot=400.0, K_vhand_rot=3.0),
            modes={"orientation": angles, "redundancy": d["redundancy"]},
        )
        if angles == "euler_parameters":
            note = (
                "The handle pitches through 90 deg. Euler parameters have no singularity "
                "there: the torques stay smooth (Plots: joint torques)."
            )
        else:
            note = (
                "The handle pitches through 90 deg, where the Euler angles' rate matrix is "
                "singular: the slave's torques chatter (Plots: joint torques) until the "
                "limit watchdog safe-stops the loop, near 2.8 s. That is the paper's point."
            )
        return Preset(scene, np.zeros(3), pitch=130.0, sweep=4.0, note=note)
    if name == "Limit cycle at high gain":
        g = d["gains"]
        scene = _base(
            d, gains=_gains(d, K_ps=4 * g.K_ps, K_ps_rot=4 * g.K_ps_rot), control_period=0.01
        )
        return Preset(
            scene,
            np.array([0.01, 0.0, 0.0]),
            note="K_ps 10000 N/m sampled at 10 ms: the energy watchdog stops it at "
            "0.04 s. Tick Safety, Watchdog off, to watch section XI's limit "
            "cycle (Plots: tracking error); Reset returns to the defaults.",
        )
    if name == "Delay 100 ms, no compensation":
        channel = {"delay": 0.1, "jitter": 0.0, "loss": 0.0, "scheme": "none", "seed": 0}
        return Preset(
            _base(d, walls=[floor], channel=channel),
            np.array([0.0, 0.0, -0.03]),
            note="Push into a wall with each message 100 ms late: the paper's "
            "coupling bounces the slave on the table, and the energy watchdog "
            "safe-stops it within 0.2 s (Safety says why).",
        )
    for scheme, label in (("tdpa", "TDPA"), ("wave", "wave variables")):
        if name == f"Delay 100 ms with {label}":
            channel = {"delay": 0.1, "jitter": 0.0, "loss": 0.0, "scheme": scheme, "seed": 0}
            how = (
                "each side's passivity controller takes out the energy the delay would make"
                if scheme == "tdpa"
                else "the waves cannot make energy, and the table feels softer"
            )
            return Preset(
                _base(d, walls=[floor], channel=channel),
                np.array([0.0, 0.0, -0.03]),
                note=f"The same push, 100 ms late each way, with {label}: {how}; "
                "nothing stops the loop (Channel: the observers' energy and "
                "the drift).",
            )
    raise ConfigError(f"unknown preset {name!r}; presets: {list(PRESETS)}")


PRESETS = (
    "Free motion",
    "Push into a wall",
    "Artificial wall",
    "Singularity: Euler parameters",
    "Singularity: Euler angles",
    "Limit cycle at high gain",
    "Delay 100 ms, no compensation",
    "Delay 100 ms with TDPA",
    "Delay 100 ms with wave variables",
)
