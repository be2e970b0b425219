"""The runner's backends timed on one study: ``teleop-study runner`` (``python -m
teleop_core.studies.timing``).

One ``side`` x ``side`` Z-width (``teleop_core.studies.zwidth``, 2 s walls at T = 1 ms) on
each backend of ``teleop_core.studies.runner`` in turn: the wall time of each, whether each
gave the first one's results, and its speed-up over serial (``bench --study SIDE`` prints
the same).
"""

from __future__ import annotations

import argparse
import time
from collections.abc import Iterable
from typing import Any, TypedDict

import mujoco

from teleop_core.studies import zwidth
from teleop_core.studies.runner import BACKENDS, Progress, cores, run

__all__ = ["BackendTimes", "main", "time_backends"]


class _Times(TypedDict):
    runs: int
    cores: int
    seconds: dict[str, float]  # a backend's wall time
    identical: dict[str, bool]  # whether it gave the first backend's results
    missing: dict[str, str]  # a backend that could not run: why


class BackendTimes(_Times, total=False):
    """``time_backends``' figures; the last two when serial ran."""

    ms_a_run: float
    speedup: dict[str, float]  # over serial


def time_backends(
    side: int = 30,
    backends: Iterable[str] = BACKENDS,
    address: str | None = None,
    progress: Progress = True,
) -> BackendTimes:
    """One ``side`` x ``side`` Z-width (2 s walls at T = 1 ms) on each backend in turn: the
    wall time of each, whether each gave the first one's results, and its speed-up over
    serial. A backend that cannot run (Ray not installed) is reported, not timed."""
    tasks = zwidth.tasks(zwidth.grid(side, side))
    out: BackendTimes = {
        "runs": len(tasks),
        "cores": cores(),
        "seconds": {},
        "identical": {},
        "missing": {},
    }
    first: list[Any] | None = None
    for backend in backends:
        start = time.perf_counter()
        try:
            results = run(zwidth.run_wall, tasks, backend, address=address, progress=progress)
        except RuntimeError as err:
            out["missing"][backend] = str(err)
            continue
        out["seconds"][backend] = time.perf_counter() - start
        first = results if first is None else first
        out["identical"][backend] = results == first
    wall = out["seconds"]
    if "serial" in wall:
        out["ms_a_run"] = 1e3 * wall["serial"] / len(tasks)
        out["speedup"] = {b: wall["serial"] / t for b, t in wall.items() if b != "serial"}
    return out


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(
        prog="teleop-study runner",
        description="Time one 900-run Z-width study (30 x 30 walls) "
        "on each backend, check that they agree, and estimate a "
        "100 000-run study on 64 cores.",
    )
    p.add_argument("--backends", nargs="+", choices=BACKENDS, default=list(BACKENDS))
    p.add_argument("--grid", type=int, default=30, help="walls per side (default 30)")
    p.add_argument("--address", default=None, help="a Ray cluster to join (default: start one)")
    args = p.parse_args(argv)
    print(f"Z-width, {args.grid**2} runs, MuJoCo {mujoco.__version__}, {cores()} cores")
    r = time_backends(args.grid, args.backends, args.address)
    for backend, why in r["missing"].items():
        print(f"{backend:>7}: {why}")
    for backend, seconds in r["seconds"].items():
        same = "identical to the first" if r["identical"][backend] else "DIFFERENT from the first"
        print(
            f"{backend:>7}: {seconds:7.1f} s wall, {1e3 * seconds / r['runs']:6.1f} ms a run; "
            f"{same}"
        )
    if "speedup" in r:
        for backend, ratio in r["speedup"].items():
            print(f"{backend} speed-up over serial: {ratio:.2f}x")
        minutes = 100_000 * r["ms_a_run"] / 1e3 / 64 / 60
        print(
            f"100 000 such runs on 64 cores at {r['ms_a_run']:.1f} ms a run: "
            f"{minutes:.1f} min at perfect scaling (a run's cost grows with its "
            "simulated seconds)"
        )
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
