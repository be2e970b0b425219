"""The Plots tab: the tracking error, the force reflection and the energy over the last
``PLOT_SECONDS`` (uPlot), the history they are drawn from, and the stability map (a
background study, one at a time: ``app.studies``).
"""

from __future__ import annotations

from collections import deque

import numpy as np

from app.studies import OneAtATime
from teleop_core.stability import max_stable_stiffness, passivity_bound

PLOT_EVERY = 3  # frames between plot updates: 10 Hz is smooth, and a third of the traffic
PLOT_SECONDS = 10.0


class Plots:
    """The plots, their history of snapshots, and the stability map's button and study.

    ``app`` is the ``TeleopApp``: its ``tele``, its ``server`` and the callbacks that report
    to clients (``_action``, ``_notify``, ``_refused``). ``frame_rate`` is how often
    ``draw`` is called (frames per second)."""

    def __init__(self, app, frame_rate: float):
        self.app, self.tele = app, app.tele
        self._history = deque(maxlen=int(PLOT_SECONDS * frame_rate))
        self._frames = 0
        self._study = OneAtATime("stability-map")
        gui = app.server.gui
        empty = (np.zeros(1), np.zeros(1), np.zeros(1))
        self.plot_error = gui.add_uplot(
            empty, ({"label": "t (s)"}, {"label": "|e| position (mm)", "stroke": "red"},
                    {"label": "orientation (deg)", "stroke": "blue"}),
            title="Tracking error, slave vs mapped master", aspect=1.6,
        )  # fmt: skip
        self.plot_force = gui.add_uplot(
            empty, ({"label": "t (s)"}, {"label": "felt by operator (N)", "stroke": "red"},
                    {"label": "force_ratio x contact (N)", "stroke": "orange"}),
            title="Force reflection", aspect=1.6,
        )  # fmt: skip
        self.plot_energy = gui.add_uplot(
            (np.zeros(1),) * 4, ({"label": "t (s)"}, {"label": "L (J)", "stroke": "green"},
                                 {"label": "energy in (J)", "stroke": "gray"},
                                 {"label": "power in (W)", "stroke": "purple"}),
            title="Lyapunov function (eq 22) and the energy put in", aspect=1.6,
        )  # fmt: skip
        gui.add_button("Compute stability map (about 20 s)").on_click(
            app._action(self._stability_map)
        )
        self.plot_stability = gui.add_uplot(
            (np.array([1.0, 2.0]), np.zeros(2), np.zeros(2), np.zeros(2)),
            ({"label": "T (ms)"}, {"label": "passivity bound K_ps (N/m)", "stroke": "gray"},
             {"label": "simulated boundary (N/m)", "stroke": "red"},
             {"label": "current K_ps (N/m)", "stroke": "blue"}),
            title="Highest stable K_ps against the control period", aspect=1.6, visible=False,
        )  # fmt: skip

    def draw(self, s) -> None:
        """Record snapshot ``s``; every ``PLOT_EVERY`` frames, redraw the plots."""
        self._record(s)
        if self._frames % PLOT_EVERY == 0:
            self._update_plots()
        self._frames += 1

    def _record(self, s) -> None:
        ratio = self.tele.force_ratio
        self._history.append((
            s.time, np.linalg.norm(s.error[:3]) * 1e3,
            np.degrees(2 * np.arcsin(min(1.0, np.linalg.norm(s.error[3:])))),
            np.linalg.norm(s.reflected_wrench[:3]), ratio * np.linalg.norm(s.contact_force),
            s.lyapunov, s.energy_in, s.power_in,
        ))  # fmt: skip

    def _update_plots(self) -> None:
        h = np.array(self._history).T
        self.plot_error.data = (h[0], h[1], h[2])
        self.plot_force.data = (h[0], h[3], h[4])
        self.plot_energy.data = (h[0], h[5], h[6], h[7])

    def _stability_map(self, event) -> None:
        app = self.app

        def work() -> None:
            gains = self.tele.gains
            periods = np.array([1.0, 2.0, 4.0, 8.0])
            bound = [passivity_bound(T * 1e-3, gains) for T in periods]
            sim = [max_stable_stiffness(T * 1e-3, gains, seconds=0.8, rtol=0.2).confirmed
                   for T in periods]  # fmt: skip
            self.plot_stability.data = (periods, np.array(bound), np.array(sim),
                                        np.full(periods.size, gains.K_ps))  # fmt: skip
            self.plot_stability.visible = True
            app._notify(event, "Stability map ready", "see the Plots tab", error=False)

        if not self._study.start(
            work, lambda err: app._refused(event, "Stability map failed", err)
        ):
            app._notify(event, "Stability map", "one is being computed already; it will appear "
                        "in the Plots tab when it is ready", error=False)  # fmt: skip


__all__ = ["PLOT_EVERY", "PLOT_SECONDS", "Plots"]
