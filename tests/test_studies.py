"""The study runner (teleop_core.studies.runner) and the studies that use it: transparency on a
case with a known answer, Z-width against issue 8's boundary, the same results on every
backend, cancelling, and bad parameters refused before anything runs."""

from __future__ import annotations

import sys
import threading
import time

import numpy as np
import pytest

from teleop_core import Gains
from teleop_core.studies import runner as study
from teleop_core.studies import transparency, zwidth
from teleop_core.studies.sampled_bound import with_stiffness
from teleop_core.studies.stability import DECAYING, max_stable_stiffness

SOFT = [c for c in transparency.CASES if c[0] == "soft wall, undelayed"]
HARD = [c for c in transparency.CASES if c[0] == "hard wall, undelayed"]


def slow_square(x: int, seconds: float = 0.0) -> int:
    """A study's run that takes ``seconds``."""
    time.sleep(seconds)
    return x * x


def fails_on_three(x: int) -> int:
    if x == 3:
        raise ValueError("three is refused")
    return x


def test_a_stiff_undelayed_coupling_tends_to_the_ideal_at_low_frequency():
    """The known case: at 0.1 Hz the wall and the coupling are two springs in series, so the
    felt stiffness over force_ratio s K_e is K_ps / (K_ps + K_e), which tends to 1 as the
    coupling stiffens (the master's and slave's masses are negligible there)."""
    results = {}
    for K_ps in (2500.0, 50000.0):
        gains = with_stiffness(Gains(), K_ps)
        for r in transparency.transparency(gains=gains, which=SOFT + HARD, workers=2):
            K_e = 500.0 if r["name"].startswith("soft") else 5000.0
            assert not r["unstable"], r
            assert r["off_excitation"] < transparency.OFF_EXCITATION  # it responded linearly
            assert r["fidelity"] == pytest.approx(K_ps / (K_ps + K_e), rel=0.04), r["name"]
            results[K_ps, K_e] = r
    soft_stiff = results[50000.0, 500.0]
    assert abs(soft_stiff["fidelity"] - 1.0) < 0.05  # the ideal, within 5%
    assert soft_stiff["bandwidth"] >= 0.3  # within 3 dB from 0.1 Hz up to past 0.3 Hz
    for K_e in (500.0, 5000.0):  # stiffer is nearer the ideal
        assert abs(results[50000.0, K_e]["fidelity"] - 1) < abs(
            results[2500.0, K_e]["fidelity"] - 1
        )
    line = transparency.summary(soft_stiff)
    assert line.startswith("soft wall, undelayed: K_felt / (force_ratio s K_e) = 0.9")


def test_zwidth_agrees_with_issue_8s_boundary_at_one_point():
    """At T = 3 ms, a wall so soft (1 N/m) that it hardly acts leaves the coupling's own
    K_ps boundary (``max_stable_stiffness``): its Z-width run decays below it and does not
    above it."""
    T = 3e-3
    edge = max_stable_stiffness(T, rtol=0.1)
    assert 0 < edge.stable < edge.unstable < np.inf
    below, above = (with_stiffness(Gains(), K) for K in (0.8 * edge.stable, 1.25 * edge.unstable))
    walls = ([1.0], [1e-3])
    assert zwidth.zwidth(walls, T, gains=below, backend="serial").kind[0, 0] == DECAYING
    assert zwidth.zwidth(walls, T, gains=above, backend="serial").kind[0, 0] != DECAYING


def test_zwidth_maps_a_grid_and_writes_its_csv_and_png(tmp_path):
    """Z-width's map: a damper above 2 m / T rings at the Nyquist rate (the upper bound)."""
    z = zwidth.zwidth(([1000.0, 1e4], [10.0, 1e5]), backend="serial")
    assert z.kind.shape == (2, 2)
    assert (z.kind[0] == DECAYING).all() and (z.kind[1] != DECAYING).all()
    assert 1e5 * z.control_period / z.mass > 2  # the row that fails is past B T / m = 2
    assert z.agreement == 1.0 and "2 of 4 walls decay" in z.summary()
    zwidth.write_csv(z, tmp_path / "z.csv")
    rows = (tmp_path / "z.csv").read_text().splitlines()
    assert len(rows) == 5 and rows[0].startswith("K_e_N_per_m,B_e_N_s_per_m,kind")
    zwidth.plot(z, tmp_path / "z.png")
    assert (tmp_path / "z.png").read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"


