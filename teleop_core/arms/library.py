"""The library of arms, and the scene of any pair of them.

An arm is data: a JSON table beside the models in ``assets/`` (DH parameters, masses,
limits, the tool point and, for a redundant arm, the elbow point; ``assets/build.py``
writes its MJCF), a JSON table of the user's in the same form, or an MJCF file of the
user's with a ``tool`` site, motor actuators and its joints' speed limits.

    from teleop_core import Teleoperator
    from teleop_core.arms import library as arms
    arms.available()          # ('cesarm', 'haptic6', 'iiwa14', 'kraft', 'panda', 'puma560')
    tele = Teleoperator(master="puma560", slave="panda")

``scene(master, slave)`` is the MJCF path of the pair: the committed ``assets/scene.xml``
for the default pair, else a scene written once per process into a temporary folder,
which refers to the arms' own files. An arm that cannot work is refused
(``ValueError``) with what it lacks; nothing is taken from another arm.
"""

from __future__ import annotations

import hashlib
import json
import tempfile
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import mujoco
import numpy as np

from teleop_core import assets
from teleop_core.arms.arm import Arm, motor_limit
from teleop_core.arms.figures import check_not_singular, reach
from teleop_core.arms.plant import Plant
from teleop_core.assets import build, visuals  # the MJCF writer, and the meshes it draws
from teleop_core.errors import ModelError

__all__ = [
    "ArmSource",
    "DEFAULT_MASTER",
    "DEFAULT_SLAVE",
    "available",
    "check_pair",
    "pair",
    "reach_scale",
    "resolve",
    "scene",
]

DEFAULT_MASTER, DEFAULT_SLAVE = assets.DEFAULT_PAIR
STAND_HEIGHT = 0.5  # m, the stand an MJCF arm is put on
DOF = (6, 7)  # what the loop is built for: a 6-DOF arm, or a 7-DOF one with one redundancy
# (master key, slave key, their files' times): the pair's scene, this process
_SCENES: dict[tuple[str, str, int, int], Path] = {}


@dataclass(frozen=True)
class ArmSource:
    """One arm as given: its ``name`` (the library's name or the file's stem), its JSON
    ``spec`` (None for an MJCF file), its MJCF ``path`` (built from the table for a JSON
    arm), its joints, whether it has an elbow point, ``key`` (what names it: the
    library's name, or the absolute path of the file given), and for an MJCF file what
    the scene needs of it (``build.scene_arm``)."""

    name: str
    title: str
    spec: dict[str, Any] | None
    path: Path
    dof: int
    has_elbow: bool
    key: str
    mjcf: dict[str, Any] | None = None

    @property
    def label(self) -> str:
        """A short name to show: the title up to its parenthesis, marked if approximate."""
        short = self.title.split(" (")[0]
        return f"{short} (approximate)" if self.spec and self.spec.get("approximate") else short

    @property
    def passive(self) -> bool:
        """Whether a joint of the arm has no motor (a JSON table's ``actuated``)."""
        return self.spec is not None and not all(self.spec["dh"].get("actuated", [True]))


def available() -> tuple[str, ...]:
    """The names of the library's arms (``assets/*.json``)."""
    return tuple(sorted(p.stem for p in assets.DIR.glob("*.json")))


def resolve(arm: str | Path | ArmSource) -> ArmSource:
    """An arm from a library name, a JSON table's path or an MJCF file's path; checked."""
    if isinstance(arm, ArmSource):
        return arm
    if not isinstance(arm, (str, Path)) or not str(arm):
        raise ModelError(
            f"an arm is a name of {list(available())} or a .json or .xml path, got {arm!r}"
        )
    if isinstance(arm, str) and arm in available():
        return _from_spec(json.loads(assets.path(f"{arm}.json").read_text()), assets.DIR, arm)
    path = Path(arm).expanduser()
    if not path.is_file():
        raise ModelError(f"no arm {str(arm)!r}: not one of {list(available())}, nor a file")
    if path.suffix.lower() == ".json":
        try:
            spec = json.loads(path.read_text())
        except (UnicodeDecodeError, json.JSONDecodeError) as err:
            raise ModelError(f"arm table {path}: not JSON ({err})") from None
        return _from_spec(spec, None, str(path.resolve()))
    if path.suffix.lower() == ".xml":
        return _from_mjcf(path.resolve())
    raise ModelError(f"arm file {path}: expected a .json table or an .xml MJCF file")


