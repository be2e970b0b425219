"""What keeps the loop safe: the limits enforced on every tick (``enforce``, of the
``Limits`` in ``teleop_core.arms.limits``), the safe stop's ramp, and the watchdogs.

``Watchdog`` is a passivity observer in the style of Hannaford and Ryu (2002) on the
control law's port, built from the potential terms of the Lyapunov function of the
paper's proof (eqs 22 and 28). The law is a set of virtual springs and dampers: the
energy stored in its springs, plus the work its held torques have done on the arms
(``enforce``'s port work), less the energy the operator's commands put in, is
the excess X; a passive law never raises it. The port is every joint the law computes
a torque for, a passive joint too (a master's undriven wrist roll): the plant drops that torque, after
the law, but the coupling spring's energy still changes as the roll turns, by the work
of the torque the law computed there. The watchdog keeps a reference that follows X
down at once and creeps up at ``leak`` W (slow numerical drift); the law
has made energy it was not given when X rises more than ``threshold`` J, plus
``relative`` times the stored energy, above the reference. A sampled loop past its
stability bound (paper section XI) does that within a few periods. The limits act
after the law, on the torques applied, so they do not enter this check.
"""

from __future__ import annotations

import functools
import math

import numpy as np

from teleop_core.compiled import jit
from teleop_core.kernel import layout as lo

__all__ = ["LIMIT_NAMES", "Watchdog", "active_limits", "enforce", "look_for_chatter", "watch"]

# The limits that can act, by the bit ``enforce`` sets, in the order they are shown.
LIMIT_NAMES = {
    lo.LIMIT_TORQUE_MASTER: "master torque",
    lo.LIMIT_TORQUE_SLAVE: "slave torque",
    lo.LIMIT_TORQUE_RATE: "torque rate",
    lo.LIMIT_REFLECTED_FORCE: "reflected force",
    lo.LIMIT_VELOCITY: "joint velocity",
    lo.LIMIT_HAND: "hand force",
}


@functools.lru_cache(maxsize=256)
def active_limits(flags: int) -> tuple[str, ...]:
    """The names of the limits whose bits are set in ``flags``."""
    return tuple(name for bit, name in LIMIT_NAMES.items() if int(flags) & bit)


# The watchdog's numbers, one float64 array (``Watchdog.state``)
W_THRESHOLD, W_RELATIVE, W_LEAK, W_REFERENCE, W_EXCESS, W_LIMIT, W_SIZE = range(7)


@jit
def watch(state: np.ndarray, X: float, dt: float, energy: float) -> bool:
    """One look of the energy watchdog at the excess ``X`` (J), ``dt`` s after the last,
    with ``energy`` (J) stored in the law's springs now; True means stop. ``state``
    (``W_SIZE``): the threshold (J), relative share and leak (W), and the reference
    (NaN before the first look), excess and limit (J) it updates."""
    if not math.isfinite(X):
        state[W_EXCESS] = math.inf
        return True
    if math.isnan(state[W_REFERENCE]):
        state[W_REFERENCE] = X
    state[W_REFERENCE] = min(state[W_REFERENCE] + state[W_LEAK] * dt, X)
    state[W_EXCESS] = X - state[W_REFERENCE]
    state[W_LIMIT] = state[W_THRESHOLD] + state[W_RELATIVE] * max(energy, 0.0)
    return state[W_EXCESS] > state[W_LIMIT]


@jit
def look_for_chatter(history: np.ndarray, share_now: float, looks: int, share: float) -> bool:
    """The limit watchdog's look: ``history`` ((looks + 1,): the count of looks kept, then
    the shares of ticks the torque-rate limit acted on at each) takes ``share_now``; True
    when the last ``looks`` looks all exceeded ``share``."""
    kept = int(history[0])
    if kept == looks:
        history[1:looks] = history[2 : looks + 1].copy()
    else:
        kept += 1
        history[0] = kept
    history[kept] = share_now
    if kept < looks:
        return False
    return history[1 : looks + 1].min() > share


class Watchdog:
    """Notices a loop that gains energy it was not given (see the module's text); its
    numbers live in ``state`` for the compiled loop (``watch``)."""

    def __init__(self, threshold: float = 0.02, relative: float = 0.02, leak: float = 0.02):
        self.state = np.array([threshold, relative, leak, np.nan, 0.0, threshold])

    threshold = property(lambda self: float(self.state[W_THRESHOLD]))  # J it may make, plus
    relative = property(lambda self: float(self.state[W_RELATIVE]))  # this share of the stored
    leak = property(lambda self: float(self.state[W_LEAK]))  # W: drift, not instability
    limit = property(lambda self: float(self.state[W_LIMIT]))  # J, at the last check
    excess = property(lambda self: float(self.state[W_EXCESS]))  # J above the reference

    @property
    def reference(self) -> float | None:
        r = float(self.state[W_REFERENCE])
        return None if math.isnan(r) else r

    def rearm(self) -> None:
        """Start afresh (after a reset, a resume or a change of timing)."""
        self.state[W_REFERENCE] = np.nan
        self.state[W_EXCESS] = 0.0

    def check(self, X: float, dt: float, energy: float = 0.0) -> bool:
        """One look at the excess ``X`` (J) ``dt`` s after the last, with ``energy`` (J)
        stored in the law's springs now; True means stop."""
        return bool(watch(self.state, float(X), float(dt), float(energy)))


@jit
def stop_scale(time: float, stopped_at: float, ramp: float) -> float:
    """The safe stop's ramp, ``enforce``'s ``scale``: 1 while running (``stopped_at`` NaN),
    then from 1 down to 0 over ``ramp`` s after ``stopped_at`` (s, simulated time)."""
    if np.isnan(stopped_at):
        return 1.0
    return max(0.0, 1.0 - (time - stopped_at) / ramp)


