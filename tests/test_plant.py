"""The plant interface: what it reads off MuJoCo, checked against MuJoCo's own computations."""

from __future__ import annotations

import mujoco
import numpy as np
import pytest

from conftest import random_q
from teleop_core.arms.plant import Plant


@pytest.fixture
def plant():
    return Plant()


def randomize(plant, rng):
    d = plant.data
    d.qpos[plant.master.qpos_adr] = random_q(rng, "kraft")
    d.qpos[plant.slave.qpos_adr] = random_q(rng, "cesarm")
    d.qvel[:] = rng.normal(size=plant.model.nv)
    plant.forward()


def test_gravity_torque_matches_mujoco_bias_at_rest(plant, rng):
    for _ in range(30):
        randomize(plant, rng)
        plant.data.qvel[:] = 0.0
        plant.forward()
        for arm in (plant.master, plant.slave):
            expected = plant.data.qfrc_bias[arm.dof_adr] - plant.data.qfrc_gravcomp[arm.dof_adr]
            np.testing.assert_allclose(arm.gravity_torque(), expected, atol=1e-9)
    np.testing.assert_allclose(plant.master.gravity_torque(), 0.0, atol=1e-12)
    assert np.abs(plant.slave.gravity_torque()).max() > 10.0  # a 70 kg arm does weigh


def test_mass_matrix_gives_mujocos_kinetic_energy(plant, rng):
    plant.model.opt.enableflags |= mujoco.mjtEnableBit.mjENBL_ENERGY
    for _ in range(20):
        randomize(plant, rng)
        kinetic = sum(
            0.5 * arm.qd @ arm.mass_matrix() @ arm.qd for arm in (plant.master, plant.slave)
        )
        assert kinetic == pytest.approx(plant.data.energy[1], rel=1e-10)
        for arm in (plant.master, plant.slave):
            M = arm.mass_matrix()
            np.testing.assert_allclose(M, M.T, atol=1e-12)
            assert np.linalg.eigvalsh(M).min() > 0


def test_masks_and_limits(plant):
    np.testing.assert_array_equal(plant.master.actuated, [1, 1, 1, 1, 1, 0])
    np.testing.assert_array_equal(plant.slave.actuated, [1] * 7)
    np.testing.assert_allclose(plant.master.torque_limit, [14, 14, 9, 2.5, 2.5, 0])
    np.testing.assert_allclose(plant.slave.torque_limit, [400, 600, 250, 250, 80, 80, 40])
    assert plant.master.joint_names[0] == "shoulder_azimuth"
    assert plant.slave.n == 7 and plant.master.n == 6


def test_readings_are_in_the_arms_base_frame(plant, kraft_dh, cesarm_dh, rng):
    for _ in range(20):
        randomize(plant, rng)
        for arm, dh in ((plant.master, kraft_dh), (plant.slave, cesarm_dh)):
            T = dh.frames(arm.q)
            p, wxyz = arm.tool_pose()
            np.testing.assert_allclose(p, T[-1, :3, 3], atol=1e-9)
            np.testing.assert_allclose(arm.joint_anchors(), T[:-1, :3, 3], atol=1e-9)
            np.testing.assert_allclose(arm.joint_axes(), T[:-1, :3, 2], atol=1e-9)
            assert wxyz[0] >= 0 and np.linalg.norm(wxyz) == pytest.approx(1.0)
        np.testing.assert_allclose(
            plant.slave.elbow_position(), cesarm_dh.frames(plant.slave.q)[3, :3, 3], atol=1e-9
        )


def test_reset_returns_to_home(plant):
    plant.step(200)
    plant.reset()
    np.testing.assert_allclose(plant.master.q, [0, 0.7854, -0.7854, 0, 0, 0])
    np.testing.assert_allclose(plant.slave.qd, 0.0)


def test_a_missing_arm_is_named(tmp_path):
    from teleop_core import assets

    with pytest.raises(ValueError, match="no joint named nobody_"):
        Plant(assets.SCENE, master_prefix="nobody_")


def test_the_speed_limits_come_from_the_scene_and_a_scene_without_them_is_refused(tmp_path):
    """The loop's joint speed limits are the scene's ``{prefix}qd_max`` numerics (written
    from the arms' JSON tables); a scene that lacks or garbles one is refused by name."""
    import json
    import shutil

    from teleop_core import assets

    plant = Plant(assets.SCENE)
    for arm, table in ((plant.master, "kraft"), (plant.slave, "cesarm")):
        spec = json.loads(assets.path(f"{table}.json").read_text())
        expected = spec["dh"].get("qd_max", spec["model"].get("qd_max"))
        np.testing.assert_array_equal(arm.velocity_limit, expected)
    for name in ("kraft.xml", "cesarm.xml"):
        shutil.copy(assets.path(name), tmp_path / name)
    shutil.copytree(assets.DIR / "meshes", tmp_path / "meshes")
    text = assets.SCENE.read_text()
    start, end = text.index("  <custom>"), text.index("</custom>") + len("</custom>")
    (tmp_path / "missing.xml").write_text(text[:start] + text[end:])
    with pytest.raises(ValueError, match="no <numeric name='master_qd_max'>"):
        Plant(tmp_path / "missing.xml")
    (tmp_path / "short.xml").write_text(
        text.replace(
            'name="slave_qd_max" data="1 1 1 1 1.5 1.5 2"', 'name="slave_qd_max" data="1 1 -1"'
        )
    )
    with pytest.raises(ValueError, match="'slave_qd_max'> must be 7 positive numbers"):
        Plant(tmp_path / "short.xml")
