"""The current as a part of the loop (sim/run/parts/water.py): the field of a `[current]`
section, its inputs to the plant, the drift and Galilean invariance it must give, a batch in
currents equal to its single runs, and the relative-velocity columns. Each comparison prints
what it measured:

    python -m pytest tests/run/parts/test_water.py -q -s | grep measured
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from controllers.protocol import MEASURED
from sim.dynamics.kinematics import rotation_ned, rotations_ned
from sim.outputs.files import read_trajectory, write_outputs
from sim.run.parts.water import WaterPart
from sim.run.result import COLUMN_UNITS, CURRENT_COLUMNS, STATE_COLUMNS
from sim.run.runner import run_batch, run_scenario
from sim.run.scenario import parse_scenario
from sim.run.setup import current_field, setup
from tests.conftest import (
    SCENARIOS,
    VARYING_CURRENT,
    open_water_tank_test,
    scenario_with,
    short_tank_test,
)

TANK_TEST = SCENARIOS / "tank_test.toml"
MANOEUVRE_PATH = SCENARIOS / "open_loop_manoeuvre.toml"


LINEAR = {"kind": "linear", "shear_per_m": -0.3, "z_ref_m": 1.5}


def fields(*scenarios):
    """The scenarios' current fields, as their setups build them."""
    return [current_field(sc) for sc in scenarios]


def states(result) -> np.ndarray:
    return np.column_stack([result.column(c) for c in STATE_COLUMNS])


# --- the tests of the issue ---------------------------------------------------------------------
@pytest.mark.parametrize("physics", ["plugin", "python"])
def test_drift_the_vehicle_ends_moving_with_the_water(physics):
    """Propellers stopped, open water, neutral, no surface effects, from rest, heading along a
    0.3 m/s current: after 150 s eta_dot is the current's velocity to 1e-6 (it is far from it
    at the start; eq. (10) with n = 0 is the drag that brings it there)."""
    c = 0.3 * np.array([math.cos(math.radians(30.0)), math.sin(math.radians(30.0)), 0.0])
    data = {
        "name": "drift",
        "tank": {"kind": "open_water"},
        "initial": {"z_m": 5.0, "psi_deg": 30.0},
        "current": {"speed_mps": 0.3, "direction_deg": 30.0},
        "open_loop": {"steps": [{"t_s": 0.0, "n_rps": [0.0] * 4}]},
        "run": {"duration_s": 150.0, "dt_s": 0.1, "control_dt_s": 0.1, "physics": physics},
    }
    result = run_scenario(parse_scenario(data, SCENARIOS / "drift.toml"))
    R = rotations_ned(result.column("phi"), result.column("theta"), result.column("psi"))
    v = np.column_stack([result.column(k) for k in ("u", "v", "w")])
    rates = np.column_stack([result.column(k) for k in ("p", "q", "r")])
    eta_dot = np.hstack([np.einsum("nij,nj->ni", R, v), rates])  # J nu, level: Euler rates
    err = np.abs(eta_dot - np.concatenate([c, np.zeros(3)]))
    print(f"measured drift [{physics}]: |eta_dot - c| {err[0].max():.3g} at 0 s, ", end="")
    print(f"{err[100].max():.3g} at 10 s, {err[-1].max():.3g} at 150 s")
    assert err[100].max() > 1e-2
    assert err[-1].max() < 1e-6
    np.testing.assert_allclose(result.column("u_r")[-1], 0.0, atol=1e-6)


def test_galilean_invariance_in_a_constant_current():
    """The closed-loop tank test in open water: in a constant current c the run equals the run
    in still water seen from a frame moving with c (the start moving with the water too):
    positions shifted by c t, attitude, rates, velocity through the water, propeller speeds
    and controller outputs equal, to 1e-8 over 60 s."""
    c = np.array([0.2, -0.15, 0.0])
    still = open_water_tank_test()
    s = setup(still)
    vc = rotation_ned(*s.eta0[3:6]).T @ c
    initial = {k: float(s.nu0[i] + vc[i]) for i, k in enumerate(("u_mps", "v_mps", "w_mps"))}
    moving = open_water_tank_test(
        current={"north_mps": float(c[0]), "east_mps": float(c[1])}, initial=initial
    )
    a, b = run_scenario(moving), run_scenario(still)
    assert a.status == b.status == "ok"
    t = a.column("t")
    err = {
        "x": np.abs(a.column("x") - c[0] * t - b.column("x")).max(),
        "y": np.abs(a.column("y") - c[1] * t - b.column("y")).max(),
    }
    same = ("z", "phi", "theta", "psi", "p", "q", "r", "n1", "n2", "n3", "n4", "uT1", "uT4")
    err.update({k: np.abs(a.column(k) - b.column(k)).max() for k in same})
    for rel, absolute in zip(CURRENT_COLUMNS, ("u", "v", "w"), strict=True):
        err[rel] = np.abs(a.column(rel) - b.column(absolute)).max()
    worst = max(err.values())
    print(f"measured Galilean invariance over 60 s: max {worst:.3g} ({max(err, key=err.get)})")
    assert worst < 1e-8, err
    # Not a trivial comparison: the current moved it 15 m, and over the ground it is faster.
    assert np.hypot(*(c[:2] * t[-1])) > 14.0
    assert np.abs(a.column("u") - b.column("u")).max() > 0.1


