"""Reference tables of the arm library, from implementations independent of the project.

Run by hand, in a virtualenv with the ``reference`` extra (``pip install -e ".[reference]"``)::

    python tools/references.py            # writes tests/data/references/<arm>.json

For each arm it draws 20 seeded random configurations inside the source's joint limits
and stores, at each, the tool's pose, the gravity torques (the joint torques that hold
the arm still: MuJoCo's ``qfrc_bias`` at rest) and the joint-space mass matrix of the
links (without the rotor inertia, which is stored apart where the source gives it).
``tests/test_references.py`` compares the project's MJCF models in MuJoCo with these
tables; it runs without the packages used here. Nothing in this file reads the
project's MJCF files, and only the three arms without an outside source read the
project's tables.

The references, and the published numbers each is built from:

- ``puma560``: Peter Corke's Robotics Toolbox for Python (``roboticstoolbox-python``),
  ``rtb.models.DH.Puma560`` as it ships: standard DH, Armstrong, Khatib and Burdick's
  masses and inertias as Corke and Armstrong-Helouvry (ICRA 1994) give them, Wang and
  Chen's joint limits, Corke's motor inertias Jm, gear ratios G and viscous friction B.
- ``panda``: Pinocchio (``pin``), from Franka's published modified DH parameters (Franka
  Control Interface documentation, "Robot and interface specifications") and the
  inertial parameters of MuJoCo Menagerie's ``franka_emika_panda/panda_nohand.xml``
  (google-deepmind/mujoco_menagerie at commit 9f1b308338c5), written below as
  published: this machine reaches no repository at run time.
- ``iiwa14``: Pinocchio, from the URDF of Drake's ``iiwa14_no_collision.urdf``
  (RobotLocomotion/drake, ``manipulation/models/iiwa_description/urdf``, at commit
  007f5fc9322b), its joint origins and inertials written below as published.
- ``kraft``, ``cesarm``, ``haptic6``: no outside source exists (the project's own
  approximations). Pinocchio, from a URDF written here from the project's DH table
  (``assets/<arm>.json``): a second engine and a second writer of the same numbers, which
  checks the MJCF writer and MuJoCo, not the numbers.
"""

from __future__ import annotations

import json
import math
import sys
from importlib import metadata
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parent.parent
OUT = ROOT / "tests" / "data" / "references"
SAMPLES = 20
SEED = 33  # the issue that asked for these tables
PI = math.pi


def _rx(a: float) -> np.ndarray:
    c, s = math.cos(a), math.sin(a)
    return np.array([[1.0, 0.0, 0.0], [0.0, c, -s], [0.0, s, c]])


def _rz(a: float) -> np.ndarray:
    c, s = math.cos(a), math.sin(a)
    return np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]])


def _samples(arm: str, qlim: np.ndarray) -> np.ndarray:
    """SAMPLES configurations drawn uniformly inside ``qlim`` (n, 2), seeded per arm."""
    seed = [SEED, *arm.encode()]
    rng = np.random.default_rng(seed)
    return rng.uniform(qlim[:, 0], qlim[:, 1], size=(SAMPLES, len(qlim)))


def _versions(*packages: str) -> dict[str, str]:
    return {p: metadata.version(p) for p in ("numpy", *packages)}


# --- the PUMA 560: Corke's toolbox ----------------------------------------------------------

PUMA_FLANGE = 0.05625  # m, wrist centre to tool flange (Lee's and Craig's PUMA 560 tables)


