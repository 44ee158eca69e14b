"""The navigation part (sim/run/parts/navigation.py) in the loop: the ideal navigation is
today's ideal fix bit for bit, a batch is its single runs, dead reckoning drifts as the filter
says over a Monte Carlo of seeds, fixes bound the error, outliers are gated out in a run, and
guidance steers on the estimate while the truth drives the physics."""

from __future__ import annotations

import numpy as np
import pytest

from controllers.protocol import MEASURED
from sim.api import load_scenario
from sim.run.acoustics import true_values
from sim.run.loop import Loop
from sim.run.parts.navigation import NAV_COLUMNS
from sim.run.result import COLUMN_UNITS
from sim.run.runner import run_batch, run_scenario
from sim.run.scenario import with_overrides
from tests.conftest import SCENARIOS


def _nav(duration_s: float = 20.0, seed: int = 0, **navigation) -> object:
    sc = load_scenario(SCENARIOS / "tank_nav.toml")
    over = {"run": {"duration_s": duration_s, "seed": seed}}
    if navigation:
        over["navigation"] = navigation
    return with_overrides(sc, over)


def _errors(result) -> np.ndarray:
    return np.stack(
        [result.column("x") - result.column("x_hat"), result.column("y") - result.column("y_hat")],
        axis=1,
    )


def test_ideal_navigation_is_the_ideal_fix_bit_for_bit():
    """tank_waypoints with an ideal [navigation] is tank_waypoints: every column of the run
    without it, bit for bit, and its estimate is the truth with a sigma of 0."""
    base = load_scenario(SCENARIOS / "tank_waypoints.toml")
    plain = run_scenario(base)
    ideal = run_scenario(with_overrides(base, {"navigation": {"type": "ideal"}}))
    assert ideal.columns == plain.columns + NAV_COLUMNS
    assert np.array_equal(ideal.table[:, : len(plain.columns)], plain.table)
    assert np.array_equal(ideal.column("x_hat"), plain.column("x"))
    assert not ideal.column("x_hat_sd").any()
    assert ideal.navigation is not None and ideal.navigation.max_error_m == 0.0
    assert plain.navigation is None


def test_dead_reckoning_on_exact_instruments_is_near_the_truth():
    """The filter on ideal instruments, no fixes, the start known exactly: only the
    integration's error is left (under 5 mm over the 55 s run)."""
    sc = with_overrides(
        load_scenario(SCENARIOS / "tank_waypoints.toml"),
        {"navigation": {"fixes": "none", "initial_sd_m": 0.0}},
    )
    result = run_scenario(sc)
    assert 0.0 < result.navigation.max_error_m < 0.005


def test_a_batch_is_its_single_runs():
    """Vehicles of different seeds and fixes (LBL, USBL, none, ideal) in one batch equal their
    single runs bit for bit (sim.run.runner.run_batch)."""
    usbl = {"x_m": -2.5, "y_m": 22.0, "z_m": 0.5}
    ideal = with_overrides(
        load_scenario(SCENARIOS / "tank_waypoints.toml"),
        {
            "run": {"duration_s": 10.0, "seed": 3},
            "navigation": {"type": "ideal"},
            "sensors": {"grade": "navigation"},
        },
    )
    scs = [
        _nav(10.0, seed=0),
        _nav(10.0, seed=1, fixes="none"),
        _nav(10.0, seed=2, fixes="usbl", usbl=usbl),
        ideal,
    ]
    batch = run_batch(scs)
    for sc, b in zip(scs, batch, strict=True):
        single = run_scenario(sc)
        assert single.columns == b.columns
        assert np.array_equal(single.table, b.table)
        assert single.navigation == b.navigation


def test_dead_reckoning_drifts_as_the_dvl_error_model_predicts():
    """Over 64 seeds on dead reckoning alone, the spread of the true position error grows with
    time and is the filter's own sigma to within 20% at 4, 8 and 12 s."""
    scs = [_nav(12.0, seed=s, fixes="none") for s in range(64)]
    results = run_batch(scs)
    errors = np.stack([_errors(r) for r in results])  # (runs, rows, 2)
    sd = np.stack([np.column_stack([r.column("x_hat_sd"), r.column("y_hat_sd")]) for r in results])
    t = results[0].column("t")
    spreads = []
    for when in (4.0, 8.0, 12.0):
        k = int(np.argmin(np.abs(t - when)))
        spread = np.hypot(*np.std(errors[:, k], axis=0))
        sigma = np.sqrt(np.mean(np.sum(sd[:, k] ** 2, axis=1)))
        assert spread == pytest.approx(sigma, rel=0.2), when
        spreads.append(spread)
    assert spreads[0] < spreads[1] < spreads[2]
    assert spreads[2] > 0.2  # measurable: the DVL's and the compass's calibration residuals


