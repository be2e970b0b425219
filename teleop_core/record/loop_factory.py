"""The loop that recordings replay on and scene files build: registered by the loop layer.

A recording and a scene file are data, and this layer sits under the loop that writes
them (``teleop_core.loop``). Replaying a recording (``replay.Replayer``), exporting its
signals and building a loop from a scene file all make a ``Teleoperator``, which this
layer cannot import. So the loop's facade registers itself here where it is defined
(``@LOOP.register`` on ``teleop_core.loop.teleoperator.Teleoperator``), and this layer
makes the loop through ``LOOP.make``: the one place where a lower layer reaches the one
above, named, instead of an import inside a function.
"""

from __future__ import annotations

from typing import Any, TypeAlias, TypeVar

from teleop_core.errors import TeleopError

__all__ = ["LOOP", "Loop", "LoopFactory"]

T = TypeVar("T", bound=type)
# a ``teleop_core.loop.Teleoperator``, which this layer cannot import: typed as Any here
Loop: TypeAlias = Any


class LoopFactory:
    """The loop class that this layer makes (``register`` it once)."""

    def __init__(self) -> None:
        self._cls: type | None = None

    def register(self, cls: T) -> T:
        """Make ``cls`` the loop (a class decorator; returns ``cls``)."""
        self._cls = cls
        return cls

    @property
    def cls(self) -> type:
        if self._cls is None:
            raise TeleopError(
                "no loop is registered: import teleop_core (its loop layer registers Teleoperator)"
            )
        return self._cls

    def make(self, **options: Any) -> Loop:
        """A new loop, ``Teleoperator(**options)``."""
        return self.cls(**options)


LOOP = LoopFactory()
