"""The link between the master's side and the slave's: the only way the two sides talk.

Each tick the master's side sends its command, ``COMMAND`` (the mapped tool's pose and
velocity, and whether the clutch holds), and the slave's side sends back the
coupling's wrench on that command, ``WRENCH``. Each side computes its torque from its
own arm and the last message it received (``controller``: ``slave_coupling`` and
``master_torque``).

A ``Channel`` delays, jitters and drops the messages of each direction as a network
would, sampled at the control period T. The message sent at tick k arrives at tick

    a_k = max(k + round(d_k / T), a_(k-1)),   d_k = max(0, delay + jitter n_k),

with n_k a standard normal draw cut at 4, unless it is lost (probability ``loss``).
The max keeps the order: a message never overtakes the one before it, so a slow one
holds back those behind it, and with a jitter of many ticks the mean delay is longer
than ``delay`` (by about 1.2 ``jitter`` at 10 ms of jitter and T = 1 ms;
``tests/test_channel.py``), as on a network that keeps order. The receiver
holds the newest message that has arrived, so a lost one leaves the last in force.
Each direction draws from its own stream (``splitmix64``), started from ``seed``, so
a run is repeatable. At delay 0, no jitter and no loss, every message arrives in the
tick it is sent, and the loop is the paper's.

The arrays (``Channel.arrays``), as the compiled tick reads them: the two rings of
sent messages, the arrival tick of each slot (-1: lost), the counters of each
direction (``N_*``), the message each side holds, the random streams, the settings
in ticks, and the last second's record (each tick's age of the message held, and
whether the message sent was lost), from which ``Channel.figures`` measures; and the
``ports`` of its ``scheme`` (``channel.schemes``: TDPA in ``teleop_core.channel.tdpa``,
wave variables in ``teleop_core.channel.wave``), which the tick writes as this tick's and ``advance`` commits.
"""

from __future__ import annotations

import math
from typing import Any, NamedTuple

import numpy as np

from teleop_core.channel.schemes import DAMPING, NONE, SCHEMES, TDPA, WAVE
from teleop_core.compiled import jit

__all__ = [
    "COMMAND_SIZE",
    "DELAY_MAX",
    "DRIFT_RATE_MAX",
    "IMPEDANCE_MAX",
    "JITTER_MAX",
    "LOSS_MAX",
    "SCHEMES",
    "W_Q",
    "W_X",
    "WRENCH_SIZE",
    "Channel",
    "ChannelFigures",
    "advance",
    "transmit",
]

# A command: x_c (3) m, q_c (4) wxyz, v_c (3) m/s, w_c (3) rad/s, hold (1), then the
# scheme's: the wave u_m (6, ``wave``), the energy into the master's port (J, ``tdpa``);
# slave base frame
C_X, C_Q, C_V, C_W, C_HOLD, C_U, C_E = 0, 3, 7, 10, 13, 14, 20
COMMAND_SIZE = 21
# A wrench: [F_pos (N); W^T F_rot (N m)] on the command, then the slave's tool as it was
# (m; wxyz: what the master's side knows of it, drawn as its ghost), then the scheme's:
# the wave v_s (``wave``) or the tool's twist (``tdpa``) (6), the energy into the
# slave's port (J, ``tdpa``); slave base frame
W_X, W_Q, W_V, W_E, WRENCH_SIZE = 6, 9, 13, 19, 20

