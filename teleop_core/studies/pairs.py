"""The paper's case 1 and case 2 on every pair of the arm library: ``python -m teleop_core.studies.pairs``.

Each pair runs with the gains it derives (``gains.for_arms``), its default mapping and
its slave's default redundancy mode (``law.modes.redundancy``):

- case 1, free space: the hand's target steps 5 cm and 20 deg; after 5 s the slave's
  error to the mapped master (mm, deg), and how much L rose in all while the target
  stood still, as a share of L(0) (read every 0.1 s);
- case 2, contact: a 5000 N/m table 2 cm under the slave's tool, the hand's target moved
  so that the mapped master goes 4 cm down, with the reflected-force clamp lifted (and a
  slave's passive joint driven); after 6 s the contact force (N) and the reflected force
  over ``force_ratio`` times it. The wall's damping is 200 N s/m, or half the slave's
  lightest Cartesian mass over T where that is less (a damper held over a period is
  unstable from 2 m / T).

``PASS`` is the issue's bar: within 1 mm and 0.5 deg, L rising by at most 0.5% of L(0),
and a ratio of 1 +/- 0.05 with the slave touching that wall only; no safe stop. The
tests (``tests/test_arm_pairs.py``) run the same functions.
"""

from __future__ import annotations

import argparse
import sys
from typing import Any, TypedDict

import numpy as np

from teleop_core.arms.figures import lightest_cartesian_mass
from teleop_core.arms.library import available, resolve
from teleop_core.law.modes import REDUNDANCIES
from teleop_core.law.walls import table_under
from teleop_core.loop.teleoperator import Teleoperator
from teleop_core.math import euler_parameters as ep
from teleop_core.studies.delay import gain_arguments

__all__ = ["Case1", "Case2", "case1", "case2", "main", "passes"]

STEP, TURN = 0.05, 20.0  # m and deg of case 1's step
PRESS = 0.04  # m, how far down case 2 sends the mapped master


class Case1(TypedDict):
    """``case1``'s figures."""

    error_mm: float
    error_deg: float
    L_rise: float  # over L(0)
    stop: str | None  # the safe stop's reason, if any


class Case2(TypedDict):
    """``case2``'s figures."""

    contact_N: float
    ratio: float  # the reflected force over force_ratio times the contact force
    only_the_wall: bool
    stop: str | None


def _made(master: str, slave: str, gains: dict[str, float] | None, **options: Any) -> Teleoperator:
    tele = Teleoperator(master=master, slave=slave, **options)
    if gains:
        tele.set_gains(**gains)
    return tele


def case1(
    master: str,
    slave: str,
    seconds: float = 5.0,
    gains: dict[str, float] | None = None,
    **options: Any,
) -> Case1:
    """Case 1 on a pair (see the module docstring); ``gains`` as ``set_gains`` takes
    them, ``options`` ``Teleoperator``'s (``redundancy=``, ...)."""
    tele = _made(master, slave, gains, actuate_wrist_roll=True, **options)
    s = tele.state
    direction = np.array([1.0, 1.0, -1.0]) / np.sqrt(3)
    half = np.radians(TURN) / 2
    axis = np.array([0.3, 1.0, 0.2]) / np.linalg.norm([0.3, 1.0, 0.2])
    turn = np.concatenate(([np.cos(half)], np.sin(half) * axis))
    tele.set_hand_target(
        s.hand_target_position + STEP * direction, ep.multiply(turn, s.hand_target_wxyz)
    )
    L0 = previous = tele.state.lyapunov
    rise = 0.0
    for _ in range(round(seconds / 0.1)):
        tele.step(round(0.1 / tele.control_period))
        L = tele.state.lyapunov
        rise += max(0.0, L - previous)
        previous = L
    e = tele.state.error
    return {
        "error_mm": 1e3 * float(np.linalg.norm(e[:3])),
        "error_deg": float(np.degrees(2 * np.arcsin(min(1.0, float(np.linalg.norm(e[3:])))))),
        "L_rise": rise / L0,
        "stop": tele.safe_stop,
    }


