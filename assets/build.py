"""Write each arm's MJCF from its table: ``python -m teleop_core.assets.build``.

Every number of an arm lives in one place, its JSON file beside this one: the DH
table and mass properties (the approximate tables of ``docs/arms.md``) under ``"dh"``, and the modelling
approximations (armature, damping, link radius, colour, home pose) under ``"model"``.
A user with the real data edits the JSON and runs this module; the tests check that
the committed XML is what this module writes.

Body layout: body ``link{j+1}`` carries joint j+1, which turns about its local z axis
through its origin, so the body frame is DH frame {j} turned by the joint angle.
Link j+1's DH frame {j+1}, where its mass properties are given, sits at
``A_{j+1}(0) = Rz(offset) Tz(d) Tx(a) Rx(alpha)`` inside that body, and so does the
next body. The ``tool`` site is the origin of the last DH frame; the slave's
``elbow`` site is the origin of joint 4's frame. An S-R-S arm (``srs``) also has
``shoulder`` and ``wrist`` sites, the centres of its spherical shoulder and wrist (the
origins of DH frames 1 and 5), about whose axis the elbow swivels (``teleop_core.law.reach``).
"""

from __future__ import annotations

import argparse
import json
from pathlib import Path

import numpy as np
from numpy.typing import ArrayLike

from teleop_core import assets
from teleop_core.assets import visuals
from teleop_core.assets.scene_template import SCENE, SITE, SITES
from teleop_core.math.dh import DHTable
from teleop_core.math.euler_parameters import from_matrix, to_matrix
from teleop_core.math.jacobians import force_reflecting_jacobian, point_jacobian

HERE = Path(__file__).resolve().parent
MESHES = HERE / "meshes"
DEFAULT_PAIR = dict(zip(("master", "slave"), assets.DEFAULT_PAIR, strict=True))


def _fmt(values: ArrayLike) -> str:
    out = []
    for v in np.atleast_1d(np.asarray(values, dtype=float)):
        v = 0.0 if abs(v) < 1e-12 else float(v)
        out.append(f"{v:.12g}")
    return " ".join(out)


def _pose(T: np.ndarray) -> str:
    attrs = []
    if np.linalg.norm(T[:3, 3]) > 1e-12:
        attrs.append(f'pos="{_fmt(T[:3, 3])}"')
    q = from_matrix(T[:3, :3])
    if abs(q[0] - 1.0) > 1e-12:
        attrs.append(f'quat="{_fmt(q)}"')
    return (" " + " ".join(attrs)) if attrs else ""


def _link_geoms(spec: dict, dh: DHTable, j: int, meshes: dict, indent: str) -> list[str]:
    """Visual and collision geoms of link j+1, in the frame of body link{j+1}: the visual
    meshes of ``visuals.arm_meshes``, the collision capsules along its DH segments."""
    r = spec["model"]["link_radius"]
    lines = [f'{indent}<geom class="housing" mesh="motor{j + 1}"/>']
    segments = visuals.segments(dh, j)
    if j == dh.n - 1:
        # The tool: its collision capsule ends exactly at the tool point (the origin
        # of the last DH frame), so contact with the tool is contact at that point.
        start, end = segments[-1]
        r_tool = visuals.tool_radius(spec)
        tip = end - r_tool * (end - start) / np.linalg.norm(end - start)
        lines.append(f'{indent}<geom class="tool" mesh="tool"/>')
        if "grip" in meshes:
            lines.append(f'{indent}<geom class="grip" mesh="grip"/>')
        lines.append(
            f'{indent}<geom name="tool_collision" class="tool_collision" size="{_fmt(r_tool)}" '
            f'fromto="{_fmt([*start, *tip])}"/>'
        )
        return lines
    if f"link{j + 1}" in meshes:
        lines.append(f'{indent}<geom class="link" mesh="link{j + 1}"/>')
    for k, (start, end) in enumerate(segments):
        fromto = _fmt([*start, *end])
        name = f"link{j + 1}_collision" + (f"{k + 1}" if len(segments) > 1 else "")
        lines.append(
            f'{indent}<geom name="{name}" class="collision" size="{_fmt(r)}" fromto="{fromto}"/>'
        )
    if not segments:
        lines.append(
            f'{indent}<geom name="link{j + 1}_collision" class="collision" type="sphere" '
            f'size="{_fmt(1.2 * r)}"/>'
        )
    return lines


