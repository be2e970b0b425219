"""``python -m teleop_core.studies.delay``: the loop across a delay, pressing on a table.

For each one-way delay (``--delays``, ms) and each scheme of the channel
(``channel.SCHEMES``), the same experiment twice: the hand's target 3 cm into a
5000 N/m table under the slave's tool for ``--press`` s (20), then 5 cm above the
start for ``--lift`` s (5). Once with the energy watchdog off (the limits on), for what
the loop does; once as a user runs it, with the watchdog on, for whether and when it
stops the loop. A row:

- ``motion``: the slave's fastest joint over the last 2 s of the press, rad/s; the
  loop is ``settled`` below 0.05 and ``oscillates`` above (it never diverges far: the
  limits bound the torques and speeds);
- the peak and the steady contact force (N, the mean over the last 2 s of the press);
- ``felt / ratio x contact``: the force the operator feels over force_ratio times the
  contact force, both steady (1.0: the paper's transparency);
- ``drift``: the mapped master's distance from the slave's tool over the last second of
  the lift, mm;
- ``dissipated``: what the passivity controllers took out over the first run (J, the
  master's side's and the slave's; ``wave``: its drift correction's), and ``lowest
  observed``: the lowest energy their observers saw at any sample (J; a passive run
  never goes below zero; ``none`` has no observer);
- ``watchdog``: when the watchdog stopped the loop in the second run (to the 10 ms
  sample), or ``-``.

``--gain NAME=VALUE`` (repeatable) runs every case with that gain changed (``Gains``'
names: ``--gain K_vs_rot=15``). ``--png FILE`` draws the contact force against time
for each delay and scheme
(matplotlib, the ``study`` extra); ``--json`` prints the rows. The figures are of this
machine and this MuJoCo: the script prints both.
"""

from __future__ import annotations

import argparse
import json
import platform
import sys
from collections.abc import Iterable
from typing import Any, TypedDict

import mujoco
import numpy as np

from teleop_core.channel.schemes import SCHEMES
from teleop_core.law.gains import Gains
from teleop_core.loop.teleoperator import Teleoperator


class _Table(TypedDict):
    stiffness: float  # N/m
    below: float  # m under the tool
    size: tuple[float, float, float]  # m


DELAYS_MS = (0, 10, 50, 200, 500)
SAMPLE = 10  # ticks between two samples (10 ms)
TABLE: _Table = {"stiffness": 5000.0, "below": 0.06, "size": (0.4, 0.4, 0.1)}
PRESS, LIFT = 0.03, 0.05  # m: the hand's target into the table, then above the start
SETTLED = 0.05  # rad/s: the slave's fastest joint at rest
STEADY = 2.0  # s: the end of the press that the steady figures are of


def run(
    delay: float,
    scheme: str,
    watchdog: bool,
    press: float,
    lift: float,
    gains: dict[str, float] | None = None,
) -> dict[str, Any]:
    """One experiment (see the module): samples every ``SAMPLE`` ticks, and the stop;
    ``gains`` as ``Teleoperator.set_gains`` takes them (None: the defaults)."""
    tele = Teleoperator(channel={"delay": delay, "scheme": scheme})
    if gains:
        tele.set_gains(**gains)
    tele.set_limits(watchdog=watchdog)
    s = tele.state
    tele.add_wall(
        s.slave.tool_position - [0.0, 0.0, TABLE["below"]],
        TABLE["size"],
        stiffness=TABLE["stiffness"],
    )
    start, wxyz = s.hand_target_position.copy(), s.hand_target_wxyz.copy()
    tele.set_hand_target(start - [0.0, 0.0, PRESS], wxyz)
    rows: list[tuple[float, ...]] = []
    lifted = False
    ticks = round((press + lift) / tele.control_period)
    for k in range(0, ticks, SAMPLE):
        if not lifted and k * tele.control_period >= press:
            tele.set_hand_target(start + [0.0, 0.0, LIFT], wxyz)
            lifted = True
        tele.step(SAMPLE)
        s = tele.state
        observed = s.channel.observed if s.channel is not None else (0.0, 0.0)
        rows.append(
            (
                s.time,
                float(np.linalg.norm(s.contact_force)),
                float(np.linalg.norm(s.reflected_wrench[:3])),
                float(np.abs(s.slave.qd).max()),
                s.separation,
                min(observed),
            )
        )
        if s.safe_stop is not None:
            break
    channel = tele.state.channel
    return {
        "samples": np.array(rows),
        "safe_stop": tele.state.safe_stop,
        "force_ratio": tele.force_ratio,
        "dissipated": channel.dissipated if channel is not None else (0.0, 0.0),
    }


def gain_arguments(parser: argparse.ArgumentParser, items: Iterable[str]) -> dict[str, float]:
    """``--gain NAME=VALUE`` arguments as ``set_gains``' keywords, each checked by
    ``Gains``; a bad one ends the command with ``parser.error``."""
    gains: dict[str, float] = {}
    for item in items:
        name, _, value = item.partition("=")
        try:
            gains[name] = float(value)
        except ValueError:
            parser.error(f"--gain takes NAME=VALUE with a number, got {item!r}")
    named: dict[str, Any] = gains  # whatever the names: Gains refuses one it has not
    try:
        Gains(**named)
    except (TypeError, ValueError) as err:
        parser.error(f"--gain: {err}")
    return gains


