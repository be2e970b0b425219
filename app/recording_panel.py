"""The Control tab's Recording folder: Record (with the time recorded), Download recording
and Load recording; and, while a recording replays, its timeline: play and pause, the
time slider, the speed, and Take over here (``app.replay_session``).

``RecordingPanel`` is given the Teleoperator, its real-time loop, the session that keeps
the last recording and runs replays (``app.session``; or None), the callbacks and the
hand's target (which it shows where the replay has it).
"""

from __future__ import annotations

from typing import Any

import viser

from app import controls as c
from app.callbacks import Callbacks, nothing
from app.hand import HandTarget
from app.realtime import RealTimeLoop
from teleop_core import Teleoperator
from teleop_core.errors import ConfigError
from teleop_core.record.recording import Recording

__all__ = ["SPEEDS", "RecordingPanel"]

SPEEDS = ("0.25", "0.5", "1", "2", "4")  # the timeline's speeds, x real time
FILE = "teleop_recording.json"


class RecordingPanel:
    """The Recording folder, and the Replay folder while the session replays."""

    def __init__(
        self,
        server: viser.ViserServer,
        tele: Teleoperator,
        loop: RealTimeLoop,
        session: Any,
        callbacks: Callbacks,
        hand: HandTarget,
    ):
        self._server, self._tele, self._loop, self._session = server, tele, loop, session
        self._notify, self._hand = callbacks.notify, hand
        gui, act = server.gui, callbacks.action
        with gui.add_folder("Recording"):
            self.record_button = gui.add_button("Record")
            self.record_button.on_click(act(self._toggle_recording))
            self.record_line = gui.add_markdown("Not recording.")
            self.download_recording = gui.add_button(
                "Download recording", disabled=self._last() is None
            )
            self.download_recording.on_click(act(self._download_recording))
            self.load_recording = gui.add_upload_button(
                "Load recording", mime_type="application/json"
            )
            self.load_recording.on_upload(act(self._load_recording))
        self.timeline: Any = None
        if session is not None and session.replay is not None:
            self._build_timeline(gui, callbacks)

    def _build_timeline(self, gui: Any, callbacks: Callbacks) -> None:
        act, loop, session = callbacks.action, self._loop, self._session
        replayer, name = session.replay
        seconds = replayer.recording.seconds
        with gui.add_folder("Replay"):
            self.replay_line = gui.add_markdown(f"Replaying {name}.")
            self.play_button = gui.add_button("Pause" if not loop.paused else "Play")
            self.play_button.on_click(act(lambda _: self._toggle_play()))
            step = max(0.01, round(seconds / 500, 2))
            self.timeline = gui.add_slider(
                "Time (s)", 0.0, max(seconds, step), step, self.replay_time()
            )
            self.timeline.on_update(callbacks.input(self._seek, nothing))
            self.speed = gui.add_dropdown("Speed (x real time)", SPEEDS, initial_value="1")
            self.speed.on_update(
                callbacks.input(
                    lambda v: loop.set_speed(float(c.choice(v, "speed", SPEEDS))), nothing
                )
            )
            self.take_over = gui.add_button("Take over here", color="green")
            self.take_over.on_click(act(lambda event: session.take_over(event)))

    def _last(self) -> Recording | None:
        return None if self._session is None else self._session.recording

    def _toggle_recording(self, event: Any) -> None:
        if self._tele.recording is None:
            self._tele.start_recording()
            self.record_button.label = "Stop recording"
            return
        recording = self._tele.stop_recording()
        self._session.recording = recording
        self.record_button.label = "Record"
        self.download_recording.disabled = False
        self._notify(
            event,
            "Recorded",
            f"{recording.seconds:.1f} s: Download recording saves it",
            error=False,
        )

    def _download_recording(self, event: Any) -> None:
        recording = self._last()
        if recording is None:
            raise ConfigError("nothing recorded yet: press Record, then Stop recording")
        (event.client or self._server).send_file_download(
            FILE, recording.to_json().encode(), save_immediately=True
        )

    def _load_recording(self, event: Any) -> None:
        upload = event.target.value
        recording = Recording.parse(upload.content)  # refused here, with its reason (size too)
        self._session.play_later(recording, upload.name or FILE, event)

    def _toggle_play(self) -> None:
        if self._loop.paused:
            self._loop.resume()
        else:
            self._loop.pause()
        self.play_button.label = "Pause" if not self._loop.paused else "Play"

    def _seek(self, value: Any) -> None:
        replayer, _ = self._session.replay
        self._session.seek(c.number(value, "time", 0.0, replayer.recording.seconds))

    def replay_time(self) -> float:
        """The replay's time (s into the recording)."""
        return self._session.replay[0].seconds

    def show(self) -> None:
        """The folder's lines, every half second: the time recorded, the replay's time."""
        seconds = self._tele.recording
        last = self._last()
        if seconds is not None:
            self.record_line.content = f"**Recording: {seconds:.1f} s**"
        elif last is not None:
            self.record_line.content = f"Recorded {last.seconds:.1f} s."
        if self.timeline is not None:
            loop = self._loop
            replayer = self._session.replay[0]
            t, total = replayer.seconds, replayer.recording.seconds
            c.show(self.timeline, round(t, 2))
            state = "paused" if loop.paused else f"playing at {loop.speed:g}x"
            if replayer.tick == replayer.end:
                state = (
                    f"at its end; the joints are {replayer.deviation():.1g} rad from the "
                    "recording's"
                )
            self.replay_line.content = f"Replaying: {t:.2f} / {total:.2f} s, {state}."
            self.play_button.label = "Pause" if not loop.paused else "Play"
            self._hand.show()
