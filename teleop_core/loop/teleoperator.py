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
"""

from __future__ import annotations

import math
import threading
from pathlib import Path

import numpy as np

from teleop_core.arms.figures import lightest_cartesian_mass
from teleop_core.arms.limits import Limits
from teleop_core.arms.plant import Plant
from teleop_core.channel.link import Channel, advance
from teleop_core.channel.settings import channel_mapping
from teleop_core.checks import CONTROL_PERIOD_RANGE as CONTROL_PERIOD_RANGE  # re-exported
from teleop_core.checks import choice
from teleop_core.errors import ConfigError
from teleop_core.kernel.evaluation import Evaluation as _Evaluation
from teleop_core.kernel.evaluation import WallBoxes as _WallBoxes
from teleop_core.kernel.safety import Watchdog, stop_scale
from teleop_core.law.fixtures import Fixture
from teleop_core.law.gains import Gains
from teleop_core.law.modes import ORIENTATIONS as ORIENTATIONS  # re-exported
from teleop_core.law.modes import REDUNDANCIES as REDUNDANCIES  # re-exported
from teleop_core.law.walls import Wall
from teleop_core.loop.commands import SettingCommands
from teleop_core.loop.journal import Recordings
from teleop_core.loop.owner import Ownership, command
from teleop_core.loop.pair import PairOfArms
from teleop_core.loop.snapshot import Snapshots
from teleop_core.loop.state import State, frozen
from teleop_core.loop.stepping import STOP_RAMP, Stepping
from teleop_core.loop.walls import GUARD_DAMPING as GUARD_DAMPING  # re-exported
from teleop_core.loop.walls import WALL_RAMP as WALL_RAMP  # re-exported
from teleop_core.loop.walls import WORKING_VOLUME as WORKING_VOLUME  # re-exported
from teleop_core.loop.walls import WallCommands
from teleop_core.loop.workspace import WorkspaceCommands
from teleop_core.math import euler_parameters as ep
from teleop_core.math.mapping import WorkspaceMapping
from teleop_core.record.loop_factory import LOOP

__all__ = ["ORIENTATIONS", "REDUNDANCIES", "Teleoperator"]

CHUNK = 64  # ticks ``step`` runs compiled before it lets a waiting command in


@LOOP.register
class Teleoperator(
    PairOfArms,
    SettingCommands,
    WorkspaceCommands,
    WallCommands,
    Stepping,
    Snapshots,
    Ownership,
    Recordings,
):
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
    dynamically consistent projection, Khatib 1987; off; default ``law.modes.redundancy``'s for
    the slave),
    ``max_walls``, ``channel`` (a dict of ``set_channel``'s settings: a delay, jitter
    and loss between the two sides).
    """

    def __init__(
        self,
        scene: str | Path | None = None,
        gains: Gains | None = None,
        control_period: float = 1e-3,
        substeps: int | None = None,
        scale: float | None = None,
        actuate_wrist_roll: bool = False,
        orientation: str = ORIENTATIONS.default,
        redundancy: str | None = None,
        max_walls: int = 16,
        channel: dict | None = None,
        master=None,
        slave=None,
    ):
        if gains is not None and not isinstance(gains, Gains):
            raise ConfigError(f"gains must be a teleop_core.Gains, got {type(gains).__name__}")
        if not isinstance(actuate_wrist_roll, bool):
            raise ConfigError(
                f"actuate_wrist_roll must be True or False, got {actuate_wrist_roll!r}"
            )
        self._orientation = choice(orientation, "orientation", ORIENTATIONS)
        if redundancy is not None:
            choice(redundancy, "redundancy", REDUNDANCIES)
        self._lock = threading.RLock()
        self._init_ownership()
        self._open_arms(scene, master, slave, redundancy, actuate_wrist_roll, max_walls)
        keys = self.arms or (None, None)  # the arms by the names a replay finds them by
        self._init_recording(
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
            }
        )
        self._set_timing(control_period, substeps)
        scale = self._derive_defaults(scale)
        self._gains = gains or self._defaults["gains"]
        self._cache_gains()
        self._actuate_wrist_roll = actuate_wrist_roll
        self._walls: dict[int, Wall] = {}
        self._wall_slot: dict[int, int] = {}
        self._fixtures: tuple[Fixture, ...] = ()
        self._wall_boxes: _WallBoxes | None = None
        room = self._plant.slave.collision_geoms.size * max_walls  # every shape in every wall
        self._contact_buffers = (
            np.zeros(room, np.int64),
            np.zeros(room, np.int64),
            np.zeros((room, 3)),
            np.zeros((room, 3)),
            np.zeros(room),
        )
        self._next_wall_id = 0
        self._mapping = self._home_mapping(scale)
        self._slave_mass = lightest_cartesian_mass(self._plant.slave)
        self._geom_names = [self._plant.geom_name(g) for g in self._plant.slave.collision_geoms]
        self._shapes = self._slave_shapes()
        self._wall_ramps: dict[int, float] = {}  # wall id: when it started ramping in
        self._channel = Channel(**channel_mapping(channel), control_period=self._control_period)
        self._rebuild_walls()
        self._limits = Limits.of(self._plant.master, self._plant.slave)
        self._watchdog = Watchdog()
        self._build_loop(actuate_wrist_roll)
        self._rate_limited = 0  # ticks since the last look on which the rate limit acted
        self._stop: tuple[str, float] | None = None  # (why, when) of a safe stop
        self._pack_limits()
        self._reset_operator()
        # compile now (or load from numba's cache), not mid-run: the loop, and what a state
        # read, a command and a tick in Python call (``world``, ``channel.advance``)
        self._run(0)
        self._snapshot(self._current())
        self._lyapunov(self._current())
        scratch = Channel()  # and the channel's own, on a scratch one
        advance(scratch.arrays())
        scratch.figures()

    # ----------------------------------------------------------------- properties
    @property
    def channel(self) -> dict:
        """The channel's settings (``set_channel``)."""
        return self._channel.settings

    @property
    def control_period(self) -> float:
        """The control period T in seconds."""
        return self._control_period

    @property
    def substeps(self) -> int:
        return self._substeps

    @property
    def gains(self) -> Gains:
        return self._gains

    @property
    def mapping(self) -> WorkspaceMapping:
        return self._mapping

    @property
    def orientation(self) -> str:
        return self._orientation

    @property
    def redundancy(self) -> str:
        return self._redundancy

    @property
    def clutched(self) -> bool:
        return self._hold is not None

    @property
    def force_ratio(self) -> float:
        """Static ratio of the force reflected to the operator to the slave's contact force.

        ``alpha s``: the force scale times the position scale of the mapping.
        """
        return self._gains.alpha * self._mapping.scale

    @property
    def limits(self) -> Limits:
        return self._limits

    @property
    def safe_stop(self) -> str | None:
        """Why the loop is safe-stopped (it holds both arms), or None while it runs."""
        return None if self._stop is None else self._stop[0]

    @property
    def walls(self) -> dict[int, Wall]:
        with self._lock:
            return dict(self._walls)

    @property
    def plant(self) -> Plant:
        """The MuJoCo plant (model and data), for drawing. Read it, do not write it."""
        return self._plant

    @property
    def time(self) -> float:
        return self._plant.time

    @property
    def elbow_target(self) -> np.ndarray:
        """The desired elbow position ``x_elb_des`` of eq 15 (m, world)."""
        slave = self._plant.slave
        return frozen(slave.base_position + slave.base_rotation @ self._elbow_target)

    # ------------------------------------------------------------------- commands

    @command
    def reset(self) -> None:
        """Return both arms to home at rest, the target to the master's home pose, time to 0.

        Walls, gains, modes and the scale are kept; the offset and clutch are re-indexed.
        """
        self._plant.reset()
        self._channel.reset()
        self._mapping = self._home_mapping(self._mapping.scale)
        self._stop = None
        self._wall_ramps.clear()
        self._rebuild_walls()
        self._pack_limits()
        self._reset_operator()

    def step(self, n: int = 1) -> None:
        """Run n control ticks (n * control_period of simulated time)."""
        # (an int first, cheaply: this runs once a tick in a ``step()`` loop)
        if (
            n.__class__ is not int
            and (isinstance(n, bool) or not isinstance(n, np.integer))
            or n < 0
        ):
            raise ConfigError(f"n must be a non-negative integer, got {n!r}")
        left, mine, plant = int(n), self._owner == threading.get_ident(), self._plant
        while left > 0:
            with self._lock:
                if mine and self._queue:  # a tick boundary: the commands waiting, now
                    self._serve()
                if self._offset_goal is None and not self._wall_ramps and not plant.troubled:
                    done = self._run(left if left < CHUNK else CHUNK)
                else:  # a command still ramping in, or MuJoCo's trouble to report: in Python
                    self._tick()
                    done = 1
                left -= done
                self._ticks += done
        if mine:
            self._publish_if_due()

    # ---------------------------------------------------------------------- state
    @property
    def state(self) -> State:
        """An immutable snapshot at the current instant (see ``teleop_core.loop.state``); read from
        a thread that does not own the loop, the one its owner published last
        (``teleop_core.loop.owner``)."""
        published = self._published
        if published is not None and not self._runs_here():
            return published[0]
        with self._lock:
            return self._snapshot(self._current())

    # ------------------------------------------------------------------- internals
    def _reset_operator(self) -> None:
        master = self._plant.master
        x_m, q_m = master.tool_pose()
        R_b = master.base_rotation
        self._target_position = master.base_position + R_b @ x_m
        self._target_wxyz = ep.from_matrix(R_b @ ep.to_matrix(q_m))
        self._hand_home = self._target_position.copy(), self._target_wxyz.copy()
        self._target_base_key = None
        self._elbow_target = self._plant.slave.elbow_position()
        self._offset_goal: np.ndarray | None = None  # an offset being ramped in
        self._hold = None
        self._faces: dict = {}  # wall id -> (axis, sign) of the face an artificial box holds
        self._energy_in = 0.0
        self._energy_since_tick = 0.0
        self._power_in = 0.0
        self._cache: _Evaluation | None = None
        self._ready = False  # the compiled loop left this instant's law in its buffers
        self._params: np.ndarray | None = None  # parameters.pack(...), rebuilt after a command
        self._sensed = False
        self._previous: np.ndarray | None = None  # the last tick's out: the torques applied
        self._port_work = 0.0  # J the virtual elements did on the arms (``safety.enforce``)
        self._watchdog.rearm()
        self._chatter[:] = 0.0
        self._watch_at = 0.0

    def _stop_scale(self) -> float:
        """1 while running; during a safe stop, ramping from 1 to 0 over STOP_RAMP."""
        stopped_at = math.nan if self._stop is None else self._stop[1]
        return float(stop_scale(self._plant.time, stopped_at, STOP_RAMP))

    def _cache_gains(self) -> None:
        """The gains as the arrays the control law multiplies by, made once per change."""
        g = self._gains
        self._K_slave = g.stiffness_slave(), g.damping_slave()
        self._K_hand = g.stiffness_hand(), g.damping_hand()
        self._K_elbow = np.asarray(g.K_pselb)
