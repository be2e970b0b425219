"""The Plots tab's studies: "Stability map", "Transparency" and "Z-width", each run in
the background on every core (``teleop_core.studies.runner``'s local backend, its workers at a
lower priority than the loop), one at a time, with a progress line and a cancel button;
each shows its picture when it is done.

Each press used to start another heavy thread; twenty presses took the real-time factor
to 0.1 and the memory from 322 to 927 MB. Now a press while a study runs is answered
"one is running" and starts nothing.
"""

from __future__ import annotations

import functools
import logging
import threading
import time
from collections.abc import Callable
from typing import Any

import numpy as np

from app.callbacks import Callbacks
from teleop_core import Teleoperator
from teleop_core.assets import DEFAULT_PAIR
from teleop_core.errors import ConfigError
from teleop_core.studies import runner as study
from teleop_core.studies import transparency, zwidth
from teleop_core.studies.stability import max_stable_stiffness, passivity_bound

log = logging.getLogger(__name__)

__all__ = ["OneAtATime", "STABILITY_PERIODS_MS", "Studies", "WORK", "picture"]

STABILITY_PERIODS_MS = (0.5, 1.0, 2.0, 4.0, 8.0)
ZWIDTH_GRID = (10, 8)  # walls: K_e by B_e, over zwidth.grid's ranges
ZWIDTH_SECONDS = 1.0  # s a wall


class OneAtATime:
    """Runs ``work`` on a daemon thread unless an earlier one is still running."""

    def __init__(self, name: str):
        self.name = name
        self._busy = threading.Lock()

    @property
    def running(self) -> bool:
        return self._busy.locked()

    def start(self, work: Callable[[], None], on_error: Callable[[Exception], None]) -> bool:
        """Start ``work``; False (and nothing started) if one is running. An exception in
        ``work`` goes to ``on_error``, and the next press may start again."""
        if not self._busy.acquire(blocking=False):
            return False

        def run() -> None:
            try:
                work()
            except Exception as err:  # noqa: BLE001 - reported to the user, not raised
                log.exception("%s failed", self.name)
                on_error(err)
            finally:
                self._busy.release()

        try:
            threading.Thread(target=run, name=self.name, daemon=True).start()
        except BaseException:
            self._busy.release()
            raise
        return True


def picture(fig: Any) -> np.ndarray:
    """A matplotlib figure as an RGB image (h, w, 3), the figure closed."""
    import matplotlib.pyplot as plt

    fig.canvas.draw()
    image = np.asarray(fig.canvas.buffer_rgba())[..., :3].copy()
    plt.close(fig)
    return image


def stability_work(tele: Teleoperator, **options: Any) -> tuple[Any, list[float], list[Any]]:
    """The highest stable K_ps at each of ``STABILITY_PERIODS_MS``: (periods, bounds, sims).
    ``teleop_core.studies.stability`` linearises and runs the paper's pair only: another pair is
    refused, not answered with the paper's pair's numbers."""
    if tele.arms != DEFAULT_PAIR:
        raise ConfigError(
            f"the stability map is of the paper's pair {DEFAULT_PAIR} only; this "
            f"session's is {tele.arms}. Transparency and Z-width run on it"
        )
    gains, periods = tele.gains, np.array(STABILITY_PERIODS_MS)
    sims = study.run(
        max_stable_stiffness,
        [dict(control_period=T * 1e-3, gains=gains, seconds=0.8, rtol=0.2) for T in periods],
        "local",
        **options,
    )
    return periods, [passivity_bound(T * 1e-3, gains) for T in periods], [s.confirmed for s in sims]


def transparency_work(tele: Teleoperator, **options: Any) -> tuple[np.ndarray, list[Any]]:
    results = transparency.transparency(
        tele.control_period, gains=tele.gains, arms=tele.arms, backend="local", **options
    )
    return picture(transparency.plot(results)), [transparency.summary(r) for r in results]


