"""The runner (sim/run/runner.py): a single run is a batch of one; a controller object given
replaces the scenario's; a controller that fails at the first sample is bad input naming it,
later it stops the run there with its partial log; progress after every sample."""

from __future__ import annotations

import numpy as np
import pytest

from sim.errors import InputError
from sim.run.runner import run_batch, run_scenario
from tests.conftest import SCENARIOS, scenario_with, short_tank_test

CRUISE = SCENARIOS / "open_loop_cruise.toml"


def test_a_single_run_is_a_batch_of_one():
    sc = short_tank_test(3.0)
    alone, [batched] = run_scenario(sc), run_batch([sc])
    np.testing.assert_array_equal(alone.table, batched.table)
    assert alone.columns == batched.columns
    assert alone.clearance.as_dict() == batched.clearance.as_dict()


def test_a_controller_given_drives_instead_of_the_scenarios():
    """The cruise's own schedule holds 2.6 rev/s; a controller object holding 4 rev/s on
    every propeller gets the steady speed of eq. (10), 4 u0 / n0 = 1.54 m/s."""

    def hold(measurement, command):
        return np.full((measurement.n_vehicles, 4), 4.0)

    sc = scenario_with(CRUISE, run={"duration_s": 30.0})
    r = run_scenario(sc, controller=hold)
    assert np.all(r.table[:, 13:17] == 4.0)
    assert r.column("u")[-1] == pytest.approx(4.0 * 2.0 / 5.2, rel=0.01)
    assert run_scenario(sc).column("u")[-1] == pytest.approx(1.0, rel=0.01)


def test_a_controller_that_fails_at_the_first_sample_is_bad_input_naming_it():
    def broken(measurement, command):
        raise RuntimeError("not configured")

    with pytest.raises(InputError) as info:
        run_scenario(short_tank_test(3.0), controller=broken)
    assert info.value.file is None and info.value.key == "controller"
    assert "the controller given raised RuntimeError: not configured" in info.value.detail
    assert "t = 0.000 s" in info.value.detail


def test_a_controller_that_fails_later_stops_the_run_with_its_partial_log():
    def tired(measurement, command):
        if measurement.t[0] >= 1.5 - 1e-9:
            return np.zeros((1, 3))  # the wrong shape
        return np.full((1, 4), 3.0)

    r = run_scenario(short_tank_test(3.0), controller=tired)
    assert r.status == "failed" and r.partial
    assert r.message == (
        "t = 1.500 s: the controller given returned shape (1, 3), expected (1, 4) (rev/s)"
    )
    assert r.table.shape[0] == 15 and r.column("t")[-1] == pytest.approx(1.4)
    assert r.steps == 150


def test_progress_after_every_sample_but_the_last():
    seen = []
    sc = short_tank_test(2.0)
    run_scenario(sc, progress=lambda t, total: seen.append((t, total)))
    assert len(seen) == sc.run.samples == 20
    np.testing.assert_allclose([t for t, _ in seen], 0.1 * np.arange(1, 21), atol=1e-9)
    np.testing.assert_allclose([total for _, total in seen], 2.0, rtol=1e-12)
