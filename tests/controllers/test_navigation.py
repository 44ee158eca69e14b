"""The navigation filter (controllers/navigation.py) on its own: against filterpy's extended
Kalman filter for one vehicle, a batch against its single vehicles, consistency (NEES) where
its model is exact, the covariance of dead reckoning, fixes that bound the error, innovation
gating and its limits."""

from __future__ import annotations

import math

import numpy as np
import pytest
from scipy import stats

from controllers.navigation import (
    MIN_RANGE_M,
    N_STATES,
    STATES,
    NavState,
    chi2_gate,
    dr_velocity,
    nav_init,
    nav_predict,
    nav_update_ranges,
    nav_update_usbl,
    nees,
)

DT = 0.1
BEACONS = np.array([[-2.5, -2.5, 2.5], [26.5, -2.5, 2.5], [26.5, 46.5, 2.5], [-2.5, 46.5, 2.5]])
# A prior like the navigation grade's: 10 cm start, 0.4% scale, 1.1 deg heading, 2 mm/s offsets.
PRIOR = np.array([0.1, 0.1, 0.004, 0.0195, 0.002, 0.002])


def _inputs(t: float, n: int) -> tuple[np.ndarray, np.ndarray]:
    """A turning, pitching vehicle's dead-reckoning inputs at time t, for n vehicles: a (the
    horizontal part of R r) and M (R's horizontal rows, first two columns)."""
    psi = 0.8 + 0.03 * t
    theta = 0.1 * math.sin(0.2 * t)
    c, s, ct = math.cos(psi), math.sin(psi), math.cos(theta)
    M = np.array([[c * ct, -s], [s * ct, c]])
    r = np.array([1.0 + 0.1 * math.sin(0.1 * t), 0.02, 0.0])
    a = M @ r[:2]
    return np.tile(a, (n, 1)), np.tile(M, (n, 1, 1))


def _true_step(x: np.ndarray, a0, M0, a1, M1) -> np.ndarray:
    """The model's exact increment of the true states x (N, 6): trapezoidal dead reckoning."""
    out = x.copy()
    out[:, :2] += DT * dr_velocity(x, 0.5 * (a0 + a1), 0.5 * (M0 + M1))
    return out


def test_states_and_gates():
    assert STATES == ("x", "y", "k", "gamma", "b_x", "b_y") and N_STATES == 6
    assert chi2_gate(0.95, 1) == pytest.approx(stats.chi2.ppf(0.95, 1), rel=1e-12)
    assert chi2_gate(0.999, 2) == pytest.approx(stats.chi2.ppf(0.999, 2), rel=1e-12)
    for bad in ((0.0, 1), (1.0, 2), (0.5, 3)):
        with pytest.raises(ValueError):
            chi2_gate(*bad)


def test_one_vehicle_is_filterpys_extended_kalman_filter():
    """Predictions and range updates of one vehicle equal filterpy's EKF with the model's f,
    its Jacobian taken numerically and the range's H, Joseph form both."""
    filterpy = pytest.importorskip("filterpy.kalman")

    class DeadReckoning(filterpy.ExtendedKalmanFilter):
        def predict_x(self, u=0):
            a0, M0, a1, M1 = u
            self.x = _true_step(self.x.T, a0, M0, a1, M1).T

    kf = DeadReckoning(dim_x=6, dim_z=1)
    state = nav_init(np.array([[1.0, 2.0]]), PRIOR)
    kf.x = state.x.T.copy()
    kf.P = state.P[0].copy()
    q = np.diag([2e-6, 1e-6])
    z = np.array([1.0])
    rng = np.random.default_rng(5)
    a0, M0 = _inputs(0.0, 1)
    state = nav_predict(state, a0, M0, q[None], DT)  # the first call records the inputs
    for k in range(1, 40):
        a1, M1 = _inputs(k * DT, 1)
        # filterpy: F by central differences of f, Q on the position.
        F = np.zeros((6, 6))
        for j in range(6):
            h = np.zeros(6)
            h[j] = 1e-6
            up = _true_step((kf.x[:, 0] + h)[None], a0, M0, a1, M1)[0]
            down = _true_step((kf.x[:, 0] - h)[None], a0, M0, a1, M1)[0]
            F[:, j] = (up - down) / 2e-6
        kf.F = F
        kf.Q = np.zeros((6, 6))
        kf.Q[:2, :2] = q
        kf.predict(u=(a0, M0, a1, M1))
        state = nav_predict(state, a1, M1, q[None], DT)
        if k % 10 == 0:
            for b in BEACONS:
                r = np.hypot(*(kf.x[:2, 0] - b[:2])) + rng.normal(0, 0.05)
                r = math.sqrt(r**2 + (z[0] - b[2]) ** 2)

                def hx(x, b=b):
                    d = (x[0, 0] - b[0], x[1, 0] - b[1], z[0] - b[2])
                    return np.array([[math.sqrt(sum(c**2 for c in d))]])

                def jac(x, b=b):
                    rho = hx(x)[0, 0]
                    H = np.zeros((1, 6))
                    H[0, 0], H[0, 1] = (x[0, 0] - b[0]) / rho, (x[1, 0] - b[1]) / rho
                    return H

                kf.update(np.array([[r]]), jac, hx, R=np.array([[0.0025]]))
                state, upd = nav_update_ranges(
                    state,
                    b[None],
                    z,
                    np.array([[r]]),
                    np.ones((1, 1), bool),
                    np.full((1, 1), 0.0025),
                    1e9,
                )
                assert upd.accepted.all()
        np.testing.assert_allclose(state.x[0], kf.x[:, 0], rtol=0, atol=1e-9)
        np.testing.assert_allclose(state.P[0], kf.P, rtol=1e-6, atol=1e-12)
        a0, M0 = a1, M1