def zwidth_work(tele: Teleoperator, **options: Any) -> tuple[np.ndarray, list[Any]]:
    z = zwidth.zwidth(
        zwidth.grid(*ZWIDTH_GRID),
        tele.control_period,
        gains=tele.gains,
        seconds=ZWIDTH_SECONDS,
        arms=tele.arms,
        backend="local",
        **options,
    )
    return picture(zwidth.plot(z)), [z.summary()]


WORK = {"Stability map": stability_work, "Transparency": transparency_work, "Z-width": zwidth_work}


class Studies:
    """The three buttons, the progress line and bar, the cancel button, and a picture per
    study, over ``tele``; ``callbacks`` report to the clients (``app.callbacks``), and
    ``show_stability(periods, bounds, sims)`` draws the stability map."""

    def __init__(
        self, gui: Any, tele: Teleoperator, callbacks: Callbacks, show_stability: Callable
    ):
        self._tele, self._callbacks, self._show_stability = tele, callbacks, show_stability
        self._runner = OneAtATime("study")
        self._cancel = threading.Event()
        self.buttons: dict[str, Any] = {}
        for name in WORK:
            self.buttons[name] = gui.add_button(
                name, hint=f"Run the {name.lower()} study in the background, on every core"
            )
            self.buttons[name].on_click(callbacks.action(functools.partial(self.start, name)))
        self.progress_line = gui.add_markdown("", visible=False)
        self.progress_bar = gui.add_progress_bar(0.0, visible=False)
        self.cancel_button = gui.add_button("Cancel study", visible=False, color="red")
        self.cancel_button.on_click(callbacks.action(lambda event: self._cancel.set()))
        self.images = {
            name: gui.add_image(np.zeros((2, 2, 3), np.uint8), label=name, visible=False)
            for name in ("Transparency", "Z-width")
        }
        self.summaries = {name: gui.add_markdown("", visible=False) for name in self.images}

    @property
    def running(self) -> bool:
        return self._runner.running

    def start(self, name: str, event: Any) -> None:
        """Run study ``name`` (one of ``WORK``) in the background, unless one is running;
        its notifications go to ``event``'s client."""
        tele, notify = self._tele, self._callbacks.notify

        def work() -> None:
            start = time.perf_counter()

            def progress(done: int, total: int) -> None:
                self.progress_bar.value = 100.0 * done / total
                self.progress_line.content = (
                    f"**{name}**: {done} of {total} runs, {time.perf_counter() - start:.0f} s"
                )

            self._cancel.clear()
            self.progress_line.content = f"**{name}**: starting its workers"
            self._show_progress(True)
            try:
                result = WORK[name](tele, progress=progress, cancel=self._cancel)
            except study.Cancelled as stopped:
                notify(event, f"{name} cancelled", str(stopped), error=False)
                return
            finally:
                self._show_progress(False)
            seconds = time.perf_counter() - start
            note = self._show(name, result)
            notify(
                event, f"{name} ready", f"in {seconds:.1f} s, in the Plots tab{note}", error=False
            )

        failed = self._callbacks.refused
        if not self._runner.start(work, lambda err: failed(event, f"{name} failed", err)):
            notify(
                event,
                name,
                "a study is being computed already; cancel it, or wait "
                "for it to appear in the Plots tab",
                error=False,
            )

    def _show_progress(self, shown: bool) -> None:
        self.progress_bar.value = 0.0
        for handle in (self.progress_line, self.progress_bar, self.cancel_button):
            handle.visible = shown

    def _show(self, name: str, result: Any) -> str:
        """Draw a finished study; returns what its notification adds."""
        if name == "Stability map":
            periods, _, sims = result
            self._show_stability(*result)
            left = [f"{T:g}" for T, s in zip(periods, sims) if not s > 0]
            return f"; at T = {', '.join(left)} ms nothing is stable" if left else ""
        image, lines = result
        self.images[name].image = image
        self.images[name].visible = True
        self.summaries[name].content = "\n".join(f"- {line}" for line in lines)
        self.summaries[name].visible = True
        return ""
