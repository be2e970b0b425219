"""What a ``Teleoperator`` reads of its own loop: the law evaluated at this instant (at
most once per tick, or the compiled loop's own evaluation), its Lyapunov function, and the
immutable ``State`` built from them.

A mixin of ``Teleoperator`` (``teleop_core.loop.teleoperator``), which owns the state.
"""

from __future__ import annotations

import contextlib

import mujoco
import numpy as np

from teleop_core.kernel import layout as lo
from teleop_core.kernel import parameters, tick, world
from teleop_core.kernel import run as loop
from teleop_core.kernel.evaluation import Evaluation as _Evaluation
from teleop_core.kernel.evaluation import lyapunov_terms
from teleop_core.law.composed import hand_wrench
from teleop_core.law.controller import hand_energy
from teleop_core.law.lyapunov import LyapunovTerms
from teleop_core.law.modes import ORIENTATIONS, REDUNDANCIES
from teleop_core.loop.state import State
from teleop_core.math import euler_parameters as ep

__all__ = ["Snapshots"]


class Snapshots:
    """``Teleoperator``'s evaluation of the law and its snapshots (a mixin)."""

    def _invalidate(self) -> None:
        self._cache = None
        self._ready = False
        self._params = self._bag = None  # the parameters, then the loop's parts, anew

    @contextlib.contextmanager
    def _accounting(self):
        """Count the jump of L that a command causes (new gains, a wall) as energy put in."""
        before = self._lyapunov(self._current()).total
        yield
        self._invalidate()
        self._energy_in += self._lyapunov(self._current()).total - before

    def body_poses(self) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
        """Copies of every body's world position (nbody, 3) and rotation (nbody, 3, 3), and
        the mocap bodies' positions and wxyz, taken between ticks: for drawing."""
        with self._lock:
            d = self._plant.data
            return (
                d.xpos.copy(),
                d.xmat.reshape(-1, 3, 3).copy(),
                d.mocap_pos.copy(),
                d.mocap_quat.copy(),
            )

    def _ensure_sensed(self) -> None:
        if not self._sensed:
            self._plant.sense()
            self._sensed = True

    def _current(self) -> _Evaluation:
        """The control law evaluated at the current state, computed at most once per tick:
        the compiled loop's own evaluation at the end of its last call, or ``_evaluate``'s
        into the same buffers (which the loop's next tick then applies as they are)."""
        if self._cache is None:
            if not self._ready:
                self._ensure_sensed()
                self._evaluate()
            self._cache = self._wrap()
        return self._cache

    @property
    def _out_now(self) -> np.ndarray:
        """The loop's buffer of this instant's output (the other holds the last tick's)."""
        return self._outs[1 - int(self._keep[loop.K_PREVIOUS])]

    def _target_in_master_base(self) -> tuple[np.ndarray, np.ndarray]:
        """x_des in the master's base frame, worked out once per target."""
        key = self._target_base_key
        if key is None or key[0] is not self._target_position or key[1] is not self._target_wxyz:
            master = self._plant.master
            R_b = master.base_rotation
            position = R_b.T @ (self._target_position - master.base_position)
            turned = R_b.T @ ep.to_matrix(self._target_wxyz)  # a rotation: needs no check
            self._target_base = position, ep.from_matrix_unchecked(turned)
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
        """``parameters.pack``'s parameters for the settings in force, made once per command."""
        if self._params is None:
            self._params = parameters.pack(
                self._plant,
                self._mapping,
                self._gains,
                ORIENTATIONS.code(self._orientation),
                REDUNDANCIES.code(self._redundancy),
                self._target_in_master_base(),
                self._elbow_target,
                self._hand_peak,
                self._hold,
            )
        return self._params

    def _evaluate(self) -> None:
        """The whole law at this instant, in every mode: one call of ``tick.evaluate``, into
        the compiled loop's buffers (this tick's output, the faces held, the active walls)."""
        plant, d = self._plant, self._plant.data
        plant.site_jacobians(self._jac)
        if self._redundancy == "null_space":  # the slave tool's J M^-1, as the loop has it
            mujoco.mj_solveM(plant.model, d, self._jac_minv, self._jac[6:12])
        fixtures = self._fixture_arrays[0]
        _, faces, held, active = self._loop_walls[:4]
        previous, out = self._previous, self._out_now
        channel = self._channel
        tick.evaluate(
            d.site_xpos,
            d.site_xmat,
            d.qvel,
            d.qpos,
            self._jac,
            d.xaxis,
            d.xanchor,
            d.subtree_com,
            d.xipos,
            d.geom_xpos,
            d.geom_xmat,
            self._jac_minv,
            self._ints,
            self._parameters(),
            fixtures,
            faces,
            held,
            active,
            self._shape_args,
            self._wall_args,
            self._contact_buffers,
            channel.arrays(),
            out if previous is None else previous,
            previous is not None,
            self._limit_pack,
            self._control_period,
            self._stop_scale(),
            out,
        )
        self._ready = True

    def _wrap(self) -> _Evaluation:
        """This instant's evaluation, in the loop's buffers, as an ``_Evaluation`` (its output
        copied; the artificial walls' and the contacts' rows read in place)."""
        ev = _Evaluation()
        ev.out = out = self._out_now.copy()
        ev.nm, ev.ns = self._plant.master.n, self._plant.slave.n
        ev.fixture_ids, (_, _, ev.held, ev.active) = self._fixture_arrays[1], self._loop_walls[:4]
        ev.fixture_energy = float(out[lo.O_FIX_ENERGY])
        ev.contact_walls, ev.count = self._contact_buffers[0], int(out[lo.O_CONTACTS])
        return ev

    def _lyapunov(self, ev: _Evaluation, kinetic: bool = True) -> LyapunovTerms:
        """L at ``ev`` (eq 22): the springs' terms as the tick computed them
        (``lyapunov.potential``), the kinetic ones from the arms' mass matrices now
        (``world.kinetic``; left 0 when not ``kinetic``)."""
        kinetic_m = kinetic_s = 0.0
        if kinetic:
            kinetic_m, kinetic_s = world.kinetic(
                *self._addresses, ev.out, self._ints, self._gains.alpha, self._qd_full, self._M_qd
            )
        return lyapunov_terms(ev.out, kinetic_m, kinetic_s)

    def _snapshot(self, ev: _Evaluation) -> State:
        plant = self._plant
        # the snapshot's own copy of the tick's output, then the same in the world frame,
        # the kinetic energies and the contacts (``world.numbers``), read-only: the
        # snapshot's fields are made of it
        fixed = int(ev.out[lo.O_FIX_COUNT])
        snap = np.empty(lo.O_SIZE + lo.W_SIZE + lo.C_SIZE * ev.count + lo.A_SIZE * fixed)
        snap[: lo.O_SIZE] = ev.out
        world.numbers(
            *self._addresses,
            self._parameters(),
            self._ints,
            self._gains.alpha,
            self._qd_full,
            self._M_qd,
            self._contact_buffers,
            self._loop_walls[3],
            snap,
        )
        w = snap[lo.O_SIZE :]
        w[lo.W_XDES : lo.W_XDES + 3] = self._target_position
        w[lo.W_QDES : lo.W_QDES + 4] = self._target_wxyz
        snap.setflags(write=False)
        return State(
            numbers=snap,
            names=self._contact_names,
            time=plant.time,
            power_in=self._power_in,
            energy_in=self._energy_in,
            clutched=self.clutched,
            orientation=self._orientation,
            redundancy=self._redundancy,
            safe_stop=self.safe_stop,
            watchdog_excess=self._watchdog.excess,
            channel=None if self._channel.direct else self._channel.figures(),
        )
