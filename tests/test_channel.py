"""The channel between the two sides (``teleop_core.channel.link``): delay, jitter, loss, seed.

First the channel alone, fed numbered messages (message k is the number k, sent at tick
k), then in the loop: at delay 0 the loop is the direct link bit for bit, and with a
delay the slave sees the master's motion exactly that many ticks later.
"""

from __future__ import annotations

import numpy as np
import pytest

from teleop_core import Teleoperator
from teleop_core.channel.link import COMMAND_SIZE, WRENCH_SIZE, Channel, advance, transmit


def received(channel: Channel, ticks: int) -> np.ndarray:
    """What each side holds at each tick (ticks, 2) when message k is the number k."""
    arrays = channel.arrays()
    out = np.empty((ticks, 2))
    for k in range(ticks):
        out[k, 0] = transmit(arrays, 0, np.full(COMMAND_SIZE, float(k)))[0]
        out[k, 1] = transmit(arrays, 1, np.full(WRENCH_SIZE, float(k)))[0]
        advance(arrays)
    return out


@pytest.mark.parametrize(
    ("delay", "T"),
    [(0.0, 1e-3), (0.05, 1e-3), (0.2, 1e-3), (0.0104, 2e-3), (0.5, 0.5e-3), (2.0, 1e-3)],
)
def test_a_message_arrives_exactly_round_delay_over_T_ticks_later(delay, T):
    D = round(delay / T)
    got = received(Channel(delay=delay, control_period=T), D + 300)
    ticks = np.arange(D + 300)
    expected = np.maximum(ticks - D, 0)  # before the first arrives: the first, held
    np.testing.assert_array_equal(got[:, 0], expected)
    np.testing.assert_array_equal(got[:, 1], expected)


def test_a_direct_channel_is_one_whose_delay_rounds_to_no_tick():
    assert Channel(delay=0.5e-3).direct and Channel(delay=0.4e-3).direct  # round(0.5) = 0
    assert not Channel(delay=0.6e-3).direct and not Channel(loss=0.01).direct
    assert not Channel(jitter=1e-4).direct
    np.testing.assert_array_equal(received(Channel(delay=0.5e-3), 5)[:, 0], np.arange(5))


def test_a_lost_message_leaves_the_last_one_held():
    channel = Channel(delay=0.01, loss=0.3, seed=7)
    got = received(channel, 5000)
    lost = channel.lost[:, :5000].astype(bool)  # the record of the last second (1000 ticks)
    for side in range(2):
        arrived = got[10:, side]
        # held values only ever step forward, to messages not lost, and stay put between
        assert np.all(np.diff(arrived) >= 0)
        steps = np.unique(arrived).astype(int)
        window = steps[steps >= 4000]  # the messages the record still covers
        assert not lost[side][window % 1000].any()
        assert 0.25 < channel.lost[side].mean() < 0.35
    assert 0.25 < channel.figures().loss[0] < 0.35


def test_jitter_never_reorders_and_keeps_its_mean():
    delay, jitter = 0.05, 0.01
    channel = Channel(delay=delay, jitter=jitter, seed=3)
    got = received(channel, 6000)
    ages = np.arange(6000)[:, None] - got  # ticks since the message held was sent
    assert np.all(np.diff(got[100:], axis=0) >= 0)  # never an older one after a newer one
    assert ages[100:].min() >= round((delay - 4 * jitter) / 1e-3)
    assert ages[100:].max() <= round((delay + 4 * jitter) / 1e-3) + 1
    # keeping order holds messages back behind a slow one: with jitter 10 times T the mean
    # age is the delay and about 1.2 jitters (62 ms here)
    mean_age = 1e-3 * ages[1000:].mean()
    assert delay + 0.5 * jitter < mean_age < delay + 2 * jitter, mean_age
    assert channel.figures().delay_to_slave[1] <= delay + 4 * jitter + 1e-3


def test_a_seed_makes_a_run_repeatable():
    settings = {"delay": 0.03, "jitter": 0.005, "loss": 0.2}
    a = received(Channel(**settings, seed=11), 3000)
    b = received(Channel(**settings, seed=11), 3000)
    c = received(Channel(**settings, seed=12), 3000)
    np.testing.assert_array_equal(a, b)
    assert not np.array_equal(a, c)
    assert not np.array_equal(a[:, 0], a[:, 1])  # each direction draws its own stream


