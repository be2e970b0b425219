"""How a ``Teleoperator`` steps: stretches of ticks in the compiled loop (``run.run``),
one tick in Python while a command ramps in or MuJoCo's trouble is to be reported, and
what a tick leaves to Python (the watchdogs' stops, a reset MuJoCo made).

A mixin of ``Teleoperator`` (``teleop_core.loop.teleoperator``), which owns the state.
"""

from __future__ import annotations

import dataclasses

import numpy as np

from teleop_core.arms.plant import WARNING_SCAN
from teleop_core.channel.link import advance
from teleop_core.compiled import entry_point
from teleop_core.kernel import layout as lo
from teleop_core.kernel import run as loop
from teleop_core.kernel.evaluation import Evaluation as _Evaluation
from teleop_core.kernel.run import DONE
from teleop_core.kernel.safety import Watchdog, look_for_chatter

__all__ = ["CHATTER", "OFFSET_RATE", "STOP_RAMP", "Stepping", "WATCH_PERIOD"]

STOP_RAMP = 0.25  # s over which a safe stop ramps the stiffnesses to zero
WATCH_PERIOD = 0.01  # s of simulated time between two looks of the energy watchdog
# The limit watchdog (``_watch_chatter``): stop when the torque-rate limit acts on more
# than this share of the ticks (here 50%) for this long (s).
CHATTER = (0.1, 0.5)
OFFSET_RATE = 0.1  # m/s: how fast a new mapping offset is ramped in, so nothing jumps


def _kept(index: int, kind=float):
    """A number the compiled loop carries from call to call (``run.K_*``), kept only in its
    array, so that a call of ``step`` copies nothing in or out."""
    return property(
        lambda self: kind(self._keep[index]),
        lambda self, value: self._keep.__setitem__(index, value),
    )


