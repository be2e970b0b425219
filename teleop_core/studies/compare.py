"""One recorded hand motion under other settings, side by side:
``python -m teleop_core.studies.compare RECORDING --vary alpha=0.5,1,2 [--png PATH]``.

Each variant replays the recording (``Teleoperator.replay``): first as recorded, then
with one setting changed per value of ``--vary NAME=V1,V2,...``. ``NAME`` is a gain
(``alpha``, ``K_ps``, ...), ``delay`` (s) or ``scheme`` (the channel's, the other
channel settings as recorded), ``master``, ``slave``, ``orientation`` or ``redundancy``.
For each variant over the recorded window:

- tracking error: the RMS and the largest ``|e|`` of position (mm);
- force felt: the median over the ticks in contact (over 1 N) of the reflected force
  over ``force_ratio`` times the contact force (1 is the paper's static ideal);
- peak contact force (N); energy: what the hand put in over the window (J), and the
  largest L (J); safe stop: the first one's reason, if any.

The variants run as one study (``teleop_core.studies.runner``: ``--backend``, on every core by
default). The table is printed in Markdown; ``--png`` plots the contact force, the force felt and
the tracking error against time, a line per variant (needs matplotlib).
"""

from __future__ import annotations

import argparse
import sys
from typing import Any, TypedDict

import numpy as np

from teleop_core.errors import ConfigError
from teleop_core.law.gains import Gains
from teleop_core.record.export import read
from teleop_core.record.recording import Recording
from teleop_core.record.replay import Replayer
from teleop_core.studies import runner as study

__all__ = ["figures", "main", "variants"]

NAMES = ("time", "error", "reflected_wrench", "contact_force", "energy_in", "lyapunov", "safe_stop")
CONTACT = 1.0  # N, the contact force over which the force felt is compared


class Figures(TypedDict):
    """A variant's figures (the module docstring)."""

    rms_mm: float
    max_mm: float
    felt: float
    peak_N: float
    energy_J: float
    L_max_J: float
    stop: str  # the first safe stop's reason, or ""


def variants(recording: Recording, vary: str | None) -> list[tuple[str, dict[str, Any]]]:
    """``[(label, overrides)]``: the recording as recorded, then one per value of ``vary``
    (``NAME=V1,V2``); ValueError for a name or value that cannot be varied."""
    out: list[tuple[str, dict[str, Any]]] = [("as recorded", {})]
    if not vary:
        return out
    name, _, values = vary.partition("=")
    if not values:
        raise ConfigError(f"--vary takes NAME=V1,V2,..., got {vary!r}")
    channel = dict(recording.header["made_with"].get("channel") or {})
    for text in values.split(","):
        overrides: dict[str, Any]
        if name in Gains.field_names():
            overrides = {"gains": {name: _number(name, text)}}
        elif name == "delay":
            overrides = {"channel": {**channel, "delay": _number(name, text)}}
        elif name == "scheme":
            overrides = {"channel": {**channel, "scheme": text}}
        elif name in ("master", "slave", "orientation", "redundancy"):
            overrides = {name: text}
        else:
            raise ConfigError(
                f"--vary: {name!r} is not a gain, delay, scheme, master, slave, "
                "orientation or redundancy"
            )
        out.append((f"{name}={text}", overrides))
    return out


def _number(name: str, text: str) -> float:
    try:
        return float(text)
    except ValueError:
        raise ConfigError(f"--vary {name}: {text!r} is not a number") from None


def figures(
    recording: Recording, overrides: dict[str, Any], every: int = 1
) -> tuple[Figures, dict[str, np.ndarray]]:
    """A variant's figures (the module docstring) and its signals."""
    replayer = Replayer(recording, **overrides)
    ratio_of = replayer.tele.force_ratio  # as the loop was made
    s = read(replayer, NAMES, every)
    e = 1e3 * np.linalg.norm(np.column_stack([s[f"error_{k}"] for k in "xyz"]), axis=1)
    contact = np.linalg.norm(np.column_stack([s[f"contact_force_{k}"] for k in "xyz"]), axis=1)
    felt = np.linalg.norm(np.column_stack([s[f"reflected_wrench_f{k}"] for k in "xyz"]), axis=1)
    touching = contact > CONTACT
    ratio = felt[touching] / (ratio_of * contact[touching])
    stops = [why for why in s["safe_stop"] if why]
    out: Figures = {
        "rms_mm": float(np.sqrt(np.mean(e**2))),
        "max_mm": float(e.max()),
        "felt": float(np.median(ratio)) if ratio.size else float("nan"),
        "peak_N": float(contact.max()),
        "energy_J": float(s["energy_in"][-1] - s["energy_in"][0]),
        "L_max_J": float(s["lyapunov"].max()),
        "stop": stops[0].split(":")[0] if stops else "",
    }
    return out, {"time": s["time"], "error_mm": e, "contact_N": contact, "felt_N": felt}


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(prog="teleop-study compare", description=__doc__.splitlines()[0])
    p.add_argument("recording", help="a recording file (Recording.save)")
    p.add_argument("--vary", metavar="NAME=V1,V2", help="the setting to vary, and its values")
    p.add_argument("--every", type=int, default=1, help="read every N ticks (default 1)")
    p.add_argument("--png", help="write the plot here")
    study.add_arguments(p)
    args = p.parse_args(argv)
    try:
        recording = Recording.load(args.recording)
        runs = variants(recording, args.vary)
        tasks = [dict(recording=recording, overrides=o, every=args.every) for _, o in runs]
        backend = args.backend if len(tasks) > 1 else "serial"  # one replay: no pool for it
        done = study.run(figures, tasks, backend, workers=args.workers, address=args.address)
        results = [(label, *one) for (label, _), one in zip(runs, done)]
    except (OSError, ValueError, RuntimeError) as err:
        p.error(str(err))
    print(
        "| variant | tracking error RMS / max mm | force felt / (force_ratio x contact) | "
        "peak contact N | energy in J | largest L J | safe stop |"
    )
    print("|---|---|---|---|---|---|---|")
    for label, f, _ in results:
        print(
            f"| {label} | {f['rms_mm']:.2f} / {f['max_mm']:.2f} | {f['felt']:.3f} | "
            f"{f['peak_N']:.2f} | {f['energy_J']:.4f} | {f['L_max_J']:.4f} | "
            f"{f['stop'] or 'none'} |"
        )
    if args.png:
        _plot(results, args.png)
    return 0


def _plot(results: list[tuple[str, Figures, dict[str, np.ndarray]]], path: str) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, axes = plt.subplots(3, 1, figsize=(8, 7.5), sharex=True)
    rows = (
        ("contact_N", "contact force (N)"),
        ("felt_N", "force felt (N)"),
        ("error_mm", "tracking error (mm)"),
    )
    for label, _, trace in results:
        t = trace["time"] - trace["time"][0]
        for ax, (key, _) in zip(axes, rows):
            ax.plot(t, trace[key], label=label, linewidth=1)
    for ax, (_, title) in zip(axes, rows):
        ax.set_ylabel(title)
        ax.grid(alpha=0.3)
    axes[0].legend(fontsize=8)
    axes[-1].set_xlabel("time in the recording (s)")
    fig.tight_layout()
    fig.savefig(path, dpi=100)


if __name__ == "__main__":
    sys.exit(main())
