"""Record, replay and export (``teleop_core.record.recording``, ``replay``, ``export``,
``compare``): the journal made again exactly, counterfactual replays, the export read back
by its own readers, and the bad recordings refused."""

from __future__ import annotations

import csv
import json
import subprocess
import sys

import numpy as np
import pytest

from teleop_core import Teleoperator
from teleop_core.record.recording import MAX_BYTES, Recording
from teleop_core.record.replay import Replayer


def drive(tele, seconds, press=0.03, every=10):
    """The hand pressing the slave into the table below it and moving along it, then
    letting go: commands every ``every`` ticks, state read now and then."""
    s = tele.state
    p0, q0 = np.array(s.hand_target_position), np.array(s.hand_target_wxyz)
    ticks = round(seconds / tele.control_period)
    for k in range(ticks):
        if k % every == 0:
            depth = press * min(1.0, k / 2000) if k < 0.8 * ticks else 0.0
            tele.set_hand_target(p0 + [0.02 * np.sin(k / 900), 0.01 * np.sin(k / 1300), -depth], q0)
        if k % 97 == 0:
            _ = tele.state  # a read between ticks changes nothing
        tele.step(1)


def table(tele):
    tool = np.array(tele.state.slave.tool_position)
    return tele.add_wall(tool + [0, 0, -0.07], [0.4, 0.4, 0.1])


@pytest.fixture(scope="module")
def session():
    """A recorded session started mid-run: 0.5 s before, then a table, a gain change, a
    clutch and a release, and 60 s of the hand. Returns the loop and its recording."""
    tele = Teleoperator()
    tele.step(500)
    tele.start_recording()
    table(tele)
    tele.set_gains(K_ps=2600.0)
    tele.clutch(True)
    tele.step(300)
    tele.clutch(False)
    drive(tele, 60.0)
    return tele, tele.stop_recording()


def test_save_load_replay_is_exact_after_60s(session, tmp_path):
    """Round trip: save, load, replay; every joint angle and speed equal to 1e-9 after 60 s
    (they come out bit for bit)."""
    tele, recording = session
    assert recording.seconds == pytest.approx(60.3)
    recording.save(tmp_path / "r.json")
    replayer = Replayer(Recording.load(tmp_path / "r.json"))
    assert np.isnan(replayer.deviation())  # not at the end yet
    replayer.run_to(replayer.end)
    assert replayer.deviation() == 0.0  # the file's own end_q, met bit for bit
    again = replayer.tele
    for arm in ("master", "slave"):
        a, b = getattr(again.state, arm), getattr(tele.state, arm)
        assert np.max(np.abs(np.array(a.q) - b.q)) <= 1e-9
        assert np.max(np.abs(np.array(a.qd) - b.qd)) <= 1e-9
    assert again.state.time == tele.state.time
    assert len(again.walls) == 1 and again.gains.K_ps == 2600.0


def test_a_replay_can_itself_be_recorded_and_replayed(session):
    """The replayed loop journals what it ran: recorded in its turn, it replays the same."""
    _, recording = session
    shorter = Recording(
        dict(recording.header, end_tick=recording.header["start_tick"] + 3000),
        tuple(c for c in recording.commands if c[0] <= recording.header["start_tick"] + 3000),
    )
    r = Replayer(shorter)
    r.run_to(r.start)
    r.tele.start_recording()
    r.run_to(r.end)
    twice = Teleoperator.replay(r.tele.stop_recording())
    assert np.array_equal(twice.state.slave.q, r.tele.state.slave.q)


def press_and_hold():
    """A press into the table held still for its last 3 s."""
    tele = Teleoperator()
    tele.start_recording()
    table(tele)
    s = tele.state
    tele.set_hand_target(np.array(s.hand_target_position) + [0, 0, -0.03], s.hand_target_wxyz)
    tele.step(5000)
    return tele.stop_recording()


def test_counterfactual_alphas_each_reflect_at_their_force_ratio():
    """The same hand motion under alpha 0.5 and 1: each ends feeling force_ratio times the
    contact (to 5%), and the stiffer force scale presses less."""
    recording = press_and_hold()
    ends = {}
    for alpha in (0.5, 1.0):
        tele = Teleoperator.replay(recording, gains={"alpha": alpha})
        s = tele.state
        contact = np.linalg.norm(s.contact_force)
        felt = np.linalg.norm(s.reflected_wrench[:3])
        assert contact > 1.0
        assert felt / (tele.force_ratio * contact) == pytest.approx(1.0, abs=0.05)
        ends[alpha] = contact
    assert ends[1.0] < 0.8 * ends[0.5]


def test_counterfactual_with_another_pair_moves_relative_to_home():
    recording = press_and_hold()
    r = Replayer(recording, master="puma560", slave="panda")
    r.run_to(r.start + 1)
    x0, _ = r.tele.hand_home
    assert np.allclose(r.tele.state.hand_target_position, x0 + [0, 0, -0.03])


