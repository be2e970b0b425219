"""A ``Teleoperator``'s journal of commands, and its recordings (``teleop_core.record.recording``).

A mixin of ``Teleoperator`` (``teleop_core.loop.teleoperator``). From the moment a loop is made
it journals every command it runs (``owner.command``), encoded, with the number of ticks
run before it. ``start_recording()`` marks a tick; ``stop_recording()`` returns the
journal and how the loop was made, with that window: a replay makes the loop again, runs
the journal up to the window's start and the window after it, and so reproduces the run
exactly wherever the recording began. The journal costs a list append per command and
nothing per tick; it holds at most ``MAX_JOURNAL`` commands (then a recording can no
longer be made of this loop, and ``start_recording`` says so).
"""

from __future__ import annotations

import dataclasses
import json

import mujoco

from teleop_core.errors import ConfigError
from teleop_core.law.gains import Gains
from teleop_core.record import recording as rec
from teleop_core.record.replay import Replayer
from teleop_core.record.scene_file import scene_to_json
from teleop_core.version import __version__

__all__ = ["MAX_JOURNAL", "Recordings"]

MAX_JOURNAL = 2_000_000  # commands, some 250 MB: hours of a drag's 60 commands a second


class Recordings:
    """``Teleoperator``'s journal and recordings (a mixin)."""

    def _init_recording(self, options: dict) -> None:
        gains = options.get("gains")
        if isinstance(gains, Gains):
            options["gains"] = dataclasses.asdict(gains)
        self._made_with = {k: rec.encode(v) for k, v in options.items()}
        self._journal: list | None = []  # [tick, name, encoded args] of each command run
        self._ticks = 0  # ticks run since the loop was made
        self._recording_from: tuple | None = None  # (tick, scene JSON, period) at the start

    def _journal_command(self, name: str, args: tuple) -> None:
        journal = self._journal
        if journal is None:
            return
        journal.append([self._ticks, name, [rec.encode(a) for a in args]])
        if len(journal) > MAX_JOURNAL:
            self._journal = None

    @property
    def hand_home(self) -> tuple:
        """The hand's target at the master's home pose: (position m, wxyz), world."""
        return tuple(a.copy() for a in self._hand_home)

    @property
    def recording(self) -> float | None:
        """Seconds recorded so far, or None when not recording."""
        started = self._recording_from
        return None if started is None else (self._ticks - started[0]) * self._control_period

    def start_recording(self) -> None:
        """Start recording the session from this tick (see ``teleop_core.record.recording``)."""
        with self._lock:
            if self._arms is None:
                raise ConfigError(
                    "a loop made from a scene MJCF (scene=) cannot be recorded: "
                    "make it with master= and slave="
                )
            if self._journal is None:
                raise ConfigError(
                    f"this loop's journal is full (over {MAX_JOURNAL} commands "
                    "since it was made): make a new loop to record"
                )
            if self._recording_from is not None:
                raise ConfigError("already recording: stop_recording() first")
            self._recording_from = (self._ticks, scene_to_json(self), self._control_period)

    def stop_recording(self) -> rec.Recording:
        """Stop recording; returns the ``Recording`` from ``start_recording`` to now."""
        with self._lock:
            if self._recording_from is None:
                raise ConfigError("not recording: start_recording() first")
            start, scene, period = self._recording_from
            self._recording_from = None
            doc = {
                "format": rec.FORMAT,
                "version": rec.VERSION,
                "product": __version__,
                "mujoco": mujoco.__version__,
                "arms": {
                    role: {"name": arm.key, "sha256": rec.model_hash(arm.path)}
                    for role, arm in zip(("master", "slave"), self._arms)
                },
                "made_with": self._made_with,
                "scene": json.loads(scene),
                "hand_home": [a.tolist() for a in self._hand_home],
                "control_period": period,
                "start_tick": start,
                "end_tick": self._ticks,
                "end_q": {
                    "master": self._plant.master.q.tolist(),
                    "slave": self._plant.slave.q.tolist(),
                },
                "commands": self._journal,
            }
            return rec.Recording.parse(json.dumps(doc, separators=(",", ":")))

    @classmethod
    def replay(cls, recording: rec.Recording, **overrides):
        """The recorded run made again (``teleop_core.record.replay.Replayer``): with no overrides
        exactly, else the operator's own hand motion under other ``gains``, ``channel``,
        ``master``, ``slave``, ``orientation`` or ``redundancy``. Returns the loop at the
        recording's end."""
        replayer = Replayer(recording, **overrides)
        replayer.run_to(replayer.end)
        return replayer.tele
