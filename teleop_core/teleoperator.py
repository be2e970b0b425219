"""``Teleoperator``: the paper's complete bilateral stiffness-control loop, headless.

Each control tick (period T, default 1 ms) reads the plant, runs both stiffness
controllers (eqs 16-17), the redundancy torque (eq 15), the operator's hand (eq 24)
and the environment walls (eq 28), holds the torques for ``substeps`` physics steps,
and accumulates the energy the hand puts in. ``state`` returns an immutable snapshot
with the Lyapunov function (eq 22) at the current instant.

    from teleop_core import Teleoperator
    tele = Teleoperator()
    p = tele.state.hand_target_position
    tele.set_hand_target(p + [0.05, 0, 0], tele.state.hand_target_wxyz)
    tele.step(2000)                       # 2 s
    print(tele.state.error, tele.state.lyapunov)

Commands may come from another thread while one thread steps; they take effect at
the next tick boundary. Bad input raises ``ValueError`` and changes nothing.
"""

from __future__ import annotations

import contextlib
import dataclasses
import math
import threading
from pathlib import Path
from typing import NamedTuple

import numpy as np

from teleop_core import euler_parameters as ep
from teleop_core.controller import coupling, hand_wrench, redundancy_torque
from teleop_core.gains import Gains
from teleop_core.lyapunov import LyapunovTerms, lyapunov
from teleop_core.mapping import DEFAULT_SCALE, WorkspaceMapping
from teleop_core.plant import Plant
from teleop_core.state import ArmState, State, frozen
from teleop_core.walls import Contact, Wall, contact_force, point_in_box

__all__ = ["Teleoperator"]

CONTROL_PERIOD_RANGE = (0.2e-3, 20e-3)  # s
MAX_PHYSICS_STEP = 0.5e-3  # s; the plant integrates at least this finely by default
MAX_SUBSTEPS = 200


class _Evaluation(NamedTuple):
    """Everything one pass of the control law computes at one instant (internal)."""

    tau_master: np.ndarray
    tau_slave: np.ndarray
    tau_hand: np.ndarray
    tau_env: np.ndarray
    error: np.ndarray
    error_rate: np.ndarray
    hand_wrench: np.ndarray  # master base frame
    hand_error: np.ndarray
    reflected_wrench: np.ndarray  # master base frame
    contacts: tuple[Contact, ...]
    contact_depths: tuple[float, ...]  # m, one per contact
    contact_geoms: tuple[str, ...]  # the slave geom of each contact
    elbow_error: np.ndarray
    mapped_position: np.ndarray  # slave base frame
    mapped_wxyz: np.ndarray
    qd_master: np.ndarray
    qd_slave: np.ndarray


def _finite_vector(value, name: str, size: int) -> np.ndarray:
    a = np.asarray(value, dtype=float) if not isinstance(value, str) else None
    if a is None or a.shape != (size,):
        raise ValueError(f"{name} must be {size} numbers, got {value!r}")
    if not np.all(np.isfinite(a)):
        raise ValueError(f"{name} must be finite, got {a.tolist()}")
    return a


