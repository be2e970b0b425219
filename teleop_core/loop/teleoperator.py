"""``Teleoperator``: the paper's complete bilateral stiffness-control loop, headless.

Each control tick (period T, default 1 ms) reads the plant, runs both stiffness
controllers (eqs 16-17), the redundancy torque (eq 15), the operator's hand (eq 24),
the environment walls (eq 28) and the artificial walls (``fixtures``), holds the
torques for ``substeps`` physics steps, and counts the energy put in. ``state``
returns an immutable snapshot with the Lyapunov function (eq 22) at that instant.

    from teleop_core import Teleoperator
    tele = Teleoperator()
    p = tele.state.hand_target_position
    tele.set_hand_target(p + [0.05, 0, 0], tele.state.hand_target_wxyz)
    tele.step(2000)                       # 2 s
    print(tele.state.error, tele.state.lyapunov)

Commands may come from another thread while one thread steps; they take effect at
the next tick boundary. Bad input raises ``ValueError`` on the caller's thread, before
anything is queued, and changes nothing. Every
command that changes L at once (a new target, gains, a wall, a mode, the mapping)
adds that change to ``energy_in``, so ``L - L(0) <= energy_in`` is the passivity test.

``Teleoperator`` is a facade over parts that it makes and owns, each with its own state
and a small public interface, given what it needs and reading no other's private names:

- ``pair.Pair``: the two arms and their plant, which do not change once made;
- ``data.LoopData``: the settings in force and the compiled loop's buffers, the numbers
  that several parts write (as Pinocchio's ``Data`` beside its ``Model``);
- ``snapshot.Snapshots``: the law at this instant, its Lyapunov function, the ``State``;
- ``walls.Walls``, ``workspace.Workspace``, ``commands.Settings``, ``safety.Safety``:
  the commands' checks and bodies, by concern;
- ``stepping.Stepper``: the compiled loop's stretches of ticks and the Python tick;
- ``owner.Ownership``: the loop's lock, its owner thread and the queue of commands;
- ``journal.Journal``: the journal of commands and the recordings.

A command is two methods here: the public one checks its input in full (the part's
``check_*``) and calls its ``@command`` (``owner.command``), named as the journal and a
recording's replay know it (``record.format.COMMANDS``), which runs the part's body at
the next tick boundary. The facade holds nothing but its parts (and, for
``step``, the lock and a tuple of the parts it reads).
"""

from __future__ import annotations

import contextlib
import threading
from collections.abc import Sequence
from pathlib import Path
from typing import TYPE_CHECKING, TypedDict

import numpy as np
from numpy.typing import ArrayLike

from teleop_core.arms.limits import Limits
from teleop_core.arms.plant import Plant
from teleop_core.channel.link import Channel, advance
from teleop_core.channel.settings import channel_mapping, channel_settings
from teleop_core.checks import CONTROL_PERIOD_RANGE as CONTROL_PERIOD_RANGE  # re-exported
from teleop_core.checks import choice, finite_vector, timing
from teleop_core.errors import ConfigError
from teleop_core.law.gains import Gains
from teleop_core.law.modes import ORIENTATIONS as ORIENTATIONS  # re-exported
from teleop_core.law.modes import REDUNDANCIES as REDUNDANCIES  # re-exported
from teleop_core.law.walls import Wall
from teleop_core.loop.commands import Settings, set_timing
from teleop_core.loop.data import LoopData
from teleop_core.loop.journal import Journal
from teleop_core.loop.owner import Ownership, command
from teleop_core.loop.pair import Pair
from teleop_core.loop.safety import Safety
from teleop_core.loop.snapshot import STOP_RAMP as STOP_RAMP  # re-exported
from teleop_core.loop.snapshot import BodyPoses, Snapshots
from teleop_core.loop.state import State, frozen
from teleop_core.loop.stepping import Stepper
from teleop_core.loop.walls import GUARD_DAMPING as GUARD_DAMPING  # re-exported
from teleop_core.loop.walls import WALL_RAMP as WALL_RAMP  # re-exported
from teleop_core.loop.walls import WORKING_VOLUME as WORKING_VOLUME  # re-exported
from teleop_core.loop.walls import Walls
from teleop_core.loop.workspace import Workspace, home_mapping
from teleop_core.math import euler_parameters as ep
from teleop_core.math.mapping import WorkspaceMapping
from teleop_core.record import recording as rec
from teleop_core.record.loop_factory import LOOP
from teleop_core.record.replay import Replayer
from teleop_core.record.scene_file import scene_to_json

