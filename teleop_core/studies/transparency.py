"""Transparency (Lawrence 1993; Hashtrudi-Zaad and Salcudean 2001): the impedance the
operator feels, against the environment's. ``python -m teleop_core.studies.transparency``.

With the slave's tool on a table of stiffness ``K_e`` and damping ``B_e`` (N/m, N s/m;
none in free space), the hand presses and its target is excited along the table's
normal, as the master sees it, by a sum of sines (``FREQUENCIES``, 0.1 to 20 Hz, with
Schroeder's phases). Over a window of ``WINDOW`` s, after the press has settled and the
excitation has run ``LEAD`` s, the force of the hand on the master ``F`` and the master
tool's motion ``X`` along that direction are read every tick, and at each frequency

    Z_t(f) = F(f) / V(f),   V = j 2 pi f X,

the impedance the operator feels (N s/m). The ideal is the environment's impedance as
the mapping shows it to the master: forces scaled by the force ratio (alpha s) and
motion by the position scale s, ``Z_ideal = force_ratio s (B_e + K_e / (j 2 pi f))``
(the issue's ``force_ratio Z_e`` at s = 1; the default pair has s = 2). Per case:

- the static stiffness fidelity ``K_felt / (force_ratio s K_e)``, with
  ``K_felt = -2 pi f Im Z_t`` at the lowest frequency (1 for a perfect teleoperator);
- the bandwidth within 3 dB: the highest frequency up to which ``|Z_t / Z_ideal|``
  stays within 3 dB of 1;
- in free space, where the ideal is 0, ``|Z_t|`` at the lowest and highest frequency;
- the share of the motion's power off the excited frequencies: over ``OFF_EXCITATION``
  the loop did not respond linearly (a limit cycle, a contact that lets go, a scheme's
  switching), and its ``Z_t`` is a describing function, said so in its summary.

Runs have the watchdog off; one that safe-stops or turns non-finite is reported as
unstable, with no figures. The cases run on ``teleop_core.studies.runner``'s backends.
"""

from __future__ import annotations

import argparse
import csv
import math
import sys
from collections.abc import Iterable
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np
from numpy.typing import ArrayLike

from teleop_core.channel.settings import channel_settings
from teleop_core.errors import ConfigError
from teleop_core.law.gains import Gains
from teleop_core.law.walls import STIFFNESS_RANGE, table_under
from teleop_core.loop.teleoperator import Teleoperator
from teleop_core.studies import runner as study
from teleop_core.studies.sampled_bound import _period, with_stiffness
from teleop_core.studies.stability import TABLE_GAP

if TYPE_CHECKING:  # matplotlib is imported where a picture is drawn
    from matplotlib.figure import Figure

__all__ = [
    "CASES",
    "FREQUENCIES",
    "cases",
    "measure",
    "plot",
    "summary",
    "transparency",
    "write_csv",
]

FREQUENCIES = (0.1, 0.2, 0.3, 0.5, 0.7, 1.0, 1.5, 2.0, 3.0, 5.0, 7.0, 10.0, 15.0, 20.0)  # Hz
WINDOW, SETTLE, LEAD = 10.0, 3.0, 2.0  # s: the window read (1 / 0.1 Hz), the press, the lead-in
PRESS = 0.02  # m, the hand's target pressed past the table (along the master's normal)
AMPLITUDE = 0.4e-3  # m, of each sine of the hand's target
OFF_EXCITATION = 0.05  # above this share of the motion off the excited bins, a case is not linear
EVERY = 2  # ticks between the target's updates and the readings (500 Hz at T = 1 ms)
ENVIRONMENTS = (("free space", None), ("soft wall", 500.0), ("hard wall", 5000.0))
Case = tuple[str, float | None, float, str]  # name, K_e N/m (None: free space), delay s, scheme
LINKS = (
    ("undelayed", 0.0, "none"),
    ("50 ms, none", 0.05, "none"),
    ("50 ms, tdpa", 0.05, "tdpa"),
    ("50 ms, wave", 0.05, "wave"),
)
CASES: tuple[Case, ...] = tuple(
    (f"{env}, {link}", K, d, scheme) for env, K in ENVIRONMENTS for link, d, scheme in LINKS
)


