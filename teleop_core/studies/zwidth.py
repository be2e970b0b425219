"""Z-width (Colgate and Brown 1994): which walls the loop renders stably.
``python -m teleop_core.studies.zwidth [--grid 30x30] [--period MS] [--delay MS --scheme S]``.

Over a grid of walls, stiffness ``K_e`` (N/m) by damping ``B_e`` (N s/m), each run puts
the slave's tool on a table of that wall (``stability.classify_run`` with ``wall=``),
presses it in with a 1 cm nudge of the hand, and classifies the run as issue 8's
classifier does: decaying, limit cycle or divergent, with the watchdog off (its safe
stop would hide a divergence). The walls it renders stably are its Z-width.

The map is drawn with the sampled-data bounds of one mass held by a wall over each
period T (Colgate and Schenkel 1997; ``teleop_core.studies.sampled_bound``): ``B_e > K_e T / 2``
(below it the wall's spring, held over a period, puts energy in faster than its damper
takes it out) and ``B_e T / m < 2`` (above it the damper alone rings at the Nyquist
rate), with ``m`` the slave's Cartesian mass along the wall's normal at home. The arm's
own damping and the coupling's take energy out too, so the loop may render stably
walls below the first line; ``agreement`` is the share of walls on which the bounds
and the simulation say the same.
"""

from __future__ import annotations

import argparse
import csv
import sys
from pathlib import Path
from typing import TYPE_CHECKING, Any, NamedTuple

import numpy as np
from numpy.typing import ArrayLike

from teleop_core.arms.figures import cartesian_mass
from teleop_core.channel.schemes import SCHEMES
from teleop_core.channel.settings import channel_settings
from teleop_core.errors import ConfigError
from teleop_core.law.gains import Gains
from teleop_core.law.walls import DAMPING_RANGE, STIFFNESS_RANGE
from teleop_core.loop.teleoperator import Teleoperator
from teleop_core.studies import runner as study
from teleop_core.studies.sampled_bound import _period
from teleop_core.studies.stability import DECAYING, DIVERGENT, LIMIT_CYCLE, classify_run

if TYPE_CHECKING:  # matplotlib is imported where a picture is drawn
    from matplotlib.figure import Figure

__all__ = ["ZWidth", "grid", "normal_mass", "run_wall", "tasks", "write_csv", "zwidth"]

KINDS = (DECAYING, LIMIT_CYCLE, DIVERGENT)


class ZWidth(NamedTuple):
    stiffness: np.ndarray  # (k,) K_e, N/m
    damping: np.ndarray  # (b,) B_e, N s/m
    kind: np.ndarray  # (b, k) str: decaying, limit_cycle or divergent
    peak: np.ndarray  # (b, k) peak L over the energy each run was given
    control_period: float  # s
    delay: float  # s, one way
    scheme: str
    mass: float  # kg, the slave's Cartesian mass along the wall's normal at home

    @property
    def stable(self) -> np.ndarray:
        return self.kind == DECAYING

    def predicted(self) -> np.ndarray:
        """(b, k) bool: where the sampled-data bounds say a wall is stable."""
        K, B = np.meshgrid(self.stiffness, self.damping)
        T = self.control_period
        return (B > K * T / 2) & (B * T / self.mass < 2)

    @property
    def agreement(self) -> float:
        """The share of the walls on which the bounds and the simulation agree."""
        return float(np.mean(self.predicted() == self.stable))

    def summary(self) -> str:
        n, stable = self.kind.size, int(self.stable.sum())
        top = self.stiffness[self.stable.any(axis=0)]
        widest = f"stable up to K_e = {top.max():.4g} N/m" if top.size else "nothing stable"
        return (
            f"T = {self.control_period * 1e3:g} ms, delay {self.delay * 1e3:g} ms, "
            f"scheme {self.scheme}: {stable} of {n} walls decay, {widest}; the bounds "
            f"B > K T/2 and B T/m < 2 (m = {self.mass:.3g} kg) agree on "
            f"{self.agreement:.0%} of them"
        )