def puma560() -> dict:
    """Corke's ``Puma560`` as it ships, with three things the project states it does
    differently applied here by name: its base frame is the shoulder's (Corke's model
    includes the 26.45 in pedestal as d1; the project's pedestal is scene furniture), its
    tool point is the flange 56.25 mm past the wrist centre, and link 3's Izz is 0.02 kg
    m^2 (the published 0.066, 0.086, 0.0125 break the triangle inequality, which MuJoCo
    refuses). Link 1's mass (1 kg at its origin, on joint 1's axis) and its Ixx, Izz (0.18
    kg m^2, about axes perpendicular to joint 1's) change neither the gravity torques nor
    the mass matrix, and are set too. ``as_published`` holds the gravity and mass matrix
    of the unchanged model, for the residuals against the source itself."""
    import roboticstoolbox as rtb
    from spatialmath import SE3

    def model(published: bool):
        robot = rtb.models.DH.Puma560()
        robot.base = SE3.Tz(-robot.links[0].d)
        robot.tool = SE3.Tz(PUMA_FLANGE)
        if not published:
            robot.links[0].m = 1.0
            robot.links[0].I = np.diag([0.18, 0.35, 0.18])
            I3 = np.array(robot.links[2].I, dtype=float)
            I3[2, 2] = 0.02
            robot.links[2].I = I3
        return robot

    robot = model(published=False)
    raw = model(published=True)
    qlim = np.asarray(robot.qlim, dtype=float).T
    Jm = np.array([link.Jm for link in robot.links], dtype=float)
    G = np.array([link.G for link in robot.links], dtype=float)
    B = np.array([link.B for link in robot.links], dtype=float)
    for r in (robot, raw):
        for link in r.links:
            link.Jm = 0.0  # the links' mass matrix: the rotor inertia is stored apart
    Q = _samples("puma560", qlim)
    poses = [robot.fkine(q).A for q in Q]
    return dict(
        arm="puma560",
        reference=(
            "Corke's Robotics Toolbox for Python, rtb.models.DH.Puma560 (standard DH; "
            "Armstrong, Khatib and Burdick 1986 via Corke and Armstrong-Helouvry 1994; "
            "joint limits of Wang and Chen 1991)"
        ),
        deviations=[
            f"base frame at the shoulder: robot.base = Tz(-d1), d1 = {robot.links[0].d} m "
            "(Corke's pedestal)",
            f"tool at the flange: robot.tool = Tz({PUMA_FLANGE}) m (Lee's and Craig's tables)",
            "link 3's Izz 0.0125 -> 0.02 kg m^2 (the published tensor is not physical)",
            "link 1: m = 1 kg at its origin, Ixx = Izz = 0.18 kg m^2 (no effect on gravity "
            "or the mass matrix)",
        ],
        packages=_versions("roboticstoolbox-python", "spatialmath-python"),
        joints=["waist", "shoulder", "elbow", "wrist_roll", "wrist_bend", "flange_roll"],
        qlim=qlim.tolist(),
        q=Q.tolist(),
        tool_position=[T[:3, 3].tolist() for T in poses],
        tool_rotation=[T[:3, :3].tolist() for T in poses],
        gravity=[robot.gravload(q).tolist() for q in Q],
        mass_matrix=[robot.inertia(q).tolist() for q in Q],
        armature=(Jm * G**2).tolist(),
        damping=(B * G**2).tolist(),
        as_published=dict(
            gravity=[raw.gravload(q).tolist() for q in Q],
            mass_matrix=[raw.inertia(q).tolist() for q in Q],
        ),
    )


# --- the Panda: Franka's modified DH and Menagerie's inertials, in Pinocchio -----------------

