"""What the compiled tick is built from: numba's ``njit``, and arithmetic on small arrays.

Each equation of the loop is written once, in its own readable module, and compiled
from there with ``jit`` (numba's ``njit``, cached on disk); ``teleop_core.kernel.tick``
composes them into one call per control period. numba's ``@`` and ``np.linalg`` need
SciPy's BLAS and LAPACK; for the 3- to 7-element arrays of a tick these loops are
quicker than a library call, and keep SciPy out of the dependencies. Called from
Python they run compiled as well, so a test calls the very code the loop runs.

A function whose results are arrays takes ``out=None``, as NumPy's do: given (the
tick hands it its slots of the tick's output, ``layout.O_*``), it writes them there
and makes no new array; numba compiles the ``out is None`` branch away. Each new array
is a malloc and a free, some 30 ns; so given, the default tick makes 15 new arrays, not 48.
"""

from __future__ import annotations

import os
from collections.abc import Callable, Iterable
from pathlib import Path
from typing import Any, Protocol, TypeVar, cast, overload

import numba
import numpy as np
from numba import njit, types
from numba.core import cgutils
from numba.core.dispatcher import Dispatcher
from numba.core.typing.templates import Signature
from numba.extending import intrinsic

__all__ = ["borrowed", "drop_stale_caches", "entry_point", "jit", "mm", "mtv", "mv", "solve"]

FINGERPRINT = "numba-sources.txt"  # in the package's __pycache__: the sources cached from


def drop_stale_caches(package: Path = Path(__file__).parent) -> bool:
    """Drop numba's cached code of ``package`` (every subpackage's) if any of its sources
    changed since it was cached; returns whether it did.

    numba keys a function's cache on its own file only: ``kernel.tick.evaluate``, cached,
    would go on running the ``law.contact.environment`` it was compiled with after
    contact.py is edited. So every source's path, size and time are written beside the
    cache, and when they differ every cached function of the package, in every
    subpackage's ``__pycache__``, is compiled afresh. A cache elsewhere
    (``NUMBA_CACHE_DIR``), or one that cannot be written, is left alone.
    """
    if os.environ.get("NUMBA_CACHE_DIR"):
        return False
    sources = sorted(
        p for p in package.rglob("*.py") if "assets" not in p.relative_to(package).parts
    )
    stamp = "\n".join(
        f"{p.relative_to(package)} {p.stat().st_size} {p.stat().st_mtime_ns}" for p in sources
    )
    marker = package / "__pycache__" / FINGERPRINT
    try:
        marker.parent.mkdir(exist_ok=True)
        if marker.is_file() and marker.read_text() == stamp:
            return False
        stale = [
            f
            for folder in {p.parent / "__pycache__" for p in sources}
            if folder.is_dir()
            for f in folder.iterdir()
            if f.suffix in (".nbi", ".nbc")
        ]
        for f in stale:
            f.unlink(missing_ok=True)
        marker.write_text(stamp)
    except OSError:  # a read-only install: numba caches elsewhere, or not at all
        return False
    return bool(stale)


drop_stale_caches()


_F = TypeVar("_F", bound=Callable[..., Any])
_T = TypeVar("_T")


@overload
def jit(function: _F, *, inline: bool = False) -> Dispatcher[_F]: ...
@overload
def jit(function: None = None, *, inline: bool = False) -> Callable[[_F], Dispatcher[_F]]: ...
def jit(
    function: _F | None = None, *, inline: bool = False
) -> Dispatcher[_F] | Callable[[_F], Dispatcher[_F]]:
    """Compile ``function`` with numba (no Python objects, cached beside the source).
    ``@jit(inline=True)``: numba also inlines its body into each compiled caller, which then
    hands it none of its arguments (``tick.evaluate``, handed some fifty arrays, went from
    3.8 to 3.5 us a tick inlined into a loop)."""
    if function is None:
        return lambda f: njit(cache=True, inline="always" if inline else "never")(f)
    return njit(cache=True)(function)


def entry_point(dispatcher: Callable[..., Any], *args: Any) -> Callable[..., Any]:
    """``dispatcher``'s compiled code for arguments of these ``args``' types (compiled, or
    loaded from the cache, now if need be), to call with no type dispatch: numba types a
    ``StructRef`` argument in Python on every call (0.5 us of a ``run.run`` call's 1.4).
    The caller must then pass arguments of exactly these types: nothing checks them. Any
    other callable (a test's wrapper of it) is returned as it is."""
    if not isinstance(dispatcher, numba.core.registry.CPUDispatcher):
        return dispatcher
    return dispatcher.compile(tuple(numba.typeof(a) for a in args))


class _Borrowing(Protocol):
    def __call__(self, value: _T, /) -> _T: ...


@intrinsic
def _borrowed(typingctx: Any, value: types.Type) -> tuple[Signature, Callable[..., Any]]:
    """``value`` (an array, or a tuple of arrays and numbers, nested) with every array a view
    that numba does not reference-count (no ``meminfo``), for arrays its caller keeps alive
    meanwhile: each view taken of them then costs no atomic count up and down. A tick's law
    takes hundreds of views of the loop's arrays (``run.run`` borrows them): some 2 us a tick."""

    def codegen(context: Any, builder: Any, signature: Signature, args: tuple[Any]) -> Any:
        return _borrow(context, builder, value, args[0])

    return value(value), codegen


