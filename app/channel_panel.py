"""The Control tab's Channel (time delay) folder: the one-way delay, jitter, loss and
scheme between the two sides (``Teleoperator.set_channel``), set together, and what
the channel did over the last second (``State.channel``).

A mixin of ``TeleopApp``, as ``ControlPanel`` is (it uses the app's ``tele`` and
``_input``); ``ControlPanel`` builds the folder in its place and shows its values in
force with the others.
"""

from __future__ import annotations

from app import controls as c
from teleop_core.channel import SCHEMES

SCHEME_HINT = ("What the channel's ends do about the delay. none: the paper's coupling, "
               "messages only delayed; it is not passive across a delay, and the energy "
               "watchdog stops it. The passivity schemes (TDPA, wave variables) are not "
               "built yet.")  # fmt: skip


def channel_line(figures) -> str:
    """The Channel folder's text: what the channel did over the last second
    (``State.channel``), or that the link is direct."""
    if figures is None:
        return "Direct link: each message arrives in the tick it is sent."
    (mean_s, most_s), (mean_m, most_m) = figures.delay_to_slave, figures.delay_to_master
    return (f"Last second: commands {mean_s * 1e3:.0f} ms old (at most {most_s * 1e3:.0f}), "
            f"wrenches {mean_m * 1e3:.0f} ms (at most {most_m * 1e3:.0f}); lost "
            f"{figures.loss[0] * 100:.1f}% and {figures.loss[1] * 100:.1f}%.")


class ChannelPanel:
    def _build_channel_folder(self, gui) -> None:
        with gui.add_folder("Channel (time delay)"):
            ch = self.tele.channel
            self.delay = gui.add_slider("One-way delay (ms)", 0.0, 2000.0, 5.0, ch["delay"] * 1e3)
            self.jitter = gui.add_slider("Jitter (ms)", 0.0, 100.0, 1.0, ch["jitter"] * 1e3)
            self.loss = gui.add_slider("Loss (%)", 0.0, 50.0, 1.0, ch["loss"] * 100.0)
            self.scheme = gui.add_dropdown("Scheme", SCHEMES, initial_value=ch["scheme"],
                                           hint=SCHEME_HINT)  # fmt: skip
            for handle in (self.delay, self.jitter, self.loss, self.scheme):
                handle.on_update(self._input(lambda _: self._set_channel()))
            self.channel_line = gui.add_markdown(channel_line(None))

    def _set_channel(self) -> None:
        """The Channel folder's four controls, read together, as ``set_channel``."""
        self.tele.set_channel(delay=c.number(self.delay.value, "delay_ms", 0.0, 2000.0) * 1e-3,
                              jitter=c.number(self.jitter.value, "jitter_ms", 0.0, 100.0) * 1e-3,
                              loss=c.number(self.loss.value, "loss_percent", 0.0, 50.0) / 100.0,
                              scheme=c.choice(self.scheme.value, "scheme", SCHEMES),
                              seed=self.tele.channel["seed"])  # fmt: skip

    def _channel_in_force(self) -> list:
        """The folder's controls with the channel's settings in force (``c.show_in_force``)."""
        ch = self.tele.channel
        return [(self.delay, round(ch["delay"] * 1e3, 3)), (self.jitter, round(ch["jitter"] * 1e3, 3)),
                (self.loss, round(ch["loss"] * 100.0, 3)), (self.scheme, ch["scheme"])]  # fmt: skip


__all__ = ["ChannelPanel", "channel_line"]
