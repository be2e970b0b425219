"""Euler parameters (Jansen et al. 1990, eqs 1-12, 21): identities, derivatives, hard cases."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from teleop_core.math import euler_parameters as ep

TOL = 1e-12


def random_quaternions(rng: np.random.Generator, n: int) -> np.ndarray:
    q = rng.normal(size=(n, 4))
    return q / np.linalg.norm(q, axis=1, keepdims=True)


def axis_angle(axis, angle: float) -> np.ndarray:
    axis = np.asarray(axis, dtype=float) / np.linalg.norm(axis)
    return np.concatenate(([np.cos(angle / 2)], np.sin(angle / 2) * axis))


def turn(q: np.ndarray, omega: np.ndarray, h: float) -> np.ndarray:
    """q after turning at base-frame angular velocity omega for time h (sign-continuous)."""
    angle = np.linalg.norm(omega) * h
    return ep.multiply(axis_angle(omega, angle), q) if angle != 0 else q


def eq11_unflipped(q_m: np.ndarray, q_s: np.ndarray) -> np.ndarray:
    """Vector part of conj(q_m) * q_s: an independent form of eq 11 (no short-way flip)."""
    return ep.multiply(ep.conjugate(q_m), q_s)[1:]


def test_to_matrix_is_a_rotation(rng):
    for q in random_quaternions(rng, 200):
        R = ep.to_matrix(q)
        np.testing.assert_allclose(R.T @ R, np.eye(3), atol=TOL)
        assert np.linalg.det(R) == pytest.approx(1.0, abs=TOL)


def test_to_matrix_matches_the_papers_eq5_entries(rng):
    for w, x, y, z in random_quaternions(rng, 20):
        expected = np.array(
            [
                [1 - 2 * y * y - 2 * z * z, 2 * (x * y - z * w), 2 * (x * z + y * w)],
                [2 * (x * y + z * w), 1 - 2 * x * x - 2 * z * z, 2 * (y * z - x * w)],
                [2 * (x * z - y * w), 2 * (y * z + x * w), 1 - 2 * x * x - 2 * y * y],
            ]
        )
        np.testing.assert_allclose(ep.to_matrix([w, x, y, z]), expected, atol=TOL)


def test_to_matrix_equals_the_compact_form_of_eq5(rng):
    """(e4^2 - e.e) I + 2 e e^T + 2 e4 skew(e), the form docs/design.md writes."""
    for q in random_quaternions(rng, 50):
        e4, e = q[0], q[1:]
        compact = (e4 * e4 - e @ e) * np.eye(3) + 2 * np.outer(e, e) + 2 * e4 * ep.skew(e)
        np.testing.assert_allclose(ep.to_matrix(q), compact, atol=TOL)


def test_unchecked_forms_match_the_checked_ones(rng):
    qs = random_quaternions(rng, 200)
    for q_m, q_s in zip(qs[::2], qs[1::2]):
        R = ep.to_matrix(q_m)
        np.testing.assert_allclose(ep.from_matrix_unchecked(R), ep.from_matrix(R), atol=1e-12)
        de, sign = ep.relative_unchecked(q_m, q_s)
        np.testing.assert_allclose(de, ep.relative(q_m, q_s), atol=1e-12)
        raw = ep.multiply(ep.conjugate(q_m), q_s)
        assert sign == (1.0 if raw[0] >= 0 else -1.0)


def test_to_matrix_rotates_about_the_axis_by_the_angle():
    R = ep.to_matrix(axis_angle([0, 0, 1], np.pi / 2))
    np.testing.assert_allclose(R @ [1, 0, 0], [0, 1, 0], atol=TOL)


def test_round_trip_is_canonical_and_sign_free(rng):
    for q in random_quaternions(rng, 500):
        np.testing.assert_allclose(ep.from_matrix(ep.to_matrix(q)), ep.canonical(q), atol=1e-12)
        np.testing.assert_allclose(ep.to_matrix(q), ep.to_matrix(-q), atol=TOL)
        assert ep.from_matrix(ep.to_matrix(q))[0] >= 0.0
        assert np.linalg.norm(ep.from_matrix(ep.to_matrix(q))) == pytest.approx(1.0, abs=TOL)


@pytest.mark.parametrize("angle", [0.0, 1e-9, 1e-6, np.pi - 1e-6, np.pi - 1e-9, np.pi])
def test_near_identity_and_near_180_degrees(rng, angle):
    for axis in [*np.eye(3), *rng.normal(size=(20, 3))]:
        q = axis_angle(axis, angle)
        R = ep.to_matrix(q)
        back = ep.from_matrix(R)
        assert np.all(np.isfinite(back))
        np.testing.assert_allclose(ep.to_matrix(back), R, atol=1e-12)
        assert back[0] >= 0.0
        if angle < np.pi:  # at exactly 180 deg, q and -q both have e4 = 0
            np.testing.assert_allclose(back, q, atol=1e-9)


def test_relative_is_the_euler_parameters_of_RmT_Rs(rng):
    qs = random_quaternions(rng, 400)
    for q_m, q_s in zip(qs[::2], qs[1::2]):
        de = ep.relative(q_m, q_s)
        np.testing.assert_allclose(
            de, ep.from_matrix(ep.to_matrix(q_m).T @ ep.to_matrix(q_s)), atol=1e-12
        )
        assert de[0] >= 0.0


def test_relative_takes_the_short_way_round():
    q_m = axis_angle([0, 0, 1], 0.0)
    q_s = axis_angle([0, 0, 1], np.radians(190))  # 190 deg one way is 170 deg the other
    de = ep.relative(q_m, q_s)
    assert 2 * np.degrees(np.arccos(de[0])) == pytest.approx(170.0, abs=1e-9)
    assert de[3] < 0.0


def test_rates_match_finite_differences(rng):
    h = 1e-6
    for q in random_quaternions(rng, 50):
        omega = rng.normal(size=3)
        fd = (turn(q, omega, h) - turn(q, omega, -h)) / (2 * h)
        np.testing.assert_allclose(ep.rates(q, omega), fd, atol=1e-8)


def test_w_matrix_matches_finite_differences_of_eq11(rng):
    """d(de)/dt = W (w_s - w_m): move each arm's orientation in turn, then both."""
    h = 1e-5
    qs = random_quaternions(rng, 100)
    for q_m, q_s in zip(qs[::2], qs[1::2]):
        W = ep.w_matrix(q_m, q_s)
        w_m, w_s = rng.normal(size=3), rng.normal(size=3)
        for wm, ws in [(w_m, 0 * w_s), (0 * w_m, w_s), (w_m, w_s)]:
            plus = eq11_unflipped(turn(q_m, wm, h), turn(q_s, ws, h))
            minus = eq11_unflipped(turn(q_m, wm, -h), turn(q_s, ws, -h))
            np.testing.assert_allclose(W @ (ws - wm), (plus - minus) / (2 * h), atol=1e-6)


