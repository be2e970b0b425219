"""What a ``Teleoperator`` reads of its own loop: the law evaluated at this instant (at
most once per tick, or the compiled loop's own evaluation), its Lyapunov function, and the
immutable ``State`` built from them.

A mixin of ``Teleoperator`` (``teleop_core.teleoperator``), which owns the state.
"""

from __future__ import annotations

import contextlib

import numpy as np

from teleop_core import euler_parameters as ep
from teleop_core import layout as lo
from teleop_core import run as loop
from teleop_core import tick
from teleop_core.controller import (
    EULER_ANGLES,
    EULER_PARAMETERS,
    hand_energy,
    hand_wrench,
    orientation_gains,
)
from teleop_core.evaluation import Evaluation as _Evaluation
from teleop_core.fixtures import ACTIVE_SIZE
from teleop_core.lyapunov import LyapunovTerms, lyapunov
from teleop_core.safety import active_limits
from teleop_core.state import ArmState, State, frozen
from teleop_core.walls import Contact

__all__ = ["ORIENTATION_CODES", "REDUNDANCY_CODES", "Snapshots"]

ORIENTATION_CODES = {"euler_parameters": EULER_PARAMETERS, "euler_angles": EULER_ANGLES}
REDUNDANCY_CODES = {"elbow": tick.ELBOW, "null_space": tick.NULL_SPACE, "off": tick.OFF}
_NO_MASS = np.zeros((6, 6)), np.zeros((7, 7))


class Snapshots:
    """``Teleoperator``'s evaluation of the law and its snapshots (a mixin)."""

    def _invalidate(self) -> None:
        self._cache = None
        self._ready = False
        self._params = None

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
