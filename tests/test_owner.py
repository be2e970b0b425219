"""One owner of the loop: commands from other threads run on it at a tick boundary, the law
runs only there, and the others read the snapshot it published (``teleop_core.loop.owner``)."""

from __future__ import annotations

import threading
import time

import numpy as np
import pytest

from teleop_core import Teleoperator
from teleop_core.kernel import run as loop
from teleop_core.kernel import tick


class Owner:
    """A thread that owns ``tele`` and steps it in short stretches until stopped, as the
    app's simulation thread does; it records which threads evaluated the law."""

    def __init__(self, tele: Teleoperator, monkeypatch):
        self.tele, self.stop, self.law_threads = tele, threading.Event(), set()
        for module, name in ((tick, "evaluate"), (loop, "run")):
            original = getattr(module, name)

            def traced(*args, _original=original):
                self.law_threads.add(threading.get_ident())
                return _original(*args)

            monkeypatch.setattr(module, name, traced)
        self.thread = threading.Thread(target=self._run, daemon=True)
        self.owned = threading.Event()

    def _run(self):
        self.tele.own()
        self.owned.set()
        try:
            while not self.stop.is_set():
                self.tele.step(5)
                self.tele.serve()
                time.sleep(0.001)
        finally:
            self.tele.disown()

    def __enter__(self):
        self.thread.start()
        assert self.owned.wait(10.0)
        self.law_threads.clear()  # from here on, only the owner may evaluate the law
        return self

    def __exit__(self, *exc):
        self.stop.set()
        self.thread.join(10.0)


@pytest.fixture
def tele():
    return Teleoperator()


def test_commands_from_another_thread_run_on_the_owner_and_return_their_results(tele, monkeypatch):
    with Owner(tele, monkeypatch) as owner:
        s = tele.state
        target = s.hand_target_position + [0.03, 0.0, 0.0]
        tele.set_hand_target(target, s.hand_target_wxyz)
        # the command has run when it returns, and the published snapshot already shows it
        np.testing.assert_array_equal(tele.state.hand_target_position, target)
        wall = tele.add_wall(s.slave.tool_position - [0, 0, 0.3], [0.3, 0.3, 0.1])
        assert wall in tele.walls
        gains = tele.set_gains(alpha=0.4)
        assert gains.alpha == 0.4 == tele.gains.alpha
        with pytest.raises(ValueError, match="no wall with id 99"):  # its error, here
            tele.set_wall(99, stiffness=1.0)
        with pytest.raises(ValueError, match="finite"):
            tele.set_hand_target([np.nan, 0.0, 0.0], s.hand_target_wxyz)
        np.testing.assert_array_equal(tele.state.hand_target_position, target)  # unchanged
        time.sleep(0.05)
        t_before = tele.state.time
        time.sleep(0.1)
        assert tele.state.time > t_before  # the owner publishes as it steps
    assert owner.law_threads == {owner.thread.ident}  # the law ran on the owner alone


def test_a_batch_from_another_thread_holds_the_loop_and_its_commands_take_effect_together(
    tele, monkeypatch
):
    with Owner(tele, monkeypatch):
        with tele.batch():
            t0 = tele.time
            tele.set_gains(K_ps=2000.0)
            tele.set_mode(orientation="euler_angles")
            assert tele.time == t0  # no tick ran in between
        assert tele.gains.K_ps == 2000.0 and tele.orientation == "euler_angles"


def test_after_the_owner_lets_go_each_thread_runs_its_own_commands(tele, monkeypatch):
    with Owner(tele, monkeypatch):
        pass
    assert tele.latest()[0].time == tele.time  # no owner: built now
    tele.set_gains(alpha=0.3)
    assert tele.gains.alpha == 0.3
    with pytest.raises(ValueError, match="owns the loop"):
        tele.disown()


def test_latest_gives_state_and_body_poses_of_one_instant(tele, monkeypatch):
    """The elbow of the published state is where that frame's body poses put the elbow
    site, to rounding, while the arm moves some 1e-5 m a tick: one instant, not two."""
    site = tele.plant.model.site(tele.plant.slave.elbow_site_id)
    body, offset = int(site.bodyid[0]), np.array(site.pos)
    with Owner(tele, monkeypatch):
        s = tele.state
        tele.set_hand_target(s.hand_target_position + [0.0, 0.08, 0.05], s.hand_target_wxyz)
        moved = []
        for _ in range(20):
            time.sleep(0.02)
            state, (xpos, xmat, _, _) = tele.latest()
            np.testing.assert_allclose(
                state.slave.elbow_position, xpos[body] + xmat[body] @ offset, atol=1e-9
            )
            moved.append(state.slave.elbow_position)
    assert np.ptp(np.array(moved), axis=0).max() > 1e-4  # the arm did move meanwhile


def test_bad_input_is_refused_on_the_callers_thread_before_anything_is_queued(tele):
    """An owner that does not serve: each bad command still fails at once, on the thread
    that gave it, with nothing queued; a good one waits in the queue for the owner."""
    owned, release = threading.Event(), threading.Event()

    def owner():
        tele.own()
        owned.set()
        release.wait(20.0)
        tele.disown()  # runs what is queued

    holder = threading.Thread(target=owner, daemon=True)
    holder.start()
    assert owned.wait(10.0)
    s = tele.state
    wall = s.slave.tool_position - [0.0, 0.0, 0.3]
    bad = {
        "set_hand_target": lambda: tele.set_hand_target([np.nan, 0, 0], s.hand_target_wxyz),
        "set_gains": lambda: tele.set_gains(K_ps=-1.0),
        "set_limits": lambda: tele.set_limits(reflected_force=np.nan),
        "set_control_period": lambda: tele.set_control_period(1.0),
        "set_mode": lambda: tele.set_mode(orientation="roll-pitch"),
        "set_mapping": lambda: tele.set_mapping(scale=1e3),
        "set_elbow_target": lambda: tele.set_elbow_target([1.0, 2.0]),
        "clutch": lambda: tele.clutch("yes"),
        "add_wall": lambda: tele.add_wall(wall, [-0.3, 0.3, 0.1]),
        "add_plane": lambda: tele.add_plane(wall, [0.0, 0.0, 0.0]),
        "set_wall": lambda: tele.set_wall(12345, stiffness=1.0),
        "remove_wall": lambda: tele.remove_wall(12345),
        "stop": lambda: tele.stop(3),
    }
    try:
        for name, call in bad.items():
            errors = []

            def give(call=call):
                try:
                    call()
                except ValueError as err:
                    errors.append(err)

            caller = threading.Thread(target=give)
            caller.start()
            caller.join(5.0)  # queued, it would wait for the owner for ever
            assert not caller.is_alive() and len(errors) == 1, name
            assert not tele._ownership.queue, name
        done = threading.Event()
        good = threading.Thread(target=lambda: (tele.set_gains(alpha=0.4), done.set()))
        good.start()
        time.sleep(0.2)
        assert len(tele._ownership.queue) == 1 and not done.is_set()  # waiting for the owner
    finally:
        release.set()
        holder.join(10.0)
    assert done.wait(5.0) and tele.gains.alpha == 0.4
