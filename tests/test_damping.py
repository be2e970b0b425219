"""The damping-injection scheme (``teleop_core.channel.damping``): each side's damper on its
own port, then the loop pressing on a table across 50 ms, where the paper's coupling
bounces and is stopped, and the force it reflects once it is still.
"""

from __future__ import annotations

import numpy as np
import pytest
from test_channel import _pressing  # the hand pressing the slave onto a table

from teleop_core.channel.damping import impedance, master_port, slave_port
from teleop_core.channel.link import E_PC_M, E_PC_S, S_DELAY, Z_B, Z_DE, Z_SIZE
from teleop_core.channel.schemes import DAMPING, SCHEMES

RNG = np.random.default_rng(32)
T = 1e-3


def test_the_scheme_is_registered_with_its_module():
    entry = SCHEMES.entry("damping")
    assert entry.code == DAMPING and "channel.damping" in entry.description
    with pytest.raises(ValueError, match=r"scheme must be one of \[.*'damping'"):
        SCHEMES.check("dampnig")


def test_the_dampers_are_the_setting_or_the_round_trip_times_the_stiffness():
    ports, settings = np.zeros(Z_SIZE), np.array([50.0, 0.0, 0.0])  # 50 ticks one way
    K_p = np.array([2500.0] * 3 + [200.0] * 3)
    assert impedance(ports, settings, K_p, T) == pytest.approx((2 * 0.05 * 2500, 2 * 0.05 * 200))
    settings[S_DELAY] = 0.0
    assert impedance(ports, settings, K_p, T) == (0.0, 0.0)  # undelayed: the paper's loop
    ports[Z_B : Z_B + 2] = (300.0, 4.0)
    assert impedance(ports, settings, K_p, T) == (300.0, 4.0)


def test_each_damper_only_takes_energy_out_and_says_how_much():
    """The master feels the wrench received less ``B v_c``; the slave's torque gains
    ``-J^T B J qd``, whose power on the arm is ``-(J qd) . B (J qd)``; each tick's energy
    taken out is T times that, into the ports."""
    b = (250.0, 20.0)
    B = np.repeat(b, 3)
    for _ in range(20):
        ports = np.zeros(Z_SIZE)
        received, twist = RNG.normal(size=6), RNG.normal(size=6)
        felt = np.empty(6)
        master_port(ports, received, twist, b, T, felt)
        np.testing.assert_allclose(felt, received - B * twist, rtol=1e-12)
        assert ports[Z_DE + E_PC_M] == pytest.approx(T * float(twist @ (B * twist)), rel=1e-12)
        J, qd = RNG.normal(size=(6, 7)), RNG.normal(size=7)
        tau0 = RNG.normal(size=7)
        tau = tau0.copy()
        slave_port(ports, J, J @ qd, b, T, tau)
        np.testing.assert_allclose(tau - tau0, -J.T @ (B * (J @ qd)), rtol=1e-9, atol=1e-12)
        power = float((tau - tau0) @ qd)
        assert power < 0.0
        assert ports[Z_DE + E_PC_S] == pytest.approx(-T * power, rel=1e-9)


def _swing(tele, seconds: float) -> float:
    """The slave's fastest joint (rad/s) over the last second of ``seconds`` run."""
    tele.step(round((seconds - 1.0) / T))
    fastest = 0.0
    for _ in range(20):
        tele.step(50)
        assert tele.state.safe_stop is None, tele.state.safe_stop
        fastest = max(fastest, float(np.abs(tele.state.slave.qd).max()))
    return fastest


def test_across_50_ms_the_damped_loop_settles_on_the_table_where_the_papers_bounces():
    """At 50 ms each way the paper's coupling swings the slave's joints at over 0.5 rad/s
    on the table (``test_channel``) and the energy watchdog stops it; with the dampers
    the loop settles below 0.05 rad/s with the watchdog on, and the dampers did the
    work."""
    tele = _pressing({"delay": 0.05, "scheme": "damping"})
    assert _swing(tele, 4.0) < 0.05
    s = tele.state
    assert float(np.linalg.norm(s.contact_force)) > 5.0  # N: it does press
    assert min(s.channel.dissipated) > 0.0 and s.channel.observed == (0.0, 0.0)


@pytest.mark.parametrize("delay", [0.0, 0.05])
def test_held_still_it_reflects_the_papers_force(delay):
    """Settled on the table, the force the operator feels and the contact force are the
    undelayed paper's within 3%: the dampers act on velocities only (undelayed, with a
    damper set by hand, ``impedance``, so that they are not zero)."""
    plain = _pressing({})
    _swing(plain, 4.0)
    damped = _pressing(
        {"delay": delay, "scheme": "damping", "impedance": None if delay else (250.0, 20.0)}
    )
    _swing(damped, 4.0)
    for force in ("reflected_wrench", "contact_force"):
        ours = np.asarray(getattr(damped.state, force))[:3]
        paper = np.asarray(getattr(plain.state, force))[:3]
        assert np.linalg.norm(ours - paper) < 0.03 * np.linalg.norm(paper), (force, ours, paper)