def _from_spec(spec: dict[str, Any], folder: Path | None, key: str) -> ArmSource:
    """A JSON arm: the library's (its MJCF beside it) or the user's (built into a temporary
    folder, with its meshes)."""
    if not isinstance(spec, dict) or not {"name", "dh", "model"} <= spec.keys():
        raise ModelError(
            "an arm table needs 'name', 'dh' and 'model' (see the library's, in assets/)"
        )
    name, dh = str(spec["name"]), spec["dh"]
    n = len(dh.get("joints", ()))
    tau = dh.get("tau_max", dh.get("tau_peak"))
    if n not in DOF:
        raise ModelError(f"arm {name!r} has {n} joints; an arm here has 6 or 7")
    if tau is None or len(tau) != n:
        raise ModelError(f"arm {name!r}: every joint needs a torque limit ('tau_max', {n} numbers)")
    actuated = dh.get("actuated", [True] * n)
    if any(a and not t > 0 for a, t in zip(actuated, tau, strict=True)):
        raise ModelError(f"arm {name!r}: a motor without a torque limit (tau_max {tau})")
    if build.speed_limits(spec) is None:
        raise ModelError(f"arm {name!r}: no joint speed limits ('qd_max', {n} numbers)")
    if folder is None:  # the user's table: write its MJCF and meshes where the scene finds them
        folder = _cache("arm", json.dumps(spec, sort_keys=True))
        (folder / "meshes").mkdir(exist_ok=True)
        try:
            (folder / f"{name}.xml").write_text(build.build_mjcf(spec))
            for part, mesh in build.visuals.arm_meshes(spec).items():
                (folder / "meshes" / f"{name}_{part}.stl").write_bytes(build.visuals.stl(mesh))
            furniture = build.visuals.furniture_mesh(spec)
            kind = spec["model"]["furniture"]["kind"]
            (folder / "meshes" / f"{name}_{kind}.stl").write_bytes(build.visuals.stl(furniture))
        except (KeyError, TypeError, ValueError, IndexError) as err:
            raise ModelError(f"arm table {name!r} cannot be built: {err!r}") from None
    return ArmSource(
        name,
        str(spec.get("title", name)),
        spec,
        folder / f"{name}.xml",
        n,
        spec["model"].get("elbow_after_joint") is not None,
        key,
    )


def _from_mjcf(path: Path) -> ArmSource:
    """A user's MJCF arm, refused unless the loop can drive it as it stands."""
    try:
        model = mujoco.MjModel.from_xml_path(str(path))
    except ValueError as err:
        raise ModelError(f"arm MJCF {path}: MuJoCo cannot load it: {err}") from None
    where = f"arm MJCF {path.name}"
    if mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_SITE, "tool") < 0:
        raise ModelError(f"{where}: no site named 'tool' (the point both controllers act at)")
    kinds = set(model.jnt_type.tolist())
    if kinds != {int(mujoco.mjtJoint.mjJNT_HINGE)}:
        raise ModelError(
            f"{where}: only hinge joints are supported, found joint types "
            f"{sorted(mujoco.mjtJoint(k).name for k in kinds)}"
        )
    if model.njnt not in DOF:
        raise ModelError(f"{where}: {model.njnt} joints; an arm here has 6 or 7")
    limits = np.full(model.njnt, np.nan)
    for a in range(model.nu):
        name = mujoco.mj_id2name(model, mujoco.mjtObj.mjOBJ_ACTUATOR, a) or f"#{a}"
        servo = model.actuator_biastype[a] != mujoco.mjtBias.mjBIAS_NONE
        if (
            servo
            or model.actuator_gaintype[a] != mujoco.mjtGain.mjGAIN_FIXED
            or model.actuator_dyntype[a] != mujoco.mjtDyn.mjDYN_NONE
        ):
            raise ModelError(
                f"{where}: actuator {name!r} is a position or velocity servo (or has "
                "dynamics); the controllers command joint torques: use <motor>"
            )
        if model.actuator_trntype[a] != mujoco.mjtTrn.mjTRN_JOINT:
            raise ModelError(f"{where}: actuator {name!r} does not act on a joint")
        if model.actuator_gear[a, 0] != 1.0 or model.actuator_gainprm[a, 0] != 1.0:
            raise ModelError(
                f"{where}: actuator {name!r} has a gear or gain other than 1; the "
                "loop writes joint torques as the motors' controls"
            )
        limits[model.actuator_trnid[a, 0]] = motor_limit(model, a)
    for j in np.flatnonzero(~(limits > 0)):
        name = mujoco.mj_id2name(model, mujoco.mjtObj.mjOBJ_JOINT, int(j))
        raise ModelError(
            f"{where}: joint {name!r} has no torque limit (a <motor> with ctrlrange or forcerange)"
        )
    speeds = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_NUMERIC, "qd_max")
    if speeds < 0 or model.numeric_size[speeds] != model.njnt:
        raise ModelError(
            f'{where}: no joint speed limits: add <custom><numeric name="qd_max" '
            f'data="..."/></custom> with {model.njnt} numbers (rad/s)'
        )
    roots = np.flatnonzero(model.body_parentid == 0)[1:]  # body 0 is the world's own
    if roots.size != 1 or not mujoco.mj_id2name(model, mujoco.mjtObj.mjOBJ_BODY, int(roots[0])):
        raise ModelError(f"{where}: the arm must be one named body tree under the worldbody")
    key = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_KEY, "home")
    home = model.key_qpos[key] if key >= 0 else model.qpos0
    start, count = model.numeric_adr[speeds], model.numeric_size[speeds]
    scene_arm = dict(
        name=path.stem,
        title=f"{path.name} (the user's MJCF)",
        file=str(path),
        root=mujoco.mj_id2name(model, mujoco.mjtObj.mjOBJ_BODY, int(roots[0])),
        kind="stand",
        furniture=str(_stand()),
        height=STAND_HEIGHT,
        home=np.array(home, dtype=float),
        nu=model.nu,
        qd_max=model.numeric_data[start : start + count].copy(),
        numeric_in_file=True,
    )
    elbow = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_SITE, "elbow") >= 0
    return ArmSource(
        path.stem, scene_arm["title"], None, path, model.njnt, elbow, str(path), scene_arm
    )


