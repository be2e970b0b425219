"""A recorded session: how its loop was made, and every command with the tick it took
effect at.

The loop is deterministic, so that is all a run needs to be made again
(``teleop_core.record.replay``): a ``Teleoperator`` journals each command it runs from the
moment it is made (``teleop_core.loop.owner``), and ``stop_recording()`` returns the journal
with the tick the recording started at and the one it stopped at.

The file (``RecordedRun.save``) is one UTF-8 JSON document, ``FORMAT`` version
``VERSION``:

- ``format``, ``version``; ``product`` (teleop-stiffness's version) and ``mujoco``
  (MuJoCo's), which a replay warns about when they differ (the figures may then differ
  in their last digits);
- ``arms``: for the master and the slave, its ``name`` (the library's name or the
  file's path) and the ``sha256`` of the MJCF file its plant loads; a replay refuses an
  arm whose model is not that one;
- ``made_with``: the ``Teleoperator`` options it was made with;
- ``scene``: the session at the recording's start, as a scene file has it (to read);
- ``hand_home``: the hand's target at the master's home, [position, wxyz] (world);
- ``control_period``, ``start_tick``, ``end_tick``: the recorded window, in ticks since
  the loop was made; ``end_q``: both arms' joint angles at its end (rad), which a
  replay checks itself against (``Replayer.deviation``);
- ``commands``: ``[tick, name, args]`` each, ``name`` a command of the loop
  (``Teleoperator``'s ``_put_*`` methods, ``reset``, ``resume``), ``args`` its arguments
  encoded by ``encode`` (arrays as ``{"a": [...]}``, tuples ``{"t": [...]}``, dicts
  ``{"d": {...}}``, walls ``{"w": {...}}``), from the loop's making to ``end_tick``.

A file that does not fit (not UTF-8 or not JSON, over ``MAX_BYTES``, another format or
version, a field missing or of the wrong kind, an unknown command, a tick out of order,
a number that is not finite) is refused with a ``ValueError`` that names the mismatch.
"""

from __future__ import annotations

import dataclasses
import hashlib
import json
import math
from pathlib import Path
from typing import Any, NoReturn, TypeVar

import numpy as np

from teleop_core.errors import ConfigError
from teleop_core.law.walls import Wall

__all__ = [
    "FORMAT",
    "MAX_BYTES",
    "VERSION",
    "Command",
    "RecordedRun",
    "decode",
    "encode",
    "model_hash",
]

FORMAT = "teleop-recording"
VERSION = 1
MAX_BYTES = 256 * 2**20  # the largest file accepted: some 2 million commands
COMMANDS = (
    "_put_hand_target",
    "_put_gains",
    "_put_limits",
    "_put_stop",
    "resume",
    "_put_control_period",
    "_put_channel",
    "_put_mode",
    "_put_wall",
    "_put_removal",
    "_add",
    "_put_mapping",
    "_put_elbow_target",
    "_put_clutch",
    "reset",
)
OPTIONS = (
    "master",
    "slave",
    "control_period",
    "substeps",
    "scale",
    "actuate_wrist_roll",
    "orientation",
    "redundancy",
    "max_walls",
    "channel",
    "gains",
)
_WALL_ARRAYS = ("center", "size", "wxyz")
# a recorded command: the tick it took effect at, its name (``COMMANDS``), its arguments
Command = tuple[int, str, tuple[Any, ...]]
_K = TypeVar("_K", list[Any], dict[str, Any])
_R = TypeVar("_R", bound="RecordedRun")  # a class method's class (``Recording``'s too)


def encode(value: object) -> Any:
    """A command's argument as JSON (exactly: a float's JSON text reads back to it)."""
    if isinstance(value, np.ndarray):
        return {"a": value.tolist()}
    if isinstance(value, Wall):
        return {"w": {f.name: encode(getattr(value, f.name)) for f in dataclasses.fields(value)}}
    if isinstance(value, tuple):
        return {"t": [encode(v) for v in value]}
    if isinstance(value, list):
        return [encode(v) for v in value]
    if isinstance(value, dict):
        return {"d": {str(k): encode(v) for k, v in value.items()}}
    if isinstance(value, np.generic):
        return value.item()
    if value is None or isinstance(value, (bool, int, float, str)):
        return value
    raise TypeError(f"a command's argument of type {type(value).__name__} cannot be recorded")