def test_reset_empties_the_channel():
    channel = Channel(delay=0.02, jitter=0.002, loss=0.1, seed=5)
    first = received(channel, 500)
    channel.reset()
    np.testing.assert_array_equal(received(channel, 500), first)


def _run(tele: Teleoperator, ticks: int) -> np.ndarray:
    """The slave's joint angles (ticks, 7) after each tick, the hand's target moved 5 cm."""
    s = tele.state
    tele.set_hand_target(s.hand_target_position + [0.0, 0.05, 0.0], s.hand_target_wxyz)
    q = np.empty((ticks, 7))
    for k in range(ticks):
        tele.step(1)
        q[k] = tele.state.slave.q
    return q


def test_at_delay_zero_the_loop_is_the_direct_link_bit_for_bit():
    direct = _run(Teleoperator(), 300)
    zero = Teleoperator(channel={"delay": 0.0, "seed": 9})
    np.testing.assert_array_equal(_run(zero, 300), direct)
    below_half_a_tick = Teleoperator()
    below_half_a_tick.set_channel(delay=0.4e-3)  # rounds to 0 ticks at T = 1 ms
    np.testing.assert_array_equal(_run(below_half_a_tick, 300), direct)
    assert Teleoperator().state.channel is None


def test_the_slave_sees_the_master_move_exactly_the_delay_later():
    """With 50 ms each way the slave holds the first command for 50 ticks: bit for bit what
    it does when the master does not move at all; then it follows."""
    D = 50
    delayed = Teleoperator(channel={"delay": D * 1e-3})
    still = Teleoperator(channel={"delay": D * 1e-3})
    q = _run(delayed, 3 * D)
    q_still = np.empty_like(q)
    for k in range(3 * D):
        still.step(1)
        q_still[k] = still.state.slave.q
    np.testing.assert_array_equal(q[:D], q_still[:D])
    assert np.abs(q[-1] - q_still[-1]).max() > 1e-4  # and then it follows the master
    figures = delayed.state.channel
    # ages: 0, 1, ..., D - 1 ticks while the first is held, then D
    mean = 1e-3 * (sum(range(D)) + 2 * D * D) / (3 * D)
    assert figures.delay_to_slave == pytest.approx((mean, D * 1e-3), abs=1e-12)


def test_set_channel_is_kept_and_refused_input_changes_nothing():
    tele = Teleoperator()
    settings = tele.set_channel(delay=0.1, jitter=0.002, loss=0.05, seed=4)
    assert (
        tele.channel
        == settings
        == {
            "delay": 0.1,
            "jitter": 0.002,
            "loss": 0.05,
            "scheme": "none",
            "seed": 4,
            "impedance": None,
            "drift_rate": 2.0,
        }
    )
    for bad in (
        {"delay": 2.5},
        {"loss": -0.1},
        {"scheme": "tdpa2"},
        {"jitter": float("inf")},
        {"impedance": (0.0, 5.0)},
        {"impedance": 80.0},
        {"drift_rate": -1.0},
    ):
        with pytest.raises(ValueError, match=next(iter(bad))):
            tele.set_channel(**bad)
        assert tele.channel == settings
    tele.set_control_period(2e-3)  # the same channel, counted in the new ticks
    assert tele.channel == settings
    with pytest.raises(ValueError, match="channel"):
        Teleoperator(channel={"lag": 0.1})


def _pressing(channel: dict, watchdog: bool = True) -> Teleoperator:
    """The hand pressing the slave 3 cm into a 5000 N/m table under its tool."""
    tele = Teleoperator(channel=channel)
    tele.set_limits(watchdog=watchdog)
    s = tele.state
    tele.add_wall(s.slave.tool_position + [0.0, 0.0, -0.06], [0.4, 0.4, 0.1])
    tele.set_hand_target(s.hand_target_position + [0.0, 0.0, -0.03], s.hand_target_wxyz)
    return tele


def test_the_papers_coupling_across_a_delay_is_stopped_by_the_watchdog():
    """At 50 ms each way the paper's coupling bounces the slave off the table: its joints
    swing at over 0.5 rad/s for seconds where the direct link settles below 0.05 rad/s,
    and with the watchdog on the loop safe-stops within 1 s."""
    tripped = _pressing({"delay": 0.05})
    tripped.step(1000)
    assert (tripped.state.safe_stop or "").startswith("energy watchdog")
    swings = {}
    for delay in (0.0, 0.05):
        tele = _pressing({"delay": delay}, watchdog=False)
        tele.step(3000)
        fastest = 0.0
        for _ in range(20):
            tele.step(50)
            fastest = max(fastest, float(np.abs(tele.state.slave.qd).max()))
        swings[delay] = fastest
    assert swings[0.0] < 0.05 and swings[0.05] > 0.5, swings