class Teleoperator:
    """The bilateral loop: Kraft-style master, CESARm-style slave, hand, walls, monitors.

    Options: ``scene`` (an MJCF path, default ``assets/scene.xml``), ``gains``
    (``Gains``), ``control_period`` (s, in [0.2, 20] ms), ``substeps`` (physics steps
    per tick, default the fewest that keep the physics step <= 0.5 ms), ``scale``
    (position scale s of the workspace mapping), ``actuate_wrist_roll`` (drive the
    Kraft's passive wrist roll too, as the stability proof assumes), ``max_walls``.
    """

    def __init__(self, scene: str | Path | None = None, gains: Gains | None = None,
                 control_period: float = 1e-3, substeps: int | None = None,
                 scale: float = DEFAULT_SCALE, actuate_wrist_roll: bool = False,
                 max_walls: int = 16):  # fmt: skip
        if gains is not None and not isinstance(gains, Gains):
            raise ValueError(f"gains must be a teleop_core.Gains, got {type(gains).__name__}")
        if not isinstance(actuate_wrist_roll, bool):
            raise ValueError(
                f"actuate_wrist_roll must be True or False, got {actuate_wrist_roll!r}"
            )
        self._lock = threading.RLock()
        self._plant = Plant(scene, max_walls=max_walls)
        self._gains = gains or Gains()
        self._actuate_wrist_roll = actuate_wrist_roll
        self._walls: dict[int, Wall] = {}
        self._wall_slot: dict[int, int] = {}
        self._next_wall_id = 0
        self._control_period = 1e-3
        self._substeps = 2
        self._set_timing(control_period, substeps)
        self._mapping = self._home_mapping(scale)
        self._elbow_target = self._plant.slave.elbow_position()
        self._reset_operator()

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
    def force_ratio(self) -> float:
        """Static ratio of the force reflected to the operator to the slave's contact force.

        ``alpha s``: the force scale times the position scale of the mapping.
        """
        return self._gains.alpha * self._mapping.scale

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

    # ------------------------------------------------------------------- commands
    def set_hand_target(self, position, wxyz) -> None:
        """Move the hand's target pose ``x_des`` (world m, wxyz); effective at the next tick."""
        p = _finite_vector(position, "position", 3)
        q = _finite_vector(wxyz, "wxyz", 4)
        if np.linalg.norm(q) < 1e-9:
            raise ValueError(f"wxyz must have nonzero norm (a unit quaternion), got {q.tolist()}")
        with self._lock:
            before = self._hand_potential()
            self._target_position, self._target_wxyz = p, ep.canonical(q)
            # Moving x_des does work on the hand's spring: exactly this jump of L.
            added = self._hand_potential() - before
            self._energy_in += added
            self._energy_since_tick += added
            self._invalidate()

    def set_gains(self, **fields) -> Gains:
        """Change any gains by name (e.g. ``alpha=1.0, K_ps=3000``); returns the new ``Gains``."""
        unknown = sorted(set(fields) - set(Gains.field_names()))
        if unknown:
            raise ValueError(f"unknown gain(s) {unknown}; valid: {list(Gains.field_names())}")
        with self._lock:
            gains = dataclasses.replace(self._gains, **fields)
            with self._accounting():
                self._gains = gains
            return gains

    def set_control_period(self, control_period: float, substeps: int | None = None) -> None:
        """Set T (s, 0.2 to 20 ms) and optionally the physics substeps per tick."""
        with self._lock:
            self._set_timing(control_period, substeps)

    def add_wall(self, center, size, wxyz=(1.0, 0.0, 0.0, 0.0), stiffness: float = 5000.0,
                 damping: float = 200.0) -> int:  # fmt: skip
        """Add an environment wall: a box (world center m, full edge lengths m, wxyz),
        stiffness N/m, damping N s/m. Returns its id."""
        wall = Wall(center, size, wxyz, stiffness, damping)
        with self._lock:
            free = sorted(set(range(self._plant.max_walls)) - set(self._wall_slot.values()))
            if not free:
                raise ValueError(f"at most {self._plant.max_walls} walls; remove one first")
            wall_id = self._next_wall_id
            self._next_wall_id += 1
            with self._accounting():
                self._walls[wall_id], self._wall_slot[wall_id] = wall, free[0]
                self._plant.set_wall(free[0], wall.center, wall.wxyz, wall.size)
            return wall_id

    def remove_wall(self, wall_id: int) -> None:
        with self._lock:
            if wall_id not in self._walls:
                raise ValueError(f"no wall with id {wall_id!r}; walls: {sorted(self._walls)}")
            with self._accounting():
                self._plant.park_wall(self._wall_slot.pop(wall_id))
                del self._walls[wall_id]

    def reset(self) -> None:
        """Return both arms to home at rest, the target to the master's home pose, time to 0.

        Walls, gains, mapping and modes are kept.
        """
        with self._lock:
            self._plant.reset()
            self._reset_operator()

    def step(self, n: int = 1) -> None:
        """Run n control ticks (n * control_period of simulated time)."""
        if isinstance(n, bool) or not isinstance(n, (int, np.integer)) or n < 0:
            raise ValueError(f"n must be a non-negative integer, got {n!r}")
        for _ in range(int(n)):
            with self._lock:
                self._tick()

    # ---------------------------------------------------------------------- state
    @property
    def state(self) -> State:
        """An immutable snapshot at the current instant (see ``teleop_core.state``)."""
        with self._lock:
            ev = self._current()
            return self._snapshot(ev)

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
        self._energy_in = 0.0
        self._energy_since_tick = 0.0
        self._power_in = 0.0
        self._cache: _Evaluation | None = None
        self._sensed = False

    def _invalidate(self) -> None:
        self._cache = None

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
            self._ensure_sensed()
            self._cache = self._evaluate()
        return self._cache

    def _target_in_master_base(self) -> tuple[np.ndarray, np.ndarray]:
        master = self._plant.master
        R_b = master.base_rotation
        position = R_b.T @ (self._target_position - master.base_position)
        return position, ep.from_matrix(R_b.T @ ep.to_matrix(self._target_wxyz))

    def _hand_potential(self) -> float:
        """The hand spring's energy ``1/2 e_h^T K_phand e_h`` (J) at the current master pose."""
        self._ensure_sensed()
        x_des, q_des = self._target_in_master_base()
        x_m, q_m = self._plant.master.tool_pose()
        K = self._gains.stiffness_hand()
        _, e_h = hand_wrench(x_des, q_des, x_m, q_m, np.zeros(6), K, np.zeros(6))
        return 0.5 * float(e_h @ (K * e_h))

    def _tick(self) -> None:
        ev = self._current()
        plant = self._plant
        plant.clear_external()
        plant.master.apply_torque(ev.tau_master, drive_unactuated=self._actuate_wrist_roll)
        plant.slave.apply_torque(ev.tau_slave)
        plant.master.apply_external(ev.tau_hand)
        plant.slave.apply_external(ev.tau_env)
        plant.advance(self._substeps)
        self._cache = None
        self._sensed = False
        self._power_in = self._energy_since_tick / self._control_period
        self._energy_since_tick = 0.0

    def _evaluate(self) -> _Evaluation:
        plant, g, mapping = self._plant, self._gains, self._mapping
        master, slave = plant.master, plant.slave
        qd_m, qd_s = master.qd, slave.qd
        x_m, q_m = master.tool_pose()
        x_s, q_s = slave.tool_pose()
        J_mfr, J_sfr = master.tool_jacobian(), slave.tool_jacobian()

        # Bilateral coupling in the slave's workspace (eqs 16-17, 20-21).
        x_m_mapped = mapping.position(x_m)
        q_m_mapped = ep.from_matrix(mapping.orientation_matrix(ep.to_matrix(q_m)))
        c = coupling(x_m_mapped, q_m_mapped, mapping.jacobian(J_mfr), qd_m, x_s, q_s, J_sfr, qd_s,
                     g.stiffness_slave(), g.damping_slave(), g.alpha)  # fmt: skip
        on_master_mapped = g.alpha * np.concatenate((c.wrench[:3], c.W.T @ c.wrench[3:]))
        reflected = mapping.wrench_to_master(on_master_mapped)

        # Redundancy (eq 15) and the slave's gravity feedforward.
        x_elb = slave.elbow_position()
        tau_red = redundancy_torque(slave.elbow_jacobian(), self._elbow_target, x_elb, g.K_pselb,
                                    g.k_damp, qd_s)  # fmt: skip
        tau_slave = c.tau_slave + slave.gravity_torque() + tau_red
        tau_master = c.tau_master + master.gravity_torque()

        # The operator's hand (eq 24), acting through J_mfr^T (eq 23).
        x_des, q_des = self._target_in_master_base()
        F_hand, e_h = hand_wrench(x_des, q_des, x_m, q_m, J_mfr @ qd_m, g.stiffness_hand(),
                                  g.damping_hand())  # fmt: skip
        tau_hand = J_mfr.T @ F_hand

        contacts, depths, geoms, tau_env = self._environment(qd_s)
        mapped_wxyz = ep.from_matrix(mapping.orientation_matrix(ep.to_matrix(q_m)))
        return _Evaluation(
            tau_master, tau_slave, tau_hand, tau_env, c.error, c.error_rate, F_hand, e_h,
            reflected, contacts, depths, geoms, self._elbow_target - x_elb, x_m_mapped, mapped_wxyz,
            qd_m, qd_s,
        )  # fmt: skip

    def _environment(self, qd_s):
        """Eq 28 at every slave geom inside any wall; their joint torques through J^T (eq 25)."""
        plant, slave = self._plant, self._plant.slave
        tau = np.zeros(slave.n)
        contacts, depths, geoms = [], [], []
        R_b = slave.base_rotation
        for wall_id, wall in self._walls.items():
            slot = self._wall_slot[wall_id]
            R_w, half = wall.rotation, 0.5 * wall.size
            wall_radius = float(np.linalg.norm(half))
            for geom in slave.collision_geoms:
                centre, radius = plant.geom_bound(geom)
                if np.linalg.norm(centre - wall.center) > radius + wall_radius:
                    continue
                dist, a, b = plant.wall_distance(slot, geom, 0.0)
                if dist >= 0.0:
                    continue
                sdf_a, face_a = point_in_box(a, wall.center, R_w, half)
                sdf_b, face_b = point_in_box(b, wall.center, R_w, half)
                deep, surface, face = (a, b, face_a) if sdf_a <= sdf_b else (b, a, face_b)
                gap = surface - deep
                normal = gap / np.linalg.norm(gap) if np.linalg.norm(gap) > 1e-9 else face
                J_c = slave.point_jacobian(deep, plant.geom_body(geom))
                velocity = R_b @ (J_c @ qd_s)
                depth = -dist
                force = contact_force(depth, normal @ velocity, normal, wall.stiffness,
                                      wall.damping)  # fmt: skip
                tau += J_c.T @ (R_b.T @ force)
                contacts.append(Contact(wall_id, frozen(deep), frozen(force)))
                depths.append(depth)
                geoms.append(plant.geom_name(geom))
        return tuple(contacts), tuple(depths), tuple(geoms), tau

    def _lyapunov(self, ev: _Evaluation) -> LyapunovTerms:
        g, master, slave = self._gains, self._plant.master, self._plant.slave
        depths = ev.contact_depths
        K_env = [self._walls[c.wall_id].stiffness for c in ev.contacts]
        return lyapunov(ev.qd_master, master.mass_matrix(), ev.qd_slave, slave.mass_matrix(),
                        ev.error, g.alpha * g.stiffness_slave(), ev.hand_error, g.stiffness_hand(),
                        ev.elbow_error, g.K_pselb, depths, K_env, g.alpha)  # fmt: skip

    def _snapshot(self, ev: _Evaluation) -> State:
        plant = self._plant
        master, slave = plant.master, plant.slave

        def world_pose(arm, x, q):
            R_b = arm.base_rotation
            return frozen(arm.base_position + R_b @ x), frozen(
                ep.from_matrix(R_b @ ep.to_matrix(q))
            )

        def world_wrench(arm, w):
            R_b = arm.base_rotation
            return frozen(np.concatenate((R_b @ w[:3], R_b @ w[3:])))

        def arm_state(arm, tau, elbow=None):
            p, q = world_pose(arm, *arm.tool_pose())
            return ArmState(frozen(arm.q), frozen(arm.qd), p, q, frozen(tau), elbow)

        elbow_world = frozen(slave.base_position + slave.base_rotation @ slave.elbow_position())
        mapped_p, mapped_q = world_pose(slave, ev.mapped_position, ev.mapped_wxyz)
        terms = self._lyapunov(ev)
        total = np.sum([c.force for c in ev.contacts], axis=0) if ev.contacts else np.zeros(3)
        return State(
            time=plant.time,
            master=arm_state(master, ev.tau_master),
            slave=arm_state(slave, ev.tau_slave, elbow_world),
            error=frozen(ev.error),
            error_rate=frozen(ev.error_rate),
            mapped_master_position=mapped_p,
            mapped_master_wxyz=mapped_q,
            hand_target_position=frozen(self._target_position),
            hand_target_wxyz=frozen(self._target_wxyz),
            hand_wrench=world_wrench(master, ev.hand_wrench),
            reflected_wrench=world_wrench(master, ev.reflected_wrench),
            contacts=ev.contacts,
            contact_depths=ev.contact_depths,
            contact_geoms=ev.contact_geoms,
            contact_force=frozen(total),
            elbow_error=frozen(slave.base_rotation @ ev.elbow_error),
            lyapunov=terms.total,
            lyapunov_terms=terms,
            power_in=self._power_in,
            energy_in=self._energy_in,
        )