# how compiled code sees it: the value's own type back (called from Python, an intrinsic
# raises NotImplementedError, and numba's stubs type it so)
borrowed = cast(_Borrowing, _borrowed)


def _borrow(context: Any, builder: Any, kind: types.Type, value: Any) -> Any:
    if isinstance(kind, types.Array):
        view = cgutils.create_struct_proxy(kind)(context, builder, value=value)
        view.meminfo = cgutils.get_null_value(view.meminfo.type)
        view.parent = cgutils.get_null_value(view.parent.type)
        return view._getvalue()
    if isinstance(kind, types.BaseTuple):  # a tuple, a named one too: item by item
        # every concrete tuple type (UniTuple, Tuple, their named kinds) iterates its items'
        # types; the base class declares no __iter__
        items = [
            _borrow(context, builder, k, builder.extract_value(value, i))
            for i, k in enumerate(cast("Iterable[types.Type]", kind))
        ]
        return context.make_tuple(builder, kind, items)
    if isinstance(kind, (types.Number, types.Boolean)):
        return value
    raise TypeError(f"borrowed: {kind} is not an array, a number or a tuple of them")


# Each sum below is added up in a local, in the order of its index, then stored once.


@jit
def mv(A: np.ndarray, x: np.ndarray, out: np.ndarray | None = None) -> np.ndarray:
    """``A @ x``, into ``out`` if given."""
    if out is None:
        out = np.empty(A.shape[0])
    for i in range(A.shape[0]):
        s = 0.0
        for j in range(A.shape[1]):
            s += A[i, j] * x[j]
        out[i] = s
    return out


@jit
def mtv(A: np.ndarray, x: np.ndarray, out: np.ndarray | None = None) -> np.ndarray:
    """``A.T @ x``, into ``out`` if given."""
    if out is None:
        out = np.empty(A.shape[1])
    for j in range(A.shape[1]):
        s = 0.0
        for i in range(A.shape[0]):
            s += A[i, j] * x[i]
        out[j] = s
    return out


@jit
def mm(A: np.ndarray, B: np.ndarray, out: np.ndarray | None = None) -> np.ndarray:
    """``A @ B``, into ``out`` if given (not ``A`` or ``B``)."""
    if out is None:
        out = np.empty((A.shape[0], B.shape[1]))
    for i in range(A.shape[0]):
        for j in range(B.shape[1]):
            s = 0.0
            for k in range(A.shape[1]):
                s += A[i, k] * B[k, j]
            out[i, j] = s
    return out


@jit
def solve3(
    A: np.ndarray, b: np.ndarray | tuple[float, float, float], out: np.ndarray
) -> np.ndarray:
    """``A^-1 b`` for ``A`` (3, 3) and ``b`` (3,), an array or a tuple, into ``out`` (3,)
    (which may be ``b``): Cramer's rule, no new array (for the small well-conditioned
    systems of the tick)."""
    c00 = A[1, 1] * A[2, 2] - A[1, 2] * A[2, 1]
    c01 = A[1, 2] * A[2, 0] - A[1, 0] * A[2, 2]
    c02 = A[1, 0] * A[2, 1] - A[1, 1] * A[2, 0]
    det = A[0, 0] * c00 + A[0, 1] * c01 + A[0, 2] * c02
    b0, b1, b2 = b[0], b[1], b[2]
    out[0] = (
        b0 * c00
        + b1 * (A[0, 2] * A[2, 1] - A[0, 1] * A[2, 2])
        + b2 * (A[0, 1] * A[1, 2] - A[0, 2] * A[1, 1])
    ) / det
    out[1] = (
        b0 * c01
        + b1 * (A[0, 0] * A[2, 2] - A[0, 2] * A[2, 0])
        + b2 * (A[0, 2] * A[1, 0] - A[0, 0] * A[1, 2])
    ) / det
    out[2] = (
        b0 * c02
        + b1 * (A[0, 1] * A[2, 0] - A[0, 0] * A[2, 1])
        + b2 * (A[0, 0] * A[1, 1] - A[0, 1] * A[1, 0])
    ) / det
    return out


@jit
def solve(A: np.ndarray, B: np.ndarray) -> np.ndarray:
    """``A^-1 B`` for ``A`` (n, n) and ``B`` (n, k): Gaussian elimination with partial
    pivoting (LAPACK's ``gesv``, which ``np.linalg.solve`` calls, does the same)."""
    n = A.shape[0]
    LU, X = A.copy(), B.copy()
    for c in range(n):
        p = c
        for r in range(c + 1, n):
            if abs(LU[r, c]) > abs(LU[p, c]):
                p = r
        if p != c:
            for j in range(n):
                LU[c, j], LU[p, j] = LU[p, j], LU[c, j]
            for j in range(X.shape[1]):
                X[c, j], X[p, j] = X[p, j], X[c, j]
        for r in range(c + 1, n):
            f = LU[r, c] / LU[c, c]
            for j in range(c, n):
                LU[r, j] -= f * LU[c, j]
            for j in range(X.shape[1]):
                X[r, j] -= f * X[c, j]
    for j in range(X.shape[1]):
        for r in range(n - 1, -1, -1):
            s = X[r, j]
            for k in range(r + 1, n):
                s -= LU[r, k] * X[k, j]
            X[r, j] = s / LU[r, r]
    return X