def test_w_matrix_three_forms_agree(rng):
    qs = random_quaternions(rng, 200)
    I = np.eye(3)
    for q_m, q_s in zip(qs[::2], qs[1::2]):
        eM4, eM, eS4, eS = q_m[0], q_m[1:], q_s[0], q_s[1:]
        W1 = ep.w_matrix(q_m, q_s)
        W2 = 0.5 * (np.outer(eM, eS) + (eM4 * I - ep.skew(eM)) @ (eS4 * I - ep.skew(eS)))
        d = ep.multiply(ep.conjugate(q_m), q_s)  # eq 11-12 without the flip
        W3 = 0.5 * (d[0] * I - ep.skew(d[1:])) @ ep.to_matrix(q_m).T
        np.testing.assert_allclose(W1, W2, atol=TOL)
        np.testing.assert_allclose(W1, W3, atol=TOL)


def test_w_matrix_at_alignment_is_half_RT(rng):
    for q in random_quaternions(rng, 50):
        np.testing.assert_allclose(ep.w_matrix(q, q), ep.to_matrix(q).T / 2, atol=TOL)


def test_w_matrix_flips_with_the_sign_of_either_arm(rng):
    q_m, q_s = random_quaternions(rng, 2)
    np.testing.assert_allclose(ep.w_matrix(-q_m, q_s), -ep.w_matrix(q_m, q_s), atol=TOL)
    np.testing.assert_allclose(ep.w_matrix(q_m, -q_s), -ep.w_matrix(q_m, q_s), atol=TOL)


def test_skew_is_the_cross_product(rng):
    a, b = rng.normal(size=(2, 3))
    np.testing.assert_allclose(ep.skew(a) @ b, np.cross(a, b), atol=TOL)


unit_quaternions = st.lists(
    st.floats(-1, 1, allow_nan=False, allow_subnormal=False), min_size=4, max_size=4
).filter(lambda v: np.linalg.norm(v) > 1e-3)


@settings(max_examples=300, deadline=None)
@given(unit_quaternions, unit_quaternions, st.lists(st.floats(-1e3, 1e3), min_size=3, max_size=3))
def test_no_nan_anywhere(a, b, omega):
    for value in (
        ep.to_matrix(a),
        ep.from_matrix(ep.to_matrix(a)),
        ep.relative(a, b),
        ep.w_matrix(a, b),
        ep.rates(a, omega),
        ep.canonical(a),
    ):
        assert np.all(np.isfinite(value))
    np.testing.assert_allclose(
        ep.to_matrix(ep.from_matrix(ep.to_matrix(a))), ep.to_matrix(a), atol=1e-9
    )


@pytest.mark.parametrize(
    ("call", "message"),
    [
        (lambda: ep.to_matrix([1, 0, 0]), "shape"),
        (lambda: ep.to_matrix([[1, 0, 0, 0]]), "shape"),
        (lambda: ep.to_matrix([0, 0, 0, 0]), "nonzero norm"),
        (lambda: ep.to_matrix([np.nan, 0, 0, 1]), "finite"),
        (lambda: ep.relative([1, 0, 0, 0], [np.inf, 0, 0, 0]), "q_s must be finite"),
        (lambda: ep.w_matrix([0, 0, 0, 0], [1, 0, 0, 0]), "q_m must have nonzero norm"),
        (lambda: ep.rates([1, 0, 0, 0], [0, 0]), "omega must have shape"),
        (lambda: ep.from_matrix(np.eye(4)), "shape"),
        (lambda: ep.from_matrix(np.diag([1.0, 1.0, -1.0])), "rotation"),
        (lambda: ep.from_matrix(2 * np.eye(3)), "rotation"),
        (lambda: ep.from_matrix(np.full((3, 3), np.nan)), "finite"),
    ],
)
def test_bad_input_is_refused_with_a_clear_message(call, message):
    with pytest.raises(ValueError, match=message):
        call()
