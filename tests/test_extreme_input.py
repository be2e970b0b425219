"""Extreme but finite input: refused with a message, or run to a named safe stop; never a
silent freeze. The hand is a human's, bounded; MuJoCo's resets never pass unnoticed."""

from __future__ import annotations

import json

import numpy as np
import pytest

from teleop_core import Teleoperator
from teleop_core.law.gains import _RANGES, Gains
from teleop_core.record.scene_file import apply_scene, parse_scene, scene_to_json


@pytest.fixture(scope="module")
def tele():
    return Teleoperator()


@pytest.fixture
def fresh(tele):
    """The module's loop at its defaults, home, no walls."""
    tele.set_control_period(1e-3)
    tele.set_gains(**{name: getattr(Gains(), name) for name in Gains.field_names()})
    for wall_id in list(tele.walls):
        tele.remove_wall(wall_id)
    tele.reset()
    return tele


def advances(tele, seconds: float) -> None:
    """Step and check that time really advanced and nothing went NaN."""
    start, n = tele.state.time, max(1, round(seconds / tele.control_period))
    tele.step(n)
    s = tele.state
    assert s.time == pytest.approx(start + n * tele.control_period, abs=1e-9)
    assert np.all(np.isfinite(s.master.q)) and np.all(np.isfinite(s.slave.q))


def recovers(tele) -> None:
    """``resume()`` and then ``reset()`` each bring the loop back to running, once the
    settings are back at the defaults (as the stop's message asks)."""
    tele.resume()
    assert tele.state.safe_stop is None
    advances(tele, 0.05)
    tele.set_gains(**{name: getattr(Gains(), name) for name in Gains.field_names()})
    tele.set_control_period(1e-3)
    for wall_id in list(tele.walls):
        tele.remove_wall(wall_id)
    tele.reset()
    advances(tele, 0.2)
    assert tele.state.safe_stop is None


@pytest.mark.parametrize("offset", [1.0, 10.0, 1e6])  # m, from the home target along x
def test_a_far_hand_target_is_refused_or_held_at_a_humans_force(fresh, offset):
    tele = fresh
    s = tele.state
    target = s.hand_target_position + [offset, 0.0, 0.0]
    if offset > 2.0:  # beyond the master's working volume: refused, nothing changed
        with pytest.raises(ValueError, match="position must lie in the master's working volume"):
            tele.set_hand_target(target, s.hand_target_wxyz)
        np.testing.assert_array_equal(tele.state.hand_target_position, s.hand_target_position)
        advances(tele, 0.1)
        return
    tele.set_hand_target(target, s.hand_target_wxyz)
    peak = tele.limits.hand_force
    worst = 0.0
    for _ in range(20):
        advances(tele, 0.1)
        worst = max(worst, float(np.linalg.norm(tele.state.hand_wrench[:3])))
    assert "hand force" in tele.state.limits_active
    assert peak * 0.99 < worst <= peak * (1 + 1e-9)  # N: pulled as hard as a person can, no more
    assert np.abs(tele.state.master.qd).max() < 10.0  # rad/s (177 rad/s at 100 m before)
    recovers(tele)


def test_the_hand_force_limit_is_one_of_the_limits(fresh):
    tele = fresh
    s = tele.state
    tele.set_limits(hand_force=40.0)
    try:
        tele.set_hand_target(s.hand_target_position + [0.0, 0.0, 0.5], s.hand_target_wxyz)
        advances(tele, 1.0)
        assert np.linalg.norm(tele.state.hand_wrench[:3]) <= 40.0 * (1 + 1e-9)
        assert tele.state.safe_stop is None  # the held hand is still passive
    finally:
        tele.set_limits(hand_force=150.0)
    with pytest.raises(ValueError, match="hand_force must be in"):
        tele.set_limits(hand_force=-1.0)


def every_gain_at_its_maximum(tele):
    tele.set_gains(**{k: (v[1],) * 3 if k == "K_pselb" else v[1] for k, v in _RANGES.items()})
    s = tele.state
    tele.set_hand_target(s.hand_target_position + [0.05, 0.0, 0.0], s.hand_target_wxyz)


def the_stiffest_wall_at_20_ms(tele):
    tele.set_control_period(0.02)
    s = tele.state
    tele.add_wall(
        s.slave.tool_position - [0, 0, 0.07], size=[0.4, 0.4, 0.1], stiffness=1e6, damping=0.0
    )
    tele.set_hand_target(s.hand_target_position - [0, 0, 0.06], s.hand_target_wxyz)


def a_plant_that_blows_up(tele):
    """A state MuJoCo finds unstable (its own check resets the data), written straight into
    the plant, as a numerical blow-up would leave it."""
    tele.plant.data.qvel[0] = 1e20


