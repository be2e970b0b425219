"""One serial arm of the MuJoCo scene, as the paper's equations read it.

An ``Arm`` is a view that reads, at the current state of ``data``: joint axes and
anchors (for eq 18), the tool pose, the slave's elbow point (eq 15), the mass matrix
(eq 22) and the gravity torque (eqs 13-14). Every Cartesian quantity it returns is in
that arm's own base frame (docs/design.md, Conventions); ``Arm.base_position`` and
``Arm.base_rotation`` place that frame in the world.
"""

from __future__ import annotations

import mujoco
import numpy as np

from teleop_core.arms.gravity import MIXED, NONE, PLAIN, holding_torque
from teleop_core.errors import ConfigError
from teleop_core.math.euler_parameters import from_matrix_unchecked

__all__ = ["COLLISION_GROUP", "Arm"]

COLLISION_GROUP = 3  # the geom group of the arms' collision shapes (assets/README.md)


def motor_limit(model: mujoco.MjModel, a: int) -> float:
    """A motor's torque limit (N m): the smaller of its ``ctrlrange`` times its gear and its
    ``forcerange``, whichever it limits; 0 if neither."""
    bounds = []
    if model.actuator_ctrllimited[a]:
        bounds.append(abs(model.actuator_gear[a, 0]) * np.abs(model.actuator_ctrlrange[a]).min())
    if model.actuator_forcelimited[a]:
        bounds.append(np.abs(model.actuator_forcerange[a]).min())
    return float(min(bounds)) if bounds else 0.0


def _as_slice(indices: np.ndarray) -> slice | np.ndarray:
    """A slice for consecutive indices (a view when indexing), else the indices themselves."""
    if indices.size and np.all(np.diff(indices) == 1):
        return slice(int(indices[0]), int(indices[-1]) + 1)
    return indices


