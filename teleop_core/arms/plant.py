"""The simulated plant, the MuJoCo scene of both arms.

``Plant`` loads a scene (by default ``assets/scene.xml``: the master at its operator
station, the slave at its remote site) and exposes each arm as an ``Arm``
(``teleop_core.arms.arm``); it steps the physics, catches MuJoCo's resets and warnings, and
holds the walls' boxes for distance queries. Call ``Plant.forward()`` (or step) before
reading, as with any MuJoCo data. ``kernel.run.actuate`` holds one tick's torques on both arms
(compiled: the loop runs it).
"""

from __future__ import annotations

from pathlib import Path

import mujoco
import numpy as np
from numpy.typing import ArrayLike

from teleop_core import assets
from teleop_core.arms.arm import Arm
from teleop_core.arms.figures import lightest_joint_inertia

__all__ = ["Arm", "Plant"]

WALL_GROUP = 5  # wall boxes: geometry for distance queries only, never drawn or collided
SENTINEL = 1.0  # kept in MuJoCo's userdata[0], which its resets zero
WARNING_SCAN = 10  # ``Plant.advance`` reads MuJoCo's warning counters every this many calls
CLOCK, SCAN = 0, 1  # ``Plant.counters``: the clock, the calls left to the next warning scan
WARNINGS = {  # mjtWarning, in MuJoCo's words; {} is the DOF, actuator or count it names
    int(mujoco.mjtWarning.mjWARN_INERTIA): "inertia matrix too close to singular at DOF {}",
    int(mujoco.mjtWarning.mjWARN_CONTACTFULL): "too many contacts ({})",
    int(mujoco.mjtWarning.mjWARN_CNSTRFULL): "constraint buffer full ({})",
    int(mujoco.mjtWarning.mjWARN_BADQPOS): "NaN, Inf or huge value in QPOS at DOF {}",
    int(mujoco.mjtWarning.mjWARN_BADQVEL): "NaN, Inf or huge value in QVEL at DOF {}",
    int(mujoco.mjtWarning.mjWARN_BADQACC): "NaN, Inf or huge value in QACC at DOF {}",
    int(mujoco.mjtWarning.mjWARN_BADCTRL): "NaN, Inf or huge value in CTRL at actuator {}",
}


