"""The arm library (``teleop_core.arms.library``): each model against its table, the paper's case 1
and case 2 on pairs of the library with the gains the pair derives (``gains.for_arms``),
and the refusals of arms that cannot work."""

from __future__ import annotations

import json
import textwrap

import mujoco
import numpy as np
import pytest

from conftest import load_spec, random_q
from teleop_core import Gains, Teleoperator
from teleop_core.arms import library as arms
from teleop_core.math.dh import DHTable
from teleop_core.math.jacobians import force_reflecting_jacobian
from teleop_core.studies import pairs as pair_study

LIBRARY = ("cesarm", "haptic6", "iiwa14", "kraft", "panda", "puma560")
# Every pair of the library meets case 1 and case 2 with the gains and the redundancy mode
# it derives, as ``python -m teleop_core.studies.pairs`` prints them (the README's table).
PAIRS = [(m, s) for m in LIBRARY for s in LIBRARY]


def test_the_library_lists_every_arm_table():
    assert arms.available() == LIBRARY


def test_the_default_pair_derives_the_tuned_gains_and_scale():
    tele = Teleoperator()
    assert tele.arms == ("kraft", "cesarm")
    assert tele.gains == Gains()  # the rule gives the tuned pair's gains back
    assert tele.mapping.scale == 2.0
    assert tele.limits.reflected_force == 25.0


@pytest.mark.parametrize("arm", LIBRARY)
def test_each_models_tool_jacobian_equals_eq18_of_its_table(arm, rng):
    """MuJoCo's Jacobian at the ``tool`` site of the arm's MJCF, at random poses, equals
    eq 18 evaluated on the DH table."""
    dh = DHTable.from_dict(load_spec(arm)["dh"])
    m = mujoco.MjModel.from_xml_path(str(arms.resolve(arm).path))
    d = mujoco.MjData(m)
    site = m.site("tool").id
    jacp, jacr = np.zeros((3, m.nv)), np.zeros((3, m.nv))
    for _ in range(10):
        q = random_q(rng, arm)
        d.qpos[:] = q
        mujoco.mj_kinematics(m, d)
        mujoco.mj_comPos(m, d)
        mujoco.mj_jacSite(m, d, jacp, jacr, site)
        T = dh.frames(q)
        J = force_reflecting_jacobian(T[:-1, :3, 2], T[:-1, :3, 3], T[-1, :3, 3])
        np.testing.assert_allclose(np.vstack((jacp, jacr)), J, atol=1e-9)
        np.testing.assert_allclose(d.site_xpos[site], T[-1, :3, 3], atol=1e-9)


@pytest.mark.parametrize(("master", "slave"), PAIRS)
def test_case1_each_pair_converges_and_L_never_rises(master, slave):
    """A 5 cm, 20 deg step of the hand's target: within 5 s the slave is within 1 mm and
    0.5 deg of the mapped master, and L never rises (by more than 0.5% of L(0) in all)."""
    r = pair_study.case1(master, slave)
    assert r["stop"] is None
    assert r["error_mm"] < 1.0 and r["error_deg"] < 0.5, r
    assert r["L_rise"] <= 0.005, r


@pytest.mark.parametrize(("master", "slave"), PAIRS)
def test_case2_each_pair_reflects_the_contact_at_force_ratio(master, slave):
    """A 5000 N/m table under the slave's tool, pressed 2 cm: the reflected force is
    force_ratio times the contact force, to 5%, with the reflected-force clamp lifted."""
    r = pair_study.case2(master, slave)
    assert r["stop"] is None and r["only_the_wall"], r
    assert r["contact_N"] > 0.1, r  # N: the haptic slave presses with 0.32 N
    assert r["ratio"] == pytest.approx(1.0, abs=0.05), r


def test_the_haptic_master_meets_case1_on_the_cesarm_with_the_elbow_held_in_reach():
    """Case 1 on the haptic master and the CESARm-style slave (a 20 cm step at the slave,
    at the scale of their reaches) takes eq 15's elbow target out of reach, and eq 15 then
    pulls on the tool: it misses the 1 mm. Held within reach (the slave's default) it
    meets it, and L does not rise in either."""
    eq15 = pair_study.case1("haptic6", "cesarm", redundancy="elbow")
    in_reach = pair_study.case1("haptic6", "cesarm")
    assert eq15["error_mm"] > 2.0 and in_reach["error_mm"] < 0.5, (eq15, in_reach)
    assert max(eq15["L_rise"], in_reach["L_rise"]) <= 0.005


