"""``python -m teleop_core.bench``: what one closed-loop tick costs against the bare physics.

Measured in one run, on the same scene and state:

  (a) bare plant: ``mj_step`` with as many substeps as one control period uses, no control;
  (b) one closed-loop tick at the defaults (both controllers, hand, redundancy, 4 walls
      with the slave pressing on one, the Lyapunov monitor and the snapshot at the 30 Hz
      a display reads them);
  (c) the same tick with 1 and with 8 walls.

It prints microseconds per tick (median and 99th percentile), ticks per second and the
ratio b/a, and last a summary line ``tick/bare ratio: X.XX``. ``--realtime S`` also
runs S seconds at T = 0.2 ms (5 kHz) as fast as it can and reports the real-time
factor. The timings are of this machine, now: run it, do not assert it.
"""

from __future__ import annotations

import argparse
import json
import platform
import sys
import time

import mujoco
import numpy as np

from teleop_core.teleoperator import Teleoperator

SNAPSHOT_EVERY = 33  # ticks between two snapshots at 1 kHz: a 30 Hz display


def scenario(walls: int, control_period: float = 1e-3) -> Teleoperator:
    """The defaults with ``walls`` walls, the slave pressing on the first (a table under it)."""
    tele = Teleoperator(control_period=control_period)
    s = tele.state
    tool = s.slave.tool_position
    for i in range(walls):  # the first under the tool, the others around the slave
        offset = (
            np.array([0.0, 0.0, -0.045])
            if i == 0
            else np.array([0.6 * np.cos(i), 0.6 * np.sin(i), 0.3])
        )
        tele.add_wall(tool + offset, [0.3, 0.3, 0.1])
    tele.set_hand_target(s.hand_target_position + [0.0, 0.0, -0.03], s.hand_target_wxyz)
    tele.step(int(round(1.0 / control_period)))  # settle into contact
    return tele


def time_ticks(tele: Teleoperator, ticks: int) -> np.ndarray:
    """Wall time (s) of each of ``ticks`` ticks, a snapshot every SNAPSHOT_EVERY."""
    out = np.empty(ticks)
    clock = time.perf_counter
    for k in range(ticks):
        t0 = clock()
        tele.step(1)
        if k % SNAPSHOT_EVERY == 0:
            tele.state  # noqa: B018 - the display's read, L included
        out[k] = clock() - t0
    return out


def time_bare(tele: Teleoperator, ticks: int) -> np.ndarray:
    """Wall time (s) of ``mj_step`` for one control period's substeps, no control."""
    m = tele.plant.model
    d = mujoco.MjData(m)
    source = tele.plant.data
    qpos, qvel = source.qpos.copy(), source.qvel.copy()
    d.ctrl[:], d.qfrc_applied[:] = source.ctrl, source.qfrc_applied
    d.mocap_pos[:], d.mocap_quat[:] = source.mocap_pos, source.mocap_quat
    out = np.empty(ticks)
    clock, step, n = time.perf_counter, mujoco.mj_step, tele.substeps
    for k in range(ticks):
        if k % 200 == 0:  # keep it near the closed loop's state (held torques drift)
            d.qpos[:], d.qvel[:] = qpos, qvel
        t0 = clock()
        step(m, d, n)
        out[k] = clock() - t0
    return out


def summary(samples: np.ndarray) -> dict:
    return {
        "median_us": float(np.median(samples) * 1e6),
        "p99_us": float(np.percentile(samples, 99) * 1e6),
        "ticks_per_s": float(1.0 / np.mean(samples)),
    }


def realtime_factor(seconds: float, control_period: float = 0.2e-3) -> float:
    """Simulated seconds per wall second, running as fast as possible at ``control_period``."""
    tele = scenario(4, control_period)
    t0, s0 = time.perf_counter(), tele.time
    tele.step(int(round(seconds / control_period)))
    return (tele.time - s0) / (time.perf_counter() - t0)


def run(ticks: int = 20_000, walls: int = 4, realtime: float = 0.0) -> dict:
    results: dict = {"machine": f"{platform.machine()}, {platform.python_implementation()} "
                                f"{platform.python_version()}, mujoco {mujoco.__version__}",  # fmt: skip
                     "ticks": ticks, "control_period_s": 1e-3}  # fmt: skip
    tele = scenario(walls)
    for warm in (time_ticks, time_bare):  # compile, fill caches
        warm(tele, 500)
    results["substeps"] = tele.substeps
    results["bare"] = summary(time_bare(tele, ticks))
    results["tick"] = summary(time_ticks(tele, ticks))
    results["contacts"] = len(tele.state.contacts)
    results["walls"] = walls
    for n in (1, 8):
        other = scenario(n)
        time_ticks(other, 500)
        results[f"tick_{n}_walls"] = summary(time_ticks(other, ticks))
    results["ratio"] = results["tick"]["median_us"] / results["bare"]["median_us"]
    if realtime > 0:
        results["realtime_factor_5khz"] = realtime_factor(realtime)
    return results


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(
        prog="python -m teleop_core.bench", description=__doc__.split("\n")[0]
    )
    p.add_argument(
        "--ticks", type=int, default=20_000, help="ticks per measurement (default 20000)"
    )
    p.add_argument("--walls", type=int, default=4, help="walls in the main measurement (default 4)")
    p.add_argument("--realtime", type=float, default=0.0, metavar="SECONDS",
                   help="also run this long at T = 0.2 ms and report the real-time factor")  # fmt: skip
    p.add_argument("--json", action="store_true", help="print the results as JSON")
    args = p.parse_args(argv)
    if args.ticks < 100 or not 1 <= args.walls <= 16:
        p.error("--ticks must be at least 100 and --walls in 1..16")
    r = run(args.ticks, args.walls, args.realtime)
    if args.json:
        print(json.dumps(r, indent=2))
    else:
        print(f"machine: {r['machine']}; T = 1 ms, {r['substeps']} physics substeps per tick")
        rows = [("(a) bare mj_step", r["bare"]), (f"(b) tick, {r['walls']} walls", r["tick"]),
                ("(c) tick, 1 wall", r["tick_1_walls"]), ("(c) tick, 8 walls", r["tick_8_walls"])]  # fmt: skip
        print(f"{'':24} {'median us':>10} {'p99 us':>10} {'ticks/s':>10}")
        for name, row in rows:
            print(
                f"{name:24} {row['median_us']:10.1f} {row['p99_us']:10.1f} {row['ticks_per_s']:10.0f}"
            )
        print(f"slave contacts in (b): {r['contacts']}; p99 tick = "
              f"{r['tick']['p99_us'] / 10:.1f}% of the 1 ms control period")  # fmt: skip
        if "realtime_factor_5khz" in r:
            print(
                f"real-time factor at T = 0.2 ms (5 kHz), {args.realtime:g} s: {r['realtime_factor_5khz']:.2f}"
            )
        print(f"tick/bare ratio: {r['ratio']:.2f}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