if TYPE_CHECKING:  # (typing.Unpack is Python 3.11's; the annotations are not evaluated)
    from typing import Unpack

__all__ = ["OPTIONS", "ORIENTATIONS", "REDUNDANCIES", "Options", "Teleoperator"]

CHUNK = 64  # ticks ``step`` runs compiled before it lets a waiting command in


class Options(TypedDict, total=False):
    """``Teleoperator``'s options after the scene, the gains and the arms (the class
    docstring says what each does); ``OPTIONS`` holds their defaults."""

    control_period: float
    substeps: int | None
    scale: float | None
    actuate_wrist_roll: bool
    orientation: str
    redundancy: str | None
    max_walls: int
    channel: dict | None


OPTIONS: Options = {
    "control_period": 1e-3,
    "substeps": None,
    "scale": None,
    "actuate_wrist_roll": False,
    "orientation": ORIENTATIONS.default,
    "redundancy": None,
    "max_walls": 16,
    "channel": None,
}


@LOOP.register
class Teleoperator:
    """The bilateral loop: a master, a slave, the hand, walls, monitors.

    Options: ``master`` and ``slave`` (an arm of ``teleop_core.arms.library.available()``, a JSON
    table's or an MJCF file's path; default ``assets.DEFAULT_PAIR``, the paper's pair) or ``scene`` (an MJCF path of both, with ``master_``/``slave_`` prefixes),
    ``gains`` (``Gains``; default derived from the pair, ``gains.for_arms``),
    ``control_period`` (s, in [0.2, 20] ms), ``substeps`` (physics steps per tick,
    default the fewest that keep the physics step <= 0.5 ms), ``scale`` (position scale s
    of the workspace mapping; default from the ratio of the reaches, ``arms.reach_scale``),
    ``actuate_wrist_roll`` (drive an arm's joints without a motor too, such as a
    replica master's wrist roll, as the stability proof assumes), ``orientation``
    (a name of ``law.modes.ORIENTATIONS``: Euler parameters, the paper's, or Euler angles
    for the comparison), ``redundancy`` (a name of ``law.modes.REDUNDANCIES``: eq 15; eq 15
    with its height target held within the elbow's reach, ``teleop_core.law.reach``; its
    dynamically consistent projection, Khatib 1987; off; default ``law.modes.redundancy``'s
    for the slave),
    ``max_walls``, ``channel`` (a dict of ``set_channel``'s settings: a delay, jitter
    and loss between the two sides).
    """

    def __init__(
        self,
        scene: str | Path | None = None,
        gains: Gains | None = None,
        *,
        master: str | Path | None = None,
        slave: str | Path | None = None,
        **options: Unpack[Options],
    ) -> None:
        unknown = sorted(set(options) - set(OPTIONS))
        if unknown:
            raise TypeError(
                f"Teleoperator() got unexpected keyword argument(s) {unknown}: "
                f"its options are {sorted(OPTIONS)}, and scene, gains, master, slave"
            )
        given = OPTIONS.copy()
        given.update(options)
        control_period: float = given["control_period"]
        substeps: int | None = given["substeps"]
        scale: float | None = given["scale"]
        actuate_wrist_roll: bool = given["actuate_wrist_roll"]
        orientation: str = given["orientation"]
        redundancy: str | None = given["redundancy"]
        max_walls: int = given["max_walls"]
        channel: dict | None = given["channel"]
        if gains is not None and not isinstance(gains, Gains):
            raise ConfigError(f"gains must be a teleop_core.Gains, got {type(gains).__name__}")
        if not isinstance(actuate_wrist_roll, bool):
            raise ConfigError(
                f"actuate_wrist_roll must be True or False, got {actuate_wrist_roll!r}"
            )
        orientation_in_force = choice(orientation, "orientation", ORIENTATIONS)
        if redundancy is not None:
            choice(redundancy, "redundancy", REDUNDANCIES)
        self._pair = pair = Pair(scene, master, slave, redundancy, actuate_wrist_roll, max_walls)
        plant = pair.plant
        self._data = data = LoopData(plant)
        keys = pair.keys or (None, None)  # the arms by the names a replay finds them by
        self._journal = Journal(
            pair,
            data,
            {
                "master": keys[0],
                "slave": keys[1],
                "gains": gains,
                "control_period": control_period,
                "substeps": substeps,
                "scale": scale,
                "actuate_wrist_roll": actuate_wrist_roll,
                "orientation": orientation,
                "redundancy": redundancy,
                "max_walls": max_walls,
                "channel": channel,
            },
        )
        set_timing(data, plant, control_period, substeps)
        scale = pair.derive(scale)
        data.gains = gains or pair.defaults["gains"]
        data.orientation, data.redundancy = orientation_in_force, pair.redundancy
        data.mapping = home_mapping(plant, scale)
        data.channel = Channel(**channel_mapping(channel), control_period=data.control_period)
        self._snapshots = snapshots = Snapshots(pair, data)
        self._walls = walls = Walls(pair, data, snapshots, max_walls)
        walls.rebuild()
        data.limits = Limits.of(plant.master, plant.slave)
        self._safety = safety = Safety(pair, data, snapshots)
        self._workspace = workspace = Workspace(pair, data, snapshots, walls)
        self._settings = Settings(pair, data, snapshots, walls, workspace, safety)

        def instant() -> tuple[State, BodyPoses]:
            """What the owner publishes and ``latest`` returns: this instant's ``State`` and
            body poses (the facade's ``body_poses``, as a caller sees it)."""
            return snapshots.state(), self.body_poses()

        self._ownership = ownership = Ownership(instant, self._journal.record)
        self._lock = ownership.lock

        # a trip's stop is the ``stop`` command, journaled as the user's is
        self._stepper = stepper = Stepper(
            pair, data, snapshots, walls, workspace, safety, self.stop, actuate_wrist_roll
        )
        # what ``step`` reads, in one tuple: one attribute load a call, as few as the loop
        # had when it was one object (none of these is replaced while the loop lives)
        self._hot = (ownership, ownership.lock, data, plant, walls.ramps, stepper)
        safety.pack_limits()
        self._reset_operator()
        # compile now (or load from numba's cache), not mid-run: the loop, and what a state
        # read, a command and a tick in Python call (``world``, ``channel.advance``)
        self._stepper.run(0)
        snapshots.snapshot(snapshots.current())
        snapshots.lyapunov(snapshots.current())
        scratch = Channel()  # and the channel's own, on a scratch one
        advance(scratch.arrays())
        scratch.figures()

    # ----------------------------------------------------------------- properties
    @property
    def channel(self) -> dict:
        """The channel's settings (``set_channel``)."""
        return self._data.channel.settings

    @property
    def control_period(self) -> float:
        """The control period T in seconds."""
        return self._data.control_period

    @property
    def substeps(self) -> int:
        return self._data.substeps

    @property
    def gains(self) -> Gains:
        return self._data.gains

    @property
    def mapping(self) -> WorkspaceMapping:
        return self._data.mapping

    @property
    def orientation(self) -> str:
        return self._data.orientation

    @property
    def redundancy(self) -> str:
        return self._data.redundancy

    @property
    def clutched(self) -> bool:
        return self._data.clutched

    @property
    def force_ratio(self) -> float:
        """Static ratio of the force reflected to the operator to the slave's contact force.

        ``alpha s``: the force scale times the position scale of the mapping.
        """
        return self._data.gains.alpha * self._data.mapping.scale

    @property
    def limits(self) -> Limits:
        return self._data.limits

    @property
    def safe_stop(self) -> str | None:
        """Why the loop is safe-stopped (it holds both arms), or None while it runs."""
        stop = self._data.stop
        return None if stop is None else stop[0]

    @property
    def walls(self) -> dict[int, Wall]:
        with self._lock:
            return dict(self._walls.placed)

    @property
    def plant(self) -> Plant:
        """The MuJoCo plant (model and data), for drawing. Read it, do not write it."""
        return self._pair.plant

    @property
    def time(self) -> float:
        return self._pair.plant.time

    @property
    def elbow_target(self) -> np.ndarray:
        """The desired elbow position ``x_elb_des`` of eq 15 (m, world)."""
        slave = self._pair.plant.slave
        return frozen(slave.base_position + slave.base_rotation @ self._data.elbow_target)

    @property
    def arms(self) -> tuple[str, str] | None:
        """The master's and the slave's names (the library's, or the files' paths); None
        for a loop made from a ``scene``."""
        return self._pair.keys

    @property
    def arm_titles(self) -> tuple[str, str]:
        """The master's and the slave's titles (their tables'), or their roles'."""
        return self._pair.titles

    @property
    def arm_labels(self) -> tuple[str, str]:
        """The master's and the slave's short names (``ArmSource.label``), or their roles'."""
        return self._pair.labels

    @property
    def defaults(self) -> dict:
        """What the pair derives (``gains``, ``scale``, ``redundancy``): what was in force at
        the start unless given, and what the app's Reset and presets start from."""
        return dict(self._pair.defaults)

    @property
    def hand_home(self) -> tuple:
        """The hand's target at the master's home pose: (position m, wxyz), world."""
        return tuple(a.copy() for a in self._data.hand_home)

    @property
    def recording(self) -> float | None:
        """Seconds recorded so far, or None when not recording."""
        return self._journal.seconds

    @property
    def _ticks(self) -> int:
        """Ticks run since the loop was made (a replay's clock, ``record.replay``)."""
        return self._data.ticks

    # ------------------------------------------------------------ stepping, state
    def step(self, n: int = 1) -> None:
        """Run n control ticks (n * control_period of simulated time)."""
        # (an int first, cheaply: this runs once a tick in a ``step()`` loop)
        if (
            n.__class__ is not int
            and (isinstance(n, bool) or not isinstance(n, np.integer))
            or n < 0
        ):
            raise ConfigError(f"n must be a non-negative integer, got {n!r}")
        ownership, lock, data, plant, ramps, stepper = self._hot
        left, mine = int(n), ownership.owner == threading.get_ident()
        while left > 0:
            with lock:
                if mine and ownership.queue:  # a tick boundary: the commands waiting, now
                    ownership.serve_now()
                if data.offset_goal is None and not ramps and not plant.troubled:
                    done = stepper.run(left if left < CHUNK else CHUNK)
                else:  # a command still ramping in, or MuJoCo's trouble to report: in Python
                    stepper.tick()
                    done = 1
                left -= done
                data.ticks += done
        if mine:
            ownership.publish_if_due()

    @property
    def state(self) -> State:
        """An immutable snapshot at the current instant (see ``teleop_core.loop.state``); read from
        a thread that does not own the loop, the one its owner published last
        (``teleop_core.loop.owner``)."""
        ownership = self._ownership
        published = ownership.published
        if published is not None and not ownership.runs_here():
            return published[0]
        with self._lock:
            return self._snapshots.state()

    def body_poses(self) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
        """Copies of every body's world position (nbody, 3) and rotation (nbody, 3, 3), and
        the mocap bodies' positions and wxyz, taken between ticks: for drawing."""
        with self._lock:
            return self._snapshots.body_poses()

    # ------------------------------------------------------------------ ownership
    def own(self) -> None:
        """Make the calling thread the loop's owner (see ``teleop_core.loop.owner``)."""
        self._ownership.own()

    def disown(self) -> None:
        """Let go of the loop (the owner only): every thread runs its own commands again;
        the commands still queued are run now."""
        self._ownership.disown()

    def refuse_commands(self, why: str | None) -> None:
        """Refuse every command from a thread other than the owner's with ``ValueError(why)``
        (a replay drives the loop meanwhile); None accepts them again."""
        self._ownership.refuse_commands(why)

    def publish(self) -> None:
        """Publish this instant's snapshot now (the owner, before it stops stepping a while)."""
        self._ownership.publish()

    def serve(self) -> None:
        """Run the queued commands now (the owner, while it does not step)."""
        self._ownership.serve()

    def latest(self) -> tuple[State, BodyPoses]:
        """``(state, body_poses)`` of one instant: what the owner published last, or, without
        an owner (or on the owner's thread), the current ones."""
        return self._ownership.latest()

    def batch(self) -> contextlib.AbstractContextManager[None]:
        """``with tele.batch():`` the commands given inside take effect together, at the
        same tick boundary (no tick runs between them): they run at once on this thread,
        the loop held meanwhile (``teleop_core.loop.owner``)."""
        return self._ownership.batch()

    # ----------------------------------------------------------- settings commands
    def set_hand_target(self, position: ArrayLike, wxyz: ArrayLike) -> None:
        """Move the hand's target pose ``x_des`` (world m, wxyz); effective at the next tick.

        The target must lie in the master's working volume: within 3 times the master's
        reach of its base (``WORKING_VOLUME``)."""
        self._put_hand_target(*self._settings.check_hand_target(position, wxyz))

    @command
    def _put_hand_target(self, p: np.ndarray, q: np.ndarray) -> None:
        self._settings.put_hand_target(p, q)

    def set_gains(self, **fields: object) -> Gains:
        """Change any gains by name (e.g. ``alpha=1.0, K_ps=3000``); returns the new ``Gains``."""
        self._settings.check_gains(fields)
        return self._put_gains(fields)

    @command
    def _put_gains(self, fields: dict) -> Gains:
        return self._settings.put_gains(fields)

    def set_limits(self, **fields: object) -> Limits:
        """Change any limits by name (``teleop_core.arms.limits.Limits``, e.g.
        ``reflected_force=15.0``); returns the new ``Limits``."""
        self._settings.check_limits(fields)
        return self._put_limits(fields)

    @command
    def _put_limits(self, fields: dict) -> Limits:
        return self._settings.put_limits(fields)

    def stop(self, why: str = "stopped by the user") -> None:
        """Safe-stop: damp both arms, ramp every stiffness to zero over ``STOP_RAMP`` and
        hold; ``resume`` or ``reset`` recovers."""
        if not isinstance(why, str):
            raise ConfigError(f"why must be text, got {why!r}")
        self._put_stop(why)

    @command
    def _put_stop(self, why: str) -> None:
        self._safety.put_stop(why)

    @command
    def resume(self) -> None:
        """Leave a safe stop where the arms are: the mapping is re-indexed onto the slave's
        pose and the hand's target put on the master's, so nothing jumps."""
        self._settings.resume()

    def set_control_period(self, control_period: float, substeps: int | None = None) -> None:
        """Set T (s, 0.2 to 20 ms) and optionally the physics substeps per tick."""
        self._put_control_period(*timing(control_period, substeps))

    @command
    def _put_control_period(self, control_period: float, substeps: int) -> None:
        self._settings.put_control_period(control_period, substeps)

    def set_channel(
        self,
        delay: float = 0.0,
        jitter: float = 0.0,
        loss: float = 0.0,
        scheme: str = "none",
        seed: int = 0,
        impedance: Sequence[float] | None = None,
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
        self._settings.put_channel(settings)

    def set_mode(self, orientation: str | None = None, redundancy: str | None = None) -> None:
        """Switch the orientation error or the redundancy resolution at run time."""
        self._settings.check_mode(orientation, redundancy)
        self._put_mode(orientation, redundancy)

    @command
    def _put_mode(self, orientation: str | None, redundancy: str | None) -> None:
        self._settings.put_mode(orientation, redundancy)

    @command
    def reset(self) -> None:
        """Return both arms to home at rest, the target to the master's home pose, time to 0.

        Walls, gains, modes and the scale are kept; the offset and clutch are re-indexed.
        """
        data, plant = self._data, self._pair.plant
        plant.reset()
        data.channel.reset()
        data.mapping = home_mapping(plant, data.mapping.scale)
        data.stop = None
        self._walls.ramps.clear()
        self._walls.rebuild()
        self._safety.pack_limits()
        self._reset_operator()

    def _reset_operator(self) -> None:
        """The hand's target on the master's tool, the elbow's where it is, no clutch, no
        ramp, nothing put in yet, the loop's buffers empty and the watchdogs afresh."""
        data, plant = self._data, self._pair.plant
        master = plant.master
        x_m, q_m = master.tool_pose()
        R_b = master.base_rotation
        data.target_position = master.base_position + R_b @ x_m
        data.target_wxyz = ep.from_matrix(R_b @ ep.to_matrix(q_m))
        data.hand_home = data.target_position.copy(), data.target_wxyz.copy()
        self._snapshots.forget_target()
        data.elbow_target = plant.slave.elbow_position()
        data.offset_goal = None  # an offset being ramped in
        data.hold = None
        self._walls.faces = {}
        data.energy_in = 0.0
        data.energy_since_tick = 0.0
        data.power_in = 0.0
        data.cache = None
        data.ready = False  # the compiled loop left this instant's law in its buffers
        data.params = None  # parameters.pack(...), rebuilt after a command
        data.sensed = False
        data.previous = None  # the last tick's out: the torques applied
        data.port_work = 0.0  # J the virtual elements did on the arms (``safety.enforce``)
        data.rearm()
        data.watch_at = 0.0

    # ---------------------------------------------------------- workspace commands
    def set_mapping(self, scale: float | None = None, offset: ArrayLike | None = None) -> None:
        """Change the position scale s or the offset o of the workspace mapping, without a jump.

        A new ``scale`` re-indexes the offset so that the mapped master stays where it is;
        a new ``offset`` (m, in the slave's base frame) is ramped in at 0.1 m/s, and may
        move by 10 m at most.
        """
        self._put_mapping(scale, self._workspace.check_mapping(scale, offset))

    @command
    def _put_mapping(self, scale: float | None, goal: np.ndarray | None) -> None:
        self._workspace.put_mapping(scale, goal)

    def master_direction(self, direction: ArrayLike) -> np.ndarray:
        """The master's world direction (unit) that the mapping takes to ``direction``
        (the slave's world): where the master moves for the slave to move that way."""
        return self._workspace.master_direction(direction)

    def set_elbow_target(self, position: ArrayLike) -> None:
        """Set the desired elbow position ``x_elb_des`` of eq 15 (m, world).

        Only the components that ``K_pselb`` weights matter (by default the height).
        """
        self._put_elbow_target(finite_vector(position, "position", 3))

    @command
    def _put_elbow_target(self, p: np.ndarray) -> None:
        self._workspace.put_elbow_target(p)

    def clutch(self, engaged: bool) -> None:
        """Index the master (Jansen et al.'s position-position systems call it a clutch).

        Engaged: the slave holds its commanded pose and the master moves freely, feeling
        nothing. Released: the mapping is re-indexed so that the master's new pose maps
        onto the pose the slave holds, and nothing jumps.
        """
        if not isinstance(engaged, bool):
            raise ConfigError(f"engaged must be True or False, got {engaged!r}")
        self._put_clutch(engaged)

    @command
    def _put_clutch(self, engaged: bool) -> None:
        self._workspace.put_clutch(engaged)

    # --------------------------------------------------------------- wall commands
    def add_wall(
        self,
        center: ArrayLike,
        size: ArrayLike,
        wxyz: ArrayLike = (1.0, 0.0, 0.0, 0.0),
        stiffness: float = 5000.0,
        damping: float = 200.0,
        kind: str = "environment",
        covers: str = "tool",
    ) -> int:
        """Add a box wall (world center m, full edge lengths m, wxyz), stiffness N/m, damping
        N s/m; ``kind`` ``"environment"`` (the slave touches it, eq 28) or ``"artificial"``
        (the commanded motion may not enter it; ``covers="arm"`` keeps the slave's links
        out too). Returns its id."""
        wall = Wall(center, size, wxyz, stiffness, damping, kind, covers)
        return self._add(self._walls.checked(wall))

    def add_plane(
        self,
        point: ArrayLike,
        normal: ArrayLike,
        stiffness: float = 5000.0,
        damping: float = 200.0,
        kind: str = "environment",
        covers: str = "tool",
    ) -> int:
        """Add a half-space wall: everything behind the plane through ``point`` (m, world)
        with outward ``normal``. Otherwise as ``add_wall``. Returns its id."""
        plane = Wall.plane(
            point, normal, stiffness=stiffness, damping=damping, kind=kind, covers=covers
        )
        return self._add(self._walls.checked(plane))

    @command
    def _add(self, wall: Wall) -> int:
        return self._walls.add(wall)

    def set_wall(self, wall_id: int, **fields: object) -> Wall:
        """Move, resize or retune a wall: any of ``center``, ``size``, ``wxyz``,
        ``stiffness``, ``damping``, ``covers`` (a half-space keeps ``size=None``)."""
        allowed = {"center", "size", "wxyz", "stiffness", "damping", "covers"}
        unknown = sorted(set(fields) - allowed)
        if unknown:
            raise ConfigError(f"unknown wall field(s) {unknown}; valid: {sorted(allowed)}")
        self._walls.edited(wall_id, fields)  # checked here, against the wall as it is now
        return self._put_wall(wall_id, fields)

    @command
    def _put_wall(self, wall_id: int, fields: dict) -> Wall:
        return self._walls.put(wall_id, fields)

    def remove_wall(self, wall_id: int) -> None:
        self._walls.known(wall_id)
        self._put_removal(wall_id)

    @command
    def _put_removal(self, wall_id: int) -> None:
        self._walls.remove(wall_id)

    def check_wall(self, wall: Wall) -> None:
        """Refuse a wall this loop cannot hold: its centre (a half-space's point) must lie in
        the slave's working volume (5 times its reach about its base, ``WORKING_VOLUME``)."""
        self._walls.check(wall)

    # ------------------------------------------------------------------ recordings
    def start_recording(self) -> None:
        """Start recording the session from this tick (see ``teleop_core.record.recording``)."""
        with self._lock:
            self._journal.check_start()
            self._journal.start(scene_to_json(self))

    def stop_recording(self) -> rec.Recording:
        """Stop recording; returns the ``Recording`` from ``start_recording`` to now."""
        with self._lock:
            return self._journal.stop()

    @classmethod
    def replay(cls, recording: rec.Recording, **overrides: object) -> Teleoperator:
        """The recorded run made again (``teleop_core.record.replay.Replayer``): with no overrides
        exactly, else the operator's own hand motion under other ``gains``, ``channel``,
        ``master``, ``slave``, ``orientation`` or ``redundancy``. Returns the loop at the
        recording's end."""
        replayer = Replayer(recording, **overrides)
        replayer.run_to(replayer.end)
        return replayer.tele
