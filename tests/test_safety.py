"""Limits, the energy watchdog and its safe stop, walls placed into the slave, singular poses."""

from __future__ import annotations

import json

import numpy as np
import pytest

from app.presets import preset
from teleop_core import Teleoperator
from teleop_core.kernel.safety import Watchdog
from teleop_core.loop.teleoperator import STOP_RAMP, WALL_RAMP
from teleop_core.record.scene_file import apply_scene, parse_scene


def with_preset(name: str) -> Teleoperator:
    tele = Teleoperator()
    p = preset(name, tele.state.slave.tool_position, tele.defaults)
    apply_scene(tele, parse_scene(json.dumps(p.scene).encode()))
    s = tele.state
    tele.set_hand_target(s.hand_target_position + p.target, s.hand_target_wxyz)
    return tele


def wander(tele: Teleoperator, seconds: float, seed: int = 0, speed: float = 0.3) -> float:
    """Move the hand target about at ``speed`` m/s toward random goals; the worst watchdog
    excess seen (J). Stops early if the loop safe-stops."""
    rng = np.random.default_rng(seed)
    s = tele.state
    p0, q0 = s.hand_target_position.copy(), s.hand_target_wxyz.copy()
    target, worst = p0.copy(), 0.0
    T = tele.control_period
    for k in range(int(seconds / T)):
        if k % int(1.5 / T) == 0:
            goal = p0 + rng.uniform([-0.12, -0.12, -0.12], [0.12, 0.12, 0.08])
        if k % 10 == 0:
            step = goal - target
            d = np.linalg.norm(step)
            target = target + (step if d < speed * 10 * T else step * speed * 10 * T / d)
            tele.set_hand_target(target, q0)
        tele.step()
        worst = max(worst, tele.state.watchdog_excess if k % 100 == 0 else 0.0)
        if tele.safe_stop:
            break
    return worst


def test_torques_and_their_rate_stay_within_the_limits():
    tele = Teleoperator()
    lim = tele.limits
    s = tele.state
    # A violent command: the target jumps 30 cm.
    tele.set_hand_target(s.hand_target_position + [0.3, 0.2, -0.2], s.hand_target_wxyz)
    seen, previous = set(), None
    rate = np.concatenate((lim.torque_master, lim.torque_slave)) / lim.torque_rise_time
    for _ in range(500):
        s = tele.state
        applied = np.concatenate((s.master.applied_torque, s.slave.applied_torque))
        assert np.all(np.abs(s.master.applied_torque) <= np.array(lim.torque_master) + 1e-9)
        assert np.all(np.abs(s.slave.applied_torque) <= np.array(lim.torque_slave) + 1e-9)
        if previous is not None:
            assert np.all(np.abs(applied - previous) <= rate * tele.control_period + 1e-9)
        seen |= set(s.limits_active)
        tele.step()
        previous = applied
    assert {"master torque", "torque rate"} <= seen


def test_the_reflected_force_is_clamped_and_the_clamp_is_shown():
    tele = with_preset("Push into a wall")
    s = tele.state
    tele.set_hand_target(s.hand_target_position + [0, 0, -0.08], s.hand_target_wxyz)
    tele.step(3000)
    s = tele.state
    force = np.linalg.norm(s.reflected_wrench[:3])
    assert force == pytest.approx(25.0, rel=1e-6)
    assert "reflected force" in s.limits_active
    assert np.linalg.norm(s.contact_force) > 30.0  # the slave pushes harder than is felt
    assert s.safe_stop is None
    tele.set_limits(reflected_force=10.0)
    tele.step(10)
    assert np.linalg.norm(tele.state.reflected_wrench[:3]) == pytest.approx(10.0, rel=1e-6)


def test_joint_speeds_are_braked_above_their_limit():
    tele = Teleoperator()
    tele.set_limits(velocity_slave=[0.05] * 7)
    s = tele.state
    tele.set_hand_target(s.hand_target_position + [0.1, 0.1, 0], s.hand_target_wxyz)
    seen = set()
    for _ in range(20):
        tele.step(25)
        seen |= set(tele.state.limits_active)
    assert "joint velocity" in seen
    assert np.abs(tele.state.slave.qd).max() < 0.5


def test_the_limit_cycle_preset_is_caught_and_safe_stopped():
    tele = with_preset("Limit cycle at high gain")
    T = tele.control_period
    for _ in range(int(1.0 / T)):
        tele.step()
        if tele.safe_stop:
            break
    s = tele.state
    assert s.safe_stop and "energy watchdog" in s.safe_stop
    assert s.time < 0.1  # within 100 ms of the start of the cycle
    tele.step(int(1.0 / T))  # ramped to zero and held
    s = tele.state
    assert s.time - 0.1 > STOP_RAMP
    assert np.abs(s.slave.qd).max() < 0.01 and np.abs(s.master.qd).max() < 0.05
    q = s.slave.q.copy()
    tele.step(int(1.0 / T))
    assert np.abs(tele.state.slave.q - q).max() < 1e-3  # holds
    # Resume with the same gains: it is caught again. Reset at safe gains recovers.
    tele.resume()
    assert tele.safe_stop is None
    tele.set_gains(K_ps=2500.0, K_ps_rot=200.0)
    tele.set_control_period(1e-3)
    tele.reset()
    assert wander(tele, 5.0) < tele._data.watchdog.threshold and tele.safe_stop is None