def test_a_batch_is_its_vehicles_one_by_one():
    """Each row of a batch of vehicles equals that vehicle filtered alone, bit for bit."""
    n = 5
    rng = np.random.default_rng(1)
    start = rng.normal(size=(n, 2)) * 3 + 10
    batch = nav_init(start, PRIOR)
    singles = [nav_init(start[i : i + 1], PRIOR) for i in range(n)]
    q = np.tile(np.diag([2e-6, 1e-6]), (n, 1, 1))
    for k in range(30):
        a, M = _inputs(k * DT, n)
        a = a + rng.normal(0, 0.01, size=a.shape)
        batch = nav_predict(batch, a, M, q, DT)
        singles = [
            nav_predict(s, a[i : i + 1], M[i : i + 1], q[:1], DT) for i, s in enumerate(singles)
        ]
        if k % 10 == 5:
            ranges = rng.uniform(5, 30, size=(n, 4))
            valid = rng.random((n, 4)) > 0.2
            var = np.full((n, 4), 0.0025)
            batch, _ = nav_update_ranges(batch, BEACONS, np.ones(n), ranges, valid, var, 1e9)
            singles = [
                nav_update_ranges(
                    s, BEACONS, np.ones(1), ranges[i : i + 1], valid[i : i + 1], var[:1], 1e9
                )[0]
                for i, s in enumerate(singles)
            ]
    for i, s in enumerate(singles):
        assert np.array_equal(batch.x[i], s.x[0]) and np.array_equal(batch.P[i], s.P[0])


def _simulate(
    n: int,
    steps: int,
    *,
    fixes_every: int | None,
    seed: int,
    q=(4e-6, 4e-6),
    prior_scale=(1.0,) * N_STATES,
):
    """n vehicles whose truth follows the filter's own model exactly: their calibration errors
    drawn from the prior, white position noise of covariance Q_p, ranges with white noise
    (the filter's prior sigmas times `prior_scale`: 1, its model exact). Returns the truth and
    the filter's state at each step."""
    rng = np.random.default_rng(seed)
    truth = nav_init(np.zeros((n, 2)), PRIOR).x
    truth += PRIOR * rng.standard_normal((n, N_STATES))
    est = nav_init(np.zeros((n, 2)), PRIOR * np.asarray(prior_scale))
    Q = np.tile(np.diag(q), (n, 1, 1))
    a0, M0 = _inputs(0.0, n)
    est = nav_predict(est, a0, M0, Q, DT)
    out = []
    for k in range(1, steps + 1):
        a1, M1 = _inputs(k * DT, n)
        truth = _true_step(truth, a0, M0, a1, M1)
        truth[:, :2] += rng.standard_normal((n, 2)) * np.sqrt(q)
        est = nav_predict(est, a1, M1, Q, DT)
        if fixes_every and k % fixes_every == 0:
            z = np.ones(n)
            d = truth[:, None, :2] - BEACONS[None, :, :2]
            ranges = np.sqrt((d**2).sum(axis=2) + (z[:, None] - BEACONS[None, :, 2]) ** 2)
            ranges += 0.05 * rng.standard_normal(ranges.shape)
            est, _ = nav_update_ranges(
                est,
                BEACONS,
                z,
                ranges,
                np.ones(ranges.shape, bool),
                np.full(ranges.shape, 0.0025),
                1e9,
            )
        out.append((truth.copy(), est))
        a0, M0 = a1, M1
    return out