DELAY_MAX, JITTER_MAX, LOSS_MAX = 2.0, 0.5, 0.5  # s, s, probability
IMPEDANCE_MAX, DRIFT_RATE_MAX = 1e5, 100.0  # N s/m (N m s/rad), 1/s
TAIL = 4.0  # the jitter's normal draws are cut at this many standard deviations
# a direction's counters: the tick now (the message being sent), the first message not
# yet delivered, the message held (-1: none yet, the first one sent is taken as held for
# ever before it), the arrival tick of the last message not lost
N_NOW, N_NEXT, N_HELD, N_LAST = 0, 1, 2, 3
S_DELAY, S_JITTER, S_LOSS = 0, 1, 2  # the settings, in ticks (and the probability)
# The ports' numbers (``ports``): the slave's desired pose (m; wxyz) and the next tick's,
# the same of the master's side (``tdpa``), the wave the master's side uses this tick
# (``wave``), the energies (J, ``E_*``) committed and this tick's, the message each side
# held at the last tick's end, 1 once the desired poses are set; the settings: the
# scheme, the wave impedance (b, b_rot; 0: the coupling's dampers) and lambda (1/s)
(
    Z_X,
    Z_Q,
    Z_XN,
    Z_QN,
    Z_XM,
    Z_QM,
    Z_XMN,
    Z_QMN,
    Z_VM,
    Z_E,
    Z_DE,
    Z_LAST,
    Z_INIT,
    Z_SCHEME,
    Z_B,
    Z_LAMBDA,
    Z_SIZE,
) = (0, 3, 7, 10, 14, 17, 21, 24, 28, 34, 40, 46, 48, 49, 50, 52, 53)
# the energies: into and out of the master's port, into and out of the slave's (``wave``:
# the net energy into the master's and out of the slave's; ``tdpa``: each port's
# observer's parts), what each side's controller dissipated
E_M_IN, E_M_OUT, E_S_IN, E_S_OUT, E_PC_M, E_PC_S, E_SIZE = 0, 1, 2, 3, 4, 5, 6
# what ``Channel.arrays`` hands the compiled code: the two rings, arrival, counters, the
# two held messages, streams, the settings in ticks, ages, lost, ports
ChannelArrays = tuple[
    np.ndarray,
    np.ndarray,
    np.ndarray,
    np.ndarray,
    np.ndarray,
    np.ndarray,
    np.ndarray,
    np.ndarray,
    np.ndarray,
    np.ndarray,
    np.ndarray,
]


class ChannelFigures(NamedTuple):
    """What the channel did over the last second (or since it started, if less)."""

    delay_to_slave: tuple[float, float]  # s: mean and largest age of the command the slave held
    delay_to_master: tuple[float, float]  # s: the same of the wrench the master held
    loss: tuple[float, float]  # the share of messages lost: to the slave, to the master
    # J, the passivity observers' energy (``tdpa``: the master's side's, the slave's;
    # ``wave``: the channel's, both), and what each side's controller has dissipated
    # since the channel started (``wave``: the slave's drift correction); 0 for ``none``
    observed: tuple[float, float] = (0.0, 0.0)
    dissipated: tuple[float, float] = (0.0, 0.0)


