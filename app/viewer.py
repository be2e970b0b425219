"""The browser app: ``TeleopApp``, a facade over the parts it makes and owns, which show
one ``Teleoperator``; it keeps the render loop, the status line and the About tab.

A thin view over ``teleop_core.Teleoperator``; no control law lives here. Data flow
(docs/architecture.md):
GUI callbacks only check what they were sent and call the Teleoperator's commands; the
``RealTimeLoop`` thread steps it; ``render`` runs at 30 Hz on its own thread, reads the
latest snapshot and the bodies' poses once, and ``Scene.draw`` moves every viser node
from them inside one ``server.atomic()``. The parts, each in its own module and each
given what it needs: ``app.callbacks`` (the callbacks every control is made with, and
the notifications), ``app.scene`` (the arms, the hand's gizmo, ghost and spring, the
command, the master's reach), ``app.hand`` (the hand's target), ``app.control_panel``
(the Control tab, which owns its Arms, Presets, Scene file, Channel and Recording
folders), ``app.walls_panel`` (the Walls tab), ``app.plots`` (the Plots tab and the
studies) and ``app.tab_view`` (what each browser tab draws its own way).

No client can corrupt what the app runs on: each callback checks the value it was sent
(``app.controls``) and writes the value in force back into its control; the render loop
reads the app's own state, never a control (view settings are per tab:
``app.tab_view``); any error in a command, an upload or a frame is reported and the
simulation runs on. ``app.guard`` refuses, before viser acts on them, the messages the
browser never sends; what either needs of viser's private API is in ``app.viser_private``.
"""

from __future__ import annotations

import contextlib
import html
import logging
import re
import threading
import time
from typing import Any

import numpy as np
import viser

from app.callbacks import Callbacks
from app.control_panel import ControlPanel
from app.hand import HandTarget
from app.plots import RENDER_HZ, Plots, tracking_error
from app.realtime import RealTimeLoop
from app.scene import Scene
from app.tab_view import TabViews
from app.walls_panel import WallsPanel
from teleop_core import State, Teleoperator

log = logging.getLogger(__name__)

CATCH_UP = 8  # late frames the render loop makes up for (a quarter of a second)
STATUS_LINES = 5  # the status box's height, fixed: the controls below it never move
ABOUT = """\
**Stiffness control of teleoperators with redundant, dissimilar kinematics**

J. F. Jansen, R. Kress, S. Babcock and W. Hamel, Oak Ridge National Laboratory,
CONF-9008103-1, IEEE International Conference on Systems Engineering, 1990.

By default a 6-DOF Kraft-style master and a 7-DOF CESARm-style slave, both under
Cartesian stiffness control with an Euler-parameter orientation error; the Arms folder
(Control tab) picks any pair of the library instead. Drag the handle's gizmo: it is the
target of a spring/dashpot hand that pulls the master; the slave follows.

**The arm models are approximations.** The real dimensions and masses of the Kraft
KMC 9100-MC and the CESARm are not public, and the library's other arms are marked
where they are approximate; see `assets/README.md`.
"""


