"""Gain selection (teleop_core.studies.stability) against a bisection of its own.

The oracle here is written from the public ``Teleoperator`` API alone: nudge the hand
1 cm with the watchdog off, and call a run stable when L stays under twice the energy
it was given and each arm's joint speed dies down (its late peak below 0.9 of the
peak before it, or under 1 mrad/s). It shares no code with the module's classifier.
Runs are 2 s, the module's default window at these periods: the master's ringing at
5 and 8 ms takes over a second to show through the settling of the nudge.
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from teleop_core import Gains, Teleoperator
from teleop_core.studies.stability import (
    DECAYING,
    DIVERGED,
    DIVERGENT,
    LIMIT_CYCLE,
    classify_run,
    energy_gain,
    max_stable_stiffness,
    passivity_bound,
    stability_map,
)

pytestmark = pytest.mark.slow  # long runs: CI runs them once, not against the wheel

SECONDS = 2.0


def stiff(K: float) -> Gains:
    g = Gains()
    return Gains(K_ps=K, K_ps_rot=g.K_ps_rot * K / g.K_ps)


def oracle_stable(K: float, T: float, seconds: float = SECONDS) -> bool:
    tele = Teleoperator(gains=stiff(K), control_period=T)
    tele.set_limits(watchdog=False)
    s = tele.state
    tele.set_hand_target(s.hand_target_position + [0.01, 0, 0], s.hand_target_wxyz)
    budget = s.lyapunov + tele.state.energy_in
    every = max(1, int(round(2e-3 / T)))  # look every 2 ms or every tick
    n = int(round(seconds / T / every))
    speed = np.zeros((n, 2))
    for i in range(n):
        tele.step(every)
        s = tele.state
        if s.safe_stop or not math.isfinite(s.lyapunov) or s.lyapunov > 2.0 * budget:
            return False
        speed[i] = np.linalg.norm(s.master.qd), np.linalg.norm(s.slave.qd)
    third = n // 3
    before, late = speed[third : 2 * third].max(axis=0), speed[2 * third :].max(axis=0)
    return bool(np.all((late < 0.9 * before) | (late < 1e-3)))


def oracle_boundary(T: float, lo: float = 100.0, hi: float = 1e6, rtol: float = 0.1) -> float:
    """The stiffest stable K_ps at T by bisection, 0 if not even ``lo`` is stable."""
    if not oracle_stable(lo, T):
        return 0.0
    while hi / lo > 1 + rtol:
        mid = math.sqrt(lo * hi)
        lo, hi = (mid, hi) if oracle_stable(mid, T) else (lo, mid)
    return math.sqrt(lo * hi)


@pytest.fixture(scope="module")
def estimates():
    return {T: max_stable_stiffness(T, seconds=SECONDS, rtol=0.1) for T in (1e-3, 3e-3, 5e-3, 8e-3)}


@pytest.mark.parametrize("T", [1e-3, 3e-3, 5e-3, 8e-3])
def test_max_stable_stiffness_agrees_with_an_independent_bisection(estimates, T):
    """Within 15%; where nothing is stable (below the softest K tried, 100 N/m) both say 0."""
    estimate, oracle = estimates[T], oracle_boundary(T)
    if oracle == 0.0:
        assert estimate.stable == 0.0 and estimate.reason, (T, estimate)
    else:
        assert estimate.confirmed == pytest.approx(oracle, rel=0.15), (T, estimate, oracle)


def test_the_boundary_separates_decaying_runs_from_the_others(estimates):
    for T in (1e-3, 3e-3):
        estimate = estimates[T]
        assert estimate.bound > 0 and estimate.stable > 0
        below = classify_run(stiff(0.85 * estimate.confirmed), T, SECONDS)
        above = classify_run(stiff(1.2 * estimate.confirmed), T, SECONDS)
        assert below.kind == DECAYING and above.kind != DECAYING, (T, estimate, below, above)


def test_nothing_stable_is_zero_with_a_reason_not_an_error():
    estimate = max_stable_stiffness(0.010, seconds=SECONDS)
    assert estimate.stable == 0.0 and estimate.confirmed == 0.0
    assert "nothing is stable" in estimate.reason
    with pytest.raises(ValueError, match="control_period"):
        max_stable_stiffness(0.05)


@pytest.mark.parametrize("T", [0.5e-3, 1e-3, 2e-3, 3e-3, 4e-3])
def test_the_passivity_bound_is_stable_in_simulation(T):
    """The bound never calls an unstable gain stable: a run at the bound decays."""
    bound = passivity_bound(T)
    assert bound > 0
    assert classify_run(stiff(bound), T, SECONDS).kind == DECAYING, (T, bound)


def test_the_passivity_bound_is_zero_where_the_damping_alone_rings():
    # the loop rings at every K_ps from 5 ms on (the master's wrist under its damping)
    for T in (5e-3, 6e-3, 8e-3, 10e-3, 20e-3):
        assert passivity_bound(T) == 0.0, T
    assert classify_run(stiff(100.0), 5e-3, SECONDS).kind == LIMIT_CYCLE
    # the bound shrinks about as 1/T
    assert passivity_bound(2e-3) == pytest.approx(passivity_bound(1e-3) / 2, rel=0.05)


def test_a_diverging_run_reads_as_divergent_not_capped_by_the_watchdog():
    run = classify_run(stiff(60e3), 4e-3, SECONDS)
    assert run.kind == DIVERGENT and run.why
    assert energy_gain(stiff(60e3), 4e-3, SECONDS) > DIVERGED


def test_the_map_shows_all_three_classes():
    m = stability_map([2500.0, 60e3], [4e-3, 8e-3], seconds=SECONDS)
    assert m.kind.shape == m.gain.shape == m.decay.shape == (2, 2)
    assert m.kind[0, 0] == DECAYING  # defaults at 4 ms
    assert m.kind[0, 1] == DIVERGENT  # 60 kN/m at 4 ms
    assert m.kind[1, 0] == LIMIT_CYCLE  # defaults at 8 ms: bounded, never decays
    assert np.array_equal(m.stable, m.kind == DECAYING)