def test_nees_inside_its_95_percent_interval_where_the_model_is_exact():
    """400 vehicles whose truth is the filter's model: the NEES of all six states and of the
    position, at three times far apart (fixes every second), lies inside the chi-square 95%
    interval of its mean over the vehicles. (Seed fixed; over seeds 0-5, 47 of these 48
    checks fall inside.) A filter told half the heading error's sigma falls outside."""
    n = 400
    run = _simulate(n, 300, fixes_every=10, seed=0)
    full_lo, full_hi = stats.chi2.ppf([0.025, 0.975], n * N_STATES) / n
    pos_lo, pos_hi = stats.chi2.ppf([0.025, 0.975], 2 * n) / n
    for k in (99, 199, 299):
        truth, est = run[k]
        e = truth - est.x
        full = np.einsum("ni,nij,nj->n", e, np.linalg.inv(est.P), e)
        assert full_lo <= full.mean() <= full_hi, (k, full.mean(), full_lo, full_hi)
        pos = nees(est, truth[:, :2])
        assert pos_lo <= pos.mean() <= pos_hi, (k, pos.mean(), pos_lo, pos_hi)
    overconfident = _simulate(n, 100, fixes_every=None, seed=0, prior_scale=(1, 1, 1, 0.5, 1, 1))
    truth, est = overconfident[-1]
    assert nees(est, truth[:, :2]).mean() > pos_hi


def test_dead_reckoning_drifts_as_its_covariance_says():
    """Without fixes the spread of the true position error grows, and it is the filter's own
    sigma to within 10% (400 vehicles); with fixes every second both stay bounded."""
    drift = _simulate(400, 400, fixes_every=None, seed=7)
    spreads = []
    for k in (99, 199, 399):
        truth, est = drift[k]
        spread = np.std(truth[:, :2] - est.x[:, :2], axis=0)
        sigma = np.sqrt(est.P[:, [0, 1], [0, 1]].mean(axis=0))
        np.testing.assert_allclose(spread, sigma, rtol=0.1)
        spreads.append(np.hypot(*spread))
    assert spreads[0] < spreads[1] < spreads[2]
    assert spreads[2] > 3 * spreads[0] / 2
    fixed = _simulate(400, 400, fixes_every=10, seed=7)
    truth, est = fixed[-1]
    bounded = np.hypot(*np.std(truth[:, :2] - est.x[:, :2], axis=0))
    assert bounded < 0.1 < spreads[2]
    assert est.position_sd().max() < 0.05


def test_covariance_of_a_scale_error_alone():
    """A straight run at 1 m/s north with only the scale factor uncertain: the along-track
    sigma after t is sigma_k t (to first order: the estimate's (1 + k) divides the speed)."""
    prior = np.array([0.0, 0.0, 0.01, 0.0, 0.0, 0.0])
    est = nav_init(np.zeros((1, 2)), prior)
    a, M = np.array([[1.0, 0.0]]), np.eye(2)[None]
    for _ in range(101):
        est = nav_predict(est, a, M, np.zeros((1, 2, 2)), DT)
    sd = est.position_sd()[0]
    assert sd[0] == pytest.approx(0.01 * 10.0, rel=1e-9)
    assert sd[1] == 0.0
    assert est.x[0, 0] == pytest.approx(10.0)