def test_fixes_bound_the_error():
    """With the LBL's ranges the error stays a few cm (its sigma too) where dead reckoning
    drifts tens of cm; the outliers (5% of the ranges) are gated out."""
    lbl = run_batch([_nav(20.0, seed=s) for s in range(8)])
    dr = run_batch([_nav(20.0, seed=s, fixes="none") for s in range(8)])
    worst_lbl = max(r.navigation.max_error_m for r in lbl)
    worst_dr_end = max(r.navigation.final_error_m for r in dr)
    assert worst_lbl < 0.15 < worst_dr_end
    for r in lbl:
        assert r.column("x_hat_sd")[50:].max() < 0.1
        c = r.navigation.counts
        assert c["used"] > 0.8 * c["received"]
        assert c["outliers_used"] <= 1
    assert sum(r.navigation.counts["outliers"] for r in lbl) > 5
    inside = np.concatenate(
        [
            np.abs(_errors(r)) <= 2 * np.column_stack([r.column("x_hat_sd"), r.column("y_hat_sd")])
            for r in lbl
        ]
    )
    assert inside.mean(axis=0).min() > 0.9


def test_every_outlier_beyond_a_metre_is_rejected(monkeypatch):
    """With one range in three a multipath arrival, no outlier of more than a metre gets in
    (the gate at the 99.9% quantile); the estimate stays within 0.2 m."""
    import sim.run.parts.navigation as part

    beacons = [
        {"x_m": -2.5, "y_m": -2.5, "z_m": 2.5},
        {"x_m": 26.5, "y_m": -2.5, "z_m": 2.5},
        {"x_m": 26.5, "y_m": 46.5, "z_m": 2.5},
        {"x_m": -2.5, "y_m": 46.5, "z_m": 2.5},
    ]
    lbl = {"beacons": beacons, "outlier_probability": 0.3, "dropout_probability": 0.0}
    seen = {}
    accepted_sizes = []

    def fixes_spy(model, position, due, generators):
        fixes = part.acoustics_step.__wrapped__(model, position, due, generators)
        seen["size"] = np.where(fixes.outlier, fixes.values - true_values(model, position), 0.0)
        return fixes

    def update_spy(*args):
        state, upd = part.nav_update_ranges.__wrapped__(*args)
        accepted_sizes.extend(seen["size"][upd.accepted].tolist())
        return state, upd

    fixes_spy.__wrapped__ = part.acoustics_step
    update_spy.__wrapped__ = part.nav_update_ranges
    monkeypatch.setattr(part, "acoustics_step", fixes_spy)
    monkeypatch.setattr(part, "nav_update_ranges", update_spy)
    result = run_scenario(_nav(20.0, lbl=lbl))
    c = result.navigation.counts
    assert c["outliers"] > 10 and c["rejected"] >= c["outliers"] - c["outliers_used"]
    assert accepted_sizes and max(accepted_sizes) < 1.0
    assert c["outliers_used"] < 0.2 * c["outliers"]
    assert result.navigation.max_error_m < 0.2


def test_guidance_steers_on_the_estimate_the_physics_on_the_truth():
    """The measurement's x, y are the estimate after the navigation's sense, the truth before;
    the trajectory's x, y stay the truth."""
    loop = Loop([_nav(5.0, fixes="none")])
    nav = loop.part("navigation")
    seen = []
    while not loop.done:
        m, c = loop.observe()
        truth = nav._truth()[0]
        seen.append((m.x[0] - nav.state.x[0, 0], m.x[0] - truth[0]))
        loop.act(loop.control.controller(m, c))
    result = loop.finish()[0]
    seen = np.array(seen)
    assert not seen[:, 0].any()  # the measurement is the estimate
    assert np.abs(seen[:, 1]).max() > 0.01  # which is not the truth
    np.testing.assert_array_equal(result.column("x_hat"), result.column("x_hat"))
    assert np.abs(result.column("x") - result.column("x_hat")).max() > 0.01


def test_restart_starts_the_navigation_again():
    """A vehicle started again (Loop.restart) navigates as a fresh run of its seed."""
    sc = _nav(3.0)
    fresh = Loop([sc], log=False)
    first = []
    while fresh.k <= 10:
        m, c = fresh.observe()
        first.append(fresh.part("navigation").state.x[0].copy())
        fresh.act(fresh.control.controller(m, c))
    loop = Loop([sc], log=False)
    for _ in range(7):
        m, c = loop.observe()
        loop.act(loop.control.controller(m, c))
    loop.restart(np.array([0]))
    again = []
    for _ in range(11):
        m, c = loop.observe()
        again.append(loop.part("navigation").state.x[0].copy())
        loop.act(loop.control.controller(m, c))
    np.testing.assert_allclose(np.array(again), np.array(first), atol=1e-9)


def test_columns_have_units_and_the_measurement_rows_exist():
    assert all(c in COLUMN_UNITS for c in NAV_COLUMNS)
    assert COLUMN_UNITS["x_hat_sd"] == "m" and COLUMN_UNITS["heading_error_hat"] == "rad"
    assert {"x", "y"} <= set(MEASURED)


def test_without_dead_reckoning_the_fixes_alone_navigate():
    """Fixes only: the estimate jumps at each fix, its sigma grows between them as the
    vehicle's speed times the time since the last fix."""
    result = run_scenario(_nav(10.0, dead_reckoning=False))
    sd = result.column("x_hat_sd")
    used = result.column("fixes_used") > 0
    assert used.sum() >= 8
    k = int(np.flatnonzero(used)[3])
    assert sd[k + 5] > 5 * sd[k]
    assert result.navigation.max_error_m < 1.5
