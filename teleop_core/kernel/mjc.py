"""MuJoCo's C functions, callable from compiled code.

``libmujoco`` (the one the ``mujoco`` package ships), its symbols linked by name; numba
calls these as plain C functions, with the models' and data's addresses (``MjModel._address``,
``MjData._address``) and arrays' addresses (``a.ctypes.data``) as 64-bit integers. A
compiled ``step(n)`` then runs a whole stretch of ticks, physics included, without
returning to Python (``teleop_core.kernel.run``).
"""

from __future__ import annotations

from collections.abc import Callable
from pathlib import Path
from typing import cast

import llvmlite.binding as llvm
import mujoco
from numba import types

__all__ = ["mj_jacSite", "mj_mulM", "mj_solveM", "mj_step", "mj_step1", "mj_step2"]

_found = sorted(Path(mujoco.__file__).parent.glob("libmujoco.so*")) or sorted(
    Path(mujoco.__file__).parent.glob("libmujoco*.dylib")
)
if not _found:
    raise ImportError(f"no libmujoco beside {mujoco.__file__}")
# Its symbols, for the compiled code to link against by name: so that numba can cache it
# (a ctypes pointer in compiled code cannot be cached).
llvm.load_library_permanently(str(_found[0]))
_address = types.int64  # a pointer, as the 64-bit integer numba passes
# how compiled code sees one: a C function of those integers that returns nothing (numba's
# stubs type an ExternalFunction's call as a type's)
CFunction = Callable[..., None]


def _function(name: str, arguments: int, last_int: bool = False) -> CFunction:
    last = types.int32 if last_int else _address
    return cast(
        CFunction,
        types.ExternalFunction(name, types.void(*([_address] * (arguments - 1) + [last]))),
    )


mj_step = _function("mj_step", 2)  # (m, d)
mj_step1 = _function("mj_step1", 2)  # (m, d)
mj_step2 = _function("mj_step2", 2)  # (m, d)
mj_jacSite = _function("mj_jacSite", 5, last_int=True)  # (m, d, jacp, jacr or 0, site)
mj_mulM = _function("mj_mulM", 4)  # (m, d, res (nv,), vec (nv,))
mj_solveM = _function("mj_solveM", 5, last_int=True)  # (m, d, x (n, nv), y (n, nv), n)
