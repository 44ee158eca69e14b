"""The slender hull's terms (sim/dynamics/fossen_hull.py) against closed forms and quadrature:
the lift and drag's coefficients, the strips' sum against the cross-flow integral, Hoerner's
curve, and the low-speed damping's fade and dissipation."""

from __future__ import annotations

import math

import numpy as np
import pytest
from scipy import integrate

from sim.dynamics.fossen_hull import (
    CrossFlow,
    LiftDrag,
    LowSpeedDamping,
    cross_flow_force,
    cross_flow_stations,
    hoerner_coefficient,
    lift_drag_force,
    low_speed_damping_diagonal,
    low_speed_damping_force,
)

RHO = 1026.0
HULL = LiftDrag(span_m=0.19, area_m2=0.2128, CD_0=0.056, oswald=0.7, rho=RHO)


def test_straight_ahead_the_hull_only_drags():
    U = 2.0
    F = lift_drag_force(HULL, np.array([U, 0, 0, 0, 0, 0.0]))
    assert F[0] == pytest.approx(-0.5 * RHO * U**2 * HULL.area_m2 * HULL.CD_0, rel=1e-14)
    assert np.all(F[1:] == 0.0)


def test_lift_slope_is_the_finite_wing_formula():
    A = 0.19**2 / 0.2128
    assert HULL.aspect_ratio == pytest.approx(A, rel=1e-15)
    assert HULL.lift_slope == pytest.approx(math.pi * A / (1 + math.sqrt(1 + A * A / 4)))
    # a slender wing's slope tends to pi A / 2 (Jones), here within 1 %
    assert HULL.lift_slope == pytest.approx(math.pi * A / 2, rel=0.01)


@pytest.mark.parametrize("alpha_deg", [-20.0, -5.0, 3.0, 12.0])
def test_lift_and_drag_resolve_onto_the_body_axes(alpha_deg):
    a, U = math.radians(alpha_deg), 1.7
    nu_r = np.array([U * math.cos(a), 0.0, U * math.sin(a), 0, 0, 0])
    F = lift_drag_force(HULL, nu_r)
    q = 0.5 * RHO * U**2 * HULL.area_m2
    CL = HULL.lift_slope * a
    CD = HULL.CD_0 + CL**2 / (math.pi * HULL.oswald * HULL.aspect_ratio)
    # drag along -flow, lift normal to it: in the flow's axes (-CD, -CL) q
    drag_dir = -np.array([math.cos(a), math.sin(a)])
    lift_dir = np.array([math.sin(a), -math.cos(a)])
    expected = q * (CD * drag_dir + CL * lift_dir)
    np.testing.assert_allclose(F[[0, 2]], expected, rtol=1e-13, atol=1e-12)
    # the drag's work is negative whatever alpha: the flow loses energy to it
    assert F[0] * nu_r[0] + F[2] * nu_r[2] < 0.0


def test_hoerner_curve_at_and_between_its_points():
    ratio = np.array([0.0109, 0.1766, 0.3530, 0.4519, 0.4728, 0.4929, 0.4933, 0.5585])
    cd = np.array([1.9661, 1.9657, 1.8976, 1.7872, 1.5837, 1.2786, 1.2108, 1.0836])
    assert hoerner_coefficient(0.19, 0.19 / (2 * 0.4519), ratio, cd) == pytest.approx(1.7872)
    mid = 0.5 * (0.4933 + 0.5585)
    assert hoerner_coefficient(2 * mid, 1.0, ratio, cd) == pytest.approx(0.5 * (1.2108 + 1.0836))
    assert hoerner_coefficient(100.0, 1.0, ratio, cd) == cd[-1]  # constant beyond the table


@pytest.mark.parametrize(("v", "r"), [(0.3, 0.0), (0.0, 0.2), (0.15, -0.25), (-0.2, 0.4)])
def test_strips_converge_to_the_cross_flow_integral(v, r):
    L, T, Cd = 1.6, 0.19, 0.6
    k = -0.5 * RHO * T * Cd

    def local(x):
        rel = v + x * r
        return abs(rel) * rel

    Y = k * integrate.quad(local, -L / 2, L / 2, points=[-v / r] if r else None)[0]
    N = k * integrate.quad(lambda x: x * local(x), -L / 2, L / 2)[0]
    errors = []
    for strips in (200, 400):
        stations, dx = cross_flow_stations(L, strips, closed=False)
        p = CrossFlow(T, Cd, stations + dx / 2, dx, RHO)  # mid-point rule
        F = cross_flow_force(p, np.array([0, v, 0, 0, 0, r]))
        errors.append(max(abs(F[1] - Y), abs(F[5] - N)))
        assert F[0] == F[2] == F[3] == F[4] == 0.0
    scale = abs(k) * L * (abs(v) + L * abs(r)) ** 2
    assert errors[-1] < 1e-4 * scale
    assert errors[-1] < errors[0] or errors[0] < 1e-12 * scale  # second order: it shrinks


def test_pvs_stations_count_both_ends():
    stations, dx = cross_flow_stations(1.6, 20, closed=True)
    assert stations.size == 21 and dx == pytest.approx(0.08)
    assert stations[0] == pytest.approx(-0.8) and stations[-1] == pytest.approx(0.8)
    # a pure sway sees 21 strips of dx: 1.05 L of hull (PVS's sum)
    p = CrossFlow(0.19, 0.6, stations, dx, RHO)
    F = cross_flow_force(p, np.array([0, 0.4, 0, 0, 0, 0.0]))
    assert F[1] == pytest.approx(-0.5 * RHO * 0.19 * 0.6 * 0.16 * 21 * dx, rel=1e-13)
    assert abs(F[5]) < 1e-15


def test_low_speed_damping_from_time_constants_and_ratios():
    M = np.diag([32.0, 60.0, 60.0, 0.15, 7.45, 7.45])
    stiffness = 304.4 * 0.02  # W BG_z
    d = low_speed_damping_diagonal(M, {0: 20.0, 1: 20.0, 2: 20.0, 5: 1.0}, {3: 0.3, 4: 0.8},
                                   {3: stiffness, 4: stiffness})  # fmt: skip
    np.testing.assert_allclose(d[[0, 1, 2, 5]], [1.6, 3.0, 3.0, 7.45])
    # a damped oscillator M x'' + d x' + k x = 0 with d = 2 zeta sqrt(k M) has ratio zeta
    assert d[3] / (2 * math.sqrt(stiffness * M[3, 3])) == pytest.approx(0.3)
    assert d[4] / (2 * math.sqrt(stiffness * M[4, 4])) == pytest.approx(0.8)


def test_faded_entries_fall_as_exp_of_the_speed_and_dissipate():
    p = LowSpeedDamping(np.array([1.6, 3.0, 3.0, 0.6, 10.8, 7.5]),
                        np.array([True, True, False, False, False, False]), 3.0)  # fmt: skip
    nu_r = np.array([1.0, 0.0, 0.0, 0.1, 0.0, 0.0])
    F = low_speed_damping_force(p, nu_r)
    assert F[0] == pytest.approx(-1.6 * math.exp(-3.0))  # U_r = 1 m/s
    assert F[3] == pytest.approx(-0.06)  # roll is not faded
    rng = np.random.default_rng(1)
    for nu in rng.normal(size=(50, 6)):
        assert nu @ low_speed_damping_force(p, nu) <= 0.0
