"""Closed-form behaviour of the paper's model in MuJoCo: steady speed, signs, roll bias."""

from __future__ import annotations

import math

import numpy as np
import pytest

from sim.dynamics.vehicle import Vehicle, roll_trim_y_G
from sim.world.python_physics import AUVPhysics
from tests.conftest import VEHICLE_XML, run_open_loop

U0, N0 = 2.0, 5.2


def level(z=1.0, psi=0.3):
    return np.array([0.0, 0.0, z, 0.0, 0.0, psi])


@pytest.mark.parametrize("n", [2.6, 4.0, 5.2])
def test_equal_rpm_gives_the_steady_speed_of_eq10(physics, n):
    physics.set_state(level(), np.zeros(6), n=np.full(4, n))
    _, s = run_open_loop(physics, [(0.0, [n] * 4)], 30.0)
    u_ss = n * U0 / N0
    assert s[-1, 6] == pytest.approx(u_ss, rel=0.005)
    # Straight and level: no pitch or yaw drift, no sideslip.
    assert np.abs(s[:, 4]).max() < 1e-9
    assert np.abs(s[:, 5] - 0.3).max() < 1e-9
    assert np.abs(s[:, 7:9]).max() < 1e-9


def test_more_rpm_on_port_turns_to_starboard(physics):
    physics.set_state(level(), np.array([1.5, 0, 0, 0, 0, 0]), n=np.full(4, 3.9))
    _, s = run_open_loop(physics, [(0.0, [4.4, 3.4, 4.4, 3.4])], 5.0)
    # The paper's thrust moments are small (b_N = 0.000236): a gentle but clear turn.
    assert s[-1, 11] > 2e-3  # r > 0
    assert s[-1, 5] > 0.3 + 0.005  # heading increases: to starboard
    assert abs(s[-1, 10]) < 1e-3 * abs(s[-1, 11]) + 1e-9  # no pitching from a yaw differential


def test_more_rpm_on_top_pitches_nose_down(physics):
    physics.set_state(level(), np.array([1.5, 0, 0, 0, 0, 0]), n=np.full(4, 3.9))
    _, s = run_open_loop(physics, [(0.0, [4.4, 4.4, 3.4, 3.4])], 3.0)
    assert s[-1, 10] < -2e-3  # q < 0
    assert s[-1, 4] < -5e-3  # theta < 0: nose down
    assert s[-1, 2] > 1.0  # and it dives


def roll_vehicle(vehicle, **damping) -> Vehicle:
    p = vehicle.params.replace("rigid_body", y_G=roll_trim_y_G(vehicle.params, 8.4))
    if damping:
        p = p.replace("damping", **damping)
    return Vehicle(p, vehicle.provenance, vehicle.path)


def test_section5_roll_equilibrium_is_8_4_degrees(vehicle):
    v = roll_vehicle(vehicle)
    assert v.params.rigid_body.y_G == pytest.approx(2.95e-3, abs=0.01e-3)
    # Static equilibrium from the force law: the roll moment vanishes at 8.4 deg.
    ph = AUVPhysics.from_files(VEHICLE_XML, v)
    phis = np.radians(np.linspace(0, 20, 20001))
    K = []
    for phi in phis:
        ph.set_state(np.array([0, 0, 1.0, phi, 0, 0]), np.zeros(6))
        K.append(ph.body_acceleration()[3])
    phi_eq = math.degrees(phis[np.argmin(np.abs(K))])
    assert phi_eq == pytest.approx(8.4, abs=0.1)


def oscillation_mean(t, x):
    """Mean of x over whole periods: from its first to its last local maximum."""
    peaks = np.nonzero((x[1:-1] > x[:-2]) & (x[1:-1] >= x[2:]))[0] + 1
    assert peaks.size >= 3, "not oscillating"
    a, b = peaks[0], peaks[-1]
    return np.trapezoid(x[a : b + 1], t[a : b + 1]) / (t[b] - t[a]), peaks


@pytest.mark.parametrize("moving", [False, True], ids=["at rest", "at cruise"])
def test_roll_bias_without_roll_damping(vehicle, moving):
    ph = AUVPhysics.from_files(VEHICLE_XML, roll_vehicle(vehicle))
    nu = np.array([U0 if moving else 0.0, 0, 0, 0, 0, 0])
    n = [N0 if moving else 0.0] * 4
    # Started at the equilibrium roll it stays there.
    ph.set_state(np.array([0, 0, 1.0, math.radians(8.4), 0, 0]), nu, n=np.array(n))
    _, s = run_open_loop(ph, [(0.0, n)], 60.0)
    assert np.abs(np.degrees(s[:, 3]) - 8.4).max() < 0.2
    # Started level it swings about 8.4 deg for ever: the paper has no roll damping.
    ph.set_state(np.array([0, 0, 1.0, 0, 0, 0]), nu, n=np.array(n))
    t, s = run_open_loop(ph, [(0.0, n)], 80.0)
    roll = np.degrees(s[:, 3])
    mean, peaks = oscillation_mean(t, roll)
    assert mean == pytest.approx(8.4, abs=0.2)
    assert roll[peaks].min() > 15.0  # undamped: every swing still reaches ~16.8 deg


def test_optional_roll_damping_settles_on_the_bias(vehicle):
    ph = AUVPhysics.from_files(VEHICLE_XML, roll_vehicle(vehicle, K_p=-0.005))
    ph.set_state(np.array([0, 0, 1.0, 0, 0, 0]), np.array([U0, 0, 0, 0, 0, 0]), n=np.full(4, N0))
    _, s = run_open_loop(ph, [(0.0, [N0] * 4)], 40.0)
    roll = np.degrees(s[:, 3])
    assert roll.max() > 10.0  # it did swing
    assert np.abs(roll[-50:] - 8.4).max() < 0.05  # and settled on the bias
