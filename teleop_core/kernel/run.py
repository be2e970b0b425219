"""A stretch of ticks, physics included, as one compiled call: the body of ``step(n)``.

Each tick: MuJoCo's ``mj_step1`` (kinematics at the tick's start), the Jacobians (and,
in the null-space mode, ``J M^-1`` of the slave's tool), the whole law
(``tick.evaluate``), the torques held (``plant.actuate``), ``mj_step2`` and the rest of
the physics substeps, and the bookkeeping of ``Teleoperator``: the faces the artificial
walls hold, the channel's slots (``channel.advance``), the port work, the torque-rate
count and, every ``WATCH_PERIOD`` of simulated time, both watchdogs' looks
(``safety.watch``, ``safety.look_for_chatter``) on the energy stored in the law's
springs at the next tick's state (``lyapunov.potential``, in that tick's output).
MuJoCo's functions are called through ctypes (``mjc``), so no tick returns to Python.

It ends with the next tick's law evaluated (``keep[K_EVALUATED]``), at the state it
reached: the next call starts from it, and a snapshot taken between the two reads it.
``run`` returns early, with the number of ticks it finished, when Python must act:
MuJoCo reset its data or warned (``SENSED``: before a tick's law; ``ADVANCED``: after its
physics, before its bookkeeping), or a watchdog tripped (after the tick). The state it
keeps between calls lives in the arrays it is given (``K_*`` of ``keep``).
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np
from numba import types
from numba.experimental import structref

from teleop_core.arms.plant import CLOCK, SCAN, SENTINEL, Plant
from teleop_core.channel.link import ChannelArrays, advance
from teleop_core.compiled import borrowed, jit
from teleop_core.kernel import layout as lo
from teleop_core.kernel.mjc import mj_jacSite, mj_solveM, mj_step, mj_step1, mj_step2
from teleop_core.kernel.safety import look_for_chatter, stop_scale, watch
from teleop_core.kernel.tick import NULL_SPACE, evaluate
from teleop_core.law.contact import ContactBuffers, ShapeArrays, WallArrays
from teleop_core.law.fixtures import FixtureArrays

__all__ = ["ADVANCED", "DONE", "SENSED", "TRIPPED", "Loop", "run"]

DONE, SENSED, ADVANCED, TRIPPED = 0, 1, 2, 3
# ``keep``: what the loop carries from tick to tick (float64), and the only copy of it:
# ``Teleoperator`` reads and writes these in place (``loop_stepping``), so a call copies
# nothing in or out; the clock and the warning scan's countdown are the plant's
# (``Plant.counters``)
K_PORT, K_RATE, K_WATCH_AT, K_STOP_AT, K_ENERGY_IN, K_HAS_PREVIOUS, K_EVALUATED = range(7)
K_PREVIOUS, K_TRIPS, K_SENSED, K_POWER, K_SINCE, K_SIZE = 7, 8, 9, 10, 11, 12
# ``setting``: what it reads (float64)
S_T, S_SUBSTEPS, S_TIMESTEP, S_WATCH, S_WATCH_PERIOD, S_STOP_RAMP, S_LOOKS, S_SHARE = range(8)
S_SCAN_EVERY, S_DRIVE_PASSIVE, S_SIZE = 8, 9, 10
TRIP_ENERGY, TRIP_CHATTER = 1, 2  # bits of ``keep[K_TRIPS]``
# ``Loop.walls``: ``tick.evaluate``'s fixtures, faces, held, active, shapes, walls, contacts
# and channel
LoopWalls = tuple[
    FixtureArrays,
    np.ndarray,
    np.ndarray,
    np.ndarray,
    ShapeArrays,
    WallArrays,
    ContactBuffers,
    ChannelArrays,
]


@structref.register
class LoopType(types.StructRef):
    def preprocess_fields(
        self, fields: Sequence[tuple[str, types.Type]]
    ) -> tuple[tuple[str, types.Type], ...]:
        return tuple((name, types.unliteral(kind)) for name, kind in fields)


class Loop(structref.StructRefProxy):
    """Everything ``run`` reads and writes, in one object, so that a call of ``run`` hands
    numba one argument to unbox rather than some forty arrays (3 us, not 25):
    ``Loop(arrays, walls, ints, P, lim, setting, keep, outs, watchdog, chatter,
    counters)``, as ``run`` describes them."""

    # the fields (``define_proxy`` below makes them properties)
    arrays: tuple[np.ndarray, ...]
    walls: LoopWalls
    ints: np.ndarray
    P: np.ndarray
    lim: np.ndarray
    setting: np.ndarray
    keep: np.ndarray
    outs: np.ndarray
    watchdog: np.ndarray
    chatter: np.ndarray
    counters: np.ndarray


structref.define_proxy(
    Loop,
    LoopType,
    [
        "arrays",
        "walls",
        "ints",
        "P",
        "lim",
        "setting",
        "keep",
        "outs",
        "watchdog",
        "chatter",
        "counters",
    ],
)


@jit
def _sense(
    m: int,
    d: int,
    jac: np.ndarray,
    jac_minv: np.ndarray,
    nv: int,
    ints: np.ndarray,
    null_space: bool,
) -> None:
    """MuJoCo's position-dependent quantities, the three site Jacobians (rows 0-5 the
    master's tool, 6-11 the slave's tool, 12-14 the slave's elbow), and in the null-space
    mode the slave tool's ``J M^-1`` (6, nv), from the factorisation of M that ``mj_step1``
    made (``mj_solveM``; M is symmetric)."""
    mj_step1(m, d)
    row = nv * 8  # bytes of one Jacobian row
    base = jac.ctypes.data
    mj_jacSite(m, d, base, base + 3 * row, ints[lo.I_SITE_M])
    mj_jacSite(m, d, base + 6 * row, base + 9 * row, ints[lo.I_SITE_S])
    mj_jacSite(m, d, base + 12 * row, 0, ints[lo.I_SITE_E])
    if null_space:
        mj_solveM(m, d, jac_minv.ctypes.data, base + 6 * row, 6)


@jit
def run(n: int, m: int, d: int, bag: Loop) -> tuple[int, int]:
    """Up to ``n`` ticks; returns (ticks finished, ``DONE``/``SENSED``/``ADVANCED``/``TRIPPED``).

    ``m``, ``d``: the addresses of the ``MjModel`` and ``MjData``; ``bag`` a ``Loop`` of:
    ``arrays``: MuJoCo's
    arrays (site_xpos, site_xmat, qvel, qpos, xaxis, xanchor, subtree_com, xipos,
    geom_xpos, geom_xmat, ctrl, qfrc_applied, userdata, warning counts, qpos before the
    last advance) and the loop's (jac, jac_minv, motors and dofs of both arms);
    ``walls``: the fixtures, faces, held, active, shapes, walls, contacts and channel of
    ``tick.evaluate``; ``outs`` (2, O_SIZE): this tick's and the last's output, the last
    at ``keep[K_PREVIOUS]``; ``watchdog`` ``safety.Watchdog.state``; ``chatter`` the limit
    watchdog's history; ``ints``, ``P``, ``lim`` as ``tick.evaluate`` reads them;
    ``setting`` (``S_*``), ``keep`` (``K_*``) and ``counters`` (``Plant.counters``).
    """
    # unpacked once, not per tick, and ``borrowed``: the bag keeps them alive meanwhile,
    # and the hundreds of views a tick takes of them count no references
    b = borrowed
    ints, P, lim, setting, keep = b(bag.ints), b(bag.P), b(bag.lim), b(bag.setting), b(bag.keep)
    outs, watchdog, chatter = b(bag.outs), b(bag.watchdog), b(bag.chatter)
    counters = b(bag.counters)
    (
        site_xpos,
        site_xmat,
        qvel,
        qpos,
        xaxis,
        xanchor,
        subtree_com,
        xipos,
        geom_xpos,
        geom_xmat,
        ctrl,
        qfrc_applied,
        userdata,
        warnings,
        qpos_before,
        jac,
        jac_minv,
        dofs_m,
        motors_m,
        dofs_s,
        motors_s,
    ) = b(bag.arrays)
    fixtures, faces, held, active, shapes, boxes, contacts, channel = b(bag.walls)
    nv = jac.shape[1]
    null_space = int(P[lo.P_REDUNDANCY]) == NULL_SPACE
    T, substeps = setting[S_T], int(setting[S_SUBSTEPS])
    keep[K_TRIPS] = 0.0
    if n == 0:
        return 0, DONE
    i, look, dt = 0, False, 0.0
    while True:
        previous = int(keep[K_PREVIOUS])
        out, last = outs[1 - previous], outs[previous]
        if keep[K_EVALUATED] == 0.0:  # this tick's law, at the state MuJoCo's data holds
            _sense(m, d, jac, jac_minv, nv, ints, null_space)
            if userdata[0] != SENTINEL:  # MuJoCo reset its data: Python's tick sees it (past
                return i, SENSED if i < n else DONE  # the last tick: the next call's first)
            keep[K_SENSED] = 1.0
            scale = stop_scale(counters[CLOCK], keep[K_STOP_AT], setting[S_STOP_RAMP])
            evaluate(
                site_xpos,
                site_xmat,
                qvel,
                qpos,
                jac,
                xaxis,
                xanchor,
                subtree_com,
                xipos,
                geom_xpos,
                geom_xmat,
                jac_minv,
                ints,
                P,
                fixtures,
                faces,
                held,
                active,
                shapes,
                boxes,
                contacts,
                channel,
                last,
                keep[K_HAS_PREVIOUS] > 0.0,
                lim,
                T,
                scale,
                out,
            )
            keep[K_EVALUATED] = 1.0
        if look:  # both watchdogs, on the springs' energy at this state (eq 22's potential)
            look = False
            v = lo.O_V
            elbow = out[v + 2]
            total = (
                out[v]
                + out[v + 1]
                + elbow
                + out[v + 3]
                + out[lo.O_FIX_ENERGY]
                + out[lo.O_CH_ENERGY]
            )  # and what the channel's scheme holds
            stored = total - elbow if null_space else total
            X = keep[K_PORT] + out[lo.O_PORT] + stored - keep[K_ENERGY_IN]
            trips = 0
            if watch(watchdog, X, dt, total):
                trips |= TRIP_ENERGY
            ticks, keep[K_RATE] = keep[K_RATE], 0.0
            if look_for_chatter(
                chatter, ticks * T / max(dt, 1e-12), int(setting[S_LOOKS]), setting[S_SHARE]
            ):
                trips |= TRIP_CHATTER
            if trips:
                keep[K_TRIPS] = trips
                return i, TRIPPED
        if i == n:  # the next tick's law is evaluated: the next call starts from it, and a
            return n, DONE  # snapshot between the two reads it
        keep[K_EVALUATED] = 0.0
        actuate(
            out,
            ctrl,
            qfrc_applied,
            dofs_m,
            motors_m,
            dofs_s,
            motors_s,
            setting[S_DRIVE_PASSIVE] > 0.0,
        )
        qpos_before[:] = qpos
        mj_step2(m, d)
        for _ in range(substeps - 1):
            mj_step(m, d)
        keep[K_SENSED] = 0.0
        scan = counters[SCAN] - 1.0
        if userdata[0] != SENTINEL or (scan <= 0.0 and warnings.any()):
            return i, ADVANCED  # the physics is done; Python finishes the tick
        counters[SCAN] = scan if scan > 0.0 else setting[S_SCAN_EVERY]
        for _ in range(substeps):  # MuJoCo's clock, added up as MuJoCo adds it
            counters[CLOCK] += setting[S_TIMESTEP]
        # the tick's bookkeeping
        keep[K_POWER], keep[K_SINCE] = keep[K_SINCE] / T, 0.0  # the commands' power in it
        faces[:, :] = held
        advance(channel)  # the channel's next tick
        if int(out[lo.O_FLAGS]) & lo.LIMIT_TORQUE_RATE:
            keep[K_RATE] += 1.0
        keep[K_PREVIOUS] = 1 - previous
        keep[K_HAS_PREVIOUS] = 1.0
        keep[K_PORT] += out[lo.O_PORT]
        i += 1
        clock = counters[CLOCK]
        if (
            np.isnan(keep[K_STOP_AT])
            and setting[S_WATCH] > 0.0
            and clock - keep[K_WATCH_AT] >= setting[S_WATCH_PERIOD] - 1e-12
        ):
            look, dt = True, clock - keep[K_WATCH_AT]  # at the next tick's law, above
            keep[K_WATCH_AT] = clock


@jit
def actuate(
    out: np.ndarray,
    ctrl: np.ndarray,
    qfrc_applied: np.ndarray,
    dofs_m: np.ndarray,
    motors_m: np.ndarray,
    dofs_s: np.ndarray,
    motors_s: np.ndarray,
    drive_passive: bool,
) -> None:
    """Hold one tick's torques: the controllers' through the motors (``ctrl``, clamped by
    MuJoCo to their ranges; ``motors_*`` each joint's actuator, -1 for none), the hand's
    (master) and the walls' (slave) as external joint torques (``qfrc_applied``), and a
    passive joint's law torque only when ``drive_passive`` (an idealised actuator, as the
    stability proof assumes)."""
    qfrc_applied[:] = 0.0
    for j in range(dofs_m.shape[0]):
        tau = out[lo.O_TAU_M + j]
        if motors_m[j] >= 0:
            ctrl[motors_m[j]] = tau
        elif drive_passive:
            qfrc_applied[dofs_m[j]] = tau
        qfrc_applied[dofs_m[j]] += out[lo.O_TAU_H + j]
    for j in range(dofs_s.shape[0]):
        if motors_s[j] >= 0:
            ctrl[motors_s[j]] = out[lo.O_TAU_S + j]
        elif drive_passive:
            qfrc_applied[dofs_s[j]] = out[lo.O_TAU_S + j]
        qfrc_applied[dofs_s[j]] += out[lo.O_TAU_ENV + j]


def hold_torques(plant: Plant, out: np.ndarray, drive_passive: bool = False) -> None:
    """Hold one tick's torques (``out`` in ``layout.O_*``) on ``plant`` until the next: the
    controllers' through the motors, the hand's and the walls' as external joint torques,
    and the passive joints' only when ``drive_passive`` (``actuate``)."""
    d, m, s = plant.data, plant.master, plant.slave
    actuate(
        out,
        d.ctrl,
        d.qfrc_applied,
        m.dof_adr,
        m.actuator_ids,
        s.dof_adr,
        s.actuator_ids,
        drive_passive,
    )
