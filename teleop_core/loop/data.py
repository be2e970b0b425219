"""``LoopData``: what a ``Teleoperator``'s parts share, the settings in force and the
compiled loop's buffers, in named fields.

The loop splits as Pinocchio splits a ``Model`` from its ``Data``: the pair of arms and
their plant (``pair.Pair``) do not change after they are made; everything that does, and
that more than one part reads or writes, is here. The settings in force (the timing,
gains, limits, modes, mapping and channel) are written by the commands
(``commands.Settings``, ``workspace.Workspace``) and read by the law
(``snapshot.Snapshots``); the compiled loop's buffers (``run.Loop``'s arrays) are written
by the loop (``stepping.Stepper``) and by the law evaluated in Python, so that the loop's
next tick applies it as it is. What a part keeps for itself (the walls and their slots,
the journal, the owner's queue) is that part's, not here.

A number the compiled loop carries from call to call (``run.K_*``: the port work, the
watchdog's last look, the commands' energy, whether this instant's law is in the
buffers) lives only in ``keep``; its field here is a property over that array, so that a
call of ``step`` copies nothing in or out.
"""

from __future__ import annotations

from collections.abc import Callable
from typing import NamedTuple

import numpy as np

from teleop_core.arms.limits import Limits
from teleop_core.arms.plant import Plant
from teleop_core.channel.link import Channel
from teleop_core.kernel import layout as lo
from teleop_core.kernel import run as loop
from teleop_core.kernel.evaluation import Evaluation
from teleop_core.kernel.safety import Watchdog
from teleop_core.law.fixtures import Fixture, FixtureArrays
from teleop_core.law.gains import Gains
from teleop_core.law.modes import ORIENTATIONS
from teleop_core.loop.state import Names
from teleop_core.math.mapping import WorkspaceMapping

__all__ = ["LoopData", "WallForms"]


def _kept(index: int, kind: Callable[[float], float] = float) -> property:
    """A number the compiled loop carries from call to call (``run.K_*``), kept only in its
    array ``keep``."""
    return property(
        lambda self: kind(self.keep[index]),
        lambda self, value: self.keep.__setitem__(index, value),
    )


class WallForms(NamedTuple):
    """The walls in the forms the compiled tick reads (``walls.Walls.rebuild`` stacks them;
    the law and the loop read them)."""

    ids: list[int]  # the wall id of each box row (the contact broad phase's)
    fixtures: tuple[Fixture, ...]  # the artificial walls, in the slave's base frame
    fixture_ids: list[int]  # the wall id of each fixture row
    # what ``run.Loop`` and ``tick.evaluate`` take: the fixtures' arrays, the faces held
    # (the compiled loop's copy), the faces held this tick, the active walls, the slave's
    # shapes, the boxes, the contact buffers and the channel's arrays
    loop: tuple
    names: Names  # what a snapshot's contact rows name

    @property
    def fixture_arrays(self) -> FixtureArrays:
        return self.loop[0]

    @property
    def faces(self) -> np.ndarray:
        """(k, 2): the axis and sign of the face each artificial box holds (axis -1: none)."""
        return self.loop[1]

    @property
    def active(self) -> np.ndarray:
        return self.loop[3]

    @property
    def shapes(self) -> tuple:
        return self.loop[4]

    @property
    def boxes(self) -> tuple:
        return self.loop[5]

    @property
    def contacts(self) -> tuple:
        """The contact buffers: wall rows, shape rows, points, forces, depths."""
        return self.loop[6]


