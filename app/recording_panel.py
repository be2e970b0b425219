"""The Control tab's Recording folder: Record (with the time recorded), Download recording
and Load recording; and, while a recording replays, its timeline: play and pause, the
time slider, the speed, and Take over here (``app.replay_session``).

A mixin of ``TeleopApp`` (it uses the app's ``tele``, ``server``, ``loop``, ``session``,
``_input``, ``_notify``, ``_refused`` and ``_show_target``).
"""

from __future__ import annotations

from app import controls as c
from teleop_core.errors import ConfigError
from teleop_core.record.recording import Recording

__all__ = ["SPEEDS", "RecordingPanel"]

SPEEDS = ("0.25", "0.5", "1", "2", "4")  # the timeline's speeds, x real time
FILE = "teleop_recording.json"


class RecordingPanel:
    def _build_recording_folder(self, gui, act) -> None:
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
        self.timeline = None
        if self.session is not None and self.session.replay is not None:
            self._build_timeline(gui, act)

    def _build_timeline(self, gui, act) -> None:
        replayer, name = self.session.replay
        seconds = replayer.recording.seconds
        with gui.add_folder("Replay"):
            self.replay_line = gui.add_markdown(f"Replaying {name}.")
            self.play_button = gui.add_button("Pause" if not self.loop.paused else "Play")
            self.play_button.on_click(act(lambda _: self._toggle_play()))
            step = max(0.01, round(seconds / 500, 2))
            self.timeline = gui.add_slider(
                "Time (s)", 0.0, max(seconds, step), step, self._replay_time()
            )
            self.timeline.on_update(self._input(self._seek, lambda only=None: None))
            self.speed = gui.add_dropdown("Speed (x real time)", SPEEDS, initial_value="1")
            self.speed.on_update(
                self._input(lambda v: self.loop.set_speed(float(c.choice(v, "speed", SPEEDS))))
            )
            self.take_over = gui.add_button("Take over here", color="green")
            self.take_over.on_click(act(lambda event: self.session.take_over(event)))

    def _last(self):
        return None if self.session is None else self.session.recording

    def _toggle_recording(self, event) -> None:
        if self.tele.recording is None:
            self.tele.start_recording()
            self.record_button.label = "Stop recording"
            return
        self.session.recording = self.tele.stop_recording()
        self.record_button.label = "Record"
        self.download_recording.disabled = False
        self._notify(
            event,
            "Recorded",
            f"{self.session.recording.seconds:.1f} s: Download recording saves it",
            error=False,
        )

    def _download_recording(self, event) -> None:
        recording = self._last()
        if recording is None:
            raise ConfigError("nothing recorded yet: press Record, then Stop recording")
        (event.client or self.server).send_file_download(
            FILE, recording.to_json().encode(), save_immediately=True
        )

    def _load_recording(self, event) -> None:
        upload = event.target.value
        recording = Recording.parse(upload.content)  # refused here, with its reason (size too)
        self.session.play_later(recording, upload.name or FILE, event)

    def _toggle_play(self) -> None:
        if self.loop.paused:
            self.loop.resume()
        else:
            self.loop.pause()
        self.play_button.label = "Pause" if not self.loop.paused else "Play"

    def _seek(self, value) -> None:
        replayer, _ = self.session.replay
        self.session.seek(c.number(value, "time", 0.0, replayer.recording.seconds))

    def _replay_time(self) -> float:
        return self.session.replay[0].seconds

    def _show_recording(self) -> None:
        """The folder's lines, every half second: the time recorded, the replay's time."""
        seconds = self.tele.recording
        if seconds is not None:
            self.record_line.content = f"**Recording: {seconds:.1f} s**"
        elif self._last() is not None:
            self.record_line.content = f"Recorded {self._last().seconds:.1f} s."
        if self.timeline is not None:
            replayer = self.session.replay[0]
            t, total = replayer.seconds, replayer.recording.seconds
            c.show(self.timeline, round(t, 2))
            state = "paused" if self.loop.paused else f"playing at {self.loop.speed:g}x"
            if replayer.tick == replayer.end:
                state = (
                    f"at its end; the joints are {replayer.deviation():.1g} rad from the "
                    "recording's"
                )
            self.replay_line.content = f"Replaying: {t:.2f} / {total:.2f} s, {state}."
            self.play_button.label = "Pause" if not self.loop.paused else "Play"
            self._show_target()