# Franka's modified DH (Craig's convention: T = Rx(alpha) Tx(a) Rz(theta) Tz(d)), joints 1-7
# and the flange, and its joint position limits (rad).
FRANKA_MDH = [  # a (m), d (m), alpha (rad)
    (0.0, 0.333, 0.0),
    (0.0, 0.0, -PI / 2),
    (0.0, 0.316, PI / 2),
    (0.0825, 0.0, PI / 2),
    (-0.0825, 0.384, -PI / 2),
    (0.0, 0.0, PI / 2),
    (0.088, 0.0, PI / 2),
]
FRANKA_FLANGE = (0.0, 0.107, 0.0)
FRANKA_QLIM = [
    (-2.8973, 2.8973),
    (-1.7628, 1.7628),
    (-2.8973, 2.8973),
    (-3.0718, -0.0698),
    (-2.8973, 2.8973),
    (-0.0175, 3.7525),
    (-2.8973, 2.8973),
]
# Menagerie's panda_nohand.xml, links 1-7, in Franka's (modified DH) link frames: mass (kg),
# centre of mass (m), fullinertia Ixx Iyy Izz Ixy Ixz Iyz (kg m^2, about the centre of mass).
MENAGERIE_PANDA = [
    (
        4.970684,
        (0.003875, 0.002081, -0.04762),
        (0.70337, 0.70661, 0.0091170, -0.00013900, 0.0067720, 0.019169),
    ),
    (
        0.646926,
        (-0.003141, -0.02872, 0.003495),
        (0.0079620, 2.8110e-2, 2.5995e-2, -3.925e-3, 1.0254e-2, 7.04e-4),
    ),
    (
        3.228604,
        (2.7518e-2, 3.9252e-2, -6.6502e-2),
        (3.7242e-2, 3.6155e-2, 1.083e-2, -4.761e-3, -1.1396e-2, -1.2805e-2),
    ),
    (
        3.587895,
        (-5.317e-2, 1.04419e-1, 2.7454e-2),
        (2.5853e-2, 1.9552e-2, 2.8323e-2, 7.796e-3, -1.332e-3, 8.641e-3),
    ),
    (
        1.225946,
        (-1.1953e-2, 4.1065e-2, -3.8437e-2),
        (3.5549e-2, 2.9474e-2, 8.627e-3, -2.117e-3, -4.037e-3, 2.29e-4),
    ),
    (
        1.666555,
        (6.0149e-2, -1.4117e-2, -1.0517e-2),
        (1.964e-3, 4.354e-3, 5.433e-3, 1.09e-4, -1.158e-3, 3.41e-4),
    ),
    (
        7.35522e-01,
        (1.0517e-2, -4.252e-3, 6.1597e-2),
        (1.2516e-2, 1.0027e-2, 4.815e-3, -4.28e-4, -1.196e-3, -7.41e-4),
    ),
]


def _tensor(full) -> np.ndarray:
    ixx, iyy, izz, ixy, ixz, iyz = full
    return np.array([[ixx, ixy, ixz], [ixy, iyy, iyz], [ixz, iyz, izz]], dtype=float)


def _mdh(a: float, d: float, alpha: float):
    """Craig's ``Rx(alpha) Tx(a) Tz(d)``: a revolute joint's placement in its parent."""
    import pinocchio as pin

    R = _rx(alpha)
    return pin.SE3(R, np.array([a, 0.0, 0.0]) + R @ np.array([0.0, 0.0, d]))


def _tables(arm: str, model, tool_frame: int, Q: np.ndarray, mass: float) -> dict:
    """Tool pose, gravity and mass matrix of a Pinocchio ``model`` at configurations ``Q``
    (its joints are the project's, turning the same way from the same zero). ``mass`` is
    what the links weigh in the source: a parser that dropped an inertial fails here."""
    import pinocchio as pin

    weighed = sum(inertia.mass for inertia in model.inertias)
    if abs(weighed - mass) > 1e-12 * mass:
        raise SystemExit(f"{arm}: the model built weighs {weighed} kg, the source {mass} kg")

    data = model.createData()
    out: dict = dict(q=Q.tolist(), tool_position=[], tool_rotation=[], gravity=[])
    out["mass_matrix"] = []
    for q in Q:
        pin.framesForwardKinematics(model, data, q)
        T = data.oMf[tool_frame]
        out["tool_position"].append(np.asarray(T.translation).tolist())
        out["tool_rotation"].append(np.asarray(T.rotation).tolist())
        out["gravity"].append(np.asarray(pin.computeGeneralizedGravity(model, data, q)).tolist())
        M = np.asarray(pin.crba(model, data, q))
        M = np.triu(M) + np.triu(M, 1).T  # crba fills the upper triangle
        out["mass_matrix"].append(M.tolist())
    return out


