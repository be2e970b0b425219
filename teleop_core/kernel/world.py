"""A snapshot's numbers in the world frame, and the arms' kinetic energy, in one compiled
pass (``Teleoperator.state``, ``loop_snapshot``).

The tick keeps each arm's vectors in its own base frame (``layout.O_*``); a snapshot
gives them in the world's (``teleop_core.loop.state``). ``in_world`` turns every one of them
at once, from the bases ``parameters.pack`` put in the parameters, into the rows ``layout.W_*``
that follow a copy of the tick's output: ``p + R x`` for a point, ``R v`` for a vector
and each half of a wrench, ``R R(q)`` for an orientation. ``kinetic`` is eq 22's kinetic
terms, ``1/2 qd^T M qd`` of each arm (the slave's weighted by alpha), from MuJoCo's mass
matrix at this instant (``mj_mulM``: the arms are separate trees, so ``M`` is
block-diagonal and one product serves both).
"""

from __future__ import annotations

import numpy as np

from teleop_core.compiled import jit, mm
from teleop_core.kernel import layout as lo
from teleop_core.kernel.mjc import mj_mulM
from teleop_core.law.contact import ContactBuffers
from teleop_core.math.euler_parameters import from_matrix_unchecked, matrix_unchecked

__all__ = ["in_world", "kinetic", "numbers"]


@jit
def _vector(
    P: np.ndarray,
    rot: int,
    aligned: int,
    v: np.ndarray,
    at: int,
    w: np.ndarray,
    to: int,
    origin: int,
) -> None:
    """``w[to:to + 3] = R v[at:at + 3]``, plus the base's position ``P[origin:origin + 3]``
    when ``origin >= 0``; ``R = P[rot:rot + 9]`` (row-major), the identity if ``aligned``."""
    for i in range(3):
        if P[aligned] != 0.0:
            s = v[at + i]
        else:
            s = 0.0
            for k in range(3):
                s += P[rot + 3 * i + k] * v[at + k]
        w[to + i] = s + (P[origin + i] if origin >= 0 else 0.0)


@jit
def _orientation(
    P: np.ndarray, rot: int, aligned: int, v: np.ndarray, at: int, w: np.ndarray, to: int
) -> None:
    """``w[to:to + 4]``: the Euler parameters of ``R R(v[at:at + 4])``."""
    if P[aligned] != 0.0:
        w[to : to + 4] = v[at : at + 4]
    else:
        R = mm(P[rot : rot + 9].reshape(3, 3), matrix_unchecked(v[at : at + 4]))
        w[to : to + 4] = from_matrix_unchecked(R)


@jit
def in_world(P: np.ndarray, snap: np.ndarray) -> None:
    """The world-frame rows ``lo.W_*`` of ``snap`` (after its first ``lo.O_SIZE``, a copy
    of the tick's output) from that copy and the bases in the parameters ``P``
    (``parameters.pack``); the hand's target and the kinetic energies are left to the caller."""
    w, o = snap[lo.O_SIZE :], snap
    m, s = (lo.P_ROT_M, lo.P_ALIGNED_M, lo.P_BASE_M), (lo.P_ROT_S, lo.P_ALIGNED_S, lo.P_BASE_S)
    _vector(P, m[0], m[1], o, lo.O_XM, w, lo.W_XM, m[2])
    _orientation(P, m[0], m[1], o, lo.O_QM, w, lo.W_QM)
    _vector(P, s[0], s[1], o, lo.O_XS, w, lo.W_XS, s[2])
    _orientation(P, s[0], s[1], o, lo.O_QS, w, lo.W_QS)
    _vector(P, s[0], s[1], o, lo.O_XELB, w, lo.W_XELB, s[2])
    _vector(P, s[0], s[1], o, lo.O_XMAP, w, lo.W_XMAP, s[2])
    _orientation(P, s[0], s[1], o, lo.O_QMAP, w, lo.W_QMAP)
    _vector(P, s[0], s[1], o, lo.O_XCMD, w, lo.W_XCMD, s[2])
    _vector(P, s[0], s[1], o, lo.O_XSEEN, w, lo.W_XSEEN, s[2])
    _orientation(P, s[0], s[1], o, lo.O_QSEEN, w, lo.W_QSEEN)
    _vector(P, s[0], s[1], o, lo.O_EELB, w, lo.W_EELB, -1)
    for at, to in ((lo.O_FH, lo.W_FH), (lo.O_REFL, lo.W_REFL), (lo.O_ART, lo.W_ART)):
        _vector(P, m[0], m[1], o, at, w, to, -1)  # the wrenches on the master's tool
        _vector(P, m[0], m[1], o, at + 3, w, to + 3, -1)


