"""Scene files: the arms, walls, gains, mapping, modes and channel of a session as JSON.

    {"format": "teleop-scene", "version": 1,
     "arms": {"master": "kraft", "slave": "cesarm"},      # library names or file paths
     "gains": {"K_ps": 2500, "alpha": 0.5, ...},         # any Gains fields
     "mapping": {"scale": 2.0},
     "modes": {"orientation": "euler_parameters", "redundancy": "elbow_in_reach"},
     "control_period": 0.001,                              # s
     "channel": {"delay": 0.05, "jitter": 0, "loss": 0, "scheme": "none", "seed": 0},
     "walls": [{"kind": "environment", "center": [x, y, z], "size": [a, b, c],
                "wxyz": [1, 0, 0, 0], "stiffness": 5000, "damping": 200},
               {"kind": "artificial", "plane": true, "center": [x, y, z],
                "normal": [0, 0, 1], "covers": "tool"}]}

Every section is optional. ``parse_scene`` checks the whole file first and raises
``ValueError`` naming the field; only a file that passes is applied, by
``apply_scene``, so a bad file changes nothing. Positions are metres in the world
frame, stiffness N/m, damping N s/m. The arms are fixed when a ``Teleoperator`` is made:
``build`` makes one from a file, arms and all; ``apply_scene`` refuses a file for other
arms than the session's; ``with_arms`` makes the session again with other arms.
"""

from __future__ import annotations

import json
import math
from pathlib import Path
from typing import Any, NamedTuple, NoReturn

from teleop_core.arms.library import DEFAULT_MASTER, DEFAULT_SLAVE, ArmSource, resolve
from teleop_core.channel.settings import channel_mapping
from teleop_core.checks import CONTROL_PERIOD_RANGE
from teleop_core.errors import ConfigError
from teleop_core.law.gains import Gains
from teleop_core.law.modes import ORIENTATIONS, REDUNDANCIES
from teleop_core.law.walls import Wall
from teleop_core.math.mapping import SCALE_RANGE
from teleop_core.record.loop_factory import LOOP, Loop

__all__ = [
    "MAX_BYTES",
    "Scene",
    "apply_scene",
    "build",
    "parse_scene",
    "scene_to_json",
    "with_arms",
]

FORMAT, VERSION = "teleop-scene", 1
MAX_BYTES = 1_000_000  # a scene file is a few kB; anything near this is not one
SECTIONS = {
    "format",
    "version",
    "arms",
    "gains",
    "mapping",
    "modes",
    "control_period",
    "channel",
    "walls",
}


class Scene(NamedTuple):
    gains: Gains | None
    scale: float | None
    orientation: str | None
    redundancy: str | None
    control_period: float | None
    walls: tuple[Wall, ...] | None
    channel: dict[str, Any] | None = None  # ``Teleoperator.set_channel``'s settings
    arms: tuple[str, str] | None = None  # the master's and the slave's ``ArmSource.key``


def _fail(field: str, problem: str) -> NoReturn:
    raise ConfigError(f"scene file: {field}: {problem}")


def _number(value: object, field: str) -> float:
    if isinstance(value, bool) or not isinstance(value, (int, float)) or not math.isfinite(value):
        _fail(field, f"must be a finite number, got {value!r}")
    return float(value)


def _wall(entry: object, i: int) -> Wall:
    field = f"walls[{i}]"
    if not isinstance(entry, dict):
        _fail(field, f"must be an object, got {type(entry).__name__}")
    known = {"kind", "center", "size", "wxyz", "stiffness", "damping", "covers", "plane", "normal"}
    unknown = sorted(set(entry) - known)
    if unknown:
        _fail(field, f"unknown key(s) {unknown}; valid: {sorted(known)}")
    options = {k: entry[k] for k in ("stiffness", "damping", "kind", "covers") if k in entry}
    # JSON, or None: the wall checks them
    center: Any = entry.get("center")
    normal: Any = entry.get("normal")
    try:
        if entry.get("plane", False):
            return Wall.plane(center, normal, **options)
        return Wall(center, entry.get("size"), entry.get("wxyz", (1, 0, 0, 0)), **options)
    except (ValueError, TypeError) as err:
        _fail(field, str(err))


