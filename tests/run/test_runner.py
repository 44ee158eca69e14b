"""The runner (sim/run/runner.py): a single run is a batch of one; a controller object given
replaces the scenario's; a controller that fails at the first sample is bad input naming it,
later it stops the run there with its partial log; progress after every sample."""

from __future__ import annotations

import numpy as np
import pytest

from controllers.servo import FAULT_COLUMNS
from sim.errors import InputError
from sim.outputs.files import summary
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


def _first(speed: float, depth: float, heading: float) -> dict:
    return {"t_s": 0.0, "speed_mps": speed, "depth_m": depth, "heading_deg": heading}


def test_a_batch_whose_vehicles_differ_in_everything_is_their_single_runs():
    """Four LQ vehicles of one batch, each differing from the others in every key a batch
    lets differ: initial state, coefficients (overrides, roll bias, perturbations), weights
    and design vehicle, the speed loop's reference,
    commands (steps, ramps, waypoint guidance), surface effects, current (none, linear shear,
    uniform with a variation), instruments (grade, overrides, DVL dropouts) and seeds, faults
    (lost, limited, degraded), margins and their windows, and paper checks. Each vehicle's
    summary.json content (its table, clearances against its own margins, events, warnings,
    paper checks, records, designs) is its single run's, bit for bit, and the vehicles did
    differ."""
    duration = 5.0
    scenarios = [
        short_tank_test(
            duration,
            sensors={"grade": "paper"},
            checks={"wall_m": 1.0, "floor_m": 1.0, "surface_m": 0.25, "surface_from_s": 4.0},
        ),
        short_tank_test(
            duration,
            initial={"x_m": 2.0, "y_m": 1.0, "psi_deg": 40.0, "u_mps": 0.5},
            vehicle={
                "roll_bias_deg": 5.0,
                "overrides": {"damping": {"Z_w": -0.1}},
                "perturbations": {"damping": {"N_r": -0.02}},
            },
            controller={"type": "lq", "Q": {"psi": 2000.0}, "design_vehicle": "perturbed"},
            commands=[_first(0.8, 0.7, 50.0), {"t_s": 2.0, "heading_deg": 90.0, "ramp_s": 1.5}],
            surface={"emergence": True, "ventilation": True, "buoyancy": True, "damping": True},
            current={
                "north_mps": 0.2,
                "east_mps": -0.1,
                "profile": {"kind": "linear", "shear_per_m": -0.3, "z_ref_m": 0.5},
            },
            sensors={"grade": "degraded", "dvl_dropouts_s": [[1.5, 2.5]]},
            run={"seed": 7},
            faults=[{"thruster": 2, "kind": "lost", "t_s": 3.0, "detection_delay_s": 0.5}],
            checks={"wall_m": 3.0, "floor_m": 0.5, "surface_m": 0.1, "surface_from_s": 2.0},
            paper_checks=[
                {
                    "id": "speed_late",
                    "statement": "speed within 0.3 m/s of the command at 4 s",
                    "kind": "error_at",
                    "signal": "speed",
                    "t_s": 4.0,
                    "limit": 0.3,
                }
            ],
        ),
        short_tank_test(
            duration,
            initial={"z_m": 0.8, "theta_deg": -3.0, "n_rps": [2.0, 2.5, 3.0, 3.5]},
            commands=[_first(1.2, 0.9, 70.0), {"t_s": 1.0, "speed_mps": 0.9, "depth_m": 1.1}],
            surface={"buoyancy": True},
            current={
                "speed_mps": 0.25,
                "direction_deg": 200.0,
                "variation": {
                    "speed_std_mps": 0.05,
                    "speed_tau_s": 2.0,
                    "direction_std_deg": 10.0,
                    "direction_tau_s": 3.0,
                    "seed": 5,
                },
            },
            controller={"type": "lq", "speed_reference": "ground"},
            sensors={"grade": "paper", "compass": {"heading_noise_std": 0.01}},
            run={"seed": 3},
            faults=[
                {"thruster": 4, "kind": "limited", "t_s": 1.0, "n_min_rps": -1.0, "n_max_rps": 2.5},
                {"thruster": 1, "kind": "degraded", "t_s": 2.0, "thrust_factor": 0.5},
            ],
            checks={"wall_m": 0.5, "floor_m": 2.0, "surface_m": 0.3, "surface_from_s": 1.0},
            paper_checks=[
                {
                    "id": "depth_band",
                    "statement": "the shallowest depth over 3-5 s is in 0.2-1.5 m",
                    "kind": "min_in_window",
                    "signal": "depth",
                    "window_s": [3.0, 5.0],
                    "range": [0.2, 1.5],
                }
            ],
        ),
        short_tank_test(
            duration,
            initial={"psi_deg": 65.0},
            controller={"type": "lq", "R": {"uT": 2.0}},
            commands=[_first(1.0, 0.6, 65.0)],
            guidance={
                "type": "los",
                "from_s": 1.0,
                "lookahead_m": 3.0,
                "acceptance_radius_m": 1.0,
                "waypoints": [{"x_m": 1.5, "y_m": 2.0, "depth_m": 0.8}, {"x_m": 1.0, "y_m": 8.0}],
            },
            sensors={"grade": "degraded"},
            run={"seed": 11},
            checks={"wall_m": 1.5, "floor_m": 1.0},
        ),
    ]
    together = run_batch(scenarios)
    for i, (sc, batched) in enumerate(zip(scenarios, together, strict=True)):
        alone = run_scenario(sc)
        # The batch logs one set of columns: with faults in the batch, a vehicle without
        # any logs the controller's fault columns too. Every column of its own run is equal.
        extra = [c for c in batched.columns if c not in alone.columns]
        assert extra == ([] if sc.faults else list(FAULT_COLUMNS)), f"vehicle {i}"
        own = [batched.columns.index(c) for c in alone.columns]
        np.testing.assert_array_equal(batched.table[:, own], alone.table, err_msg=f"vehicle {i}")
        mine, single = summary(batched), summary(alone)
        final = mine.pop("final_state")
        assert {k: final[k] for k in single.pop("final_state")} == summary(alone)["final_state"]
        assert mine == single, f"vehicle {i}"
    # They did differ: in their paths, margins, checks, faults, surface and guidance.
    finals = np.array([r.table[-1, 1:7] for r in together])
    assert min(np.abs(finals[i] - finals[j]).max() for i in range(4) for j in range(i)) > 1e-2
    margins = [
        {
            c["geom"]: (c["margin_m"], c["window_s"][0])
            for c in summary(r)["clearance"]["clearances"]
        }
        for r in together
    ]
    assert len({m["water_surface"] for m in margins}) == 4  # margin or window
    assert len({m["basin_wall_east"] for m in margins}) == 4
    assert len({m["basin_floor"] for m in margins}) == 3
    assert [
        None if r.paper_checks is None else [c["id"] for c in r.paper_checks] for r in together
    ] == [None, ["speed_late"], ["depth_band"], None]
    assert [r.faults is not None for r in together] == [False, True, True, False]
    assert [r.surface_effects is not None for r in together] == [False, True, True, False]
    assert [r.guidance is not None for r in together] == [False, False, False, True]
    assert "u_r" in together[1].columns and "u_r" in together[2].columns
