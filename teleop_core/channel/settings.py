"""A channel's settings, checked: what ``Teleoperator(channel=...)``, ``set_channel`` and a
scene file's ``"channel"`` take (``channel_settings``, ``channel_mapping``)."""

from __future__ import annotations

import inspect
from collections.abc import Sequence
from typing import Any

import numpy as np

from teleop_core.channel.link import (
    DELAY_MAX,
    DRIFT_RATE_MAX,
    IMPEDANCE_MAX,
    JITTER_MAX,
    LOSS_MAX,
)
from teleop_core.channel.schemes import SCHEMES
from teleop_core.checks import bounded_number
from teleop_core.errors import ConfigError

__all__ = ["channel_mapping", "channel_settings"]


def channel_mapping(value: object) -> dict[str, Any]:
    """A channel's settings given as a mapping (the ``channel`` option of ``Teleoperator``,
    a scene file's ``"channel"``): None for the direct link, or a dict with keys among
    ``channel_settings``' arguments, checked by it."""
    if value is None:
        return channel_settings()
    names = tuple(inspect.signature(channel_settings).parameters)
    if not isinstance(value, dict) or set(value) - set(names):
        raise ConfigError(
            f"channel must be a dict with keys among {list(names)}, got {value!r:.80}"
        )
    return channel_settings(**value)


def channel_settings(
    delay: float = 0.0,
    jitter: float = 0.0,
    loss: float = 0.0,
    scheme: str = SCHEMES.default,
    seed: int = 0,
    impedance: Sequence[float] | None = None,
    drift_rate: float = 2.0,
) -> dict[str, Any]:
    """A channel's settings (``teleop_core.channel.link``), checked: ``delay`` one way and
    ``jitter`` in s, ``loss`` a probability, ``scheme`` a name of ``schemes.SCHEMES``, ``seed`` an
    integer >= 0, the wave ``impedance`` None (the coupling's dampers) or (b N s/m,
    b_rot N m s/rad), each in (0, 1e5], and ``drift_rate`` (1/s, 0 to 100)."""
    if isinstance(seed, bool) or not isinstance(seed, (int, np.integer)) or not 0 <= seed < 2**62:
        raise ConfigError(f"seed must be an integer in [0, 2**62), got {seed!r}")
    return {
        "delay": bounded_number(delay, "delay (s)", DELAY_MAX),
        "jitter": bounded_number(jitter, "jitter (s)", JITTER_MAX),
        "loss": bounded_number(loss, "loss (probability)", LOSS_MAX),
        "scheme": SCHEMES.check(scheme),
        "seed": int(seed),
        "impedance": _impedance(impedance, IMPEDANCE_MAX),
        "drift_rate": bounded_number(drift_rate, "drift_rate (1/s)", DRIFT_RATE_MAX),
    }


def _impedance(value: Any, high: float) -> tuple[float, float] | None:
    if value is None:
        return None
    if isinstance(value, (str, bytes, dict)) or not hasattr(value, "__len__") or len(value) != 2:
        raise ConfigError(
            f"impedance must be None or (b N s/m, b_rot N m s/rad), got {value!r:.80}"
        )
    b_pos, b_rot = (bounded_number(v, "impedance", high) for v in value)
    b = (b_pos, b_rot)
    if min(b) <= 0.0:
        raise ConfigError(f"impedance must be positive, got {value!r:.80}")
    return b
