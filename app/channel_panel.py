"""The Control tab's Channel (time delay) folder: the one-way delay, jitter, loss and
scheme between the two sides (``Teleoperator.set_channel``), set together, what the
channel did over the last second (``State.channel``), and two plots over the last
``PLOT_SECONDS``: the passivity observers' energies and their controllers'
dissipation, and the drift between the two sides.

``ControlPanel`` makes the folder in its place and shows its values in force with the
others; the app records each frame's snapshot into it and shows it every half second.
"""

from __future__ import annotations

from collections import deque
from typing import Any

import numpy as np

from app import controls as c
from app.callbacks import Callbacks
from app.plots import PLOT_SECONDS, RENDER_HZ, is_new, scales
from teleop_core import State, Teleoperator
from teleop_core.channel.schemes import SCHEMES

SCHEME_HINT = (
    "What the channel's ends do about the delay. none: the paper's coupling, "
    "messages only delayed; it is not passive across a delay, and the energy "
    "watchdog stops it. tdpa: the time-domain passivity approach; each side's "
    "observer counts the energy it was sent and gave out, and its controller "
    "takes out the excess. wave: wave variables; the channel carries waves, "
    "which cannot make energy, and the arms feel it as a softer spring. "
    "damping: a damper at each side on its own port; the static force is the paper's."
)


def channel_line(figures: Any) -> str:
    """The Channel folder's text: what the channel did over the last second
    (``State.channel``), or that the link is direct."""
    if figures is None:
        return "Direct link: each message arrives in the tick it is sent."
    (mean_s, most_s), (mean_m, most_m) = figures.delay_to_slave, figures.delay_to_master
    line = (
        f"Last second: commands {mean_s * 1e3:.0f} ms old (at most {most_s * 1e3:.0f}), "
        f"wrenches {mean_m * 1e3:.0f} ms (at most {most_m * 1e3:.0f}); lost "
        f"{figures.loss[0] * 100:.1f}% and {figures.loss[1] * 100:.1f}%."
    )
    if figures.observed != (0.0, 0.0) or figures.dissipated != (0.0, 0.0):
        line += (
            f"  \nObserved {figures.observed[0] * 1e3:.1f} and {figures.observed[1] * 1e3:.1f} mJ "
            f"(master's side, slave's); dissipated {figures.dissipated[0] * 1e3:.1f} and "
            f"{figures.dissipated[1] * 1e3:.1f} mJ."
        )
    return line


class ChannelPanel:
    """The Channel folder over ``tele``'s channel, and the history its plots draw."""

    def __init__(self, gui: Any, tele: Teleoperator, callbacks: Callbacks):
        self._tele = tele
        with gui.add_folder("Channel (time delay)"):
            ch = tele.channel
            self.delay = gui.add_slider("One-way delay (ms)", 0.0, 2000.0, 5.0, ch["delay"] * 1e3)
            self.jitter = gui.add_slider("Jitter (ms)", 0.0, 100.0, 1.0, ch["jitter"] * 1e3)
            self.loss = gui.add_slider("Loss (%)", 0.0, 50.0, 1.0, ch["loss"] * 100.0)
            self.scheme = gui.add_dropdown(
                "Scheme", SCHEMES.names, initial_value=ch["scheme"], hint=SCHEME_HINT
            )
            for handle in (self.delay, self.jitter, self.loss, self.scheme):
                handle.on_update(callbacks.input(lambda _: self._set_channel(), self.show_in_force))
            self.channel_line = gui.add_markdown(channel_line(None))
            t = {"label": "t - now (s)"}
            self.plot_channel_energy = gui.add_uplot(
                (np.zeros(1),) * 5,
                (
                    t,
                    {"label": "observed, master's side (mJ)", "stroke": "blue"},
                    {"label": "observed, slave's side (mJ)", "stroke": "red"},
                    {"label": "dissipated, master's (mJ)", "stroke": "#8080ff"},
                    {"label": "dissipated, slave's (mJ)", "stroke": "#ff8080"},
                ),
                title="Passivity observers and their controllers",
                aspect=1.6,
                scales=scales(1.0, signed=True),
            )
            self.plot_drift = gui.add_uplot(
                (np.zeros(1),) * 2,
                (t, {"label": "mapped master to slave tool (mm)", "stroke": "black"}),
                title="The two sides apart (drift at rest)",
                aspect=2.0,
                scales=scales(1.0),
            )
        self._history: deque[tuple[float, ...]] = deque(maxlen=int(PLOT_SECONDS * RENDER_HZ))

    def record(self, s: State) -> None:
        """Record snapshot ``s``'s channel figures (J as mJ, m as mm), each frame
        (``plots.is_new``: none while paused, afresh after a reset)."""
        if not is_new(self._history, s.time):
            return
        (om, os_), (dm, ds) = (
            ((0.0, 0.0), (0.0, 0.0))
            if s.channel is None
            else (s.channel.observed, s.channel.dissipated)
        )
        self._history.append((s.time, om * 1e3, os_ * 1e3, dm * 1e3, ds * 1e3, s.separation * 1e3))

    def show(self, s: State) -> None:
        """The folder's line for snapshot ``s``, and its plots redrawn from the history."""
        self.channel_line.content = channel_line(s.channel)
        if not self._history:
            return
        a = np.array(self._history).T
        ago = a[0] - a[0, -1]
        self.plot_channel_energy.data = (ago, a[1], a[2], a[3], a[4])
        self.plot_drift.data = (ago, a[5])

    def _set_channel(self) -> None:
        """The Channel folder's four controls, read together, as ``set_channel`` (the
        impedance and drift rate in force kept)."""
        ch = self._tele.channel
        self._tele.set_channel(
            delay=c.number(self.delay.value, "delay_ms", 0.0, 2000.0) * 1e-3,
            jitter=c.number(self.jitter.value, "jitter_ms", 0.0, 100.0) * 1e-3,
            loss=c.number(self.loss.value, "loss_percent", 0.0, 50.0) / 100.0,
            scheme=c.choice(self.scheme.value, "scheme", SCHEMES),
            seed=ch["seed"],
            impedance=ch["impedance"],
            drift_rate=ch["drift_rate"],
        )

    def in_force(self) -> list[tuple[Any, Any]]:
        """The folder's controls with the channel's settings in force (``c.show_in_force``)."""
        ch = self._tele.channel
        return [
            (self.delay, round(ch["delay"] * 1e3, 3)),
            (self.jitter, round(ch["jitter"] * 1e3, 3)),
            (self.loss, round(ch["loss"] * 100.0, 3)),
            (self.scheme, ch["scheme"]),
        ]

    def show_in_force(self, only: Any = None) -> None:
        """Write the channel in force into the folder's controls, or ``only`` that one."""
        c.show_in_force(self.in_force(), only)


__all__ = ["ChannelPanel", "channel_line"]