def test_a_scene_file_carries_the_channel():
    from teleop_core.record.scene_file import apply_scene, parse_scene, scene_to_json

    tele = Teleoperator()
    settings = tele.set_channel(
        delay=0.2,
        jitter=0.01,
        loss=0.02,
        seed=8,
        scheme="wave",
        impedance=(120.0, 6.0),
        drift_rate=1.5,
    )
    text = scene_to_json(tele)
    other = Teleoperator()
    apply_scene(other, parse_scene(text))
    assert other.channel == settings
    with pytest.raises(ValueError, match="channel: loss"):
        parse_scene('{"channel": {"loss": 0.7}}')


def test_the_delay_study_tells_the_direct_link_from_a_delayed_one(tmp_path, capsys):
    """``python -m teleop_core.studies.delay``, short: at 0 ms the press settles with the
    force reflected as force_ratio times the contact and no drift; at 50 ms the paper's
    coupling oscillates and the watchdog stops it within 0.5 s, where wave variables
    settle, never stopped, their observer never below zero and the force felt still
    force_ratio times the contact; the plot is written."""
    import json

    from teleop_core.studies import delay as delay_study

    png = tmp_path / "study.png"
    delay_study.main(
        [
            "--delays",
            "0",
            "50",
            "--schemes",
            "none",
            "wave",
            "--press",
            "4",
            "--lift",
            "3",
            "--json",
            "--png",
            str(png),
        ]
    )
    direct, _, delayed, wave = json.loads(capsys.readouterr().out)["rows"]
    assert (direct["scheme"], delayed["scheme"], wave["scheme"]) == ("none", "none", "wave")
    assert direct["settled"] and direct["watchdog_stop_s"] is None
    assert direct["felt_over_ratio_contact"] == pytest.approx(1.0, abs=0.05)
    assert 5.0 < direct["contact_steady_N"] < 20.0 and direct["drift_mm"] < 1.0
    assert not delayed["settled"] and delayed["motion"] > 0.5
    assert delayed["watchdog_reason"] == "energy watchdog" and delayed["watchdog_stop_s"] < 0.5
    assert wave["settled"] and wave["watchdog_stop_s"] is None and wave["lowest_observed_J"] >= 0.0
    assert wave["felt_over_ratio_contact"] == pytest.approx(1.0, abs=0.05)
    assert wave["dissipated_J"][1] >= 0.0 and wave["drift_mm"] < 5.0
    assert png.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"


def test_the_master_side_knows_the_slave_as_it_was_a_delay_ago():
    """The wrench carries the slave's tool back: across 30 ms, what the master's side holds
    of it is, bit for bit, where the tool was 30 ticks before; directly, where it is."""
    D = 30
    tele = Teleoperator(channel={"delay": D * 1e-3})
    s = tele.state
    tele.set_hand_target(s.hand_target_position + [0.0, 0.05, 0.0], s.hand_target_wxyz)
    tool, seen = [], []
    for _ in range(4 * D):
        s = tele.state
        tool.append(np.concatenate((s.slave.tool_position, s.slave.tool_wxyz)))
        seen.append(np.concatenate((s.slave_as_seen_position, s.slave_as_seen_wxyz)))
        tele.step(1)
    tool, seen = np.array(tool), np.array(seen)
    np.testing.assert_allclose(seen[D:], tool[:-D], atol=1e-12)
    assert np.abs(tool[-1] - tool[0]).max() > 1e-3  # and the tool moved meanwhile
    direct = Teleoperator().state
    np.testing.assert_allclose(
        direct.slave_as_seen_position, direct.slave.tool_position, atol=1e-12
    )


def test_the_delay_study_refuses_a_gain_it_cannot_set(capsys):
    from teleop_core.studies import delay as delay_study

    for bad, says in (
        (["--gain", "K_vs_rot=fast"], "NAME=VALUE"),
        (["--gain", "K_vx=1"], "K_vx"),
        (["--gain", "K_ps=-5"], "K_ps"),
    ):
        with pytest.raises(SystemExit):
            delay_study.main(["--delays", "0", *bad])
        assert says in capsys.readouterr().err
