"""``python -m teleop_core.studies.soak``: a long headless run with everything changing at random.

Simulates ``--minutes`` (default 10) of operation: the hand target wanders toward random
goals, walls of random size and kind appear, move and disappear (into the slave too),
and the orientation and redundancy modes switch. It checks every state for NaN, and
prints the largest Lyapunov function and energy put in, the safe stops, the limits seen,
and the process's resident memory after warm-up and at the end. ``--json`` for the
figures alone; ``--seed``. The schedule is in simulated seconds, so a seed gives the
same commands at every ``--control-period``; each safe stop is listed with what the
slave was doing (``trips``). ``--rerun 0.5e-3,0.25e-3`` also reruns each trip from the
wall event before it (a forked copy of the loop, POSIX only) at those periods and at
the soak's own, with the watchdog watching but not stopping, and gives the energy made
in each (the largest rise of the watched X above its running minimum, no leak): a
sampling effect shrinks with T, a gap in the bookkeeping does not.
"""

from __future__ import annotations

import argparse
import json
import os
import re
import resource
import shutil
import sys
import tempfile
import time
from typing import Any

import numpy as np

from teleop_core.kernel.safety import Watchdog
from teleop_core.loop.state import State
from teleop_core.loop.teleoperator import ORIENTATIONS, REDUNDANCIES, Teleoperator

WALL_EVERY = 4.0  # s between two wall events


def rss_mb() -> float:
    """The resident set size now (MB), from /proc where there is one."""
    try:
        with open("/proc/self/statm") as f:
            return int(f.read().split()[1]) * resource.getpagesize() / 1e6
    except OSError:
        return resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1e3


class _Script:
    """The soak's commands, by simulated time: one ``tick(t, T)`` per control tick."""

    def __init__(self, tele: Teleoperator, seed: int) -> None:
        self.tele, self.rng = tele, np.random.default_rng(seed)
        s = tele.state
        self.p0, self.q0 = s.hand_target_position.copy(), s.hand_target_wxyz.copy()
        self.tool = s.slave.tool_position
        self.target, self.goal = self.p0.copy(), self.p0.copy()

    def tick(self, t: float, T: float) -> None:
        tele, rng = self.tele, self.rng

        def at(period: float) -> bool:  # t is a whole number of periods
            return abs(t / period - round(t / period)) * period < 0.5 * T

        if at(1.5):
            self.goal = self.p0 + rng.uniform([-0.12, -0.12, -0.12], [0.12, 0.12, 0.08])
        if at(0.01):  # 3 mm toward the goal every 10 ms: 0.3 m/s
            gap = self.goal - self.target
            d = float(np.linalg.norm(gap))
            self.target = self.target + (gap if d < 0.003 else gap * (0.003 / d))
            tele.set_hand_target(self.target, self.q0)
        if at(WALL_EVERY):  # a wall appears, moves or goes
            walls, tool = tele.walls, self.tool
            choice = rng.integers(3) if walls else 0
            if choice == 0 and len(walls) < 6:
                tele.add_wall(
                    tool + rng.uniform(-0.4, 0.4, 3),
                    rng.uniform(0.05, 0.6, 3),
                    kind=str(rng.choice(["environment", "artificial"])),
                    covers=str(rng.choice(["tool", "arm"])),
                )
            elif choice == 1 and walls:
                tele.set_wall(int(rng.choice(list(walls))), center=tool + rng.uniform(-0.4, 0.4, 3))
            elif walls:
                tele.remove_wall(int(rng.choice(list(walls))))
        if at(7.0):
            tele.set_mode(
                orientation=str(rng.choice(ORIENTATIONS.names)),
                redundancy=str(rng.choice(REDUNDANCIES.names)),
            )
        tele.step()


class _Observer(Watchdog):
    """A watchdog that never stops the loop and keeps every X it is shown."""

    def __init__(self) -> None:
        super().__init__(threshold=float("inf"), relative=0.0, leak=0.0)
        self.X: list[float] = []

    def check(self, X: float, dt: float, energy: float = 0.0) -> bool:
        self.X.append(X)
        super().check(X, dt, energy)
        return False


def _made(script: _Script, t0: float, t1: float, T: float) -> float:
    """Run ``script`` from ``t0`` to ``t1`` at period ``T``; the energy made (J)."""
    script.tele.set_control_period(T)
    script.tele._data.watchdog = observer = _Observer()
    for k in range(round((t1 - t0) / T)):
        script.tick(t0 + k * T, T)
    X = np.array(observer.X)
    return float(np.max(X - np.minimum.accumulate(X))) if X.size else 0.0


