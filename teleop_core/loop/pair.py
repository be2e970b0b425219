"""``Teleoperator``'s arms: which two it runs, their plant, and what the pair derives.

A mixin of ``Teleoperator``, as ``SettingCommands`` is: ``_open_arms`` resolves the
master and the slave (``teleop_core.arms.library``), makes their plant and refuses a pair the
loop cannot run; ``_derive_defaults`` makes the pair's gains, mapping scale and
redundancy (``gains.for_arms``, ``arms.reach_scale``, ``law.modes.redundancy``). The
properties say which arms these are and what was derived.
"""

from __future__ import annotations

from teleop_core.arms import library as arms
from teleop_core.arms.plant import Plant
from teleop_core.kernel import parameters
from teleop_core.law import modes
from teleop_core.law.gains import for_arms

__all__ = ["PairOfArms"]


class PairOfArms:
    def _open_arms(
        self, scene, master, slave, redundancy, drive_passive: bool, max_walls: int
    ) -> None:
        """The arms (None for a ``scene`` of the user's), their plant, the loop's integers
        and the redundancy resolution in force; ValueError for a pair that cannot run."""
        self._arms, scene = arms.pair(scene, master, slave)
        self._plant = Plant(scene, max_walls=max_walls)
        self._ints = parameters.integers(self._plant)  # refuses arms the layout is not built for
        self._redundancy = modes.redundancy(
            self._plant.slave, redundancy, self._arms[1] if self._arms else None
        )
        arms.check_pair(self._plant, drive_passive)

    def _derive_defaults(self, scale: float | None) -> float:
        """What the pair derives, the arms at home; returns the scale in force (``scale``,
        or the pair's)."""
        master, slave = self._plant.master, self._plant.slave
        derived = arms.reach_scale(master, slave) if scale is None else scale
        self._defaults = {
            "gains": for_arms(master, slave, derived),
            "scale": derived,
            "redundancy": self._redundancy,
        }
        return derived

    @property
    def arms(self) -> tuple[str, str] | None:
        """The master's and the slave's names (the library's, or the files' paths); None
        for a loop made from a ``scene``."""
        return None if self._arms is None else (self._arms[0].key, self._arms[1].key)

    @property
    def arm_titles(self) -> tuple[str, str]:
        """The master's and the slave's titles (their tables'), or their roles'."""
        return ("master", "slave") if self._arms is None else tuple(a.title for a in self._arms)

    @property
    def arm_labels(self) -> tuple[str, str]:
        """The master's and the slave's short names (``ArmSource.label``), or their roles'."""
        return ("master", "slave") if self._arms is None else tuple(a.label for a in self._arms)

    @property
    def defaults(self) -> dict:
        """What the pair derives (``gains``, ``scale``, ``redundancy``): what was in force at
        the start unless given, and what the app's Reset and presets start from."""
        return dict(self._defaults)