def _inertia(dh: DHTable, j: int, A: np.ndarray) -> str:
    """Link j+1's mass and inertia in its body's ``<inertial>``: its DH frame's diagonal
    turned by ``quat``, or, where the table gives products of inertia, the whole tensor
    turned into the body frame (``fullinertia``: Ixx Iyy Izz Ixy Ixz Iyz)."""
    mass = f'mass="{_fmt(dh.mass[j])}"'
    if not np.any(dh.products[j]):
        quat = _fmt(from_matrix(A[:3, :3]))
        return f'quat="{quat}" {mass} diaginertia="{_fmt(dh.inertia[j])}"'
    R = A[:3, :3]
    t = R @ dh.inertia_tensor(j) @ R.T
    return f'{mass} fullinertia="{_fmt([t[0, 0], t[1, 1], t[2, 2], t[0, 1], t[0, 2], t[1, 2]])}"'


def build_mjcf(spec: dict) -> str:
    """The MJCF text of one arm from its JSON spec (see the module docstring)."""
    name = spec["name"]
    dh = DHTable.from_dict(spec["dh"])
    table, model = spec["dh"], spec["model"]
    r = model["link_radius"]
    rgba = _fmt(model["rgba"])
    gravcomp = ' gravcomp="1"' if table.get("gravity_compensated", False) else ""
    tau = table.get("tau_peak", table.get("tau_max"))
    actuated = table.get("actuated", [True] * dh.n)
    elbow_after = model.get("elbow_after_joint")
    meshes = visuals.arm_meshes(spec)

    out = [
        f'<mujoco model="{name}">',
        f"  <!-- {spec['title']}. Generated by `python -m teleop_core.assets.build` from",
        f"       {name}.json: edit the JSON, not this file. Every number is an approximation;",
        "       assets/README.md says where each comes from. -->",
        '  <compiler angle="radian" autolimits="true" meshdir="meshes"/>',
        "",
        "  <asset>",
        *(f'    <mesh name="{part}" file="{name}_{part}.stl"/>' for part in meshes),
        "  </asset>",
        "",
        "  <default>",
        f'    <default class="{name}">',
        '      <joint axis="0 0 1"/>',
        '      <geom contype="0" conaffinity="0" density="0"/>',
        '      <default class="visual">',
        f'        <geom group="2" type="mesh" rgba="{rgba}"/>',
        '        <default class="link"/>',
        '        <default class="housing"><geom rgba="0.2 0.2 0.22 1"/></default>',
        '        <default class="tool"><geom rgba="0.85 0.85 0.88 1"/></default>',
        '        <default class="grip"><geom rgba="0.1 0.1 0.1 1"/></default>',
        "      </default>",
        '      <default class="collision">',
        '        <geom group="3" type="capsule"/>',
        '        <default class="tool_collision"/>',
        "      </default>",
        "    </default>",
        "  </default>",
        "",
        "  <worldbody>",
        f'    <body name="base" childclass="{name}">',
        '      <geom class="housing" mesh="base"/>',
    ]
    indent = "      "
    for j in range(dh.n):
        A = dh.link(j)
        pose = "" if j == 0 else _pose(dh.link(j - 1))
        lo, hi = table["qlim"][j]
        com_body = A[:3, :3] @ dh.com[j] + A[:3, 3]
        out += [
            f'{indent}<body name="link{j + 1}"{pose}{gravcomp}>',
            f'{indent}  <inertial pos="{_fmt(com_body)}" {_inertia(dh, j, A)}/>',
            f'{indent}  <joint name="{dh.joints[j]}" range="{_fmt([lo, hi])}" '
            f'armature="{_fmt(model["armature"][j])}" damping="{_fmt(model["damping"][j])}"/>',
        ]
        if elbow_after is not None and j == elbow_after:
            out.append(
                f'{indent}  <site name="elbow" size="{_fmt(0.8 * r)}" rgba="0.1 0.6 0.9 0.6"/>'
            )
        if srs(dh) and j in SRS_SITES:
            out.append(f'{indent}  <site name="{SRS_SITES[j]}" size="{_fmt(0.3 * r)}" group="5"/>')
        out += _link_geoms(spec, dh, j, meshes, indent + "  ")
        indent += "  "
    tool_pose = _pose(dh.link(dh.n - 1))
    out.append(f'{indent}<site name="tool"{tool_pose} size="{_fmt(0.3 * r)}" rgba="1 0.2 0.2 1"/>')
    for _ in range(dh.n):
        indent = indent[:-2]
        out.append(f"{indent}</body>")
    out += ["    </body>", "  </worldbody>", "", "  <actuator>"]
    for j in range(dh.n):
        if actuated[j]:
            out.append(
                f'    <motor name="{dh.joints[j]}" joint="{dh.joints[j]}" '
                f'ctrlrange="{_fmt([-tau[j], tau[j]])}"/>'
            )
    out += ["  </actuator>", "", "  <keyframe>"]
    ctrl = _fmt(np.zeros(sum(actuated)))
    out += [f'    <key name="home" qpos="{_fmt(model["home"])}" ctrl="{ctrl}"/>', "  </keyframe>"]
    out += ["</mujoco>", ""]
    return "\n".join(out)


