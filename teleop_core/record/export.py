"""A recording's signals, tick by tick, as a table: CSV, or Parquet for pandas and polars.

``signals(recording, names=None, every=1, **overrides)`` replays the recording
(``teleop_core.record.replay``) and reads the loop's ``State`` every ``every`` ticks of the
recorded window; ``export(recording, path, ...)`` writes them, as CSV for a ``.csv`` path
and as Parquet for a ``.parquet`` one. Parquet is the field's analysis format: typed
columns that pandas (``read_parquet``), polars and DuckDB read directly, about half the
CSV's size; it needs ``pyarrow`` (``pip install "teleop-stiffness[export]"``).

The signals (``SIGNALS``), each one column or one per component (``q_master_0`` ...):

| signal | columns | unit |
|---|---|---|
| time | time | s (since the loop was made or reset) |
| q_master, q_slave | one per joint | rad |
| qd_master, qd_slave | one per joint | rad/s |
| torque_master, torque_slave | one per joint: what the motors apply, after the limits | N m |
| x_master, x_slave | _x _y _z: the tool's position, world | m |
| wxyz_master, wxyz_slave | _w _x _y _z: the tool's orientation, world | 1 |
| error | _x _y _z (m), _rx _ry _rz (the Euler parameters' vector part, 1): e, slave base | m, 1 |
| hand_wrench | _fx _fy _fz (N), _mx _my _mz (N m): the hand on the master | N, N m |
| reflected_wrench | as hand_wrench: the master on the operator's hand | N, N m |
| contact_force | _x _y _z: the walls' total force on the slave, world | N |
| contacts | how many slave-wall contacts | 1 |
| lyapunov | L, eq 22 | J |
| power_in | what moving the hand target put in over the last tick | W |
| energy_in | what the hand target and the commands put in since the start | J |
| limits | the safety limits acting, ``;``-separated (``safety.LIMIT_NAMES``) | |
| safe_stop | why the loop is safe-stopped, or empty | |
"""

from __future__ import annotations

import csv
from collections.abc import Callable, Iterable
from pathlib import Path
from typing import Any

import numpy as np

from teleop_core.errors import ConfigError
from teleop_core.record.format import RecordedRun
from teleop_core.record.replay import Replayer

__all__ = ["SIGNALS", "export", "read", "signals"]

_AXES, _QUAT = ("x", "y", "z"), ("w", "x", "y", "z")
_TWIST, _WRENCH = ("x", "y", "z", "rx", "ry", "rz"), ("fx", "fy", "fz", "mx", "my", "mz")
# signal: (component suffixes, or a count of joints' role, or None for a scalar; read)
_Parts = tuple[str, ...] | str | None
SIGNALS: dict[str, tuple[_Parts, Callable[[Any], Any]]] = {
    "time": (None, lambda s: s.time),
    "q_master": ("master", lambda s: s.master.q),
    "q_slave": ("slave", lambda s: s.slave.q),
    "qd_master": ("master", lambda s: s.master.qd),
    "qd_slave": ("slave", lambda s: s.slave.qd),
    "torque_master": ("master", lambda s: s.master.applied_torque),
    "torque_slave": ("slave", lambda s: s.slave.applied_torque),
    "x_master": (_AXES, lambda s: s.master.tool_position),
    "x_slave": (_AXES, lambda s: s.slave.tool_position),
    "wxyz_master": (_QUAT, lambda s: s.master.tool_wxyz),
    "wxyz_slave": (_QUAT, lambda s: s.slave.tool_wxyz),
    "error": (_TWIST, lambda s: s.error),
    "hand_wrench": (_WRENCH, lambda s: s.hand_wrench),
    "reflected_wrench": (_WRENCH, lambda s: s.reflected_wrench),
    "contact_force": (_AXES, lambda s: s.contact_force),
    "contacts": (None, lambda s: len(s.contacts)),
    "lyapunov": (None, lambda s: s.lyapunov),
    "power_in": (None, lambda s: s.power_in),
    "energy_in": (None, lambda s: s.energy_in),
    "limits": (None, lambda s: ";".join(s.limits_active)),
    "safe_stop": (None, lambda s: s.safe_stop or ""),
}


def _columns(name: str, parts: _Parts, n: dict[str, int]) -> list[str]:
    if parts is None:
        return [name]
    suffixes = range(n[parts]) if isinstance(parts, str) else parts
    return [f"{name}_{k}" for k in suffixes]


def signals(
    recording: RecordedRun, names: Iterable[str] | None = None, every: int = 1, **overrides: Any
) -> dict[str, np.ndarray]:
    """The recording's signals (``SIGNALS``'s names; default all) every ``every`` ticks of
    its window, replayed (with ``overrides`` as ``Teleoperator.replay`` takes them):
    column name -> array."""
    names = _checked(names, every)
    return read(Replayer(recording, **overrides), names, every)


def _checked(names: Iterable[str] | None, every: int) -> list[str]:
    names = list(SIGNALS) if names is None else list(names)
    unknown = [n for n in names if n not in SIGNALS]
    if unknown:
        raise ConfigError(f"unknown signal(s) {unknown}; valid: {list(SIGNALS)}")
    if isinstance(every, bool) or not isinstance(every, int) or every < 1:
        raise ConfigError(f"every must be a whole number of ticks >= 1, got {every!r}")
    return names


def read(
    replayer: Replayer, names: Iterable[str] | None = None, every: int = 1
) -> dict[str, np.ndarray]:
    """``signals`` of a replay not yet stepped into its window (``Replayer``)."""
    names = _checked(names, every)
    n = {"master": replayer.tele.plant.master.n, "slave": replayer.tele.plant.slave.n}
    rows: dict[str, list[Any]] = {name: [] for name in names}
    for tick in range(replayer.start, replayer.end + 1, every):
        replayer.run_to(tick)
        state = replayer.tele.state
        for name in names:
            rows[name].append(SIGNALS[name][1](state))
    table: dict[str, np.ndarray] = {}
    for name in names:
        columns = _columns(name, SIGNALS[name][0], n)
        values = rows[name]
        if SIGNALS[name][0] is None:
            table[name] = np.array(values)
        else:
            block = np.array(values, dtype=float).reshape(len(values), len(columns))
            table.update({c: block[:, i] for i, c in enumerate(columns)})
    return table


def export(
    recording: RecordedRun,
    path: str | Path,
    names: Iterable[str] | None = None,
    every: int = 1,
    **overrides: Any,
) -> Path:
    """Write the recording's signals (``signals``) to ``path``: ``.csv`` or ``.parquet``."""
    path = Path(path)
    if path.suffix not in (".csv", ".parquet"):
        raise ConfigError(f"export writes .csv or .parquet, got {path.name!r}")
    if path.suffix == ".parquet":
        try:
            import pyarrow as pa
            import pyarrow.parquet as pq
        except ImportError:
            raise ConfigError(
                'Parquet needs pyarrow: pip install "teleop-stiffness[export]"'
            ) from None
    table = signals(recording, names, every, **overrides)
    if path.suffix == ".parquet":
        pq.write_table(pa.table(table), path)
        return path
    with path.open("w", newline="") as f:
        writer = csv.writer(f)
        writer.writerow(table)
        for row in zip(*(column.tolist() for column in table.values())):
            writer.writerow(row)
    return path
