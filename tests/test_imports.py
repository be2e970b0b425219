"""The layers under the plant import numpy (and numba) only: no MuJoCo, no viser (docs/architecture.md).

``import teleop_core`` loads the whole library (its ``__init__`` exports ``Teleoperator``,
which needs MuJoCo). What this checks is the layers under the plant: each module below is
imported in a fresh interpreter with the package's ``__init__`` left out (a bare package
object stands in for it), so that only the module and what it imports itself are loaded.
``tests/test_layers.py`` checks the same rule statically, from the import statements.
"""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

import teleop_core

# the math layer, the control law but for the gains (``gains.for_arms`` reads an arm),
# the channel and the input checks
NUMPY_ONLY = [
    "teleop_core.checks",
    "teleop_core.math.euler_parameters",
    "teleop_core.math.euler_angles",
    "teleop_core.math.jacobians",
    "teleop_core.math.dh",
    "teleop_core.math.mapping",
    "teleop_core.law.controller",
    "teleop_core.law.composed",
    "teleop_core.law.contact",
    "teleop_core.law.fixtures",
    "teleop_core.law.reach",
    "teleop_core.law.walls",
    "teleop_core.law.lyapunov",
    "teleop_core.channel.link",
    "teleop_core.channel.settings",
    "teleop_core.channel.tdpa",
    "teleop_core.channel.wave",
]


def _loaded_by(modules: list[str]) -> list[str]:
    root = str(Path(teleop_core.__file__).parent)
    code = (
        "import sys, types\n"
        "package = types.ModuleType('teleop_core')\n"
        f"package.__path__ = [{root!r}]\n"
        "sys.modules['teleop_core'] = package\n"
        + "".join(f"import {m}\n" for m in modules)
        + "bad = sorted(m for m in sys.modules if m.split('.')[0] in ('mujoco', 'viser'))\n"
        + "print(','.join(bad))\n"
    )
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    return [m for m in out.stdout.strip().split(",") if m]


def test_the_layers_under_the_plant_load_neither_mujoco_nor_viser():
    assert _loaded_by(NUMPY_ONLY) == [], "a layer under the plant pulled in MuJoCo or viser"


def test_the_check_sees_mujoco_where_it_is_imported():
    # the same check on a module that does import MuJoCo: the stand-in package must not
    # hide it (otherwise the test above could pass for the wrong reason)
    assert "mujoco" in _loaded_by(["teleop_core.arms.plant"])