SRS_SITES = {1: "shoulder", 5: "wrist"}  # the body (joint index) whose origin each is


def srs(dh: DHTable) -> bool:
    """Whether the table is an S-R-S arm: 7 joints, no link lengths ``a``, and no offsets
    ``d`` at joints 2, 4 and 6, so joints 1-3 meet at the origin of frame 1 (the shoulder),
    joints 5-7 at that of frame 5 (the wrist), and joint 4 (the elbow) lies between."""
    return (
        dh.n == 7
        and bool(np.all(np.asarray(dh.a) == 0.0))
        and all(dh.d[i] == 0.0 for i in (1, 3, 5))
    )


def swivel(dh: DHTable, q: ArrayLike, angle: float, elbow: int = 3) -> np.ndarray:
    """The same tool pose as ``q`` with the elbow turned by ``angle`` (rad) about the
    shoulder-wrist axis: the self-motion of an S-R-S arm. Newton's method on the tool
    pose and the elbow point (a square 9 x 7 least-squares system, exact at the root)."""
    T_goal = dh.frames(q)
    shoulder, wrist, elbow_point = T_goal[1, :3, 3], T_goal[dh.n - 2, :3, 3], T_goal[elbow, :3, 3]
    axis = (wrist - shoulder) / np.linalg.norm(wrist - shoulder)
    turn = to_matrix(np.concatenate(([np.cos(angle / 2)], np.sin(angle / 2) * axis)))
    elbow_goal = shoulder + turn @ (elbow_point - shoulder)
    q = np.array(q, dtype=float)
    for _ in range(50):
        T = dh.frames(q)
        axes, anchors = T[:-1, :3, 2], T[:-1, :3, 3]
        R_err = T_goal[-1, :3, :3] @ T[-1, :3, :3].T
        residual = np.concatenate(
            (
                T_goal[-1, :3, 3] - T[-1, :3, 3],
                2 * from_matrix(R_err)[1:],
                elbow_goal - T[elbow, :3, 3],
            )
        )
        if np.linalg.norm(residual) < 1e-13:
            return q
        A = np.vstack(
            (
                force_reflecting_jacobian(axes, anchors, T[-1, :3, 3]),
                point_jacobian(axes, anchors, T[elbow, :3, 3], elbow),
            )
        )
        q += np.linalg.lstsq(A, residual, rcond=None)[0]
    raise RuntimeError("swivel: Newton's method did not converge")


def arm_home(spec: dict) -> np.ndarray:
    """The arm's joint angles in the scene's ``home`` keyframe: its table's home, with a
    redundant arm's elbow swivelled off the top of its circle where its table says by how
    much (``model.scene_home_swivel_deg``; assets/README.md says why)."""
    home = np.asarray(spec["model"]["home"], dtype=float)
    angle = spec["model"].get("scene_home_swivel_deg")
    if angle is None:
        return home
    dh = DHTable.from_dict(spec["dh"])
    return swivel(dh, home, np.radians(angle), spec["model"].get("elbow_after_joint", 3))


def speed_limits(spec: dict) -> list[float] | None:
    return spec["dh"].get("qd_max", spec["model"].get("qd_max"))


