"""``Pair``: which two arms a ``Teleoperator`` runs, their plant, and what the pair derives.

The part of the loop that does not change once it is made (as Pinocchio's ``Model``):
the master and the slave (``teleop_core.arms.library``), their MuJoCo plant, the loop's
integers (``parameters.integers``: each arm's joints and sites), the redundancy
resolution the slave takes by default, and what the pair derives at home: its gains,
mapping scale and redundancy (``gains.for_arms``, ``arms.reach_scale``,
``law.modes.redundancy``). The plant's state moves on, of course; which plant it is does not.
A pair the loop cannot run is refused here, before anything else is made.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from teleop_core.arms import library as arms
from teleop_core.arms.plant import Plant
from teleop_core.kernel import parameters
from teleop_core.law import modes
from teleop_core.law.gains import for_arms

__all__ = ["Pair"]


class Pair:
    """The arms (None for a ``scene`` of the user's), their plant and the loop's integers;
    ``ValueError`` for a pair that cannot run."""

    def __init__(
        self,
        scene: str | Path | None,
        master: str | Path | None,
        slave: str | Path | None,
        redundancy: str | None,
        drive_passive: bool,
        max_walls: int,
    ) -> None:
        self.sources, scene = arms.pair(scene, master, slave)
        self.plant = Plant(scene, max_walls=max_walls)
        self.ints: np.ndarray = parameters.integers(self.plant)  # refuses arms it cannot lay out
        self.redundancy: str = modes.redundancy(
            self.plant.slave, redundancy, self.sources[1] if self.sources else None
        )
        arms.check_pair(self.plant, drive_passive)
        self.defaults: dict = {}

    def derive(self, scale: float | None) -> float:
        """What the pair derives, the arms at home (``defaults``); returns the scale in
        force (``scale``, or the pair's)."""
        master, slave = self.plant.master, self.plant.slave
        derived = arms.reach_scale(master, slave) if scale is None else scale
        self.defaults = {
            "gains": for_arms(master, slave, derived),
            "scale": derived,
            "redundancy": self.redundancy,
        }
        return derived

    @property
    def keys(self) -> tuple[str, str] | None:
        """The master's and the slave's names (the library's, or the files' paths); None
        for a loop made from a ``scene``."""
        return None if self.sources is None else (self.sources[0].key, self.sources[1].key)

    @property
    def titles(self) -> tuple[str, str]:
        """The master's and the slave's titles (their tables'), or their roles'."""
        if self.sources is None:
            return ("master", "slave")
        return (self.sources[0].title, self.sources[1].title)

    @property
    def labels(self) -> tuple[str, str]:
        """The master's and the slave's short names (``ArmSource.label``), or their roles'."""
        if self.sources is None:
            return ("master", "slave")
        return (self.sources[0].label, self.sources[1].label)
