"""What a ``Teleoperator`` reads of its own loop: the law evaluated at this instant (at
most once per tick, or the compiled loop's own evaluation), its Lyapunov function, and the
immutable ``State`` built from them.

A mixin of ``Teleoperator`` (``teleop_core.teleoperator``), which owns the state.
"""

from __future__ import annotations

import contextlib

import mujoco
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
)
from teleop_core.evaluation import Evaluation as _Evaluation
from teleop_core.fixtures import ACTIVE_SIZE
from teleop_core.lyapunov import LyapunovTerms
from teleop_core.safety import active_limits
from teleop_core.state import ArmState, State, frozen
from teleop_core.walls import Contact

__all__ = ["ORIENTATION_CODES", "REDUNDANCY_CODES", "Snapshots"]

ORIENTATION_CODES = {"euler_parameters": EULER_PARAMETERS, "euler_angles": EULER_ANGLES}
REDUNDANCY_CODES = {"elbow": tick.ELBOW, "null_space": tick.NULL_SPACE, "off": tick.OFF}


def _read_only(a: np.ndarray) -> np.ndarray:
    """``a``, a fresh array, made read-only in place (no copy)."""
    a.setflags(write=False)
    return a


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
        """L at ``ev`` (eq 22): the springs' terms as the tick computed them
        (``lyapunov.potential``), the kinetic ones from the arms' mass matrices now (left 0
        when not ``kinetic``)."""
        kinetic_m = kinetic_s = 0.0
        if kinetic:  # M qd in one call: the arms are separate trees, M is block-diagonal
            plant, qd = self._plant, self._qd_full
            m, s = self._dof_slices  # each arm's dofs (consecutive: ``tick.integers``)
            qd[m], qd[s] = ev.qd_master, ev.qd_slave
            M_qd = self._M_qd
            mujoco.mj_mulM(plant.model, plant.data, M_qd, qd)
            kinetic_m = 0.5 * float(ev.qd_master @ M_qd[m])
            kinetic_s = 0.5 * self._gains.alpha * float(ev.qd_slave @ M_qd[s])
        coupling, hand, elbow, contact = ev.out[lo.O_V : lo.O_V + 4].tolist()
        return LyapunovTerms(kinetic_m, kinetic_s, coupling, hand, elbow, contact,
                             ev.fixture_energy)  # fmt: skip

    def _snapshot(self, ev: _Evaluation) -> State:
        plant = self._plant
        master, slave = plant.master, plant.slave

        # Bases fixed in the world: their poses, and whether their axes are the world's.
        frames = {id(master): master.frame(), id(slave): slave.frame()}

        out = frozen(ev.out)  # the snapshot's own copy: its views below are read-only too

        def world_point(arm, x):
            p, R, aligned = frames[id(arm)]
            return _read_only(p + (x if aligned else R @ x))

        def world_pose(arm, x, q):
            p, R, aligned = frames[id(arm)]
            wxyz = q if aligned else ep.from_matrix_unchecked(R @ ep.matrix_unchecked(q))
            return world_point(arm, x), _read_only(wxyz) if not aligned else wxyz

        def world_vector(arm, v):
            _, R, aligned = frames[id(arm)]
            return frozen(v) if aligned else _read_only(R @ v)

        def world_wrench(arm, w):
            _, R, aligned = frames[id(arm)]
            return w if aligned else _read_only(np.concatenate((R @ w[:3], R @ w[3:])))

        def arm_state(arm, first, qd, x, law, tau, elbow=None):
            p, q = world_pose(arm, out[x : x + 3], out[x + 3 : x + 7])
            q_arm = out[lo.O_Q + first : lo.O_Q + first + arm.n]
            return ArmState(q_arm, out[qd : qd + arm.n], p, q, out[law : law + arm.n], elbow,
                            out[tau : tau + arm.n])  # fmt: skip

        mapped_p, mapped_q = world_pose(slave, out[lo.O_XMAP : lo.O_XMAP + 3],
                                       out[lo.O_QMAP : lo.O_QMAP + 4])  # fmt: skip
        terms = self._lyapunov(ev)
        contacts = ev.contacts
        environment = [c.force for c in contacts if self._walls[c.wall_id].kind == "environment"]
        total = sum(environment, np.zeros(3))  # (np.sum of a list walks its items' attributes)
        fixtures = tuple(
            Contact(wall_id, world_point(slave, surface), world_vector(slave, force))
            for wall_id, _, _, surface, force in ev.fixtures
        )
        return State(
            time=plant.time,
            master=arm_state(master, 0, lo.O_QDM, lo.O_XM, lo.O_LAW, lo.O_TAU_M),
            slave=arm_state(slave, master.n, lo.O_QDS, lo.O_XS, lo.O_LAW + master.n, lo.O_TAU_S,
                            world_point(slave, out[lo.O_XELB : lo.O_XELB + 3])),  # fmt: skip
            error=out[lo.O_E : lo.O_E + 6],
            error_rate=out[lo.O_EDOT : lo.O_EDOT + 6],
            mapped_master_position=mapped_p,
            mapped_master_wxyz=mapped_q,
            commanded_position=world_point(slave, out[lo.O_XCMD : lo.O_XCMD + 3]),
            hand_target_position=frozen(self._target_position),
            hand_target_wxyz=frozen(self._target_wxyz),
            hand_wrench=world_wrench(master, out[lo.O_FH : lo.O_FH + 6]),
            reflected_wrench=world_wrench(master, out[lo.O_REFL : lo.O_REFL + 6]),
            artificial_wrench=world_wrench(master, out[lo.O_ART : lo.O_ART + 6]),
            contacts=contacts,
            contact_depths=ev.contact_depths,
            contact_geoms=ev.contact_geoms,
            contact_force=frozen(total),
            artificial_contacts=fixtures,
            elbow_error=world_vector(slave, out[lo.O_EELB : lo.O_EELB + 3]),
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