class Plant:
    """The MuJoCo model and data of a scene holding a master and a slave arm.

    ``max_walls`` box geoms (mocap bodies, no collisions) are added to the scene so
    that walls can be placed, resized and removed without recompiling; the contact
    forces are computed by the caller from ``wall_distance`` (eq 28), never by
    MuJoCo's contact solver.
    """

    def __init__(
        self,
        scene: str | Path | None = None,
        master_prefix: str = "master_",
        slave_prefix: str = "slave_",
        max_walls: int = 16,
    ):
        path = Path(scene) if scene is not None else assets.SCENE
        spec = mujoco.MjSpec.from_file(str(path))
        for i in range(max_walls):
            body = spec.worldbody.add_body(name=f"wall{i}", mocap=True, pos=PARKED)
            body.add_geom(
                name=f"wall{i}",
                type=mujoco.mjtGeom.mjGEOM_BOX,
                size=[0.1, 0.1, 0.1],
                contype=0,
                conaffinity=0,
                group=WALL_GROUP,
                rgba=[0, 0, 0, 0],
            )
        spec.nuserdata = max(spec.nuserdata, 1)  # userdata[0]: the reset sentinel (``advance``)
        self.model = spec.compile()
        self.data = mujoco.MjData(self.model)
        mujoco.mj_kinematics(self.model, self.data)  # place the fixed bases
        self.master = Arm(self.model, self.data, master_prefix)
        self.slave = Arm(self.model, self.data, slave_prefix, elbow_site="elbow")
        self.wall_geoms = np.array([self.model.geom(f"wall{i}").id for i in range(max_walls)])
        self.wall_mocap = np.array(
            [self.model.body_mocapid[self.model.body(f"wall{i}").id] for i in range(max_walls)]
        )
        self._fromto = np.zeros(6)
        self._qpos_before = np.zeros(self.model.nq)
        self._qpos, self._userdata = self.data.qpos, self.data.userdata  # views, read per tick
        # [the time (s) MuJoCo's data should be at, ``advance`` calls to the next warning
        # scan]: in one array, which the compiled loop (``teleop_core.kernel.run``) counts on too
        self.counters = np.array([0.0, WARNING_SCAN])  # at ``CLOCK``, ``SCAN``
        self._report: str | None = None  # what went wrong, until ``advance`` returns it
        self._keep_walls()
        self.reset()
        for arm in (self.master, self.slave):  # at home now: what the defaults start from
            arm.home_inertia = lightest_joint_inertia(arm)

    def _keep_walls(self) -> None:
        """Remember where the walls are, to put them back if MuJoCo resets its data."""
        self._mocap = self.data.mocap_pos.copy(), self.data.mocap_quat.copy()

    _clock = property(
        lambda self: float(self.counters[CLOCK]),
        lambda self, time: self.counters.__setitem__(CLOCK, time),
    )
    _scan_countdown = property(
        lambda self: int(self.counters[SCAN]),
        lambda self, calls: self.counters.__setitem__(SCAN, calls),
    )

    @property
    def max_walls(self) -> int:
        return self.wall_geoms.size

    @property
    def time(self) -> float:
        return float(self.data.time)

    def reset(self, keyframe: str = "home") -> None:
        """Reset the arms to a keyframe (``home`` by default), keeping the walls where they are."""
        mocap_pos, mocap_quat = self.data.mocap_pos.copy(), self.data.mocap_quat.copy()
        mujoco.mj_resetDataKeyframe(self.model, self.data, self.model.key(keyframe).id)
        self.data.mocap_pos[:], self.data.mocap_quat[:] = mocap_pos, mocap_quat
        self.forward()
        self._clock, self._report = self.time, None
        self.data.userdata[0] = SENTINEL

    def forward(self) -> None:
        mujoco.mj_forward(self.model, self.data)

    def step(self, n: int = 1) -> None:
        """n bare physics steps (no control, no checks: for benchmarks and tests)."""
        mujoco.mj_step(self.model, self.data, n)
        self._clock = self.time

    def sense(self) -> None:
        """Compute everything that depends on the current positions and velocities.

        ``mj_step1``: kinematics, Jacobians, mass matrix, bias forces. Call it before
        reading the arms and setting torques, then ``advance``; after a bare ``step``
        MuJoCo's kinematic quantities lag the integrated ``qpos`` by one step. A reset
        of MuJoCo's own here is caught as in ``advance``.
        """
        mujoco.mj_step1(self.model, self.data)
        self._check_reset(self._clock)

    def advance(self, n: int = 1) -> str | None:
        """Integrate n physics steps with the torques held, after ``sense``; return None, or
        what went wrong in words.

        No MuJoCo warning passes unnoticed. When a position, velocity or acceleration turns
        NaN, infinite or huge, MuJoCo warns that "the simulation is unstable" and resets
        its data by itself (``mj_checkPos``/``Vel``/``Acc``, in ``advance`` or ``sense``):
        time back to 0, the arms to ``qpos0``, the walls to their model places. A sentinel
        in ``userdata`` that the reset zeroes catches that at once; the arms are then put back where they were before the last
        ``advance``, at rest, the walls where they were, and the time to where it would
        have been. The other warnings (a non-positive inertia, full contact or constraint
        buffers, a bad control) change nothing by themselves and are looked for every
        ``WARNING_SCAN`` calls.
        """
        d = self.data
        np.copyto(self._qpos_before, self._qpos)
        time = self._clock + n * self.model.opt.timestep
        mujoco.mj_step2(self.model, d)
        if n > 1:
            mujoco.mj_step(self.model, d, n - 1)
        return self.advanced(time)

    def advanced(self, time: float) -> str | None:
        """The end of ``advance``, after its physics (here, or in the compiled loop,
        ``teleop_core.kernel.run``): a reset caught (``time`` where the clock should be), the
        warnings read every ``WARNING_SCAN`` calls; None, or what went wrong in words."""
        d = self.data
        self._check_reset(time)
        self._clock = d.time
        report, self._report = self._report, None
        self._scan_countdown -= 1
        if report is None and self._scan_countdown <= 0:
            self._scan_countdown = WARNING_SCAN
            if d.warning.number.any():
                report = "; ".join(self.warnings())
        return report

    @property
    def troubled(self) -> bool:
        """Whether a reset of MuJoCo's, caught as it sensed, waits for ``advance`` to report it."""
        return self._report is not None

    def warnings(self) -> list[str]:
        """MuJoCo's warnings since the last call, in words (``mjtWarning``); clears them."""
        found = []
        for kind, stat in enumerate(self.data.warning):
            if stat.number > 0:
                what = WARNINGS.get(kind, f"warning {kind}").format(stat.lastinfo)
                found.append(f"MuJoCo: {what} ({stat.number} time(s))")
                stat.number = 0
        return found

    def _check_reset(self, time: float) -> None:
        """If MuJoCo reset its data (it zeroes ``userdata``, where ``SENTINEL`` is kept):
        the arms back where they were before the last ``advance``, at rest; the walls where
        they were; the time ``time``. What MuJoCo reported is kept for ``advance``."""
        if self._userdata[0] == SENTINEL:
            return
        d = self.data
        report = self.warnings() or ["MuJoCo reset its data"]
        d.qpos[:] = self._qpos_before
        d.qvel[:] = 0.0
        d.act[:] = 0.0
        d.time = time
        d.mocap_pos[:], d.mocap_quat[:] = self._mocap
        d.userdata[0] = SENTINEL
        mujoco.mj_forward(self.model, d)
        self._report = "; ".join(report) + " (the simulation was unstable: MuJoCo reset its data)"

    def site_jacobians(self, out: np.ndarray) -> None:
        """MuJoCo's Jacobians of the master's tool, the slave's tool and the slave's elbow
        (world axes) into ``out`` (15, nv): rows 0-5, 6-11 and 12-14."""
        m, d, jac = self.model, self.data, mujoco.mj_jacSite
        jac(m, d, out[0:3], out[3:6], self.master.tool_site_id)
        jac(m, d, out[6:9], out[9:12], self.slave.tool_site_id)
        jac(m, d, out[12:15], None, self.slave.elbow_site_id)

    def set_wall(self, slot: int, center: ArrayLike, wxyz: ArrayLike, size: ArrayLike) -> None:
        """Place wall box ``slot`` (world center m, wxyz, full edge lengths m)."""
        g, k = self.wall_geoms[slot], self.wall_mocap[slot]
        half = 0.5 * np.asarray(size, dtype=float)
        self.model.geom_size[g] = half
        self.model.geom_rbound[g] = np.linalg.norm(half)
        self.model.geom_aabb[g] = np.concatenate((np.zeros(3), half))
        self.data.mocap_pos[k] = center
        self.data.mocap_quat[k] = wxyz
        self._keep_walls()
        mujoco.mj_kinematics(self.model, self.data)

    def park_wall(self, slot: int) -> None:
        self.data.mocap_pos[self.wall_mocap[slot]] = PARKED
        self._keep_walls()
        mujoco.mj_kinematics(self.model, self.data)

    def wall_distance(
        self, slot: int, geom: int, distmax: float
    ) -> tuple[float, np.ndarray, np.ndarray]:
        """Signed distance (m, negative when penetrating) between an arm geom and a wall.

        Returns ``(distance, point_a, point_b)``: the nearest points of the two
        surfaces (world, m), in no promised order. Distances beyond ``distmax`` are
        reported as ``distmax``.
        """
        dist = mujoco.mj_geomDistance(
            self.model, self.data, geom, self.wall_geoms[slot], distmax, self._fromto
        )
        return dist, self._fromto[:3].copy(), self._fromto[3:].copy()

    def geom_name(self, geom: int) -> str:
        return self.model.geom(geom).name or f"geom{geom}"


PARKED = [0.0, 0.0, -100.0]  # where unused wall boxes wait, far below the floor
