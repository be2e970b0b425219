"""Gain selection (Jansen et al. 1990, section XI): stiff, but free of limit cycles.

"The positional gain matrices for both the master and slave K_pm and K_ps will be set
to large values while avoiding a limit cycle phenomenon." How large depends on the
control period T.

**The analytic bound** is ``teleop_core.studies.sampled_bound``'s: the loop linearised at home
and sampled with a zero-order hold, at a period 10% longer than T.

**The simulation.** ``classify_run`` nudges the hand's target by 1 cm and runs the
loop with the energy watchdog off (its safe stop would cap L and hide the
divergence). The run is ``"divergent"`` when L peaks above ``DIVERGED`` times the
energy it was given, grows, turns non-finite or the plant safe-stops;
``"decaying"`` when each arm's kinetic energy peaks in the last quarter of the window
below ``DECAYED`` times its peak in the third, or below ``QUIET`` times the budget
(its motion has died out); a ``"limit_cycle"`` otherwise (bounded, never dying
out). Only a decaying run is stable. ``max_stable_stiffness`` bisects on that between
``K_MIN`` and ``K_MAX`` (it first judges ``K_MIN``, over twice the window since a
soft coupling settles slowly, and returns 0 with a reason if even that is not
stable); ``divergence_stiffness`` bisects on divergence; ``stability_map`` grids
(K_ps, T). ``python -m teleop_core.studies.stability`` prints the table of the README.
"""

from __future__ import annotations

import argparse
import math
from typing import Any, NamedTuple

import numpy as np
from numpy.typing import ArrayLike

from teleop_core.law.gains import Gains
from teleop_core.law.walls import table_under
from teleop_core.loop.teleoperator import Teleoperator
from teleop_core.studies import runner as study
from teleop_core.studies.kinds import DECAYING, DIVERGENT, LIMIT_CYCLE
from teleop_core.studies.sampled_bound import (
    K_MAX,
    _period,
    passivity_bound,
    sampled_step_radius,
    with_stiffness,
)
from teleop_core.studies.stability_plot import plot

__all__ = [
    "DECAYING",
    "DIVERGENT",
    "LIMIT_CYCLE",
    "Run",
    "StabilityEstimate",
    "StabilityMap",
    "classify_run",
    "divergence_stiffness",
    "energy_gain",
    "max_stable_stiffness",
    "passivity_bound",
    "sampled_step_radius",
    "stability_map",
]

DIVERGED = 2.0  # a run whose L peaks above this many times its energy budget diverges
GROWING = 2.0  # ... or whose late kinetic energy is this many times its earlier one
DECAYED = 0.8  # a run decays when its late kinetic energy is below this share of the earlier
QUIET = 1e-3  # ... or below this share of its energy budget (a ringing that has died out)
TABLE_GAP = 0.005  # m, between the slave's tool and the table of a run with a wall
K_MIN = 100.0  # N/m, the softest K_ps the bisection tries (the stiffest: K_MAX)


class Run(NamedTuple):
    """How one simulated run behaved."""

    kind: str  # DECAYING, LIMIT_CYCLE or DIVERGENT
    peak: float  # peak of L over the energy the run was given (L(0) + energy put in)
    decay: float  # kinetic energy peak, last quarter of the window over the third quarter
    why: str = ""  # what made it divergent, when it is


class StabilityEstimate(NamedTuple):
    control_period: float  # s
    bound: float  # N/m, the analytic K_ps_max (0 when damping alone is unstable)
    stable: float  # N/m, the stiffest K_ps seen stable (decaying) in simulation; 0 if none
    unstable: float  # N/m, the softest K_ps seen not stable in simulation (inf if none)
    reason: str = ""  # why the bracket ends where it does, in words

    @property
    def confirmed(self) -> float:
        """The boundary the simulations bracket (geometric mean of the two), N/m."""
        if self.stable <= 0.0 or not math.isfinite(self.unstable):
            return self.stable
        return math.sqrt(self.stable * self.unstable)


