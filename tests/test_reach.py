"""Eq 15 with the elbow's height held within reach (``teleop_core.law.reach``, the
``"elbow_in_reach"`` redundancy): the swivel circle's top against the circle itself, its
gradient and the blend's slope against finite differences, and the compiled torque
against the finite-difference gradient of its potential on the CESARm-style slave."""

from __future__ import annotations

import mujoco
import numpy as np
import pytest

from teleop_core import Teleoperator
from teleop_core.kernel import layout as lo
from teleop_core.kernel import parameters, tick
from teleop_core.law.controller import redundancy_torque
from teleop_core.law.reach import BAND, swivel_top, within_reach


def circle_top(S, E, W, up, samples=200_001):
    """The highest point of E's circle about the axis S-W, by sampling the circle."""
    n = (W - S) / np.linalg.norm(W - S)
    centre = S + ((E - S) @ n) * n
    u = E - centre
    w = np.cross(n, u)
    theta = np.linspace(0.0, 2 * np.pi, samples)
    return float(((centre + np.cos(theta)[:, None] * u + np.sin(theta)[:, None] * w) @ up).max())


def test_the_top_is_the_swivel_circles_highest_point_and_its_gradient_exact(rng):
    h = 1e-6
    for _ in range(10):
        S, E, W = rng.normal(size=(3, 3))
        up = rng.normal(size=3)
        up /= np.linalg.norm(up)
        grads = np.empty((3, 3))
        top = swivel_top(S, E, W, up, grads)
        assert top == pytest.approx(circle_top(S, E, W, up), abs=1e-9)
        for i in range(3):
            for j in range(3):
                plus, minus = [S.copy(), E.copy(), W.copy()], [S.copy(), E.copy(), W.copy()]
                plus[i][j] += h
                minus[i][j] -= h
                fd = (
                    swivel_top(*plus, up, np.empty((3, 3)))
                    - swivel_top(*minus, up, np.empty((3, 3)))
                ) / (2 * h)
                assert grads[i, j] == pytest.approx(fd, abs=1e-8)


def test_the_target_is_eq15s_in_reach_the_top_out_of_it_and_smooth_between():
    top = 0.7
    assert within_reach(top - BAND - 1e-3, top, BAND) == (top - BAND - 1e-3, 0.0)
    assert within_reach(top + BAND + 1e-3, top, BAND) == (top, 1.0)
    for end in (-BAND, BAND):  # value and slope meet at both ends of the blend (C1)
        inside = within_reach(top + end * (1 - 1e-9), top, BAND)
        outside = within_reach(top + end * (1 + 1e-9), top, BAND)
        np.testing.assert_allclose(inside, outside, atol=1e-9)
    h = 1e-7
    for d in np.linspace(-0.9, 0.9, 7) * BAND:  # the slope with respect to the top
        h_star, slope = within_reach(top + d, top, BAND)
        assert h_star <= min(top, top + d) + 1e-15  # never above the top or the target
        fd = (within_reach(top + d, top + h, BAND)[0] - within_reach(top + d, top - h, BAND)[0]) / (
            2 * h
        )
        assert slope == pytest.approx(fd, abs=1e-7)


@pytest.mark.parametrize(
    ("above", "regime"), [(-0.05, "eq 15"), (0.004, "blend"), (0.05, "the top")]
)
def test_the_compiled_torque_is_the_gradient_of_its_potential(rng, above, regime):
    """At random poses of the slave, with the target ``above`` the top (m): the torque of
    ``tick.eq15_in_reach`` (no joint speed, so no damping) is minus the finite-difference
    gradient of ``1/2 (x - x*)^T K_pselb (x - x*)``, ``x*`` the target held within reach,
    and the target's height is eq 15's, the blend's or the top's, as ``above`` puts it."""
    tele = Teleoperator()
    assert tele.redundancy == "elbow_in_reach"
    plant = tele.plant
    model, data, slave = plant.model, plant.data, plant.slave
    ints = parameters.integers(plant)
    P = tele._snapshots.parameters().copy()
    P[lo.P_KELB : lo.P_KELB + 3] = (300.0, 200.0, 1000.0)  # the x and y rows act too
    K = P[lo.P_KELB : lo.P_KELB + 3]
    sites = [model.site(f"slave_{name}").id for name in ("shoulder", "elbow", "wrist")]
    up = slave.base_rotation[:, 2]
    qadr = model.jnt_qposadr[slave.joint_ids]

    def at(q):
        data.qpos[qadr] = q
        mujoco.mj_kinematics(model, data)
        mujoco.mj_comPos(model, data)

    def top():
        return (
            swivel_top(*(data.site_xpos[i] for i in sites), up, np.empty((3, 3)))
            - up @ slave.base_position
        )

    def potential(q, target):
        at(q)
        goal = target.copy()
        goal[2] = within_reach(target[2], top(), BAND)[0]
        e = slave.elbow_position() - goal
        return 0.5 * e @ (K * e)

    home = data.qpos[qadr].copy()
    h = 1e-6
    for _ in range(3):
        q = home + rng.uniform(-0.2, 0.2, slave.n)
        at(q)
        target = slave.elbow_position() + rng.uniform(-0.05, 0.05, 3)
        target[2] = top() + above
        P[lo.P_ELB_DES : lo.P_ELB_DES + 3] = target
        goal, tau = target.copy(), np.zeros(slave.n)
        tick.eq15_in_reach(
            data.site_xpos,
            data.xaxis,
            data.xanchor,
            ints,
            P,
            slave.elbow_jacobian(),
            goal,
            slave.elbow_position(),
            K,
            np.zeros(slave.n),
            tau,
            np.empty((3, 3)),
        )
        expected = {"eq 15": target[2], "the top": top()}.get(regime)
        if expected is None:
            assert top() - BAND < goal[2] < top()
        else:
            assert goal[2] == pytest.approx(expected, abs=1e-12)
        gradient = np.empty(slave.n)
        for j in range(slave.n):
            step = np.eye(slave.n)[j] * h
            gradient[j] = (potential(q + step, target) - potential(q - step, target)) / (2 * h)
        np.testing.assert_allclose(tau, -gradient, rtol=1e-6, atol=1e-6)
        alone = redundancy_torque(
            slave.elbow_jacobian(), goal, slave.elbow_position(), K, 0.0, np.zeros(slave.n)
        )  # eq 15's part: without the top's,
        moving = np.linalg.norm(tau - alone)  # the torque would not be the gradient
        assert moving < 1e-12 if regime == "eq 15" else moving > 1e-2, moving
    at(home)