class Channel:
    """Both directions of the link (see the module): its settings and its arrays."""

    def __init__(
        self,
        delay: float = 0.0,
        jitter: float = 0.0,
        loss: float = 0.0,
        scheme: str = SCHEMES.default,
        seed: int = 0,
        control_period: float = 1e-3,
        impedance: tuple[float, float] | None = None,
        drift_rate: float = 2.0,
    ) -> None:
        self.delay, self.jitter, self.loss = float(delay), float(jitter), float(loss)
        self.scheme, self.seed, self.control_period = scheme, int(seed), float(control_period)
        self.impedance = None if impedance is None else (float(impedance[0]), float(impedance[1]))
        self.drift_rate = float(drift_rate)
        T = self.control_period
        longest = round(self.delay / T) + math.ceil(TAIL * self.jitter / T) + 1
        slots = longest + 1
        self.to_slave = np.zeros((slots, COMMAND_SIZE))
        self.to_master = np.zeros((slots, WRENCH_SIZE))
        self.arrival = np.zeros((2, slots), dtype=np.int64)
        self.counters = np.zeros((2, 4), dtype=np.int64)
        self.held_command = np.zeros(COMMAND_SIZE)
        self.held_wrench = np.zeros(WRENCH_SIZE)
        self.streams = np.zeros(2, dtype=np.uint64)
        self.in_ticks = np.array([round(self.delay / T), self.jitter / T, self.loss])
        window = max(1, round(1.0 / T))
        self.ages = np.zeros((2, window), dtype=np.int64)
        self.lost = np.zeros((2, window), dtype=np.int64)
        self.ports = np.zeros(Z_SIZE)
        self.code = SCHEMES.code(scheme)  # the scheme, as the compiled code names it
        self.ports[Z_SCHEME] = self.code
        self.ports[Z_B : Z_B + 2] = self.impedance or (0.0, 0.0)
        self.ports[Z_LAMBDA] = self.drift_rate
        self.reset()

    @property
    def settings(self) -> dict[str, Any]:
        """The settings, as ``Teleoperator.set_channel`` takes them."""
        return {
            "delay": self.delay,
            "jitter": self.jitter,
            "loss": self.loss,
            "scheme": self.scheme,
            "seed": self.seed,
            "impedance": self.impedance,
            "drift_rate": self.drift_rate,
        }

    @property
    def direct(self) -> bool:
        """Whether every message arrives in the tick it is sent and the ends add nothing:
        the paper's link (the delay rounds to 0 ticks, as the channel counts it, and the
        scheme is ``schemes.NONE``)."""
        return (
            self.in_ticks[S_DELAY] == 0
            and self.jitter == 0.0
            and self.loss == 0.0
            and self.code == NONE
        )

    def reset(self) -> None:
        """Empty the channel: each side takes the first message sent to it as held for
        ever before it (a delayed channel starts as if it had carried that one always)."""
        for a in (
            self.to_slave,
            self.to_master,
            self.held_command,
            self.held_wrench,
            self.ages,
            self.lost,
        ):
            a[...] = 0
        self.counters[:] = (0, 0, -1, -1)
        self.ports[:Z_SCHEME] = 0.0
        self.ports[Z_Q] = self.ports[Z_QN] = self.ports[Z_QM] = self.ports[Z_QMN] = 1.0
        self.ports[Z_LAST : Z_LAST + 2] = -1.0
        self.streams[:] = [np.uint64(2 * self.seed + 1), np.uint64(2 * self.seed + 2)]
        draw(self.arrays(), 0)
        draw(self.arrays(), 1)

    def arrays(self) -> ChannelArrays:
        """The arrays ``transmit`` and ``advance`` read and write (see the module)."""
        return (
            self.to_slave,
            self.to_master,
            self.arrival,
            self.counters,
            self.held_command,
            self.held_wrench,
            self.streams,
            self.in_ticks,
            self.ages,
            self.lost,
            self.ports,
        )

    def energies(self) -> tuple[tuple[float, float], tuple[float, float]]:
        """The passivity observers' energies and the controllers' dissipation (J, in the
        slave's workspace; ``ChannelFigures.observed`` and ``dissipated``), since the
        channel started."""
        E = self.ports[Z_E : Z_E + E_SIZE]
        code = self.code
        if code == WAVE:
            held = float(E[E_M_IN] - E[E_S_OUT])
            return (held, held), (0.0, float(E[E_PC_S]))
        if code == TDPA:
            return (
                (
                    float(self.held_wrench[W_E] - E[E_M_OUT]),
                    float(self.held_command[C_E] - E[E_S_OUT]),
                ),
                (float(E[E_PC_M]), float(E[E_PC_S])),
            )
        if code == DAMPING:  # no observer: what each side's damper took out
            return (0.0, 0.0), (float(E[E_PC_M]), float(E[E_PC_S]))
        return (0.0, 0.0), (0.0, 0.0)

    def figures(self) -> ChannelFigures:
        """The last second's record as ``ChannelFigures``."""
        T = self.control_period
        n = max(1, min(int(self.counters[0, N_NOW]), self.ages.shape[1]))
        mean_s, most_s, mean_m, most_m, lost_s, lost_m = record_figures(self.ages, self.lost, n)
        return ChannelFigures(
            (T * mean_s, T * most_s), (T * mean_m, T * most_m), (lost_s, lost_m), *self.energies()
        )


@jit
def record_figures(
    ages: np.ndarray, lost: np.ndarray, n: int
) -> tuple[float, float, float, float, float, float]:
    """Each direction's mean and largest age (ticks) and share lost over the first ``n``
    ticks of the record: (mean, largest) to the slave, the same to the master, then the
    two shares lost (one pass, so that a snapshot pays a microsecond for it)."""
    out = np.zeros(6)
    for direction in range(2):
        total, most, dropped = 0, 0, 0
        for k in range(n):
            total += ages[direction, k]
            most = max(most, ages[direction, k])
            dropped += lost[direction, k]
        out[2 * direction], out[2 * direction + 1] = total / n, most
        out[4 + direction] = dropped / n
    return out[0], out[1], out[2], out[3], out[4], out[5]


@jit
def splitmix64(streams: np.ndarray, direction: int) -> float:
    """The next uniform number in [0, 1) of a direction's stream (Steele, Lea and Flood
    2014: SplitMix64), the stream's state moved on."""
    z = streams[direction] + np.uint64(0x9E3779B97F4A7C15)
    streams[direction] = z
    z = (z ^ (z >> np.uint64(30))) * np.uint64(0xBF58476D1CE4E5B9)
    z = (z ^ (z >> np.uint64(27))) * np.uint64(0x94D049BB133111EB)
    z = z ^ (z >> np.uint64(31))
    return float(z >> np.uint64(11)) * (1.0 / 9007199254740992.0)


