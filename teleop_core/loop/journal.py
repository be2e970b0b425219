"""``Journal``: a ``Teleoperator``'s journal of commands, and its recordings
(``teleop_core.record.recording``).

From the moment a loop is made it journals every command it runs (``owner.command``
calls ``record``), encoded, with the number of ticks run before it. ``start`` marks a
tick; ``stop`` returns the journal and how the loop was made, with that window: a replay
makes the loop again, runs the journal up to the window's start and the window after it,
and so reproduces the run exactly wherever the recording began. The journal costs a list
append per command and nothing per tick; it holds at most ``MAX_JOURNAL`` commands (then
a recording can no longer be made of this loop, and ``start`` says so).

A part that owns the journal (``entries``), how the loop was made and the window being
recorded; it is given the pair (the arms it names and hashes, their joints at the end)
and the loop's data (the tick count, the period, the hand's home).
"""

from __future__ import annotations

import dataclasses
import json

import mujoco

from teleop_core.errors import ConfigError
from teleop_core.law.gains import Gains
from teleop_core.loop.data import LoopData
from teleop_core.loop.pair import Pair
from teleop_core.record import recording as rec
from teleop_core.version import __version__

__all__ = ["MAX_JOURNAL", "Journal"]

MAX_JOURNAL = 2_000_000  # commands, some 250 MB: hours of a drag's 60 commands a second


class Journal:
    """The journal of commands and the recording window (the module docstring)."""

    def __init__(self, pair: Pair, data: LoopData, options: dict) -> None:
        self._pair, self._data = pair, data
        gains = options.get("gains")
        if isinstance(gains, Gains):
            options["gains"] = dataclasses.asdict(gains)
        self._made_with = {k: rec.encode(v) for k, v in options.items()}
        self.entries: list | None = []  # [tick, name, encoded args] of each command run
        self._from: tuple | None = None  # (tick, scene JSON, period) at the start

    def record(self, name: str, args: tuple) -> None:
        """Journal the command ``name`` run with ``args`` at this tick."""
        entries = self.entries
        if entries is None:
            return
        entries.append([self._data.ticks, name, [rec.encode(a) for a in args]])
        if len(entries) > MAX_JOURNAL:
            self.entries = None

    @property
    def seconds(self) -> float | None:
        """Seconds recorded so far, or None when not recording."""
        started = self._from
        return (
            None if started is None else (self._data.ticks - started[0]) * self._data.control_period
        )

    def check_start(self) -> None:
        """Refuse to start a recording of this loop now, and say why."""
        if self._pair.sources is None:
            raise ConfigError(
                "a loop made from a scene MJCF (scene=) cannot be recorded: "
                "make it with master= and slave="
            )
        if self.entries is None:
            raise ConfigError(
                f"this loop's journal is full (over {MAX_JOURNAL} commands "
                "since it was made): make a new loop to record"
            )
        if self._from is not None:
            raise ConfigError("already recording: stop_recording() first")

    def start(self, scene: str) -> None:
        """Start recording from this tick; ``scene`` is the loop's scene file now."""
        self._from = (self._data.ticks, scene, self._data.control_period)

    def stop(self) -> rec.Recording:
        """Stop recording; returns the ``Recording`` from ``start`` to now."""
        if self._from is None:
            raise ConfigError("not recording: start_recording() first")
        start, scene, period = self._from
        self._from = None
        data, plant, sources = self._data, self._pair.plant, self._pair.sources
        assert sources is not None
        doc = {
            "format": rec.FORMAT,
            "version": rec.VERSION,
            "product": __version__,
            "mujoco": mujoco.__version__,
            "arms": {
                role: {"name": arm.key, "sha256": rec.model_hash(arm.path)}
                for role, arm in zip(("master", "slave"), sources)
            },
            "made_with": self._made_with,
            "scene": json.loads(scene),
            "hand_home": [a.tolist() for a in data.hand_home],
            "control_period": period,
            "start_tick": start,
            "end_tick": data.ticks,
            "end_q": {
                "master": plant.master.q.tolist(),
                "slave": plant.slave.q.tolist(),
            },
            "commands": self.entries,
        }
        return rec.Recording.parse(json.dumps(doc, separators=(",", ":")))