def panda() -> dict:
    import pinocchio as pin

    model = pin.Model()
    parent = 0
    for i, ((a, d, alpha), (mass, com, full)) in enumerate(
        zip(FRANKA_MDH, MENAGERIE_PANDA), start=1
    ):
        parent = model.addJoint(parent, pin.JointModelRZ(), _mdh(a, d, alpha), f"joint{i}")
        inertia = pin.Inertia(mass, np.array(com, dtype=float), _tensor(full))
        model.appendBodyToJoint(parent, inertia, pin.SE3.Identity())
    flange = model.addFrame(
        pin.Frame("flange", parent, 0, _mdh(*FRANKA_FLANGE), pin.FrameType.OP_FRAME)
    )
    qlim = np.array(FRANKA_QLIM)
    Q = _samples("panda", qlim)
    return dict(
        arm="panda",
        reference=(
            "Pinocchio, built from Franka's published modified DH parameters (Franka Control "
            "Interface documentation) and MuJoCo Menagerie's panda_nohand inertial parameters "
            "(full tensors, in Franka's link frames); the tool is Franka's flange, 0.107 m "
            "along joint 7's axis"
        ),
        deviations=[],
        packages=_versions("pin"),
        joints=[f"joint{i}" for i in range(1, 8)],
        qlim=qlim.tolist(),
        **_tables("panda", model, flange, Q, sum(m for m, _, _ in MENAGERIE_PANDA)),
    )


# --- the iiwa 14: Drake's description, in Pinocchio -------------------------------------------

# Drake's iiwa14_no_collision.urdf: each joint's origin in its parent link (xyz m, rpy rad),
# its limits (rad), and each link's inertial (mass kg, origin xyz m with rpy 0, ixx iyy izz
# kg m^2 about the centre of mass; every product is 0 in the file).
DRAKE_IIWA14_JOINTS = [
    ((0, 0, 0.1575), (0, 0, 0), 2.96705972839),
    ((0, 0, 0.2025), (1.570796326794897, 0, 3.141592653589793), 2.09439510239),
    ((0, 0.2045, 0), (1.570796326794897, 0, 3.141592653589793), 2.96705972839),
    ((0, 0, 0.2155), (1.570796326794897, 0, 0), 2.09439510239),
    ((0, 0.1845, 0), (-1.570796326794897, 3.141592653589793, 0), 2.96705972839),
    ((0, 0, 0.2155), (1.570796326794897, 0, 0), 2.09439510239),
    ((0, 0.081, 0), (-1.570796326794897, 3.141592653589793, 0), 3.05432619099),
]
DRAKE_IIWA14_LINKS = [
    (5.76, (0, -0.03, 0.12), (0.033, 0.0333, 0.0123)),
    (6.35, (0.0003, 0.059, 0.042), (0.0305, 0.0304, 0.011)),
    (3.5, (0, 0.03, 0.13), (0.025, 0.0238, 0.0076)),
    (3.5, (0, 0.067, 0.034), (0.017, 0.0164, 0.006)),
    (3.5, (0.0001, 0.021, 0.076), (0.01, 0.0087, 0.00449)),
    (1.8, (0, 0.0006, 0.0004), (0.0049, 0.0047, 0.0036)),
    (1.2, (0, 0, 0.02), (0.001, 0.001, 0.001)),
]
DRAKE_IIWA14_EE = ((0, 0, 0.045), (3.141592653589793, 3.141592653589793, 3.141592653589793))
# Drake's joint axes are the project's DH joint axes, turning the same way from the same zero
# (the arm upright), and its flange frame iiwa_link_ee_kuka (rpy pi, pi, pi: no turn) is the
# project's last DH frame: the angles, the torques and the tool pose need no mapping.


def _vec(v) -> str:
    return " ".join(repr(float(x)) for x in v)


