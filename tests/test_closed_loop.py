"""The paper's claims as numbers: the closed loop of ``Teleoperator`` (docs/design.md, What the tests hold the loop to).

Case 1 (free space), passivity, case 2 (contact and force reflection), redundancy,
the default Kraft with its passive wrist roll, and the limit cycles of section XI.
"""

from __future__ import annotations

import numpy as np
import pytest

from teleop_core import Gains, Teleoperator
from teleop_core.math import euler_parameters as ep


def turned(wxyz, axis, degrees):
    axis = np.asarray(axis, float) / np.linalg.norm(axis)
    half = np.radians(degrees) / 2
    return ep.multiply(np.concatenate(([np.cos(half)], np.sin(half) * axis)), wxyz)


def angle_deg(error):
    """Rotation angle (deg) of an orientation error whose vector part is error[3:]."""
    return np.degrees(2 * np.arcsin(min(1.0, np.linalg.norm(error[3:]))))


def offset_target(tele, metres=0.05, degrees=20.0):
    s = tele.state
    direction = np.array([1.0, 1.0, -1.0]) / np.sqrt(3)
    tele.set_hand_target(
        s.hand_target_position + metres * direction,
        turned(s.hand_target_wxyz, [0.3, 1.0, 0.2], degrees),
    )


def test_case1_free_space_L_never_rises_and_the_slave_converges():
    tele = Teleoperator(actuate_wrist_roll=True)
    offset_target(tele)
    L0 = tele.state.lyapunov
    assert L0 > 0.1  # J: the offset stretched the hand spring
    rise, previous = 0.0, L0
    for _ in range(5000):  # 5 s
        tele.step()
        L = tele.state.lyapunov
        rise += max(0.0, L - previous)
        previous = L
    s = tele.state
    assert rise <= 0.005 * L0, f"L rose by {rise:.3g} J in all, L(0) = {L0:.3g} J"
    assert np.linalg.norm(s.error[:3]) < 1e-3  # m, slave to the mapped master
    assert angle_deg(s.error) < 0.5
    assert s.lyapunov < 0.05 * L0


def test_passivity_with_the_hand_target_moving():
    """L(t) - L(0) <= energy put in, at every tick, while x_des sweeps a path and then stops."""
    tele = Teleoperator(actuate_wrist_roll=True)
    s0 = tele.state
    p0, q0, L0 = s0.hand_target_position.copy(), s0.hand_target_wxyz, s0.lyapunov
    margins, scale = [], 0.0
    for k in range(4000):
        t = k * tele.control_period
        if t < 3.0:
            phase = 2 * np.pi * t / 1.5
            ease = min(1.0, t / 0.3)
            tele.set_hand_target(
                p0 + ease * 0.03 * np.array([np.sin(phase), 0, 1 - np.cos(phase)]),
                turned(q0, [0, 0, 1], 10 * ease * np.sin(phase)),
            )
        tele.step()
        s = tele.state
        margins.append(s.lyapunov - L0 - s.energy_in)
        scale = max(scale, s.lyapunov)
    assert s.energy_in > 0.1  # J: the hand did work
    assert max(margins) <= 0.01 * scale, f"worst L - L0 - E_in = {max(margins):.3g} J"


def push_into_floor_wall(tele, depth_at_master=0.03):
    s = tele.state
    tool = s.slave.tool_position
    wall = tele.add_wall(tool + [0, 0, -0.02 - 0.05], [0.4, 0.4, 0.1], stiffness=5000, damping=200)
    tele.set_hand_target(s.hand_target_position + [0, 0, -depth_at_master], s.hand_target_wxyz)
    return wall


@pytest.mark.parametrize("alpha", [0.5, 1.0, 2.0])
def test_case2_contact_force_is_reflected_at_force_ratio(alpha):
    tele = Teleoperator(gains=Gains(alpha=alpha))
    wall = push_into_floor_wall(tele)
    tele.step(6000)
    s = tele.state
    assert np.abs(s.slave.qd).max() < 5e-3  # at rest
    assert [c.wall_id for c in s.contacts] == [wall]
    contact = np.linalg.norm(s.contact_force)
    reflected = np.linalg.norm(s.reflected_wrench[:3])
    assert contact > 1.0  # N
    assert tele.force_ratio == pytest.approx(alpha * 2.0)
    assert reflected / (tele.force_ratio * contact) == pytest.approx(1.0, abs=0.05)
    # the contact pushes the slave up out of the floor; the master pushes the hand up too
    assert s.contact_force[2] > 0 and s.reflected_wrench[2] > 0
    np.testing.assert_allclose(s.hand_wrench[:3], -s.reflected_wrench[:3], atol=0.05 * reflected)


def test_redundancy_holds_the_elbow_height_while_the_hand_sweeps():
    tele = Teleoperator()
    s0 = tele.state
    p0, q0 = s0.hand_target_position.copy(), s0.hand_target_wxyz
    worst_elbow, worst_tool = 0.0, 0.0
    for k in range(5000):
        t = k * tele.control_period
        if t < 4.0:
            phase, ease = 2 * np.pi * t / 2.5, min(1.0, t / 0.5)
            tele.set_hand_target(
                p0 + ease * 0.04 * np.array([0, np.sin(phase), (1 - np.cos(phase)) / 2]), q0
            )
        tele.step()
        if k % 10 == 0:
            s = tele.state
            worst_elbow = max(worst_elbow, abs(s.elbow_error[2]))
            worst_tool = max(worst_tool, np.linalg.norm(s.error[:3]))
    assert worst_elbow < 0.02, f"elbow height off by {worst_elbow * 100:.2f} cm"
    assert worst_tool < 0.01, f"tool lagged the mapped master by {worst_tool * 1e3:.1f} mm"
    assert np.linalg.norm(tele.state.error[:3]) < 2e-3


def test_default_kraft_with_passive_wrist_roll_is_stable_and_tracks():
    tele = Teleoperator()  # wrist roll not driven, as on the real Kraft
    offset_target(tele)
    L0 = tele.state.lyapunov
    peak = L0
    for _ in range(50):
        tele.step(100)
        peak = max(peak, tele.state.lyapunov)
    s = tele.state
    assert peak <= 1.01 * L0
    assert np.linalg.norm(s.error[:3]) < 1e-3
    assert angle_deg(s.error) < 0.5
    assert np.linalg.norm(s.hand_target_position - s.master.tool_position) < 5e-3


def energy_gain(gains: Gains, control_period: float, seconds: float) -> float:
    """Peak of L over (L(0) + energy put in): above 1 means the loop made energy."""
    tele = Teleoperator(gains=gains, control_period=control_period)
    s = tele.state
    tele.set_hand_target(s.hand_target_position + [0.01, 0, 0], s.hand_target_wxyz)
    budget = s.lyapunov + tele.state.energy_in
    peak = 0.0
    for _ in range(int(round(seconds / control_period))):
        tele.step()
        s = tele.state
        assert np.isfinite(s.lyapunov)
        peak = max(peak, s.lyapunov)
    return peak / budget


def test_section_xi_high_gain_and_long_period_limit_cycle():
    g = Gains()
    stiff = Gains(K_ps=50 * g.K_ps, K_ps_rot=50 * g.K_ps_rot)
    unstable = energy_gain(stiff, 10e-3, 3.0)
    stable = energy_gain(Gains(), 1e-3, 3.0)
    assert unstable > 100.0, f"x50 stiffness at T = 10 ms only reached {unstable:.3g} x its budget"
    assert stable <= 1.0 + 1e-9, f"defaults at T = 1 ms gained energy: {stable:.6g}"