class Stepping:
    """``Teleoperator``'s ticks (a mixin)."""

    _port_work = _kept(loop.K_PORT)  # J the virtual elements did on the arms (``enforce``)
    _rate_limited = _kept(loop.K_RATE, int)  # ticks since the last look the rate limit acted
    _watch_at = _kept(loop.K_WATCH_AT)  # s: the energy watchdog's last look
    _energy_in = _kept(loop.K_ENERGY_IN)  # J the commands put in
    _energy_since_tick = _kept(loop.K_SINCE)  # J the commands put in since the last tick
    _power_in = _kept(loop.K_POWER)  # W: the commands' energy in the last tick over T
    # the loop's buffers hold this instant's law (``_current``), at MuJoCo's kinematics
    # of this instant (``_ensure_sensed``)
    _ready = _kept(loop.K_EVALUATED, bool)
    _sensed = _kept(loop.K_SENSED, bool)

    @property
    def _stop(self) -> tuple[str, float] | None:
        """(why, when) of a safe stop, or None; the loop reads when (``K_STOP_AT``)."""
        return self._stopped

    @_stop.setter
    def _stop(self, stop: tuple[str, float] | None) -> None:
        self._stopped = stop
        self._keep[loop.K_STOP_AT] = np.nan if stop is None else stop[1]

    @property
    def _previous(self) -> np.ndarray | None:
        """The last tick's output (the torques applied), in the loop's buffer, or None."""
        keep = self._keep
        return self._outs[int(keep[loop.K_PREVIOUS])] if keep[loop.K_HAS_PREVIOUS] else None

    @_previous.setter
    def _previous(self, out: np.ndarray | None) -> None:
        keep = self._keep
        if out is not None:
            self._outs[int(keep[loop.K_PREVIOUS])] = out
        keep[loop.K_HAS_PREVIOUS] = float(out is not None)

    @property
    def _faces(self) -> dict:
        """Wall id -> (axis, sign) of the face each artificial box holds (in the loop's
        array, ``_faces_now``)."""
        faces = self._faces_now
        return {
            i: (int(faces[r, 0]), float(faces[r, 1]))
            for r, i in enumerate(self._fixture_arrays[1])
            if faces[r, 0] >= 0
        }

    @_faces.setter
    def _faces(self, faces: dict) -> None:
        for r, i in enumerate(self._fixture_arrays[1]):
            self._faces_now[r] = faces.get(i, (-1, 0.0))

    @property
    def _watchdog(self) -> Watchdog:
        return self._energy_watchdog

    @_watchdog.setter
    def _watchdog(self, watchdog: Watchdog) -> None:
        self._energy_watchdog, self._bag = watchdog, None  # the loop reads its state

    def _build_loop(self, actuate_wrist_roll: bool) -> None:
        """The buffers and settings of the compiled loop (``run.run``) for this plant."""
        self._jac = np.zeros((15, self._plant.model.nv))
        looks = max(1, round(CHATTER[0] / WATCH_PERIOD))
        self._chatter = np.zeros(looks + 1)  # the looks kept, then each one's rate-limited share
        nv = self._plant.model.nv
        self._outs, self._keep = np.zeros((2, lo.O_SIZE)), np.zeros(loop.K_SIZE)
        self._jac_minv = np.zeros((6, nv))  # the slave tool's J M^-1 (the null-space mode)
        self._qd_full, self._M_qd = np.zeros(nv), np.zeros(nv)  # the snapshot's kinetic energy
        d, master, slave = self._plant.data, self._plant.master, self._plant.slave
        self._addresses = self._plant.model._address, d._address
        self._bag = None  # the ``run.Loop`` of the last call, until a command changes its parts
        self._setting = np.zeros(loop.S_SIZE)  # ``run.run``'s settings (``S_*``)
        self._setting[loop.S_WATCH_PERIOD], self._setting[loop.S_STOP_RAMP] = (
            WATCH_PERIOD,
            STOP_RAMP,
        )
        self._setting[loop.S_LOOKS], self._setting[loop.S_SHARE] = looks, CHATTER[1]
        self._setting[loop.S_SCAN_EVERY] = WARNING_SCAN
        self._setting[loop.S_DRIVE_PASSIVE] = float(actuate_wrist_roll)
        self._loop_arrays = (  # what ``run.run`` reads and writes of MuJoCo's, and its own
            d.site_xpos,
            d.site_xmat,
            d.qvel,
            d.qpos,
            d.xaxis,
            d.xanchor,
            d.subtree_com,
            d.xipos,
            d.geom_xpos,
            d.geom_xmat,
            d.ctrl,
            d.qfrc_applied,
            d.userdata,
            d.warning.number,
            self._plant._qpos_before,
            self._jac,
            self._jac_minv,
            master.dof_adr,
            master.actuator_ids,
            slave.dof_adr,
            slave.actuator_ids,
        )

    def _ramp_offset(self) -> None:
        """Move the mapping's offset one tick's worth toward a requested one."""
        if self._offset_goal is None:
            return
        gap = self._offset_goal - self._mapping.offset
        distance = float(np.linalg.norm(gap))
        stride = OFFSET_RATE * self._control_period
        arrived = distance <= stride
        offset = self._offset_goal if arrived else self._mapping.offset + gap * (stride / distance)
        with self._accounting():
            self._mapping = dataclasses.replace(self._mapping, offset=offset)
        if arrived:
            self._offset_goal = None

    def _tick(self) -> None:
        """One tick in Python, the law compiled (``tick.evaluate``): while a command ramps in."""
        self._ramp_offset()
        ev = self._current()
        plant = self._plant
        loop.hold_torques(plant, ev.out, self._actuate_wrist_roll)
        self._after_advance(ev, plant.advance(self._substeps))

    def _run(self, n: int) -> int:
        """Up to n ticks in one compiled call (``run.run``); returns how many were done. What
        the compiled loop leaves to Python (a reset, a warning, a watchdog's trip) is done
        here as ``_tick`` does it. The loop's state is in its arrays already (``_kept``):
        nothing is copied in or out."""
        if self._bag is None:  # after a command: the loop's parts anew
            self._bag = loop.Loop(
                self._loop_arrays,
                self._loop_walls,
                self._ints,
                self._parameters(),
                self._limit_pack,
                self._setting,
                self._keep,
                self._outs,
                self._watchdog.state,
                self._chatter,
                self._plant.counters,
            )
            self._call = entry_point(loop.run, n, *self._addresses, self._bag)
        m, d = self._addresses
        done, event = self._call(n, m, d, self._bag)
        if done:
            self._cache = None
        if event == DONE:
            return done
        if event == loop.SENSED:  # MuJoCo reset its data as it sensed: Python's tick sees it
            self._tick()
            return done + 1
        if event == loop.ADVANCED:  # MuJoCo reset or warned after the physics of a tick
            plant = self._plant  # the time the clock should be at, then what went wrong
            clock = plant._clock + self._substeps * plant.model.opt.timestep
            self._after_advance(self._wrap(), plant.advanced(clock))
            return done + 1
        trips = int(self._keep[loop.K_TRIPS])  # TRIPPED
        if trips & loop.TRIP_ENERGY:
            self._stop_energy()
        if trips & loop.TRIP_CHATTER:
            self._stop_chatter()
        return done

    def _after_advance(self, ev: _Evaluation, trouble: str | None) -> None:
        """The rest of a tick, after its physics: bookkeeping, the ramps, the watchdogs."""
        plant = self._plant
        if trouble is not None:
            self._sensed = False
            self.stop(
                f"{trouble} at t = {plant.time:.3f} s; the arms were put back where they"
                " were a tick before, at rest. Lower the gains, the walls' stiffness or"
                " the control period, then resume or reset"
            )
        self._faces = ev.faces
        advance(self._channel.arrays())
        self._rate_limited += ev.limit_flags & lo.LIMIT_TORQUE_RATE > 0
        self._previous = ev.out
        self._cache = None
        self._ready = self._sensed = False
        self._port_work += ev.port_work  # the tick before's, now that its motion is known
        self._power_in = self._energy_since_tick / self._control_period
        self._energy_since_tick = 0.0
        if self._wall_ramps:
            self._advance_ramps()
        if (
            self._stop is None
            and self._limits.watchdog
            and plant.time - self._watch_at >= WATCH_PERIOD - 1e-12
        ):
            dt = plant.time - self._watch_at
            self._watch()
            self._watch_chatter(dt)

    def _watch(self) -> None:
        """The energy watchdog's look: safe-stop if the loop made energy it was not given."""
        dt, self._watch_at = self._plant.time - self._watch_at, self._plant.time
        ev = self._current()
        terms = self._lyapunov(ev, kinetic=False)
        total = terms.total + float(ev.out[lo.O_CH_ENERGY])  # and what the channel's scheme holds
        stored = total
        if self._redundancy == "null_space":  # its projected elbow torque has no potential
            stored -= terms.elbow
        # The virtual elements' stored energy plus what they did on the arms, less what
        # the commands put in: constant for a passive law, rising if sampling makes energy.
        X = self._port_work + ev.port_work + stored - self._energy_in
        if self._watchdog.check(X, dt, total):
            self._stop_energy()

    def _stop_energy(self) -> None:
        lower = (
            "the gains or the control period"
            if self._channel.direct
            else (
                "the channel's delay (the paper's coupling is not passive across one; the schemes "
                "tdpa and wave are) or the gains"
                if self._channel.scheme == "none"
                else "the gains or the control period (the channel's scheme is passive; its sampling may "
                "not be)"
            )
        )
        self.stop(
            f"energy watchdog: the loop made {self._watchdog.excess:.3g} J it was not "
            f"given (limit {self._watchdog.limit:.3g} J) at t = {self._plant.time:.3f} s;"
            f" lower {lower}, then resume or reset"
        )

    def _stop_chatter(self) -> None:
        window, share = CHATTER
        self.stop(
            f"limit watchdog: the torques slewed at their rate limit on more than "
            f"{share:.0%} of the ticks for {window:g} s at t = {self._plant.time:.3f}"
            " s (the loop chatters against the motors' limits); lower the gains or"
            " the control period, then resume or reset"
        )

    def _watch_chatter(self, dt: float) -> None:
        """The second look: a loop far past its stability bound whose torques the motors'
        limits hold back. The port check above watches the law alone, and the limits hide
        such a loop from it (they, not the law, then put the energy in); but its torques
        then slew at their rate limit back and forth on nearly every tick (every gain at its
        maximum: on all of them), where ordinary motion meets that limit only now and then
        (``tests/test_safety.py`` and ``tests/test_watchdog.py`` run minutes of it without a
        stop). Stop when the torque-rate limit has acted on more than ``CHATTER[1]`` of the
        ticks for ``CHATTER[0]`` s."""
        ticks, self._rate_limited = self._rate_limited, 0
        if look_for_chatter(
            self._chatter,
            ticks * self._control_period / max(dt, 1e-12),
            self._chatter.size - 1,
            CHATTER[1],
        ):
            self._stop_chatter()
