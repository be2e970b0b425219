"""The loop reproduces, to 1e-9, the trajectories recorded before the centre was rebuilt.

``tests/golden.py`` holds the scenarios (every mode, walls of both kinds, limits, the
clutch, a safe stop, command changes mid-run) and records them; the record in
``tests/data/golden.npz`` was written by the code before issue 12's rebuild.
"""

from __future__ import annotations

import golden
import numpy as np
import pytest

RECORD = np.load(golden.DATA)


@pytest.mark.parametrize("name", sorted(golden.SCENARIOS))
def test_the_loop_reproduces_the_recorded_trajectory(name):
    expected, got = RECORD[name], golden.run(name)
    assert got.shape == expected.shape
    worst = np.max(np.abs(got - expected) / np.maximum(1.0, np.abs(expected)))
    assert worst <= 1e-9, f"{name}: worst difference {worst:.3g} (recorded at {RECORD['commit']})"
