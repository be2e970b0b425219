"""``python -m teleop_core.studies.bench``: what the public ``Teleoperator.step()`` costs against the bare physics.

Each mode (row) has its own scene: the defaults at T = 1 ms with 4 walls, the slave
resting on one (a table under its tool) except in free space, settled for 1 s. A row
times, tick by tick, what a user runs: ``step()``, plus the ``state`` a 30 Hz display
reads every 33rd tick (so the p99 is a tick that builds a snapshot); the limits and the
watchdog are on, as always. Against it, in blocks taking turns with it in the same run
(a busy machine slows both alike): that scene's bare plant, ``mujoco.mj_step`` on the
same model and walls with one control period's substeps, from the loop's state and
torques, no control. Rows (``MODES``): the defaults (Euler parameters, eq 15 with the
elbow's height held within reach) in free space and on the table; an artificial wall
ahead that the command presses on; ``orientation="euler_angles"``; eq 15 as the paper
has it (``redundancy="elbow"``); ``redundancy="null_space"``; redundancy off;
``clutch(True)``; all but the first on the table; and a channel of 10 ms each way, 1 ms
jitter and 1% loss, in free space with the energy watchdog off (the limits on): the
paper's coupling is not passive across a delay, and at 10 ms it makes energy even there:
with the watchdog turned on after the 1 s settle, the scene safe-stopped at t = 1.22 s
(this machine, MuJoCo 4.1.0); then the passivity schemes across 100 ms, 1 ms jitter and
1% loss, on the table with the watchdog on (``tdpa``, ``wave``).

Between those blocks, one ``step(BLOCK)`` (200 ticks, no state read: a headless
script's call) timed whole, per tick. A row: median and p99 us per tick of ``step()``, the
median per tick inside ``step(200)``, the bare step's median, x bare (the medians' ratios),
the slave's environment contacts, the artificial walls' force on the command (N); a scene
not as described stops the run. Then the default's ratio and p99 against the period, and
last ``tick/bare ratio (worst mode): X.XX``. ``--plant``: what the bare step spends on
what the scene never uses (MuJoCo's collision detection: no geom has contype or
conaffinity, the walls are the controller's; the 12 wall slots of 16 left parked).
``--check``: the same scenes timed again with ``timeit`` in CPU time (the median of means
of 100 calls, one round of every mode every ``CHECK_EVERY`` blocks, in the same minutes
as the rows): each mode's step and bare step, and their ratio against the row's.
Then what the command journal (``loop_recording``) costs a tick when a hand target is
set before every step (``bench_checks.recording_cost``). ``--realtime S``: S s at
T = 0.2 ms (5 kHz), headless, through ``step(n)`` as fast as it goes: the real-time
factor. ``--json``: everything, with the machine and versions.
The timings are of this machine, now: run it, do not assert it.
"""

from __future__ import annotations

import argparse
import copy
import json
import os
import platform
import sys
import time
from typing import Any

import mujoco
import numba
import numpy as np

from teleop_core.loop.teleoperator import Teleoperator
from teleop_core.studies.bench_checks import (
    check,
    check_calls,
    plant_features,
    realtime_factor,
    recording_cost,
    timeit_each,
)
from teleop_core.studies.timing import time_backends

SNAPSHOT_EVERY = 33  # ticks between two state reads at 1 kHz: a 30 Hz display
BLOCK = 200  # ticks per interleaved block of one mode's loop, then of its bare step
CHECK_EVERY, CHECK_CALLS = 3, 100  # ``--check``: blocks between its rounds; calls a mean
RESYNC = 100  # bare steps between two copies of the loop's state (held torques drift)
DEFAULT = "default contact"
# name: (Teleoperator options, on the table, artificial wall, clutch, energy watchdog on)
Mode = tuple[dict[str, Any], bool, bool, bool, bool]
MODES: dict[str, Mode] = {
    "default free": ({}, False, False, False, True),
    "default contact": ({}, True, False, False, True),
    "artificial wall": ({}, True, True, False, True),
    "euler angles": ({"orientation": "euler_angles"}, True, False, False, True),
    "eq 15": ({"redundancy": "elbow"}, True, False, False, True),
    "null space": ({"redundancy": "null_space"}, True, False, False, True),
    "redundancy off": ({"redundancy": "off"}, True, False, False, True),
    "clutch": ({}, True, False, True, True),
    "channel 10 ms": (
        {"channel": {"delay": 0.01, "jitter": 0.001, "loss": 0.01}},
        False,
        False,
        False,
        False,
    ),  # its limit cycle would safe-stop the loop (the module)
    "tdpa 100 ms": (
        {"channel": {"delay": 0.1, "jitter": 0.001, "loss": 0.01, "scheme": "tdpa"}},
        True,
        False,
        False,
        True,
    ),
    "wave 100 ms": (
        {"channel": {"delay": 0.1, "jitter": 0.001, "loss": 0.01, "scheme": "wave"}},
        True,
        False,
        False,
        True,
    ),
}
# walls around the slave that it never reaches, m from the tool: ahead, left, right
AROUND = ([0.5, 0.0, 0.0], [0.0, 0.5, 0.0], [0.0, -0.5, 0.0])


