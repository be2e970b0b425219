"""The energy watchdog at the defaults: ordinary hand motion, passive wrist roll, 1 ms.

Issue 11: with the Kraft's wrist roll passive (the default), the watchdog's port work
left out the law's torque on that joint, while the coupling spring's energy, counted as
stored, still moved with it; 20 s of ordinary motion read as 31 mJ made and tripped it.
"""

from __future__ import annotations

import numpy as np
import pytest

from teleop_core import Teleoperator
from teleop_core.kernel.safety import Watchdog

pytestmark = pytest.mark.slow  # long runs: CI runs them once, not against the wheel

AMPLITUDE = np.array([0.04] * 3 + [np.radians(15.0)] * 3)  # m, rad: each axis of the hand


def _quat_of_rotation_vector(v: np.ndarray) -> np.ndarray:
    angle = float(np.linalg.norm(v))
    if angle < 1e-12:
        return np.array([1.0, 0.0, 0.0, 0.0])
    return np.concatenate(([np.cos(angle / 2)], np.sin(angle / 2) * v / angle))


def _quat_mul(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    w1, x1, y1, z1 = a
    w2, x2, y2, z2 = b
    return np.array(
        [
            w1 * w2 - x1 * x2 - y1 * y2 - z1 * z2,
            w1 * x2 + x1 * w2 + y1 * z2 - z1 * y2,
            w1 * y2 - x1 * z2 + y1 * w2 + z1 * x2,
            w1 * z2 + x1 * y2 - y1 * x2 + z1 * w2,
        ]
    )


def random_hand_motion(tele: Teleoperator, seconds: float, seed: int) -> tuple[float, float]:
    """Move the hand target smoothly about its start, within +-4 cm and +-15 deg on each
    axis (three sines per axis, 0.1-0.8 Hz, seeded, faded in over the first second so
    that nothing jumps); the worst watchdog excess (J) and the fraction of the time (looked
    at every 0.1 s) the slave touched a wall."""
    rng = np.random.default_rng(seed)
    freq = rng.uniform(0.1, 0.8, (6, 3))
    phase = rng.uniform(0.0, 2 * np.pi, (6, 3))
    weight = rng.uniform(0.5, 1.0, (6, 3))
    weight /= weight.sum(axis=1, keepdims=True)  # the sines sum to at most the amplitude
    s = tele.state
    p0, q0 = s.hand_target_position.copy(), s.hand_target_wxyz.copy()
    T, worst, looks, touching = tele.control_period, 0.0, 0, 0
    every = max(1, round(0.01 / T))  # a new target every 10 ms, as a GUI sends them
    for k in range(round(seconds / T)):
        if k % every == 0:
            t = k * T
            fade = 0.5 - 0.5 * np.cos(np.pi * min(t, 1.0))
            u = fade * AMPLITUDE * np.sum(weight * np.sin(2 * np.pi * freq * t + phase), axis=1)
            tele.set_hand_target(p0 + u[:3], _quat_mul(_quat_of_rotation_vector(u[3:]), q0))
        tele.step()
        worst = max(worst, tele._data.watchdog.excess)
        if k % round(0.1 / T) == 0:
            looks, touching = looks + 1, touching + bool(tele.state.contacts)
        if tele.safe_stop:
            break
    return worst, touching / looks


@pytest.mark.parametrize("table", [False, True], ids=["free", "table"])
@pytest.mark.parametrize("seed", range(8))
def test_ordinary_motion_at_the_defaults_never_trips_the_watchdog(seed, table):
    tele = Teleoperator()  # passive wrist roll, T = 1 ms
    if table:  # a table under the slave's tool, the README's example
        s = tele.state
        tele.add_wall(
            s.slave.tool_position - [0, 0, 0.07],
            size=[0.4, 0.4, 0.1],
            stiffness=5000.0,
            damping=200.0,
        )
    worst, touching = random_hand_motion(tele, 30.0, seed)
    print(
        f"seed {seed}, table {table}: worst excess {worst * 1e3:.4f} mJ, "
        f"in contact {100 * touching:.0f}% of the time"
    )
    assert tele.safe_stop is None, tele.safe_stop
    assert worst < 0.25 * tele._data.watchdog.threshold
    assert touching > 0.0 if table else touching == 0.0


def test_with_the_passive_roll_the_law_keeps_its_energy_balance():
    """The observed energy X of a passive law never rises; with no leak and no slack, a
    watchdog sees only integration noise. Before the fix, X rose 84 mJ above its minimum
    in this run, while the free roll wound the coupling spring (the real watchdog
    tripped at 10.76 s)."""
    tele = Teleoperator()
    tele._data.watchdog = Watchdog(threshold=1e9, relative=0.0, leak=0.0)  # X above its minimum
    worst, _ = random_hand_motion(tele, 11.0, seed=0)
    assert tele.safe_stop is None
    assert worst < 1e-4  # J
