"""The ``Teleoperator`` API: commands, snapshots, walls, timing, bad input, threads."""

from __future__ import annotations

import threading

import numpy as np
import pytest

from teleop_core import Teleoperator
from teleop_core.loop.teleoperator import WALL_RAMP


@pytest.fixture
def tele():
    return Teleoperator()


def test_defaults_start_at_rest_with_the_poses_aligned(tele):
    s = tele.state
    assert s.time == 0.0
    np.testing.assert_allclose(s.error, 0.0, atol=1e-12)
    np.testing.assert_allclose(s.mapped_master_position, s.slave.tool_position, atol=1e-12)
    np.testing.assert_allclose(s.hand_target_position, s.master.tool_position, atol=1e-12)
    assert s.lyapunov == pytest.approx(0.0, abs=1e-12)
    assert tele.control_period == 1e-3 and tele.force_ratio == pytest.approx(1.0)
    assert s.master.q.shape == (6,) and s.slave.q.shape == (7,)
    assert s.slave.elbow_position.shape == (3,) and s.master.elbow_position is None


def test_step_advances_time_by_whole_ticks(tele):
    tele.step(25)
    assert tele.state.time == pytest.approx(25 * tele.control_period)
    tele.set_control_period(4e-3)
    assert tele.substeps == 8  # physics step at most 0.5 ms
    tele.step(5)
    assert tele.state.time == pytest.approx(0.025 + 0.020)
    tele.set_control_period(2e-3, substeps=1)
    assert tele.plant.model.opt.timestep == pytest.approx(2e-3)


def test_torques_are_held_between_ticks(tele):
    """Zero-order hold: a tick applies the torque computed at its start, for all its substeps."""
    tele.set_control_period(5e-3, substeps=5)
    s = tele.state
    tele.set_hand_target(s.hand_target_position + [0.02, 0, 0], s.hand_target_wxyz)
    tele.step(3)
    start = tele.state  # the control law at the start of the next tick
    tele.step(1)
    data, plant = tele.plant.data, tele.plant
    for arm, torque in ((plant.master, start.master.torque), (plant.slave, start.slave.torque)):
        ids = arm.actuator_ids[arm.actuated]
        lo, hi = plant.model.actuator_ctrlrange[ids].T
        np.testing.assert_allclose(
            np.clip(data.ctrl[ids], lo, hi), np.clip(torque[arm.actuated], lo, hi)
        )
    assert tele.state.time == pytest.approx(start.time + 5e-3)
    assert not np.allclose(tele.state.master.torque, start.master.torque)


def test_state_is_an_immutable_copy(tele):
    s = tele.state
    q = s.slave.q.copy()
    with pytest.raises(ValueError):
        s.slave.q[0] = 1.0
    with pytest.raises(AttributeError):
        s.time = 5.0
    s2 = tele.state
    tele.set_hand_target(s.hand_target_position + [0.03, 0, 0], s.hand_target_wxyz)
    tele.step(200)
    np.testing.assert_array_equal(s.slave.q, q)
    assert s2.time == 0.0 and tele.state.time > 0


def test_the_slave_follows_the_hand(tele):
    s = tele.state
    tele.set_hand_target(s.hand_target_position + [0.0, 0.04, 0.0], s.hand_target_wxyz)
    tele.step(3000)
    moved = tele.state.slave.tool_position - s.slave.tool_position
    assert moved[1] == pytest.approx(2.0 * 0.04, abs=0.01)  # position scale s = 2


def test_walls_report_contacts_and_can_be_removed(tele):
    tool = tele.state.slave.tool_position
    wall = tele.add_wall(tool + [0, 0, -0.045], [0.3, 0.3, 0.1], stiffness=4000, damping=0)
    s = tele.state
    assert [c.wall_id for c in s.contacts] == [wall]
    c = s.contacts[0]
    wall_id, point, force = c
    assert (wall_id, point is c.point, force is c.force) == (wall, True, True)
    assert s.contact_depths[0] == pytest.approx(0.005, abs=1e-6)
    np.testing.assert_allclose(c.point, tool, atol=1e-6)  # the tool's tip is the tool point
    # Placed 5 mm into the tool, the wall ramps its stiffness in from zero (eq 28 times it).
    np.testing.assert_allclose(c.force, [0, 0, 0], atol=1e-9)
    tele.step(int(0.5 * WALL_RAMP / tele.control_period))
    s = tele.state
    ramp = s.time / WALL_RAMP
    assert ramp == pytest.approx(0.5)
    np.testing.assert_allclose(
        s.contacts[0].force, [0, 0, ramp * 4000 * s.contact_depths[0]], atol=1e-6
    )
    assert tele.walls[wall].stiffness == 4000
    tele.remove_wall(wall)
    assert tele.state.contacts == () and tele.walls == {}


