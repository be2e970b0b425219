"""Walls and the environment's contact law (eq 28)."""

from __future__ import annotations

import numpy as np
import pytest

from teleop_core.law.walls import Wall, contact_force, point_in_box
from teleop_core.math import euler_parameters as ep


def test_contact_force_is_spring_plus_damper_along_the_normal():
    n = np.array([0.0, 0.0, 1.0])
    np.testing.assert_allclose(contact_force(0.01, 0.0, n, 5000, 200), [0, 0, 50])
    # going in (moving against n) the damper pushes harder; coming out it eases
    assert contact_force(0.01, -0.1, n, 5000, 200)[2] == pytest.approx(70)
    assert contact_force(0.01, 0.1, n, 5000, 200)[2] == pytest.approx(30)


def test_contact_force_only_pushes():
    n = np.array([1.0, 0.0, 0.0])
    np.testing.assert_allclose(contact_force(0.001, 1.0, n, 5000, 200), 0.0)
    np.testing.assert_allclose(contact_force(0.0, 0.0, n, 5000, 200), 0.0)


def test_contact_damping_dissipates(rng):
    """Power of the damping part on the slave, F_d . v, is never positive."""
    n = np.array([0.0, 1.0, 0.0])
    for v_n in rng.normal(size=100):
        spring = contact_force(0.02, 0.0, n, 5000, 200)
        total = contact_force(0.02, v_n, n, 5000, 200)
        assert (total - spring) @ (v_n * n) <= 1e-12


def test_point_in_box_depth_and_face_normal():
    R = ep.to_matrix([np.cos(0.3), 0, 0, np.sin(0.3)])  # turned 0.6 rad about z
    center, half = np.array([1.0, 2.0, 3.0]), np.array([0.2, 0.1, 0.05])
    inside = center + R @ [0.0, 0.0, 0.04]
    depth, normal = point_in_box(inside, center, R, half)
    assert depth == pytest.approx(-0.01)
    np.testing.assert_allclose(normal, R[:, 2])
    outside = center + R @ [0.0, 0.13, 0.0]
    distance, _ = point_in_box(outside, center, R, half)
    assert distance == pytest.approx(0.03)


@pytest.mark.parametrize(
    ("kwargs", "message"),
    [
        ({"center": [0, 0], "size": [1, 1, 1]}, "center"),
        ({"center": [0, 0, np.nan], "size": [1, 1, 1]}, "center"),
        ({"center": [0, 0, 0], "size": [1, 1, 0]}, "size"),
        ({"center": [0, 0, 0], "size": [1, -1, 1]}, "size"),
        ({"center": [0, 0, 0], "size": [1000, 1, 1]}, "size"),
        ({"center": [0, 0, 0], "size": [1, 1, np.inf]}, "size"),
        ({"center": [0, 0, 0], "size": [1, 1, 1], "wxyz": [0, 0, 0, 0]}, "wxyz"),
        ({"center": [0, 0, 0], "size": [1, 1, 1], "stiffness": -5}, "stiffness"),
        ({"center": [0, 0, 0], "size": [1, 1, 1], "stiffness": np.nan}, "stiffness"),
        ({"center": [0, 0, 0], "size": [1, 1, 1], "damping": -1}, "damping"),
        ({"center": [0, 0, 0], "size": [1, 1, 1], "kind": "lava"}, "kind"),
    ],
)
def test_bad_walls_are_refused(kwargs, message):
    with pytest.raises(ValueError, match=message):
        Wall(**kwargs)


def test_wall_is_immutable():
    w = Wall([0, 0, 0], [1, 1, 1])
    with pytest.raises(ValueError):
        w.center[0] = 5.0
