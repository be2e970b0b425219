"""The benchmark runs and reports; it does not assert timings (shared machines are noisy)."""

from __future__ import annotations

import json
import platform
import re
import subprocess
import sys

import mujoco
import numpy as np
import pytest

from teleop_core import Teleoperator

MODES = (
    "default free",
    "default contact",
    "artificial wall",
    "euler angles",
    "eq 15",
    "null space",
    "redundancy off",
    "clutch",
    "channel 10 ms",
    "tdpa 100 ms",
    "wave 100 ms",
)
FREE = ("default free", "channel 10 ms")  # the modes off the table


def bench(*args: str) -> str:
    return subprocess.run(
        [sys.executable, "-m", "teleop_core.studies.bench", *args],
        capture_output=True,
        text=True,
        check=True,
        timeout=600,
    ).stdout


@pytest.fixture(scope="module")
def ran(tmp_path_factory) -> tuple[str, dict]:
    """One run of the benchmark (it compiles for a minute): its report and its JSON."""
    path = tmp_path_factory.mktemp("bench") / "bench.json"
    report = bench(
        "--ticks",
        "150",
        "--plant",
        "--check",
        "--realtime",
        "0.02",
        "--study",
        "2",
        "--json",
        str(path),
    )
    return report, json.loads(path.read_text())


def test_the_benchmark_prints_a_row_per_mode_and_the_worst_ratio_last(ran):
    lines = ran[0].strip().splitlines()
    for mode in MODES:
        row = [line for line in lines if line.startswith(f"{mode} ")]
        assert len(row) == 1, mode
        median, p99, batch, bare, ratio, batch_ratio, contacts, artificial = row[0][
            len(mode) :
        ].split()
        assert float(median) > 0 and float(p99) >= float(median) and float(bare) > 0
        assert float(batch) > 0 and float(ratio) > 0
        assert float(batch_ratio) > 0
        assert (int(contacts) >= 1) == (mode not in FREE)  # the slave on the table
        assert (float(artificial) > 0) == (mode == "artificial wall")
    assert any(
        re.fullmatch(
            r"default contact: x\d+\.\d\d bare; median [\d.]+%, p99 [\d.]+% "
            r"of the 1 ms control period",
            line,
        )
        for line in lines
    )
    assert any(
        re.fullmatch(
            r"study \(4 Z-width runs, \d+ cores\): serial [\d.]+ s, local "
            r"[\d.]+ s, identical True: local x[\d.]+ serial",
            line,
        )
        for line in lines
    ), lines
    assert re.fullmatch(r"tick/bare ratio \(worst mode\): \d+\.\d\d", lines[-1])


def test_the_benchmark_speaks_json_and_its_scenes_are_as_described(ran):
    r = ran[1]
    assert r["mujoco"] == mujoco.__version__ and platform.python_version() in r["python"]
    assert platform.machine() in r["machine"] and r["substeps"] == 2 and r["ticks"] == 150
    assert list(r["modes"]) == list(MODES) and r["default_mode"] == "default contact"
    for name, row in r["modes"].items():
        assert row["median_us"] > 0 and row["p99_us"] >= row["median_us"] > 0
        assert row["bare_median_us"] > 0 and row["bare_p99_us"] >= row["bare_median_us"]
        assert row["ratio"] == row["median_us"] / row["bare_median_us"]
        assert row["batch_ratio"] == row["batch_us"] / row["bare_median_us"] > 0
        assert row["walls"] == 4 and row["mujoco_contacts"] == 0  # walls are the controller's
        in_contact = name not in FREE  # the slave on the table
        assert (row["contacts"] >= 1 and row["contact_force_N"] > 0) == in_contact, name
        assert (row["artificial_force_N"] > 0) == (name == "artificial wall"), name
    assert r["worst_ratio"] == max(row["ratio"] for row in r["modes"].values())
    assert r["modes"][r["worst_mode"]]["ratio"] == r["worst_ratio"]
    assert r["worst_batch_ratio"] == max(row["batch_ratio"] for row in r["modes"].values())
    p = r["plant"]  # no geom can make a MuJoCo contact: collision off changes nothing
    assert p["colliding_geoms"] == 0 and p["pairs_passing_filter"] == 0 and p["max_ncon"] == 0
    assert p["max_qpos_difference_off"] == 0.0 and p["geoms"] == sum(p["geoms_per_group"].values())
    assert set(p["step_us"]) == {"as built", "collision off", "4 wall slots", "both"}
    assert all(v > 0 for v in p["step_us"].values())
    assert list(r["check"]) == list(MODES)
    assert all(c["tick_us"] > 0 and c["bare_us"] > 0 for c in r["check"].values())
    assert r["realtime_s"] == 0.02 and r["realtime_factor_5khz"] > 0
    st = r["study"]
    assert st["runs"] == 4 and st["identical"] == {"serial": True, "local": True}
    assert st["speedup"]["local"] == st["seconds"]["serial"] / st["seconds"]["local"] > 0


def test_a_target_command_takes_effect_at_the_next_tick():
    tele = Teleoperator()
    tele.step(10)
    s = tele.state
    tele.set_hand_target(s.hand_target_position + [0.02, 0.0, 0.0], s.hand_target_wxyz)
    tele.step(1)  # the hand's pull for this tick is the new target's
    applied = tele.plant.data.qfrc_applied[tele.plant.master.dof_adr]
    J = tele.plant.master.tool_jacobian()
    force = np.linalg.lstsq(J.T, applied, rcond=None)[0][:3]  # the wrench behind the torque
    assert force[0] > 0.02 * tele.gains.K_phand * 0.9  # N: about K_phand x 2 cm, pulling +x


def test_a_target_command_keeps_the_loops_parts_and_the_same_motion():
    """A hand target moves in the compiled loop's parameters in place: the loop's parts
    are not built again, and the motion is, bit for bit, what a rebuild makes."""

    def run(rebuild: bool) -> np.ndarray:
        tele = Teleoperator()
        s = tele.state
        tele.add_wall(s.slave.tool_position - [0.0, 0.0, 0.055], [0.2, 0.2, 0.1])
        p, w = s.hand_target_position, s.hand_target_wxyz
        tele.step(1)
        for i in range(300):
            built = tele._data.bag
            tele.set_hand_target(p + [0.01 * np.sin(i / 30), 0.0, -0.03 * min(1.0, i / 100)], w)
            if rebuild:
                tele._data.invalidate()
            else:
                assert tele._data.bag is built  # kept
            tele.step(1)
        s = tele.state
        assert len(s.contacts) >= 1  # on the table
        return np.concatenate([s.master.q, s.slave.q, s.master.qd, s.slave.qd, [s.lyapunov]])

    np.testing.assert_array_equal(run(False), run(True))
