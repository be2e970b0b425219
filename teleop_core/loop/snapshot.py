"""``Snapshots``: what a ``Teleoperator`` reads of its own loop: the law evaluated at this
instant (at most once per tick, or the compiled loop's own evaluation), its Lyapunov
function (eq 22), and the immutable ``State`` built from them.

A part the others are given: a command counts the jump of L it causes as energy put in
(``accounting``), a wall placed asks whether the arm is inside it (``current``), the
watchdog reads L at its look. It reads the pair (``pair.Pair``) and the loop's data
(``data.LoopData``: the settings in force, the walls' stacked forms, the loop's buffers)
and writes only the buffers of this instant's law, where the compiled loop's next tick
applies it as it is. Its own state is the hand's target in the master's base frame,
worked out once per target.
"""

from __future__ import annotations

import contextlib
import math
from collections.abc import Iterator

import mujoco
import numpy as np

from teleop_core.kernel import layout as lo
from teleop_core.kernel import parameters, tick, world
from teleop_core.kernel.evaluation import Evaluation, lyapunov_terms
from teleop_core.kernel.safety import stop_scale
from teleop_core.law.composed import hand_wrench
from teleop_core.law.controller import hand_energy
from teleop_core.law.lyapunov import LyapunovTerms
from teleop_core.law.modes import NULL_SPACE, ORIENTATIONS, REDUNDANCIES
from teleop_core.loop.data import LoopData
from teleop_core.loop.pair import Pair
from teleop_core.loop.state import State
from teleop_core.math import euler_parameters as ep

__all__ = ["STOP_RAMP", "BodyPoses", "Snapshots"]

STOP_RAMP = 0.25  # s over which a safe stop ramps the stiffnesses to zero

BodyPoses = tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]


