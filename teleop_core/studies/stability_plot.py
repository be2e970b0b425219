"""The stability map's picture (``python -m teleop_core.studies.stability --png``): each run of a
K_ps by T grid coloured by its kind, with the analytic bound and the bisected edge."""

from __future__ import annotations

from collections.abc import Iterable
from pathlib import Path
from typing import TYPE_CHECKING, Protocol

import numpy as np

from teleop_core.studies.kinds import KINDS

__all__ = ["plot"]

COLOURS = ("#4caf50", "#ffb300", "#e53935")

if TYPE_CHECKING:  # matplotlib is imported where a picture is drawn
    from matplotlib.figure import Figure


class _Map(Protocol):  # what is drawn of a ``stability.StabilityMap`` (which imports this)
    @property
    def stiffness(self) -> np.ndarray: ...
    @property
    def control_period(self) -> np.ndarray: ...
    @property
    def bound(self) -> np.ndarray: ...
    @property
    def kind(self) -> np.ndarray: ...


class _Edge(Protocol):  # what is drawn of a ``stability.StabilityEstimate``
    @property
    def control_period(self) -> float: ...
    @property
    def stable(self) -> float: ...
    @property
    def confirmed(self) -> float: ...


def plot(m: _Map, edges: Iterable[_Edge] = (), path: str | Path | None = None) -> Figure:
    """``m`` a ``StabilityMap``, ``edges`` the ``max_stable_stiffness`` estimates to draw
    (one per period); saved to ``path`` if given. Returns the matplotlib figure."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    from matplotlib.colors import ListedColormap

    fig, ax = plt.subplots(figsize=(7, 5.2))
    T = m.control_period * 1e3
    code = np.vectorize(KINDS.index)(m.kind)
    ax.pcolormesh(
        m.stiffness, T, code, cmap=ListedColormap(COLOURS), vmin=-0.5, vmax=2.5, shading="nearest"
    )
    positive = m.bound > 0
    ax.plot(m.bound[positive], T[positive], "k--", marker="o", label="analytic bound")
    edge = [(e.confirmed, e.control_period * 1e3) for e in edges if e.stable > 0]
    if edge:
        ax.plot(*zip(*edge), "b-", marker="s", label="bisected edge of decay")
    for colour, kind in zip(COLOURS, KINDS):
        ax.plot([], [], "s", color=colour, label=kind.replace("_", " "))
    ax.set(
        xscale="log",
        yscale="log",
        xlabel="K_ps (N/m)",
        ylabel="control period T (ms)",
        xlim=(m.stiffness[0], m.stiffness[-1]),
        title="Stability of the loop at the default gains (1 cm nudge, watchdog off)",
    )
    ax.legend(fontsize=8, loc="upper right", framealpha=0.9)
    fig.tight_layout()
    if path is not None:
        fig.savefig(path, dpi=100)
    return fig