def scene_arm(spec: dict, file: str | None = None, meshes: str = "") -> dict:
    """What the scene needs of a JSON arm: its names, its MJCF ``file`` (by default its
    name's, beside the scene), its root body, its furniture's mesh file (in ``meshes``, a
    folder with a trailing slash, or the scene's meshdir) and height, its home, its motors
    and its joint speed limits."""
    name, furniture = spec["name"], spec["model"]["furniture"]
    n = len(spec["dh"]["joints"])
    return dict(
        name=name,
        title=spec["title"],
        file=file or f"{name}.xml",
        root="base",
        kind=furniture["kind"],
        furniture=f"{meshes}{name}_{furniture['kind']}.stl",
        height=furniture["height"],
        home=arm_home(spec),
        nu=sum(spec["dh"].get("actuated", [True] * n)),
        qd_max=speed_limits(spec),
    )


def build_scene(arms: dict, meshdir: str = "meshes") -> str:
    """The scene MJCF of a pair, ``arms`` = {"master": ..., "slave": ...} as ``scene_arm``
    gives them: both arms attached with per-arm name prefixes, each on its furniture. An
    arm whose file holds its own ``qd_max`` numeric (``numeric_in_file``, an MJCF arm's)
    brings it, prefixed, with it."""
    master, slave = arms["master"], arms["slave"]
    qpos = np.concatenate((master["home"], slave["home"]))
    custom = "\n".join(
        f'    <numeric name="{role}_qd_max" data="{_fmt(arm["qd_max"])}"/>'
        for role, arm in arms.items()
        if not arm.get("numeric_in_file")
    )
    sites = "\n".join(
        SITE.format(
            place=place,
            role=role,
            name=arms[role]["name"],
            kind=arms[role]["kind"],
            y=y,
            rgba=rgba,
            frame=frame,
            height=_fmt(arms[role]["height"]),
            root=arms[role]["root"],
        )
        for role, (place, frame, y, rgba) in SITES.items()
    )
    return SCENE.format(
        home=_fmt(qpos),
        ctrl=_fmt(np.zeros(master["nu"] + slave["nu"])),
        custom=custom,
        meshdir=meshdir,
        sites=sites,
        master_title=master["title"],
        slave_title=slave["title"],
        master_furniture=master["furniture"],
        slave_furniture=slave["furniture"],
        master_file=master["file"],
        slave_file=slave["file"],
    )


def library() -> tuple[str, ...]:
    """The names of the arms whose tables are beside this module."""
    return tuple(sorted(p.stem for p in HERE.glob("*.json")))


def load_spec(arm: str) -> dict:
    return json.loads((HERE / f"{arm}.json").read_text())


def main(argv: list[str] | None = None) -> None:
    parser = argparse.ArgumentParser(
        prog="python -m teleop_core.assets.build",
        description="Write the arms' MJCF, the default scene and the visual meshes from the "
        "JSON tables beside this module.",
    )
    parser.add_argument(
        "--check", action="store_true", help="write nothing; fail if a file is out of date"
    )
    check = parser.parse_args(argv).check
    specs = {arm: load_spec(arm) for arm in library()}
    texts = {f"{arm}.xml": build_mjcf(specs[arm]) for arm in specs}
    texts["scene.xml"] = build_scene(
        {role: scene_arm(specs[arm]) for role, arm in DEFAULT_PAIR.items()}
    )
    meshes = visuals.mesh_files(specs)
    if check:
        stale = [
            name
            for name, text in texts.items()
            if not (HERE / name).exists() or (HERE / name).read_text() != text
        ]
        stale += [
            f"meshes/{name}"
            for name, mesh in meshes.items()
            if not visuals.same_stl(MESHES / name, mesh)
        ]
        stale += [
            f"meshes/{p.name} (not built)"
            for p in sorted(MESHES.glob("*.stl"))
            if p.name not in meshes
        ]
        if stale:
            raise SystemExit(
                f"out of date (run python -m teleop_core.assets.build): {', '.join(stale)}"
            )
        return
    for name, text in texts.items():
        (HERE / name).write_text(text)
        print(f"wrote {HERE / name}")
    MESHES.mkdir(exist_ok=True)
    for p in MESHES.glob("*.stl"):
        if p.name not in meshes:
            p.unlink()
    for name, mesh in meshes.items():
        (MESHES / name).write_bytes(visuals.stl(mesh))
    print(f"wrote {len(meshes)} meshes in {MESHES}")


if __name__ == "__main__":
    main()