def cases(
    control_period: float = 1e-3,
    damping: float = 0.0,
    gains: Gains | None = None,
    frequencies: ArrayLike = FREQUENCIES,
    amplitude: float = AMPLITUDE,
    which: Iterable[Case] = CASES,
    arms: tuple[str, str] | None = None,
) -> list[dict[str, Any]]:
    """The study's runs (``measure``'s keyword arguments), one per case, checked."""
    T = _period(control_period)
    f = np.asarray(frequencies, dtype=float)
    if f.ndim != 1 or f.size == 0 or not np.all(np.isfinite(f)) or np.any(f <= 0):
        raise ConfigError(f"frequencies must be positive numbers, got {frequencies!r}")
    if np.any(np.abs(f * WINDOW - np.round(f * WINDOW)) > 1e-9) or f.max() > 0.1 / T:
        raise ConfigError(
            f"each frequency must be a multiple of {1 / WINDOW:g} Hz and at most "
            f"{0.1 / T:g} Hz (a tenth of the control rate), got {f.tolist()}"
        )
    if not (math.isfinite(amplitude) and 0 < amplitude <= 0.005):
        raise ConfigError(f"amplitude must be in (0, 5] mm, got {amplitude!r} m")
    if not (math.isfinite(damping) and 0 <= damping <= 1e4):
        raise ConfigError(f"damping must be in [0, 1e4] N s/m, got {damping!r}")
    if gains is not None and not isinstance(gains, Gains):
        raise ConfigError(f"gains must be a teleop_core.Gains, got {type(gains).__name__}")
    out = []
    for name, K_e, delay, scheme in which:
        if K_e is not None and not STIFFNESS_RANGE[0] <= K_e <= STIFFNESS_RANGE[1]:
            raise ConfigError(f"{name}: a wall's stiffness must be in {list(STIFFNESS_RANGE)}")
        out.append(
            dict(
                name=name,
                K_e=K_e,
                B_e=damping,
                control_period=T,
                gains=gains,
                channel=channel_settings(delay=delay, scheme=scheme),
                frequencies=tuple(f.tolist()),
                amplitude=amplitude,
                arms=arms,
            )
        )
    return out


def measure(
    name: str,
    K_e: float | None,
    B_e: float,
    control_period: float,
    gains: Gains | None,
    channel: dict[str, Any],
    frequencies: ArrayLike,
    amplitude: float,
    arms: tuple[str, str] | None = None,
) -> dict[str, Any]:
    """One case (the module docstring): its impedances and its summary figures, on the
    pair ``arms`` (master, slave; the default pair if None)."""
    T = control_period
    master, slave = arms or (None, None)
    tele = Teleoperator(gains=gains, control_period=T, master=master, slave=slave, channel=channel)
    tele.set_limits(watchdog=False)
    s = tele.state
    u = tele.master_direction([0.0, 0.0, -1.0])  # into the table, as the master moves
    home, wxyz = s.hand_target_position, s.hand_target_wxyz
    press = 0.0
    if K_e is not None:
        tele.add_wall(*table_under(s.slave.tool_position, TABLE_GAP), stiffness=K_e, damping=B_e)
        press = PRESS
    f = np.asarray(frequencies, dtype=float)
    k = np.arange(1, f.size + 1)
    phase = -np.pi * k * (k - 1) / f.size  # Schroeder's: a low crest factor
    n_settle, n_lead, n_window = (round(t / (EVERY * T)) for t in (SETTLE, LEAD, WINDOW))
    tele.set_hand_target(home + press * u, wxyz)
    tele.step(n_settle * EVERY)
    x, F = np.empty(n_window), np.empty(n_window)
    for i in range(n_lead + n_window):
        t = i * EVERY * T
        tele.set_hand_target(
            home + (press + amplitude * np.sin(2 * np.pi * f * t + phase).sum()) * u, wxyz
        )
        tele.step(EVERY)
        s = tele.state
        if s.safe_stop or not math.isfinite(s.lyapunov):
            return {"name": name, "unstable": s.safe_stop or "L is not finite"}
        if i >= n_lead:
            x[i - n_lead] = s.master.tool_position @ u
            F[i - n_lead] = s.hand_wrench[:3] @ u
    spectrum = np.fft.rfft(x - x.mean())  # bins of 1 / WINDOW Hz
    excited = np.round(f * WINDOW).astype(int)
    X, Fk = spectrum[excited], np.fft.rfft(F - F.mean())[excited]
    omega = 2 * np.pi * f
    Z_t = Fk / (1j * omega * X)
    scaled = tele.force_ratio * tele.mapping.scale
    ideal = None if K_e is None else scaled * (B_e + K_e / (1j * omega))
    return {
        "name": name,
        "unstable": "",
        "f": f,
        "Z_t": Z_t,
        "Z_ideal": ideal,
        "off_excitation": _off_excitation(spectrum, excited),
        **_figures(f, Z_t, ideal),
    }