class StabilityMap(NamedTuple):
    stiffness: np.ndarray  # (k,) K_ps values, N/m
    control_period: np.ndarray  # (t,) s
    gain: np.ndarray  # (t, k) peak L over energy budget of each run
    bound: np.ndarray  # (t,) the analytic K_ps_max at each T
    kind: np.ndarray  # (t, k) str: DECAYING, LIMIT_CYCLE or DIVERGENT
    decay: np.ndarray  # (t, k) the decay figure of each run (Run.decay)

    @property
    def stable(self) -> np.ndarray:
        return self.kind == DECAYING


def default_window(control_period: float) -> float:
    """Seconds of a run: 2 s, or 300 periods where that is longer (the ringing of the
    long periods builds up over tens of them)."""
    return max(2.0, 300.0 * control_period)


# -------------------------------------------------------------------------- simulation
def classify_run(
    gains: Gains,
    control_period: float,
    seconds: float | None = None,
    wall: tuple[float, float] | None = None,
    channel: dict[str, Any] | None = None,
    arms: tuple[str, str] | None = None,
) -> Run:
    """Nudge the hand's target 1 cm and run ``seconds`` (default ``default_window``) with
    the watchdog off; classify the run as decaying, limit cycle or divergent.

    ``wall`` (K_e N/m, B_e N s/m): the slave's tool starts ``TABLE_GAP`` above a table
    of that stiffness and damping, and the nudge (down) presses it in
    (``teleop_core.studies.zwidth``); otherwise the nudge is along x in free space. ``channel``:
    ``set_channel``'s settings (a delay and its scheme). ``arms``: the (master, slave)
    pair; the default pair if None."""
    T = _period(control_period)
    seconds = default_window(T) if seconds is None else float(seconds)
    master, slave = arms or (None, None)
    tele = Teleoperator(gains=gains, control_period=T, master=master, slave=slave, channel=channel)
    tele.set_limits(watchdog=False)
    s = tele.state
    nudge = np.array([0.01, 0.0, 0.0])
    if wall is not None:
        tele.add_wall(
            *table_under(s.slave.tool_position, TABLE_GAP), stiffness=wall[0], damping=wall[1]
        )
        nudge = 0.01 * tele.master_direction([0.0, 0.0, -1.0])
    tele.set_hand_target(s.hand_target_position + nudge, s.hand_target_wxyz)
    budget = s.lyapunov + tele.state.energy_in
    every = max(1, int(round(0.002 / T)))
    samples = max(8, int(round(seconds / T / every)))
    kinetic, peak = np.zeros((samples, 2)), 0.0  # J, master's and slave's
    for i in range(samples):
        tele.step(every)
        s = tele.state
        L = s.lyapunov
        if s.safe_stop or not math.isfinite(L):
            why = s.safe_stop or "L is not finite"
            return Run(DIVERGENT, math.inf if not math.isfinite(L) else L / budget, math.inf, why)
        peak = max(peak, L)
        kinetic[i] = s.lyapunov_terms.kinetic_master, s.lyapunov_terms.kinetic_slave
        if peak > DIVERGED * budget:
            return Run(
                DIVERGENT,
                peak / budget,
                math.inf,
                f"L rose to {peak / budget:.3g} x its budget at t = {s.time:.3f} s",
            )
    decay = _decay(kinetic, QUIET * budget)
    if decay > GROWING:
        return Run(DIVERGENT, peak / budget, decay, f"kinetic energy grew {decay:.3g} x")
    return Run(DECAYING if decay < DECAYED else LIMIT_CYCLE, peak / budget, decay)


def _decay(kinetic: np.ndarray, quiet: float) -> float:
    """The largest, over the arms, of the kinetic energy's peak in the last quarter of
    the record over its peak in the third; an arm whose late peak is below ``quiet`` (J)
    has died out and counts 0. (The light master can ring while the heavy slave's
    larger motion dies out: each arm is judged on its own.)"""
    quarter = kinetic.shape[0] // 4
    early = kinetic[2 * quarter : 3 * quarter].max(axis=0)
    late = kinetic[3 * quarter :].max(axis=0)
    ratios = [lt / max(e, 1e-15) for e, lt in zip(early, late) if lt >= quiet]
    return float(max(ratios, default=0.0))