def test_links_touch_walls_too(tele):
    """A wall through the forearm, far from the tool, pushes on the forearm."""
    elbow = tele.state.slave.elbow_position
    tool = tele.state.slave.tool_position
    middle = (elbow + tool) / 2
    tele.add_wall(middle + [0, 0, 0.05], [0.05, 0.6, 0.05])
    s = tele.state
    assert s.contacts and all(d > 0 for d in s.contact_depths)
    assert np.linalg.norm(s.contacts[0].point - tool) > 0.1
    assert s.contact_geoms[0] != s.contact_geoms[-1] or len(s.contacts) == 1


def test_reset_keeps_walls_and_gains(tele):
    tele.set_gains(alpha=1.0)
    wall = tele.add_wall([0.5, 1.5, 0.3], [0.1, 0.1, 0.1])
    s = tele.state
    tele.set_hand_target(s.hand_target_position + [0.02, 0, 0], s.hand_target_wxyz)
    tele.step(500)
    tele.reset()
    r = tele.state
    assert r.time == 0.0 and r.energy_in == 0.0
    np.testing.assert_allclose(r.slave.q, s.slave.q)
    assert wall in tele.walls and tele.gains.alpha == 1.0


def test_set_gains_accepts_alpha_and_changes_the_force_ratio(tele):
    g = tele.set_gains(alpha=2.0, K_ps=3000.0)
    assert g.alpha == 2.0 and tele.gains.K_pm == 6000.0
    assert tele.force_ratio == pytest.approx(4.0)


def test_energy_put_in_counts_every_jump_of_L(tele):
    """Moving the target, changing gains and adding walls put energy in; L stays within it."""
    s = tele.state
    tele.set_hand_target(s.hand_target_position + [0.02, 0, 0], s.hand_target_wxyz)
    tele.step(100)
    tele.set_gains(K_phand=800.0)
    tele.add_wall(tele.state.slave.tool_position + [0, 0, -0.04], [0.2, 0.2, 0.1])
    for _ in range(10):
        tele.step(50)
        s = tele.state
        assert s.lyapunov <= s.energy_in + 1e-9


def snapshot(tele):
    s = tele.state
    return (
        s.time,
        s.slave.q.copy(),
        s.master.q.copy(),
        s.hand_target_position.copy(),
        tele.gains,
        dict(tele.walls),
        tele.control_period,
    )


BAD = [
    ("set_hand_target", ([np.nan, 0, 0], [1, 0, 0, 0]), "position"),
    ("set_hand_target", ([0, 0], [1, 0, 0, 0]), "position"),
    ("set_hand_target", ([0, 0, 0], [0, 0, 0, 0]), "wxyz"),
    ("set_hand_target", ([0, 0, 0], [1, 0, 0]), "wxyz"),
    ("set_hand_target", ("abc", [1, 0, 0, 0]), "position"),
    ("set_gains", {"K_ps": -1.0}, "K_ps"),
    ("set_gains", {"alpha": 0.0}, "alpha"),
    ("set_gains", {"alpha": np.inf}, "alpha"),
    ("set_gains", {"K_vs": np.nan}, "K_vs"),
    ("set_gains", {"K_pselb": (0, 0, -5)}, "K_pselb"),
    ("set_gains", {"K_pselb": 5.0}, "K_pselb"),
    ("set_gains", {"stiffness": 5.0}, "unknown gain"),
    ("set_gains", {"K_ps": "high"}, "K_ps"),
    ("add_wall", ([0, 0, 0], [0, 1, 1]), "size"),
    ("add_wall", ([0, 0, 0], [1, 1, 5000]), "size"),
    ("add_wall", ([0, np.nan, 0], [1, 1, 1]), "center"),
    ("add_wall", ([0, 0, 0], [1, 1, 1], [0, 0, 0, 0]), "wxyz"),
    ("add_wall", ([0, 0, 0], [1, 1, 1], [1, 0, 0, 0], -10.0), "stiffness"),
    ("remove_wall", (12345,), "no wall"),
    ("step", (-1,), "n must be"),
    ("step", (1.5,), "n must be"),
    ("set_control_period", (0.1,), "control_period"),
    ("set_control_period", (0.0,), "control_period"),
    ("set_control_period", (np.nan,), "control_period"),
    ("set_control_period", (1e-3, 0), "substeps"),
]


