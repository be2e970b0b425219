"""The channel's passivity schemes: wave variables (``teleop_core.channel.wave``) and the time-
domain passivity approach (``teleop_core.channel.tdpa``).

First each scheme's equations on their own (the wave's power identities, the solved
loop of the slave's port, the passivity controller's cut), then the loop pressing on a
table across 200 and 500 ms: passive, never stopped, and back together after the lift,
where the paper's coupling is stopped by the energy watchdog.
"""

from __future__ import annotations

import math

import numpy as np
import pytest
from test_channel import _pressing  # the hand pressing the slave onto a table

from teleop_core.channel.tdpa import cut, shift
from teleop_core.channel.wave import master_wave, returned_wave, slave_velocity
from teleop_core.law.controller import EULER_PARAMETERS, slave_coupling
from teleop_core.math.euler_parameters import rotation_between_unchecked, turned_unchecked

RNG = np.random.default_rng(14)


def _unit(q):
    q = np.asarray(q, dtype=float)
    return q / np.linalg.norm(q)


def test_each_ports_power_is_its_waves_energy_each_tick():
    """``F_m . xd_m = (u_m^2 - v_m^2) / 2`` and ``F_s . xd_sd = (u_s^2 - v_s^2) / 2`` (per
    row, summed), the identities that make the wave channel passive."""
    b = (80.0, 5.0)
    for _ in range(20):
        twist, v_m = RNG.normal(size=6), RNG.normal(size=6)
        u_m, felt = np.empty(6), np.empty(6)
        power = master_wave(twist, v_m, b, u_m, felt)
        assert power == pytest.approx(0.5 * float(u_m @ u_m - v_m @ v_m), rel=1e-12)
        assert power == pytest.approx(float(-felt @ twist), rel=1e-12)
        u_s, on_command, xd = RNG.normal(size=6), RNG.normal(size=6), RNG.normal(size=6)
        v_s = np.empty(6)
        taken = returned_wave(u_s, on_command, xd, b, v_s)
        r = np.repeat(np.sqrt(np.array(b)), 3)
        # with xd consistent with the wave: xd = (sqrt(2b) u_s - F_s) / b, F_s = -on_command
        xd = (math.sqrt(2.0) * r * u_s + on_command) / r**2
        taken = returned_wave(u_s, on_command, xd, b, v_s)
        assert taken == pytest.approx(0.5 * float(u_s @ u_s - v_s @ v_s), rel=1e-9)


@pytest.mark.parametrize("seed", range(5))
def test_the_slave_port_solves_the_couplings_loop(seed):
    """``slave_velocity``'s twist, put into the coupling, gives back the force that
    made it: ``b xd_sd = sqrt(2b) u_s - F_s`` on every row, to 1e-9."""
    rng = np.random.default_rng(seed)
    b = (80.0, 5.0)
    K_p = np.array([2500.0] * 3 + [200.0] * 3)
    K_v = np.array([80.0] * 3 + [5.0] * 3)
    n = 7
    J, qd = rng.normal(size=(6, n)), rng.normal(size=n)
    x_s, x_sd = rng.normal(size=3) * 0.1, rng.normal(size=3) * 0.1
    q_s = _unit(rng.normal(size=4))
    q_sd = _unit(q_s + 0.3 * rng.normal(size=4))
    u_s = rng.normal(size=6)
    xd = slave_velocity(
        u_s, x_sd, q_sd, x_s, q_s, J @ qd, K_p, K_v, EULER_PARAMETERS, b, np.empty(6)
    )
    *_, on_command = slave_coupling(
        x_sd, q_sd, xd[:3], xd[3:], x_s, q_s, J, qd, K_p, K_v, EULER_PARAMETERS
    )
    bb = np.repeat(b, 3)
    np.testing.assert_allclose(bb * xd, np.sqrt(2.0 * bb) * u_s + on_command, atol=1e-9)


def test_the_passivity_controller_takes_out_just_the_excess():
    """A tick that would take the observer below zero is cut to leave it at zero, and
    the controller says it dissipated the difference; one within the budget is left."""
    for _ in range(20):
        n = 6
        J, qd, tau = RNG.normal(size=(6, n)), RNG.normal(size=n), RNG.normal(size=n) * 5.0
        twist = J @ qd
        P, T = float(tau @ qd), 1e-3
        if P <= 0.0:
            tau = -tau
            P = -P
        W = 0.3 * P * T  # the budget: less than the tick wants
        cut_tau = tau.copy()
        mu, out, into, dissipated = cut(cut_tau, qd, twist, W, T, J)
        assert mu > 0.0 and out == pytest.approx(W, rel=1e-9) and into == 0.0
        assert dissipated == pytest.approx(P * T - W, rel=1e-9)
        np.testing.assert_allclose(cut_tau, tau - mu * J.T @ twist, rtol=1e-12)
        kept = tau.copy()
        mu, out, into, dissipated = cut(kept, qd, twist, 2.0 * P * T, T, J)
        assert mu == 0.0 and dissipated == 0.0 and out == pytest.approx(P * T)
        np.testing.assert_array_equal(kept, tau)