def build(mode: str, control_period: float = 1e-3, **options: Any) -> Teleoperator:
    """``mode``'s scene with 4 walls, settled for 1 s: a table 1 cm under the tool that the
    hand presses the slave onto (10 cm under, untouched, in free space), an artificial
    wall 5 cm ahead of the tool that the command presses on (artificial wall only), and
    walls around the slave that it never reaches."""
    kwargs, table, artificial, clutch, watchdog = MODES[mode]
    tele = Teleoperator(control_period=control_period, **kwargs, **options)
    if not watchdog:
        tele.set_limits(watchdog=False)
    s = tele.state
    tool = s.slave.tool_position  # world, m
    tele.add_wall(tool + [0.0, 0.0, -0.06 if table else -0.15], [0.4, 0.4, 0.1])
    push = np.array([0.0, 0.0, -0.03 if table else 0.0])
    if artificial:
        tele.add_wall(tool + [0.075, 0.0, 0.0], [0.05, 0.5, 0.5], kind="artificial")
        push[0] = 0.1  # the hand 10 cm ahead: the mapped master 5 cm into the wall
    for offset in AROUND[1 if artificial else 0 :]:
        tele.add_wall(tool + offset, [0.2, 0.2, 0.2])
    tele.set_hand_target(s.hand_target_position + push, s.hand_target_wxyz)
    tele.step(int(round(1.0 / control_period)))
    if clutch:
        tele.clutch(True)
        tele.step(int(round(0.2 / control_period)))
    facts = scene_facts(tele)
    if (facts["contacts"] > 0) != table or (facts["artificial_force_N"] > 0) != artificial:
        raise RuntimeError(f"the {mode!r} scene is not as meant: {facts}")
    return tele


def scene_facts(tele: Teleoperator) -> dict[str, float]:
    s, walls = tele.state, tele.walls
    return {
        "contacts": sum(walls[c.wall_id].kind == "environment" for c in s.contacts),
        "contact_force_N": float(np.linalg.norm(s.contact_force)),
        "artificial_force_N": float(np.linalg.norm(s.artificial_wrench[:3])),
        "walls": len(walls),
        "mujoco_contacts": int(tele.plant.data.ncon),
    }


def time_ticks(tele: Teleoperator, out: np.ndarray, first: int) -> None:
    """Wall time (s) of each tick into ``out``; the state read on every SNAPSHOT_EVERY-th,
    counted from tick ``first``."""
    clock = time.perf_counter
    for i in range(out.size):
        t0 = clock()
        tele.step()
        if (first + i) % SNAPSHOT_EVERY == 0:
            tele.state  # noqa: B018 - the display's read
        out[i] = clock() - t0


def time_bare(tele: Teleoperator, d: mujoco.MjData, out: np.ndarray) -> None:
    """Wall time (s) of ``mj_step`` over one control period's substeps into ``out``, on
    ``d`` started at the loop's state and torques."""
    m, src, n = tele.plant.model, tele.plant.data, tele.substeps
    clock, step = time.perf_counter, mujoco.mj_step
    for i in range(out.size):
        if i % RESYNC == 0:
            mujoco.mj_copyData(d, m, src)
        t0 = clock()
        step(m, d, n)
        out[i] = clock() - t0


def time_batch(tele: Teleoperator, out: np.ndarray, at: int) -> None:
    """Wall time (s) per tick of one ``step(BLOCK)``, as a headless script runs the loop,
    into ``out[at]``."""
    t0 = time.perf_counter()
    tele.step(BLOCK)
    out[at] = (time.perf_counter() - t0) / BLOCK


def stats(samples: np.ndarray) -> tuple[float, float]:
    return float(np.median(samples) * 1e6), float(np.percentile(samples, 99) * 1e6)


