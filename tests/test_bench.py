"""The benchmark runs and reports; it does not assert timings (shared machines are noisy)."""

from __future__ import annotations

import json
import re
import subprocess
import sys

import numpy as np

from teleop_core import Teleoperator


def test_the_benchmark_prints_its_table_and_summary():
    out = subprocess.run([sys.executable, "-m", "teleop_core.bench", "--ticks", "300"],
                         capture_output=True, text=True, check=True, timeout=300).stdout  # fmt: skip
    for row in ("(a) bare mj_step", "(b) tick, 4 walls", "(c) tick, 1 wall", "(c) tick, 8 walls"):
        assert row in out
    ratio = re.search(r"^tick/bare ratio: (\d+\.\d\d)$", out, re.M)
    assert ratio and float(ratio.group(1)) > 0


def test_the_benchmark_speaks_json_and_puts_the_slave_in_contact():
    out = subprocess.run([sys.executable, "-m", "teleop_core.bench", "--ticks", "200", "--json"],
                         capture_output=True, text=True, check=True, timeout=300).stdout  # fmt: skip
    results = json.loads(out)
    assert results["contacts"] >= 1 and results["walls"] == 4
    for key in ("bare", "tick", "tick_1_walls", "tick_8_walls"):
        assert results[key]["median_us"] > 0 and results[key]["p99_us"] >= results[key]["median_us"]
    assert results["ratio"] == results["tick"]["median_us"] / results["bare"]["median_us"]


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