def test_a_batch_in_currents_equals_its_single_runs_bit_for_bit():
    """Three vehicles (two varying currents with their own seeds, one in still water) as one
    batch equal their runs alone: each vehicle's variation depends on its own seed only."""
    short = {"run": {"duration_s": 20.0}}
    seeds = [
        {**VARYING_CURRENT, "variation": {**VARYING_CURRENT["variation"], "seed": s}}
        for s in (1, 2)
    ]
    scenarios = [
        open_water_tank_test(current={**seeds[0], "profile": LINEAR}, **short),
        open_water_tank_test(**short),
        open_water_tank_test(current={**seeds[1], "profile": LINEAR}, **short),
    ]
    together = run_batch(scenarios)
    for sc, batched in zip(scenarios, together, strict=True):
        alone = run_scenario(sc)
        assert batched.columns == alone.columns
        np.testing.assert_array_equal(batched.table, alone.table)
    assert "u_r" not in together[1].columns
    assert np.abs(together[0].column("u_r") - together[2].column("u_r")).max() > 1e-3


# --- what a run makes of it ---------------------------------------------------------------------
def test_relative_velocity_columns(tmp_path):
    """With a current the trajectory gains u_r, v_r, w_r (m/s): v - R^T c(z) at each row, c
    from the field at the row's depth; without one it has none."""
    profile = {"kind": "linear", "shear_per_m": 0.2, "z_ref_m": 0.0}
    current = {"north_mps": 0.1, "east_mps": 0.25, "down_mps": -0.02, "profile": profile}
    result = run_scenario(open_water_tank_test(current=current, run={"duration_s": 20.0}))
    assert result.columns[-3:] == CURRENT_COLUMNS
    assert all(COLUMN_UNITS[c] == "m/s" for c in CURRENT_COLUMNS)
    z = result.column("z")
    c = (1.0 + 0.2 * z)[:, None] * np.array([0.1, 0.25, -0.02])
    R = [rotation_ned(*e) for e in states(result)[:, 3:6]]
    want = np.array([v - Rk.T @ ck for v, Rk, ck in zip(states(result)[:, 6:9], R, c, strict=True)])
    got = np.column_stack([result.column(k) for k in CURRENT_COLUMNS])
    np.testing.assert_allclose(got, want, rtol=0, atol=1e-14)
    write_outputs(result, tmp_path / "run", recording=False)
    csv = read_trajectory(tmp_path / "run" / "trajectory.csv")
    np.testing.assert_allclose(csv["u_r"], result.column("u_r"), rtol=0, atol=1e-11)
    still = run_scenario(open_water_tank_test(run={"duration_s": 20.0}))
    assert not set(CURRENT_COLUMNS) & set(still.columns)


# --- the inputs of a [current] ------------------------------------------------------------------
class _Plant:
    def __init__(self) -> None:
        self.given = []

    def set_inputs(self, **kw) -> None:
        self.given.append(kw)


def test_the_part_gives_the_plant_each_samples_inputs():
    """A steady 0.3 m/s current north and still water side by side: the input block of sample
    k is b = (0.3, 0, 0), no rate, t_k = k h for the first; for the second six zeros
    (still water, as the plugin reads them) and t_k."""
    with_current = scenario_with(MANOEUVRE_PATH, current={"north_mps": 0.3})
    still = scenario_with(MANOEUVRE_PATH)
    assert WaterPart.build(fields(still, still), 0.1, _Plant()) is None
    plant = _Plant()
    part = WaterPart.build(fields(with_current, still), 0.1, plant)
    assert part.has(0) and not part.has(1)
    for k in (0, 1, 7):
        part.begin(k, 0.1 * k)
        block = plant.given[-1]["current"]
        assert block.shape == (2, 7)
        np.testing.assert_allclose(block[0], [0.3, 0.0, 0.0, 0.0, 0.0, 0.0, 0.1 * k], atol=1e-15)
        np.testing.assert_array_equal(block[1], [0.0] * 6 + [0.1 * k])
    # The current in the body frame: R^T c for a vehicle heading east.
    R = np.array([rotation_ned(0.0, 0.0, math.pi / 2)] * 2)
    np.testing.assert_allclose(
        part.velocity_in_body(7, np.array([1.0, 1.0]), R),
        [[0.0, -0.3, 0.0], [0.0, 0.0, 0.0]],
        atol=1e-15,
    )


