"""The compiled hot path (``kernels``) computes exactly what the readable modules do."""

from __future__ import annotations

import numpy as np
import pytest

from teleop_core import euler_parameters as ep
from teleop_core import kernels
from teleop_core.controller import law_reference


def unit(rng, n=4):
    q = rng.normal(size=n)
    return q / np.linalg.norm(q)


def test_quat_from_matrix_matches_the_reference(rng):
    for _ in range(200):
        R = ep.to_matrix(unit(rng))
        np.testing.assert_allclose(kernels.quat_from_matrix(R), ep.from_matrix(R), atol=1e-13)
    for axis in np.eye(3):  # 180 deg turns: Shepperd's other branches
        R = ep.to_matrix(np.concatenate(([0.0], axis)))
        np.testing.assert_allclose(kernels.quat_from_matrix(R) @ [0, *axis], 1.0, atol=1e-13)


def random_law_inputs(rng, hold=False):
    R_o = ep.to_matrix(unit(rng))
    s = rng.uniform(0.5, 3.0)
    G = np.eye(3) - (lambda n: np.outer(n, n))(unit(rng, 3)) if rng.random() < 0.5 else np.eye(3)
    return (rng.normal(size=3), unit(rng), rng.normal(size=(6, 6)), G, hold, rng.normal(size=3),
            rng.normal(size=6), rng.normal(size=3), unit(rng), rng.normal(size=(6, 7)),
            rng.normal(size=7), rng.uniform(10, 3000, 6), rng.uniform(0, 100, 6),
            rng.uniform(0.1, 3.0), rng.normal(size=3), unit(rng), rng.normal(size=(6, 6)),
            rng.normal(size=3), unit(rng), rng.uniform(0, 500, 6), rng.uniform(0, 50, 6),
            rng.uniform(5.0, 300.0, 2) if rng.random() < 0.5 else np.full(2, np.inf),
            rng.normal(size=(3, 7)), rng.normal(size=3), rng.normal(size=3),
            rng.uniform(0, 1000, 3), rng.uniform(0, 5), rng.normal(size=6), rng.normal(size=7),
            s * R_o, R_o)  # fmt: skip


def test_the_compiled_law_equals_the_reference_composition(rng):
    names = ("tau_master", "tau_slave", "tau_hand", "e", "e_dot", "F_hand", "e_h", "reflected",
             "artificial", "hand_held")  # fmt: skip
    held = 0
    for k in range(100):
        args = random_law_inputs(rng, hold=(k % 5 == 0))
        fast, slow = kernels.law(*args), law_reference(*args)
        for name, a, b in zip(names, fast, slow):
            np.testing.assert_allclose(a, b, rtol=1e-10, atol=1e-9, err_msg=name)
        held += bool(fast[-1])
    assert 10 < held < 90  # the hand's bound acted in some draws, not in others


def test_the_compiled_mapping_equals_the_mapping_module(rng):
    from teleop_core.mapping import WorkspaceMapping

    for _ in range(50):
        m = WorkspaceMapping(offset=rng.normal(size=3), scale=rng.uniform(0.5, 3), rotation=unit(rng),
                             tool_rotation=unit(rng))  # fmt: skip
        x, R, J, qd = (
            rng.normal(size=3),
            ep.to_matrix(unit(rng)),
            rng.normal(size=(6, 6)),
            rng.normal(size=6),
        )
        x2, R2, q2, J2, v2 = kernels.map_master(x, R, J, qd, m.offset, m.scaled_rotation,
                                                m.rotation_matrix, m.tool_rotation_matrix)  # fmt: skip
        np.testing.assert_allclose(x2, m.position(x), atol=1e-12)
        np.testing.assert_allclose(R2, m.orientation_matrix(R), atol=1e-12)
        np.testing.assert_allclose(q2, ep.from_matrix(m.orientation_matrix(R)), atol=1e-12)
        np.testing.assert_allclose(J2, m.jacobian(J), atol=1e-12)
        np.testing.assert_allclose(v2, m.jacobian(J)[:3] @ qd, atol=1e-12)


