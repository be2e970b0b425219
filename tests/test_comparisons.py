"""Artificial walls, scaling and clutch, and the comparisons the paper argues from."""

from __future__ import annotations

import numpy as np
import pytest

from teleop_core import Gains, Teleoperator
from teleop_core.law.composed import coupling, coupling_euler_angles
from teleop_core.math import euler_angles as ea
from teleop_core.math import euler_parameters as ep

pytestmark = pytest.mark.slow  # long runs: CI runs them once, not against the wheel


# ---------------------------------------------------------------- artificial walls
def artificial_floor(tele, gap=0.02, **kwargs):
    """A half-space (or box) just below the slave's tool; returns (id, plane height)."""
    s = tele.state
    top = s.slave.tool_position[2] - gap
    point = s.slave.tool_position - [0, 0, gap]
    if kwargs.pop("box", False):
        wall = tele.add_wall(point - [0, 0, 0.005], [0.4, 0.4, 0.01], kind="artificial", **kwargs)
    else:
        wall = tele.add_plane(point, [0, 0, 1], kind="artificial", **kwargs)
    return wall, top


@pytest.mark.parametrize("box", [False, True])
def test_the_slave_stays_out_of_an_artificial_wall_the_hand_pushes_through(box):
    """The hand target goes 10 cm (slave terms) beyond the face; the tool stays within 1 mm.

    The box is 1 cm thin: the command is held on the face it entered, so it cannot pop out
    through the far side.
    """
    tele = Teleoperator()
    wall, top = artificial_floor(tele, box=box)
    s = tele.state
    beyond = (0.02 + 0.10) / tele.mapping.scale  # m at the master
    tele.set_hand_target(s.hand_target_position - [0, 0, beyond], s.hand_target_wxyz)
    worst = 0.0
    for _ in range(3000):
        tele.step()
        s = tele.state
        worst = max(worst, top - s.slave.tool_position[2])
    assert worst < 1e-3, f"the tool went {worst * 1e3:.2f} mm into the wall"
    assert s.contact_force @ s.contact_force == 0.0  # the slave touches no environment
    assert s.artificial_wrench[2] > 5.0  # N: the operator still feels the wall
    assert [c.wall_id for c in s.artificial_contacts] == [wall]
    assert s.commanded_position[2] == pytest.approx(top, abs=1e-9)


def test_the_reflected_force_rises_at_the_walls_stiffness():
    tele = Teleoperator()
    _, top = artificial_floor(tele, stiffness=3000.0)
    s0 = tele.state
    depths, forces = [], []
    for push in (0.015, 0.02, 0.025, 0.03):  # m at the master, past the 1 cm gap
        tele.set_hand_target(s0.hand_target_position - [0, 0, push], s0.hand_target_wxyz)
        tele.step(2500)
        s = tele.state
        depths.append(top - s.mapped_master_position[2])
        forces.append(s.reflected_wrench[2])
    slope = np.polyfit(depths, forces, 1)[0]  # N per m of commanded penetration
    expected = tele.force_ratio * 3000.0
    assert min(depths) > 0
    assert slope == pytest.approx(expected, rel=0.10), f"{slope:.0f} N/m vs {expected:.0f} N/m"


def test_L_never_rises_against_an_artificial_wall_with_the_hand_still():
    tele = Teleoperator(actuate_wrist_roll=True)
    artificial_floor(tele)
    s = tele.state
    tele.set_hand_target(s.hand_target_position - [0, 0, 0.04], s.hand_target_wxyz)
    L0, previous, rise = tele.state.lyapunov, tele.state.lyapunov, 0.0
    for _ in range(3000):
        tele.step()
        L = tele.state.lyapunov
        rise += max(0.0, L - previous)
        previous = L
    assert tele.state.lyapunov_terms.artificial > 0.01  # J: the wall's spring is loaded
    assert rise <= 0.005 * L0, f"L rose by {rise:.3g} J, L(0) = {L0:.3g} J"


