"""``python -m teleop_core.soak``: a long headless run with everything changing at random.

Simulates ``--minutes`` (default 10) of operation: the hand target wanders toward random
goals, walls of random size and kind appear, move and disappear (into the slave too),
and the orientation and redundancy modes switch. It checks every state for NaN, and
prints the largest Lyapunov function and energy put in, the safe stops, the limits seen,
and the process's resident memory after warm-up and at the end. ``--json`` for the
figures alone; ``--seed``.
"""

from __future__ import annotations

import argparse
import json
import resource
import sys
import time

import numpy as np

from teleop_core.teleoperator import ORIENTATIONS, REDUNDANCIES, Teleoperator


def rss_mb() -> float:
    """The resident set size now (MB), from /proc where there is one."""
    try:
        with open("/proc/self/statm") as f:
            return int(f.read().split()[1]) * resource.getpagesize() / 1e6
    except OSError:
        return resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1e3


def soak(minutes: float, seed: int = 0, warm_up: float = 30.0) -> dict:
    rng = np.random.default_rng(seed)
    tele = Teleoperator()
    s = tele.state
    p0, q0, tool = s.hand_target_position.copy(), s.hand_target_wxyz.copy(), s.slave.tool_position
    T = tele.control_period
    ticks = int(minutes * 60.0 / T)
    target, goal = p0.copy(), p0.copy()
    peak_L = peak_E = 0.0
    stops, limits, rss_warm = 0, set(), None
    start = time.perf_counter()
    for k in range(ticks):
        t = k * T
        if k % int(1.5 / T) == 0:
            goal = p0 + rng.uniform([-0.12, -0.12, -0.12], [0.12, 0.12, 0.08])
        if k % 10 == 0:
            gap = goal - target
            d = float(np.linalg.norm(gap))
            target = target + (gap if d < 0.003 else gap * (0.003 / d))
            tele.set_hand_target(target, q0)
        if k % int(4.0 / T) == 0:  # a wall appears, moves or goes
            walls = tele.walls
            choice = rng.integers(3) if walls else 0
            if choice == 0 and len(walls) < 6:
                tele.add_wall(tool + rng.uniform(-0.4, 0.4, 3), rng.uniform(0.05, 0.6, 3),
                              kind=str(rng.choice(["environment", "artificial"])),
                              covers=str(rng.choice(["tool", "arm"])))  # fmt: skip
            elif choice == 1 and walls:
                tele.set_wall(int(rng.choice(list(walls))), center=tool + rng.uniform(-0.4, 0.4, 3))
            elif walls:
                tele.remove_wall(int(rng.choice(list(walls))))
        if k % int(7.0 / T) == 0:
            tele.set_mode(orientation=str(rng.choice(ORIENTATIONS)),
                          redundancy=str(rng.choice(REDUNDANCIES)))  # fmt: skip
        tele.step()
        if k % 50 == 0:
            s = tele.state
            finite = [s.slave.q, s.master.q, s.error, s.reflected_wrench, s.slave.applied_torque]
            if not all(np.all(np.isfinite(a)) for a in finite) or not np.isfinite(s.lyapunov):
                raise RuntimeError(f"NaN in the state at t = {s.time:.3f} s")
            peak_L, peak_E = max(peak_L, s.lyapunov), max(peak_E, s.energy_in)
            limits |= set(s.limits_active)
            if s.safe_stop:
                stops += 1
                tele.resume()
        if rss_warm is None and t >= warm_up:
            rss_warm = rss_mb()
    rss_end = rss_mb()
    return {
        "simulated_s": ticks * T,
        "wall_s": time.perf_counter() - start,
        "nan": False,
        "peak_lyapunov_J": peak_L,
        "peak_energy_in_J": peak_E,
        "safe_stops": stops,
        "limits_seen": sorted(limits),
        "rss_after_warm_up_mb": rss_warm,
        "rss_end_mb": rss_end,
        "rss_growth_mb": None if rss_warm is None else rss_end - rss_warm,
    }


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(
        prog="python -m teleop_core.soak", description=__doc__.split("\n")[0]
    )
    p.add_argument("--minutes", type=float, default=10.0, help="simulated minutes (default 10)")
    p.add_argument("--seed", type=int, default=0)
    p.add_argument("--warm-up", type=float, default=30.0, help="simulated s before RSS is read")
    p.add_argument("--json", action="store_true", help="print the figures as JSON only")
    args = p.parse_args(argv)
    result = soak(args.minutes, args.seed, args.warm_up)
    if args.json:
        print(json.dumps(result))
    else:
        for key, value in result.items():
            print(f"{key:>22}: {value}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