@pytest.mark.parametrize(
    "make, cause",
    [
        (every_gain_at_its_maximum, "limit watchdog"),
        (the_stiffest_wall_at_20_ms, "energy watchdog"),
        (a_plant_that_blows_up, "MuJoCo: NaN, Inf or huge value in QVEL"),
    ],
)
def test_an_extreme_setting_ends_in_a_named_safe_stop_and_time_keeps_going(fresh, make, cause):
    tele = fresh
    make(tele)
    for _ in range(30):
        advances(tele, 0.1)  # time advances by the full 0.1 s every time
    stop = tele.state.safe_stop
    assert stop is not None and cause in stop, stop
    recovers(tele)


def test_mujoco_never_resets_the_plant_silently(fresh):
    tele = fresh
    advances(tele, 0.2)
    before = tele.state
    tele.plant.data.qvel[3] = np.nan
    tele.step(1)
    s = tele.state
    assert s.time == pytest.approx(before.time + tele.control_period)  # not back to 0
    assert "MuJoCo" in s.safe_stop and "reset its data" in s.safe_stop
    np.testing.assert_allclose(s.master.q, before.master.q, atol=1e-12)  # back where it was
    np.testing.assert_array_equal(s.master.qd, 0.0)
    recovers(tele)


def test_a_wall_outside_the_slaves_working_volume_is_refused(fresh):
    tele = fresh
    with pytest.raises(ValueError, match="wall center must lie in the slave's working volume"):
        tele.add_wall([1000.0, 0.0, 0.0], size=[0.1, 0.1, 0.1])
    wall = tele.add_wall(tele.state.slave.tool_position - [0, 0, 0.2], size=[0.1, 0.1, 0.1])
    with pytest.raises(ValueError, match="working volume"):
        tele.set_wall(wall, center=[0.0, 0.0, 50.0])
    assert tele.walls[wall].center[2] < 1.0 and list(tele.walls) == [wall]
    with pytest.raises(ValueError, match="working volume"):
        tele.add_plane([0.0, 1e6, 0.0], [0.0, 0.0, 1.0])


@pytest.mark.parametrize("wxyz", [[1e200, 0, 0, 0], [0, 1e-200, 0, 0], [1e308, 1e308, 0, 0]])
def test_an_overflowing_quaternion_is_normalised_without_overflow(fresh, wxyz):
    tele = fresh
    s = tele.state
    tele.set_hand_target(s.hand_target_position, wxyz)
    q = tele.state.hand_target_wxyz
    assert np.linalg.norm(q) == pytest.approx(1.0) and np.all(np.isfinite(q))
    tele.set_gains(K_vs=90.0)  # this halted the loop when the target was stored as zeros
    advances(tele, 0.1)
    assert tele.state.safe_stop is None


def test_a_zero_quaternion_is_refused_before_anything_is_stored(fresh):
    tele = fresh
    s = tele.state
    with pytest.raises(ValueError, match="wxyz must have nonzero norm"):
        tele.set_hand_target(s.hand_target_position + [0.01, 0, 0], [0, 0, 0, 0])
    np.testing.assert_array_equal(tele.state.hand_target_position, s.hand_target_position)
    assert tele.state.energy_in == s.energy_in


def test_a_scene_is_applied_all_or_nothing(fresh, monkeypatch):
    tele = fresh
    tele.add_wall(tele.state.slave.tool_position - [0, 0, 0.07], size=[0.4, 0.4, 0.1])
    before = scene_to_json(tele)
    scene = json.loads(before)
    scene["gains"]["K_ps"] = 3000.0
    scene["walls"] += [
        dict(scene["walls"][0], center=[0.5, 1.5, 0.2]),
        dict(scene["walls"][0], wxyz=[1e200, 0, 0, 0]),
    ]

    # A wall the loop refuses: caught before anything changes.
    far = dict(scene, walls=scene["walls"] + [dict(scene["walls"][0], center=[99.0, 0, 0])])
    with pytest.raises(ValueError, match=r"walls\[3\]: wall center must lie"):
        apply_scene(tele, parse_scene(json.dumps(far)))
    assert scene_to_json(tele) == before

    # A command that fails half-way (after the gains and the walls were removed): undone.
    calls = []
    add_wall = tele.add_wall

    def failing(*args, **kwargs):
        calls.append(args)
        if len(calls) == 2:
            raise ValueError("injected failure")
        return add_wall(*args, **kwargs)

    monkeypatch.setattr(tele, "add_wall", failing)
    with pytest.raises(ValueError, match="injected failure"):
        apply_scene(tele, parse_scene(json.dumps(scene)))
    monkeypatch.undo()
    assert json.loads(scene_to_json(tele)) == json.loads(before)

    # The same scene applies whole once nothing fails; the huge wxyz is normalised.
    apply_scene(tele, parse_scene(json.dumps(scene)))
    assert tele.gains.K_ps == 3000.0 and len(tele.walls) == 3
    advances(tele, 0.1)