class TeleopApp:
    """The viser scene and GUI over one ``Teleoperator`` and its real-time loop.

    A facade over the parts it makes and owns: ``callbacks`` (``app.callbacks``), ``scene``,
    ``hand`` (the hand's target, ``app.hand``), ``control`` (the Control tab), ``walls``
    (the Walls tab) and ``plots`` (the Plots tab). Each part is given what it needs; the
    app draws them each frame and offers scripts and tests a few commands (``apply_preset``,
    ``reset``, ``home_target``, ``set_hand_target``, ``load_scene_bytes``)."""

    def __init__(
        self,
        tele: Teleoperator,
        server: viser.ViserServer,
        loop: RealTimeLoop,
        session: Any = None,
        guard: Any = None,
    ):
        self.tele, self.server, self.loop = tele, server, loop
        self.session = session  # the ``app.session.Session`` that runs this app, if any
        self.guard = guard  # the ``app.guard.Guard`` in front of the server, if any
        self._stop = threading.Event()
        self._frame_errors: set[str] = set()
        self._status_at = 0.0
        self.frames = 0  # scene updates published, for the real-time measurement
        self.home = tele.state  # the state at the start: where Home puts the hand back
        self.callbacks = Callbacks(server)
        self.scene = Scene(server, tele, self.home)
        self.hand = HandTarget(tele, self.scene, self.home, self.callbacks)
        gui = server.gui
        self.status = gui.add_html(status_box("Starting..."))
        tabs = gui.add_tab_group()
        with tabs.add_tab("Control"):
            self.control = ControlPanel(
                server,
                tele,
                loop,
                self.scene,
                self.hand,
                self.callbacks,
                self.home,
                session,
                self._walls_changed,
            )
        with tabs.add_tab("Walls"):
            self.walls = WallsPanel(server, tele, self.home, self.callbacks)
        with tabs.add_tab("Plots"):
            self.plots = Plots(gui, tele, self.callbacks, RENDER_HZ)
        with tabs.add_tab("About"):
            gui.add_markdown(ABOUT)
        self._thread = threading.Thread(target=self._render_loop, name="render", daemon=True)

    # ------------------------------------------------------------------ life cycle
    def start(self) -> None:
        self._thread.start()

    def stop(self) -> None:
        self._stop.set()
        self._thread.join(2.0)

    # ---------------------------------------------------------------------- parts
    @property
    def gizmo(self) -> Any:
        """The hand's target: a control of the Control tab, drawn in the scene."""
        return self.hand.gizmo

    @property
    def tabs(self) -> TabViews:
        """Every connected browser tab's own view (``app.tab_view``)."""
        return self.control.tabs

    @property
    def last_notification(self) -> tuple[str, str] | None:
        """The (title, body) of the last notification sent, for tests and scripts."""
        return self.callbacks.last_notification

    def _walls_changed(self) -> None:
        self.walls.sync()

    # -------------------------------------------------------------------- commands
    def apply_preset(self, name: str) -> None:
        """Preset ``name`` (``app.presets.PRESETS``), from a fresh reset."""
        self.control.presets.apply(name)

    def reset(self) -> None:
        """What the Reset button does (``ControlPanel.reset``)."""
        self.control.reset()

    def home_target(self) -> None:
        """What the Home button does: the hand's target back where it started."""
        self.hand.home()

    def set_hand_target(self, position: Any, wxyz: Any) -> None:
        """Move the hand's target (clamped to the master's reach) and the gizmo together."""
        self.hand.set(position, wxyz)

    def load_scene_bytes(self, content: bytes, event: Any = None) -> bool:
        """Parse and apply a scene file (a file for other arms switches to them first); a
        bad one is refused with a message, changing nothing. Returns whether it loaded."""
        return self.control.scene_file.load_bytes(content, event)

    # ---------------------------------------------------------------------- render
    def _render_loop(self) -> None:
        period = 1.0 / RENDER_HZ
        next_frame = time.perf_counter()
        while not self._stop.is_set():
            self.render_safely()
            # A fixed schedule: a frame the machine made late is made up at once (so the
            # rate holds at RENDER_HZ), but never more than CATCH_UP frames' worth.
            next_frame = max(next_frame + period, time.perf_counter() - CATCH_UP * period)
            delay = next_frame - time.perf_counter()
            if delay > 0:
                time.sleep(delay)

    def render_safely(self) -> bool:
        """One frame; a failure is logged (once for each kind) and shown, and the next frame
        is drawn as usual. False if this frame failed."""
        try:
            self.render()
            return True
        except Exception as err:  # noqa: BLE001 - a drawing error must not stop the server
            kind = f"{type(err).__name__}: {err}"[:200]
            if kind not in self._frame_errors and len(self._frame_errors) < 20:
                self._frame_errors.add(kind)
                log.exception("a frame failed (logged once; drawing goes on): %s", kind)
                with contextlib.suppress(Exception):
                    self.status.content = status_box(
                        f"**display error: {kind}** (the simulation runs on)"
                    )
            return False

    def render(self) -> None:
        """One frame: the latest snapshot and the bodies' poses, read once, and every node
        moved to them (``Scene.draw``)."""
        self.hand.step()
        s, poses = self.tele.latest()  # one instant's, as the simulation thread published it
        self.scene.draw(s, poses, self.plots, self.tabs)
        self.control.record(s)
        self.frames += 1
        now = time.perf_counter()
        if now - self._status_at > 0.5:
            self._status_at = now
            self.status.content = status_box(self.status_line(s))
            self.control.show(s)
            self.walls.draw_if_changed()

    def status_line(self, s: State) -> str:
        """The status box's lines: the clock and the loop's pace; what the operator feels and
        the slave touches, and how far the slave is from the command; what is acting."""
        st = self.loop.status()
        factor = f"{st.real_time_factor:.2f}" if st.control_rate > 0 else "(measuring)"
        clock = f"**t = {s.time:.1f} s** · real-time factor {factor} · lag {st.lag * 1e3:.1f} ms"
        mm, deg = tracking_error(s)
        felt = (
            f"felt **{np.linalg.norm(s.reflected_wrench[:3]):.1f} N** · contact "
            f"{np.linalg.norm(s.contact_force):.1f} N · force_ratio {self.tele.force_ratio:.2f}"
        )
        error = f"error {mm:.1f} mm, {deg:.1f} deg · L {s.lyapunov * 1e3:.1f} mJ"
        parts = [f"{st.control_rate:.0f} ticks/s (T = {self.tele.control_period * 1e3:g} ms)"]
        if st.paused:
            parts.append("**paused**")
        if s.clutched:
            parts.append("clutch held")
        if s.safe_stop:
            parts.append("**safe-stopped** (see Safety)")
        if s.limits_active:
            parts.append("limits: " + ", ".join(s.limits_active))
        if st.error:
            parts.append(f"**stopped: {st.error}**")
        elif st.warning:
            parts.append(f"warning: {st.warning}")
        if len(parts) == 1:
            parts.append("running")
        return "\n".join((clock, felt, error, " · ".join(parts)))


def status_box(text: str) -> str:
    """``text`` (lines; ``**bold**``) as the status box's HTML: ``STATUS_LINES`` lines high
    whatever it says, a longer text cut off at the box's end."""
    body = re.sub(r"\*\*(.+?)\*\*", r"<b>\1</b>", html.escape(text)).replace("\n", "<br>")
    return (
        f'<div style="height: {1.35 * STATUS_LINES}em; line-height: 1.35em; overflow: hidden;'
        f' font-size: 0.85em; padding: 0 0.5em">{body}</div>'
    )


__all__ = ["TeleopApp", "status_box"]
