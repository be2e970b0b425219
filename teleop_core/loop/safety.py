"""``Safety``: a ``Teleoperator``'s limits as the loop enforces them, its safe stop, and
both watchdogs' looks.

A part given the pair, the loop's data and the law (``snapshot.Snapshots``). It packs the
limits for ``safety.enforce`` with the brakes' damping kept stable sampled
(``pack_limits``), places a safe stop (``put_stop``, the body of the ``stop`` command),
and takes the watchdogs' looks every ``WATCH_PERIOD`` of simulated time: the energy
watchdog's (``watch``: did the loop make energy it was not given?) and the limit
watchdog's (``watch_chatter``). A look does not stop the loop itself: it returns why it
should stop, and the stepper (``stepping.Stepper``) issues the ``stop`` command, so that
a stop is journaled as the user's is. The watchdog's state lives in the loop's data,
where the compiled loop takes its looks too (``run.run``).
"""

from __future__ import annotations

import numpy as np

from teleop_core.kernel import layout as lo
from teleop_core.kernel import run as loop
from teleop_core.kernel.safety import look_for_chatter
from teleop_core.law.modes import NULL_SPACE, REDUNDANCIES
from teleop_core.loop.data import LoopData
from teleop_core.loop.pair import Pair
from teleop_core.loop.snapshot import Snapshots

__all__ = ["CHATTER", "SAMPLED_DAMPING", "Safety", "WATCH_PERIOD"]

SAMPLED_DAMPING = 0.5  # the largest B T / M of the limits' damping (stable below 2)
WATCH_PERIOD = 0.01  # s of simulated time between two looks of the energy watchdog
# The limit watchdog (``watch_chatter``): stop when the torque-rate limit acts on more
# than this share of the ticks (here 50%) for this long (s).
CHATTER = (0.1, 0.5)


