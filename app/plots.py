"""The Plots tab: the tracking error, the force reflection, the energy and each arm's joint
torques against their limits over the last ``PLOT_SECONDS`` (uPlot), the history they
are drawn from, and the studies' buttons and pictures (``app.studies``: the stability
map, transparency and Z-width, in the background, one at a time).

Every x axis is a number of seconds (or ms), not a date (uPlot's default scale is time):
the live plots' is the time before now, fixed at the last ``PLOT_SECONDS``. Each y axis
always spans at least a set range from zero (uPlot's soft limits), so that a steady
value or micro-noise is drawn as the flat line it is, with ticks that read differently,
not magnified into an oscillation. The forces are drawn in their arrows' colours.
"""

from __future__ import annotations

from collections import deque
from typing import Any

import numpy as np

from app.callbacks import Callbacks
from app.studies import Studies
from app.tab_view import COLORS as ARROW_COLORS
from teleop_core import State, Teleoperator

RENDER_HZ = 30.0  # frames a second the browser's view is drawn at (``TeleopApp.render``)
PLOT_EVERY = 3  # frames between plot updates: 10 Hz is smooth, and a third of the traffic
PLOT_SECONDS = 10.0
JOINT_COLOURS = (
    "#e6194b",
    "#3cb44b",
    "#4363d8",
    "#f58231",
    "#911eb4",
    "#42d4f4",
    "#f032e6",
    "#9a6324",
    "#469990",
    "#808000",
    "#000075",
    "#a9a9a9",
)
LIMIT = {"stroke": "gray", "dash": [6, 4], "width": 1}


def scales(least: float, signed: bool = False) -> dict:
    """uPlot scales: x the seconds before now, the last ``PLOT_SECONDS``; y from 0 to at
    least ``least`` (from ``-least`` if ``signed``), wider when the data are (soft limits,
    mode 1: always held)."""
    low = {"soft": -least if signed else 0.0, "mode": 1, "pad": 0.05}
    high = {"soft": least, "mode": 1, "pad": 0.05}
    return {
        "x": {"time": False, "range": (-PLOT_SECONDS, 0.0)},
        "y": {"range": {"min": low, "max": high}},
    }


def rgb(force: str) -> str:
    """The CSS colour of a force's arrows (``tab_view.COLORS``)."""
    return "rgb({}, {}, {})".format(*ARROW_COLORS[force])


def tracking_error(s: State) -> tuple[float, float]:
    """Snapshot ``s``'s tracking error: position (mm) and the angle (deg) of ``de``
    (|de| = sin(angle / 2), eq 11)."""
    angle = 2.0 * np.arcsin(min(1.0, float(np.linalg.norm(s.error[3:]))))
    return float(np.linalg.norm(s.error[:3])) * 1e3, float(np.degrees(angle))


def percent_of_limit(torque: Any, limit: Any) -> np.ndarray:
    """Joint torques (N m) as a percentage of their limits (a passive joint, limit 0: 0)."""
    limit = np.asarray(limit, dtype=float)
    return np.divide(
        100.0 * np.asarray(torque, dtype=float), limit, out=np.zeros(limit.shape), where=limit > 0
    )


def is_new(history: deque[Any], t: float, *others: deque[Any]) -> bool:
    """Whether a snapshot at time ``t`` (s) belongs in ``history`` (a deque of rows, time
    first): not while the clock stands (paused); when it went back (a reset, a preset, a
    scene loaded), yes, with ``history`` and the ``others`` emptied first."""
    if history and t <= history[-1][0]:
        if t == history[-1][0]:
            return False
        for h in (history, *others):
            h.clear()
    return True


def log_points(periods: Any, *columns: Any) -> tuple[np.ndarray, ...]:
    """The periods, and the columns, where every column is positive and finite: what a
    log-log plot can draw (a boundary of 0, nothing stable, has no place on it)."""
    keep = np.all([np.isfinite(c) & (np.asarray(c) > 0) for c in columns], axis=0)
    return (np.asarray(periods)[keep], *(np.asarray(c)[keep] for c in columns))