def test_a_5_m_outlier_is_rejected_at_the_gate():
    """A range 5 m too long is rejected by the gate (NIS far above the 99.9% quantile), the
    estimate unchanged; the true range is accepted and moves it."""
    est = nav_init(np.array([[10.0, 20.0]]), np.array([0.3, 0.3, 0.004, 0.02, 0.002, 0.002]))
    b = BEACONS[:1]
    true_range = math.sqrt((10.0 - b[0, 0]) ** 2 + (20.3 - b[0, 1]) ** 2 + (1.0 - b[0, 2]) ** 2)
    gate = chi2_gate(0.999, 1)
    args = (b, np.ones(1))
    out, upd = nav_update_ranges(
        est,
        *args,
        np.array([[true_range + 5.0]]),
        np.ones((1, 1), bool),
        np.full((1, 1), 0.0025),
        gate,
    )
    assert upd.rejected.all() and not upd.accepted.any()
    assert upd.nis[0, 0] > 20 * gate
    assert np.array_equal(out.x, est.x) and np.array_equal(out.P, est.P)
    out, upd = nav_update_ranges(
        est, *args, np.array([[true_range]]), np.ones((1, 1), bool), np.full((1, 1), 0.0025), gate
    )
    assert upd.accepted.all() and not upd.rejected.any()
    assert not np.array_equal(out.x, est.x)
    assert out.P[0, 0, 0] + out.P[0, 1, 1] < est.P[0, 0, 0] + est.P[0, 1, 1]


def test_usbl_fix_updates_gates_and_wraps_the_bearing():
    """A USBL fix (range, bearing) pulls the estimate toward the truth and shrinks P; one
    whose range is 5 m long is rejected; bearings either side of +-pi are one direction."""
    site = np.array([10.0, 0.0, 0.0])
    truth = np.array([[5.0, -0.001]])  # due south of the site, just west: bearing near -pi
    est = nav_init(truth + np.array([[0.2, 0.1]]), np.array([0.3, 0.3, 0.0, 0.0, 0.0, 0.0]))
    z = np.ones(1)
    rng = math.sqrt(25.0 + 0.001**2 + 1.0)
    bearing = math.atan2(-0.001, -5.0)
    var = np.array([[0.0025, 0.0087**2]])
    gate = chi2_gate(0.999, 2)
    fix = np.array([[rng, bearing]])
    out, upd = nav_update_usbl(est, site, z, fix, np.ones(1, bool), var, gate)
    assert upd.accepted.all()
    assert np.hypot(*(out.x[0, :2] - truth[0])) < 0.5 * np.hypot(*(est.x[0, :2] - truth[0]))
    assert np.trace(out.P[0, :2, :2]) < np.trace(est.P[0, :2, :2])
    # The same fix with its bearing written on the other side of -pi: the same update.
    out2, _ = nav_update_usbl(
        est, site, z, np.array([[rng, bearing + 2 * math.pi]]), np.ones(1, bool), var, gate
    )
    np.testing.assert_allclose(out2.x, out.x, atol=1e-12)
    out3, upd3 = nav_update_usbl(
        est, site, z, np.array([[rng + 5.0, bearing]]), np.ones(1, bool), var, gate
    )
    assert upd3.rejected.all() and np.array_equal(out3.x, est.x)
    # No reply: nothing happens.
    out4, upd4 = nav_update_usbl(est, site, z, fix, np.zeros(1, bool), var, gate)
    assert np.isnan(upd4.nis).all() and np.array_equal(out4.P, est.P)


def test_limits():
    """The first prediction only records its inputs; `active` keeps the others' state; a range
    from the beacon's own place is not used; P stays symmetric."""
    est = nav_init(np.array([[1.0, 2.0], [3.0, 4.0]]), PRIOR)
    a, M = _inputs(0.0, 2)
    first = nav_predict(est, a, M, np.zeros((2, 2, 2)), DT)
    assert np.array_equal(first.x, est.x) and first.a_prev is not None
    moved = nav_predict(first, a, M, np.zeros((2, 2, 2)), DT, active=np.array([True, False]))
    assert not np.array_equal(moved.x[0], est.x[0]) and np.array_equal(moved.x[1], est.x[1])
    on_beacon = nav_init(np.array([[0.0, 0.0]]), PRIOR)
    out, upd = nav_update_ranges(
        on_beacon,
        np.array([[0.0, 0.0, 1.0]]),
        np.array([1.0 + MIN_RANGE_M / 2]),
        np.array([[0.3]]),
        np.ones((1, 1), bool),
        np.full((1, 1), 0.0025),
        1e9,
    )
    assert np.isnan(upd.nis).all() and np.array_equal(out.x, on_beacon.x)
    np.testing.assert_array_equal(moved.P, np.swapaxes(moved.P, 1, 2))
    assert isinstance(moved, NavState) and moved.n_vehicles == 2
    assert np.all(moved.position_corr() == 0.0) or np.all(np.abs(moved.position_corr()) <= 1.0)
