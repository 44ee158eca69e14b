"""The current field (sim/dynamics/current.py): the depth profiles and their slopes, the
Gauss-Markov variation, the per-sample inputs and the water at the vehicle. Each test prints
what it measured:

    python -m pytest tests/dynamics/test_current.py -q -s | grep measured
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from sim.dynamics.current import (
    BaseProcess,
    Change,
    CurrentField,
    CurrentHistory,
    Profile,
    Variation,
    changed_polar,
    polar_velocity,
    water_at,
)


# --- the field -----------------------------------------------------------------------------
def test_profiles_and_their_slopes():
    linear = Profile("linear", shear_per_m=-0.25, z_ref_m=1.0)
    assert linear.factor(3.0) == (0.5, -0.25) and linear.factor(1.0) == (1.0, -0.25)
    table = Profile("table", depths_m=(0.0, 1.0, 3.0), factors=(1.0, 0.8, 0.2))
    assert table.factor(-5.0) == (1.0, 0.0) and table.factor(10.0) == (0.2, 0.0)
    f, s = table.factor(2.0)
    assert f == pytest.approx(0.5) and s == pytest.approx(-0.3)
    assert table.factor(1.0) == pytest.approx((0.8, -0.3))  # a node takes the piece below it
    # The slope is the derivative of the factor (central differences inside each piece).
    for z in (0.3, 0.9, 1.7, 2.6):
        numeric = (table.factor(z + 1e-6)[0] - table.factor(z - 1e-6)[0]) / 2e-6
        assert numeric == pytest.approx(table.factor(z)[1], rel=1e-6)
    assert Profile().factor(7.0) == (1.0, 0.0)


def test_gauss_markov_variation_is_the_exact_discretisation():
    """100 000 samples of the speed deviation: its standard deviation is the given one and its
    lag-1 autocorrelation exp(-h/tau), as the exact discretisation of the OU process gives
    at any sample period; the same seed gives the same knots, another seed others."""
    h, tau, std = 0.1, 2.0, 0.05
    var = Variation(std, tau, math.radians(4.0), 5.0, seed=11)
    field = CurrentField((1.0, 0.0, 0.0), variation=var)
    knots = BaseProcess(field, h).knots(100_000)
    speed = np.hypot(knots[:, 0], knots[:, 1]) - 1.0
    heading = np.arctan2(knots[:, 1], knots[:, 0])
    rho = np.corrcoef(speed[:-1], speed[1:])[0, 1]
    print(
        f"measured Gauss-Markov: std {speed.std():.4f} (given {std}), lag-1 {rho:.4f} "
        f"(exp(-h/tau) = {math.exp(-h / tau):.4f}), direction std "
        f"{math.degrees(heading.std()):.2f} deg (given 4)"
    )
    assert speed.std() == pytest.approx(std, rel=0.05)
    assert rho == pytest.approx(math.exp(-h / tau), abs=0.01)
    assert math.degrees(heading.std()) == pytest.approx(4.0, rel=0.05)
    assert speed[0] == 0.0 and heading[0] == 0.0  # it starts at the given value
    again = BaseProcess(field, h).knots(50)
    np.testing.assert_array_equal(again, knots[:50])
    other = CurrentField((1.0, 0.0, 0.0), variation=Variation(std, tau, 0.07, 5.0, seed=12))
    assert not np.array_equal(BaseProcess(other, h).knots(50), again)


def test_each_gauss_markov_step_is_its_definition_with_the_same_draws():
    """b_{k+1} one step ahead of b_k, from the definition: the deviations of b_k from the
    given speed and direction, d[k+1] = a d[k] + sigma sqrt(1 - a^2) xi[k] with a =
    exp(-h/tau) and xi the k-th pair of standard normals (speed, then direction) of
    numpy's default_rng of the seed; the speed held at 0. Worked here, 300 steps, each from
    the process's own b_k: a wrong decay, gain or order of the draws moves b by millimetres
    a second."""
    h, seed = 0.1, 7
    speed0, chi0, down = 0.3, math.radians(-40.0), 0.02
    sigma = (0.08, math.radians(20.0))
    tau = (5.0, 8.0)
    var = Variation(sigma[0], tau[0], sigma[1], tau[1], seed=seed)
    process = BaseProcess(CurrentField(polar_velocity(speed0, chi0, down), variation=var), h)
    xi = np.random.default_rng(seed).standard_normal((300, 2))
    a = [math.exp(-h / t) for t in tau]
    gain = [s * math.sqrt(1.0 - ak * ak) for s, ak in zip(sigma, a, strict=True)]
    b = process.next()
    np.testing.assert_allclose(b, polar_velocity(speed0, chi0, down), rtol=0, atol=1e-16)
    d = [0.0, 0.0]
    moved = 0.0
    for k in range(300):
        d = [a[j] * d[j] + gain[j] * xi[k, j] for j in range(2)]
        want = polar_velocity(max(0.0, speed0 + d[0]), chi0 + d[1], down)
        b_next = process.next()
        np.testing.assert_allclose(b_next, want, rtol=0, atol=1e-15, err_msg=f"step {k}")
        moved = max(moved, float(np.abs(b_next - b).max()))
        b = b_next
    assert moved > 0.005  # each step moves it: the comparison is not of constants


def test_a_tabled_current_between_its_rows_is_the_hand_computation():
    """Knots b_1 = (0.3, -0.1, 0.02), b_2 = (0.1, 0.3, 0.0) m/s at 0.1 s and 0.2 s and a depth
    table (0, 1, 3) m -> (1.0, 0.8, 0.2): a quarter of the way from t_1 to t_2, at 2 m and
    0.5 m/s down, b = b_1 + (b_2 - b_1) / 4 = (0.25, 0, 0.015), f = 0.5, f' = -0.3 /m,
    c = f b = (0.125, 0, 0.0075) and c_dot = f (b_2 - b_1) / h + f' z_dot b = (-1.0375, 2.0,
    -0.10225) m/s^2. After the last row b holds: c = f b_2 and c_dot only the depth
    term f' z_dot b_2."""
    table = Profile("table", depths_m=(0.0, 1.0, 3.0), factors=(1.0, 0.8, 0.2))
    knots = np.array([[0.2, 0.0, 0.0], [0.3, -0.1, 0.02], [0.1, 0.3, 0.0]])
    history = CurrentHistory(table, 0.1, knots)
    c, c_dot = water_at(table, history.inputs(1), 0.125, 2.0, 0.5)
    np.testing.assert_allclose(c, (0.125, 0.0, 0.0075), rtol=0, atol=1e-15)
    np.testing.assert_allclose(c_dot, (-1.0375, 2.0, -0.10225), rtol=0, atol=1e-13)
    c, c_dot = water_at(table, history.inputs(7), 0.73, 2.0, 0.5)
    np.testing.assert_allclose(c, (0.05, 0.15, 0.0), rtol=0, atol=1e-15)
    np.testing.assert_allclose(c_dot, (-0.015, -0.045, 0.0), rtol=0, atol=1e-15)