@pytest.mark.parametrize(("method", "args", "message"), BAD)
def test_bad_input_is_refused_and_changes_nothing(tele, method, args, message):
    s = tele.state
    tele.set_hand_target(s.hand_target_position + [0.01, 0, 0], s.hand_target_wxyz)
    tele.step(10)
    before = snapshot(tele)
    call = getattr(tele, method)
    with pytest.raises(ValueError, match=message):
        call(**args) if isinstance(args, dict) else call(*args)
    after = snapshot(tele)
    assert after[0] == before[0] and after[4:] == before[4:]
    for a, b in zip(before[1:4], after[1:4]):
        np.testing.assert_array_equal(a, b)
    tele.step(10)  # and it still runs
    assert np.all(np.isfinite(tele.state.slave.q))


@pytest.mark.parametrize(
    ("kwargs", "message"),
    [
        ({"control_period": 25e-3}, "control_period"),
        ({"gains": {"K_ps": 1}}, "gains"),
        ({"actuate_wrist_roll": "yes"}, "actuate_wrist_roll"),
        ({"scale": -2.0}, "scale"),
    ],
)
def test_bad_options_are_refused(kwargs, message):
    with pytest.raises(ValueError, match=message):
        Teleoperator(**kwargs)


def test_commands_from_another_thread_while_stepping(tele):
    errors = []
    p0 = tele.state.hand_target_position.copy()
    q0 = tele.state.hand_target_wxyz

    def command():
        try:
            for k in range(200):
                tele.set_hand_target(p0 + [0.0, 0.02 * np.sin(k / 20), 0.0], q0)
                if k % 50 == 0:
                    wall = tele.add_wall(p0 + [5, 0, 0], [0.1, 0.1, 0.1])
                    tele.remove_wall(wall)
                _ = tele.state
        except Exception as err:  # noqa: BLE001 - the test reports any failure
            errors.append(err)

    worker = threading.Thread(target=command)
    worker.start()
    tele.step(1000)
    worker.join()
    assert errors == []
    s = tele.state
    assert np.all(np.isfinite(s.slave.q)) and s.time == pytest.approx(1.0)
    assert s.lyapunov <= s.energy_in + 1e-9


def test_the_loop_takes_its_arms_sizes_from_the_model(tmp_path):
    """A 5-joint master (the Kraft without its wrist roll): every size comes from the model,
    the loop runs it, and the slave follows its hand as before."""
    import shutil

    from teleop_core import assets

    folder = tmp_path / "assets"
    shutil.copytree(assets.path("scene.xml").parent, folder, ignore=shutil.ignore_patterns("*.py"))
    kraft = (folder / "kraft.xml").read_text()
    roll = '<joint name="wrist_roll" range="-2.88 2.88" armature="0.02" damping="0.02"/>'
    assert roll in kraft
    home = 'qpos="0 0.7854 -0.7854 0 0 0"'
    kraft = kraft.replace(roll, "").replace(home, 'qpos="0 0.7854 -0.7854 0 0"')
    (folder / "kraft.xml").write_text(kraft)
    scene = (folder / "scene.xml").read_text()
    assert 'data="4 4 4 6 6 6"' in scene and 'qpos="0 0.7854 -0.7854 0 0 0 -0.57' in scene
    scene = scene.replace('data="4 4 4 6 6 6"', 'data="4 4 4 6 6"')
    scene = scene.replace('qpos="0 0.7854 -0.7854 0 0 0 -0.57', 'qpos="0 0.7854 -0.7854 0 0 -0.57')
    (folder / "scene.xml").write_text(scene)
    tele = Teleoperator(scene=folder / "scene.xml")
    s = tele.state
    assert s.master.q.shape == s.master.applied_torque.shape == (5,)
    assert s.slave.q.shape == (7,) and len(tele.limits.torque_master) == 5
    with pytest.raises(ValueError, match="must be 5 numbers"):
        tele.set_limits(torque_master=[1.0] * 6, velocity_master=[1.0] * 6)
    start = s.slave.tool_position
    tele.set_hand_target(s.hand_target_position + [0.02, 0.0, 0.0], s.hand_target_wxyz)
    tele.step(2000)
    s = tele.state
    assert s.safe_stop is None
    assert np.linalg.norm(s.error[:3]) < 5e-3  # the slave on the mapped master, to mm
    assert s.slave.tool_position[0] - start[0] > 0.02  # it followed (scale 2: about 4 cm)
