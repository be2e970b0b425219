"""The arm models in assets/ against the DH tables of docs/arms.md (kept in assets/*.json)."""

from __future__ import annotations

from functools import partial

import mujoco
import numpy as np
import pytest
import trimesh

from conftest import load_spec, random_q
from teleop_core import assets
from teleop_core.assets import build, visuals
from teleop_core.errors import ConfigError
from teleop_core.math.dh import DHTable, angle
from teleop_core.math.euler_parameters import to_matrix

ARMS = {"kraft": "master_", "cesarm": "slave_"}


def load(name: str):
    m = mujoco.MjModel.from_xml_path(str(assets.path(name)))
    return m, mujoco.MjData(m)


def test_committed_mjcf_and_meshes_are_what_the_tables_build():
    build.main(["--check"])  # SystemExit naming each stale or unbuilt file
    arms = {role: build.scene_arm(load_spec(arm)) for role, arm in build.DEFAULT_PAIR.items()}
    assert assets.path("scene.xml").read_text() == build.build_scene(arms)


def winding_number(mesh, points) -> np.ndarray:
    """The generalised winding number of closed ``mesh`` at each of ``points`` (k, 3): 1
    inside, 0 outside (the solid angle of every face, Van Oosterom and Strackee 1983)."""
    a = mesh.triangles[None] - np.asarray(points)[:, None, None]  # (k, faces, 3, 3)
    x, y, z = a[:, :, 0], a[:, :, 1], a[:, :, 2]
    lx, ly, lz = (np.linalg.norm(v, axis=-1) for v in (x, y, z))
    dot = partial(np.einsum, "kfi,kfi->kf")
    det = dot(x, np.cross(y, z))
    denominator = lx * ly * lz + dot(x, y) * lz + dot(y, z) * lx + dot(z, x) * ly
    return 2 * np.arctan2(det, denominator).sum(axis=1) / (4 * np.pi)


def test_winding_number_tells_inside_from_outside():
    box = trimesh.creation.box(extents=(1.0, 2.0, 3.0))
    w = winding_number(box, [[0, 0, 0], [0.45, 0.9, 1.4], [0.55, 0, 0], [0, 0, 1.6]])
    np.testing.assert_allclose(w, [1, 1, 0, 0], atol=1e-9)


@pytest.mark.parametrize("arm", ARMS)
def test_visual_meshes_are_closed_and_enclose_each_link(arm, request):
    """Every visual mesh is watertight with its faces outward, and each link's meshes
    together enclose its DH segments (a link with none: its joint's origin). The tool's
    rounded end ends at the tool point, so the last 1% of the last segment is not asked."""
    spec, dh = load_spec(arm), request.getfixturevalue(f"{arm}_dh")
    meshes = visuals.arm_meshes(spec)
    for name, mesh in meshes.items():
        assert mesh.is_watertight and mesh.is_winding_consistent, name
        assert mesh.volume > 0, name
    for j in range(dh.n):
        parts = [meshes[k] for k in (f"link{j + 1}", f"motor{j + 1}") if k in meshes]
        if j == dh.n - 1:
            parts += [meshes[k] for k in ("tool", "grip") if k in meshes]
        body = trimesh.util.concatenate(parts)
        s = np.linspace(0.0, 0.99 if j == dh.n - 1 else 1.0, 23)[:, None]
        points = [start + s * (end - start) for start, end in visuals.segments(dh, j)]
        points = np.vstack(points) if points else np.zeros((1, 3))
        w = winding_number(body, points)
        assert w.min() > 0.99, f"{arm} link {j + 1}: a point of its segment is outside"
    furniture = visuals.furniture_mesh(spec)
    assert furniture.is_watertight and furniture.volume > 0
    assert furniture.bounds[1, 2] == pytest.approx(spec["model"]["furniture"]["height"])


def test_scene_home_swivels_the_elbow_and_keeps_the_flange(cesarm_dh):
    """The scene's home: the slave's flange where q_home puts it, its elbow 40 deg off the top."""
    spec = load_spec("cesarm")
    m, d = load("scene.xml")
    q = m.key("home").qpos[6:]
    T_home, T_ref = cesarm_dh.frames(q), cesarm_dh.frames(np.asarray(spec["dh"]["q_home"]))
    np.testing.assert_allclose(T_home[-1], T_ref[-1], atol=1e-9)
    shoulder, wrist = T_ref[1, :3, 3], T_ref[5, :3, 3]
    axis = (wrist - shoulder) / np.linalg.norm(wrist - shoulder)
    a, b = T_ref[3, :3, 3] - shoulder, T_home[3, :3, 3] - shoulder
    a, b = a - (a @ axis) * axis, b - (b @ axis) * axis
    angle = np.degrees(np.arccos(a @ b / np.linalg.norm(a) / np.linalg.norm(b)))
    assert angle == pytest.approx(spec["model"]["scene_home_swivel_deg"], abs=1e-6)
    assert T_home[3, 2, 3] < T_ref[3, 2, 3] - 0.05  # the elbow is below the top of its circle