def _off_excitation(spectrum: np.ndarray, excited: np.ndarray) -> float:
    """The share of the motion's power (from the lowest excited bin to the highest) that
    is off the excited frequencies: near 0 for a linear loop; a limit cycle, a contact
    that lets go or a nonlinear scheme puts power elsewhere, and ``Z_t`` is then only
    the describing function of what was excited."""
    band = np.abs(spectrum[excited[0] : excited[-1] + 1]) ** 2
    on = band[excited - excited[0]].sum()
    return float(1.0 - on / band.sum())


def _figures(f: np.ndarray, Z_t: np.ndarray, ideal: np.ndarray | None) -> dict[str, float | None]:
    K_felt = float(-2 * np.pi * f[0] * Z_t[0].imag)
    if ideal is None:
        return {"K_felt": K_felt, "fidelity": None, "bandwidth": None}
    K_ideal = float(-2 * np.pi * f[0] * ideal[0].imag)
    within = np.abs(20 * np.log10(np.abs(Z_t / ideal))) <= 3.0
    outside = np.flatnonzero(~within)
    last = f.size if outside.size == 0 else outside[0]
    return {
        "K_felt": K_felt,
        "fidelity": K_felt / K_ideal,
        "bandwidth": float(f[last - 1]) if last else 0.0,
    }


def summary(r: dict[str, Any]) -> str:
    """One case's summary line."""
    if r["unstable"]:
        return f"{r['name']}: unstable ({r['unstable'].split(';')[0]})"
    off = r["off_excitation"]
    linear = (
        f"; {off:.0%} of the motion off the excited frequencies (not linear: a describing function)"
        if off > OFF_EXCITATION
        else ""
    )
    if r["fidelity"] is None:
        return (
            f"{r['name']}: |Z_t| = {abs(r['Z_t'][0]):.3g} N s/m at {r['f'][0]:g} Hz, "
            f"{abs(r['Z_t'][-1]):.3g} at {r['f'][-1]:g} Hz; K_felt {r['K_felt']:.3g} N/m"
            f"{linear}"
        )
    top = r["f"][-1]
    band = (
        f"all of 0.1-{top:g} Hz"
        if r["bandwidth"] == top
        else f"up to {r['bandwidth']:g} Hz"
        if r["bandwidth"]
        else "none"
    )
    return (
        f"{r['name']}: K_felt / (force_ratio s K_e) = {r['fidelity']:.3f}; within 3 dB: "
        f"{band}{linear}"
    )


def transparency(
    control_period: float = 1e-3,
    damping: float = 0.0,
    gains: Gains | None = None,
    frequencies: ArrayLike = FREQUENCIES,
    amplitude: float = AMPLITUDE,
    which: Iterable[Case] = CASES,
    arms: tuple[str, str] | None = None,
    backend: str = "local",
    **options: Any,
) -> list[dict[str, Any]]:
    """Every case of ``which`` measured (``measure``'s results), on ``backend`` with
    ``options`` (``study.run``'s)."""
    tasks = cases(control_period, damping, gains, frequencies, amplitude, which, arms)
    return study.run(measure, tasks, backend, **options)


