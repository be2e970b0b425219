"""A recording run again (``Teleoperator.replay``), exactly or under other settings.

``Replayer(recording)`` makes the loop the recording was made with and, as it is stepped
(``run_to``), runs each recorded command at the tick it ran at: every joint angle comes
out as it was (the loop is deterministic; ``tests/test_recording.py``). The recorded
arms' models must be the ones hashed in the file.

With overrides it re-runs the operator's own hand motion under other settings
(counterfactual replay):

- ``gains`` (a dict of fields, or ``Gains``): set before the first tick; a recorded gain
  change keeps its other fields;
- ``channel`` (``set_channel``'s settings), ``orientation``, ``redundancy``: in force from
  the start, and the recorded changes of them left out;
- ``master``, ``slave`` (another arm pair): the pair's own derived gains, scale and
  limits, and the recorded hand targets expressed relative to the master's home pose
  (each target's offset and turn from the recorded master's home, applied to the new
  master's home). The recorded changes that name the old arms' numbers (gains, limits,
  scale and offset, the elbow's target) are left out, and so is a wall that does not
  fit the new slave's workspace.

What is left out, and a command the new settings refuse, is listed in ``left_out``.
"""

from __future__ import annotations

import dataclasses
import warnings
from typing import Any

import mujoco
import numpy as np

from teleop_core.arms import library as arms
from teleop_core.errors import ConfigError
from teleop_core.law.gains import Gains
from teleop_core.math import euler_parameters as ep
from teleop_core.record.format import RecordedRun, model_hash
from teleop_core.record.loop_factory import LOOP
from teleop_core.version import __version__

__all__ = ["OVERRIDES", "Replayer"]

OVERRIDES = ("gains", "channel", "master", "slave", "orientation", "redundancy")
ARM_NUMBERS = ("_put_gains", "_put_limits", "_put_mapping", "_put_elbow_target")