@pytest.mark.parametrize(
    "depths",
    [(0.0, 1.0, 1.0), (1.0, 1.0, 2.0), (0.0, 2.0, 1.0)],
    ids=["last-two-equal", "first-two-equal", "decreasing"],
)
def test_a_table_whose_depths_do_not_strictly_increase_is_refused(depths):
    """Two equal depths make a piece of zero length (its slope 0/0): refused like a
    decreasing pair; strictly increasing depths, however close, are a table."""
    with pytest.raises(ValueError, match="profile depths must increase"):
        Profile("table", depths_m=depths, factors=(1.0, 0.5, 0.2))
    close = Profile("table", depths_m=(0.0, 1.0, 1.0 + 1e-9), factors=(1.0, 0.5, 0.2))
    assert close.factor(1.0 + 1e-9) == (0.2, 0.0)


def test_a_varying_speed_never_reverses_the_current():
    """A slow current (2 cm/s north) whose speed varies by 0.2 m/s: the speed is held at 0
    where the deviation would make it negative, so the water never flows against its
    direction (a reversal would be a 180 deg turn of the direction, not a variation of the
    speed); with no direction variation it flows north only."""
    var = Variation(0.2, 1.0, 0.0, None, seed=2)
    knots = BaseProcess(CurrentField((0.02, 0.0, 0.0), variation=var), 0.1).knots(2000)
    north = knots[:, 0]
    assert (north >= 0.0).all() and (north == 0.0).sum() > 200  # held at 0, often
    assert north.max() > 0.2
    np.testing.assert_array_equal(knots[:, 1:], np.zeros((2000, 2)))


def test_scheduled_changes_follow_their_first_order_responses():
    """MSS's SIMremus100ALOS current: 0.5 m/s towards 150 deg, turning towards 160 deg from
    t = 120 s and strengthening to 0.65 m/s from 220 s, each with a 10 s time constant."""
    d0, d1 = math.radians(150.0), math.radians(160.0)
    changes = (Change(120.0, 0.5, d1, 10.0), Change(220.0, 0.65, d1, 10.0))
    assert changed_polar(0.5, d0, changes, 100.0) == (0.5, d0)
    s, d = changed_polar(0.5, d0, changes, 130.0)
    assert s == 0.5 and d == pytest.approx(d1 + (d0 - d1) * math.exp(-1.0), rel=1e-14)
    s, d = changed_polar(0.5, d0, changes, 240.0)
    assert s == pytest.approx(0.65 - 0.15 * math.exp(-2.0), rel=1e-14)
    assert d == pytest.approx(d1 + (d0 - d1) * math.exp(-12.0), rel=1e-12)
    # a direction turns the short way round across north
    _, d = changed_polar(
        1.0, math.radians(350.0), (Change(0.0, 1.0, math.radians(10.0), 0.0),), 1.0
    )
    assert math.degrees(d) == pytest.approx(370.0)
    # the process samples it on the control grid
    field = CurrentField(
        velocity_ned=(0.5 * math.cos(d0), 0.5 * math.sin(d0), 0.0), changes=changes
    )
    assert not field.steady
    knots = BaseProcess(field, 10.0).knots(25)
    speed = np.hypot(knots[:, 0], knots[:, 1])
    assert speed[12] == pytest.approx(0.5) and speed[24] == pytest.approx(
        0.65 - 0.15 * math.exp(-2.0)
    )
    assert math.degrees(math.atan2(knots[13, 1], knots[13, 0])) == pytest.approx(
        160.0 - 10.0 * math.exp(-1.0), rel=1e-12
    )