def test_an_artificial_wall_covering_the_arm_keeps_the_forearm_out():
    """A slab just above the forearm: with covers="arm" it holds the forearm down as the
    hand lifts the tool; with covers="tool" it does not touch the arm at all."""
    risen = {}
    for covers in ("arm", "tool"):
        tele = Teleoperator()
        s = tele.state
        forearm = (s.slave.elbow_position + s.slave.tool_position + [0, 0, 0.15]) / 2
        wall = tele.add_wall(
            forearm + [0, 0, 0.125], [0.15, 0.15, 0.05], kind="artificial", covers=covers
        )
        tele.set_hand_target(s.hand_target_position + [0, 0, 0.04], s.hand_target_wxyz)
        tele.step(3000)
        after = tele.state
        risen[covers] = after.slave.tool_position[2] - s.slave.tool_position[2]
        if covers == "arm":
            assert [c.wall_id for c in after.contacts] == [wall]
            assert after.contact_geoms == ("slave_link5_collision",)  # the forearm
            assert max(after.contact_depths) < 0.01
        else:
            assert after.contacts == ()
    assert risen["tool"] == pytest.approx(0.08, abs=0.005)  # free: 4 cm at the master, scale 2
    assert risen["arm"] < risen["tool"] - 0.02  # held back by the guard on the forearm


# ------------------------------------------------------------ scaling and clutch
def test_clutch_lets_the_master_go_and_reindexes_without_a_jump():
    tele = Teleoperator()
    s = tele.state
    p0, q0 = s.hand_target_position.copy(), s.hand_target_wxyz
    tele.set_hand_target(p0 + [0, 0.03, 0], q0)
    tele.step(1500)
    tele.clutch(True)
    assert tele.clutched and tele.state.clutched
    held = tele.state.slave.tool_position.copy()
    for k in range(1500):  # bring the master back while clutched
        tele.set_hand_target(p0 + [0, 0.03 - 0.05 * min(1.0, k / 1000), 0], q0)
        tele.step()
        s = tele.state
        np.testing.assert_array_equal(s.reflected_wrench, 0.0)  # the master feels nothing
    assert np.linalg.norm(s.slave.tool_position - held) < 2e-3
    assert np.linalg.norm(s.master.tool_position - p0 - [0, -0.02, 0]) < 5e-3
    tele.clutch(False)
    s = tele.state
    assert np.linalg.norm(s.error[:3]) < 1e-3  # nothing jumps at release
    assert 2 * np.degrees(np.linalg.norm(s.error[3:])) < 0.5
    tele.set_hand_target(s.hand_target_position + [0, 0.03, 0], q0)
    tele.step(2500)
    moved = tele.state.slave.tool_position - s.slave.tool_position
    assert moved[1] == pytest.approx(0.06, abs=0.01)  # the slave follows again, at scale 2


def test_scale_and_offset_change_at_run_time_without_a_jump():
    tele = Teleoperator()
    s = tele.state
    tele.add_wall(s.slave.tool_position - [0, 0, 0.07], [0.4, 0.4, 0.1])  # a steady force
    tele.set_hand_target(s.hand_target_position + [0, 0.01, -0.03], s.hand_target_wxyz)
    tele.step(5000)
    before = tele.state
    tele.set_mapping(scale=3.0)
    after = tele.state
    assert tele.force_ratio == pytest.approx(1.5)
    np.testing.assert_allclose(
        after.mapped_master_position, before.mapped_master_position, atol=1e-12
    )
    np.testing.assert_allclose(after.error, before.error, atol=1e-12)
    np.testing.assert_allclose(after.slave.torque, before.slave.torque, atol=0.05)  # N m
    # the force the master reflects scales with s, as the new law says, and nothing else
    np.testing.assert_allclose(
        after.reflected_wrench[:3], 1.5 * before.reflected_wrench[:3], rtol=0.01, atol=0.05
    )
    start = tele.mapping.offset.copy()
    tele.set_mapping(offset=start + [0, 0, 0.05])
    largest = 0.0
    for _ in range(700):
        previous = tele.state.error[:3].copy()
        tele.step()
        largest = max(largest, np.linalg.norm(tele.state.error[:3] - previous))
    np.testing.assert_allclose(tele.mapping.offset, start + [0, 0, 0.05], atol=1e-12)
    assert largest < 2e-4  # m per tick: a ramp, not a step