def test_the_compiled_gravity_equals_mujocos(rng):
    from teleop_core.plant import Plant

    plant = Plant()
    for _ in range(20):
        plant.data.qpos[plant.slave.qpos_adr] = rng.uniform(-1, 1, 7)
        plant.data.qvel[:] = 0.0
        plant.forward()
        np.testing.assert_allclose(plant.slave.gravity_torque(),
                                   plant.data.qfrc_bias[plant.slave.dof_adr], atol=1e-9)  # fmt: skip


def test_the_contact_kernel_finds_mujocos_penetration_depths(rng):
    """Our capsule and sphere against box depth equals mj_geomDistance's, for random poses.

    For touching and shallow contact (up to 1 cm, what a stiff wall allows) the two
    agree; deep inside a box, MuJoCo's box-capsule collider reports a contact of its
    own choosing rather than a depth, so the kernel's shallow contacts are checked.
    """
    from teleop_core.plant import Plant
    from teleop_core.walls import Wall

    plant = Plant()
    slave = plant.slave
    half_length, radius, moving = slave.collision_shapes()
    checked = 0
    for _ in range(2000):
        plant.data.qpos[slave.qpos_adr] = rng.uniform(-1.0, 1.0, 7)
        plant.forward()
        k = rng.integers(slave.collision_geoms.size)
        g = slave.collision_geoms[k]
        wall = Wall(plant.data.geom_xpos[g] + rng.normal(scale=0.12, size=3), rng.uniform(0.05, 0.4, 3),
                    unit(rng))  # fmt: skip
        plant.set_wall(0, wall.center, wall.wxyz, wall.size)
        expected, _, _ = plant.wall_distance(0, g, 1.0)
        d = plant.data
        buffers = (np.zeros(1, np.int64), np.zeros(1, np.int64), np.zeros((1, 3)), np.zeros((1, 3)),
                   np.zeros(1))  # fmt: skip
        walls, found, points, forces, depths = buffers
        tau = np.zeros(7)
        count = kernels.environment(
            d.geom_xpos, d.geom_xmat, slave.collision_geoms[k : k + 1].astype(np.int64),
            half_length[k : k + 1], radius[k : k + 1], moving[k : k + 1], d.xaxis, d.xanchor,
            slave.joint_ids.astype(np.int64), np.zeros(7), wall.center[None], wall.rotation[None],
            0.5 * wall.size[None], np.array([1000.0]), np.zeros((1, 1)), np.ones((1, 1), np.bool_),
            *buffers, tau,
        )  # fmt: skip
        if count and 1e-4 < depths[0] < 0.01:
            assert depths[0] == pytest.approx(-expected, abs=1e-6)
            # the force is K d along the normal, and acts through the point's Jacobian
            J = slave.point_jacobian(points[0], slave.body_ids[moving[k] - 1], world=True)
            np.testing.assert_allclose(tau, J.T @ forces[0], atol=1e-9)
            checked += 1
        elif expected > 1e-4:
            assert count == 0
    assert checked > 30


@pytest.mark.parametrize("redundancy", ["elbow", "null_space", "off"])
def test_the_compiled_tick_equals_the_general_path(rng, redundancy):
    """``Teleoperator``'s one-call path gives what its step-by-step path gives."""
    from teleop_core import Teleoperator

    tele = Teleoperator(redundancy=redundancy)
    s = tele.state
    tele.add_wall(s.slave.tool_position - [0, 0, 0.045], [0.3, 0.3, 0.1])
    for _ in range(5):
        tele.set_hand_target(
            s.hand_target_position + rng.normal(scale=0.02, size=3), s.hand_target_wxyz
        )
        tele.set_gains(alpha=float(rng.uniform(0.3, 2.0)))
        tele.step(int(rng.integers(50, 200)))
        assert tele._fast()
        fast = tele._evaluate()
        tele._fast_plant = False
        slow = tele._evaluate()
        tele._fast_plant = True
        for name in ("tau_master", "tau_slave", "tau_hand", "tau_env", "error", "error_rate",
                     "hand_wrench", "reflected_wrench", "mapped_position", "mapped_wxyz"):  # fmt: skip
            np.testing.assert_allclose(getattr(fast, name), getattr(slow, name), rtol=1e-9,
                                       atol=1e-9, err_msg=name)  # fmt: skip