class Arm:
    """One serial arm of a loaded scene, found by the name prefix of its joints and sites.

    The arm's joints, in model order, must form one chain of hinge joints whose
    bodies follow each other; ``<prefix>base`` is the fixed body it stands on.
    """

    def __init__(
        self,
        model: mujoco.MjModel,
        data: mujoco.MjData,
        prefix: str,
        tool_site: str = "tool",
        elbow_site: str | None = None,
    ):
        self.model, self.data, self.prefix = model, data, prefix
        names = [model.joint(j).name for j in range(model.njnt)]
        self.joint_ids = np.array([j for j, n in enumerate(names) if n.startswith(prefix)])
        if self.joint_ids.size == 0:
            raise ConfigError(f"the model has no joint named {prefix}*; joints: {names}")
        if np.any(model.jnt_type[self.joint_ids] != mujoco.mjtJoint.mjJNT_HINGE):
            raise ConfigError(f"arm {prefix!r}: every joint must be a hinge")
        self.joint_names = tuple(names[j][len(prefix) :] for j in self.joint_ids)
        self.qpos_adr = model.jnt_qposadr[self.joint_ids].copy()
        self.dof_adr = model.jnt_dofadr[self.joint_ids].copy()
        self.body_ids = model.jnt_bodyid[self.joint_ids].copy()
        self.base_id = self._root(int(self.body_ids[0]))
        self.tool_site_id = model.site(f"{prefix}{tool_site}").id
        # an arm without the elbow site asked for (a 6-DOF arm, or a 7-DOF one run in the
        # null-space mode) has none: its "elbow" is its tool, moved by none of its joints
        self.has_elbow = (
            bool(elbow_site)
            and mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_SITE, f"{prefix}{elbow_site}") >= 0
        )
        self.elbow_site_id = (
            model.site(f"{prefix}{elbow_site}").id
            if self.has_elbow
            else None
            if not elbow_site
            else self.tool_site_id
        )
        self.elbow_joints = (
            self._joints_moving_site(self.elbow_site_id)
            if self.has_elbow and self.elbow_site_id is not None
            else 0
        )
        # the shoulder and wrist points of the elbow's swivel circle (``reach``), if it names them
        found = [
            mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_SITE, f"{prefix}{name}")
            for name in ("shoulder", "wrist")
        ]
        self.has_swivel = self.has_elbow and min(found) >= 0
        # (without them, placeholders for ``parameters.integers``' slots, never read)
        self.swivel_site_ids = tuple(found) if self.has_swivel else (self.tool_site_id,) * 2
        self.swivel_joints = (
            tuple(self._joints_moving_site(i) for i in found) if self.has_swivel else (0, 0)
        )
        acts = {
            int(model.actuator_trnid[a, 0]): a
            for a in range(model.nu)
            if model.actuator_trntype[a] == mujoco.mjtTrn.mjTRN_JOINT
        }
        self.actuator_ids = np.array([acts.get(int(j), -1) for j in self.joint_ids])
        self.actuated = self.actuator_ids >= 0
        self.torque_limit = np.array(
            [motor_limit(model, a) if a >= 0 else 0.0 for a in self.actuator_ids]
        )
        self.velocity_limit = self._numeric("qd_max", "its joint speed limits, rad/s")
        self._gravity_weight = model.body_mass[self.body_ids] * (
            1.0 - model.body_gravcomp[self.body_ids]
        )
        gravcomp = model.body_gravcomp[self.body_ids]
        self._gravity = (
            "none" if np.all(gravcomp == 1.0) else "plain" if np.all(gravcomp == 0.0) else "mixed"
        )
        # The arm's bodies form one chain, so body j's subtree is the arm from joint j on.
        self._subtree_mass = model.body_subtreemass[self.body_ids].copy()
        # Arms have contiguous joints: slices give views instead of copies.
        self._q = _as_slice(self.qpos_adr)
        self._dofs = _as_slice(self.dof_adr)
        # The base is fixed in the world (the Plant runs kinematics before making arms).
        self._p_base = data.xpos[self.base_id].copy()
        self._R_base = data.xmat[self.base_id].reshape(3, 3).copy()
        self._aligned = bool(np.allclose(self._R_base, np.eye(3), atol=1e-12))
        self._M = np.zeros((model.nv, model.nv))
        self._jacp = np.zeros((3, model.nv))
        self._jacr = np.zeros((3, model.nv))
        self.home_inertia = float("nan")  # kg m^2, its lightest joint's at home: Plant sets it
        self.collision_geoms = np.array(
            [
                g
                for g in range(model.ngeom)
                if model.geom_group[g] == COLLISION_GROUP
                and model.geom_bodyid[g] in set(self.body_ids)
            ]
        )

    def _root(self, body: int) -> int:
        """The arm's base: the outermost of the prefixed bodies that carry its first joint."""
        parent = int(self.model.body_parentid[body])
        while parent > 0 and self.model.body(parent).name.startswith(self.prefix):
            body, parent = parent, int(self.model.body_parentid[parent])
        return body

    def _joints_moving_site(self, site_id: int) -> int:
        """How many of the arm's joints, counted from the base, move a site.

        Those of the bodies before the site's body, and the joint of its own body
        unless the site lies on that joint's axis (as the elbow lies on joint 4's).
        """
        m = self.model
        body = m.site_bodyid[site_id]
        n = int(np.searchsorted(self.body_ids, body, "left"))
        if n < self.n and self.body_ids[n] == body:
            j = self.joint_ids[n]
            r = m.site_pos[site_id] - m.jnt_pos[j]
            if np.linalg.norm(np.cross(m.jnt_axis[j], r)) > 1e-12:
                n += 1
        return n

    @property
    def n(self) -> int:
        return self.joint_ids.size

    def _numeric(self, name: str, what: str) -> np.ndarray:
        """The model's custom numeric ``{prefix}{name}``: one number per joint."""
        key = f"{self.prefix}{name}"
        try:
            data = np.array(self.model.numeric(key).data, dtype=float)
        except KeyError:
            raise ConfigError(
                f"the model has no <numeric name={key!r}> ({what}, one per "
                f"joint of arm {self.prefix!r}); assets/build.py writes it"
            ) from None
        if data.shape != (self.n,) or not np.all(np.isfinite(data)) or np.any(data <= 0.0):
            raise ConfigError(
                f"<numeric name={key!r}> must be {self.n} positive numbers ({what}),"
                f" got {data.tolist()}"
            )
        return data

    @property
    def aligned(self) -> bool:
        """Whether the base's axes are the world's (then base-frame vectors are world vectors)."""
        return self._aligned

    @property
    def gravity_kind(self) -> str:
        """``"none"`` (counterbalanced), ``"plain"`` (carried by the actuators) or ``"mixed"``."""
        return self._gravity

    @property
    def subtree_mass(self) -> np.ndarray:
        return self._subtree_mass.copy()

    @property
    def base_position(self) -> np.ndarray:
        return self._p_base.copy()

    @property
    def base_rotation(self) -> np.ndarray:
        return self._R_base.copy()

    def _to_base(self, p_world: np.ndarray) -> np.ndarray:
        d = np.asarray(p_world) - self._p_base
        return d if self._aligned else d @ self._R_base

    def _rotate_to_base(self, R_world: np.ndarray) -> np.ndarray:
        return R_world if self._aligned else self._R_base.T @ R_world

    @property
    def q(self) -> np.ndarray:
        """Joint angles (rad), (n,)."""
        return self.data.qpos[self._q].copy()

    @property
    def qd(self) -> np.ndarray:
        """Joint rates (rad/s), (n,)."""
        return self.data.qvel[self._dofs].copy()

    def joint_axes(self) -> np.ndarray:
        """Unit joint axes ``z_{i-1}`` in the base frame, (n, 3)."""
        return self.data.xaxis[self.joint_ids] @ self._R_base

    def joint_anchors(self) -> np.ndarray:
        """A point on each joint axis (the DH frame origin) in the base frame, m, (n, 3)."""
        return self._to_base(self.data.xanchor[self.joint_ids])

    def tool_pose(self) -> tuple[np.ndarray, np.ndarray]:
        """Tool point (m, (3,)) and canonical orientation (wxyz, (4,)) in the base frame."""
        p, R = self.tool_frame()
        return p, from_matrix_unchecked(R)

    def tool_frame(self) -> tuple[np.ndarray, np.ndarray]:
        """Tool point (m, (3,)) and rotation matrix (3, 3) in the base frame."""
        R = self._rotate_to_base(self.data.site_xmat[self.tool_site_id].reshape(3, 3))
        return self._to_base(self.data.site_xpos[self.tool_site_id]), R

    def _elbow_site(self) -> int:
        if self.elbow_site_id is None:
            raise ConfigError(f"arm {self.prefix!r} has no elbow site")
        return self.elbow_site_id

    def elbow_position(self) -> np.ndarray:
        """The elbow point (origin of joint 4's frame) in the base frame, m, (3,)."""
        return self._to_base(self.data.site_xpos[self._elbow_site()])

    def tool_jacobian(self) -> np.ndarray:
        """The force-reflecting Jacobian of eq 18 at the tool, base frame, (6, n).

        MuJoCo's ``mj_jacSite`` computes this very quantity; the tests check it
        against ``jacobians.force_reflecting_jacobian`` (the paper's formula).
        """
        return self._site_jacobian(self.tool_site_id)

    def elbow_jacobian(self) -> np.ndarray:
        """Position Jacobian of the elbow point, base frame, (3, n): ``J_red`` of eq 15."""
        J = self._site_jacobian(self._elbow_site())[:3]
        J[:, self.elbow_joints :] = 0.0
        return J

    def point_jacobian(
        self, point_world: np.ndarray, body_id: int, world: bool = False
    ) -> np.ndarray:
        """Position Jacobian ((3, n), base frame or ``world`` axes) of a point (world, m)
        fixed to a body."""
        mujoco.mj_jac(self.model, self.data, self._jacp, None, point_world, body_id)
        J = self._jacp[:, self._dofs]
        return J.copy() if self._aligned or world else self._R_base.T @ J

    def _site_jacobian(self, site_id: int) -> np.ndarray:
        mujoco.mj_jacSite(self.model, self.data, self._jacp, self._jacr, site_id)
        J = np.empty((6, self.n))
        if self._aligned:
            J[:3], J[3:] = self._jacp[:, self._dofs], self._jacr[:, self._dofs]
        else:
            J[:3] = self._R_base.T @ self._jacp[:, self._dofs]
            J[3:] = self._R_base.T @ self._jacr[:, self._dofs]
        return J

    def collision_shapes(self) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Each collision geom as (half length, radius, joints moving it): capsules along
        their local z, spheres with half length 0. Other shapes are refused."""
        m, geoms = self.model, self.collision_geoms
        types = m.geom_type[geoms]
        capsule, sphere = mujoco.mjtGeom.mjGEOM_CAPSULE, mujoco.mjtGeom.mjGEOM_SPHERE
        if np.any((types != capsule) & (types != sphere)):
            raise ConfigError(f"arm {self.prefix!r}: collision shapes must be capsules or spheres")
        half_length = np.where(types == capsule, m.geom_size[geoms, 1], 0.0)
        moving = np.searchsorted(self.body_ids, m.geom_bodyid[geoms]) + 1
        return half_length, m.geom_size[geoms, 0].copy(), moving.astype(np.int64)

    def mass_matrix(self) -> np.ndarray:
        """Joint-space mass matrix including rotor armature, kg m^2, (n, n)."""
        mujoco.mj_fullM(self.model, self.data, self._M)
        if isinstance(self._dofs, slice):
            return self._M[self._dofs, self._dofs].copy()
        return self._M[np.ix_(self._dofs, self._dofs)]

    def gravity_torque(self) -> np.ndarray:
        """Joint torque (N m) that holds the arm still against gravity, (n,)
        (``gravity.holding_torque``): zero for the counterbalanced master."""
        d, j, b = self.data, self.joint_ids, self.body_ids
        return holding_torque(
            self.gravity_code,
            d.xaxis[j],
            d.xanchor[j],
            d.subtree_com[b],
            self._subtree_mass,
            d.xipos[b],
            self._gravity_weight,
            self.model.opt.gravity,
        )

    @property
    def gravity_weight(self) -> np.ndarray:
        """Each body's mass less the share its counterbalance carries (kg), (n,)."""
        return self._gravity_weight.copy()

    @property
    def gravity_code(self) -> int:
        """``gravity_kind`` as ``gravity`` numbers it (``NONE``, ``PLAIN``, ``MIXED``)."""
        return {"none": NONE, "plain": PLAIN, "mixed": MIXED}[self._gravity]
