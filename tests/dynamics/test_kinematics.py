"""Kinematics of eq. (2)-(3) (sim/dynamics/kinematics.py): J1 against the product of the three
elementary rotations, the Euler angles read back, J2 against the attitude's own derivative,
their forms over arrays of attitudes, and angle wrapping."""

from __future__ import annotations

import math

import numpy as np
import pytest
from scipy.linalg import expm

from sim.dynamics.kinematics import (
    euler_from_rotation,
    euler_rate_matrix,
    euler_rates,
    rotation_ned,
    rotations_ned,
    wrap_angle,
)
from sim.dynamics.matrices import skew


def _rx(a: float) -> np.ndarray:
    c, s = math.cos(a), math.sin(a)
    return np.array([[1, 0, 0], [0, c, -s], [0, s, c]])


def _ry(a: float) -> np.ndarray:
    c, s = math.cos(a), math.sin(a)
    return np.array([[c, 0, s], [0, 1, 0], [-s, 0, c]])


def _rz(a: float) -> np.ndarray:
    c, s = math.cos(a), math.sin(a)
    return np.array([[c, -s, 0], [s, c, 0], [0, 0, 1]])


def _angles(rng, n=50):
    """Random zyx angles away from the pitch singularity at +-90 deg."""
    return np.column_stack(
        [
            rng.uniform(-math.pi, math.pi, n),
            rng.uniform(-1.4, 1.4, n),
            rng.uniform(-math.pi, math.pi, n),
        ]
    )


def test_j1_is_yaw_then_pitch_then_roll():
    rng = np.random.default_rng(0)
    for phi, theta, psi in _angles(rng):
        R = rotation_ned(phi, theta, psi)
        np.testing.assert_allclose(R, _rz(psi) @ _ry(theta) @ _rx(phi), atol=1e-15)
        np.testing.assert_allclose(R @ R.T, np.eye(3), atol=1e-15)
        assert np.linalg.det(R) == pytest.approx(1.0, abs=1e-14)
    # Heading 90 deg (east): the body's forward axis points east in NED.
    np.testing.assert_allclose(
        rotation_ned(0.0, 0.0, math.pi / 2) @ [1, 0, 0], [0, 1, 0], atol=1e-15
    )
    # Nose up 30 deg: forward points up, which is -z in NED (z is down).
    fwd = rotation_ned(0.0, math.radians(30.0), 0.0) @ [1, 0, 0]
    np.testing.assert_allclose(fwd, [math.cos(math.radians(30)), 0, -0.5], atol=1e-15)


def test_euler_angles_read_back_from_the_rotation():
    rng = np.random.default_rng(1)
    for angles in _angles(rng):
        got = euler_from_rotation(rotation_ned(*angles))
        np.testing.assert_allclose(got, angles, atol=1e-12)
    # psi comes back in (-pi, pi].
    assert euler_from_rotation(rotation_ned(0.0, 0.0, 3 * math.pi / 2))[2] == pytest.approx(
        -math.pi / 2
    )


def test_j2_maps_body_rates_to_the_euler_angles_rates():
    """[phi, theta, psi]_dot = J2 [p, q, r]: the Euler angles of R(t) expm(S(omega) t), the
    attitude turning at the body rate omega, differentiate to J2 omega at t = 0."""
    rng = np.random.default_rng(2)
    h = 1e-6
    for angles in _angles(rng, 30):
        R = rotation_ned(*angles)
        omega = rng.normal(0.0, 0.5, 3)
        ahead = euler_from_rotation(R @ expm(skew(omega) * h))
        behind = euler_from_rotation(R @ expm(-skew(omega) * h))
        rate = wrap_angle(ahead - behind) / (2 * h)
        np.testing.assert_allclose(
            rate, euler_rate_matrix(*angles[:2]) @ omega, rtol=1e-6, atol=1e-8
        )
    # Level: the Euler rates are the body rates.
    np.testing.assert_array_equal(euler_rate_matrix(0.0, 0.0), np.eye(3))


def test_wrap_angle_lands_in_minus_pi_to_pi():
    a = np.linspace(-20.0, 20.0, 4001)
    w = wrap_angle(a)
    assert np.all(w > -math.pi) and np.all(w <= math.pi)
    np.testing.assert_allclose(np.sin(w), np.sin(a), atol=1e-12)
    np.testing.assert_allclose(np.cos(w), np.cos(a), atol=1e-12)
    assert wrap_angle(math.pi) == pytest.approx(math.pi)  # pi stays pi
    assert wrap_angle(-math.pi) == pytest.approx(math.pi)  # and -pi becomes it
    assert wrap_angle(3 * math.pi) == pytest.approx(math.pi)
    assert wrap_angle(0.25) == 0.25
    np.testing.assert_allclose(wrap_angle(0.3 + 2 * math.pi * np.arange(-3, 4)), 0.3, atol=1e-12)


def test_rotations_of_arrays_are_j1_row_by_row():
    rng = np.random.default_rng(0)
    phi, theta, psi = rng.uniform(-1.0, 1.0, (3, 30))
    R = rotations_ned(phi, theta, psi)
    assert R.shape == (30, 3, 3)
    for k in range(30):
        np.testing.assert_allclose(R[k], rotation_ned(phi[k], theta[k], psi[k]), atol=1e-15)


def test_euler_rates_of_arrays_are_j2_row_by_row():
    """[phi, theta, psi]_dot of N attitudes and body rates at once is J2 [p, q, r] of each,
    also near the pitch singularity, where the rates grow as 1 / cos(theta)."""
    rng = np.random.default_rng(2)
    att = _angles(rng, 40)
    att[-1, 1] = math.radians(89.0)
    rates = rng.normal(0.0, 0.5, (40, 3))
    got = euler_rates(att, rates)
    assert got.shape == (40, 3)
    for k in range(40):
        want = euler_rate_matrix(att[k, 0], att[k, 1]) @ rates[k]
        np.testing.assert_allclose(got[k], want, rtol=1e-13, atol=1e-15)
    assert np.abs(got[-1]).max() > 10.0 * np.abs(rates[-1]).max()