def drake_iiwa14_urdf() -> str:
    """The kinematic and inertial part of Drake's iiwa14_no_collision.urdf, as published."""
    links = ['  <link name="base"/>', '  <link name="iiwa_link_0"/>']
    joints = [
        '  <joint name="iiwa_base_joint" type="fixed"><parent link="base"/>'
        '<child link="iiwa_link_0"/><origin xyz="0 0 0" rpy="0 0 0"/></joint>'
    ]
    for i, ((xyz, rpy, lim), (mass, com, diag)) in enumerate(
        zip(DRAKE_IIWA14_JOINTS, DRAKE_IIWA14_LINKS), start=1
    ):
        ixx, iyy, izz = diag
        links.append(
            f'  <link name="iiwa_link_{i}"><inertial><origin xyz="{_vec(com)}" rpy="0 0 0"/>'
            f'<mass value="{mass!r}"/><inertia ixx="{ixx!r}" ixy="0" ixz="0" iyy="{iyy!r}" '
            f'iyz="0" izz="{izz!r}"/></inertial></link>'
        )
        joints.append(
            f'  <joint name="iiwa_joint_{i}" type="revolute"><parent link="iiwa_link_{i - 1}"/>'
            f'<child link="iiwa_link_{i}"/><origin xyz="{_vec(xyz)}" rpy="{_vec(rpy)}"/>'
            f'<axis xyz="0 0 1"/><limit effort="1" velocity="1" lower="{-lim!r}" upper="{lim!r}"/>'
            "</joint>"
        )
    xyz, rpy = DRAKE_IIWA14_EE
    links.append('  <link name="iiwa_link_ee_kuka"/>')
    joints.append(
        '  <joint name="iiwa_joint_ee" type="fixed"><parent link="iiwa_link_7"/>'
        f'<child link="iiwa_link_ee_kuka"/><origin xyz="{_vec(xyz)}" rpy="{_vec(rpy)}"/></joint>'
    )
    return "\n".join(['<robot name="iiwa14">', *links, *joints, "</robot>", ""])


def iiwa14() -> dict:
    import pinocchio as pin

    model = pin.buildModelFromXML(drake_iiwa14_urdf())
    tool = model.getFrameId("iiwa_link_ee_kuka")
    qlim = np.array([(-lim, lim) for _, _, lim in DRAKE_IIWA14_JOINTS])
    Q = _samples("iiwa14", qlim)
    return dict(
        arm="iiwa14",
        reference=(
            "Pinocchio, from Drake's iiwa14_no_collision.urdf (joint origins and the links' "
            "masses, centres of mass and inertias, as published); the tool is KUKA's flange "
            "frame iiwa_link_ee_kuka, 0.045 m past link 7"
        ),
        deviations=[],
        packages=_versions("pin"),
        joints=[f"a{i}" for i in range(1, 8)],
        qlim=qlim.tolist(),
        **_tables("iiwa14", model, tool, Q, sum(m for m, _, _ in DRAKE_IIWA14_LINKS)),
    )


# --- the arms without an outside source: Pinocchio from a URDF of the project's table ---------