def grid(
    n_stiffness: int = 30,
    n_damping: int = 30,
    stiffness: tuple[float, float] = (100.0, 1e6),
    damping: tuple[float, float] = (1.0, 1e5),
) -> tuple[np.ndarray, np.ndarray]:
    """Log-spaced K_e (N/m) and B_e (N s/m), each within what a wall may have."""
    for n, name in ((n_stiffness, "stiffness"), (n_damping, "damping")):
        if isinstance(n, bool) or not isinstance(n, int) or not 1 <= n <= 1000:
            raise ConfigError(
                f"the grid's {name} count must be a whole number in [1, 1000], got {n!r}"
            )
    axes = []
    for (lo, hi), n, name, (least, most) in (
        (stiffness, n_stiffness, "stiffness", STIFFNESS_RANGE),
        (damping, n_damping, "damping", (max(DAMPING_RANGE[0], 1e-6), DAMPING_RANGE[1])),
    ):
        if not (np.isfinite(lo) and np.isfinite(hi) and least <= lo <= hi <= most):
            raise ConfigError(
                f"the grid's {name} must run within [{least:g}, {most:g}], low to "
                f"high, got [{lo!r}, {hi!r}]"
            )
        axes.append(np.geomspace(lo, hi, n))
    return axes[0], axes[1]


def tasks(
    walls: tuple[ArrayLike, ArrayLike],
    control_period: float = 1e-3,
    delay: float = 0.0,
    scheme: str = "none",
    gains: Gains | None = None,
    seconds: float | None = None,
    arms: tuple[str, str] | None = None,
) -> list[dict[str, Any]]:
    """The study's runs, one per wall of ``walls`` = (K_e values, B_e values), checked, on
    the pair ``arms`` (master, slave; the default pair if None)."""
    T = _period(control_period)
    channel = channel_settings(delay=delay, scheme=scheme)
    if seconds is not None and not (np.isfinite(seconds) and 0.1 <= seconds <= 60):
        raise ConfigError(f"seconds must be in [0.1, 60], got {seconds!r}")
    if gains is not None and not isinstance(gains, Gains):
        raise ConfigError(f"gains must be a teleop_core.Gains, got {type(gains).__name__}")
    K, B = (np.atleast_1d(np.asarray(w, dtype=float)) for w in walls)
    for values, name, (lo, hi) in (
        (K, "stiffness", STIFFNESS_RANGE),
        (B, "damping", DAMPING_RANGE),
    ):
        if (
            values.ndim != 1
            or not np.all(np.isfinite(values))
            or not np.all((values >= lo) & (values <= hi))
        ):
            raise ConfigError(
                f"each wall {name} must be in [{lo:g}, {hi:g}], got {values.tolist()}"
            )
    return [
        dict(
            K_e=float(k),
            B_e=float(b),
            control_period=T,
            channel=channel,
            gains=gains,
            seconds=seconds,
            arms=arms,
        )
        for b in B
        for k in K
    ]


def run_wall(
    K_e: float,
    B_e: float,
    control_period: float,
    channel: dict[str, Any],
    gains: Gains | None,
    seconds: float | None,
    arms: tuple[str, str] | None = None,
) -> tuple[str, float]:
    """One wall's run: its kind and its peak L over its energy budget."""
    r = classify_run(
        gains or Gains(), control_period, seconds, wall=(K_e, B_e), channel=channel, arms=arms
    )
    return r.kind, r.peak


def normal_mass(normal: ArrayLike = (0.0, 0.0, 1.0), arms: tuple[str, str] | None = None) -> float:
    """The slave's Cartesian mass (kg) along a world direction, at home."""
    master, slave = arms or (None, None)
    return cartesian_mass(Teleoperator(master=master, slave=slave).plant.slave, normal)


def zwidth(
    walls: tuple[ArrayLike, ArrayLike] | None = None,
    control_period: float = 1e-3,
    delay: float = 0.0,
    scheme: str = "none",
    gains: Gains | None = None,
    seconds: float | None = None,
    arms: tuple[str, str] | None = None,
    backend: str = "local",
    **options: Any,
) -> ZWidth:
    """Every wall of ``walls`` (``grid()``'s by default) run and classified, on ``backend``
    with ``options`` (``study.run``'s: ``workers``, ``address``, ``progress``, ``cancel``)."""
    K, B = grid() if walls is None else (np.asarray(walls[0], float), np.asarray(walls[1], float))
    runs = study.run(
        run_wall,
        tasks((K, B), control_period, delay, scheme, gains, seconds, arms),
        backend,
        **options,
    )
    shape = (B.size, K.size)
    return ZWidth(
        K,
        B,
        np.array([r[0] for r in runs]).reshape(shape),
        np.array([r[1] for r in runs]).reshape(shape),
        float(control_period),
        float(delay),
        scheme,
        normal_mass(arms=arms),
    )


