"""The browser app: ``TeleopApp``, which puts the scene, the panels and the plots over one
``Teleoperator`` and draws them; it keeps the callbacks they share, the render loop, the
status lines and the About tab.

A thin view over ``teleop_core.Teleoperator``; no control law lives here. Data flow
(docs/architecture.md): GUI callbacks only call the Teleoperator's commands; the
``RealTimeLoop`` thread steps it; ``render`` runs at 30 Hz on its own thread, reads the
latest snapshot and the bodies' poses once, and ``Scene.draw`` moves every viser node
from them inside one ``server.atomic()``. What each part shows is in its own module:
``app.scene`` (the arms, the hand's gizmo, ghost and spring, the command, the master's
reach), ``app.control_panel`` (the Control tab and its commands; its Presets and Scene
file folders are ``app.scene_files``', its Channel folder ``app.channel_panel``'s),
``app.walls_panel``
(the Walls tab), ``app.plots`` (the Plots tab and the stability map) and
``app.tab_view`` (what each browser tab draws its own way).

No client can corrupt what the app runs on: each callback checks the value it was sent
(``app.controls``) and writes the value in force back into its control; the render loop
reads the app's own state, never a control (view settings are per tab:
``app.tab_view``); any error in a command, an upload or a frame is reported and the
simulation runs on. ``app.guard`` refuses, before viser acts on them, the messages the
browser never sends.
"""

from __future__ import annotations

import contextlib
import html
import logging
import re
import threading
import time

import numpy as np
import viser

from app import controls as c
from app.arms_panel import ArmsPanel
from app.channel_panel import ChannelPanel, channel_line
from app.control_panel import ControlPanel
from app.plots import RENDER_HZ, Plots, tracking_error
from app.presets import PRESETS
from app.realtime import RealTimeLoop
from app.recording_panel import RecordingPanel
from app.scene import Scene
from app.scene_files import SceneFiles
from app.walls_panel import WallsPanel

log = logging.getLogger(__name__)

CATCH_UP = 8  # late frames the render loop makes up for (a quarter of a second)
STATUS_LINES = 5  # the status box's height, fixed: the controls below it never move
TOAST_SECONDS = (4.0, 8.0)  # how long a notification stays: news, an error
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