def row(
    delay_ms: float, scheme: str, press: float, lift: float, gains: dict[str, float] | None = None
) -> dict[str, Any]:
    """Both runs of one delay and scheme, and their figures (see the module)."""
    free = run(delay_ms / 1e3, scheme, False, press, lift, gains)
    watched = run(delay_ms / 1e3, scheme, True, press, lift, gains)
    t, contact, felt, speed, gap, observed = free["samples"].T
    steady = (t > press - STEADY) & (t <= press)
    last = t > press + lift - 1.0
    contact_steady = float(contact[steady].mean())
    felt_ratio = (
        float(felt[steady].mean() / (free["force_ratio"] * contact_steady))
        if contact_steady > 0.1
        else float("nan")
    )
    motion = float(speed[steady].max())
    stop = watched["safe_stop"]
    return {
        "delay_ms": delay_ms,
        "scheme": scheme,
        "motion": motion,
        "settled": motion < SETTLED,
        "contact_peak_N": float(contact[t <= press].max()),
        "contact_steady_N": contact_steady,
        "felt_over_ratio_contact": felt_ratio,
        "drift_mm": 1e3 * float(gap[last].mean()),
        "dissipated_J": list(free["dissipated"]),
        "lowest_observed_J": float(observed.min()),
        "watchdog_stop_s": float(watched["samples"][-1, 0]) if stop else None,
        "watchdog_reason": stop.split(":")[0] if stop else None,
        "series": {"t": t.tolist(), "contact_N": contact.tolist()},
    }


def table(rows: list[dict[str, Any]]) -> str:
    lines = [
        "| delay ms | scheme | slave's motion rad/s | peak N | steady N | felt / ratio x contact "
        "| drift mm | dissipated J (master, slave) | lowest observed J | watchdog |",
        "|---|---|---|---|---|---|---|---|---|---|",
    ]
    for r in rows:
        motion = f"{r['motion']:.3f} ({'settled' if r['settled'] else 'oscillates'})"
        stop = (
            f"stops at {r['watchdog_stop_s']:.2f} s ({r['watchdog_reason']})"
            if r["watchdog_stop_s"] is not None
            else "-"
        )
        passive = "-" if r["scheme"] == "none" else f"{r['lowest_observed_J']:.2g}"
        dissipated = "-" if r["scheme"] == "none" else "{:.3f}, {:.3f}".format(*r["dissipated_J"])
        lines.append(
            f"| {r['delay_ms']:g} | {r['scheme']} | {motion} | {r['contact_peak_N']:.1f} | "
            f"{r['contact_steady_N']:.1f} | {r['felt_over_ratio_contact']:.2f} | "
            f"{r['drift_mm']:.1f} | {dissipated} | {passive} | {stop} |"
        )
    return "\n".join(lines)


def plot(rows: list[dict[str, Any]], path: str, press: float) -> None:
    try:
        import matplotlib

        matplotlib.use("Agg")
        import matplotlib.pyplot as plt
    except ImportError:
        raise SystemExit("--png needs matplotlib: pip install -e '.[study]'") from None
    schemes = list(dict.fromkeys(r["scheme"] for r in rows))
    fig, axes = plt.subplots(
        len(schemes),
        1,
        figsize=(9, 2.6 * len(schemes) + 0.6),
        dpi=120,
        sharex=True,
        sharey=True,
        squeeze=False,
    )
    for ax, scheme in zip(axes[:, 0], schemes):
        for r in (r for r in rows if r["scheme"] == scheme):
            ax.plot(
                r["series"]["t"], r["series"]["contact_N"], lw=1.0, label=f"{r['delay_ms']:g} ms"
            )
        ax.axvline(press, color="0.6", lw=0.8, ls="--")
        ax.set_ylabel("contact force (N)")
        ax.set_title(f'scheme "{scheme}"', fontsize=10)
        ax.legend(fontsize=8, ncol=5, loc="upper right")
    axes[-1, 0].set_xlabel("t (s); the hand lifts at the dashed line")
    fig.suptitle(
        "Pressing on a 5000 N/m table across a one-way delay (energy watchdog off, limits on)"
    )
    fig.tight_layout()
    fig.savefig(path)


def main(argv: list[str] | None = None) -> None:
    p = argparse.ArgumentParser(prog="teleop-study delay", description=__doc__.split("\n")[0])
    p.add_argument(
        "--delays", type=float, nargs="+", default=list(DELAYS_MS), help="one-way delays, ms"
    )
    p.add_argument("--schemes", nargs="+", default=list(SCHEMES), choices=SCHEMES)
    p.add_argument("--press", type=float, default=20.0, help="s of pressing")
    p.add_argument("--lift", type=float, default=5.0, help="s after the lift")
    p.add_argument("--png", help="write the contact force plot here")
    p.add_argument("--json", action="store_true", help="print the rows as JSON")
    p.add_argument(
        "--gain",
        action="append",
        default=[],
        metavar="NAME=VALUE",
        help="a gain other than its default (Gains' names), for every run; repeatable",
    )
    args = p.parse_args(argv)
    if args.press < 3.0 or args.lift < 1.0:
        p.error("--press must be at least 3 s and --lift at least 1 s (the figures' windows)")
    gains = gain_arguments(p, args.gain)
    rows = [
        row(d, scheme, args.press, args.lift, gains) for d in args.delays for scheme in args.schemes
    ]
    if args.png:
        plot(rows, args.png, args.press)
    if args.json:
        for r in rows:
            r.pop("series")
        print(
            json.dumps(
                {"machine": platform.machine(), "mujoco": mujoco.__version__, "rows": rows},
                indent=2,
            )
        )
        return
    changed = "".join(f", {name} = {value:g}" for name, value in gains.items())
    print(
        f"{platform.machine()}, CPython {platform.python_version()}, MuJoCo {mujoco.__version__}; "
        f"press {args.press:g} s, lift {args.lift:g} s, T = 1 ms{changed}"
    )
    print(table(rows))
    if args.png:
        print(f"wrote {args.png}", file=sys.stderr)


if __name__ == "__main__":
    main()