def test_the_cut_is_kept_in_the_desired_pose():
    """``shift`` moves the desired pose so that the spring's wrench on the arm changes by
    ``-mu twist``: exactly in position; in orientation to first order in the step and
    in the orientation error (W changes with the pose too), here 5 mrad."""
    K_p = np.array([2500.0] * 3 + [200.0] * 3)
    K_v = np.zeros(6)
    J, qd = np.eye(6), np.zeros(6)
    x_arm = np.array([0.1, 0.0, 0.2])
    q_arm = _unit([1.0, 0.1, -0.2, 0.05])
    x_ref, q_ref = x_arm + [0.01, -0.02, 0.005], _unit(q_arm + [0.0, 0.002, 0.001, -0.0015])

    def wrench(x, q):  # on the arm: -tau with J = I is the wrench the coupling pulls with
        return slave_coupling(
            x, q, np.zeros(3), np.zeros(3), x_arm, q_arm, J, qd, K_p, K_v, EULER_PARAMETERS
        )[3].copy()

    twist = np.array([0.02, -0.01, 0.03, 0.2, -0.1, 0.15])
    mu = 1e-3
    step = shift(q_ref, q_arm, mu, twist, K_p, EULER_PARAMETERS, np.zeros(6))  # adds into it
    moved = turned_unchecked(q_ref, step[3:], np.empty(4))
    change = wrench(x_ref + step[:3], moved) - wrench(x_ref, q_ref)
    np.testing.assert_allclose(change[:3], -mu * twist[:3], rtol=1e-9)
    np.testing.assert_allclose(change[3:], -mu * twist[3:], rtol=1e-2)


def test_rotation_between_and_turned_undo_each_other():
    for _ in range(50):
        a, b = _unit(RNG.normal(size=4)), _unit(RNG.normal(size=4))
        r = rotation_between_unchecked(a, b, np.empty(3))
        assert np.linalg.norm(r) <= math.pi + 1e-12
        turned = turned_unchecked(a, r, np.empty(4))
        assert min(np.abs(turned - b).max(), np.abs(turned + b).max()) < 1e-12


PRESS, LIFT = 6.0, 6.0  # s
DRIFT_BOUND = 0.015  # m: the mapped master's distance from the slave's tool after the lift


@pytest.mark.parametrize("delay", [0.2, 0.5])
@pytest.mark.parametrize("scheme", ["tdpa", "wave"])
def test_a_passive_scheme_presses_and_lifts_across_a_delay_without_a_stop(scheme, delay):
    """200 and 500 ms each way, the watchdog on: the slave presses on the table, nothing
    stops the loop, each observer's energy stays above -1 mJ at every 10 ms sample (what
    the controllers dissipated is already out of it), and 6 s after the lift the two
    sides are within ``DRIFT_BOUND``."""
    tele = _pressing({"delay": delay, "scheme": scheme})
    start = tele.state.hand_target_position + [0.0, 0.0, 0.03]
    lowest, pressed = 0.0, 0.0
    for k in range(round((PRESS + LIFT) / 0.01)):
        if k == round(PRESS / 0.01):
            tele.set_hand_target(start + [0.0, 0.0, 0.05], tele.state.hand_target_wxyz)
        tele.step(10)
        s = tele.state
        assert s.safe_stop is None, s.safe_stop
        lowest = min(lowest, *s.channel.observed)
        if k < round(PRESS / 0.01):
            pressed = max(pressed, float(np.linalg.norm(s.contact_force)))
    assert lowest > -1e-3
    assert pressed > 5.0  # N: it did press
    gap = np.linalg.norm(s.mapped_master_position - s.slave.tool_position)
    assert gap < DRIFT_BOUND, gap
    if scheme == "tdpa":
        assert sum(s.channel.dissipated) > 0.0  # its controllers acted


def test_the_papers_coupling_at_200_ms_in_contact_is_stopped():
    tele = _pressing({"delay": 0.2})
    tele.step(1000)
    assert (tele.state.safe_stop or "").startswith("energy watchdog")


@pytest.mark.parametrize("scheme", ["tdpa", "wave"])
def test_lost_and_late_messages_leave_a_scheme_passive(scheme):
    """100 ms with 5 ms of jitter and a fifth of the messages lost: a wave is used only
    on the tick it arrives, and TDPA's energies are held, so neither makes energy."""
    tele = _pressing({"delay": 0.1, "jitter": 0.005, "loss": 0.2, "scheme": scheme, "seed": 3})
    lowest = 0.0
    for _ in range(300):
        tele.step(10)
        assert tele.state.safe_stop is None, tele.state.safe_stop
        lowest = min(lowest, *tele.state.channel.observed)
    assert lowest > -1e-9
