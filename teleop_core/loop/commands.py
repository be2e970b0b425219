"""The settings commands of a ``Teleoperator``: the hand's target, gains, limits, the safe
stop, the timing, the channel and the modes (the mapping, the elbow's target and the
clutch are ``loop_workspace``'s).

A mixin of ``Teleoperator`` (``teleop_core.loop.teleoperator``), which owns the state these
methods read and write. Each public method validates its input in full on the caller's
thread (bad input raises ``ValueError`` there, and nothing is queued or changed), then
hands the checked values to its ``@command`` (``teleop_core.loop.owner``): that runs at the
next tick boundary with the loop's lock held, checks only what depends on the state
then, and counts the jump of the Lyapunov function it causes as energy put in
(``_accounting``).
"""

from __future__ import annotations

import contextlib
import dataclasses

import numpy as np

from teleop_core.arms.limits import Limits
from teleop_core.channel.link import Channel
from teleop_core.channel.settings import channel_settings
from teleop_core.checks import (
    choice,
    finite_vector,
    timing,
)
from teleop_core.errors import ConfigError
from teleop_core.kernel import layout as lo
from teleop_core.kernel import run as loop
from teleop_core.law import modes
from teleop_core.law.gains import Gains
from teleop_core.law.modes import ORIENTATIONS, REDUNDANCIES
from teleop_core.loop.owner import command
from teleop_core.math import euler_parameters as ep

__all__ = ["SettingCommands"]

SAMPLED_DAMPING = 0.5  # the largest B T / M of the limits' damping (stable below 2)


