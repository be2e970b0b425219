"""What the app keeps of its controls itself, so that no client can corrupt it.

A viser control's value is whatever a client last sent (viser 1.1.1 checks neither
type nor range; ``app.guard`` refuses the worst of it). So the app never reads a
control's value back later: each callback checks the value it was sent (``number``,
``choice``, ``flag``) against the app's own ranges (``GAIN_SLIDERS``, ``VIEW_RANGES``),
stores or commands it, and then writes the value in force back into the control
(``show``), so that every client sees the truth. The view settings the render loop
uses live in ``ViewState``, here (one per tab), not in viser's handles.
"""

from __future__ import annotations

import contextlib
import math
import threading
from collections.abc import Collection, Iterable, Iterator
from dataclasses import dataclass
from numbers import Real
from typing import Any

import numpy as np

from app import viser_private as vp
from teleop_core.errors import ConfigError
from teleop_core.math import euler_parameters as ep

# gain name -> (label, min, max, step): the Gains folder's sliders
GAIN_SLIDERS = {
    "K_ps": ("K_ps (N/m)", 100.0, 20000.0, 100.0),
    "K_vs": ("K_vs (N s/m)", 0.0, 300.0, 5.0),
    "K_ps_rot": ("K_ps rot (N m)", 1.0, 1000.0, 1.0),
    "K_vs_rot": ("K_vs rot (N m s)", 0.0, 30.0, 0.5),
    "alpha": ("alpha (force scale)", 0.1, 4.0, 0.05),
    "K_phand": ("Hand K (N/m)", 50.0, 3000.0, 10.0),
    "K_vhand": ("Hand B (N s/m)", 0.0, 200.0, 1.0),
    "K_phand_rot": ("Hand K rot (N m)", 0.0, 500.0, 1.0),
    "K_vhand_rot": ("Hand B rot (N m s)", 0.0, 5.0, 0.05),
    "K_pselb": ("Elbow height K (N/m)", 0.0, 3000.0, 10.0),
    "k_damp": ("k_damp (N m s/rad)", 0.0, 20.0, 0.1),
}


def gain_slider(name: str, value: float) -> tuple[str, float, float, float]:
    """A gain's slider (label, min, max, step): ``GAIN_SLIDERS``', or, for a pair whose
    derived gain lies outside it, a range of two decades from the gain's own decade."""
    label, lo, hi, step = GAIN_SLIDERS[name]
    if lo <= value <= hi and (value == 0.0 or value >= step):
        return label, lo, hi, step
    decade = 10.0 ** math.floor(math.log10(value))
    return label, decade, 100.0 * decade, decade / 10.0


# the other numeric controls: name -> (min, max)
RANGES = {
    "arrow_mm_per_N": (1.0, 50.0),
    "reflected_force": (1.0, 100.0),
    "control_period_ms": (0.2, 20.0),
    "scale": (0.1, 10.0),  # the mapping's own range
    "wall_size": (0.001, 20.0),
    "stiffness": (1.0, 1e6),
    "damping": (0.0, 1e5),
}


def number(value: Any, name: str, lo: float | None = None, hi: float | None = None) -> float:
    """``value`` as a float if it is a finite real in [lo, hi]; else a ValueError naming ``name``."""
    lo, hi = (lo, hi) if lo is not None or hi is not None else RANGES.get(name, (None, None))
    if isinstance(value, bool) or not isinstance(value, Real) or not math.isfinite(value):
        raise ConfigError(f"{name} must be a finite number, got {value!r:.40}")
    x = float(value)
    if (lo is not None and x < lo) or (hi is not None and x > hi):
        raise ConfigError(f"{name} must be in [{lo:g}, {hi:g}], got {x:g}")
    return x


def numbers(value: Any, name: str, size: int) -> tuple[float, ...]:
    """A vector of ``size`` finite reals in ``RANGES[name]``."""
    if not isinstance(value, (list, tuple)) or len(value) != size:
        raise ConfigError(f"{name} must be {size} numbers, got {value!r:.40}")
    return tuple(number(v, name) for v in value)


def unit_wxyz(value: Any) -> np.ndarray:
    """Four finite numbers as unit Euler parameters (wxyz, ``e4 >= 0``), normalised without
    overflow by the core (``euler_parameters.canonical``: 1e200 and 1e-300 are fine); a
    ValueError if all are zero."""
    return ep.canonical(numbers(tuple(value), "wxyz", 4))


def choice(value: Any, name: str, options: Collection[str]) -> str:
    if not isinstance(value, str) or value not in options:
        raise ConfigError(f"{name} must be one of {list(options)}, got {value!r:.40}")
    return value


def flag(value: Any, name: str) -> bool:
    if not isinstance(value, bool):
        raise ConfigError(f"{name} must be true or false, got {value!r:.40}")
    return value


@dataclass
class ViewState:
    """One browser tab's view settings (``app.tab_view``): each tab has its own."""

    arrow_mm_per_N: float = 10.0
    show_outline: bool = False


_quiet = threading.local()


@contextlib.contextmanager
def writing_back() -> Iterator[None]:
    """While the app writes values into its controls: their callbacks (which viser runs
    at once, on this thread) must do nothing."""
    _quiet.active = True
    try:
        yield
    finally:
        _quiet.active = False


def writing() -> bool:
    """Whether this thread is writing values back (a callback should return)."""
    return getattr(_quiet, "active", False)


def show_in_force(pairs: Iterable[tuple[Any, Any]], only: Any = None) -> None:
    """``show`` each (control, value in force) of ``pairs``; with ``only``, that control alone.

    A callback writes back only its own control: one that wrote back all of them could
    overwrite a value another control has just been sent, before that control's own
    callback (on another of viser's threads) has read it."""
    for handle, value in pairs:
        if only is None or vp.uuid(handle) == vp.uuid(only):
            show(handle, value)


def show(handle: Any, value: Any) -> None:
    """Write the value in force into a control (viser sends it only if it differs)."""
    with writing_back():
        if type(vp.stored_value(handle)) is type(value):
            handle.value = value
        else:  # a client left a value of another type (viser's setter would cast to it)
            vp.force_value(handle, value)


__all__ = [
    "GAIN_SLIDERS",
    "RANGES",
    "gain_slider",
    "ViewState",
    "choice",
    "flag",
    "number",
    "numbers",
    "show",
    "show_in_force",
    "unit_wxyz",
    "writing",
    "writing_back",
]