class _Checkpoint:
    """A forked copy of the loop, waiting to rerun a trip (or to be let go)."""

    def __init__(self, script: _Script, t: float, periods: tuple[float, ...], folder: str) -> None:
        self.t, read, self._write = t, *os.pipe()
        self.pid = os.fork()
        if self.pid:
            os.close(read)
            return
        os.close(self._write)
        message = os.read(read, 64).decode()
        try:
            if message:
                t_trip = float(message)
                made = [self._fork_made(script, t, t_trip + 0.5, T, folder) for T in periods]
                with open(os.path.join(folder, f"{t_trip:.3f}.json"), "w") as f:
                    json.dump(made, f)
        finally:
            os._exit(0)

    @staticmethod
    def _fork_made(script: _Script, t0: float, t1: float, T: float, folder: str) -> float:
        """``_made`` in a copy of this copy, so that every period starts from the same state."""
        path = os.path.join(folder, f"{t1:.3f}-{T:g}.json")
        pid = os.fork()
        if pid == 0:
            try:
                with open(path, "w") as f:
                    json.dump(_made(script, t0, t1, T), f)
            finally:
                os._exit(0)
        os.waitpid(pid, 0)
        with open(path) as f:
            return json.load(f)

    def send(self, t_trip: float | None) -> None:
        os.write(self._write, b"" if t_trip is None else f"{t_trip:.6f}".encode())
        os.close(self._write)


def soak(
    minutes: float,
    seed: int = 0,
    warm_up: float = 30.0,
    control_period: float = 1e-3,
    rerun: tuple[float, ...] = (),
) -> dict[str, Any]:
    tele = Teleoperator(control_period=control_period)
    script = _Script(tele, seed)
    T = tele.control_period
    periods = (T, *rerun)
    folder = tempfile.mkdtemp(prefix="soak-") if rerun else ""
    ticks, looks, walls_at = round(minutes * 60.0 / T), round(0.05 / T), round(WALL_EVERY / T)
    peak_L = peak_E = 0.0
    stops, rss_warm = 0, None
    trips: list[dict[str, Any]] = []
    limits: set[str] = set()
    waiting: list[_Checkpoint] = []
    sent: list[_Checkpoint] = []
    start = time.perf_counter()
    for k in range(ticks):
        t = k * T
        if rerun and k % walls_at == 0:  # a copy from before each wall event
            for old in waiting:
                old.send(None)
            waiting = [_Checkpoint(script, t, periods, folder)]
        script.tick(t, T)
        if tele.safe_stop and len(trips) == stops:  # just stopped: what was the slave doing?
            trips.append(_trip(tele.state, (k // walls_at) * WALL_EVERY))
            if waiting:
                waiting[0].send(tele.time)
                sent.append(waiting.pop())
        if k % looks == 0:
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
    for old in waiting:
        old.send(None)
    for c in (*waiting, *sent):
        os.waitpid(c.pid, 0)
    for trip in trips:
        path = os.path.join(folder, f"{trip['t_s']:.3f}.json")
        if rerun and os.path.exists(path):
            with open(path) as f:
                trip["made_J_at"] = dict(zip([f"{p:g}" for p in periods], json.load(f)))
    if rerun:
        shutil.rmtree(folder, ignore_errors=True)
    return {
        "simulated_s": ticks * T,
        "wall_s": time.perf_counter() - start,
        "nan": False,
        "peak_lyapunov_J": peak_L,
        "peak_energy_in_J": peak_E,
        "control_period_s": T,
        "safe_stops": stops,
        "trips": trips,
        "limits_seen": sorted(limits),
        "rss_after_warm_up_mb": rss_warm,
        "rss_end_mb": rss_end,
        "rss_growth_mb": None if rss_warm is None else rss_end - rss_warm,
    }


def _trip(s: State, wall_event: float) -> dict[str, Any]:
    """What the loop was doing when it safe-stopped (the snapshot of that tick)."""
    made = re.search(r"made ([0-9.e+-]+) J", s.safe_stop or "")
    return {
        "t_s": round(s.time, 3),
        "made_J": float(made.group(1)) if made else None,
        "since_wall_event_s": round(s.time - wall_event, 3),
        "deepest_mm": round(1e3 * max(s.contact_depths, default=0.0), 1),
        "walls_touched": len({c.wall_id for c in s.contacts}),
        "qd_slave_max_rad_s": round(float(np.abs(s.slave.qd).max()), 2),
        "modes": [s.orientation, s.redundancy],
    }


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(prog="teleop-study soak", description=__doc__.split("\n")[0])
    p.add_argument("--minutes", type=float, default=10.0, help="simulated minutes (default 10)")
    p.add_argument("--seed", type=int, default=0)
    p.add_argument("--control-period", type=float, default=1e-3, help="T in s (default 1e-3)")
    p.add_argument("--rerun", default="", help="periods (s, comma-separated) to rerun trips at")
    p.add_argument("--warm-up", type=float, default=30.0, help="simulated s before RSS is read")
    p.add_argument("--json", action="store_true", help="print the figures as JSON only")
    args = p.parse_args(argv)
    rerun = tuple(float(x) for x in args.rerun.split(",") if x.strip())
    result = soak(args.minutes, args.seed, args.warm_up, args.control_period, rerun)
    if args.json:
        print(json.dumps(result))
    else:
        for key, value in result.items():
            print(f"{key:>22}: {value}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
