"""Jacobians (Jansen et al. 1990, eqs 18-20) against finite differences and against MuJoCo."""

from __future__ import annotations

import mujoco
import numpy as np
import pytest

from conftest import random_q
from teleop_core.arms.plant import Plant
from teleop_core.math import euler_parameters as ep
from teleop_core.math.jacobians import force_reflecting_jacobian, point_jacobian, task_jacobian


def dh_jacobian(dh, q):
    T = dh.frames(q)
    return force_reflecting_jacobian(T[:-1, :3, 2], T[:-1, :3, 3], T[-1, :3, 3])


def vee(S):
    return np.array([S[2, 1] - S[1, 2], S[0, 2] - S[2, 0], S[1, 0] - S[0, 1]]) / 2


@pytest.mark.parametrize("arm", ["kraft", "cesarm"])
def test_eq18_matches_finite_differences_of_forward_kinematics(arm, rng, request):
    dh = request.getfixturevalue(f"{arm}_dh")
    h = 1e-6
    for _ in range(20):
        q = random_q(rng, arm)
        J = dh_jacobian(dh, q)
        T = dh.frames(q)[-1]
        for i in range(dh.n):
            dq = np.zeros(dh.n)
            dq[i] = h
            Tp, Tm = dh.frames(q + dq)[-1], dh.frames(q - dq)[-1]
            np.testing.assert_allclose(J[:3, i], (Tp[:3, 3] - Tm[:3, 3]) / (2 * h), atol=1e-8)
            omega = vee((Tp[:3, :3] - Tm[:3, :3]) / (2 * h) @ T[:3, :3].T)
            np.testing.assert_allclose(J[3:, i], omega, atol=1e-8)


def test_eq18_prismatic_columns():
    axes = np.array([[0.0, 0, 1], [1, 0, 0]])
    anchors = np.array([[0.0, 0, 0], [0.3, 0, 0]])
    J = force_reflecting_jacobian(axes, anchors, [1.0, 0, 0], prismatic=[False, True])
    np.testing.assert_allclose(J[:, 1], [1, 0, 0, 0, 0, 0])
    np.testing.assert_allclose(J[:, 0], [0, 1, 0, 0, 0, 1])


@pytest.fixture(scope="module")
def plant():
    return Plant()


def set_random_state(plant, rng):
    m, d = plant.model, plant.data
    d.qpos[plant.master.qpos_adr] = random_q(rng, "kraft")
    d.qpos[plant.slave.qpos_adr] = random_q(rng, "cesarm")
    mujoco.mj_kinematics(m, d)
    mujoco.mj_comPos(m, d)


def mujoco_site_jacobian(plant, arm, site_id):
    """MuJoCo's site Jacobian restricted to the arm's dofs, rotated into its base frame."""
    jacp, jacr = np.zeros((3, plant.model.nv)), np.zeros((3, plant.model.nv))
    mujoco.mj_jacSite(plant.model, plant.data, jacp, jacr, site_id)
    R = arm.base_rotation
    return np.vstack((R.T @ jacp[:, arm.dof_adr], R.T @ jacr[:, arm.dof_adr]))


@pytest.mark.parametrize("which", ["master", "slave"])
def test_eq18_matches_mujoco_jacsite(plant, rng, which):
    arm = getattr(plant, which)
    for _ in range(60):
        set_random_state(plant, rng)
        p_tool, _ = arm.tool_pose()
        J = force_reflecting_jacobian(arm.joint_axes(), arm.joint_anchors(), p_tool)
        np.testing.assert_allclose(J, mujoco_site_jacobian(plant, arm, arm.tool_site_id), atol=1e-9)


def test_elbow_jacobian_matches_mujoco_and_ignores_distal_joints(plant, rng):
    arm = plant.slave
    assert arm.elbow_joints == 3
    for _ in range(60):
        set_random_state(plant, rng)
        J = point_jacobian(
            arm.joint_axes(), arm.joint_anchors(), arm.elbow_position(), arm.elbow_joints
        )
        assert J.shape == (3, 7)
        assert np.all(J[:, 3:] == 0.0)
        np.testing.assert_allclose(
            J, mujoco_site_jacobian(plant, arm, arm.elbow_site_id)[:3], atol=1e-9
        )


def test_eq20_error_rate_is_exact_with_one_W(kraft_dh, cesarm_dh, rng):
    """e = [x_s - x_m; de] moves as e_dot = J_s qd_s - J_m qd_m, with the single W of eq 21."""
    h = 1e-6

    def pose(dh, q):
        T = dh.frames(q)[-1]
        return T[:3, 3], ep.from_matrix(T[:3, :3])

    for _ in range(30):
        q_m, q_s = random_q(rng, "kraft"), random_q(rng, "cesarm")
        qd_m, qd_s = rng.normal(size=6), rng.normal(size=7)
        (_, e_m), (_, e_s) = pose(kraft_dh, q_m), pose(cesarm_dh, q_s)
        W = ep.w_matrix(e_m, e_s)
        J_m = task_jacobian(dh_jacobian(kraft_dh, q_m), W)
        J_s = task_jacobian(dh_jacobian(cesarm_dh, q_s), W)

        def error(t):
            (xm, em), (xs, es) = pose(kraft_dh, q_m + t * qd_m), pose(cesarm_dh, q_s + t * qd_s)
            # keep each arm's quaternion on the branch it starts on, so eq 11 is smooth in t
            em = em if em @ e_m > 0 else -em
            es = es if es @ e_s > 0 else -es
            return np.concatenate((xs - xm, ep.multiply(ep.conjugate(em), es)[1:]))

        fd = (error(h) - error(-h)) / (2 * h)
        np.testing.assert_allclose(J_s @ qd_s - J_m @ qd_m, fd, atol=1e-7)


@pytest.mark.parametrize(
    ("call", "message"),
    [
        (
            lambda: force_reflecting_jacobian(np.zeros((3, 2)), np.zeros((3, 2)), np.zeros(3)),
            "axes",
        ),
        (lambda: force_reflecting_jacobian(np.eye(3), np.zeros((2, 3)), np.zeros(3)), "anchors"),
        (lambda: force_reflecting_jacobian(np.eye(3), np.zeros((3, 3)), [0, 0]), "p_tool"),
        (lambda: force_reflecting_jacobian(2 * np.eye(3), np.zeros((3, 3)), np.zeros(3)), "unit"),
        (
            lambda: force_reflecting_jacobian(np.eye(3), np.full((3, 3), np.nan), np.zeros(3)),
            "finite",
        ),
        (lambda: task_jacobian(np.zeros((5, 3)), np.eye(3)), "J_fr"),
        (lambda: task_jacobian(np.zeros((6, 3)), np.eye(2)), "W"),
        (lambda: point_jacobian(np.eye(3), np.zeros((3, 3)), np.zeros(3), 4), "n_moving"),
    ],
)
def test_bad_input_is_refused(call, message):
    with pytest.raises(ValueError, match=message):
        call()
