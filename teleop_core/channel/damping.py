"""Damping injection: the channel's scheme ``schemes.DAMPING``.

Across a delay the paper's coupling makes energy: the spring pulls on a pose that is a
delay old, so its force is late against the motion, and the loop bounces the slave off
a table (``tests/test_channel.py``). This scheme keeps the coupling as it is, eq 17 at
the slave against the command received and the wrench received felt at the master, and
adds a damper at each side on that side's own port velocity, where it has no delay:

    master's side:  F_felt = F_received - B v_c      (v_c the command's twist [v; w])
    slave's side:   tau_s += -J_sfr^T B v_s          (v_s = J_sfr qd_s, the tool's twist)

with ``B = diag(b, b, b, b_rot, b_rot, b_rot)`` (N s/m on the three rows of position,
N m s/rad on the three of orientation), in the slave's base frame as the channel's
messages are. Each damper only takes energy out, ``B v . v`` (W) each, and it acts on
velocities alone: held still, each side feels the coupling's wrench exactly, so the
static force reflection is the paper's at any delay. The master's side feels
``alpha`` times its damper, as it feels ``alpha`` times the coupling (eq 16).

**The damper.** The channel's ``impedance`` (b, b_rot) if it is set; else the
coupling's stiffness times the round trip, ``b = 2 d K_ps`` and ``b_rot = 2 d K_ps_rot``
(d the one-way delay): a spring whose force is 2 d late acts like that spring less a
damper ``2 d K``, so each side's damper at least puts back what the delay took off the
coupling's own ``K_v``. At no delay the dampers are zero, and the loop is the paper's.
The price is the feel: in free motion the operator pushes against ``alpha b``.

The energy each damper took out this tick goes into the channel's ``E_PC_M`` and
``E_PC_S`` (``ChannelFigures.dissipated``); there is no observer and nothing held.
"""

from __future__ import annotations

import numpy as np

from teleop_core.channel.link import E_PC_M, E_PC_S, S_DELAY, Z_B, Z_DE
from teleop_core.compiled import jit

__all__ = ["impedance", "master_port", "slave_port"]


@jit
def impedance(
    ports: np.ndarray, settings: np.ndarray, K_p: np.ndarray, T: float
) -> tuple[float, float]:
    """The dampers (b N s/m, b_rot N m s/rad): the channel's setting, else ``2 d K_p``
    (d the one-way delay, ``settings[S_DELAY]`` ticks of ``T`` s; ``K_p`` (6,))."""
    if ports[Z_B] > 0.0:
        return ports[Z_B], ports[Z_B + 1]
    round_trip = 2.0 * settings[S_DELAY] * T
    return round_trip * K_p[0], round_trip * K_p[3]


@jit
def master_port(
    ports: np.ndarray,
    received: np.ndarray,
    twist: np.ndarray,
    b: tuple[float, float],
    T: float,
    felt: np.ndarray,
) -> None:
    """The master's side: the wrench it feels, ``received - B twist`` (6,) into ``felt``
    (6,), from the coupling's wrench on the command received and the command's twist
    (6,); the energy (J) its damper takes out this tick into ``ports``' ``Z_DE``."""
    power = 0.0
    for i in range(6):
        damper = b[0] if i < 3 else b[1]
        felt[i] = received[i] - damper * twist[i]
        power += damper * twist[i] * twist[i]
    ports[Z_DE + E_PC_M] = T * power


@jit
def slave_port(
    ports: np.ndarray,
    J_sfr: np.ndarray,
    twist: np.ndarray,
    b: tuple[float, float],
    T: float,
    tau: np.ndarray,
) -> None:
    """The slave's side: ``-J_sfr^T B twist`` (n,) added into ``tau``, the tool's twist
    (6,) ``J_sfr qd_s`` given; the energy (J) its damper takes out this tick into
    ``ports``' ``Z_DE``."""
    power = 0.0
    for i in range(6):
        damper = b[0] if i < 3 else b[1]
        force = damper * twist[i]
        power += force * twist[i]
        for j in range(tau.shape[0]):
            tau[j] -= J_sfr[i, j] * force
    ports[Z_DE + E_PC_S] = T * power
