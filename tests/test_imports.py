"""The math modules import numpy only: no MuJoCo, no viser (DESIGN.md section 3)."""

from __future__ import annotations

import subprocess
import sys

MATH_MODULES = [
    "teleop_core",
    "teleop_core.math.euler_parameters",
    "teleop_core.math.jacobians",
    "teleop_core.math.dh",
    "teleop_core.law.controller",
    "teleop_core.law.gains",
    "teleop_core.math.mapping",
    "teleop_core.law.walls",
    "teleop_core.law.lyapunov",
    "teleop_core.loop.state",
]


def test_math_modules_load_neither_mujoco_nor_viser():
    code = (
        "import sys\n"
        + "".join(f"import {m}\n" for m in MATH_MODULES)
        + "bad = sorted(m for m in sys.modules if m.split('.')[0] in ('mujoco', 'viser'))\n"
        + "print(','.join(bad))\n"
    )
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    assert out.stdout.strip() == "", f"math modules pulled in: {out.stdout.strip()}"