def dh_urdf(spec: dict) -> str:
    """A URDF of a DH table of the library (``assets/<arm>.json``), written from the table:
    standard DH, ``A_i = Rz(theta_i + offset_i) Tz(d_i) Tx(a_i) Rx(alpha_i)``; link i's
    mass properties in DH frame {i}; the tool at the origin of the last DH frame."""
    import pinocchio as pin

    table = spec["dh"]
    n = len(table["joints"])
    offset = [_angle(x) for x in table["offset"]]
    alpha = [_angle(x) for x in table["alpha"]]

    def A(i: int) -> tuple[np.ndarray, np.ndarray]:
        R = _rz(offset[i]) @ _rx(alpha[i])
        p = _rz(offset[i]) @ np.array([table["a"][i], 0.0, table["d"][i]])
        return R, p

    links = ['  <link name="base"/>']
    joints = []
    for i in range(n):
        R, p = A(i)
        com = R @ np.array(table["com_in_link_frame"][i], dtype=float) + p
        products = table.get("inertia_products_com_link_frame", [[0, 0, 0]] * n)[i]
        ixx, iyy, izz = table["inertia_diag_com_link_frame"][i]
        ixy, ixz, iyz = products
        I_dh = np.array([[ixx, ixy, ixz], [ixy, iyy, iyz], [ixz, iyz, izz]], dtype=float)
        ix = (R @ I_dh @ R.T).tolist()  # in the body frame of joint i (frame {i-1} turned by q_i)
        links.append(
            f'  <link name="link{i + 1}"><inertial><origin xyz="{_vec(com)}" rpy="0 0 0"/>'
            f'<mass value="{float(table["mass"][i])!r}"/><inertia ixx="{ix[0][0]!r}" '
            f'ixy="{ix[0][1]!r}" ixz="{ix[0][2]!r}" iyy="{ix[1][1]!r}" iyz="{ix[1][2]!r}" '
            f'izz="{ix[2][2]!r}"/></inertial></link>'
        )
        if i == 0:
            xyz, rpy = np.zeros(3), np.zeros(3)
        else:
            R0, xyz = A(i - 1)
            rpy = pin.rpy.matrixToRpy(R0)
        lo, hi = table["qlim"][i]
        joints.append(
            f'  <joint name="{table["joints"][i]}" type="revolute">'
            f'<parent link="{"base" if i == 0 else f"link{i}"}"/><child link="link{i + 1}"/>'
            f'<origin xyz="{_vec(xyz)}" rpy="{_vec(rpy)}"/><axis xyz="0 0 1"/>'
            f'<limit effort="1" velocity="1" lower="{lo!r}" upper="{hi!r}"/></joint>'
        )
    R, p = A(n - 1)
    links.append('  <link name="tool"/>')
    joints.append(
        f'  <joint name="tool_joint" type="fixed"><parent link="link{n}"/><child link="tool"/>'
        f'<origin xyz="{_vec(p)}" rpy="{_vec(pin.rpy.matrixToRpy(R))}"/></joint>'
    )
    return "\n".join([f'<robot name="{spec["name"]}">', *links, *joints, "</robot>", ""])


def _angle(x) -> float:
    """A table's angle: a number (rad) or an exact one written as text ("pi/2", "-pi/2")."""
    if isinstance(x, str):
        text = x.replace(" ", "")
        sign = -1.0 if text.startswith("-") else 1.0
        text = text.lstrip("+-")
        num, _, den = text.partition("/")
        factor = num[: -len("pi")].rstrip("*") if num.endswith("pi") else None
        if factor is None:
            raise ValueError(f"not an angle: {x!r}")
        return sign * float(factor or 1.0) * PI / float(den or 1.0)
    return float(x)


def own_table(arm: str) -> dict:
    import pinocchio as pin

    spec = json.loads((ROOT / "assets" / f"{arm}.json").read_text())
    model = pin.buildModelFromXML(dh_urdf(spec))
    tool = model.getFrameId("tool")
    qlim = np.array(spec["dh"]["qlim"], dtype=float)
    Q = _samples(arm, qlim)
    return dict(
        arm=arm,
        reference=(
            "no outside source: Pinocchio, from a URDF written from the project's own DH "
            f"table (assets/{arm}.json); a second engine only"
        ),
        deviations=[],
        packages=_versions("pin"),
        joints=list(spec["dh"]["joints"]),
        qlim=qlim.tolist(),
        **_tables(arm, model, tool, Q, float(sum(spec["dh"]["mass"]))),
    )


ARMS = {
    "puma560": puma560,
    "panda": panda,
    "iiwa14": iiwa14,
    "kraft": lambda: own_table("kraft"),
    "cesarm": lambda: own_table("cesarm"),
    "haptic6": lambda: own_table("haptic6"),
}


def main(argv: list[str] | None = None) -> None:
    arms = (argv if argv is not None else sys.argv[1:]) or list(ARMS)
    OUT.mkdir(parents=True, exist_ok=True)
    for arm in arms:
        table = dict(ARMS[arm](), seed=SEED, samples=SAMPLES, script="tools/references.py")
        path = OUT / f"{arm}.json"
        path.write_text(json.dumps(table, indent=1) + "\n")
        print(f"wrote {path.relative_to(ROOT)}")


if __name__ == "__main__":
    main()