@pytest.mark.parametrize("arm", ARMS)
def test_forward_kinematics_equals_the_dh_table(arm, rng, request):
    dh = request.getfixturevalue(f"{arm}_dh")
    m, d = load(f"{arm}.xml")
    joints = [m.joint(name).id for name in dh.joints]
    tool = m.site("tool").id
    for _ in range(100):
        q = random_q(rng, arm)
        d.qpos[m.jnt_qposadr[joints]] = q
        mujoco.mj_kinematics(m, d)
        T = dh.frames(q)
        np.testing.assert_allclose(d.xanchor[joints], T[:-1, :3, 3], atol=1e-9)
        np.testing.assert_allclose(d.xaxis[joints], T[:-1, :3, 2], atol=1e-9)
        np.testing.assert_allclose(d.site_xpos[tool], T[-1, :3, 3], atol=1e-9)
        np.testing.assert_allclose(d.site_xmat[tool].reshape(3, 3), T[-1, :3, :3], atol=1e-9)
        if arm == "cesarm":
            np.testing.assert_allclose(d.site("elbow").xpos, T[3, :3, 3], atol=1e-9)


@pytest.mark.parametrize("arm", ARMS)
def test_mass_properties_equal_the_table(arm, request):
    dh = request.getfixturevalue(f"{arm}_dh")
    m, d = load(f"{arm}.xml")
    q = np.zeros(dh.n)
    mujoco.mj_kinematics(m, d)
    T = dh.frames(q)
    for j, name in enumerate(dh.joints):
        body = m.jnt_bodyid[m.joint(name).id]
        assert m.body_mass[body] == pytest.approx(dh.mass[j], rel=1e-12)
        np.testing.assert_allclose(
            d.xipos[body], T[j + 1, :3, :3] @ dh.com[j] + T[j + 1, :3, 3], atol=1e-9
        )
        R_mj = d.ximat[body].reshape(3, 3)
        I_mj = R_mj @ np.diag(m.body_inertia[body]) @ R_mj.T
        R_dh = T[j + 1, :3, :3]
        I_dh = R_dh @ np.diag(dh.inertia[j]) @ R_dh.T
        np.testing.assert_allclose(I_mj, I_dh, atol=1e-9)
        assert np.all(np.linalg.eigvalsh(I_mj) > 0)
    assert m.body_subtreemass[m.body("base").id] == pytest.approx(dh.mass.sum())


@pytest.mark.parametrize("arm", ARMS)
def test_limits_actuators_and_home(arm):
    table = load_spec(arm)["dh"]
    m, d = load(f"{arm}.xml")
    for name, lim in zip(table["joints"], table["qlim"]):
        assert m.jnt_limited[m.joint(name).id]
        np.testing.assert_allclose(m.jnt_range[m.joint(name).id], lim)
        assert m.dof_armature[m.jnt_dofadr[m.joint(name).id]] > 0
        assert m.dof_damping[m.jnt_dofadr[m.joint(name).id]] > 0
    actuated = table.get("actuated", [True] * len(table["joints"]))
    limits = table.get("tau_peak", table.get("tau_max"))
    driven = [m.actuator(a).trnid[0] for a in range(m.nu)]
    for name, is_driven, tau in zip(table["joints"], actuated, limits):
        assert (m.joint(name).id in driven) == is_driven
        if is_driven:
            np.testing.assert_allclose(m.actuator(name).ctrlrange, [-tau, tau])
    home = m.key("home")
    np.testing.assert_allclose(home.qpos, table.get("q_neutral", table.get("q_home")))


def test_master_is_counterbalanced_and_wrist_roll_is_passive():
    m, _ = load("kraft.xml")
    arm_bodies = [m.jnt_bodyid[j] for j in range(m.njnt)]
    np.testing.assert_array_equal(m.body_gravcomp[arm_bodies], 1.0)
    assert all(m.actuator(a).trnid[0] != m.joint("wrist_roll").id for a in range(m.nu))


