"""The control law (eqs 15-17, 24) is the exact gradient of its potentials: finite differences."""

from __future__ import annotations

import mujoco
import numpy as np
import pytest

from conftest import random_q
from teleop_core.arms.plant import Plant
from teleop_core.law.composed import coupling, hand_wrench
from teleop_core.law.controller import hand_energy, redundancy_torque
from teleop_core.law.gains import Gains
from teleop_core.math import euler_parameters as ep
from teleop_core.math.mapping import WorkspaceMapping

K_P = np.array([2500.0] * 3 + [200.0] * 3)
ALPHA = 0.7
H = 1e-6


@pytest.fixture(scope="module")
def plant():
    return Plant()


@pytest.fixture(scope="module")
def mapping(plant):
    plant.reset()
    x_m, q_m = plant.master.tool_pose()
    x_s, q_s = plant.slave.tool_pose()
    return WorkspaceMapping.aligning(x_m, q_m, x_s, q_s, scale=2.0)


def pose_at(plant, q_m, q_s):
    d = plant.data
    d.qpos[plant.master.qpos_adr], d.qpos[plant.slave.qpos_adr] = q_m, q_s
    mujoco.mj_kinematics(plant.model, d)
    mujoco.mj_comPos(plant.model, d)
    return plant.master.tool_pose(), plant.slave.tool_pose()


def mapped(mapping, x, q):
    return mapping.position(x), ep.from_matrix(mapping.orientation_matrix(ep.to_matrix(q)))


def coupling_potential(plant, mapping, q_m, q_s) -> float:
    """1/2 e^T K_pm e with K_pm = alpha K_ps: the master's coupling energy (J)."""
    (x_m, r_m), (x_s, r_s) = pose_at(plant, q_m, q_s)
    x_m, r_m = mapped(mapping, x_m, r_m)
    e = np.concatenate((x_s - x_m, ep.relative(r_m, r_s)[1:]))
    return 0.5 * ALPHA * e @ (K_P * e)


def test_controller_torques_are_the_gradient_of_the_coupling_potential(plant, mapping, rng):
    q_m0, q_s0 = plant.master.q, plant.slave.q
    for _ in range(20):
        q_m = q_m0 + rng.uniform(-0.3, 0.3, 6)
        q_s = q_s0 + rng.uniform(-0.3, 0.3, 7)
        (x_m, r_m), (x_s, r_s) = pose_at(plant, q_m, q_s)
        J_m, J_s = plant.master.tool_jacobian(), plant.slave.tool_jacobian()
        xm, rm = mapped(mapping, x_m, r_m)
        c = coupling(
            xm,
            rm,
            mapping.jacobian(J_m),
            np.zeros(6),
            x_s,
            r_s,
            J_s,
            np.zeros(7),
            K_P,
            np.zeros(6),
            ALPHA,
        )
        grad_m = np.zeros(6)
        for i in range(6):
            dq = np.zeros(6)
            dq[i] = H
            grad_m[i] = (
                coupling_potential(plant, mapping, q_m + dq, q_s)
                - coupling_potential(plant, mapping, q_m - dq, q_s)
            ) / (2 * H)
        grad_s = np.zeros(7)
        for i in range(7):
            dq = np.zeros(7)
            dq[i] = H
            grad_s[i] = (
                coupling_potential(plant, mapping, q_m, q_s + dq)
                - coupling_potential(plant, mapping, q_m, q_s - dq)
            ) / (2 * H)
        scale = 1.0 + np.abs(grad_m).max()
        np.testing.assert_allclose(c.tau_master, -grad_m, atol=1e-5 * scale)
        np.testing.assert_allclose(ALPHA * c.tau_slave, -grad_s, atol=1e-5 * scale)


def test_error_rate_is_exact_through_the_mapping(plant, mapping, rng):
    """e_dot = J_s qd_s - J_m qd_m with the mapped master Jacobian (docs/design.md, eq 20)."""
    h = 1e-6

    def error(q_m, q_s):
        (x_m, r_m), (x_s, r_s) = pose_at(plant, q_m, q_s)
        xm, rm = mapped(mapping, x_m, r_m)
        return np.concatenate((x_s - xm, ep.relative(rm, r_s)))

    checked = 0
    while checked < 20:
        q_m, q_s = random_q(rng, "kraft"), random_q(rng, "cesarm")
        if error(q_m, q_s)[3] < 0.1:  # keep away from the 180 deg branch switch of de
            continue
        qd_m, qd_s = rng.normal(size=6), rng.normal(size=7)
        (x_m, r_m), (x_s, r_s) = pose_at(plant, q_m, q_s)
        J_m, J_s = plant.master.tool_jacobian(), plant.slave.tool_jacobian()
        xm, rm = mapped(mapping, x_m, r_m)
        c = coupling(
            xm, rm, mapping.jacobian(J_m), qd_m, x_s, r_s, J_s, qd_s, K_P, np.zeros(6), ALPHA
        )
        fd = (error(q_m + h * qd_m, q_s + h * qd_s) - error(q_m - h * qd_m, q_s - h * qd_s)) / (
            2 * h
        )
        np.testing.assert_allclose(c.error_rate, np.delete(fd, 3), atol=1e-6)
        checked += 1