# --------------------------------------------------------- orientation: the singularity
def sweep_torques(coupler, to_input, plant_jacobians, degrees):
    """Torques of a coupling law while both tools pitch together through 90 deg, 1 deg apart."""
    J_m, J_s = plant_jacobians
    peaks = []
    for beta in np.radians(degrees):
        q_m = ep.multiply([np.cos(beta / 2), 0, np.sin(beta / 2), 0], [0, 0, 1, 0])
        q_s = ep.multiply(
            [np.cos((beta + 0.017) / 2), 0, np.sin((beta + 0.017) / 2), 0], [0, 0, 1, 0]
        )
        c = coupler(
            np.zeros(3),
            to_input(q_m),
            J_m,
            np.zeros(6),
            np.zeros(3),
            to_input(q_s),
            J_s,
            np.zeros(7),
            np.repeat([0.0, 200.0], 3),
            np.zeros(6),
            0.5,
        )
        peaks.append(np.linalg.norm(c.tau_master))
    return np.array(peaks)


def test_euler_parameters_have_no_artificial_singularity_and_euler_angles_do():
    tele = Teleoperator()
    jacobians = tele.plant.master.tool_jacobian(), tele.plant.slave.tool_jacobian()
    pitch = np.linspace(0, 180, 721)  # pitch of the ZYX angles runs 0 -> 90 -> 0
    quat = sweep_torques(coupling, lambda q: q, jacobians, pitch)
    angles = sweep_torques(coupling_euler_angles, ep.to_matrix, jacobians, pitch)
    assert quat.max() / np.median(quat) < 1.05  # bounded and smooth: the same 1 deg error
    assert angles.max() / np.median(angles) > 20.0  # the gimbal lock at 90 deg
    assert np.all(np.isfinite(angles))  # finite only through the documented saturation


def test_closed_loop_pitch_through_90_degrees_both_measured():
    """Drive the tool's pitch to 90 deg with a firm grip: torques stay moderate with Euler
    parameters and blow up with Euler angles (bounded only by the documented saturation).
    The law is measured with the watchdogs off; on, they stop the Euler-angle run there (the
    torques chatter against their rate limit) and let the Euler-parameter run through."""
    ratios = {}
    for mode in ("euler_parameters", "euler_angles"):
        tele = Teleoperator(
            orientation=mode,
            actuate_wrist_roll=True,
            gains=Gains(K_phand_rot=400.0, K_vhand_rot=3.0),
        )
        tele.set_limits(watchdog=False)
        s = tele.state
        p0, q0 = s.hand_target_position.copy(), s.hand_target_wxyz
        torques, pitches = [], []
        for k in range(5000):
            b = np.radians(130) * min(1.0, k / 4000)
            tele.set_hand_target(p0, ep.multiply([np.cos(b / 2), 0, np.sin(b / 2), 0], q0))
            tele.step()
            if k % 5 == 0:
                s = tele.state
                torques.append(np.linalg.norm(s.master.torque))
                pitches.append(ea.from_matrix(ep.to_matrix(s.mapped_master_wxyz))[1])
        assert np.degrees(np.abs(pitches).max()) > 89.0
        assert np.all(np.isfinite(tele.state.slave.q))
        ratios[mode] = max(torques) / np.median(torques)
    assert ratios["euler_parameters"] < 15.0
    assert ratios["euler_angles"] > 10 * ratios["euler_parameters"], ratios
    for mode, stops in (("euler_parameters", False), ("euler_angles", True)):
        tele = Teleoperator(
            orientation=mode,
            actuate_wrist_roll=True,
            gains=Gains(K_phand_rot=400.0, K_vhand_rot=3.0),
        )
        p0, q0 = tele.state.hand_target_position.copy(), tele.state.hand_target_wxyz
        for k in range(5000):
            b = np.radians(130) * min(1.0, k / 4000)
            tele.set_hand_target(p0, ep.multiply([np.cos(b / 2), 0, np.sin(b / 2), 0], q0))
            tele.step()
        assert (tele.safe_stop is not None) == stops, (mode, tele.safe_stop)