def decode(value: Any) -> Any:
    """``encode``'s inverse; ValueError for what it cannot have written."""
    if isinstance(value, list):
        return [decode(v) for v in value]
    if isinstance(value, dict):
        if len(value) != 1:
            raise ConfigError(
                f"an encoded argument has one key (a, t, d or w), got {sorted(value)}"
            )
        ((tag, body),) = value.items()
        if tag == "a":
            return np.array(_finite(body), dtype=float)
        if tag == "t":
            return tuple(decode(v) for v in _kind(body, list, "a tuple's items"))
        if tag == "d":
            return {k: decode(v) for k, v in _kind(body, dict, "a dict's items").items()}
        if tag == "w":
            return _wall({k: decode(v) for k, v in _kind(body, dict, "a wall's fields").items()})
        raise ConfigError(f"unknown tag {tag!r} in an encoded argument")
    if isinstance(value, float) and not math.isfinite(value):
        raise ConfigError(f"a number is not finite: {value}")
    return value


def _kind(value: object, kind: type[_K], what: str) -> _K:
    if not isinstance(value, kind):
        raise ConfigError(f"{what} must be a JSON {'array' if kind is list else 'object'}")
    return value


def _finite(body: Any) -> Any:
    a = np.asarray(body, dtype=float)  # ValueError for what is not numbers
    if not np.all(np.isfinite(a)):
        raise ConfigError(f"an array holds a number that is not finite: {body}")
    return body


def _wall(fields: dict[str, Any]) -> Wall:
    """The wall as it was: made (and so checked) anew, then given its arrays exactly."""
    try:
        wall = Wall(**fields)
    except TypeError as err:
        raise ConfigError(f"a wall's fields: {err}") from None
    for name in _WALL_ARRAYS:
        if fields[name] is not None:
            a = np.array(fields[name], dtype=float)
            a.flags.writeable = False
            object.__setattr__(wall, name, a)
    return wall


def model_hash(path: str | Path) -> str:
    """The sha256 of the MJCF file an arm's plant loads."""
    return hashlib.sha256(Path(path).read_bytes()).hexdigest()


@dataclasses.dataclass(frozen=True)
class RecordedRun:
    """A recorded session as data (the module docstring; ``recording.Recording`` adds its
    export): ``header`` (every field but the
    commands) and ``commands``, a tuple of ``(tick, name, args)`` with ``args`` decoded."""

    header: dict[str, Any]
    commands: tuple[Command, ...]

    @property
    def seconds(self) -> float:
        """How long the recorded window is (s)."""
        h = self.header
        return (h["end_tick"] - h["start_tick"]) * h["control_period"]

    def to_json(self) -> str:
        commands = [[tick, name, [encode(a) for a in args]] for tick, name, args in self.commands]
        return json.dumps({**self.header, "commands": commands}, separators=(",", ":"))

    def save(self, path: str | Path) -> None:
        """Write the recording to ``path`` (the module docstring's format)."""
        Path(path).write_text(self.to_json(), encoding="utf-8")

    @classmethod
    def load(cls: type[_R], path: str | Path) -> _R:
        """Read a recording file; ValueError naming what does not fit."""
        path = Path(path)
        if path.stat().st_size > MAX_BYTES:
            raise ConfigError(
                f"recording: {path.stat().st_size} bytes, over the {MAX_BYTES} a recording may have"
            )
        return cls.parse(path.read_bytes())

    @classmethod
    def parse(cls: type[_R], data: bytes | str) -> _R:
        """A recording from its file's bytes; ValueError naming what does not fit."""
        if len(data) > MAX_BYTES:
            raise ConfigError(
                f"recording: {len(data)} bytes, over the {MAX_BYTES} a recording may have"
            )
        try:
            text = data.decode("utf-8") if isinstance(data, bytes) else data
        except UnicodeDecodeError as err:
            raise ConfigError(
                f"recording: not UTF-8 text ({err.reason} at byte {err.start})"
            ) from None
        try:
            doc = json.loads(text, parse_constant=_no_constant)
        except json.JSONDecodeError as err:
            raise ConfigError(
                f"recording: not JSON, or cut short ({err.msg} at line "
                f"{err.lineno} column {err.colno})"
            ) from None
        if not isinstance(doc, dict) or doc.get("format") != FORMAT:
            raise ConfigError(
                f"recording: not a {FORMAT} file (its 'format' is "
                f"{doc.get('format') if isinstance(doc, dict) else None!r})"
            )
        if doc.get("version") != VERSION:
            raise ConfigError(
                f"recording: version {doc.get('version')!r}, this product reads version {VERSION}"
            )
        return cls(_header(doc), _commands(doc))


