"""The browser app's Recording folder, driven server-side: record, download, load a
recording into a replay with a timeline (live commands refused meanwhile), seek, take over;
a bad file changes nothing."""

from __future__ import annotations

import numpy as np
import pytest
from test_app_arms import choose, wait_for
from viser._gui_handles import GuiEvent, UploadedFile

from teleop_core.record.recording import Recording


def click(handle) -> None:
    for callback in list(handle._impl.update_cb):
        callback(GuiEvent(client=None, client_id=None, target=handle))


def upload(handle, content: bytes, name="r.json") -> None:
    handle._impl.value = UploadedFile(name, content)
    for callback in list(handle._impl.update_cb):
        callback(GuiEvent(client=None, client_id=None, target=handle))


def recorded(session, seconds=1.0):
    """Record ``seconds`` of the live session with the hand moved down 2 cm."""
    app, tele = session.app, session.tele
    click(app.control.recording.record_button)
    assert (
        tele.recording is not None and app.control.recording.record_button.label == "Stop recording"
    )
    s = tele.state
    app.set_hand_target(np.array(s.hand_target_position) + [0, 0, -0.02], s.hand_target_wxyz)
    t0 = tele.time
    wait_for(lambda: tele.time > t0 + seconds)
    click(app.control.recording.record_button)
    assert tele.recording is None and not app.control.recording.download_recording.disabled
    return session.recording


def test_record_then_load_replays_with_a_timeline_then_take_over(session):
    tele = session.tele
    tele.add_wall(tele.state.slave.tool_position - [0, 0, 0.07], [0.4, 0.4, 0.1])
    recording = recorded(session)
    live = session.tele
    upload(session.app.control.recording.load_recording, recording.to_json().encode())
    wait_for(lambda: session.replays == 1)
    replay, app = session.tele, session.app
    assert replay is not live and app.control.recording.timeline is not None
    assert len(replay.walls) == 1
    wait_for(lambda: len(app.walls.shown) == 1)  # the replay's wall, drawn
    with pytest.raises(ValueError, match="replaying"):
        replay.set_gains(alpha=1.0)  # from this thread: refused while it replays
    wait_for(lambda: session.loop.paused)  # played to its end, and stopped there
    end = session.replay[0].tick
    assert end == recording.header["end_tick"]
    # the replay's end is the recording's: the slave where the live loop had it then
    again = Recording.parse(recording.to_json())
    from teleop_core import Teleoperator

    exact = Teleoperator.replay(again)
    assert np.array_equal(replay.state.slave.q, exact.state.slave.q)
    choose(app.control.recording.timeline, 0.25)  # seek back: made again up to there
    wait_for(lambda: session.replays == 2)
    wait_for(lambda: abs(session.app.control.recording.replay_time() - 0.25) < 0.01)
    click(session.app.control.recording.take_over)
    wait_for(lambda: session.replay is None)
    taken = session.tele
    taken.set_gains(alpha=1.0)  # live again
    assert taken.gains.alpha == 1.0


def test_a_bad_recording_file_is_refused_and_nothing_changes(session):
    tele, app = session.tele, session.app
    upload(app.control.recording.load_recording, b"{not json")
    assert app.last_notification[0] == "Not done"
    assert "not JSON" in app.last_notification[1]
    assert session.tele is tele and session.replay is None