def test_hand_moment_is_the_gradient_of_the_hand_potential(rng):
    K = np.array([500.0] * 3 + [20.0] * 3)
    for _ in range(50):
        q_des = rng.normal(size=4)
        q_des /= np.linalg.norm(q_des)
        q_m = rng.normal(size=4)
        q_m /= np.linalg.norm(q_m)
        x = rng.normal(size=3)
        F, e_h = hand_wrench(np.zeros(3), q_des, x, q_m, np.zeros(6), K, np.zeros(6))
        np.testing.assert_allclose(F[:3], -K[:3] * x)

        def V(axis, angle):
            """Hand potential with the master turned by angle (rad) about a base-frame axis."""
            turn = np.concatenate(([np.cos(angle / 2)], np.sin(angle / 2) * axis))
            de = ep.relative(ep.multiply(turn, q_m), q_des)[1:]
            return 0.5 * K[3] * de @ de

        # moment . omega = -dV/dt for a base-frame rotation of the master
        for axis in np.eye(3):
            dV = (V(axis, H) - V(axis, -H)) / (2 * H)
            assert F[3:] @ axis == pytest.approx(-dV, abs=1e-6)


def test_hand_damping_opposes_the_tool_velocity():
    K, B = np.zeros(6), np.array([60.0] * 3 + [0.5] * 3)
    twist = np.array([0.1, -0.2, 0.3, 1.0, 0.0, -1.0])
    F, _ = hand_wrench(np.zeros(3), [1, 0, 0, 0], np.zeros(3), [1, 0, 0, 0], twist, K, B)
    np.testing.assert_allclose(F, -B * twist)


PEAK = (150.0, 30.0)  # N, N m: the hand's default bound (``safety.Limits``)


def test_the_held_hand_is_the_gradient_of_its_potential_and_never_exceeds_its_peak(rng):
    """Far targets: the springs' force and moment are held at the peak, and they are still
    the exact gradient of ``hand_energy`` (finite differences of the master's pose)."""
    K = np.array([500.0] * 3 + [400.0] * 3)  # a firm grip, so the moment's bound acts too
    held = 0
    for _ in range(60):
        q_des = (lambda q: q / np.linalg.norm(q))(rng.normal(size=4))
        q_m = (lambda q: q / np.linalg.norm(q))(rng.normal(size=4))
        x = rng.normal(size=3) * rng.choice([0.05, 1.0, 1000.0])  # m, target at the origin
        F, e_h = hand_wrench(np.zeros(3), q_des, x, q_m, np.zeros(6), K, np.zeros(6), PEAK)
        assert np.linalg.norm(F[:3]) <= PEAK[0] * (1 + 1e-12)
        assert np.linalg.norm(F[3:]) <= PEAK[1] * (1 + 1e-12)
        held += np.linalg.norm(K[:3] * x) > PEAK[0]

        def V(dx, axis, angle):
            """The springs' potential, the one whose gradient is checked, after a move."""
            turn = np.concatenate(([np.cos(angle / 2)], np.sin(angle / 2) * axis))
            _, e = hand_wrench(
                np.zeros(3),
                q_des,
                x + dx,
                ep.multiply(turn, q_m),
                np.zeros(6),
                K,
                np.zeros(6),
                PEAK,
            )
            if angle:  # keep only the spring that the move stretches (the other is far
                e[:3] = 0.0  # larger, and would drown the difference in rounding)
            else:
                e[3:] = 0.0
            return hand_energy(e, K, PEAK)

        h = 1e-6 * max(1.0, np.linalg.norm(x))
        for axis in np.eye(3):
            dV = (V(h * axis, axis, 0.0) - V(-h * axis, axis, 0.0)) / (2 * h)
            assert F[:3] @ axis == pytest.approx(-dV, rel=1e-5, abs=1e-5)
            dV = (V(0.0, axis, H) - V(0.0, axis, -H)) / (2 * H)
            assert F[3:] @ axis == pytest.approx(-dV, rel=1e-5, abs=1e-5)
    assert held > 20


def test_the_held_hand_damper_only_dissipates_and_fits_under_the_peak(rng):
    K, B = np.array([500.0] * 3 + [20.0] * 3), np.array([60.0] * 3 + [0.5] * 3)
    for _ in range(200):
        x = rng.normal(size=3) * rng.choice([0.01, 0.5])
        twist = rng.normal(size=6) * rng.choice([0.1, 10.0])
        q = [1.0, 0.0, 0.0, 0.0]
        F, _ = hand_wrench(np.zeros(3), q, x, q, twist, K, B, PEAK)
        spring, _ = hand_wrench(np.zeros(3), q, x, q, np.zeros(6), K, np.zeros(6), PEAK)
        damper = F - spring
        assert np.linalg.norm(F[:3]) <= PEAK[0] * (1 + 1e-12)
        assert np.linalg.norm(F[3:]) <= PEAK[1] * (1 + 1e-12)
        assert damper[:3] @ twist[:3] <= 1e-12 and damper[3:] @ twist[3:] <= 1e-12
        np.testing.assert_allclose(np.cross(damper[:3], -B[:3] * twist[:3]), 0, atol=1e-9)


def test_redundancy_torque_is_eq15(rng):
    J = rng.normal(size=(3, 7))
    qd = rng.normal(size=7)
    tau = redundancy_torque(
        J, np.array([0, 0, 1.0]), np.array([0.5, 0.5, 0.9]), (0, 0, 250), 2.0, qd
    )
    np.testing.assert_allclose(tau, J.T @ np.array([0, 0, 25.0]) - 2.0 * qd)


def test_slave_and_master_gains_keep_the_alpha_relation():
    g = Gains(alpha=2.0, K_ps=1000, K_vs=50, K_ps_rot=30, K_vs_rot=2)
    assert (g.K_pm, g.K_vm, g.K_pm_rot, g.K_vm_rot) == (2000, 100, 60, 4)