ARM_MJCF = """
<mujoco model="user_arm">
  <compiler angle="radian"/>
  <worldbody>
    <body name="{root}">
      {bodies}
    </body>
  </worldbody>
  <actuator>{motors}</actuator>
  <custom><numeric name="qd_max" data="{speeds}"/></custom>
  <keyframe><key name="home" qpos="{home}"/></keyframe>
</mujoco>
"""


def user_arm(
    tmp_path, n=6, tool=True, elbow=False, actuator="motor", limit=True, speeds=True, swivel=False
):
    """A user's MJCF arm: ``n`` hinges in a chain, capsules, motors, a tool site; an
    ``elbow`` site at joint 4, and ``swivel``: ``shoulder`` and ``wrist`` sites too."""
    body = '<site name="tool" pos="0 0 0.1"/>' if tool else ""
    for j in reversed(range(n)):
        axis = "0 0 1" if j % 2 == 0 else "0 1 0"
        site = {
            3: '<site name="elbow"/>' if elbow else "",
            1: '<site name="shoulder"/>' if swivel else "",
            5: '<site name="wrist"/>' if swivel else "",
        }.get(j, "")
        body = (
            f'<body name="l{j}" pos="0 0 {0.1 if j else 0.05}"><joint name="j{j}" axis="{axis}" '
            f'range="-2 2" armature="0.01" damping="0.1"/><geom type="capsule" fromto="0 0 0 0 0 0.1" size="0.02" mass="0.5" '
            f'group="3" contype="0" conaffinity="0"/>{site}{body}</body>'
        )
    kind = {"motor": "motor", "position": 'position kp="100"'}[actuator]
    rng = 'ctrlrange="-10 10"' if limit else ""
    motors = "".join(f'<{kind} joint="j{j}" {rng}/>' for j in range(n))
    home = " ".join(str(v) for v in [0.3, 0.5, 0.4, 0.8, 0.2, 0.6, 0.4][:n])  # bent: not singular
    text = ARM_MJCF.format(
        root="root",
        bodies=body,
        motors=motors,
        home=home,
        speeds=" ".join(["3"] * (n if speeds else n - 1)),
    )
    path = tmp_path / "arm.xml"
    path.write_text(textwrap.dedent(text))
    return path


def test_a_users_mjcf_arm_is_driven(tmp_path):
    """A valid MJCF file is an arm: it drives the default slave in case 1's step."""
    tele = Teleoperator(master=str(user_arm(tmp_path)))
    assert tele.arms[0] == str(user_arm(tmp_path))
    assert tele.limits.torque_master == (10.0,) * 6
    assert tele.limits.velocity_master == (3.0,) * 6
    s = tele.state
    tele.set_hand_target(s.hand_target_position + [0.0, 0.0, 0.02], s.hand_target_wxyz)
    tele.step(3000)
    assert tele.safe_stop is None and np.linalg.norm(tele.state.error[:3]) < 2e-3


@pytest.mark.parametrize(
    ("change", "message"),
    [
        (dict(tool=False), "no site named 'tool'"),
        (dict(actuator="position"), "position or velocity servo"),
        (dict(limit=False), "has no torque limit"),
        (dict(n=5), "5 joints; an arm here has 6 or 7"),
        (dict(speeds=False), "no joint speed limits"),
    ],
)
def test_an_arm_that_cannot_work_is_refused_with_what_it_lacks(tmp_path, change, message):
    with pytest.raises(ValueError, match=message):
        arms.resolve(str(user_arm(tmp_path, **change)))


def test_a_redundant_slave_without_an_elbow_is_offered_the_null_space_mode(tmp_path):
    path = str(user_arm(tmp_path, n=7))
    with pytest.raises(ValueError, match="redundancy='null_space'"):
        Teleoperator(slave=path, redundancy="elbow")
    assert Teleoperator(slave=path).redundancy == "null_space"
    assert Teleoperator(slave=str(user_arm(tmp_path, n=7, elbow=True))).redundancy == "elbow"