@pytest.fixture(scope="module")
def four_walls():
    """A small Z-width study, the same on each backend."""
    return zwidth.tasks(([300.0, 3e4], [5.0, 50.0]), seconds=0.5)


def walls_on(backend: str, tasks) -> list:
    return study.run(zwidth.run_wall, tasks, backend, workers=2)


def test_serial_local_and_ray_give_identical_results(four_walls):
    serial = walls_on("serial", four_walls)
    assert walls_on("local", four_walls) == serial  # bit for bit, in the tasks' order
    pytest.importorskip("ray", reason="the cluster extra (CI installs it)")
    import ray

    try:
        assert walls_on("ray", four_walls) == serial
    finally:
        ray.shutdown()


def test_ray_missing_says_how_to_install_it(monkeypatch):
    monkeypatch.setitem(sys.modules, "ray", None)  # import ray raises ImportError
    with pytest.raises(RuntimeError, match=r'pip install -e "\.\[cluster\]"'):
        study.run(slow_square, [{"x": 1}], "ray")


@pytest.mark.parametrize("backend", ["serial", "local"])
def test_a_study_can_be_cancelled(backend):
    cancel, seen = threading.Event(), []

    def progress(done, total):
        seen.append(done)
        cancel.set()  # after the first run

    tasks = [{"x": i, "seconds": 0.3} for i in range(40)]
    start = time.perf_counter()
    with pytest.raises(study.Cancelled) as stopped:
        study.run(slow_square, tasks, backend, workers=2, progress=progress, cancel=cancel)
    assert time.perf_counter() - start < 8.0  # not the 12 s of running them all
    assert 1 <= len(stopped.value.done) < 40 and stopped.value.total == 40
    assert all(stopped.value.done[i] == i * i for i in stopped.value.done)
    assert "cancelled after" in str(stopped.value)


def test_a_run_that_raises_is_named():
    with pytest.raises(study.StudyError, match=r"run 3 .*three is refused"):
        study.run(fails_on_three, [{"x": i} for i in range(5)], "serial")


@pytest.mark.parametrize(
    "call, message",
    [
        (lambda: study.run(slow_square, [{"x": 1}], "gpu"), "backend must be one of"),
        (lambda: study.run(lambda x: x, [{"x": 1}], "serial"), "module-level function"),
        (lambda: study.run(slow_square, [], "serial"), "at least one task"),
        (lambda: study.run(slow_square, [3], "serial"), "task 0 must be a dict"),
        (lambda: study.run(slow_square, [{"x": 1}], "local", workers=0), "workers must be"),
        (lambda: zwidth.grid(0, 3), "count must be a whole number"),
        (lambda: zwidth.grid(3, 3, stiffness=(0.0, 1e5)), "stiffness must run within"),
        (lambda: zwidth.grid(3, 3, damping=(10.0, 1.0)), "damping must run within"),
        (lambda: zwidth.tasks(zwidth.grid(2, 2), control_period=0.5), "control_period must be"),
        (lambda: zwidth.tasks(zwidth.grid(2, 2), scheme="magic"), "scheme"),
        (lambda: zwidth.tasks(zwidth.grid(2, 2), delay=-1.0), "delay"),
        (lambda: zwidth.tasks(zwidth.grid(2, 2), seconds=float("nan")), "seconds must be"),
        (lambda: zwidth.tasks(([1e9], [1.0])), "wall stiffness"),
        (lambda: zwidth.tasks(([1e3], [-1.0])), "wall damping"),
        (lambda: transparency.cases(frequencies=(0.15,)), "multiple of 0.1 Hz"),
        (lambda: transparency.cases(frequencies=(-1.0,)), "positive"),
        (lambda: transparency.cases(amplitude=1.0), "amplitude"),
        (lambda: transparency.cases(damping=float("inf")), "damping"),
        (lambda: transparency.cases(gains={"K_ps": 1}), "gains must be"),
    ],
)
def test_bad_parameters_are_refused_before_anything_runs(call, message, monkeypatch):
    ran = []
    monkeypatch.setattr(study, "_call", lambda *a: ran.append(a))
    with pytest.raises((ValueError, RuntimeError), match=message):
        call()
    assert not ran