class Plots:
    """The plots, their history of snapshots, and the studies (``app.studies.Studies``).

    ``gui`` is the server's GUI API, ``callbacks`` report to its clients (``app.callbacks``);
    ``frame_rate`` is how often ``draw`` is called (frames per second)."""

    def __init__(self, gui: Any, tele: Teleoperator, callbacks: Callbacks, frame_rate: float):
        self._tele = tele
        self._history: deque[tuple[Any, ...]] = deque(maxlen=int(PLOT_SECONDS * frame_rate))
        self._torques: dict[str, deque[np.ndarray]] = {
            arm: deque(maxlen=int(PLOT_SECONDS * frame_rate)) for arm in ("master", "slave")
        }
        self._frames = 0
        t = {"label": "t - now (s)"}
        self.plot_error = gui.add_uplot(
            (np.zeros(1),) * 3,
            (
                t,
                {"label": "|e| position (mm)", "stroke": "red"},
                {"label": "orientation (deg)", "stroke": "blue"},
            ),
            title="Tracking error, slave vs mapped master",
            aspect=1.6,
            scales=scales(1.0),
        )
        self.plot_force = gui.add_uplot(
            (np.zeros(1),) * 3,
            (
                t,
                {"label": "felt by operator (N)", "stroke": rgb("reflected")},
                {"label": "force_ratio x contact (N)", "stroke": rgb("contact")},
            ),
            title="Force reflection",
            aspect=1.6,
            scales=scales(1.0),
        )
        self.plot_energy = gui.add_uplot(
            (np.zeros(1),) * 4,
            (
                t,
                {"label": "L (J)", "stroke": "green"},
                {"label": "energy in (J)", "stroke": "gray"},
                {"label": "power in (W)", "stroke": "purple"},
            ),
            title="Lyapunov function (eq 22) and the energy put in",
            aspect=1.6,
            scales=scales(0.01, signed=True),
        )
        self.plot_torque: dict[str, Any] = {}
        for arm in ("master", "slave"):
            n = getattr(tele.plant, arm).n
            joints = tuple(
                {"label": f"joint {j + 1} (%)", "stroke": JOINT_COLOURS[j]} for j in range(n)
            )
            self.plot_torque[arm] = gui.add_uplot(
                (np.zeros(1),) * (n + 3),
                (t, *joints, {"label": "limit", **LIMIT}, {"label": "-limit", **LIMIT}),
                title=f"The {arm}'s joint torques commanded, % of each joint's limit",
                aspect=1.6,
                scales=scales(100.0, signed=True),
            )
        self.studies = Studies(gui, tele, callbacks, self.show_stability)
        self.plot_stability = gui.add_uplot(
            (np.array([1.0, 2.0]), np.ones(2), np.ones(2), np.ones(2)),
            (
                {"label": "T (ms)"},
                {"label": "passivity bound K_ps (N/m)", "stroke": "gray"},
                {"label": "simulated boundary (N/m)", "stroke": "red"},
                {"label": "current K_ps (N/m)", "stroke": "blue"},
            ),
            title="Highest stable K_ps against the control period (log-log)",
            aspect=1.6,
            scales={"x": {"time": False, "distr": 3, "log": 2}, "y": {"distr": 3, "log": 10}},
            axes=({"label": "T (ms)"}, {"label": "K_ps (N/m)", "size": 70}),
            visible=False,
        )

    def draw(self, s: State) -> None:
        """Record snapshot ``s``; every ``PLOT_EVERY`` frames, redraw the plots."""
        self._record(s)
        if self._frames % PLOT_EVERY == 0:
            self._update_plots()
        self._frames += 1

    def _record(self, s: State) -> None:
        """Append ``s`` to the history (``is_new``: none while paused, afresh after a reset)."""
        if not is_new(self._history, s.time, *self._torques.values()):
            return
        ratio = self._tele.force_ratio
        self._history.append(
            (
                s.time,
                *tracking_error(s),
                np.linalg.norm(s.reflected_wrench[:3]),
                ratio * np.linalg.norm(s.contact_force),
                s.lyapunov,
                s.energy_in,
                s.power_in,
            )
        )
        limits = self._tele.limits
        for arm, limit in (("master", limits.torque_master), ("slave", limits.torque_slave)):
            self._torques[arm].append(percent_of_limit(getattr(s, arm).torque, limit))

    def _update_plots(self) -> None:
        if not self._history:
            return
        h = np.array(self._history).T
        ago = h[0] - h[0, -1]  # s, up to now
        self.plot_error.data = (ago, h[1], h[2])
        self.plot_force.data = (ago, h[3], h[4])
        self.plot_energy.data = (ago, h[5], h[6], h[7])
        bound = np.full(ago.size, 100.0)
        for arm, plot in self.plot_torque.items():
            plot.data = (ago, *np.array(self._torques[arm]).T, bound, -bound)

    def show_stability(self, periods: Any, bounds: Any, sims: Any) -> None:
        """Draw the stability map (``app.studies``'s): the periods with a boundary."""
        shown = log_points(periods, bounds, sims)
        self.plot_stability.data = (*shown, np.full(shown[0].size, self._tele.gains.K_ps))
        self.plot_stability.visible = True


__all__ = [
    "PLOT_EVERY",
    "PLOT_SECONDS",
    "RENDER_HZ",
    "Plots",
    "is_new",
    "log_points",
    "percent_of_limit",
    "scales",
    "tracking_error",
]