def test_the_watchdog_can_be_switched_off_and_only_by_a_bool():
    tele = with_preset("Limit cycle at high gain")
    for bad in ("no", 0, None):
        with pytest.raises(ValueError, match="watchdog"):
            tele.set_limits(watchdog=bad)
    assert tele.limits.watchdog is True
    assert tele.set_limits(watchdog=False).watchdog is False
    tele.step(int(0.3 / tele.control_period))  # caught within 0.1 s when it is on
    assert tele.safe_stop is None
    assert tele.state.lyapunov > 0.0


def test_resume_leaves_the_stop_without_a_jump():
    tele = Teleoperator()
    wander(tele, 1.0)
    tele.stop()
    tele.step(600)
    assert tele.state.safe_stop == "stopped by the user"
    tele.resume()
    s = tele.state
    assert s.safe_stop is None
    assert np.linalg.norm(s.error[:3]) < 1e-6  # re-indexed onto the slave
    assert np.linalg.norm(s.hand_wrench[:3]) < 0.05  # the target is on the master: its damping only
    tele.step(500)
    assert tele.state.safe_stop is None


def test_the_defaults_never_trip_the_watchdog_in_a_minute_of_motion():
    tele = Teleoperator()
    tool = tele.state.slave.tool_position
    tele.add_wall(tool - [0, 0, 0.07], [0.5, 0.5, 0.1])
    worst = wander(tele, 60.0, seed=3)
    assert tele.safe_stop is None
    assert worst < 0.5 * tele._data.watchdog.threshold


def test_the_watchdog_trips_on_made_energy_and_not_on_drift():
    dog = Watchdog(threshold=0.02, relative=0.0, leak=0.02)
    assert not any(dog.check(0.01 * k, 1.0) for k in range(100))  # 10 mW: within the leak
    dog.rearm()
    assert not dog.check(0.0, 0.01)
    assert dog.check(0.03, 0.01)
    assert dog.check(float("nan"), 0.01)


@pytest.mark.parametrize("kind", ["environment", "artificial"])
def test_a_wall_placed_through_the_arm_ramps_its_force_in(kind):
    tele = Teleoperator()
    s = tele.state
    middle = (s.slave.elbow_position + s.slave.tool_position) / 2
    wall = tele.add_wall(middle, [0.3, 0.3, 0.3], kind=kind, covers="arm")  # swallows tool too
    s = tele.state
    assert s.contacts
    assert all(np.linalg.norm(c.force) < 1e-9 for c in s.contacts)
    forces = []
    for _ in range(int(2 * WALL_RAMP / tele.control_period) // 10):
        tele.step(10)
        s = tele.state
        assert np.all(np.isfinite(s.slave.q)) and np.all(np.isfinite(s.slave.applied_torque))
        assert np.all(np.abs(s.slave.applied_torque) <= np.array(tele.limits.torque_slave) + 1e-9)
        forces.append(sum(np.linalg.norm(c.force) for c in s.contacts if c.wall_id == wall))
    assert max(forces[:3]) < 0.2 * max(forces)  # it starts soft
    assert np.abs(tele.state.slave.qd).max() < 5.0


@pytest.mark.parametrize(
    "q_slave",
    [np.zeros(7), [0, 0, 0, 0, 0, 0, 0.5], [0.3, 0.5, 0, 1.0, 0, 0, 0]],  # straight, wrist aligned
)
def test_singular_poses_give_no_nan_and_no_runaway(q_slave):
    tele = Teleoperator()
    plant = tele.plant
    slave = plant.slave
    plant.data.qpos[slave.qpos_adr] = q_slave
    plant.data.qvel[:] = 0.0
    plant.forward()
    tele.stop("test")
    tele.resume()  # re-indexed onto the pose the arm is in
    for k in range(20):
        s = tele.state
        tele.set_hand_target(
            s.hand_target_position + 0.002 * np.array([1, -1, 1]) * (k % 3 - 1), s.hand_target_wxyz
        )
        tele.step(100)
        s = tele.state
        assert np.all(np.isfinite(s.slave.q)) and np.all(np.isfinite(s.error))
        assert np.abs(s.slave.qd).max() < 5.0


def test_switching_modes_does_not_trip_the_watchdog():
    """The null-space mode leaves the elbow's spring out of the check; switching back to
    eq 15 must not count that spring's energy as made."""
    tele = Teleoperator(redundancy="null_space")
    for k, mode in enumerate(["elbow", "null_space", "off", "elbow"] * 2):
        wander(tele, 2.0, seed=k)
        tele.set_hand_target(tele.state.hand_target_position, tele.state.hand_target_wxyz)
        s = tele.state
        assert s.safe_stop is None, (mode, s.safe_stop)
        tele.set_elbow_target(s.slave.elbow_position + [0, 0, 0.05])  # a loaded elbow spring
        tele.set_mode(redundancy=mode, orientation=("euler_parameters", "euler_angles")[k % 2])
        tele.step(50)
    assert tele.safe_stop is None