@jit(inline=True)  # into tick.evaluate
def enforce(
    out: np.ndarray,
    previous: np.ndarray,
    has_previous: bool,
    lim: np.ndarray,
    T: float,
    scale: float,
    qpos: np.ndarray,
    ints: np.ndarray,
) -> None:
    """The actuator and operator limits, and the safe stop, on one tick's torques in ``out``.

    In this order, each on what the one before left:

    1. the force reflected to the operator (``lo.O_REFL``): at most ``lim[lo.L_FORCE]`` N; the
       master's law torque (``lo.O_TAU_M`` less gravity) and the reflected wrench are scaled
       down together, so the operator feels at most that and the direction is kept;
    2. the safe stop: the law's torques of both arms and the hand's scaled by ``scale``
       (1 running, ramped to 0 when stopping), and damping ``-lim[lo.L_DAMP] qd`` added
       while ``scale < 1``; gravity is always held;
    3. joint velocities: above ``lim[lo.L_QD]`` a braking torque
       ``-lim[lo.L_DAMP] (qd - qd_max sign qd)``;
    4. joint torques: at most ``lim[lo.L_TAU]``;
    5. torque rate: at most ``lim[lo.L_RATE] T`` from the torques applied last tick (the
       ``out`` of that tick, ``previous``), when ``has_previous``.

    Writes the torques applied into ``out`` (the law's into ``lo.O_LAW``), the bits
    ``LIMIT_*`` of the limits that acted into ``out[lo.O_FLAGS]``, the joint angles into
    ``lo.O_Q``, and into ``out[lo.O_PORT]`` the work (J) that the last tick's virtual elements
    (the law less gravity and any null-space elbow torque, the hand, the walls) did on
    the arms through their held torques: ``sum_j w_j (tau_law - g + tau_ext)_j (q_j -
    q_j,last)``, exact for torques held over the tick, with the weights ``lim[lo.L_PORT]``
    of the Lyapunov function (1 on the master, alpha on the slave). ``tau_law`` is the
    law's torque before the limits, on every joint, the passive wrist roll's too (the
    plant drops it, after the law): the coupling spring's energy changes with every
    joint, so its port does too. The energy watchdog is built on it. ``ints`` as for
    ``tick.evaluate``.
    """
    m0, nm, s0, ns = ints[lo.I_DOF_M], ints[lo.I_N_M], ints[lo.I_DOF_S], ints[lo.I_N_S]
    port = 0.0
    for j in range(nm + ns):
        if j < nm:
            i, g, x, w_ext = m0 + j, lo.O_GRAV_M + j, lo.O_TAU_H + j, 1.0
        else:
            i, g, x, w_ext = (
                s0 + j - nm,
                lo.O_GRAV_S + j - nm,
                lo.O_TAU_ENV + j - nm,
                lim[lo.L_PORT + j],
            )
        out[lo.O_Q + j] = qpos[i]
        if has_previous:
            own = previous[lo.O_LAW + j] - previous[g]
            if j >= nm:
                own -= previous[lo.O_TAU_NS + j - nm]
            held = lim[lo.L_PORT + j] * own + w_ext * previous[x]
            port += held * (qpos[i] - previous[lo.O_Q + j])
    out[lo.O_PORT] = port
    flags = 0
    F = out[lo.O_REFL : lo.O_REFL + 3]
    f = math.sqrt(F[0] * F[0] + F[1] * F[1] + F[2] * F[2])
    c = 1.0
    if f > lim[lo.L_FORCE]:
        c = lim[lo.L_FORCE] / f
        flags |= lo.LIMIT_REFLECTED_FORCE
    out[lo.O_REFL : lo.O_REFL + 6] *= c * scale
    out[lo.O_ART : lo.O_ART + 6] *= c * scale
    for j in range(nm):
        out[lo.O_TAU_H + j] *= scale
    for j in range(nm + ns):
        if j < nm:
            k, g, qd, c_j = lo.O_TAU_M + j, out[lo.O_GRAV_M + j], out[lo.O_QDM + j], c
        else:
            k, g, qd, c_j = (
                lo.O_TAU_S + j - nm,
                out[lo.O_GRAV_S + j - nm],
                out[lo.O_QDS + j - nm],
                1.0,
            )
        law = out[k]
        out[lo.O_LAW + j] = law
        tau = g + c_j * scale * (law - g)
        if scale < 1.0:
            tau -= lim[lo.L_DAMP + j] * qd
        qd_max = lim[lo.L_QD + j]
        if qd > qd_max:
            tau -= lim[lo.L_DAMP + j] * (qd - qd_max)
            flags |= lo.LIMIT_VELOCITY
        elif qd < -qd_max:
            tau -= lim[lo.L_DAMP + j] * (qd + qd_max)
            flags |= lo.LIMIT_VELOCITY
        tau_max = lim[lo.L_TAU + j]
        if tau > tau_max or tau < -tau_max:
            tau = max(-tau_max, min(tau_max, tau))
            flags |= lo.LIMIT_TORQUE_MASTER if j < nm else lo.LIMIT_TORQUE_SLAVE
        if has_previous:
            step = lim[lo.L_RATE + j] * T
            low, high = previous[k] - step, previous[k] + step
            if tau > high or tau < low:
                tau = max(low, min(high, tau))
                flags |= lo.LIMIT_TORQUE_RATE
        out[k] = tau
    if out[lo.O_HAND_HELD] > 0.0:
        flags |= lo.LIMIT_HAND
    out[lo.O_FLAGS] = flags