def parse_scene(text: str | bytes, max_walls: int = 16) -> Scene:
    """Check a scene file completely; return what it sets, or raise ValueError."""
    if isinstance(text, bytes):
        if len(text) > MAX_BYTES:
            _fail("size", f"{len(text)} bytes is over the {MAX_BYTES}-byte limit")
        try:
            text = text.decode("utf-8")
        except UnicodeDecodeError:
            _fail("encoding", "must be UTF-8 text")
    if len(text) > MAX_BYTES:
        _fail("size", f"{len(text)} characters is over the {MAX_BYTES} limit")
    try:
        data = json.loads(text)
    except (json.JSONDecodeError, RecursionError) as err:
        _fail("JSON", f"not valid JSON ({err})")
    if not isinstance(data, dict):
        _fail("top level", f"must be an object, got {type(data).__name__}")
    unknown = sorted(set(data) - SECTIONS)
    if unknown:
        _fail("top level", f"unknown section(s) {unknown}; valid: {sorted(SECTIONS)}")
    if data.get("format", FORMAT) != FORMAT:
        _fail("format", f"must be {FORMAT!r}, got {data.get('format')!r}")
    if data.get("version", VERSION) != VERSION:
        _fail("version", f"must be {VERSION}, got {data.get('version')!r}")

    arms = None
    if "arms" in data:
        entry = data["arms"]
        if (
            not isinstance(entry, dict)
            or set(entry) - {"master", "slave"}
            or not all(isinstance(v, str) for v in entry.values())
        ):
            _fail("arms", 'must be an object like {"master": "kraft", "slave": "cesarm"}')
        keys = []
        for role, default in (("master", DEFAULT_MASTER), ("slave", DEFAULT_SLAVE)):
            try:
                keys.append(resolve(entry.get(role, default)).key)
            except ValueError as err:
                _fail(f"arms.{role}", str(err))
        arms = (keys[0], keys[1])

    gains = None
    if "gains" in data:
        if not isinstance(data["gains"], dict):
            _fail("gains", "must be an object of gain names and values")
        bad = sorted(set(data["gains"]) - set(Gains.field_names()))
        if bad:
            _fail("gains", f"unknown gain(s) {bad}; valid: {list(Gains.field_names())}")
        try:
            gains = Gains(**data["gains"])
        except (ValueError, TypeError) as err:
            _fail("gains", str(err))

    scale = None
    if "mapping" in data:
        mapping = data["mapping"]
        if not isinstance(mapping, dict) or set(mapping) - {"scale"}:
            _fail("mapping", 'must be an object like {"scale": 2.0}')
        if "scale" in mapping:
            scale = _number(mapping["scale"], "mapping.scale")
            if not SCALE_RANGE[0] <= scale <= SCALE_RANGE[1]:
                _fail("mapping.scale", f"must be in {list(SCALE_RANGE)}, got {scale}")

    orientation = redundancy = None
    if "modes" in data:
        modes = data["modes"]
        if not isinstance(modes, dict) or set(modes) - {"orientation", "redundancy"}:
            _fail("modes", 'must be an object with "orientation" and/or "redundancy"')
        orientation, redundancy = modes.get("orientation"), modes.get("redundancy")
        if orientation is not None and orientation not in ORIENTATIONS:
            _fail("modes.orientation", f"must be one of {list(ORIENTATIONS)}, got {orientation!r}")
        if redundancy is not None and redundancy not in REDUNDANCIES:
            _fail("modes.redundancy", f"must be one of {list(REDUNDANCIES)}, got {redundancy!r}")

    control_period = None
    if "control_period" in data:
        control_period = _number(data["control_period"], "control_period")
        lo, hi = CONTROL_PERIOD_RANGE
        if not lo <= control_period <= hi:
            _fail("control_period", f"must be in [{lo}, {hi}] s, got {control_period}")

    walls = None
    if "walls" in data:
        if not isinstance(data["walls"], list):
            _fail("walls", "must be a list of wall objects")
        if len(data["walls"]) > max_walls:
            _fail("walls", f"at most {max_walls} walls, got {len(data['walls'])}")
        walls = tuple(_wall(entry, i) for i, entry in enumerate(data["walls"]))
    channel = None
    if "channel" in data:
        if not isinstance(data["channel"], dict):
            _fail("channel", "must be an object of set_channel's settings")
        try:
            channel = channel_mapping(data["channel"])
        except ValueError as err:
            _fail("channel", str(err))
    return Scene(gains, scale, orientation, redundancy, control_period, walls, channel, arms)


