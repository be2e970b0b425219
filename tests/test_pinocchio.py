"""Pinocchio as a second dynamics engine: each arm's MJCF, as Pinocchio reads it, has
MuJoCo's gravity torques (RNEA) and joint-space mass matrix (CRBA, the armature on its
diagonal) at random poses, to 1e-9 relative. Needs the ``reference`` extra
(``pip install -e ".[reference]"``); skipped without it."""

from __future__ import annotations

import mujoco
import numpy as np
import pytest

from conftest import random_q
from teleop_core.arms import library

pin = pytest.importorskip(
    "pinocchio",
    reason='Pinocchio is not installed (the reference extra: pip install -e ".[reference]")',
)


@pytest.mark.parametrize("arm", library.available())
def test_pinocchio_and_mujoco_agree_on_gravity_and_the_mass_matrix(arm, rng):
    path = library.resolve(arm).path
    m = mujoco.MjModel.from_xml_path(str(path))
    d = mujoco.MjData(m)
    model = pin.buildModelFromMJCF(str(path))
    data = model.createData()
    assert [model.names[j] for j in range(1, model.njoints)] == [
        m.joint(j).name for j in range(m.njnt)
    ]
    np.testing.assert_array_equal(model.armature, m.dof_armature)
    M = np.zeros((m.nv, m.nv))
    for _ in range(20):
        q = random_q(rng, arm)
        d.qpos[:] = q
        d.qvel[:] = 0.0
        mujoco.mj_forward(m, d)
        mujoco.mj_fullM(m, d, M)
        g = pin.computeGeneralizedGravity(model, data, q)
        M_pin = pin.crba(model, data, q)
        M_pin = np.triu(M_pin) + np.triu(M_pin, 1).T  # CRBA fills the upper triangle
        np.testing.assert_allclose(g, d.qfrc_bias, rtol=0, atol=1e-9 * np.abs(d.qfrc_bias).max())
        np.testing.assert_allclose(M_pin, M, rtol=0, atol=1e-9 * np.abs(M).max())