def test_export_csv_and_parquet_read_back(tmp_path):
    pq = pytest.importorskip("pyarrow.parquet")
    recording = press_and_hold()
    recording.export(tmp_path / "s.csv", every=50)
    recording.export(tmp_path / "s.parquet", every=50)
    with (tmp_path / "s.csv").open() as f:
        rows = list(csv.DictReader(f))
    t = pq.read_table(tmp_path / "s.parquet")
    assert len(rows) == t.num_rows == 101
    assert "q_slave_6" in t.column_names and "q_master_5" in t.column_names
    assert t.column("time").type == "double"
    last = {k: v[-1] for k, v in t.to_pydict().items()}
    assert float(rows[-1]["q_slave_3"]) == last["q_slave_3"]
    assert last["contacts"] >= 1 and last["contact_force_z"] > 1.0
    assert last["limits"] == "" and last["safe_stop"] == ""


def test_compare_prints_the_variants_and_plots(tmp_path):
    path = tmp_path / "r.json"
    press_and_hold().save(path)
    out = subprocess.run(
        [
            sys.executable,
            "-m",
            "teleop_core.studies.compare",
            str(path),
            "--vary",
            "alpha=0.5,1",
            "--every",
            "20",
            "--png",
            str(tmp_path / "c.png"),
        ],
        capture_output=True,
        text=True,
        check=True,
    ).stdout
    rows = [r for r in out.splitlines() if r.startswith("| ") and "variant" not in r]
    assert [r.split("|")[1].strip() for r in rows] == ["as recorded", "alpha=0.5", "alpha=1"]
    assert rows[0].split("|")[2:] == rows[1].split("|")[2:]  # alpha 0.5 is the default
    assert (tmp_path / "c.png").stat().st_size > 10_000


def doc(recording):
    return json.loads(recording.to_json())


BAD = {
    "truncated": lambda d, text: text[: len(text) // 2],
    "wrong version": lambda d, text: json.dumps({**d, "version": 99}),
    "wrong format": lambda d, text: json.dumps({**d, "format": "scene"}),
    "wrong model hash": lambda d, text: json.dumps(
        {**d, "arms": {**d["arms"], "slave": {**d["arms"]["slave"], "sha256": "0" * 64}}}
    ),
    "not UTF-8": lambda d, text: text.encode("utf-16"),
    "a command with NaN": lambda d, text: text.replace(
        '"_put_hand_target",[{"a":[', '"_put_hand_target",[{"a":[NaN,', 1
    ),
    "an unknown command": lambda d, text: json.dumps({**d, "commands": [[0, "exec", []]]}),
    "ticks out of order": lambda d, text: json.dumps(
        {**d, "commands": [[9, "reset", []], [0, "reset", []]]}
    ),
    "no arms": lambda d, text: json.dumps({k: v for k, v in d.items() if k != "arms"}),
}
WHY = {
    "truncated": "cut short",
    "wrong version": "version 99",
    "wrong format": "not a teleop-recording",
    "wrong model hash": "not the model recorded",
    "not UTF-8": "not UTF-8",
    "a command with NaN": "NaN",
    "an unknown command": "unknown command 'exec'",
    "ticks out of order": "out of order",
    "no arms": "'arms'",
}


@pytest.mark.parametrize("case", BAD)
def test_a_bad_recording_is_refused_naming_the_mismatch(case, tmp_path):
    recording = press_and_hold() if case == "wrong model hash" else _small()
    d = doc(recording)
    data = BAD[case](d, recording.to_json())
    path = tmp_path / "bad.json"
    path.write_bytes(data if isinstance(data, bytes) else data.encode())
    with pytest.raises(ValueError, match=WHY[case]):
        Teleoperator.replay(Recording.load(path))


def test_a_huge_recording_is_refused_before_it_is_read(tmp_path):
    path = tmp_path / "huge.json"
    with path.open("wb") as f:
        f.truncate(MAX_BYTES + 1)
    with pytest.raises(ValueError, match="over the"):
        Recording.load(path)


def test_recording_twice_or_stopping_unstarted_is_refused():
    tele = Teleoperator()
    with pytest.raises(ValueError, match="not recording"):
        tele.stop_recording()
    tele.start_recording()
    with pytest.raises(ValueError, match="already recording"):
        tele.start_recording()
    assert tele.recording == 0.0
    tele.step(10)
    assert tele.recording == pytest.approx(0.01)


def _small():
    tele = Teleoperator()
    tele.start_recording()
    s = tele.state
    tele.set_hand_target(np.array(s.hand_target_position) + [0, 0, -0.01], s.hand_target_wxyz)
    tele.step(20)
    return tele.stop_recording()
