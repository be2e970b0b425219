"""The checks of a command's input that need no state: run on the caller's thread, before
anything is queued (``teleop_core.owner``), by the commands of ``loop_commands``."""

from __future__ import annotations

import inspect
import math

import numpy as np

__all__ = ["CONTROL_PERIOD_RANGE", "ORIENTATIONS", "REDUNDANCIES", "channel_mapping", "channel_settings", "choice",
           "finite_vector", "timing"]  # fmt: skip

CONTROL_PERIOD_RANGE = (0.2e-3, 20e-3)  # s
MAX_PHYSICS_STEP = 0.5e-3  # s; the plant integrates at least this finely by default
MAX_SUBSTEPS = 200
ORIENTATIONS = ("euler_parameters", "euler_angles")
REDUNDANCIES = ("elbow", "elbow_in_reach", "null_space", "off")


def finite_vector(value, name: str, size: int) -> np.ndarray:
    a = np.asarray(value, dtype=float) if not isinstance(value, str) else None
    if a is None or a.shape != (size,):
        raise ValueError(f"{name} must be {size} numbers, got {value!r}")
    if not np.all(np.isfinite(a)):
        raise ValueError(f"{name} must be finite, got {a.tolist()}")
    return a


def timing(control_period, substeps) -> tuple[float, int]:
    """A control period T (s) and the physics substeps per tick (None: the fewest that keep
    a substep within ``MAX_PHYSICS_STEP``), checked."""
    lo, hi = CONTROL_PERIOD_RANGE
    if isinstance(control_period, bool) or not isinstance(control_period, (int, float)):
        raise ValueError(f"control_period must be a number of seconds, got {control_period!r}")
    if not math.isfinite(control_period) or not lo <= control_period <= hi:
        raise ValueError(
            f"control_period must be in [{lo * 1e3:g}, {hi * 1e3:g}] ms, got {control_period!r} s"
        )
    if substeps is None:
        substeps = max(1, math.ceil(control_period / MAX_PHYSICS_STEP - 1e-9))
    if isinstance(substeps, bool) or not isinstance(substeps, (int, np.integer)):
        raise ValueError(f"substeps must be an integer, got {substeps!r}")
    if not 1 <= substeps <= MAX_SUBSTEPS:
        raise ValueError(f"substeps must be in [1, {MAX_SUBSTEPS}], got {substeps}")
    return float(control_period), int(substeps)


def choice(value, name: str, options: tuple[str, ...]) -> str:
    if value not in options:
        raise ValueError(f"{name} must be one of {list(options)}, got {value!r}")
    return value


def _number(value, name: str, high: float) -> float:
    if isinstance(value, bool) or not isinstance(value, (int, float, np.floating, np.integer)):
        raise ValueError(f"{name} must be a number, got {value!r}")
    if not math.isfinite(value) or not 0.0 <= value <= high:
        raise ValueError(f"{name} must be in [0, {high:g}], got {value!r}")
    return float(value)


def channel_mapping(value) -> dict:
    """A channel's settings given as a mapping (the ``channel`` option of ``Teleoperator``,
    a scene file's ``"channel"``): None for the direct link, or a dict with keys among
    ``channel_settings``' arguments, checked by it."""
    if value is None:
        return channel_settings()
    names = tuple(inspect.signature(channel_settings).parameters)
    if not isinstance(value, dict) or set(value) - set(names):
        raise ValueError(f"channel must be a dict with keys among {list(names)}, got {value!r:.80}")
    return channel_settings(**value)


def channel_settings(delay=0.0, jitter=0.0, loss=0.0, scheme="none", seed=0, impedance=None,
                     drift_rate=2.0) -> dict:  # fmt: skip
    """A channel's settings (``teleop_core.channel``), checked: ``delay`` one way and
    ``jitter`` in s, ``loss`` a probability, ``scheme`` one of ``SCHEMES``, ``seed`` an
    integer >= 0, the wave ``impedance`` None (the coupling's dampers) or (b N s/m,
    b_rot N m s/rad), each in (0, 1e5], and ``drift_rate`` (1/s, 0 to 100)."""
    from teleop_core.channel import (
        DELAY_MAX,
        DRIFT_RATE_MAX,
        IMPEDANCE_MAX,
        JITTER_MAX,
        LOSS_MAX,
        SCHEMES,
    )

    if isinstance(seed, bool) or not isinstance(seed, (int, np.integer)) or not 0 <= seed < 2**62:
        raise ValueError(f"seed must be an integer in [0, 2**62), got {seed!r}")
    return {"delay": _number(delay, "delay (s)", DELAY_MAX),
            "jitter": _number(jitter, "jitter (s)", JITTER_MAX),
            "loss": _number(loss, "loss (probability)", LOSS_MAX),
            "scheme": choice(scheme, "scheme", SCHEMES), "seed": int(seed),
            "impedance": _impedance(impedance, IMPEDANCE_MAX),
            "drift_rate": _number(drift_rate, "drift_rate (1/s)", DRIFT_RATE_MAX)}  # fmt: skip


def _impedance(value, high: float) -> tuple[float, float] | None:
    if value is None:
        return None
    if isinstance(value, (str, bytes, dict)) or not hasattr(value, "__len__") or len(value) != 2:
        raise ValueError(f"impedance must be None or (b N s/m, b_rot N m s/rad), got {value!r:.80}")
    b = tuple(_number(v, "impedance", high) for v in value)
    if min(b) <= 0.0:
        raise ValueError(f"impedance must be positive, got {value!r:.80}")
    return b
