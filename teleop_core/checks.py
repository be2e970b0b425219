"""The checks of a command's input that need no state: run on the caller's thread, before
anything is queued (``teleop_core.loop.owner``), by the commands of ``loop_commands``."""

from __future__ import annotations

import math
from collections.abc import Collection
from typing import Any

import numpy as np

from teleop_core.errors import ConfigError

__all__ = [
    "CONTROL_PERIOD_RANGE",
    "bounded_number",
    "choice",
    "finite_vector",
    "timing",
]

CONTROL_PERIOD_RANGE = (0.2e-3, 20e-3)  # s
MAX_PHYSICS_STEP = 0.5e-3  # s; the plant integrates at least this finely by default
MAX_SUBSTEPS = 200


def finite_vector(value: Any, name: str, size: int) -> np.ndarray:
    a = np.asarray(value, dtype=float) if not isinstance(value, str) else None
    if a is None or a.shape != (size,):
        raise ConfigError(f"{name} must be {size} numbers, got {value!r}")
    if not np.all(np.isfinite(a)):
        raise ConfigError(f"{name} must be finite, got {a.tolist()}")
    return a


def timing(control_period: object, substeps: object) -> tuple[float, int]:
    """A control period T (s) and the physics substeps per tick (None: the fewest that keep
    a substep within ``MAX_PHYSICS_STEP``), checked."""
    lo, hi = CONTROL_PERIOD_RANGE
    if isinstance(control_period, bool) or not isinstance(control_period, (int, float)):
        raise ConfigError(f"control_period must be a number of seconds, got {control_period!r}")
    if not math.isfinite(control_period) or not lo <= control_period <= hi:
        raise ConfigError(
            f"control_period must be in [{lo * 1e3:g}, {hi * 1e3:g}] ms, got {control_period!r} s"
        )
    if substeps is None:
        substeps = max(1, math.ceil(control_period / MAX_PHYSICS_STEP - 1e-9))
    if isinstance(substeps, bool) or not isinstance(substeps, (int, np.integer)):
        raise ConfigError(f"substeps must be an integer, got {substeps!r}")
    if not 1 <= substeps <= MAX_SUBSTEPS:
        raise ConfigError(f"substeps must be in [1, {MAX_SUBSTEPS}], got {substeps}")
    return float(control_period), int(substeps)


def choice(value: object, name: str, options: Collection[str]) -> str:
    if not isinstance(value, str) or value not in options:
        raise ConfigError(f"{name} must be one of {list(options)}, got {value!r}")
    return value


def bounded_number(value: object, name: str, high: float) -> float:
    if isinstance(value, bool) or not isinstance(value, (int, float, np.floating, np.integer)):
        raise ConfigError(f"{name} must be a number, got {value!r}")
    if not math.isfinite(value) or not 0.0 <= value <= high:
        raise ConfigError(f"{name} must be in [0, {high:g}], got {value!r}")
    return float(value)