class Replayer:
    """A recording's loop, stepped on with its commands (the module docstring)."""

    def __init__(self, recording: RecordedRun, **overrides: Any):
        if not isinstance(recording, RecordedRun):
            raise ConfigError(f"replay takes a Recording, got {type(recording).__name__}")
        unknown = sorted(set(overrides) - set(OVERRIDES))
        if unknown:
            raise ConfigError(f"replay: unknown override(s) {unknown}; valid: {list(OVERRIDES)}")
        h = recording.header
        self.recording, self.start, self.end = recording, h["start_tick"], h["end_tick"]
        self.exact = not overrides
        self.left_out: list[str] = []
        _check_versions(h)
        options = dict(h["made_with"])
        self._other_arms = any(
            overrides.get(r) not in (None, options.get(r)) for r in ("master", "slave")
        )
        for role in ("master", "slave"):
            if overrides.get(role) in (None, options.get(role)):
                _check_model(role, h["arms"][role])
        gains = overrides.get("gains")
        if isinstance(gains, Gains):
            gains = dataclasses.asdict(gains)
        if gains is not None and not isinstance(gains, dict):
            raise ConfigError(f"replay: gains must be a dict of fields or a Gains, got {gains!r}")
        self._gains = gains or {}
        options["gains"] = Gains(**options["gains"]) if options.get("gains") else None
        if self._other_arms:
            options.update(gains=None, scale=None)
        for name in ("channel", "orientation", "redundancy", "master", "slave"):
            if overrides.get(name) is not None:
                options[name] = overrides[name]
        self._overridden = {n for n in ("channel", "orientation", "redundancy") if n in overrides}
        self.tele = LOOP.make(**options)
        if self._gains:
            self.tele.set_gains(**self._gains)
        self._home_from = _pose(h["hand_home"])
        self._home_to = _pose(self.tele.hand_home)
        self._commands, self._next = recording.commands, 0
        self._walls: dict[int, int] = {}  # a recorded wall's id: its id in this loop
        self._recorded_walls = 0

    @property
    def tick(self) -> int:
        """Ticks run since the loop was made."""
        return self.tele._ticks

    @property
    def seconds(self) -> float:
        """How far into the recorded window the replay is (s; 0 before it)."""
        h = self.recording.header
        return max(0.0, (self.tick - self.start) * h["control_period"])

    def tick_at(self, seconds: float) -> int:
        """The tick ``seconds`` into the recorded window (held to its end)."""
        period = self.recording.header["control_period"]
        return min(self.end, self.start + round(seconds / period))

    def deviation(self) -> float:
        """At the recording's end: the largest difference (rad) of a joint angle from the
        one recorded there (0.0 for an exact replay); NaN before the end, or for another
        pair."""
        if self.tick != self.end or self._other_arms:
            return float("nan")
        recorded = self.recording.header["end_q"]
        plant = self.tele.plant
        return float(
            max(
                np.max(np.abs(plant.master.q - np.asarray(recorded["master"]))),
                np.max(np.abs(plant.slave.q - np.asarray(recorded["slave"]))),
            )
        )

    def run_to(self, tick: int) -> None:
        """Step on to ``tick`` (ticks since the loop was made; not back), running each
        recorded command at the tick it ran at."""
        commands = self._commands
        while True:
            while self._next < len(commands) and commands[self._next][0] <= self.tick:
                self._run(*commands[self._next])
                self._next += 1
            if self.tick >= tick:
                return
            stop = commands[self._next][0] if self._next < len(commands) else tick
            self.tele.step(min(stop, tick) - self.tick)

    def _run(self, tick: int, name: str, args: tuple[Any, ...]) -> None:
        """One recorded command, as recorded or as the overrides make it."""
        rewritten = self._rewritten(name, args)
        if rewritten is None:
            return
        try:
            result = getattr(self.tele, name)(*rewritten)  # journaled by the new loop too
        except Exception as err:  # noqa: BLE001 - a command the loop refuses
            if self.exact:
                raise ConfigError(
                    f"recording: the command {name} at tick {tick} failed on "
                    f"replay ({err}): the recording does not fit this loop"
                ) from None
            self.left_out.append(f"tick {tick}: {name} refused ({err})")
            return
        else:
            if name == "_add":
                self._walls[self._recorded_walls] = result
        finally:
            if name == "_add":
                self._recorded_walls += 1

    def _rewritten(self, name: str, args: tuple[Any, ...]) -> tuple[Any, ...] | None:
        """The command's arguments under the overrides, or None to leave it out."""
        if self.exact:
            return args
        if name == "_put_gains":
            fields = {k: v for k, v in args[0].items() if k not in self._gains}
            return None if self._other_arms or not fields else (fields,)
        if name == "_put_channel" and "channel" in self._overridden:
            return None
        if name == "_put_mode":
            orientation = None if "orientation" in self._overridden else args[0]
            redundancy = None if "redundancy" in self._overridden else args[1]
            return None if orientation is None and redundancy is None else (orientation, redundancy)
        if name in ("_put_wall", "_put_removal"):
            wall_id = self._walls.get(args[0])
            return None if wall_id is None else (wall_id, *args[1:])
        if self._other_arms:
            if name in ARM_NUMBERS:
                self.left_out.append(f"{name}: the recorded arms' numbers")
                return None
            if name == "_put_hand_target":
                return self._moved(*args)
            if name == "_add":
                try:
                    self.tele.check_wall(args[0])
                except ValueError as err:
                    self.left_out.append(f"a {args[0].kind} wall: {err}")
                    return None
        return args

    def _moved(self, p: np.ndarray, q: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """A recorded hand target, relative to the recorded master's home, on the new one's."""
        (p0, q0), (p1, q1) = self._home_from, self._home_to
        turn = ep.multiply(q, ep.conjugate(q0))  # the recorded turn from home, world axes
        return p1 + (p - p0), ep.canonical(ep.multiply(turn, q1))


def _pose(entry: Any) -> tuple[np.ndarray, np.ndarray]:
    return np.asarray(entry[0], dtype=float), np.asarray(entry[1], dtype=float)


def _check_versions(h: dict[str, Any]) -> None:
    for what, recorded, here in (
        ("teleop-stiffness", h["product"], __version__),
        ("MuJoCo", h["mujoco"], mujoco.__version__),
    ):
        if recorded != here:
            warnings.warn(
                f"recording made with {what} {recorded}, replayed with {here}: its "
                "figures may differ in their last digits",
                stacklevel=3,
            )


def _check_model(role: str, arm: dict[str, Any]) -> None:
    try:
        source = arms.resolve(arm["name"])
    except ValueError as err:
        raise ConfigError(
            f"recording: the {role} {arm['name']!r} cannot be found here ({err})"
        ) from None
    here = model_hash(source.path)
    if here != arm["sha256"]:
        raise ConfigError(
            f"recording: the {role} {arm['name']!r} is not the model recorded "
            f"(sha256 {arm['sha256'][:12]}... recorded, {here[:12]}... here)"
        )