class Snapshots:
    """The law at this instant, its Lyapunov function and the snapshots (the module
    docstring)."""

    def __init__(self, pair: Pair, data: LoopData) -> None:
        self._pair, self._data = pair, data
        self._target_base: tuple[np.ndarray, np.ndarray] | None = None
        self._target_key: tuple | None = None  # the target it was worked out for

    def forget_target(self) -> None:
        """The hand's target is the operator's home again: work it out afresh."""
        self._target_key = None

    @contextlib.contextmanager
    def accounting(self) -> Iterator[None]:
        """Count the jump of L that a command causes (new gains, a wall) as energy put in."""
        data = self._data
        before = self.lyapunov(self.current()).total
        yield
        data.invalidate()
        data.energy_in += self.lyapunov(self.current()).total - before

    def body_poses(self) -> BodyPoses:
        """Copies of every body's world position (nbody, 3) and rotation (nbody, 3, 3), and
        the mocap bodies' positions and wxyz, taken between ticks: for drawing."""
        d = self._pair.plant.data
        return (
            d.xpos.copy(),
            d.xmat.reshape(-1, 3, 3).copy(),
            d.mocap_pos.copy(),
            d.mocap_quat.copy(),
        )

    def ensure_sensed(self) -> None:
        data = self._data
        if not data.sensed:
            self._pair.plant.sense()
            data.sensed = True

    def current(self) -> Evaluation:
        """The control law evaluated at the current state, computed at most once per tick:
        the compiled loop's own evaluation at the end of its last call, or ``evaluate``'s
        into the same buffers (which the loop's next tick then applies as they are)."""
        data = self._data
        if data.cache is None:
            if not data.ready:
                self.ensure_sensed()
                self.evaluate()
            data.cache = self.wrap()
        return data.cache

    def target_in_master_base(self) -> tuple[np.ndarray, np.ndarray]:
        """x_des in the master's base frame, worked out once per target."""
        data, key = self._data, self._target_key
        if key is None or key[0] is not data.target_position or key[1] is not data.target_wxyz:
            master = self._pair.plant.master
            R_b = master.base_rotation
            position = R_b.T @ (data.target_position - master.base_position)
            turned = R_b.T @ ep.to_matrix(data.target_wxyz)  # a rotation: needs no check
            self._target_base = position, ep.from_matrix_unchecked(turned)
            self._target_key = (data.target_position, data.target_wxyz)
        assert self._target_base is not None
        return self._target_base

    def hand_potential(self) -> float:
        """The hand spring's energy ``1/2 e_h^T K_phand e_h`` (J) at the current master pose."""
        self.ensure_sensed()
        x_des, q_des = self.target_in_master_base()
        x_m, q_m = self._pair.plant.master.tool_pose()
        K = self._data.gains.stiffness_hand()
        _, e_h = hand_wrench(x_des, q_des, x_m, q_m, np.zeros(6), K, np.zeros(6))
        return hand_energy(e_h, K, self._data.hand_peak)

    def parameters(self) -> np.ndarray:
        """``parameters.pack``'s parameters for the settings in force, made once per command."""
        data = self._data
        if data.params is None:
            data.params = parameters.pack(
                self._pair.plant,
                data.mapping,
                data.gains,
                ORIENTATIONS.code(data.orientation),
                REDUNDANCIES.code(data.redundancy),
                self.target_in_master_base(),
                data.elbow_target,
                data.hand_peak,
                data.hold,
            )
        return data.params

    def stop_scale(self) -> float:
        """1 while running; during a safe stop, ramping from 1 to 0 over STOP_RAMP."""
        stop = self._data.stop
        stopped_at = math.nan if stop is None else stop[1]
        return float(stop_scale(self._pair.plant.time, stopped_at, STOP_RAMP))

    def evaluate(self) -> None:
        """The whole law at this instant, in every mode: one call of ``tick.evaluate``, into
        the compiled loop's buffers (this tick's output, the faces held, the active walls)."""
        data, plant = self._data, self._pair.plant
        d = plant.data
        plant.site_jacobians(data.jac)
        if REDUNDANCIES.code(data.redundancy) == NULL_SPACE:  # the slave tool's J M^-1
            mujoco.mj_solveM(plant.model, d, data.jac_minv, data.jac[6:12])
        forms = data.wall_forms
        fixtures, faces, held, active = forms.loop[:4]
        previous, out = data.previous, data.out_now
        tick.evaluate(
            d.site_xpos,
            d.site_xmat,
            d.qvel,
            d.qpos,
            data.jac,
            d.xaxis,
            d.xanchor,
            d.subtree_com,
            d.xipos,
            d.geom_xpos,
            d.geom_xmat,
            data.jac_minv,
            self._pair.ints,
            self.parameters(),
            fixtures,
            faces,
            held,
            active,
            forms.shapes,
            forms.boxes,
            forms.contacts,
            data.channel.arrays(),
            out if previous is None else previous,
            previous is not None,
            data.limit_pack,
            data.control_period,
            self.stop_scale(),
            out,
        )
        data.ready = True

    def wrap(self) -> Evaluation:
        """This instant's evaluation, in the loop's buffers, as an ``Evaluation`` (its output
        copied; the artificial walls' and the contacts' rows read in place)."""
        data, plant = self._data, self._pair.plant
        forms = data.wall_forms
        ev = Evaluation()
        ev.out = out = data.out_now.copy()
        ev.nm, ev.ns = plant.master.n, plant.slave.n
        ev.fixture_ids, (_, _, ev.held, ev.active) = forms.fixture_ids, forms.loop[:4]
        ev.fixture_energy = float(out[lo.O_FIX_ENERGY])
        ev.contact_walls, ev.count = forms.contacts[0], int(out[lo.O_CONTACTS])
        return ev

    def lyapunov(self, ev: Evaluation, kinetic: bool = True) -> LyapunovTerms:
        """L at ``ev`` (eq 22): the springs' terms as the tick computed them
        (``lyapunov.potential``), the kinetic ones from the arms' mass matrices now
        (``world.kinetic``; left 0 when not ``kinetic``)."""
        kinetic_m = kinetic_s = 0.0
        if kinetic:
            data = self._data
            kinetic_m, kinetic_s = world.kinetic(
                *data.addresses,
                ev.out,
                self._pair.ints,
                data.gains.alpha,
                data.qd_full,
                data.M_qd,
            )
        return lyapunov_terms(ev.out, kinetic_m, kinetic_s)

    def snapshot(self, ev: Evaluation) -> State:
        """The ``State`` at ``ev``'s instant."""
        data, plant = self._data, self._pair.plant
        forms = data.wall_forms
        # the snapshot's own copy of the tick's output, then the same in the world frame,
        # the kinetic energies and the contacts (``world.numbers``), read-only: the
        # snapshot's fields are made of it
        fixed = int(ev.out[lo.O_FIX_COUNT])
        snap = np.empty(lo.O_SIZE + lo.W_SIZE + lo.C_SIZE * ev.count + lo.A_SIZE * fixed)
        snap[: lo.O_SIZE] = ev.out
        world.numbers(
            *data.addresses,
            self.parameters(),
            self._pair.ints,
            data.gains.alpha,
            data.qd_full,
            data.M_qd,
            forms.contacts,
            forms.active,
            snap,
        )
        w = snap[lo.O_SIZE :]
        w[lo.W_XDES : lo.W_XDES + 3] = data.target_position
        w[lo.W_QDES : lo.W_QDES + 4] = data.target_wxyz
        snap.setflags(write=False)
        stop, channel = data.stop, data.channel
        return State(
            numbers=snap,
            names=forms.names,
            time=plant.time,
            power_in=data.power_in,
            energy_in=data.energy_in,
            clutched=data.clutched,
            orientation=data.orientation,
            redundancy=data.redundancy,
            safe_stop=None if stop is None else stop[0],
            watchdog_excess=data.watchdog.excess,
            channel=None if channel.direct else channel.figures(),
        )

    def state(self) -> State:
        """The ``State`` at the current instant."""
        return self.snapshot(self.current())