def write_csv(z: ZWidth, path: str | Path) -> None:
    predicted = z.predicted()
    with open(path, "w", newline="") as f:
        w = csv.writer(f)
        w.writerow(
            [
                "K_e_N_per_m",
                "B_e_N_s_per_m",
                "kind",
                "peak_L_over_budget",
                "bounds_say_stable",
                "T_s",
                "delay_s",
                "scheme",
            ]
        )
        for i, b in enumerate(z.damping):
            for j, k in enumerate(z.stiffness):
                w.writerow(
                    [
                        f"{k:.6g}",
                        f"{b:.6g}",
                        z.kind[i, j],
                        f"{z.peak[i, j]:.6g}",
                        int(predicted[i, j]),
                        z.control_period,
                        z.delay,
                        z.scheme,
                    ]
                )


def plot(z: ZWidth, path: str | Path | None = None) -> Figure:
    """The map (a cell per wall, coloured by kind) with the two bounds; saved to ``path``
    if given. Returns the matplotlib figure."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    from matplotlib.colors import ListedColormap

    fig, ax = plt.subplots(figsize=(7, 5.2))
    code = np.vectorize(KINDS.index)(z.kind)
    colours = ListedColormap(["#4caf50", "#ffb300", "#e53935"])
    ax.pcolormesh(
        z.stiffness, z.damping, code, cmap=colours, vmin=-0.5, vmax=2.5, shading="nearest"
    )
    T, K = z.control_period, z.stiffness
    ax.plot(K, K * T / 2, "k--", label="B = K T / 2 (stable above)")
    ax.axhline(2 * z.mass / T, color="k", linestyle=":", label="B = 2 m / T (stable below)")
    for i, kind in enumerate(KINDS):
        ax.plot([], [], "s", color=colours(i), label=kind.replace("_", " "))
    ax.set(
        xscale="log",
        yscale="log",
        xlabel="wall stiffness K_e (N/m)",
        ylabel="wall damping B_e (N s/m)",
        ylim=(z.damping[0], z.damping[-1]),
        title=f"Z-width: T = {T * 1e3:g} ms, delay {z.delay * 1e3:g} ms, {z.scheme}",
    )
    ax.legend(fontsize=8, loc="lower right", framealpha=0.9)
    fig.tight_layout()
    if path is not None:
        fig.savefig(path, dpi=100)
    return fig


def main(argv: list[str] | None = None) -> int:
    import mujoco

    p = argparse.ArgumentParser(prog="teleop-study zwidth", description=__doc__.splitlines()[0])
    p.add_argument("--grid", default="30x30", help="K_e x B_e walls (default 30x30)")
    p.add_argument("--stiffness", type=float, nargs=2, default=(100.0, 1e6), metavar=("LO", "HI"))
    p.add_argument("--damping", type=float, nargs=2, default=(1.0, 1e5), metavar=("LO", "HI"))
    p.add_argument("--period", type=float, default=1.0, help="control period T, ms")
    p.add_argument("--delay", type=float, default=0.0, help="one-way delay, ms")
    p.add_argument("--scheme", default=SCHEMES.default, choices=SCHEMES, help="the channel's")
    p.add_argument("--seconds", type=float, default=None, help="per run (default: 2 s)")
    p.add_argument("--png", default="zwidth.png")
    p.add_argument("--csv", default="zwidth.csv")
    study.add_arguments(p)
    args = p.parse_args(argv)
    try:
        n_k, _, n_b = args.grid.partition("x")
        walls = grid(int(n_k), int(n_b), args.stiffness, args.damping)
        z = zwidth(
            walls,
            args.period * 1e-3,
            args.delay * 1e-3,
            args.scheme,
            seconds=args.seconds,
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
    write_csv(z, args.csv)
    plot(z, args.png)
    print(f"MuJoCo {mujoco.__version__}: {z.summary()}")
    print(f"wrote {args.csv} and {args.png}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