def apply_scene(tele: Loop, scene: Scene) -> None:
    """Apply a parsed scene to a ``Teleoperator``, all or nothing: walls replaced, everything
    else set.

    What only the loop can check (each wall inside the slave's working volume, their
    number) is checked before anything changes; then the whole scene is applied between
    two ticks (``tele.batch()``), and should a command still fail half-way, the scene as
    it was is put back before the error is raised.
    """
    if scene.arms is not None and tuple(scene.arms) != tele.arms:
        running = "its own scene's" if tele.arms is None else " and ".join(tele.arms)
        _fail(
            "arms",
            f"the file is for the master {scene.arms[0]} and the slave "
            f"{scene.arms[1]}, the session runs {running}: start from the file "
            "(teleop-demo --scene, scene_file.build) or switch the arms first",
        )
    if scene.walls is not None:
        if len(scene.walls) > tele.plant.max_walls:
            _fail("walls", f"at most {tele.plant.max_walls} walls, got {len(scene.walls)}")
        for i, wall in enumerate(scene.walls):
            try:
                tele.check_wall(wall)
            except ValueError as err:
                _fail(f"walls[{i}]", str(err))
    with tele.batch():
        before = parse_scene(scene_to_json(tele), tele.plant.max_walls)
        try:
            _set_scene(tele, scene)
        except Exception:
            _set_scene(tele, before)
            raise


def _set_scene(tele: Loop, scene: Scene) -> None:
    if scene.control_period is not None:
        tele.set_control_period(scene.control_period)
    if scene.gains is not None:
        tele.set_gains(**{name: getattr(scene.gains, name) for name in Gains.field_names()})
    if scene.scale is not None:
        tele.set_mapping(scale=scene.scale)
    if scene.orientation or scene.redundancy:
        tele.set_mode(orientation=scene.orientation, redundancy=scene.redundancy)
    if scene.channel is not None:
        tele.set_channel(**scene.channel)
    if scene.walls is not None:
        for wall_id in list(tele.walls):
            tele.remove_wall(wall_id)
        for w in scene.walls:
            _add_wall(tele, w)


def _add_wall(tele: Loop, w: Wall) -> int:
    if w.is_plane:
        return tele.add_plane(
            w.center,
            w.normal,
            stiffness=w.stiffness,
            damping=w.damping,
            kind=w.kind,
            covers=w.covers,
        )
    return tele.add_wall(w.center, w.size, w.wxyz, w.stiffness, w.damping, w.kind, w.covers)


def build(scene: Scene, **options: Any) -> Loop:
    """A ``Teleoperator`` made for a scene file: its arms (the default pair if it names
    none) and control period, then the rest applied. ``options`` go to ``Teleoperator``."""
    master, slave = scene.arms or (DEFAULT_MASTER, DEFAULT_SLAVE)
    options = {"master": master, "slave": slave, **options}
    if scene.control_period is not None:
        options["control_period"] = scene.control_period
    tele = LOOP.make(**options)
    apply_scene(tele, scene)
    return tele


def with_arms(
    tele: Loop, master: str | Path | ArmSource, slave: str | Path | ArmSource
) -> tuple[Loop, list[str]]:
    """The session again with other arms: a new ``Teleoperator`` with the master and the
    slave given, the old one's control period, orientation mode, channel and walls, and the
    gains, mapping and redundancy the new pair derives. Returns it and, for each wall that
    does not fit the new slave's workspace, why it was left out."""
    new = LOOP.make(
        master=master,
        slave=slave,
        control_period=tele.control_period,
        orientation=tele.orientation,
        channel=tele.channel,
        max_walls=tele.plant.max_walls,
    )
    left_out = []
    for i, wall in enumerate(tele.walls.values()):
        try:
            new.check_wall(wall)
            _add_wall(new, wall)
        except ValueError as err:
            left_out.append(f"wall {i + 1} ({wall.kind}): {err}")
    return new, left_out


def scene_to_json(tele: Loop) -> str:
    """The session's arms, walls, gains, mapping scale, modes, control period and channel
    as JSON."""
    g = tele.gains
    walls = []
    for w in tele.walls.values():
        entry = {
            "kind": w.kind,
            "center": w.center.tolist(),
            "stiffness": w.stiffness,
            "damping": w.damping,
            "covers": w.covers,
        }
        if w.is_plane:
            entry.update(plane=True, normal=w.normal.tolist())
        else:
            entry.update(size=w.size.tolist(), wxyz=w.wxyz.tolist())
        walls.append(entry)
    data = {
        "format": FORMAT,
        "version": VERSION,
        "gains": {name: getattr(g, name) for name in Gains.field_names()},
        "mapping": {"scale": tele.mapping.scale},
        "modes": {"orientation": tele.orientation, "redundancy": tele.redundancy},
        "control_period": tele.control_period,
        "channel": tele.channel,
        "walls": walls,
    }
    data["gains"]["K_pselb"] = list(g.K_pselb)
    if tele.arms is not None:  # a loop made from its own scene has no arms to name
        data["arms"] = {"master": tele.arms[0], "slave": tele.arms[1]}
    return json.dumps(data, indent=2)