def case2(
    master: str,
    slave: str,
    seconds: float = 6.0,
    gains: dict[str, float] | None = None,
    **options: Any,
) -> Case2:
    """Case 2 on a pair (see the module docstring), ``gains`` and ``options`` as for
    ``case1``."""
    tele = _made(master, slave, gains, actuate_wrist_roll=resolve(slave).passive, **options)
    tele.set_limits(reflected_force=1000.0)
    plant, s = tele.plant, tele.state
    down = np.array([0.0, 0.0, -1.0])  # in the world
    damping = min(200.0, 0.5 * lightest_cartesian_mass(plant.slave) / tele.control_period)
    wall = tele.add_wall(
        *table_under(s.slave.tool_position, 0.02), stiffness=5000.0, damping=damping
    )
    move = tele.master_direction(down)  # the master's move that maps onto PRESS down
    tele.set_hand_target(
        s.hand_target_position + PRESS / tele.mapping.scale * move, s.hand_target_wxyz
    )
    tele.step(round(seconds / tele.control_period))
    s = tele.state
    contact = float(np.linalg.norm(s.contact_force))
    reflected = float(np.linalg.norm(s.reflected_wrench[:3]))
    return {
        "contact_N": contact,
        "ratio": reflected / (tele.force_ratio * contact) if contact > 0 else 0.0,
        "only_the_wall": all(c.wall_id == wall for c in s.contacts) and bool(s.contacts),
        "stop": tele.safe_stop,
    }


def passes(one: Case1, two: Case2) -> tuple[bool, bool]:
    """Whether case 1 and case 2 meet the issue's bar (the module docstring)."""
    first = (
        one["error_mm"] < 1.0
        and one["error_deg"] < 0.5
        and one["L_rise"] <= 0.005
        and one["stop"] is None
    )
    second = abs(two["ratio"] - 1.0) <= 0.05 and two["only_the_wall"] and two["stop"] is None
    return first, second


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(prog="teleop-study pairs", description=__doc__.splitlines()[0])
    p.add_argument("--masters", nargs="+", default=list(available()), metavar="ARM")
    p.add_argument("--slaves", nargs="+", default=list(available()), metavar="ARM")
    p.add_argument(
        "--seconds",
        type=float,
        default=5.0,
        help="how long case 1 runs before its error is read (default 5)",
    )
    p.add_argument("--redundancy", choices=REDUNDANCIES, help="the slave's, for every pair")
    p.add_argument(
        "--gain",
        action="append",
        default=[],
        metavar="NAME=VALUE",
        help="a gain other than the pair's derived one; repeatable",
    )
    args = p.parse_args(argv)
    gains = gain_arguments(p, args.gain)
    options = {"redundancy": args.redundancy} if args.redundancy else {}
    print("| master | slave | case 1: error mm, deg, L rise | case 2: contact N, ratio | |")
    print("|---|---|---|---|---|")
    for master in args.masters:
        for slave in args.slaves:
            try:
                one = case1(master, slave, args.seconds, gains, **options)
                two = case2(master, slave, gains=gains, **options)
            except ValueError as err:
                print(f"| {master} | {slave} | refused: {err} | | |")
                continue
            ok1, ok2 = passes(one, two)
            verdict = "pass" if ok1 and ok2 else "FAIL case " + "1" * (not ok1) + "2" * (not ok2)
            stops = "; ".join(s.split(":")[0] for s in (one["stop"], two["stop"]) if s)
            where = "" if two["only_the_wall"] else " (not the tool alone)"
            print(
                f"| {master} | {slave} | {one['error_mm']:.3f}, {one['error_deg']:.3f}, "
                f"{one['L_rise']:.2g} | {two['contact_N']:.2f}, {two['ratio']:.3f}{where} | "
                f"{verdict}{f' ({stops})' if stops else ''} |",
                flush=True,
            )
    return 0


if __name__ == "__main__":
    sys.exit(main())