def test_euler_angle_rates_are_exact():
    rng = np.random.default_rng(3)
    for _ in range(50):
        phi = rng.uniform([-3, -1.4, -3], [3, 1.4, 3])
        np.testing.assert_allclose(
            ea.rate_matrix_inverse(phi) @ ea.rate_matrix(phi), np.eye(3), atol=1e-9
        )
        R = ep.to_matrix(
            ep.multiply(
                ep.multiply(
                    [np.cos(phi[0] / 2), 0, 0, np.sin(phi[0] / 2)],
                    [np.cos(phi[1] / 2), 0, np.sin(phi[1] / 2), 0],
                ),
                [np.cos(phi[2] / 2), np.sin(phi[2] / 2), 0, 0],
            )
        )
        np.testing.assert_allclose(ea.from_matrix(R), phi, atol=1e-9)


# ------------------------------------------------------------------------ redundancy
def sweep(redundancy: str):
    tele = Teleoperator(redundancy=redundancy)
    s0 = tele.state
    p0, q0 = s0.hand_target_position.copy(), s0.hand_target_wxyz
    elbow, tool = [], []
    for k in range(5000):
        t = k * tele.control_period
        if t < 4.0:
            phase, ease = 2 * np.pi * t / 2.5, min(1.0, t / 0.5)
            tele.set_hand_target(
                p0 + ease * np.array([0, 0.04 * np.sin(phase), 0.02 * (1 - np.cos(phase))]), q0
            )
        tele.step()
        if k % 10 == 0:
            s = tele.state
            elbow.append(abs(s.elbow_error[2]))
            tool.append(np.linalg.norm(s.error[:3]))
    return max(elbow), float(np.sqrt(np.mean(np.square(tool))))


def test_redundancy_modes_while_the_hand_sweeps():
    off, elbow, null = sweep("off"), sweep("elbow"), sweep("null_space")
    assert off[0] > 0.03  # m: with nothing holding it, the elbow drifts
    assert elbow[0] < 0.02  # eq 15 holds the height within 2 cm
    assert null[0] < 0.03  # the projection holds it too, if more loosely
    assert null[1] <= elbow[1] * 1.02  # and disturbs the tool's tracking no more than eq 15


def contact_ratio(redundancy: str, lift: float) -> float:
    tele = Teleoperator(redundancy=redundancy)
    s = tele.state
    tele.set_elbow_target(tele.elbow_target + [0, 0, lift])
    tele.add_wall(s.slave.tool_position - [0, 0, 0.07], [0.4, 0.4, 0.1])
    tele.set_hand_target(s.hand_target_position - [0, 0, 0.03], s.hand_target_wxyz)
    tele.step(6000)
    s = tele.state
    reflected = np.linalg.norm(s.reflected_wrench[:3])
    return np.linalg.norm(s.contact_force) * tele.force_ratio / reflected


def test_the_elbow_term_leaks_into_force_reflection_and_the_projection_does_not():
    """With the desired elbow height out of reach eq 15 pulls on the tool; the projection
    cannot, and eq 15 with its target held within reach (the default) does not."""
    leak = contact_ratio("elbow", 0.10)
    clean = contact_ratio("null_space", 0.10)
    held = contact_ratio("elbow_in_reach", 0.10)
    assert abs(clean - 1.0) < 0.05
    assert abs(held - 1.0) < 0.05, f"held within reach, {held:.3f} x the contact force"
    assert abs(leak - 1.0) > 0.2, f"eq 15 reflected {leak:.3f} x the contact force"


def test_modes_switch_at_run_time_and_bad_modes_are_refused():
    tele = Teleoperator()
    s = tele.state
    tele.set_hand_target(s.hand_target_position + [0.02, 0, 0], s.hand_target_wxyz)
    tele.step(300)
    before = tele.state
    tele.set_mode(redundancy="null_space", orientation="euler_angles")
    after = tele.state
    assert (after.redundancy, after.orientation) == ("null_space", "euler_angles")
    np.testing.assert_allclose(after.error[:3], before.error[:3])  # the same pose, a new law
    tele.step(300)
    assert np.all(np.isfinite(tele.state.slave.q))
    for bad in ({"orientation": "quaternions"}, {"redundancy": "pseudoinverse"}):
        with pytest.raises(ValueError, match="must be one of"):
            tele.set_mode(**bad)
    assert tele.redundancy == "null_space"