class TeleopApp(ControlPanel, ArmsPanel, ChannelPanel, SceneFiles, WallsPanel, RecordingPanel):
    """The viser scene and GUI over one ``Teleoperator`` and its real-time loop."""

    def __init__(self, tele, server: viser.ViserServer, loop: RealTimeLoop, session=None):
        self.tele, self.server, self.loop = tele, server, loop
        self._stop = threading.Event()
        self.preset_name = PRESETS[0]
        self._frame_errors: set[str] = set()
        self._script: tuple[float, np.ndarray, np.ndarray, float, float] | None = None
        self._status_at = 0.0
        self.frames = 0  # scene updates published, for the real-time measurement
        self.last_notification: tuple[str, str] | None = None
        self._toasts: dict[int, object] = {}  # each client's notification showing, if any
        self._toasts_lock = threading.Lock()
        self.session = session  # the ``app.session.Session`` that runs this app, if any
        home = tele.state
        self._home = home
        self.scene = Scene(server, tele, home)
        self.gizmo = self.scene.gizmo  # the hand's target: a control of the Control tab
        self.gizmo.on_update(self._on_gizmo)
        self._build_gui()
        self._thread = threading.Thread(target=self._render_loop, name="render", daemon=True)

    # ------------------------------------------------------------------ life cycle
    def start(self) -> None:
        self._thread.start()

    def stop(self) -> None:
        self._stop.set()
        self._thread.join(2.0)

    # ------------------------------------------------------------------------- GUI
    def _build_gui(self) -> None:
        gui = self.server.gui
        self.status = gui.add_html(status_box("Starting..."))
        tabs = gui.add_tab_group()
        with tabs.add_tab("Control"):
            self._build_control_panel()
        with tabs.add_tab("Walls"):
            self._build_walls_panel()
        with tabs.add_tab("Plots"):
            self.plots = Plots(self, RENDER_HZ)
        with tabs.add_tab("About"):
            gui.add_markdown(ABOUT)

    def clamp_target(self, position) -> np.ndarray:
        """The hand target kept inside the master's reach (``Scene.clamp_target``)."""
        return self.scene.clamp_target(position)

    # ------------------------------------------------------------------- callbacks
    def _notify(self, event, title: str, body: str, error: bool = True) -> None:
        """Tell the client that acted (or every client) what happened."""
        client = getattr(event, "client", None)
        clients = [client] if client is not None else list(self.server.get_clients().values())
        (log.warning if error else log.info)("%s: %s", title, body)
        self.last_notification = (title, body)
        with self._toasts_lock:  # one at a time: the new one replaces what a client shows
            for cl in clients:
                with contextlib.suppress(Exception):  # gone already, or its client
                    self._toasts.pop(cl.client_id).remove()
                self._toasts[cl.client_id] = cl.add_notification(
                    title,
                    body,
                    color="red" if error else "green",
                    auto_close_seconds=TOAST_SECONDS[error],
                )

    def _refused(self, event, title: str, err: Exception) -> None:
        """Report an exception to the client that caused it; the server runs on."""
        if not isinstance(err, ValueError):  # not a refusal the code expected: keep the trace
            log.exception("%s", title)
        self._notify(
            event,
            title,
            str(err) if isinstance(err, ValueError) else f"{type(err).__name__}: {err}",
        )

    def _command(self, call, *args, event=None, **kwargs):
        """Run one Teleoperator command; any error becomes a notification, nothing else."""
        try:
            return call(*args, **kwargs)
        except Exception as err:  # noqa: BLE001 - one client's bad value must not stop the demo
            self._refused(event, "Not applied", err)
            return None

    def _action(self, do):
        """A button's callback: ``do(event)``, any error reported to the client that pressed."""

        def callback(event) -> None:
            try:
                do(event)
            except Exception as err:  # noqa: BLE001
                self._refused(event, "Not done", err)

        return callback

    def _input(self, apply, write_back=None):
        """A control's callback: ``apply(value sent)`` checks and commands it; then the value
        in force goes back into that control, so every client sees the truth (``write_back(only=
        control)``; by default ``_show_in_force``)."""

        def callback(event) -> None:
            if c.writing():  # the app's own write-back: nothing to do
                return
            self._command(apply, event.target.value, event=event)
            (write_back or self._show_in_force)(only=event.target)

        return callback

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
        self._run_script()
        s, poses = self.tele.latest()  # one instant's, as the simulation thread published it
        self.scene.draw(s, poses, self.plots, self.tabs)
        self._record_channel(s)
        self.frames += 1
        now = time.perf_counter()
        if now - self._status_at > 0.5:
            self._status_at = now
            self.status.content = status_box(self.status_line(s))
            self.safety.content = self.safety_line(s)
            self.channel_line.content = channel_line(s.channel)
            self._draw_channel()
            self._show_recording()
            self._draw_walls_if_changed()

    def safety_line(self, s) -> str:
        """The safety folder's text: a safe stop and why (or that the watchdog is off), and
        the limits acting now."""
        if s.safe_stop:
            head = f"**Safe-stopped:** {s.safe_stop}. Both arms are held; *Resume* or *Reset*."
        elif not self.tele.limits.watchdog:
            head = (
                "**Watchdog off (demonstration):** nothing will safe-stop the loop; the "
                f"motor limits act. Excess {s.watchdog_excess * 1e3:.1f} mJ."
            )
        else:
            head = f"Running; energy watchdog at {s.watchdog_excess * 1e3:.1f} mJ."
        acting = ", ".join(s.limits_active) if s.limits_active else "none"
        return f"{head}  \nLimits acting: {acting}."

    def status_line(self, s) -> str:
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
