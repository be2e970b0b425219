"""The joint torque that holds a serial arm still against gravity.

For joint j with unit axis ``z_j`` through ``p_j``, and ``c_j``, ``M_j`` the centre of
mass and mass of everything it carries (the arm from joint j on),

    tau_j = -z_j . ((c_j - p_j) x M_j g).

What the actuators must supply: a counterbalance carries the share MuJoCo's
``gravcomp`` gives it, so an arm is one of three kinds: ``NONE`` (counterbalanced, as
a replica master with counterweights: no torque), ``PLAIN`` (no counterbalance: MuJoCo's subtree centres
of mass carry the sums) and ``MIXED`` (each body weighted by its uncompensated share).
Compiled (``teleop_core.compiled``): the loop runs ``holding_torque``.
"""

from __future__ import annotations

import numpy as np

from teleop_core.compiled import jit

__all__ = ["MIXED", "NONE", "PLAIN", "holding_torque"]

NONE, PLAIN, MIXED = 0, 1, 2


@jit
def holding_torque(
    kind: int,
    axes: np.ndarray,
    anchors: np.ndarray,
    subtree_com: np.ndarray,
    subtree_mass: np.ndarray,
    xipos: np.ndarray,
    weight: np.ndarray,
    g: np.ndarray,
    out: np.ndarray | None = None,
) -> np.ndarray:
    """``tau`` (n,) N m for an arm of ``kind``: joint ``axes`` and ``anchors`` (n, 3), its
    bodies' subtree centres of mass (n, 3) and masses (n,) (``PLAIN``), their own centres
    of mass (n, 3) and uncompensated masses ``weight`` (n,) (``MIXED``); ``g`` (3,) m/s^2.
    All in the world frame. Into ``out`` (n,) if given."""
    n = axes.shape[0]
    if out is None:
        out = np.empty(n)
    tau = out
    tau[:] = 0.0
    if kind == NONE:
        return tau
    mass, mx, my, mz = 0.0, 0.0, 0.0, 0.0  # MIXED: sum w_k, sum w_k c_k from j on
    for j in range(n - 1, -1, -1):
        if kind == PLAIN:
            lx = subtree_mass[j] * (subtree_com[j, 0] - anchors[j, 0])
            ly = subtree_mass[j] * (subtree_com[j, 1] - anchors[j, 1])
            lz = subtree_mass[j] * (subtree_com[j, 2] - anchors[j, 2])
        else:  # the bodies from j on, each with its share: sum w_k (c_k - p_j)
            mass += weight[j]
            mx += weight[j] * xipos[j, 0]
            my += weight[j] * xipos[j, 1]
            mz += weight[j] * xipos[j, 2]
            lx = mx - mass * anchors[j, 0]
            ly = my - mass * anchors[j, 1]
            lz = mz - mass * anchors[j, 2]
        cx = axes[j, 1] * lz - axes[j, 2] * ly  # z x l, then . g
        cy = axes[j, 2] * lx - axes[j, 0] * lz
        cz = axes[j, 0] * ly - axes[j, 1] * lx
        tau[j] = -(cx * g[0] + cy * g[1] + cz * g[2])
    return tau
