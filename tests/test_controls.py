"""``app.controls``: the checks every callback makes, and the write-back of the value in force."""

from __future__ import annotations

import math
import socket

import numpy as np
import pytest
import viser
from viser._gui_handles import UploadedFile

from app.controls import flag, number, numbers, show, unit_wxyz, writing


@pytest.mark.parametrize(
    "q",
    [
        [1e200, 0, 0, 0],
        [1e-300, 0, 0, 0],
        [1e200, 1e200, 0, 0],
        [-3.0, 0, 4.0, 0],
        [0.5, -0.5, 0.5, -0.5],
    ],
)
def test_unit_wxyz_neither_overflows_nor_vanishes(q):
    u = unit_wxyz(q)
    assert np.all(np.isfinite(u)) and abs(np.linalg.norm(u) - 1.0) < 1e-12
    scaled = np.array(q) / np.max(np.abs(q))
    r = scaled / np.linalg.norm(scaled)
    assert u[0] >= 0.0 and min(np.abs(u - r).max(), np.abs(u + r).max()) < 1e-15  # q ~ -q


@pytest.mark.parametrize(
    "q",
    [[0, 0, 0, 0], [math.nan, 0, 0, 0], [math.inf, 0, 0, 0], [1.0, 0, 0], "abcd", [True, 0, 0, 0]],
)
def test_unit_wxyz_refuses_what_is_not_a_rotation(q):
    with pytest.raises(ValueError, match="wxyz"):
        unit_wxyz(q)


@pytest.mark.parametrize("value", [math.nan, math.inf, 1e308, -1.0, "5", True, None, [1.0]])
def test_number_refuses_wrong_types_and_out_of_range(value):
    with pytest.raises(ValueError, match="gain"):
        number(value, "gain", 0.0, 100.0)


def test_number_flag_and_numbers_pass_good_values():
    assert number(50, "gain", 0.0, 100.0) == 50.0 and number(np.float64(2.5), "scale") == 2.5
    assert flag(True, "clutch") is True
    assert numbers((0.1, 0.2, 0.3), "wall_size", 3) == (0.1, 0.2, 0.3)
    with pytest.raises(ValueError, match="clutch"):
        flag(1, "clutch")
    with pytest.raises(ValueError, match="wall_size"):
        numbers((0.1, 0.2, 30.0), "wall_size", 3)


def test_show_writes_back_over_a_value_of_another_type():
    """A slider that a client made hold an UploadedFile gets its number back."""
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        port = s.getsockname()[1]
    server = viser.ViserServer(host="127.0.0.1", port=port, verbose=False)
    try:
        slider = server.gui.add_slider("arrow", 1.0, 50.0, 1.0, 10.0)
        calls = []
        slider.on_update(lambda _: calls.append(writing()))
        slider._impl.value = UploadedFile("x", b"abc")
        show(slider, 10.0)
        assert slider.value == 10.0
        show(slider, 12.0)  # through viser's setter: its callback runs, told it is a write-back
        assert slider.value == 12.0 and calls == [True]
    finally:
        server.stop()
