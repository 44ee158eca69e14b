"""The acoustic fixes (sim/run/acoustics.py): the sensors file's values at a grade with a
scenario's replacements, the cycle's timing, and the LBL's and USBL's statistics."""

from __future__ import annotations

import math

import numpy as np
import pytest

from sim.errors import InputError
from sim.run.acoustics import (
    acoustic_model,
    acoustics_step,
    fix_due,
    load_acoustics,
    true_values,
)
from tests.conftest import MODELS

SENSORS = MODELS / "sensors.toml"
BEACONS = [[-2.5, -2.5, 2.5], [26.5, -2.5, 2.5], [26.5, 46.5, 2.5]]


def test_values_at_a_grade_with_replacements():
    lbl = load_acoustics(SENSORS, "navigation", "lbl")
    assert lbl.params.range_noise_std == 0.05 and lbl.params.rate_hz == 1.0
    assert "decision" in lbl.provenance["lbl.range_noise_std"]
    ideal = load_acoustics(SENSORS, "ideal", "usbl")
    assert ideal.params.range_noise_std == 0.0 and ideal.params.bearing_noise_std == 0.0
    assert ideal.params.outlier_probability == 0.0 and ideal.params.dropout_probability == 0.0
    assert not ideal.update_rates
    over = load_acoustics(
        SENSORS, "paper", "lbl", overrides={"range_noise_std": 0.2}, overrides_source="s.toml"
    )
    assert over.params.range_noise_std == 0.2
    assert over.provenance["lbl.range_noise_std"] == "override: s.toml"
    with pytest.raises(InputError, match=r"sensors\.grade"):
        load_acoustics(SENSORS, "nope", "lbl")
    with pytest.raises(InputError, match=r"navigation\.lbl\.outlier_probability"):
        load_acoustics(SENSORS, "paper", "lbl", overrides={"outlier_probability": 2.0})


def test_a_fix_at_every_cycle():
    model = acoustic_model(load_acoustics(SENSORS, "paper", "lbl"), BEACONS, dt_s=0.1)
    t = np.round(np.arange(0, 3.05, 0.1), 9)
    due = fix_due(model, t)
    assert t[due].tolist() == [0.0, 1.0, 2.0, 3.0]
    every = acoustic_model(load_acoustics(SENSORS, "ideal", "lbl"), BEACONS, dt_s=0.1)
    assert every.period_s == 0.0 and fix_due(every, t).all()


def test_lbl_ranges_noise_outliers_and_dropouts():
    """Many fixes of a vehicle at rest: the ranges' noise, the multipath outliers (always
    longer, up to outlier_max_m) and the dropouts at their rates."""
    loaded = load_acoustics(SENSORS, "paper", "lbl")
    model = acoustic_model(loaded, BEACONS, dt_s=0.1)
    pos = np.array([[10.0, 20.0, 1.0]])
    exact = true_values(model, pos)[0]
    np.testing.assert_allclose(exact[0], math.dist(pos[0], BEACONS[0]))
    g = [np.random.default_rng(0)]
    values, valid, outlier = [], [], []
    for _ in range(4000):
        f = acoustics_step(model, pos, np.array([True]), g)
        values.append(f.values[0])
        valid.append(f.valid[0])
        outlier.append(f.outlier[0])
    values, valid, outlier = map(np.array, (values, valid, outlier))
    err = values - exact
    clean = ~outlier
    assert np.std(err[clean]) == pytest.approx(0.05, rel=0.05)
    assert abs(np.mean(err[clean])) < 0.003
    assert outlier.mean() == pytest.approx(0.05, abs=0.01)
    assert (err[outlier] > -0.25).all() and err[outlier].max() <= 10.0 + 0.25
    assert err[outlier].mean() == pytest.approx(5.0, abs=0.6)
    assert (~valid).mean() == pytest.approx(0.1, abs=0.015)
    # Nothing is drawn for a vehicle that has no fix due.
    before = g[0].bit_generator.state
    f = acoustics_step(model, pos, np.array([False]), g)
    assert g[0].bit_generator.state == before and not f.valid.any()


def test_usbl_range_and_bearing():
    """The bearing is measured from north toward east; its noise is the file's."""
    model = acoustic_model(load_acoustics(SENSORS, "paper", "usbl"), [[0.0, 0.0, 0.0]], dt_s=0.1)
    east = true_values(model, np.array([[0.0, 10.0, 0.0]]))[0]
    north = true_values(model, np.array([[10.0, 0.0, 0.0]]))[0]
    assert east[1] == pytest.approx(math.pi / 2) and north[1] == pytest.approx(0.0)
    assert east[0] == pytest.approx(10.0)
    g = [np.random.default_rng(1)]
    pos = np.array([[10.0, 5.0, 1.0]])
    exact = true_values(model, pos)[0]
    fixes = [acoustics_step(model, pos, np.array([True]), g) for _ in range(3000)]
    ok = np.array([not f.outlier[0, 0] for f in fixes])
    bearings = np.array([f.values[0, 1] for f in fixes])
    assert np.std(bearings - exact[1]) == pytest.approx(0.008727, rel=0.06)
    ranges = np.array([f.values[0, 0] for f in fixes])
    assert np.std((ranges - exact[0])[ok]) == pytest.approx(0.05, rel=0.06)
    assert all(f.valid[0, 0] == f.valid[0, 1] for f in fixes)


def test_the_same_generator_gives_the_same_fixes():
    model = acoustic_model(load_acoustics(SENSORS, "paper", "lbl"), BEACONS, dt_s=0.1)
    pos = np.array([[1.0, 2.0, 1.0], [3.0, 4.0, 1.0]])
    a = acoustics_step(
        model, pos, np.array([True, True]), [np.random.default_rng(s) for s in (4, 5)]
    )
    b = acoustics_step(model, pos[1:], np.array([True]), [np.random.default_rng(5)])
    assert np.array_equal(a.values[1], b.values[0]) and np.array_equal(a.valid[1], b.valid[0])
