"""A recorded session, and its signals as a table: ``Recording``.

A ``Recording`` is the recorded run (``format.RecordedRun``: how its loop was made, and
every command with the tick it took effect at; its file format is described there) with
``export``, which replays it and writes its signals (``teleop_core.record.export``). The
loop returns one from ``Teleoperator.stop_recording()``; ``Recording.load(path)`` reads a
file.
"""

from __future__ import annotations

from collections.abc import Iterable
from pathlib import Path
from typing import Any

from teleop_core.record.export import export
from teleop_core.record.format import (
    FORMAT,
    MAX_BYTES,
    VERSION,
    RecordedRun,
    decode,
    encode,
    model_hash,
)

__all__ = ["FORMAT", "MAX_BYTES", "VERSION", "Recording", "decode", "encode", "model_hash"]


class Recording(RecordedRun):
    """A recorded session (``format.RecordedRun``) that can export its signals."""

    def export(
        self,
        path: str | Path,
        signals: Iterable[str] | None = None,
        every: int = 1,
        **overrides: Any,
    ) -> Path:
        """Replay and write the signals tick by tick, CSV or Parquet
        (``teleop_core.record.export``)."""
        return export(self, path, signals, every, **overrides)
