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
the next tick boundary. Bad input raises ``ValueError`` and changes nothing. Every
command that changes L at once (a new target, gains, a wall, a mode, the mapping)
adds that change to ``energy_in``, so ``L - L(0) <= energy_in`` is the passivity test.
"""

from __future__ import annotations

import contextlib
import dataclasses
import math
import threading
from pathlib import Path

import numpy as np

from teleop_core import euler_parameters as ep
from teleop_core import layout as lo
from teleop_core import run as loop
from teleop_core import tick
from teleop_core.channel import Channel
from teleop_core.controller import (
    EULER_ANGLES,
    EULER_PARAMETERS,
    hand_energy,
    hand_wrench,
    orientation_gains,
)
from teleop_core.evaluation import Evaluation as _Evaluation
from teleop_core.evaluation import WallBoxes as _WallBoxes
from teleop_core.fixtures import ACTIVE_SIZE, Fixture
from teleop_core.gains import Gains
from teleop_core.loop_walls import GUARD_DAMPING as GUARD_DAMPING  # re-exported
from teleop_core.loop_walls import WALL_RAMP as WALL_RAMP  # re-exported
from teleop_core.loop_walls import WORKING_VOLUME as WORKING_VOLUME  # re-exported
from teleop_core.loop_walls import WallCommands
from teleop_core.lyapunov import LyapunovTerms, lyapunov
from teleop_core.mapping import DEFAULT_SCALE, WorkspaceMapping
from teleop_core.plant import WARNING_SCAN, Plant
from teleop_core.safety import Limits, Watchdog, active_limits, look_for_chatter
from teleop_core.state import ArmState, State, frozen
from teleop_core.walls import Contact, Wall

__all__ = ["ORIENTATIONS", "REDUNDANCIES", "Teleoperator"]

CONTROL_PERIOD_RANGE = (0.2e-3, 20e-3)  # s
MAX_PHYSICS_STEP = 0.5e-3  # s; the plant integrates at least this finely by default
MAX_SUBSTEPS = 200
ORIENTATIONS = ("euler_parameters", "euler_angles")
REDUNDANCIES = ("elbow", "null_space", "off")
ORIENTATION_CODES = {"euler_parameters": EULER_PARAMETERS, "euler_angles": EULER_ANGLES}
REDUNDANCY_CODES = {"elbow": tick.ELBOW, "null_space": tick.NULL_SPACE, "off": tick.OFF}
OFFSET_RATE = 0.1  # m/s: how fast a new mapping offset is ramped in, so nothing jumps
_EYE3, _ZERO3 = np.eye(3), np.zeros(3)
_NO_MASS = np.zeros((6, 6)), np.zeros((7, 7))
STOP_RAMP = 0.25  # s over which a safe stop ramps the stiffnesses to zero
WATCH_PERIOD = 0.01  # s of simulated time between two looks of the energy watchdog
SAMPLED_DAMPING = 0.5  # the largest B T / M of the limits' damping (stable below 2)
# The limit watchdog (``_watch_chatter``): stop when the torque-rate limit acts on more
# than this share of the ticks (here 50%) for this long (s).
CHATTER = (0.1, 0.5)
CHUNK = 64  # ticks ``step`` runs compiled before it lets a waiting command in


def _finite_vector(value, name: str, size: int) -> np.ndarray:
    a = np.asarray(value, dtype=float) if not isinstance(value, str) else None
    if a is None or a.shape != (size,):
        raise ValueError(f"{name} must be {size} numbers, got {value!r}")
    if not np.all(np.isfinite(a)):
        raise ValueError(f"{name} must be finite, got {a.tolist()}")
    return a


def _choice(value, name: str, options: tuple[str, ...]) -> str:
    if value not in options:
        raise ValueError(f"{name} must be one of {list(options)}, got {value!r}")
    return value


class Teleoperator(WallCommands):
    """The bilateral loop: Kraft-style master, CESARm-style slave, hand, walls, monitors.

    Options: ``scene`` (an MJCF path, default ``assets/scene.xml``), ``gains``
    (``Gains``), ``control_period`` (s, in [0.2, 20] ms), ``substeps`` (physics steps
    per tick, default the fewest that keep the physics step <= 0.5 ms), ``scale``
    (position scale s of the workspace mapping), ``actuate_wrist_roll`` (drive the
    Kraft's passive wrist roll too, as the stability proof assumes), ``orientation``
    (``"euler_parameters"``, the paper's, or ``"euler_angles"`` for the comparison),
    ``redundancy`` (``"elbow"``: eq 15; ``"null_space"``: its dynamically consistent
    projection, Khatib 1987; ``"off"``), ``max_walls``.
    """

    def __init__(self, scene: str | Path | None = None, gains: Gains | None = None,
                 control_period: float = 1e-3, substeps: int | None = None,
                 scale: float = DEFAULT_SCALE, actuate_wrist_roll: bool = False,
                 orientation: str = "euler_parameters", redundancy: str = "elbow",
                 max_walls: int = 16):  # fmt: skip
        if gains is not None and not isinstance(gains, Gains):
            raise ValueError(f"gains must be a teleop_core.Gains, got {type(gains).__name__}")
        if not isinstance(actuate_wrist_roll, bool):
            raise ValueError(
                f"actuate_wrist_roll must be True or False, got {actuate_wrist_roll!r}"
            )
        self._orientation = _choice(orientation, "orientation", ORIENTATIONS)
        self._redundancy = _choice(redundancy, "redundancy", REDUNDANCIES)
        self._lock = threading.RLock()
        self._plant = Plant(scene, max_walls=max_walls)
        if (self._plant.master.n, self._plant.slave.n) != (6, 7):
            raise ValueError("scene: the loop is built for a 6-joint master and a 7-joint slave, "
                             f"got {self._plant.master.n} and {self._plant.slave.n}")  # fmt: skip
        self._gains = gains or Gains()
        self._cache_gains()
        self._actuate_wrist_roll = actuate_wrist_roll
        self._walls: dict[int, Wall] = {}
        self._wall_slot: dict[int, int] = {}
        self._fixtures: tuple[Fixture, ...] = ()
        self._wall_boxes: _WallBoxes | None = None
        room = self._plant.slave.collision_geoms.size * max_walls  # every shape in every wall
        self._contact_buffers = (np.zeros(room, np.int64), np.zeros(room, np.int64),
                                 np.zeros((room, 3)), np.zeros((room, 3)), np.zeros(room))  # fmt: skip
        self._next_wall_id = 0
        self._control_period = 1e-3
        self._substeps = 2
        self._set_timing(control_period, substeps)
        self._mapping = self._home_mapping(scale)
        self._slave_mass = self._plant.slave.lightest_cartesian_mass()
        self._geom_names = [self._plant.geom_name(g) for g in self._plant.slave.collision_geoms]
        self._shapes = self._slave_shapes()
        self._wall_ramps: dict[int, float] = {}  # wall id: when it started ramping in
        self._channel = Channel()
        self._rebuild_walls()
        self._jac = np.zeros((15, self._plant.model.nv))
        self._ints = tick.integers(self._plant)
        self._no_mass = np.zeros((self._plant.slave.n, self._plant.slave.n))
        self._limits = Limits.of(self._plant.master, self._plant.slave)
        self._watchdog = Watchdog()
        looks = max(1, round(CHATTER[0] / WATCH_PERIOD))
        self._chatter = np.zeros(looks + 1)  # the looks kept, then each one's rate-limited share
        nv = self._plant.model.nv
        self._outs, self._keep = np.zeros((2, lo.O_SIZE)), np.zeros(loop.K_SIZE)
        self._M_full, self._M_s = np.zeros((nv, nv)), np.zeros_like(self._no_mass)
        d, master, slave = self._plant.data, self._plant.master, self._plant.slave
        self._addresses = self._plant.model._address, d._address
        self._bag, self._bag_parts = None, ()  # the ``run.Loop`` of the last call, and its parts
        self._setting = np.zeros(loop.S_SIZE)  # ``run.run``'s settings (``S_*``)
        self._setting[loop.S_WATCH_PERIOD], self._setting[loop.S_STOP_RAMP] = WATCH_PERIOD, STOP_RAMP
        self._setting[loop.S_LOOKS], self._setting[loop.S_SHARE] = looks, CHATTER[1]
        self._setting[loop.S_SCAN_EVERY] = WARNING_SCAN
        self._setting[loop.S_DRIVE_PASSIVE] = float(actuate_wrist_roll)
        self._loop_arrays = (  # what ``run.run`` reads and writes of MuJoCo's, and its own
            d.site_xpos, d.site_xmat, d.qvel, d.qpos, d.xaxis, d.xanchor, d.subtree_com, d.xipos,
            d.geom_xpos, d.geom_xmat, d.ctrl, d.qfrc_applied, d.userdata, d.warning.number,
            self._plant._qpos_before, self._jac, self._M_full, self._M_s, master.dof_adr,
            master.actuator_ids, slave.dof_adr, slave.actuator_ids,
        )  # fmt: skip
        self._rate_limited = 0  # ticks since the last look on which the rate limit acted
        self._stop: tuple[str, float] | None = None  # (why, when) of a safe stop
        self._pack_limits()
        self._reset_operator()
        self._run(0)  # compile the loop now (or load it from numba's cache), not mid-run

    # ----------------------------------------------------------------- properties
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
    def set_hand_target(self, position, wxyz) -> None:
        """Move the hand's target pose ``x_des`` (world m, wxyz); effective at the next tick.

        The target must lie in the master's working volume: within 3 times the master's
        reach of its base (``WORKING_VOLUME``)."""
        p = _finite_vector(position, "position", 3)
        q = _finite_vector(wxyz, "wxyz", 4)
        if not np.any(q):
            raise ValueError(f"wxyz must have nonzero norm (a unit quaternion), got {q.tolist()}")
        q = ep.canonical(q)  # overflow-safe; checked in full before anything is stored
        self._check_in_volume(p, self._plant.master, "hand", "position")
        with self._lock:
            before = self._hand_potential()
            self._target_position, self._target_wxyz = p, q
            # Moving x_des does work on the hand's spring: exactly this jump of L.
            added = self._hand_potential() - before
            self._energy_in += added
            self._energy_since_tick += added
            self._invalidate()

    @contextlib.contextmanager
    def batch(self):
        """``with tele.batch():`` the commands given inside take effect together, at the
        same tick boundary (no tick runs between them)."""
        with self._lock:
            yield

    def set_gains(self, **fields) -> Gains:
        """Change any gains by name (e.g. ``alpha=1.0, K_ps=3000``); returns the new ``Gains``."""
        unknown = sorted(set(fields) - set(Gains.field_names()))
        if unknown:
            raise ValueError(f"unknown gain(s) {unknown}; valid: {list(Gains.field_names())}")
        with self._lock:
            gains = dataclasses.replace(self._gains, **fields)
            with self._accounting():
                self._gains = gains
                self._cache_gains()
                self._pack_limits()
            return gains

    def set_limits(self, **fields) -> Limits:
        """Change any limits by name (``teleop_core.safety.Limits``, e.g.
        ``reflected_force=15.0``); returns the new ``Limits``."""
        unknown = sorted(set(fields) - set(Limits.field_names()))
        if unknown:
            raise ValueError(f"unknown limit(s) {unknown}; valid: {list(Limits.field_names())}")
        with self._lock:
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
            raise ValueError(f"why must be text, got {why!r}")
        with self._lock:
            if self._stop is None:
                self._stop = (why, self._plant.time)
                self._pack_limits()
                self._invalidate()

    def resume(self) -> None:
        """Leave a safe stop where the arms are: the mapping is re-indexed onto the slave's
        pose and the hand's target put on the master's, so nothing jumps."""
        with self._lock:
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
            self.set_hand_target(master.base_position + R_b @ x_m,
                                 ep.from_matrix(R_b @ ep.to_matrix(q_m)))  # fmt: skip
            self._watchdog.rearm()
            self._chatter[:] = 0.0
            self._invalidate()

    def set_control_period(self, control_period: float, substeps: int | None = None) -> None:
        """Set T (s, 0.2 to 20 ms) and optionally the physics substeps per tick."""
        with self._lock:
            self._set_timing(control_period, substeps)
            self._rebuild_walls()  # the artificial walls' guard damping depends on T
            self._pack_limits()  # and so does the largest stable damping

    def set_mode(self, orientation: str | None = None, redundancy: str | None = None) -> None:
        """Switch the orientation error or the redundancy resolution at run time."""
        if orientation is not None:
            _choice(orientation, "orientation", ORIENTATIONS)
        if redundancy is not None:
            _choice(redundancy, "redundancy", REDUNDANCIES)
        with self._lock, self._accounting():
            self._orientation = orientation or self._orientation
            self._redundancy = redundancy or self._redundancy
            # What the watchdog counts as stored depends on the modes: start it afresh.
            self._watchdog.rearm()
            self._chatter[:] = 0.0

    def set_mapping(self, scale: float | None = None, offset=None) -> None:
        """Change the position scale s or the offset o of the workspace mapping, without a jump.

        A new ``scale`` re-indexes the offset so that the mapped master stays where it is;
        a new ``offset`` (m, in the slave's base frame) is ramped in at 0.1 m/s.
        """
        with self._lock:
            mapping = self._mapping
            if scale is not None:
                x_m, _ = self._plant.master.tool_pose()
                here = mapping.position(x_m)
                trial = dataclasses.replace(mapping, scale=scale)  # validates scale
                R = ep.to_matrix(trial.rotation)
                mapping = dataclasses.replace(trial, offset=here - trial.scale * R @ x_m)
            if offset is not None:
                goal = _finite_vector(offset, "offset", 3)
                if np.linalg.norm(goal - mapping.offset) > 10.0:
                    raise ValueError(
                        f"offset must move by at most 10 m at once, got {goal.tolist()}"
                    )
            with self._accounting():
                self._mapping = mapping
            if offset is not None:
                self._offset_goal = goal
            elif scale is not None:
                self._offset_goal = None

    def set_elbow_target(self, position) -> None:
        """Set the desired elbow position ``x_elb_des`` of eq 15 (m, world).

        Only the components that ``K_pselb`` weights matter (by default the height).
        """
        p = _finite_vector(position, "position", 3)
        slave = self._plant.slave
        with self._lock, self._accounting():
            self._elbow_target = slave.base_rotation.T @ (p - slave.base_position)

    def clutch(self, engaged: bool) -> None:
        """Index the master (Jansen et al.'s position-position systems call it a clutch).

        Engaged: the slave holds its commanded pose and the master moves freely, feeling
        nothing. Released: the mapping is re-indexed so that the master's new pose maps
        onto the pose the slave holds, and nothing jumps.
        """
        if not isinstance(engaged, bool):
            raise ValueError(f"engaged must be True or False, got {engaged!r}")
        with self._lock:
            if engaged == self.clutched:
                return
            ev = self._current()
            if engaged:
                with self._accounting():
                    self._hold = (ev.commanded_position.copy(), ev.mapped_wxyz.copy())
                return
            self._index_onto(*self._hold)

    def _index_onto(self, x_hold, q_hold) -> None:
        """Re-index the mapping so that the master's pose maps onto ``x_hold, q_hold`` (the
        slave's base frame), and let go of any hold."""
        x_m, q_m = self._plant.master.tool_pose()
        R_o = ep.to_matrix(self._mapping.rotation)
        tool = ep.from_matrix(ep.to_matrix(q_m).T @ R_o.T @ ep.to_matrix(q_hold))
        offset = x_hold - self._mapping.scale * R_o @ x_m
        with self._accounting():
            self._mapping = dataclasses.replace(self._mapping, offset=offset, tool_rotation=tool)
            self._offset_goal = None
            self._hold = None
            self._faces = {}

    def reset(self) -> None:
        """Return both arms to home at rest, the target to the master's home pose, time to 0.

        Walls, gains, modes and the scale are kept; the offset and clutch are re-indexed.
        """
        with self._lock:
            self._plant.reset()
            self._mapping = self._home_mapping(self._mapping.scale)
            self._stop = None
            self._wall_ramps.clear()
            self._rebuild_walls()
            self._pack_limits()
            self._reset_operator()

    def body_poses(self) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
        """Copies of every body's world position (nbody, 3) and rotation (nbody, 3, 3), and
        the mocap bodies' positions and wxyz, taken between ticks: for drawing."""
        with self._lock:
            d = self._plant.data
            return (d.xpos.copy(), d.xmat.reshape(-1, 3, 3).copy(), d.mocap_pos.copy(),
                    d.mocap_quat.copy())  # fmt: skip

    def step(self, n: int = 1) -> None:
        """Run n control ticks (n * control_period of simulated time)."""
        if isinstance(n, bool) or not isinstance(n, (int, np.integer)) or n < 0:
            raise ValueError(f"n must be a non-negative integer, got {n!r}")
        left = int(n)
        while left > 0:
            with self._lock:
                if self._offset_goal is not None or self._wall_ramps or self._plant.troubled:
                    # a command still ramping in, or MuJoCo's trouble to report: in Python
                    self._tick()
                    left -= 1
                else:
                    left -= self._run(min(left, CHUNK))

    # ---------------------------------------------------------------------- state
    @property
    def state(self) -> State:
        """An immutable snapshot at the current instant (see ``teleop_core.state``)."""
        with self._lock:
            return self._snapshot(self._current())

    # ------------------------------------------------------------------- internals
    def _set_timing(self, control_period, substeps) -> None:
        lo, hi = CONTROL_PERIOD_RANGE
        if isinstance(control_period, bool) or not isinstance(control_period, (int, float)):
            raise ValueError(f"control_period must be a number of seconds, got {control_period!r}")
        if not math.isfinite(control_period) or not lo <= control_period <= hi:
            raise ValueError(
                f"control_period must be in [{lo * 1e3:g}, {hi * 1e3:g}] ms, "
                f"got {control_period!r} s"
            )
        if substeps is None:
            substeps = max(1, math.ceil(control_period / MAX_PHYSICS_STEP - 1e-9))
        if isinstance(substeps, bool) or not isinstance(substeps, (int, np.integer)):
            raise ValueError(f"substeps must be an integer, got {substeps!r}")
        if not 1 <= substeps <= MAX_SUBSTEPS:
            raise ValueError(f"substeps must be in [1, {MAX_SUBSTEPS}], got {substeps}")
        self._control_period, self._substeps = float(control_period), int(substeps)
        self._plant.model.opt.timestep = self._control_period / self._substeps

    def _home_mapping(self, scale: float) -> WorkspaceMapping:
        master, slave = self._plant.master, self._plant.slave
        x_m, q_m = master.tool_pose()
        x_s, q_s = slave.tool_pose()
        R = slave.base_rotation.T @ master.base_rotation  # master base axes into slave base axes
        return WorkspaceMapping.aligning(
            x_m, q_m, x_s, q_s, scale=scale, rotation=ep.from_matrix(R)
        )

    def _reset_operator(self) -> None:
        master = self._plant.master
        x_m, q_m = master.tool_pose()
        R_b = master.base_rotation
        self._target_position = master.base_position + R_b @ x_m
        self._target_wxyz = ep.from_matrix(R_b @ ep.to_matrix(q_m))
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
        self._params: np.ndarray | None = None  # tick.pack(...), rebuilt after a command
        self._sensed = False
        self._previous: np.ndarray | None = None  # the last tick's out: the torques applied
        self._previous_in_loop = False  # whether it is the compiled loop's own buffer
        self._port_work = 0.0  # J the virtual elements did on the arms (``safety.enforce``)
        self._watchdog.rearm()
        self._chatter[:] = 0.0
        self._watch_at = 0.0

    def _pack_limits(self) -> None:
        """The limits as ``safety.enforce`` reads them, with the brakes' and the safe stop's
        damping (N m s/rad) kept below ``SAMPLED_DAMPING M_jj / T`` so that it is stable
        sampled."""
        lim = self._limits.pack()
        master, slave = self._plant.master, self._plant.slave
        self._plant.sense()  # the mass matrix at this instant (idempotent between ticks)
        inertia = np.concatenate((np.diag(master.mass_matrix()), np.diag(slave.mass_matrix())))
        stable = SAMPLED_DAMPING * inertia / self._control_period
        damp = lim[lo.L_DAMP : lo.L_DAMP + 13]
        np.minimum(damp, stable, out=damp)
        # The law's port is every joint it computes a torque for, the passive roll's too:
        # the coupling's energy moves with that joint whether or not the plant applies the
        # torque (dropping it acts after the law, like the limits). Left out, the roll's
        # motion winding the coupling spring read as energy the law made.
        lim[lo.L_PORT : lo.L_PORT + 6] = 1.0
        lim[lo.L_PORT + 6 : lo.L_PORT + 13] = self._gains.alpha
        self._limit_pack = lim
        self._hand_peak = np.array([self._limits.hand_force, self._limits.hand_moment])

    def _stop_scale(self) -> float:
        """1 while running; during a safe stop, ramping from 1 to 0 over STOP_RAMP."""
        if self._stop is None:
            return 1.0
        return max(0.0, 1.0 - (self._plant.time - self._stop[1]) / STOP_RAMP)

    def _invalidate(self) -> None:
        self._cache = None
        self._ready = False
        self._params = None

    def _cache_gains(self) -> None:
        """The gains as the arrays the control law multiplies by, made once per change."""
        g = self._gains
        self._K_slave = g.stiffness_slave(), g.damping_slave()
        self._K_hand = g.stiffness_hand(), g.damping_hand()
        self._K_elbow = np.asarray(g.K_pselb)

    @contextlib.contextmanager
    def _accounting(self):
        """Count the jump of L that a command causes (new gains, a wall) as energy put in."""
        before = self._lyapunov(self._current()).total
        yield
        self._invalidate()
        self._energy_in += self._lyapunov(self._current()).total - before

    def _ensure_sensed(self) -> None:
        if not self._sensed:
            self._plant.sense()
            self._sensed = True

    def _current(self) -> _Evaluation:
        """The control law evaluated at the current state, computed at most once per tick."""
        if self._cache is None:
            if self._ready:  # the loop's own, evaluated at the end of its last call
                out = self._outs[1 - int(self._keep[loop.K_PREVIOUS])].copy()
                walls = self._loop_walls
                self._cache = self._wrap(out, self._fixture_arrays[1], walls[2], walls[3])
            else:
                self._ensure_sensed()
                self._cache = self._evaluate()
        return self._cache

    def _target_in_master_base(self) -> tuple[np.ndarray, np.ndarray]:
        """x_des in the master's base frame, worked out once per target."""
        key = self._target_base_key
        if key is None or key[0] is not self._target_position or key[1] is not self._target_wxyz:
            master = self._plant.master
            R_b = master.base_rotation
            position = R_b.T @ (self._target_position - master.base_position)
            self._target_base = position, ep.from_matrix(R_b.T @ ep.to_matrix(self._target_wxyz))
            self._target_base_key = (self._target_position, self._target_wxyz)
        return self._target_base

    def _hand_potential(self) -> float:
        """The hand spring's energy ``1/2 e_h^T K_phand e_h`` (J) at the current master pose."""
        self._ensure_sensed()
        x_des, q_des = self._target_in_master_base()
        x_m, q_m = self._plant.master.tool_pose()
        K = self._gains.stiffness_hand()
        _, e_h = hand_wrench(x_des, q_des, x_m, q_m, np.zeros(6), K, np.zeros(6))
        return hand_energy(e_h, K, self._hand_peak)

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
        plant.hold_torques(ev.out, self._actuate_wrist_roll)
        self._after_advance(ev, plant.advance(self._substeps))

    def _run(self, n: int) -> int:
        """Up to n ticks in one compiled call (``run.run``); returns how many were done. What
        the compiled loop leaves to Python (a reset, a warning, a watchdog's trip) is done
        here as ``_tick`` does it."""
        plant, d, keep = self._plant, self._plant.data, self._keep
        previous = int(keep[loop.K_PREVIOUS])
        keep[loop.K_CLOCK], keep[loop.K_PORT] = d.time, self._port_work
        keep[loop.K_RATE], keep[loop.K_WATCH_AT] = self._rate_limited, self._watch_at
        keep[loop.K_STOP_AT] = np.nan if self._stop is None else self._stop[1]
        keep[loop.K_ENERGY_IN], keep[loop.K_SCAN] = self._energy_in, plant._scan_countdown
        keep[loop.K_HAS_PREVIOUS] = float(self._previous is not None)
        keep[loop.K_EVALUATED], keep[loop.K_TRIPS] = 0.0, 0.0
        if self._previous is not None and not self._previous_in_loop:
            self._outs[previous] = self._previous
        ids = self._fixture_arrays[1]
        walls = self._loop_walls
        faces, held, active = walls[1], walls[2], walls[3]
        for r, i in enumerate(ids):
            faces[r] = self._faces.get(i, (-1, 0.0))
        ev = self._cache
        if self._ready:  # the last call's own evaluation of this instant, in its buffers
            keep[loop.K_EVALUATED] = 1.0
        elif ev is not None and self._sensed:  # this instant's law, evaluated already: as is
            self._outs[1 - previous] = ev.out
            for r, i in enumerate(ids):
                held[r] = ev.faces.get(i, (-1, 0.0))
            keep[loop.K_EVALUATED] = 1.0
        setting = self._setting
        setting[loop.S_T], setting[loop.S_SUBSTEPS] = self._control_period, self._substeps
        setting[loop.S_TIMESTEP] = plant.model.opt.timestep
        setting[loop.S_WATCH] = float(self._limits.watchdog)
        parts = (self._loop_arrays, walls, self._ints, self._parameters(), self._limit_pack,
                 setting, keep, self._outs, self._watchdog.state, self._chatter)
        if self._bag is None or any(a is not b for a, b in zip(parts, self._bag_parts)):
            self._bag, self._bag_parts = loop.Loop(*parts), parts  # after a command: anew
        done, event = loop.run(n, *self._addresses, self._bag)
        # what the loop carried, back where Python keeps it
        self._port_work, self._rate_limited = float(keep[loop.K_PORT]), int(keep[loop.K_RATE])
        self._watch_at, plant._scan_countdown = float(keep[loop.K_WATCH_AT]), int(keep[loop.K_SCAN])
        if ids:
            self._faces = {i: (int(faces[r, 0]), float(faces[r, 1])) for r, i in enumerate(ids)
                           if faces[r, 0] >= 0}  # fmt: skip
        previous = int(keep[loop.K_PREVIOUS])
        if keep[loop.K_HAS_PREVIOUS] > 0.0:
            self._previous = self._outs[previous]  # the loop's own: written again next call
            self._previous_in_loop = True
        if done:
            plant._clock = float(keep[loop.K_CLOCK])
            self._power_in = self._energy_since_tick / self._control_period if done == 1 else 0.0
            self._energy_since_tick = 0.0
        self._cache = None
        # the next tick's law, evaluated by the loop at its end (or for the watchdog's look):
        # wrapped when read (``_current``)
        self._ready = self._sensed = keep[loop.K_EVALUATED] > 0.0
        if event == loop.SENSED:  # MuJoCo reset its data as it sensed: Python's tick sees it
            self._tick()
            return done + 1
        if event == loop.ADVANCED:  # MuJoCo reset or warned after the physics of a tick
            ev = self._wrap(self._outs[1 - previous].copy(), ids, held, active)
            self._after_advance(ev, plant.advanced(keep[loop.K_CLOCK] + self._substeps
                                                   * plant.model.opt.timestep))  # fmt: skip
            return done + 1
        if event == loop.TRIPPED:
            trips = int(keep[loop.K_TRIPS])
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
            self.stop(f"{trouble} at t = {plant.time:.3f} s; the arms were put back where they"
                      " were a tick before, at rest. Lower the gains, the walls' stiffness or"
                      " the control period, then resume or reset")  # fmt: skip
        self._faces = ev.faces
        self._rate_limited += ev.limit_flags & lo.LIMIT_TORQUE_RATE > 0
        self._previous, self._previous_in_loop = ev.out, False
        self._cache = None
        self._ready = self._sensed = False
        self._port_work += ev.port_work  # the tick before's, now that its motion is known
        self._power_in = self._energy_since_tick / self._control_period
        self._energy_since_tick = 0.0
        if self._wall_ramps:
            self._advance_ramps()
        if (self._stop is None and self._limits.watchdog
                and plant.time - self._watch_at >= WATCH_PERIOD - 1e-12):  # fmt: skip
            dt = plant.time - self._watch_at
            self._watch()
            self._watch_chatter(dt)

    def _watch(self) -> None:
        """The energy watchdog's look: safe-stop if the loop made energy it was not given."""
        dt, self._watch_at = self._plant.time - self._watch_at, self._plant.time
        ev = self._current()
        terms = self._lyapunov(ev, kinetic=False)
        stored = terms.total
        if self._redundancy == "null_space":  # its projected elbow torque has no potential
            stored -= terms.elbow
        # The virtual elements' stored energy plus what they did on the arms, less what
        # the commands put in: constant for a passive law, rising if sampling makes energy.
        X = self._port_work + ev.port_work + stored - self._energy_in
        if self._watchdog.check(X, dt, terms.total):
            self._stop_energy()

    def _stop_energy(self) -> None:
        self.stop(f"energy watchdog: the loop made {self._watchdog.excess:.3g} J it was not "
                  f"given (limit {self._watchdog.limit:.3g} J) at t = {self._plant.time:.3f} s;"
                  " lower the gains or the control period, then resume or reset")  # fmt: skip

    def _stop_chatter(self) -> None:
        window, share = CHATTER
        self.stop(f"limit watchdog: the torques slewed at their rate limit on more than "
                  f"{share:.0%} of the ticks for {window:g} s at t = {self._plant.time:.3f}"
                  " s (the loop chatters against the motors' limits); lower the gains or"
                  " the control period, then resume or reset")  # fmt: skip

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
        if look_for_chatter(self._chatter, ticks * self._control_period / max(dt, 1e-12),
                            self._chatter.size - 1, CHATTER[1]):  # fmt: skip
            self._stop_chatter()

    def _parameters(self) -> np.ndarray:
        """``tick.pack``'s parameters for the settings in force, made once per command."""
        if self._params is None:
            self._params = tick.pack(
                self._plant, self._mapping, self._gains, ORIENTATION_CODES[self._orientation],
                REDUNDANCY_CODES[self._redundancy], self._target_in_master_base(),
                self._elbow_target, self._hand_peak, self._hold,
            )  # fmt: skip
        return self._params

    def _evaluate(self) -> _Evaluation:
        """The whole law at this instant, in every mode: one call of ``tick.evaluate``."""
        plant, d = self._plant, self._plant.data
        plant.site_jacobians(self._jac)
        null_space = self._redundancy == "null_space"
        M_s = self._plant.slave.mass_matrix() if null_space else self._no_mass
        fixtures, ids = self._fixture_arrays
        k = len(ids)
        faces = np.array([self._faces.get(i, (-1, 0.0)) for i in ids], dtype=float).reshape(k, 2)
        held, active = np.zeros((k, 2)), np.zeros((k, ACTIVE_SIZE))
        previous = self._previous
        out = np.empty(lo.O_SIZE)
        channel = self._channel
        tick.evaluate(d.site_xpos, d.site_xmat, d.qvel, d.qpos, self._jac, d.xaxis, d.xanchor,
                      d.subtree_com, d.xipos, d.geom_xpos, d.geom_xmat, M_s, self._ints,
                      self._parameters(), fixtures, faces, held, active, self._shape_args,
                      self._wall_args, self._contact_buffers,
                      (channel.to_slave, channel.to_master, channel.heads),
                      out if previous is None else previous, previous is not None,
                      self._limit_pack, self._control_period, self._stop_scale(), out)  # fmt: skip
        return self._wrap(out, ids, held, active)

    def _wrap(self, out: np.ndarray, ids, held, active) -> _Evaluation:
        """One evaluation's ``out``, artificial walls and contacts as an ``_Evaluation``."""
        ev = _Evaluation()
        ev.out = out
        count = int(out[lo.O_FIX_COUNT])
        ev.fixtures = tuple((ids[int(a[0])], float(a[1]), a[2:5].copy(), a[5:8].copy(),
                             a[8:11].copy()) for a in active[:count])  # fmt: skip
        ev.fixture_energy = float(out[lo.O_FIX_ENERGY])
        ev.faces = {i: (int(held[r, 0]), float(held[r, 1])) for r, i in enumerate(ids)
                    if held[r, 0] >= 0}  # fmt: skip
        boxes = self._wall_boxes
        (ev.contact_walls, ev.contact_shapes, ev.contact_points, ev.contact_forces,
         ev.contact_depth) = self._contact_buffers  # fmt: skip
        ev.contact_k, ev.names = boxes.stiffness, (boxes.ids, self._geom_names)
        ev.count = int(out[lo.O_CONTACTS])
        return ev

    def _lyapunov(self, ev: _Evaluation, kinetic: bool = True) -> LyapunovTerms:
        """L at ``ev``; without the kinetic terms (left 0) when not ``kinetic``."""
        g, master, slave = self._gains, self._plant.master, self._plant.slave
        M_m, M_s = (master.mass_matrix(), slave.mass_matrix()) if kinetic else _NO_MASS
        K_pm = g.alpha * orientation_gains(g.stiffness_slave(), ORIENTATION_CODES[self._orientation])
        elbow = np.asarray(g.K_pselb) if self._redundancy != "off" else np.zeros(3)
        return lyapunov(ev.qd_master, M_m, ev.qd_slave, M_s,
                        ev.error, K_pm, ev.hand_error, g.stiffness_hand(), ev.elbow_error,
                        elbow, ev.contact_depths, ev.contact_stiffness, g.alpha,
                        ev.fixture_energy, self._hand_peak)  # fmt: skip

    def _snapshot(self, ev: _Evaluation) -> State:
        plant = self._plant
        master, slave = plant.master, plant.slave

        # Bases fixed in the world: their poses, and whether their axes are the world's.
        frames = {id(master): master.frame(), id(slave): slave.frame()}

        def world_point(arm, x):
            p, R, aligned = frames[id(arm)]
            return frozen(p + (x if aligned else R @ x))

        def world_pose(arm, x, q):
            p, R, aligned = frames[id(arm)]
            wxyz = q if aligned else ep.from_matrix_unchecked(R @ ep.matrix_unchecked(q))
            return world_point(arm, x), frozen(wxyz)

        def world_vector(arm, v):
            _, R, aligned = frames[id(arm)]
            return frozen(v if aligned else R @ v)

        def world_wrench(arm, w):
            _, R, aligned = frames[id(arm)]
            return frozen(w if aligned else np.concatenate((R @ w[:3], R @ w[3:])))

        def arm_state(arm, law, applied, elbow=None):
            p, q = world_pose(arm, *arm.tool_pose())
            return ArmState(frozen(arm.q), frozen(arm.qd), p, q, frozen(law), elbow,
                            frozen(applied))  # fmt: skip

        mapped_p, mapped_q = world_pose(slave, ev.mapped_position, ev.mapped_wxyz)
        terms = self._lyapunov(ev)
        environment = [c.force for c in ev.contacts if self._walls[c.wall_id].kind == "environment"]
        total = sum(environment, np.zeros(3))  # (np.sum of a list walks its items' attributes)
        fixtures = tuple(
            Contact(wall_id, world_point(slave, surface), world_vector(slave, force))
            for wall_id, _, _, surface, force in ev.fixtures
        )
        return State(
            time=plant.time,
            master=arm_state(master, ev.law_master, ev.tau_master),
            slave=arm_state(
                slave, ev.law_slave, ev.tau_slave, world_point(slave, slave.elbow_position())
            ),  # fmt: skip
            error=frozen(ev.error),
            error_rate=frozen(ev.error_rate),
            mapped_master_position=mapped_p,
            mapped_master_wxyz=mapped_q,
            commanded_position=world_point(slave, ev.commanded_position),
            hand_target_position=frozen(self._target_position),
            hand_target_wxyz=frozen(self._target_wxyz),
            hand_wrench=world_wrench(master, ev.hand_wrench),
            reflected_wrench=world_wrench(master, ev.reflected_wrench),
            artificial_wrench=world_wrench(master, ev.artificial_wrench),
            contacts=ev.contacts,
            contact_depths=ev.contact_depths,
            contact_geoms=ev.contact_geoms,
            contact_force=frozen(total),
            artificial_contacts=fixtures,
            elbow_error=world_vector(slave, ev.elbow_error),
            lyapunov=terms.total,
            lyapunov_terms=terms,
            power_in=self._power_in,
            energy_in=self._energy_in,
            clutched=self.clutched,
            orientation=self._orientation,
            redundancy=self._redundancy,
            limits_active=active_limits(ev.limit_flags),
            safe_stop=self.safe_stop,
            watchdog_excess=self._watchdog.excess,
        )