def write_csv(results: list[dict[str, Any]], path: str | Path) -> None:
    with open(path, "w", newline="") as out:
        w = csv.writer(out)
        w.writerow(
            ["case", "f_Hz", "Zt_re", "Zt_im", "Zideal_re", "Zideal_im", "ratio_dB", "phase_deg"]
        )
        for r in results:
            if r["unstable"]:
                w.writerow([r["name"], "unstable", "", "", "", "", "", ""])
                continue
            ideal = r["Z_ideal"] if r["Z_ideal"] is not None else np.full(r["f"].size, np.nan)
            for f, z, zi in zip(r["f"], r["Z_t"], ideal):
                ratio = z / zi if np.isfinite(zi) else np.nan
                w.writerow(
                    [
                        f,
                        f"{z.real:.6g}",
                        f"{z.imag:.6g}",
                        f"{zi.real:.6g}",
                        f"{zi.imag:.6g}",
                        f"{20 * np.log10(abs(ratio)):.4g}",
                        f"{np.degrees(np.angle(ratio)):.4g}",
                    ]
                )


def plot(results: list[dict[str, Any]], path: str | Path | None = None) -> Figure:
    """Bode-style: ``|Z_t / Z_ideal|`` (dB) and its phase for the walls, ``|Z_t|`` in free
    space; saved to ``path`` if given. Returns the matplotlib figure."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, (mag, ph, free) = plt.subplots(3, 1, figsize=(8, 9), sharex=True)
    for r in results:
        if r["unstable"]:
            continue
        bent = r["off_excitation"] > OFF_EXCITATION  # dashed: a describing function
        style = dict(
            marker=".",
            linestyle="--" if bent else "-",
            label=r["name"] + (" (not linear)" if bent else ""),
        )
        if r["Z_ideal"] is None:
            free.plot(r["f"], np.abs(r["Z_t"]), **style)
            continue
        ratio = r["Z_t"] / r["Z_ideal"]
        line = mag.plot(r["f"], 20 * np.log10(np.abs(ratio)), **style)[0]
        ph.plot(
            r["f"],
            np.degrees(np.angle(ratio)),
            marker=".",
            color=line.get_color(),
            linestyle=style["linestyle"],
        )
    for ax, label in (
        (mag, "|Z_t / Z_ideal| (dB)"),
        (ph, "phase of Z_t / Z_ideal (deg)"),
        (free, "free space: |Z_t| (N s/m)"),
    ):
        ax.set_ylabel(label)
        ax.grid(alpha=0.3, which="both")
        ax.set_xscale("log")
    for y in (-3, 3):
        mag.axhline(y, color="gray", linestyle=":")
    free.set_yscale("log")
    mag.legend(fontsize=7, ncol=2)
    free.legend(fontsize=7)
    free.set_xlabel("frequency (Hz)")
    stopped = [r["name"] for r in results if r["unstable"]]
    mag.set_title(
        "Transparency: felt impedance over the ideal (dashed: not linear)"
        + (f" (unstable: {'; '.join(stopped)})" if stopped else ""),
        fontsize=9,
    )
    fig.tight_layout()
    if path is not None:
        fig.savefig(path, dpi=100)
    return fig


def main(argv: list[str] | None = None) -> int:
    import mujoco

    p = argparse.ArgumentParser(
        prog="teleop-study transparency", description=" ".join(__doc__.split("\n\n")[0].split())
    )
    p.add_argument("--period", type=float, default=1.0, help="control period T, ms")
    p.add_argument("--damping", type=float, default=0.0, help="the walls' B_e, N s/m")
    p.add_argument("--K-ps", type=float, default=None, help="the coupling's stiffness, N/m")
    p.add_argument("--png", default="transparency.png")
    p.add_argument("--csv", default="transparency.csv")
    study.add_arguments(p)
    args = p.parse_args(argv)
    gains = None
    try:
        if args.K_ps is not None:
            gains = with_stiffness(Gains(), args.K_ps)
        results = transparency(
            args.period * 1e-3,
            args.damping,
            gains,
            backend=args.backend,
            workers=args.workers,
            address=args.address,
            progress=True,
        )
    except (ValueError, RuntimeError) as err:
        p.error(str(err))
    except KeyboardInterrupt:
        print("cancelled", file=sys.stderr)
        return 130
    write_csv(results, args.csv)
    plot(results, args.png)
    print(f"transparency at T = {args.period:g} ms (MuJoCo {mujoco.__version__}):")
    for r in results:
        print("  " + summary(r))
    print(f"wrote {args.csv} and {args.png}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
