"""Short versions of the soak and load scripts (the long ones' figures are in the notes)."""

from __future__ import annotations

import json
import subprocess
import sys

import pytest

from teleop_core.studies.soak import soak

pytestmark = pytest.mark.slow  # long runs: CI runs them once, not against the wheel


def test_a_short_soak_has_no_nan_and_flat_memory():
    result = soak(minutes=0.5, seed=1, warm_up=10.0)
    assert result["nan"] is False and result["simulated_s"] == 30.0
    assert result["peak_lyapunov_J"] < 1e4
    assert result["rss_growth_mb"] < 10.0


def test_the_load_script_serves_every_client():
    out = subprocess.run(
        [sys.executable, "-m", "app.load", "--clients", "5", "--seconds", "3"],
        capture_output=True,
        text=True,
        timeout=120,
    )
    assert out.returncode == 0, out.stderr[-2000:]
    result = json.loads(out.stdout[out.stdout.index("{") :])
    assert result["connected"] == 5 and result["messages_per_client_min"] > 10
    assert result["real_time_factor"] > 0.5  # it ran; the figure itself is the script's to report
