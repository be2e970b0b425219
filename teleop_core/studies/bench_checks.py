"""The benchmark's optional measurements (``python -m teleop_core.studies.bench``): what the bare
step spends on what the scene never uses (``--plant``), an independent ``timeit`` of
every mode (``--check``), and the real-time factor of one long ``step(n)``
(``--realtime``). The timings are of this machine, now: run them, do not assert them.
"""

from __future__ import annotations

import copy
import functools
import gc
import time
import timeit
from collections.abc import Callable, Hashable, Iterable, Mapping, Sequence
from typing import Any, TypeVar

import mujoco
import numpy as np

from teleop_core.loop.teleoperator import Teleoperator

__all__ = ["bare_call", "check", "check_calls", "plant_features", "realtime_factor", "timeit_each"]

CONTACT = mujoco.mjtDisableBit.mjDSBL_CONTACT
K = TypeVar("K", bound=Hashable)
# what ``timeit_each`` times: a call, and what restarts it before each mean (or None)
Call = tuple[Callable[[], object], Callable[[], object] | None]


def timeit_each(
    calls: Mapping[K, Call], number: int, repeat: int, pick: Callable[[list[float]], float] = min
) -> dict[K, float]:
    """``timeit`` on this thread's CPU clock (other processes taking the cores do not
    count): for each ``(call, restart)``, ``pick`` (the best, or the median) of ``repeat``
    means of ``number`` calls (us), the calls taking turns, ``restart`` (if not None)
    before each mean."""
    means: dict[K, list[float]] = {k: [] for k in calls}
    for _ in range(repeat):
        for k, (call, restart) in calls.items():
            if restart is not None:
                restart()
            # setup=gc.enable: timeit turns the collector off, the loop runs with it on
            means[k].append(timeit.timeit(call, gc.enable, time.thread_time, number) / number)
    return {k: float(pick(v)) * 1e6 for k, v in means.items()}


def bare_call(tele: Teleoperator, model: mujoco.MjModel | None = None) -> Call:
    """One control period's ``mj_step`` on a copy of the loop's data, and its restart."""
    src = tele.plant.data
    d = copy.copy(src)
    return (
        functools.partial(mujoco.mj_step, model or tele.plant.model, d, tele.substeps),
        functools.partial(mujoco.mj_copyData, d, tele.plant.model, src),
    )


def plant_features(tele: Teleoperator, slim: Teleoperator, repeat: int = 40) -> dict[str, Any]:
    """What the bare step spends on what this scene never uses: collision detection (no
    geom has contype or conaffinity, so no pair passes MuJoCo's filter; the walls are the
    controller's) and the 12 wall slots parked unused (``max_walls=16``). The step as built,
    with ``mjDSBL_CONTACT`` (on a copy of the model), with ``max_walls=4`` and with both;
    ``mj_collision`` alone, on and off; and whether collision off changes the motion."""
    m = tele.plant.model
    ct, ca, body = m.geom_contype, m.geom_conaffinity, m.geom_bodyid
    can_touch = ((ct[:, None] & ca) | (ca[:, None] & ct)) & (body[:, None] != body)
    pairs = int(np.count_nonzero(np.triu(can_touch, 1)))  # pairs contype/conaffinity let through
    off = copy.copy(m)
    off.opt.disableflags |= CONTACT
    slim_off = copy.copy(slim.plant.model)
    slim_off.opt.disableflags |= CONTACT
    steps = {
        "as built": bare_call(tele),
        "collision off": bare_call(tele, off),
        "4 wall slots": bare_call(slim),
        "both": bare_call(slim, slim_off),
    }
    step = timeit_each(steps, number=100, repeat=repeat)
    d = copy.copy(tele.plant.data)
    collide = timeit_each(
        {
            k: (functools.partial(mujoco.mj_collision, model, d), None)
            for k, model in (("on", m), ("off", off))
        },
        1000,
        repeat,
    )
    a, b = copy.copy(tele.plant.data), copy.copy(tele.plant.data)
    differ, ncon = 0.0, 0
    for _ in range(2000):  # 2 s with the torques held, collision on and off
        mujoco.mj_step(m, a, tele.substeps)
        mujoco.mj_step(off, b, tele.substeps)
        differ, ncon = max(differ, float(np.max(np.abs(a.qpos - b.qpos)))), max(ncon, a.ncon)
    base = step["as built"]
    groups = np.unique(m.geom_group, return_counts=True)
    return {
        "geoms": int(m.ngeom),
        "geoms_per_group": dict(zip(*(g.tolist() for g in groups))),
        "colliding_geoms": int(np.count_nonzero(ct | ca)),
        "pairs_passing_filter": pairs,
        "step_us": step,
        "share_saved": {k: 1 - v / base for k, v in step.items()},
        "mj_collision_us": collide,
        "collision_share": (collide["on"] - collide["off"]) * tele.substeps / base,
        "max_qpos_difference_off": differ,
        "max_ncon": int(ncon),
    }