class Safety:
    """The limits packed, the safe stop and the watchdogs' looks (the module docstring)."""

    def __init__(self, pair: Pair, data: LoopData, snapshots: Snapshots) -> None:
        self._pair, self._data, self._snapshots = pair, data, snapshots
        looks = max(1, round(CHATTER[0] / WATCH_PERIOD))
        data.chatter = np.zeros(looks + 1)  # the looks kept, then each one's rate-limited share
        setting = data.setting  # the compiled loop takes the watchdogs' looks too
        setting[loop.S_WATCH_PERIOD] = WATCH_PERIOD
        setting[loop.S_LOOKS], setting[loop.S_SHARE] = looks, CHATTER[1]

    def pack_limits(self) -> None:
        """The limits as ``safety.enforce`` reads them, with the brakes' and the safe stop's
        damping (N m s/rad) kept below ``SAMPLED_DAMPING M_jj / T`` so that it is stable
        sampled; and the compiled loop's settings that follow the timing and the limits."""
        data, plant = self._data, self._pair.plant
        lim = data.limits.pack()
        master, slave = plant.master, plant.slave
        plant.sense()  # the mass matrix at this instant (idempotent between ticks)
        inertia = np.concatenate((np.diag(master.mass_matrix()), np.diag(slave.mass_matrix())))
        stable = SAMPLED_DAMPING * inertia / data.control_period
        nm, nj = master.n, master.n + slave.n  # both arms' joints, the master's first
        damp = lim[lo.L_DAMP : lo.L_DAMP + nj]
        np.minimum(damp, stable, out=damp)
        # The law's port is every joint it computes a torque for, the passive roll's too:
        # the coupling's energy moves with that joint whether or not the plant applies the
        # torque (dropping it acts after the law, like the limits). Left out, the roll's
        # motion winding the coupling spring read as energy the law made.
        lim[lo.L_PORT : lo.L_PORT + nm] = 1.0
        lim[lo.L_PORT + nm : lo.L_PORT + nj] = data.gains.alpha
        data.limit_pack, data.bag = lim, None  # the loop's parts anew
        data.hand_peak = np.array([data.limits.hand_force, data.limits.hand_moment])
        setting = data.setting  # and the compiled loop's timing and watchdog settings
        setting[loop.S_T], setting[loop.S_SUBSTEPS] = data.control_period, data.substeps
        setting[loop.S_TIMESTEP] = data.timestep
        setting[loop.S_WATCH] = float(data.limits.watchdog)

    def put_stop(self, why: str) -> None:
        """Safe-stop (the ``stop`` command's body): damp both arms and ramp every stiffness
        to zero over ``STOP_RAMP``; a second stop keeps the first's why and when."""
        data = self._data
        if data.stop is None:
            data.stop = (why, self._pair.plant.time)
            self.pack_limits()
            data.invalidate()

    def due(self) -> bool:
        """Whether the watchdogs look at this tick's end: running, watched, and
        ``WATCH_PERIOD`` since their last look."""
        data = self._data
        return (
            data.stop is None
            and data.limits.watchdog
            and self._pair.plant.time - data.watch_at >= WATCH_PERIOD - 1e-12
        )

    def watch(self) -> str | None:
        """The energy watchdog's look: why to safe-stop if the loop made energy it was not
        given, else None."""
        data, plant, snapshots = self._data, self._pair.plant, self._snapshots
        dt, data.watch_at = plant.time - data.watch_at, plant.time
        ev = snapshots.current()
        terms = snapshots.lyapunov(ev, kinetic=False)
        total = terms.total + float(ev.out[lo.O_CH_ENERGY])  # and what the channel's scheme holds
        stored = total
        # (the null space's projected elbow torque has no potential)
        if REDUNDANCIES.code(data.redundancy) == NULL_SPACE:
            stored -= terms.elbow
        # The virtual elements' stored energy plus what they did on the arms, less what
        # the commands put in: constant for a passive law, rising if sampling makes energy.
        X = data.port_work + ev.port_work + stored - data.energy_in
        return self.energy_trip() if data.watchdog.check(X, dt, total) else None

    def energy_trip(self) -> str:
        """Why the energy watchdog stops the loop, and what to lower."""
        data, channel = self._data, self._data.channel
        lower = (
            "the gains or the control period"
            if channel.direct
            else (
                "the channel's delay (the paper's coupling is not passive across one; the schemes "
                "tdpa and wave are) or the gains"
                if channel.scheme == "none"
                else "the gains or the control period (the channel's scheme is passive; its sampling may "
                "not be)"
            )
        )
        return (
            f"energy watchdog: the loop made {data.watchdog.excess:.3g} J it was not "
            f"given (limit {data.watchdog.limit:.3g} J) at t = {self._pair.plant.time:.3f} s;"
            f" lower {lower}, then resume or reset"
        )

    def chatter_trip(self) -> str:
        """Why the limit watchdog stops the loop."""
        window, share = CHATTER
        return (
            f"limit watchdog: the torques slewed at their rate limit on more than "
            f"{share:.0%} of the ticks for {window:g} s at t = {self._pair.plant.time:.3f}"
            " s (the loop chatters against the motors' limits); lower the gains or"
            " the control period, then resume or reset"
        )

    def watch_chatter(self, dt: float) -> str | None:
        """The second look: a loop far past its stability bound whose torques the motors'
        limits hold back. The port check above watches the law alone, and the limits hide
        such a loop from it (they, not the law, then put the energy in); but its torques
        then slew at their rate limit back and forth on nearly every tick (every gain at its
        maximum: on all of them), where ordinary motion meets that limit only now and then
        (``tests/test_safety.py`` and ``tests/test_watchdog.py`` run minutes of it without a
        stop). Why to stop when the torque-rate limit has acted on more than ``CHATTER[1]``
        of the ticks for ``CHATTER[0]`` s, else None."""
        data = self._data
        ticks, data.rate_limited = data.rate_limited, 0
        chatter = data.chatter
        if look_for_chatter(
            chatter,
            ticks * data.control_period / max(dt, 1e-12),
            chatter.size - 1,
            CHATTER[1],
        ):
            return self.chatter_trip()
        return None
