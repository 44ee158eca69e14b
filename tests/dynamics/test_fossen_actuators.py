"""Fins, propellers and their servos (sim/dynamics/fossen_actuators.py) against their closed
forms: a fin's lift across the flow in its plane and its moment about the origin, the
propeller's thrust and torque linear in the advance ratio, and the servo's exact clamped
response against a fine forward-Euler integration of the clamped ODE (PVS's scheme as h -> 0)."""

from __future__ import annotations

import math

import numpy as np
import pytest

from sim.dynamics.fossen_actuators import (
    Fin,
    Propeller,
    fin_force,
    propeller_force,
    propeller_thrust_torque,
    servo_positions,
)

RHO = 1026.0
RUDDER = Fin("rudder", "rudder", np.array([-0.8, 0.0, 0.0]), np.array([0.0, 0.0, -1.0]),
             0.0133, 0.5, 0.5, math.radians(15.0), 0.1)  # fmt: skip
PLANES = Fin("stern", "stern", np.array([-0.8, 0.0, 0.0]), np.array([0.0, 1.0, 0.0]),
             0.0133, 0.7, 0.7, math.radians(15.0), 0.1)  # fmt: skip
PROP = Propeller("p", "p", np.array([-0.8, 0.0, 0.0]), np.array([1.0, 0.0, 0.0]), 0.14,
                 0.4566, -0.41737, 0.07, -0.0585, 0.056, 0.1, 0.1, "ground",
                 (-25.4, 25.4), 1.0)  # fmt: skip


def test_a_fin_lifts_across_the_flow_in_its_plane():
    d = math.radians(10.0)
    nu_r = np.array([2.0, 0.3, -0.4, 0.1, 0.2, 0.3])
    F = fin_force((RUDDER,), np.array([d]), nu_r, RHO)
    U2 = 2.0**2 + 0.3**2  # the rudder's plane is horizontal: w_r is along its axis
    q = 0.5 * RHO * U2 * RUDDER.area_m2
    np.testing.assert_allclose(F[:3], [-q * 0.5 * d * d, -q * 0.5 * d, 0.0], rtol=1e-14)
    np.testing.assert_allclose(F[3:], np.cross(RUDDER.position_m, F[:3]), rtol=1e-14)
    # a positive rudder angle turns the nose to starboard (N > 0 from the stern's Y < 0)
    assert F[5] > 0.0
    G = fin_force((PLANES,), np.array([d]), nu_r, RHO)
    q = 0.5 * RHO * (2.0**2 + 0.4**2) * PLANES.area_m2
    np.testing.assert_allclose(G[:3], [-q * 0.7 * d * d, 0.0, -q * 0.7 * d], rtol=1e-14)
    assert G[4] < 0.0  # stern pushed up (Z < 0 at x < 0): nose down


def test_fin_angles_beyond_the_limit_act_as_the_limit_and_rotation_is_ignored():
    nu_r = np.array([1.5, 0.0, 0.0, 0.0, 0.0, 0.0])
    limit = RUDDER.limit_rad
    a = fin_force((RUDDER,), np.array([2 * limit]), nu_r, RHO)
    b = fin_force((RUDDER,), np.array([limit]), nu_r, RHO)
    np.testing.assert_array_equal(a, b)
    spinning = nu_r + np.array([0, 0, 0, 0.5, 0.5, 0.5])
    np.testing.assert_array_equal(fin_force((RUDDER,), np.array([0.1]), spinning, RHO),
                                  fin_force((RUDDER,), np.array([0.1]), nu_r, RHO))  # fmt: skip


def test_propeller_coefficients_are_linear_in_the_advance_ratio():
    n = 20.0
    for Va in (0.0, 0.5, 1.5):
        T, Q = propeller_thrust_torque(PROP, np.array(n), np.array(Va))
        J = Va / (n * PROP.diameter_m)
        assert T == pytest.approx(PROP.diameter_m**4 * n * n * (PROP.KT_0 + PROP.KT_J * J))
        assert Q == pytest.approx(PROP.diameter_m**5 * n * n * (PROP.KQ_0 + PROP.KQ_J * J))
    T, _ = propeller_thrust_torque(PROP, np.array(-10.0), np.array(1.0))
    assert T == pytest.approx(-(PROP.diameter_m**4) * 100.0 * PROP.KT_0)  # reverse: no J term
    T_hi, _ = propeller_thrust_torque(PROP, np.array(40.0), np.array(0.0))
    T_lim, _ = propeller_thrust_torque(PROP, np.array(25.4), np.array(0.0))
    assert T_hi == T_lim


def test_propeller_force_deducts_thrust_and_rolls_the_hull():
    nu = np.array([2.0, 0.0, 0.0, 0.0, 0.0, 0.0])
    F = propeller_force((PROP,), np.array([25.0]), nu, nu, RHO)
    T, Q = propeller_thrust_torque(PROP, np.array(25.0), np.array(0.944 * 2.0))
    assert F[0] == pytest.approx(RHO * 0.9 * T, rel=1e-14)
    assert F[3] == pytest.approx(RHO * 0.1 * Q, rel=1e-14)
    assert F[1] == F[2] == F[4] == F[5] == 0.0  # on its axis: no other moment


@pytest.mark.parametrize("command", [0.05, 0.4, -0.6])
def test_servo_is_the_limit_of_pvs_clamped_euler(command):
    limits = np.array([[-0.26, 0.26]])
    tau = np.array([0.1])
    start = np.array([0.1])
    t_end = 0.35
    exact = servo_positions(start, np.array([command]), limits, tau, t_end)
    errors = []
    for h in (1e-4, 5e-5):
        p = start.copy()
        for _ in range(round(t_end / h)):
            p = np.clip(p, *limits[0])
            p = p + h * (command - p) / tau
        errors.append(abs(float(np.clip(p, *limits[0])[0] - exact[0])))
    assert errors[1] < 2e-4
    assert errors[1] < 0.6 * errors[0] or errors[1] < 1e-12  # first order: it halves
    if abs(command) > 0.26:
        assert exact[0] == pytest.approx(math.copysign(0.26, command))  # at the limit


def test_a_servo_without_lag_follows_its_command_clamped():
    out = servo_positions(np.zeros(2), np.array([0.1, 0.5]), np.array([[-0.2, 0.2]] * 2),
                          np.zeros(2), 0.01)  # fmt: skip
    np.testing.assert_array_equal(out, [0.1, 0.2])