def energy_gain(gains: Gains, control_period: float, seconds: float | None = None) -> float:
    """Peak of L over the energy the run was given (``classify_run``'s ``peak``).

    Below 1 the loop only dissipated; above ``DIVERGED`` it made energy and diverged.
    """
    return classify_run(gains, control_period, seconds).peak


def _boundary(
    T: float, g: Gains, seconds: float | None, rtol: float, accept: tuple[str, ...], what: str
) -> StabilityEstimate:
    """Bisect K_ps at T for the edge of the runs whose kind is in ``accept``."""
    bound = passivity_bound(T, g)
    window = default_window(T) if seconds is None else float(seconds)

    def ok(K: float) -> bool:
        return classify_run(with_stiffness(g, K), T, window).kind in accept

    # the softest coupling settles slowest: it is judged over twice the window
    softest = classify_run(with_stiffness(g, K_MIN), T, 2.0 * window)
    if softest.kind not in accept:
        return StabilityEstimate(
            T,
            bound,
            0.0,
            K_MIN,
            f"nothing is {what} at T = {T * 1e3:g} "
            f"ms: even K_ps = {K_MIN:g} N/m gives a {softest.kind} run "
            "(the damping alone)",
        )
    lo, hi = K_MIN, min(max(bound, 2.0 * K_MIN), K_MAX)
    while ok(hi):
        if hi >= K_MAX:
            return StabilityEstimate(
                T, bound, K_MAX, math.inf, f"{what} up to the largest K_ps, {K_MAX:g} N/m"
            )
        lo, hi = hi, min(4.0 * hi, K_MAX)
    while hi / lo > 1.0 + rtol:
        mid = math.sqrt(lo * hi)
        lo, hi = (mid, hi) if ok(mid) else (lo, mid)
    return StabilityEstimate(T, bound, lo, hi, f"bisected to {rtol:.0%}")


def max_stable_stiffness(
    control_period: float,
    gains: Gains | None = None,
    seconds: float | None = None,
    rtol: float = 0.1,
) -> StabilityEstimate:
    """The highest K_ps whose run decays at T (s), bracketed by bisection in simulation.

    ``stable`` is 0 (with the ``reason``) where nothing decays; never raises for a
    valid T. A limit cycle is not stable.
    """
    T = _period(control_period)
    return _boundary(T, gains or Gains(), seconds, rtol, (DECAYING,), "stable")


def divergence_stiffness(
    control_period: float,
    gains: Gains | None = None,
    seconds: float | None = None,
    rtol: float = 0.1,
) -> StabilityEstimate:
    """The highest K_ps whose run stays bounded (decays or cycles) at T (s); above
    ``unstable`` the loop diverges."""
    T = _period(control_period)
    return _boundary(T, gains or Gains(), seconds, rtol, (DECAYING, LIMIT_CYCLE), "bounded")


def stability_map(
    stiffness: ArrayLike,
    control_period: ArrayLike,
    gains: Gains | None = None,
    seconds: float | None = None,
    backend: str = "local",
    **options: Any,
) -> StabilityMap:
    """Every run of a grid of K_ps (N/m) and T (s), classified, for a stability plot; the
    runs on ``backend`` with ``options`` (``teleop_core.studies.runner.run``'s)."""
    g = gains or Gains()
    K = np.asarray(stiffness, dtype=float)
    T = np.asarray(control_period, dtype=float)
    points = [(_period(float(t)), float(k)) for t in T for k in K]  # checked before any run
    flat = study.run(
        classify_run,
        [dict(gains=with_stiffness(g, k), control_period=t, seconds=seconds) for t, k in points],
        backend,
        **options,
    )
    runs = [flat[i * K.size : (i + 1) * K.size] for i in range(T.size)]
    return StabilityMap(
        K,
        T,
        np.array([[r.peak for r in row] for row in runs]),
        np.array([passivity_bound(float(t), g) for t in T]),
        np.array([[r.kind for r in row] for row in runs]),
        np.array([[r.decay for r in row] for row in runs]),
    )