def _stand() -> Path:
    """The plain stand an MJCF arm, which has no furniture of its own, is put on."""
    path = _cache("stand", str(STAND_HEIGHT)) / "stand.stl"
    if not path.exists():
        path.write_bytes(visuals.stl(visuals.pedestal(radius=0.15, height=STAND_HEIGHT)))
    return path


def _cache(kind: str, content: str) -> Path:
    folder = (
        Path(tempfile.gettempdir())
        / "teleop-stiffness"
        / (f"{kind}-" + hashlib.sha256(content.encode()).hexdigest()[:16])
    )
    folder.mkdir(parents=True, exist_ok=True)
    return folder


def pair(
    scene_path: str | Path | None,
    master: str | Path | ArmSource | None,
    slave: str | Path | ArmSource | None,
) -> tuple[tuple[ArmSource, ArmSource] | None, Path]:
    """What ``Teleoperator`` runs: the arms given (the default pair's where None) and their
    scene, or, for a scene of the user's (``scene_path``), no arms and that scene."""
    if scene_path is not None:
        if master is not None or slave is not None:
            raise ModelError("give a scene, or a master and a slave, not both")
        return None, Path(scene_path)
    sources = (
        resolve(DEFAULT_MASTER if master is None else master),
        resolve(DEFAULT_SLAVE if slave is None else slave),
    )
    return sources, scene(*sources)


def scene(
    master: str | Path | ArmSource = DEFAULT_MASTER, slave: str | Path | ArmSource = DEFAULT_SLAVE
) -> Path:
    """The MJCF path of the scene with this master and slave (names or paths)."""
    m, s = resolve(master), resolve(slave)
    if (m.key, s.key) == (DEFAULT_MASTER, DEFAULT_SLAVE):
        return assets.SCENE
    key = (m.key, s.key, m.path.stat().st_mtime_ns, s.path.stat().st_mtime_ns)
    if key not in _SCENES:
        _SCENES[key] = _write_scene(m, s)
    return _SCENES[key]


def _write_scene(master: ArmSource, slave: ArmSource) -> Path:
    arms = {}
    for role, arm in (("master", master), ("slave", slave)):
        if arm.spec is None:
            arms[role] = arm.mjcf
        else:
            arms[role] = build.scene_arm(
                arm.spec, file=str(arm.path), meshes=f"{arm.path.parent / 'meshes'}/"
            )
    text = build.build_scene(arms, meshdir=str(assets.DIR / "meshes"))
    path = _cache("scene", text) / "scene.xml"
    path.write_text(text)
    return path


def reach_scale(master: Arm, slave: Arm) -> float:
    """The mapping's default position scale: the ratio of the reaches (``arm_figures.reach``),
    rounded down to a half (to a tenth below 1), so that the slave's whole workspace is
    reached near the master's comfortable middle."""
    ratio = reach(slave) / reach(master)
    step = 0.5 if ratio >= 1.0 else 0.1
    return round(float(min(10.0, max(0.1, step * np.floor(ratio / step + 1e-9)))), 6)


def check_pair(plant: Plant, drive_passive: bool) -> None:
    """Refuse a pair the loop cannot run: a slave with a joint no motor drives, unless
    ``drive_passive`` drives it as an idealised actuator (the coupling cannot hold it
    otherwise; a passive joint is fine on the master, where the operator's hand moves
    it), and an arm whose tool is at a singularity at home (``arm_figures.check_not_singular``)."""
    slave = plant.slave
    check_not_singular(plant.master)
    check_not_singular(slave)
    passive = [
        name for name, driven in zip(slave.joint_names, slave.actuated, strict=True) if not driven
    ]
    if passive and not drive_passive:
        raise ModelError(
            f"the slave's joint(s) {passive} have no motor: a slave must drive "
            "every joint; pass actuate_wrist_roll=True to drive it as an "
            "idealised actuator, or make the arm the master"
        )