class LoopData:
    """The settings in force and the compiled loop's buffers of one loop (the module
    docstring); made from its plant, filled by ``Teleoperator.__init__``."""

    # set by ``Teleoperator.__init__`` before anything reads them
    limits: Limits
    mapping: WorkspaceMapping
    channel: Channel
    wall_forms: WallForms  # ``walls.Walls.rebuild``'s

    # the numbers the compiled loop carries (``run.K_*``)
    port_work = _kept(loop.K_PORT)  # J the virtual elements did on the arms (``enforce``)
    rate_limited = _kept(loop.K_RATE, int)  # ticks since the last look the rate limit acted
    watch_at = _kept(loop.K_WATCH_AT)  # s: the energy watchdog's last look
    energy_in = _kept(loop.K_ENERGY_IN)  # J the commands put in
    energy_since_tick = _kept(loop.K_SINCE)  # J the commands put in since the last tick
    power_in = _kept(loop.K_POWER)  # W: the commands' energy in the last tick over T
    # the buffers hold this instant's law (``Snapshots.current``), at MuJoCo's kinematics
    # of this instant (``Snapshots.ensure_sensed``)
    ready = _kept(loop.K_EVALUATED, bool)
    sensed = _kept(loop.K_SENSED, bool)

    def __init__(self, plant: Plant) -> None:
        nv = plant.model.nv
        # the settings in force (``Teleoperator.__init__`` sets them, the commands change them)
        self.control_period = 0.0  # s, T
        self.substeps = 0  # physics steps a tick
        self.timestep = 0.0  # s, one physics step
        self.gains: Gains = Gains()
        self.orientation = ORIENTATIONS.default
        self.redundancy = "elbow"
        self.limit_pack = np.zeros(0)  # the limits as ``safety.enforce`` reads them
        self.hand_peak = np.zeros(2)  # N, N m: the hand's peak force and moment
        # the operator's: the hand's target x_des (world m, wxyz) and its home, the
        # elbow's target (the slave's base frame, m), an offset being ramped in, the
        # clutch's hold (x_c, q_c) or None
        self.target_position = np.zeros(3)
        self.target_wxyz = np.array([1.0, 0.0, 0.0, 0.0])
        self.hand_home = (self.target_position, self.target_wxyz)
        self.elbow_target = np.zeros(3)
        self.offset_goal: np.ndarray | None = None
        self.hold: tuple[np.ndarray, np.ndarray] | None = None
        # the compiled loop's buffers (``run.run``)
        self.keep = np.zeros(loop.K_SIZE)  # what it carries from call to call (``K_*``)
        self.outs = np.zeros((2, lo.O_SIZE))  # this tick's output and the last tick's
        self.setting = np.zeros(loop.S_SIZE)  # its settings (``S_*``)
        self.jac = np.zeros((15, nv))  # the sites' Jacobians
        self.jac_minv = np.zeros((6, nv))  # the slave tool's J M^-1 (the null-space mode)
        self.qd_full, self.M_qd = np.zeros(nv), np.zeros(nv)  # the snapshot's kinetic energy
        self.addresses = plant.model._address, plant.data._address
        self.chatter = np.zeros(1)  # the limit watchdog's looks (``safety.CHATTER``)
        self._watchdog = Watchdog()
        self._stopped: tuple[str, float] | None = None
        self.stop = None
        # made again after a command: the law's parameters (``parameters.pack``), the law
        # at this instant, and the ``run.Loop`` of the last call
        self.params: np.ndarray | None = None
        self.cache: Evaluation | None = None
        self.bag: loop.Loop | None = None
        self.ticks = 0  # ticks run since the loop was made

    def invalidate(self) -> None:
        """After a command: the law at this instant, its parameters and the loop's parts
        are made again when next needed."""
        self.cache = None
        self.ready = False
        self.params = self.bag = None

    @property
    def stop(self) -> tuple[str, float] | None:
        """(why, when) of a safe stop, or None; the loop reads when (``K_STOP_AT``)."""
        return self._stopped

    @stop.setter
    def stop(self, stop: tuple[str, float] | None) -> None:
        self._stopped = stop
        self.keep[loop.K_STOP_AT] = np.nan if stop is None else stop[1]

    @property
    def watchdog(self) -> Watchdog:
        """The energy watchdog (``kernel.safety.Watchdog``); the loop reads its state."""
        return self._watchdog

    @watchdog.setter
    def watchdog(self, watchdog: Watchdog) -> None:
        self._watchdog, self.bag = watchdog, None

    def rearm(self) -> None:
        """Both watchdogs start afresh (the energy watchdog's and the limit watchdog's looks)."""
        self._watchdog.rearm()
        self.chatter[:] = 0.0

    @property
    def previous(self) -> np.ndarray | None:
        """The last tick's output (the torques applied), in the loop's buffer, or None."""
        keep = self.keep
        return self.outs[int(keep[loop.K_PREVIOUS])] if keep[loop.K_HAS_PREVIOUS] else None

    @previous.setter
    def previous(self, out: np.ndarray | None) -> None:
        keep = self.keep
        if out is not None:
            self.outs[int(keep[loop.K_PREVIOUS])] = out
        keep[loop.K_HAS_PREVIOUS] = float(out is not None)

    @property
    def out_now(self) -> np.ndarray:
        """The loop's buffer of this instant's output (the other holds the last tick's)."""
        return self.outs[1 - int(self.keep[loop.K_PREVIOUS])]

    @property
    def clutched(self) -> bool:
        return self.hold is not None