class SettingCommands:
    """``Teleoperator``'s settings commands (a mixin)."""

    def set_hand_target(self, position, wxyz) -> None:
        """Move the hand's target pose ``x_des`` (world m, wxyz); effective at the next tick.

        The target must lie in the master's working volume: within 3 times the master's
        reach of its base (``WORKING_VOLUME``)."""
        p = finite_vector(position, "position", 3)
        q = finite_vector(wxyz, "wxyz", 4)
        if not np.any(q):
            raise ConfigError(f"wxyz must have nonzero norm (a unit quaternion), got {q.tolist()}")
        q = ep.canonical(q)  # overflow-safe; checked in full before anything is stored
        self._check_in_volume(p, self._plant.master, "hand", "position")
        self._put_hand_target(p, q)

    @command
    def _put_hand_target(self, p, q) -> None:
        before = self._hand_potential()
        self._target_position, self._target_wxyz = p, q
        # Moving x_des does work on the hand's spring: exactly this jump of L.
        added = self._hand_potential() - before
        self._energy_in += added
        self._energy_since_tick += added
        if self._params is None:
            self._invalidate()
            return
        # The compiled loop reads x_des and q_des from its parameters by reference: they
        # move in place, and the loop's parts stay built (a tick after a target command
        # cost 440 us with the rebuild, 158 us without: the bench's recording line).
        x, q = self._target_in_master_base()
        self._params[lo.P_XDES : lo.P_XDES + 3] = x
        self._params[lo.P_QDES : lo.P_QDES + 4] = q
        self._cache = None
        self._ready = False

    @contextlib.contextmanager
    def batch(self):
        """``with tele.batch():`` the commands given inside take effect together, at the
        same tick boundary (no tick runs between them): they run at once on this thread,
        the loop held meanwhile (``teleop_core.loop.owner``)."""
        self._check_accepted()
        with self._lock:
            self._held.depth = getattr(self._held, "depth", 0) + 1
            try:
                yield
            finally:
                self._held.depth -= 1

    def set_gains(self, **fields) -> Gains:
        """Change any gains by name (e.g. ``alpha=1.0, K_ps=3000``); returns the new ``Gains``."""
        unknown = sorted(set(fields) - set(Gains.field_names()))
        if unknown:
            raise ConfigError(f"unknown gain(s) {unknown}; valid: {list(Gains.field_names())}")
        dataclasses.replace(self._gains, **fields)  # each value checked, here
        return self._put_gains(fields)

    @command
    def _put_gains(self, fields) -> Gains:
        gains = dataclasses.replace(self._gains, **fields)  # with the gains at the boundary
        with self._accounting():
            self._gains = gains
            self._cache_gains()
            self._pack_limits()
        return gains

    def set_limits(self, **fields) -> Limits:
        """Change any limits by name (``teleop_core.arms.limits.Limits``, e.g.
        ``reflected_force=15.0``); returns the new ``Limits``."""
        unknown = sorted(set(fields) - set(Limits.field_names()))
        if unknown:
            raise ConfigError(f"unknown limit(s) {unknown}; valid: {list(Limits.field_names())}")
        self._fitting(dataclasses.replace(self._limits, **fields))  # each value checked, here
        return self._put_limits(fields)

    def _fitting(self, limits: Limits) -> None:
        """Refuse limits with a number per joint for other arms than the plant's."""
        for arm, name in ((self._plant.master, "master"), (self._plant.slave, "slave")):
            if len(getattr(limits, f"torque_{name}")) != arm.n:
                raise ConfigError(
                    f"torque_{name} and velocity_{name} must be {arm.n} numbers "
                    f"(the {name}'s joints)"
                )

    @command
    def _put_limits(self, fields) -> Limits:
        limits = dataclasses.replace(self._limits, **fields)
        with self._accounting():  # the hand's peak shapes its springs' potential
            self._limits = limits
            self._pack_limits()
        if "watchdog" in fields:  # its looks start afresh from here
            self._watchdog.rearm()
            self._chatter[:] = 0.0
            self._watch_at = self._plant.time
        return limits

    def stop(self, why: str = "stopped by the user") -> None:
        """Safe-stop: damp both arms, ramp every stiffness to zero over ``STOP_RAMP`` and
        hold; ``resume`` or ``reset`` recovers."""
        if not isinstance(why, str):
            raise ConfigError(f"why must be text, got {why!r}")
        self._put_stop(why)

    @command
    def _put_stop(self, why: str) -> None:
        if self._stop is None:
            self._stop = (why, self._plant.time)
            self._pack_limits()
            self._invalidate()

    @command
    def resume(self) -> None:
        """Leave a safe stop where the arms are: the mapping is re-indexed onto the slave's
        pose and the hand's target put on the master's, so nothing jumps."""
        if self._stop is None:
            return
        self._stop = None
        self._hold = None
        self._ensure_sensed()
        master, slave = self._plant.master, self._plant.slave
        x_s, q_s = slave.tool_pose()
        self._index_onto(x_s, q_s)
        x_m, q_m = master.tool_pose()
        R_b = master.base_rotation
        self.set_hand_target(
            master.base_position + R_b @ x_m, ep.from_matrix(R_b @ ep.to_matrix(q_m))
        )
        self._watchdog.rearm()
        self._chatter[:] = 0.0
        self._invalidate()

    def set_control_period(self, control_period: float, substeps: int | None = None) -> None:
        """Set T (s, 0.2 to 20 ms) and optionally the physics substeps per tick."""
        self._put_control_period(*timing(control_period, substeps))

    @command
    def _put_control_period(self, control_period: float, substeps: int) -> None:
        self._set_timing(control_period, substeps)
        self._channel = Channel(**self._channel.settings, control_period=control_period)
        self._rebuild_walls()  # the artificial walls' guard damping depends on T
        self._pack_limits()  # and so does the largest stable damping

    def set_channel(
        self,
        delay: float = 0.0,
        jitter: float = 0.0,
        loss: float = 0.0,
        scheme: str = "none",
        seed: int = 0,
        impedance=None,
        drift_rate: float = 2.0,
    ) -> dict:
        """Put a network between the two sides (``teleop_core.channel.link``): a one-way
        ``delay`` (s, 0 to 2, the same each way), ``jitter`` (s: the standard deviation of
        each message's delay about it; never reordered), ``loss`` (the probability that a
        message is dropped, 0 to 0.5; the receiver holds the last one), the ``scheme`` of
        its ports (a name of ``channel.schemes.SCHEMES``: none, the paper's coupling; TDPA,
        ``teleop_core.channel.tdpa``; wave variables, ``teleop_core.channel.wave``, with its
        ``impedance`` (b, b_rot), None for the coupling's dampers), the schemes' ``drift_rate`` (1/s), and the ``seed`` of its
        random draws. The channel starts empty: each side holds the first message sent
        to it until the next arrives. Returns the settings; ``set_channel()`` is the
        paper's direct link again."""
        settings = channel_settings(delay, jitter, loss, scheme, seed, impedance, drift_rate)
        self._put_channel(settings)
        return settings

    @command
    def _put_channel(self, settings: dict) -> None:
        with self._accounting():
            self._channel = Channel(**settings, control_period=self._control_period)
            self._rebuild_walls()  # the compiled loop's bag holds the channel's arrays
            self._watchdog.rearm()

    def set_mode(self, orientation: str | None = None, redundancy: str | None = None) -> None:
        """Switch the orientation error or the redundancy resolution at run time."""
        if orientation is not None:
            choice(orientation, "orientation", ORIENTATIONS)
        if redundancy is not None:
            modes.redundancy(self._plant.slave, REDUNDANCIES.check(redundancy))
        self._put_mode(orientation, redundancy)

    @command
    def _put_mode(self, orientation: str | None, redundancy: str | None) -> None:
        with self._accounting():
            self._orientation = orientation or self._orientation
            self._redundancy = redundancy or self._redundancy
            # What the watchdog counts as stored depends on the modes: start it afresh.
            self._watchdog.rearm()
            self._chatter[:] = 0.0

    def _set_timing(self, control_period, substeps) -> None:
        control_period, substeps = timing(control_period, substeps)
        self._control_period, self._substeps = control_period, substeps
        self._timestep = self._control_period / self._substeps  # s, one physics step
        self._plant.model.opt.timestep = self._timestep

    def _pack_limits(self) -> None:
        """The limits as ``safety.enforce`` reads them, with the brakes' and the safe stop's
        damping (N m s/rad) kept below ``SAMPLED_DAMPING M_jj / T`` so that it is stable
        sampled; and the compiled loop's settings that follow the timing and the limits."""
        lim = self._limits.pack()
        master, slave = self._plant.master, self._plant.slave
        self._plant.sense()  # the mass matrix at this instant (idempotent between ticks)
        inertia = np.concatenate((np.diag(master.mass_matrix()), np.diag(slave.mass_matrix())))
        stable = SAMPLED_DAMPING * inertia / self._control_period
        nm, nj = master.n, master.n + slave.n  # both arms' joints, the master's first
        damp = lim[lo.L_DAMP : lo.L_DAMP + nj]
        np.minimum(damp, stable, out=damp)
        # The law's port is every joint it computes a torque for, the passive roll's too:
        # the coupling's energy moves with that joint whether or not the plant applies the
        # torque (dropping it acts after the law, like the limits). Left out, the roll's
        # motion winding the coupling spring read as energy the law made.
        lim[lo.L_PORT : lo.L_PORT + nm] = 1.0
        lim[lo.L_PORT + nm : lo.L_PORT + nj] = self._gains.alpha
        self._limit_pack, self._bag = lim, None  # the loop's parts anew
        self._hand_peak = np.array([self._limits.hand_force, self._limits.hand_moment])
        setting = self._setting  # and the compiled loop's timing and watchdog settings
        setting[loop.S_T], setting[loop.S_SUBSTEPS] = self._control_period, self._substeps
        setting[loop.S_TIMESTEP] = self._timestep
        setting[loop.S_WATCH] = float(self._limits.watchdog)