def measure(
    teles: dict[str, Teleoperator], ticks: int, timeit_check: bool = False
) -> tuple[dict[str, dict[str, float]], dict[str, dict[str, float]] | None]:
    """Every mode's ticks and bare steps, in blocks taking turns: the rows; and with
    ``timeit_check``, every ``CHECK_EVERY`` blocks one ``timeit`` mean of ``CHECK_CALLS``
    calls of each too (``--check``'s figures, else None)."""
    tick = {name: np.empty(ticks) for name in teles}
    bare = {name: np.empty(ticks) for name in teles}
    blocks = -(-ticks // BLOCK)
    batch = {name: np.empty(blocks) for name in teles}
    datas = {name: copy.copy(tele.plant.data) for name, tele in teles.items()}
    for name, tele in teles.items():  # compile, fill caches
        time_ticks(tele, np.empty(300), 0)
        time_bare(tele, datas[name], np.empty(300))
        time_batch(tele, np.empty(1), 0)
    calls = check_calls(teles) if timeit_check else {}
    samples: dict[tuple[str, str], list[float]] = {key: [] for key in calls}
    for block, start in enumerate(range(0, ticks, BLOCK)):
        part = slice(start, min(start + BLOCK, ticks))
        for name, tele in teles.items():
            time_ticks(tele, tick[name][part], start)
            time_batch(tele, batch[name], block)
            time_bare(tele, datas[name], bare[name][part])
        if calls and block % CHECK_EVERY == 0:  # in the same minutes as the rows
            for key, us in timeit_each(calls, CHECK_CALLS, 1).items():
                samples[key].append(us)
    rows: dict[str, dict[str, float]] = {}
    for name, tele in teles.items():
        (med, p99), (bare_med, bare_p99) = stats(tick[name]), stats(bare[name])
        in_batch = float(np.median(batch[name]) * 1e6)
        rows[name] = {
            "median_us": med,
            "p99_us": p99,
            "bare_median_us": bare_med,
            "bare_p99_us": bare_p99,
            "ratio": med / bare_med,
            "batch_us": in_batch,
            "batch_ratio": in_batch / bare_med,
            **scene_facts(tele),
        }
    return rows, (check(samples, teles) if calls else None)


def run(
    ticks: int = 20_000, realtime: float = 0.0, plant: bool = False, timeit_check: bool = False
) -> dict[str, Any]:
    teles = {name: build(name) for name in MODES}
    rows, checked = measure(teles, ticks, timeit_check)
    worst = max(rows, key=lambda k: rows[k]["ratio"])
    worst_batch = max(rows, key=lambda k: rows[k]["batch_ratio"])
    r = {
        "machine": f"{platform.machine()}, {os.cpu_count()} cores, {platform.system()}",
        "python": f"{platform.python_implementation()} {platform.python_version()}",
        "mujoco": mujoco.__version__,
        "numba": numba.__version__,
        "ticks": ticks,
        "control_period_s": teles[DEFAULT].control_period,
        "substeps": teles[DEFAULT].substeps,
        "snapshot_every": SNAPSHOT_EVERY,
        "modes": rows,
        "default_mode": DEFAULT,
        "worst_mode": worst,
        "worst_ratio": rows[worst]["ratio"],
        "batch": BLOCK,
        "worst_batch_mode": worst_batch,
        "worst_batch_ratio": rows[worst_batch]["batch_ratio"],
    }
    if plant:
        r["plant"] = plant_features(teles[DEFAULT], build(DEFAULT, max_walls=4))
    if checked is not None:
        r["check"] = checked
    r["recording"] = recording_cost(build(DEFAULT), min(ticks, 4000))
    if realtime > 0:
        factor = realtime_factor(build(DEFAULT, 0.2e-3), realtime)  # 5 kHz
        r["realtime_s"], r["realtime_factor_5khz"] = realtime, factor
    return r


def report(r: dict[str, Any]) -> None:
    print(f"machine: {r['machine']}; {r['python']}, mujoco {r['mujoco']}, numba {r['numba']}")
    print(
        f"T = 1 ms, {r['substeps']} physics substeps per tick, 4 walls, the state read every "
        f"{r['snapshot_every']} ticks; {r['ticks']} ticks per mode"
    )
    n = r["batch"]
    print(f"step() per tick; step({n}) per tick, no state read; the bare step; their ratios")
    print(
        f"{'mode':16} {'median us':>9} {'p99 us':>8} {f'step({n})':>9} {'bare us':>8} "
        f"{'x bare':>7} {f'x ({n})':>7} {'contacts':>8} {'artificial N':>12}"
    )
    for name, row in r["modes"].items():
        print(
            f"{name:16} {row['median_us']:9.1f} {row['p99_us']:8.1f} {row['batch_us']:9.1f} "
            f"{row['bare_median_us']:8.1f} {row['ratio']:7.2f} {row['batch_ratio']:7.2f} "
            f"{row['contacts']:8d} {row['artificial_force_N']:12.1f}"
        )
    d = r["modes"][r["default_mode"]]
    print(
        f"{r['default_mode']}: x{d['ratio']:.2f} bare; median {d['median_us'] / 10:.1f}%, "
        f"p99 {d['p99_us'] / 10:.1f}% of the 1 ms control period"
    )
    print(
        f"inside step({n}): x{d['batch_ratio']:.2f} bare ({r['default_mode']}), "
        f"worst x{r['worst_batch_ratio']:.2f} ({r['worst_batch_mode']})"
    )
    if "plant" in r:
        p = r["plant"]
        print("plant (CPU time, the best of 40 means of 100 bare steps, taking turns):")
        print(
            f"  {p['geoms']} geoms (per group {p['geoms_per_group']}), "
            f"{p['colliding_geoms']} with contype or conaffinity, "
            f"{p['pairs_passing_filter']} pairs MuJoCo's filter lets through"
        )
        for k, us in p["step_us"].items():
            print(f"  bare step, {k:14} {us:6.1f} us ({p['share_saved'][k]:+.1%} saved)")
        c = p["mj_collision_us"]
        print(
            f"  mj_collision alone {c['on']:.2f} us a call ({c['off']:.2f} off): "
            f"{p['collision_share']:.1%} of the step; collision off: qpos differs by "
            f"{p['max_qpos_difference_off']:g} over 2 s, MuJoCo contacts {p['max_ncon']}"
        )
    if "check" in r:
        print(
            "timeit check (CPU time, the median of means of 100 calls taken between the "
            "blocks, modes in turn; its x bare against the rows')"
        )
        for name, c in r["check"].items():
            med, ratio = r["modes"][name]["median_us"], r["modes"][name]["ratio"]
            print(
                f"  {name:16} {c['tick_us']:7.1f} us ({c['tick_us'] / med - 1:+.0%} vs the "
                f"median), bare {c['bare_us']:5.1f} us, x bare {c['ratio']:.2f} "
                f"({c['ratio'] / ratio - 1:+.0%})"
            )
    if "realtime_factor_5khz" in r:
        print(
            f"real-time factor at T = 0.2 ms (5 kHz), {r['realtime_s']:g} s: "
            f"{r['realtime_factor_5khz']:.2f}"
        )
    if "study" in r:
        st = r["study"]
        print(
            f"study ({st['runs']} Z-width runs, {st['cores']} cores): serial "
            f"{st['seconds']['serial']:.1f} s, local {st['seconds']['local']:.1f} s, "
            f"identical {st['identical']['local']}: local x{st['speedup']['local']:.2f} "
            "serial"
        )
    rec = r["recording"]
    print(
        f"recording ({r['default_mode']}, a hand target before every step()): "
        f"{rec['journaled_us']:.1f} us a tick journaled, {rec['unjournaled_us']:.1f} us not: "
        f"{rec['share']:+.1%} of a tick; the journal alone {rec['journal_us']:.2f} us a "
        f"command: at a drag's 60 a second, "
        f"{0.06 * rec['journal_us'] / r['modes'][DEFAULT]['median_us']:.1%} of a tick"
    )
    print(f"tick/bare ratio (worst mode): {r['worst_ratio']:.2f}")


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(prog="teleop-bench", description=__doc__.split("\n")[0])
    p.add_argument("--ticks", type=int, default=20_000, help="ticks per mode (default 20000)")
    p.add_argument(
        "--realtime",
        type=float,
        default=0.0,
        metavar="SECONDS",
        help="also run this long at T = 0.2 ms and report the real-time factor",
    )
    p.add_argument(
        "--plant",
        action="store_true",
        help="also measure what the bare step spends on features the scene never uses",
    )
    p.add_argument("--check", action="store_true", help="also time every mode with timeit")
    p.add_argument(
        "--study",
        type=int,
        default=0,
        metavar="SIDE",
        help="also time a SIDE x SIDE Z-width study serial and on every core "
        "(teleop_core.studies.runner; 30: the README's 900 runs, some 2.5 min here)",
    )
    p.add_argument(
        "--json",
        nargs="?",
        const="-",
        metavar="PATH",
        help="print the results as JSON instead; with a PATH, print the report "
        "and write the JSON there",
    )
    args = p.parse_args(argv)
    if args.ticks < 100:
        p.error("--ticks must be at least 100")
    if args.study < 0:
        p.error("--study must be a number of walls a side, or 0")
    r = run(args.ticks, args.realtime, args.plant, args.check)
    if args.study:
        r["study"] = time_backends(args.study, ("serial", "local"), progress=False)
    if args.json == "-":
        print(json.dumps(r, indent=2))
        return 0
    report(r)
    if args.json:
        with open(args.json, "w") as f:
            json.dump(r, f, indent=2)
    return 0


if __name__ == "__main__":
    sys.exit(main())