@jit
def kinetic(
    m: int,
    d: int,
    out: np.ndarray,
    ints: np.ndarray,
    alpha: float,
    qd: np.ndarray,
    M_qd: np.ndarray,
) -> tuple[float, float]:
    """Eq 22's kinetic terms (J): ``1/2 qd_m^T M_m qd_m`` and ``alpha/2 qd_s^T M_s qd_s``,
    at the joint rates in the tick's ``out`` and MuJoCo's mass matrix now (``m``, ``d``:
    the ``MjModel``'s and ``MjData``'s addresses); ``qd``, ``M_qd`` (nv,) buffers."""
    m0, nm, s0, ns = ints[lo.I_DOF_M], ints[lo.I_N_M], ints[lo.I_DOF_S], ints[lo.I_N_S]
    qd[:] = 0.0
    qd[m0 : m0 + nm] = out[lo.O_QDM : lo.O_QDM + nm]
    qd[s0 : s0 + ns] = out[lo.O_QDS : lo.O_QDS + ns]
    mj_mulM(m, d, M_qd.ctypes.data, qd.ctypes.data)
    master = slave = 0.0
    for j in range(m0, m0 + nm):
        master += qd[j] * M_qd[j]
    for j in range(s0, s0 + ns):
        slave += qd[j] * M_qd[j]
    return 0.5 * master, 0.5 * alpha * slave


@jit
def numbers(
    m: int,
    d: int,
    P: np.ndarray,
    ints: np.ndarray,
    alpha: float,
    qd: np.ndarray,
    M_qd: np.ndarray,
    contacts: ContactBuffers,
    active: np.ndarray,
    snap: np.ndarray,
) -> None:
    """A snapshot's numbers after the copy of the tick's output in ``snap``'s first
    ``lo.O_SIZE``: ``in_world``'s rows, the kinetic energies, the contacts (``contacts``:
    ``contact.environment``'s buffers, ``out[lo.O_CONTACTS]`` of them filled) and the
    artificial walls the command is in (``active``: ``fixtures.project_walls``' rows in
    the slave's base frame, ``out[lo.O_FIX_COUNT]`` of them); ``snap`` has room for them
    (``lo.W_SIZE``, ``lo.C_SIZE`` and ``lo.A_SIZE`` each)."""
    in_world(P, snap)
    w = snap[lo.O_SIZE :]
    w[lo.W_KINETIC], w[lo.W_KINETIC + 1] = kinetic(m, d, snap, ints, alpha, qd, M_qd)
    walls, shapes, points, forces, depth = contacts
    count = int(snap[lo.O_CONTACTS])
    c = snap[lo.O_SIZE + lo.W_SIZE :]
    for i in range(count):
        row = c[lo.C_SIZE * i : lo.C_SIZE * (i + 1)]
        row[lo.C_POINT : lo.C_POINT + 3], row[lo.C_FORCE : lo.C_FORCE + 3] = points[i], forces[i]
        row[lo.C_DEPTH], row[lo.C_WALL], row[lo.C_SHAPE] = depth[i], walls[i], shapes[i]
    a = c[lo.C_SIZE * count :]
    s = (lo.P_ROT_S, lo.P_ALIGNED_S, lo.P_BASE_S)
    for i in range(int(snap[lo.O_FIX_COUNT])):  # active: wall row, depth, n, point, force
        row = a[lo.A_SIZE * i : lo.A_SIZE * (i + 1)]
        row[lo.A_ROW] = active[i, 0]
        _vector(P, s[0], s[1], active[i], 5, row, lo.A_POINT, s[2])
        _vector(P, s[0], s[1], active[i], 8, row, lo.A_FORCE, -1)