def check_calls(teles: dict[str, Teleoperator]) -> dict[tuple[str, str], Call]:
    """``--check``'s calls: each mode's ``step()`` (no state read: compare with the median
    tick) and its bare ``mj_step``, for ``timeit_each``."""
    calls: dict[tuple[str, str], Call] = {}
    for name, tele in teles.items():
        calls[name, "tick_us"], calls[name, "bare_us"] = (tele.step, None), bare_call(tele)
    return calls


def check(
    samples: Mapping[tuple[str, str], Sequence[float]], teles: Iterable[str]
) -> dict[str, dict[str, float]]:
    """``timeit``'s view of the same scenes, for an independent figure: the median of the
    means of ``samples`` (us, taken between the bench's blocks, every mode in turn,
    in CPU time: the wall clock's means would carry a busy machine's preemptions of
    milliseconds) of ``step()`` and of the bare ``mj_step``, and their ratio."""
    r = {key: float(np.median(v)) for key, v in samples.items()}
    return {
        name: {
            "tick_us": r[name, "tick_us"],
            "bare_us": r[name, "bare_us"],
            "ratio": r[name, "tick_us"] / r[name, "bare_us"],
        }
        for name in teles
    }


def realtime_factor(tele: Teleoperator, seconds: float) -> float:
    """Simulated seconds per wall second of one ``step(n)`` of ``seconds``."""
    t0, s0 = time.perf_counter(), tele.time
    tele.step(int(round(seconds / tele.control_period)))
    return (tele.time - s0) / (time.perf_counter() - t0)


def recording_cost(tele: Teleoperator, ticks: int, block: int = 200) -> dict[str, float]:
    """What journaling costs a loop driven as hard as a script can: a hand target set
    before every ``step()`` (a browser's drag sends some 60 a second), timed tick by tick
    in blocks taking turns with the journal on and off; the medians (us) and the share of
    a tick the journal adds."""
    s = tele.state
    p0, q0 = np.array(s.hand_target_position), np.array(s.hand_target_wxyz)
    journal, k = tele._journal.entries, 0
    times: dict[bool, list[float]] = {True: [], False: []}
    for b in range(max(2, ticks // block)):
        on = b % 2 == 0
        tele._journal.entries = journal if on else None
        for _ in range(block):
            k += 1
            target = p0 + [0.002 * np.sin(k / 500), 0.0, 0.0]
            t0 = time.perf_counter()
            tele.set_hand_target(target, q0)
            tele.step(1)
            times[on].append(time.perf_counter() - t0)
    tele._journal.entries = []  # and the journal's own cost, a command at a time, on a scratch one
    calls = 10_000
    each = (
        timeit.timeit(lambda: tele._journal.record("_put_hand_target", (p0, q0)), number=calls)
        / calls
    )
    tele._journal.entries = journal
    with_journal, without = float(np.median(times[True])), float(np.median(times[False]))
    return {
        "journaled_us": 1e6 * with_journal,
        "unjournaled_us": 1e6 * without,
        "share": with_journal / without - 1.0,
        "journal_us": 1e6 * each,
    }