def test_holding_the_elbow_in_reach_needs_the_shoulder_and_the_wrist(tmp_path):
    """``"elbow_in_reach"`` needs the swivel circle's three points: refused without the
    shoulder and wrist sites (eq 15 offered), the default with them."""
    with pytest.raises(ValueError, match="needs 'shoulder' and 'wrist' sites.*'elbow'"):
        Teleoperator(slave=str(user_arm(tmp_path, n=7, elbow=True)), redundancy="elbow_in_reach")
    path = str(user_arm(tmp_path, n=7, elbow=True, swivel=True))
    assert Teleoperator(slave=path).redundancy == "elbow_in_reach"
    assert Teleoperator(slave="cesarm").redundancy == "elbow_in_reach"
    assert Teleoperator(slave="panda").redundancy == "elbow"  # not S-R-S: no swivel sites


def test_a_slave_must_drive_every_joint_and_a_6dof_slave_has_no_redundancy():
    with pytest.raises(ValueError, match=r"\['wrist_roll'\] have no motor.*actuate_wrist_roll"):
        Teleoperator(slave="kraft")
    assert Teleoperator(slave="kraft", actuate_wrist_roll=True).redundancy == "off"
    with pytest.raises(ValueError, match="redundancy must be 'off'"):
        Teleoperator(slave="puma560", redundancy="elbow")
    assert Teleoperator(slave="puma560").redundancy == "off"


def test_an_arm_whose_home_is_singular_is_refused(tmp_path):
    path = user_arm(tmp_path)
    path.write_text(
        path.read_text().replace('<key name="home" qpos="0.3 0.5 0.4 0.8 0.2 0.6"/>', "")
    )  # q = 0: the chain stands straight up
    with pytest.raises(ValueError, match="singularity"):
        Teleoperator(master=str(path))


@pytest.mark.parametrize(
    ("arm", "message"),
    [
        ("no_such_arm", "no arm 'no_such_arm'"),
        (42, "an arm is a name of"),
    ],
)
def test_a_bad_arm_name_is_refused(arm, message):
    with pytest.raises(ValueError, match=message):
        Teleoperator(master=arm)


def test_self_motion_damping_takes_energy_out_and_pushes_not_the_tool(rng):
    """``controller.self_motion_damping``: qd . tau <= 0, and no static force at the tool."""
    from teleop_core.law.controller import self_motion_damping

    for _ in range(20):
        J, qd = rng.normal(size=(6, 7)), rng.normal(size=7)
        tau = self_motion_damping(J, qd, 2.0)
        assert qd @ tau <= 1e-12
        np.testing.assert_allclose(
            np.linalg.solve(J @ J.T, J @ tau), 0.0, atol=1e-8 * np.linalg.norm(tau)
        )


def test_a_redundant_masters_self_motion_is_damped():
    """A Panda master set moving along its self-motion (the tool still): after 1 s the
    motion is under a third of what the joints' own friction leaves (k_damp = 0)."""
    speeds = []
    for k_damp in (1.0, 0.0):
        tele = Teleoperator(master="panda", slave="cesarm")
        if k_damp == 0.0:
            tele.set_gains(k_damp=0.0)
        arm = tele.plant.master
        tele.plant.sense()
        J = arm.tool_jacobian()
        null = np.linalg.svd(J)[2][-1]  # the direction J maps to zero
        tele.plant.data.qvel[arm.dof_adr] = 0.5 * null
        tele.step(1000)
        speeds.append(np.linalg.norm(tele.state.master.qd))
    assert speeds[0] < speeds[1] / 3, speeds


def test_a_users_json_table_is_an_arm_named_by_its_path(tmp_path):
    """A table in the library's form, from a path: built on load, named by its path (what a
    scene file records), refused with what it lacks."""
    spec = load_spec("puma560")
    spec["name"] = "my_puma"
    path = tmp_path / "my_puma.json"
    path.write_text(json.dumps(spec))
    tele = Teleoperator(master="kraft", slave=str(path))
    assert tele.arms == ("kraft", str(path.resolve()))
    assert tele.limits.torque_slave == tuple(spec["dh"]["tau_max"])
    del spec["dh"]["tau_max"]
    path.write_text(json.dumps(spec))
    with pytest.raises(ValueError, match="every joint needs a torque limit"):
        arms.resolve(str(path))
    path.write_text("{not json")
    with pytest.raises(ValueError, match="not JSON"):
        arms.resolve(str(path))