@jit
def draw(channel: ChannelArrays, direction: int) -> None:
    """When the message a direction sends at its tick now arrives (``arrival``'s slot):
    the module's a_k, or -1 if it is lost. One draw per tick, whatever the law sends."""
    arrival, counters, streams, settings = channel[2], channel[3], channel[6], channel[7]
    now = counters[direction, N_NOW]
    slot = now % arrival.shape[1]
    if settings[S_LOSS] > 0.0 and splitmix64(streams, direction) < settings[S_LOSS]:
        arrival[direction, slot] = -1
        return
    ticks = settings[S_DELAY]
    if settings[S_JITTER] > 0.0:  # Box and Muller's normal draw, cut at TAIL
        u = 1.0 - splitmix64(streams, direction)
        n = math.sqrt(-2.0 * math.log(u)) * math.cos(2.0 * math.pi * splitmix64(streams, direction))
        ticks += settings[S_JITTER] * min(TAIL, max(-TAIL, n))
    a = now + int(math.floor(max(0.0, ticks) + 0.5))
    a = max(a, counters[direction, N_LAST])
    arrival[direction, slot] = a
    counters[direction, N_LAST] = a


@jit
def transmit(channel: ChannelArrays, direction: int, message: np.ndarray) -> np.ndarray:
    """Send this tick's ``message`` (direction 0: the command to the slave, 1: the wrench
    to the master) and return what the receiving side holds now: the newest message
    that has arrived. The law evaluated again at the same instant (after a command)
    sends again into the same slot; the tick moves on once, after its physics
    (``advance``)."""
    ring, held = (channel[0], channel[4]) if direction == 0 else (channel[1], channel[5])
    arrival, counters = channel[2], channel[3]
    slots = ring.shape[0]
    now = counters[direction, N_NOW]
    ring[now % slots] = message
    if now == 0 and counters[direction, N_HELD] < 0:  # the first: as if always held
        held[:] = message
    while counters[direction, N_NEXT] <= now:
        k = counters[direction, N_NEXT]
        a = arrival[direction, k % slots]
        if a > now:
            break
        if a >= 0:  # arrived (a lost one is passed over)
            counters[direction, N_HELD] = k
            held[:] = ring[k % slots]
        counters[direction, N_NEXT] = k + 1
    if counters[direction, N_HELD] == now:  # sent and arrived this tick: its latest copy
        held[:] = message
    return held


@jit
def arrived(channel: ChannelArrays, direction: int) -> bool:
    """Whether the message a side holds (direction 0: the slave's command, 1: the
    master's wrench) arrived in this tick, not held from the last: what a scheme that
    must use each message once asks (``wave``)."""
    return channel[3][direction, N_HELD] != channel[10][Z_LAST + direction]


@jit
def advance(channel: ChannelArrays) -> None:
    """The end of a tick: each direction records the age of what it held and whether its
    message was lost, moves to the next tick, and draws that tick's arrival."""
    arrival, counters, ages, lost = channel[2], channel[3], channel[8], channel[9]
    window = ages.shape[1]
    for direction in range(2):
        now = counters[direction, N_NOW]
        held = counters[direction, N_HELD]
        ages[direction, now % window] = now - max(held, 0)  # none yet: the first, held
        lost[direction, now % window] = 1 if arrival[direction, now % arrival.shape[1]] < 0 else 0
        counters[direction, N_NOW] = now + 1
        draw(channel, direction)
    ports = channel[10]
    if ports[Z_SCHEME] != NONE:  # the scheme's tick: its pose and energies move on
        new = arrived(channel, 1)
        for i in range(6):  # the wave that arrived in this tick, for the next (else none)
            ports[Z_VM + i] = channel[5][W_V + i] if new and ports[Z_SCHEME] == WAVE else 0.0
        for i in range(7):
            ports[Z_X + i] = ports[Z_XN + i]
            ports[Z_XM + i] = ports[Z_XMN + i]
        for i in range(E_SIZE):
            ports[Z_E + i] += ports[Z_DE + i]
        ports[Z_INIT] = 1.0
    ports[Z_LAST], ports[Z_LAST + 1] = counters[0, N_HELD], counters[1, N_HELD]
