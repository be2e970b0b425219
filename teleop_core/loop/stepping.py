"""``Stepper``: how a ``Teleoperator`` steps: stretches of ticks in the compiled loop
(``run.run``), one tick in Python while a command ramps in or MuJoCo's trouble is to be
reported, and what a tick leaves to Python (the watchdogs' stops, a reset MuJoCo made).

A part given the pair, the loop's data (whose buffers the compiled loop reads and
writes), the law (``snapshot.Snapshots``), the walls and the workspace (their ramps, a
tick at a time), the safety part (the watchdogs' looks) and ``stop``, the journaled
``stop`` command that a trip issues. Its own state is what it hands the compiled loop:
MuJoCo's arrays it reads and writes (``loop_arrays``) and the entry point of its last
call. The ``run.Loop`` of that call is the data's (``LoopData.bag``): a command that
changes one of its parts drops it, and the next call makes it again.
"""

from __future__ import annotations

from collections.abc import Callable

from teleop_core.arms.plant import WARNING_SCAN
from teleop_core.channel.link import advance
from teleop_core.compiled import entry_point
from teleop_core.kernel import layout as lo
from teleop_core.kernel import run as loop
from teleop_core.kernel.evaluation import Evaluation
from teleop_core.kernel.run import DONE
from teleop_core.loop.data import LoopData
from teleop_core.loop.pair import Pair
from teleop_core.loop.safety import CHATTER, WATCH_PERIOD, Safety
from teleop_core.loop.snapshot import STOP_RAMP, Snapshots
from teleop_core.loop.walls import Walls
from teleop_core.loop.workspace import OFFSET_RATE, Workspace

__all__ = ["CHATTER", "OFFSET_RATE", "STOP_RAMP", "Stepper", "WATCH_PERIOD"]


def _unbuilt(*args: object) -> tuple[int, int]:
    raise AssertionError("the compiled loop's entry point is made with its first parts")


class Stepper:
    """The loop's ticks, compiled or in Python (the module docstring)."""

    def __init__(
        self,
        pair: Pair,
        data: LoopData,
        snapshots: Snapshots,
        walls: Walls,
        workspace: Workspace,
        safety: Safety,
        stop: Callable[[str], None],
        drive_passive: bool,
    ) -> None:
        self._pair, self._data, self._snapshots = pair, data, snapshots
        self._walls, self._workspace, self._safety, self._stop = walls, workspace, safety, stop
        self._drive_passive = drive_passive
        setting = data.setting  # the watchdogs' settings are ``Safety``'s
        setting[loop.S_STOP_RAMP] = STOP_RAMP
        setting[loop.S_SCAN_EVERY] = WARNING_SCAN
        setting[loop.S_DRIVE_PASSIVE] = float(drive_passive)
        plant = pair.plant
        d, master, slave = plant.data, plant.master, plant.slave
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
            plant._qpos_before,
            data.jac,
            data.jac_minv,
            master.dof_adr,
            master.actuator_ids,
            slave.dof_adr,
            slave.actuator_ids,
        )
        self._call: Callable[..., tuple[int, int]] = _unbuilt  # ``run``'s entry point

    def tick(self) -> None:
        """One tick in Python, the law compiled (``tick.evaluate``): while a command ramps in."""
        self._workspace.ramp_offset()
        ev = self._snapshots.current()
        plant = self._pair.plant
        loop.hold_torques(plant, ev.out, self._drive_passive)
        self._after_advance(ev, plant.advance(self._data.substeps))

    def run(self, n: int) -> int:
        """Up to n ticks in one compiled call (``run.run``); returns how many were done. What
        the compiled loop leaves to Python (a reset, a warning, a watchdog's trip) is done
        here as ``tick`` does it. The loop's state is in its arrays already (``LoopData``'s
        kept numbers): nothing is copied in or out."""
        data = self._data
        bag = data.bag
        if bag is None:  # after a command: the loop's parts anew
            bag = data.bag = loop.Loop(
                self._loop_arrays,
                data.wall_forms.loop,
                self._pair.ints,
                self._snapshots.parameters(),
                data.limit_pack,
                data.setting,
                data.keep,
                data.outs,
                data.watchdog.state,
                data.chatter,
                self._pair.plant.counters,
            )
            self._call = entry_point(loop.run, n, *data.addresses, bag)
        m, d = data.addresses
        done, event = self._call(n, m, d, bag)
        if done:
            data.cache = None
        if event == DONE:
            return done
        if event == loop.SENSED:  # MuJoCo reset its data as it sensed: Python's tick sees it
            self.tick()
            return done + 1
        if event == loop.ADVANCED:  # MuJoCo reset or warned after the physics of a tick
            plant = self._pair.plant  # the time the clock should be at, then what went wrong
            clock = plant._clock + data.substeps * plant.model.opt.timestep
            self._after_advance(self._snapshots.wrap(), plant.advanced(clock))
            return done + 1
        trips = int(data.keep[loop.K_TRIPS])  # TRIPPED
        if trips & loop.TRIP_ENERGY:
            self._stop(self._safety.energy_trip())
        if trips & loop.TRIP_CHATTER:
            self._stop(self._safety.chatter_trip())
        return done

    def _after_advance(self, ev: Evaluation, trouble: str | None) -> None:
        """The rest of a tick, after its physics: bookkeeping, the ramps, the watchdogs."""
        data, plant, safety = self._data, self._pair.plant, self._safety
        if trouble is not None:
            data.sensed = False
            self._stop(
                f"{trouble} at t = {plant.time:.3f} s; the arms were put back where they"
                " were a tick before, at rest. Lower the gains, the walls' stiffness or"
                " the control period, then resume or reset"
            )
        self._walls.faces = ev.faces
        advance(data.channel.arrays())
        data.rate_limited += ev.limit_flags & lo.LIMIT_TORQUE_RATE > 0
        data.previous = ev.out
        data.cache = None
        data.ready = data.sensed = False
        data.port_work += ev.port_work  # the tick before's, now that its motion is known
        data.power_in = data.energy_since_tick / data.control_period
        data.energy_since_tick = 0.0
        if self._walls.ramps:
            self._walls.advance_ramps()
        if safety.due():
            dt = plant.time - data.watch_at
            why = safety.watch()
            if why is not None:
                self._stop(why)
            why = safety.watch_chatter(dt)
            if why is not None:
                self._stop(why)