# --- a varying current, one sample at a time ----------------------------------------------------
def documented_knots(current: dict, h: float, count: int) -> np.ndarray:
    """b_0 ... b_{count-1} (count, 3) of a `[current]` table with a variation, as
    docs/physics.md defines them, written out here: each deviation d[k+1] = a d[k] +
    sigma sqrt(1 - a^2) xi[k], a = exp(-h/tau), from 0; xi two standard normals a sample
    (speed, then direction) from numpy's default_rng of the variation's seed; b_k the given
    speed plus its deviation (held at 0) toward the given direction plus its own."""
    v = current["variation"]
    sigma = np.array([v["speed_std_mps"], math.radians(v["direction_std_deg"])])
    a = np.exp(-h / np.array([v["speed_tau_s"], v["direction_tau_s"]]))
    xi = np.random.default_rng(v["seed"]).standard_normal((count, 2))
    d = np.zeros((count, 2))
    for k in range(count - 1):
        d[k + 1] = a * d[k] + sigma * np.sqrt(1.0 - a * a) * xi[k]
    speed = np.maximum(current["speed_mps"] + d[:, 0], 0.0)
    chi = math.radians(current["direction_deg"]) + d[:, 1]
    down = np.full(count, current.get("down_mps", 0.0))
    return np.column_stack([speed * np.cos(chi), speed * np.sin(chi), down])


def test_a_varying_currents_inputs_are_its_definition_sample_by_sample():
    """The input block of sample k: b_k, (b_{k+1} - b_k) / h and t_k = k h, b from the
    Gauss-Markov recursion written out in the test with the same draws; not a steady
    current's (the variation moved b by centimetres a second)."""
    h = 0.1
    plant = _Plant()
    part = WaterPart.build(fields(scenario_with(MANOEUVRE_PATH, current=VARYING_CURRENT)), h, plant)
    b = documented_knots(VARYING_CURRENT, h, 42)
    for k in range(41):
        part.begin(k, k * h)
        block = plant.given[-1]["current"][0]
        np.testing.assert_allclose(block[:3], b[k], rtol=0, atol=1e-15)
        np.testing.assert_allclose(block[3:6], (b[k + 1] - b[k]) / h, rtol=0, atol=1e-13)
        assert block[6] == k * h
    assert np.abs(b[40] - b[0]).max() > 0.01


def test_the_water_track_truth_at_a_sample_is_that_samples_current():
    """In a run through a varying, sheared current with ideal instruments, the water-track
    reading a controller gets at sample k is the bottom-track one minus R_k^T f(z_k) b_k:
    the current of that sample (b from the recursion written out in the test), not of the
    sample before (which differs by more than 1e-4 m/s) nor still water."""
    current = {**VARYING_CURRENT, "profile": LINEAR}
    seen = []

    def controller(meas, cmd):
        seen.append(meas.values.copy())
        return np.full((1, 4), 3.0)

    result = run_scenario(short_tank_test(3.0, current=current), controller=controller)
    rows = len(seen)
    assert result.status == "ok" and rows == result.table.shape[0] == 31
    seen = np.array(seen)[:, :, 0]  # (rows, len(MEASURED))
    b = documented_knots(current, 0.1, rows)
    z = result.column("z")
    factor = 1.0 + LINEAR["shear_per_m"] * (z - LINEAR["z_ref_m"])
    R = rotations_ned(result.column("phi"), result.column("theta"), result.column("psi"))
    water = np.einsum("nji,nj->ni", R, factor[:, None] * b)  # R^T f(z) b, per sample
    ground = seen[:, [MEASURED.index(n) for n in ("u", "v", "w")]]
    through = seen[:, [MEASURED.index(n) for n in CURRENT_COLUMNS]]
    np.testing.assert_allclose(through, ground - water, rtol=0, atol=1e-12)
    assert np.abs(water[1:] - water[:-1]).max() > 1e-4  # the sample before would not do


def test_a_restarted_vehicles_water_starts_again_from_its_own_seed():
    """Two varying currents (seeds 3 and 4) on one part: vehicle 1 started again before
    sample 6 gets at sample 6 + j the block a fresh part gives at j (b_j and its rate; the
    time is the loop's), whatever the run seed it is given, while vehicle 0's blocks go on
    unchanged; every vehicle started again with the loop's clock back at 0 is a fresh part."""
    other = {**VARYING_CURRENT, "variation": {**VARYING_CURRENT["variation"], "seed": 4}}
    scenarios = [scenario_with(MANOEUVRE_PATH, current=c) for c in (VARYING_CURRENT, other)]

    def blocks(part, samples):
        for k in samples:
            part.begin(k, 0.1 * k)
        return np.array([g["current"] for g in part.plant.given[-len(samples) :]])

    fresh = blocks(WaterPart.build(fields(*scenarios), 0.1, _Plant()), range(20))
    part = WaterPart.build(fields(*scenarios), 0.1, _Plant())
    blocks(part, range(6))
    part.restart(np.array([1]), np.array([99]))
    after = blocks(part, range(6, 20))
    np.testing.assert_array_equal(after[:, 0], fresh[6:, 0])
    np.testing.assert_array_equal(after[:, 1, :6], fresh[:14, 1, :6])
    np.testing.assert_array_equal(after[:, 1, 6], fresh[6:, 1, 6])
    assert np.abs(after[:, 1, :3] - fresh[6:, 1, :3]).max() > 1e-3  # it did start again
    part.restart(np.arange(2), np.array([5, 6]))
    np.testing.assert_array_equal(blocks(part, range(20)), fresh)