def test_home_poses_are_those_of_the_arm_tables():
    m, d = load("scene.xml")
    mujoco.mj_resetDataKeyframe(m, d, m.key("home").id)
    mujoco.mj_kinematics(m, d)
    master = d.site("master_tool").xpos - d.body("master_base").xpos
    slave = d.site("slave_tool").xpos - d.body("slave_base").xpos
    np.testing.assert_allclose(master, [0.558, 0, 0.348], atol=1e-3)
    np.testing.assert_allclose(slave, [0.849, 0, 0.200], atol=1e-3)
    np.testing.assert_allclose(d.site("slave_tool").xmat.reshape(3, 3)[:, 2], [0, 0, -1], atol=1e-4)
    # the operator station and the remote site are a few metres apart
    gap = np.linalg.norm(d.body("master_base").xpos - d.body("slave_base").xpos)
    assert 2.0 < gap < 6.0


def test_scene_joint_names_carry_a_prefix_per_arm():
    m, _ = load("scene.xml")
    names = {m.joint(j).name for j in range(m.njnt)}
    for arm, prefix in ARMS.items():
        for joint in load_spec(arm)["dh"]["joints"]:
            assert prefix + joint in names
    sites = {m.site(s).name for s in range(m.nsite)}
    assert {"master_tool", "slave_tool", "slave_elbow"} <= sites


@pytest.mark.parametrize("scene", ["kraft.xml", "cesarm.xml", "scene.xml"])
def test_every_scene_steps_one_second_under_random_torques(scene, rng):
    m, d = load(scene)
    mujoco.mj_resetDataKeyframe(m, d, m.key("home").id)
    lo, hi = m.actuator_ctrlrange.T
    for _ in range(int(round(1.0 / m.opt.timestep))):
        d.ctrl[:] = rng.uniform(lo, hi)
        mujoco.mj_step(m, d)
    assert np.all(np.isfinite(d.qpos)) and np.all(np.isfinite(d.qvel))
    assert [int(w.number) for w in d.warning] == [0] * len(d.warning)


def test_orientation_helpers_agree_with_mujoco():
    """The project's eq 5 against MuJoCo's own quaternion-to-matrix conversion."""
    rng = np.random.default_rng(5)
    for q in rng.normal(size=(50, 4)):
        q /= np.linalg.norm(q)
        R = np.zeros(9)
        mujoco.mju_quat2Mat(R, q)
        np.testing.assert_allclose(R.reshape(3, 3), to_matrix(q), atol=1e-12)


def test_a_tables_angles_may_be_written_exactly():
    """``"pi/2"`` is pi/2 to the last bit (the library's tables write their twists so, all
    but the default pair's, whose golden records were made with 1.5708); other text is
    refused."""
    assert [angle(a) for a in ("pi/2", "-pi/2", "pi", "3*pi/4", " - pi / 2 ")] == [
        np.pi / 2,
        -np.pi / 2,
        np.pi,
        3 * np.pi / 4,
        -np.pi / 2,
    ]
    assert angle(1.5708) == 1.5708
    for bad in ("90deg", "pi/2/2", "", True, None):
        with pytest.raises(ConfigError, match="an angle is a number"):
            angle(bad)
    assert DHTable.from_dict(load_spec("puma560")["dh"]).alpha[0] == np.pi / 2


@pytest.mark.parametrize("arm", ["panda", "iiwa14", "puma560"])
def test_each_links_whole_inertia_tensor_is_the_tables(arm):
    """A table's products of inertia (the Panda's) reach MuJoCo: each body's inertia about
    its centre, in the world at q = 0, is the table's tensor turned out of its DH frame."""
    dh = DHTable.from_dict(load_spec(arm)["dh"])
    m, d = load(f"{arm}.xml")
    mujoco.mj_kinematics(m, d)
    T = dh.frames(np.zeros(dh.n))
    for j, name in enumerate(dh.joints):
        body = m.jnt_bodyid[m.joint(name).id]
        R_mj = d.ximat[body].reshape(3, 3)
        I_mj = R_mj @ np.diag(m.body_inertia[body]) @ R_mj.T
        R_dh = T[j + 1, :3, :3]
        np.testing.assert_allclose(I_mj, R_dh @ dh.inertia_tensor(j) @ R_dh.T, atol=1e-12)
        np.testing.assert_allclose(
            d.xipos[body], T[j + 1, :3, :3] @ dh.com[j] + T[j + 1, :3, 3], atol=1e-12
        )
    assert (arm == "panda") == bool(np.any(dh.products))