# ------------------------------------------------------------------------------- CLI
MEASURED = """measured at the defaults (MuJoCo 4.2.0, K_ps in N/m, brackets to 10%):
  T ms    bound   decays up to        diverges from
  0.5     316k    above 1M            above 1M
  1       158k    345k-376k           376k-410k
  2        79k    112k-122k           122k-133k
  3        53k    68k-74k             74k-81k
  4        39k    51k-56k             51k-56k
  4.5        0    43k-47k             43k-47k
  5          0    none (below 100)    30k-33k
  6          0    none (below 100)    12.8k-14k
  8          0    none (below 100)    7.0k-7.6k
  10, 20     0    none (below 100)    below 100
From about 5 ms the master's wrist rings under its damping alone (a limit cycle at
every K_ps); between the two columns the loop holds a limit cycle."""


def main(argv: list[str] | None = None) -> int:
    import mujoco

    p = argparse.ArgumentParser(
        prog="teleop-study stability",
        description="The K_ps stability boundary of the loop at the default gains, per "
        "control period T: the analytic bound (passivity_bound), the simulated edge of "
        "the decaying runs (max_stable_stiffness) and of the bounded ones "
        "(divergence_stiffness; between the two the loop holds a limit cycle). Each "
        "simulated edge is a bracket [stable, unstable] in N/m; runs nudge the hand 1 cm "
        "with the energy watchdog off. The runs go to every core (--backend): 13 s on two.",
        epilog=MEASURED,
        formatter_class=argparse.RawDescriptionHelpFormatter,
    )
    p.add_argument(
        "--periods",
        type=float,
        nargs="+",
        default=[1, 2, 3, 4, 5, 6, 8, 10],
        metavar="MS",
        help="control periods in ms (default: 1 2 3 4 5 6 8 10)",
    )
    p.add_argument("--rtol", type=float, default=0.1, help="bisection bracket (default 0.1)")
    p.add_argument(
        "--seconds",
        type=float,
        default=None,
        help="simulated seconds per run (default: 2 s, or 300 periods)",
    )
    p.add_argument("--png", help="also run the map of K_ps by T and draw it here")
    p.add_argument(
        "--stiffness",
        type=float,
        nargs=3,
        default=(1e3, 1e6, 16),
        metavar=("LO", "HI", "N"),
        help="the map's K_ps, N/m (default 1e3 1e6 16)",
    )
    study.add_arguments(p)
    args = p.parse_args(argv)
    options = dict(workers=args.workers, address=args.address, progress=True)
    try:
        edges = [
            dict(control_period=ms * 1e-3, seconds=args.seconds, rtol=args.rtol)
            for ms in args.periods
        ]
        stable = study.run(max_stable_stiffness, edges, args.backend, **options)
        bounded = study.run(divergence_stiffness, edges, args.backend, **options)
    except (ValueError, RuntimeError) as err:
        p.error(str(err))
    print(f"K_ps boundary at the default gains (MuJoCo {mujoco.__version__}), N/m")
    print(f"{'T ms':>5} {'bound':>9} {'decaying up to':>22} {'diverges from':>22}")
    for ms, st, dv in zip(args.periods, stable, bounded):

        def bracket(e: StabilityEstimate) -> str:
            return f"[{e.stable:9.4g}, {e.unstable:9.4g}]"

        print(f"{ms:5g} {st.bound:9.4g} {bracket(st):>22} {bracket(dv):>22}", flush=True)
    if args.png:
        lo, hi, n = args.stiffness
        m = stability_map(
            np.geomspace(lo, hi, int(n)),
            np.array(args.periods) * 1e-3,
            seconds=args.seconds,
            backend=args.backend,
            **options,
        )
        plot(m, stable, args.png)
        kinds = {k: int((m.kind == k).sum()) for k in (DECAYING, LIMIT_CYCLE, DIVERGENT)}
        print(f"map: {m.kind.size} runs, {kinds}; wrote {args.png}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
