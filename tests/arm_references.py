"""The library's MJCF models in MuJoCo against the reference tables of ``tests/data/references``.

The tables were computed by ``tools/references.py`` from implementations independent of
the project (Corke's toolbox, Pinocchio; see its docstring). ``python tests/arm_references.py``
prints the residuals of every arm (the numbers of docs/arms.md); ``tests/test_references.py``
asks them to be below the tolerances below. Needs MuJoCo only.
"""

from __future__ import annotations

import json
import sys
from pathlib import Path

import mujoco
import numpy as np

from teleop_core import assets

DATA = Path(__file__).parent / "data" / "references"
ARMS = ("puma560", "panda", "iiwa14", "kraft", "cesarm", "haptic6")
TOLERANCE = dict(
    tool_position=1e-9,  # m
    tool_rotation=1e-9,  # the rotation matrix's largest entry's error
    gravity=1e-6,  # N m
    mass_matrix=1e-6,  # relative to the matrix's largest entry
    armature=1e-9,  # relative, where the source gives it (the PUMA's Jm G^2)
    damping=1e-9,  # relative, likewise (B G^2)
)


def table(arm: str) -> dict:
    return json.loads((DATA / f"{arm}.json").read_text())


def model_at(m: mujoco.MjModel, joints: list[str], Q: np.ndarray):
    """Tool pose, gravity torques and the links' mass matrix (the armature taken off its
    diagonal) of the MJCF model ``m`` at each configuration of ``Q``, joints named."""
    d = mujoco.MjData(m)
    dofs = np.array([m.jnt_dofadr[m.joint(name).id] for name in joints])
    qpos = np.array([m.jnt_qposadr[m.joint(name).id] for name in joints])
    site = m.site("tool").id
    M = np.zeros((m.nv, m.nv))
    out: dict[str, list] = dict(tool_position=[], tool_rotation=[], gravity=[], mass_matrix=[])
    for q in Q:
        d.qpos[:] = 0.0
        d.qpos[qpos] = q
        d.qvel[:] = 0.0
        mujoco.mj_forward(m, d)
        mujoco.mj_fullM(m, d, M)
        out["tool_position"].append(d.site_xpos[site].copy())
        out["tool_rotation"].append(d.site_xmat[site].reshape(3, 3).copy())
        out["gravity"].append(d.qfrc_bias[dofs].copy())
        out["mass_matrix"].append((M - np.diag(m.dof_armature))[np.ix_(dofs, dofs)].copy())
    return {k: np.array(v) for k, v in out.items()}


def _worst(got: np.ndarray, want: np.ndarray, relative: bool = False) -> float:
    diff = np.abs(got - want).reshape(len(want), -1).max(axis=1)
    if relative:
        diff = diff / np.abs(want).reshape(len(want), -1).max(axis=1)
    return float(diff.max())


def residuals(arm: str, path: Path | None = None) -> dict[str, float]:
    """The largest residual of each quantity over the table's configurations, of the MJCF
    model at ``path`` (the library's own by default); ``*_as_published`` against the
    source unchanged, where the table holds it."""
    ref = table(arm)
    m = mujoco.MjModel.from_xml_path(str(path or assets.path(f"{arm}.xml")))
    got = model_at(m, ref["joints"], np.array(ref["q"]))
    out = {
        "tool_position": _worst(got["tool_position"], np.array(ref["tool_position"])),
        "tool_rotation": _worst(got["tool_rotation"], np.array(ref["tool_rotation"])),
        "gravity": _worst(got["gravity"], np.array(ref["gravity"])),
        "mass_matrix": _worst(got["mass_matrix"], np.array(ref["mass_matrix"]), relative=True),
    }
    dofs = [m.jnt_dofadr[m.joint(name).id] for name in ref["joints"]]
    for name, values in (("armature", m.dof_armature), ("damping", m.dof_damping)):
        if name in ref:
            want = np.array(ref[name])
            out[name] = float(np.max(np.abs(values[dofs] - want) / np.abs(want)))
    published = ref.get("as_published", {})
    if "gravity" in published:
        out["gravity_as_published"] = _worst(got["gravity"], np.array(published["gravity"]))
    if "mass_matrix" in published:
        out["mass_matrix_as_published"] = _worst(
            got["mass_matrix"], np.array(published["mass_matrix"]), relative=True
        )
    return out


def main(arms: list[str]) -> None:
    print(f"MuJoCo {mujoco.__version__}; the largest residual over each table's configurations")
    for arm in arms or ARMS:
        r = residuals(arm)
        text = ", ".join(f"{k} {v:.2g}" for k, v in r.items())
        print(f"{arm}: {text}")


if __name__ == "__main__":
    main(sys.argv[1:])