def _no_constant(name: str) -> NoReturn:
    raise ConfigError(f"recording: {name} is not a number a recording may hold")


def _header(doc: dict[str, Any]) -> dict[str, Any]:
    fields = {
        "product": str,
        "mujoco": str,
        "arms": dict,
        "made_with": dict,
        "scene": dict,
        "hand_home": list,
        "control_period": float,
        "start_tick": int,
        "end_tick": int,
        "end_q": dict,
    }
    for name, kind in fields.items():
        value = doc.get(name)
        accepted = (int, float) if kind is float else kind  # a JSON number may read as an int
        if isinstance(value, bool) or not isinstance(value, accepted):
            raise ConfigError(
                f"recording: '{name}' missing or not a "
                f"{'number' if kind is float else kind.__name__}"
            )
    for role in ("master", "slave"):
        arm = doc["arms"].get(role)
        if not (
            isinstance(arm, dict)
            and isinstance(arm.get("name"), str)
            and isinstance(arm.get("sha256"), str)
        ):
            raise ConfigError(f"recording: arms.{role} must give the arm's name and sha256")
    unknown = sorted(set(doc["made_with"]) - set(OPTIONS))
    if unknown:
        raise ConfigError(f"recording: made_with has unknown option(s) {unknown}")
    if not 0 <= doc["start_tick"] <= doc["end_tick"]:
        raise ConfigError(
            f"recording: start_tick {doc['start_tick']} and end_tick "
            f"{doc['end_tick']} are not a window (0 <= start <= end)"
        )
    header = {name: doc[name] for name in ("format", "version", *fields)}
    header["made_with"] = {k: decode(v) for k, v in doc["made_with"].items()}
    return header


def _commands(doc: dict[str, Any]) -> tuple[Command, ...]:
    entries = doc.get("commands")
    if not isinstance(entries, list):
        raise ConfigError("recording: 'commands' missing or not a list")
    out: list[Command] = []
    last = 0
    for i, entry in enumerate(entries):
        where = f"recording: command {i}"
        if not (
            isinstance(entry, list)
            and len(entry) == 3
            and isinstance(entry[0], int)
            and not isinstance(entry[0], bool)
            and isinstance(entry[2], list)
        ):
            raise ConfigError(f"{where} must be [tick, name, [args]], got {str(entry)[:80]}")
        tick, name, args = entry
        if name not in COMMANDS:
            raise ConfigError(f"{where}: unknown command {str(name)[:40]!r}")
        if not last <= tick <= doc["end_tick"]:
            raise ConfigError(
                f"{where} ({name}): tick {tick} out of order (after {last}, "
                f"at most end_tick {doc['end_tick']})"
            )
        try:
            out.append((tick, name, tuple(decode(a) for a in args)))
        except ValueError as err:
            raise ConfigError(f"{where} ({name}, tick {tick}): {err}") from None
        last = tick
    return tuple(out)
