"""Currents (scenario `[current]`): the field, the force law in relative motion, every physics
path against the others, and what a run makes of it. Each comparison prints what it measured:

    python -m pytest tests/test_current.py -q -s | grep measured
"""

from __future__ import annotations

import copy
import math

import mujoco
import numpy as np
import pytest

from sim.cli import main
from sim.dynamics.current import (
    BaseProcess,
    CurrentField,
    CurrentHistory,
    Profile,
    Variation,
    sample_inputs,
    water,
)
from sim.dynamics.hydro import ForceLaw, Terms, Water, body_acceleration, generalized_force
from sim.dynamics.kinematics import rotation_ned, wrap_angle
from sim.dynamics.reference import simulate_reference
from sim.errors import InputError
from sim.outputs.files import read_trajectory, write_outputs
from sim.outputs.recording import read_recording, record_run
from sim.outputs.recording.write import current_arrow_metres_per_mps
from sim.run.parts.water import current_field, rotations_ned
from sim.run.result import COLUMN_UNITS, CURRENT_COLUMNS, STATE_COLUMNS
from sim.run.runner import run_batch, run_scenario
from sim.run.scenario import load_scenario, parse_scenario
from sim.run.setup import prepare, setup
from sim.tomlfile import read_toml
from sim.world import plugin
from sim.world.python_physics import AUVPhysics

from .conftest import SCENARIOS, VEHICLE_XML
from .test_plugin import Native

TANK_TEST = SCENARIOS / "tank_test.toml"
MANOEUVRE = SCENARIOS / "open_loop_manoeuvre.toml"
# A current that varies in time and with depth (not round numbers: every component counts).
VARYING = {
    "speed_mps": 0.3,
    "direction_deg": 120.0,
    "down_mps": 0.01,
    "variation": {
        "speed_std_mps": 0.05,
        "speed_tau_s": 20.0,
        "direction_std_deg": 15.0,
        "direction_tau_s": 30.0,
        "seed": 3,
    },
}
# The table's nodes lie inside the depths the manoeuvre below crosses (0.9 to 2.1 m).
TABLE = {"kind": "table", "depths_m": [0.0, 1.0, 2.0, 3.0], "factors": [1.2, 1.0, 0.6, 0.3]}
LINEAR = {"kind": "linear", "shear_per_m": -0.3, "z_ref_m": 1.5}


def scenario(path, *, current=None, **sections):
    data = copy.deepcopy(read_toml(path))
    if current is not None:
        data["current"] = copy.deepcopy(current)
    for section, values in sections.items():
        if isinstance(values, dict):
            data.setdefault(section, {}).update(values)
        else:
            data[section] = values
    return parse_scenario(data, path)


def open_water_tank_test(current=None, **sections):
    """The tank test (LQ servo, Table 1 start, heading step at 20 s) in open water, 60 s."""
    run = {"duration_s": 60.0, **sections.pop("run", {})}
    sections.setdefault("paper_checks", [])  # the basin's statements; some runs are shorter
    return scenario(TANK_TEST, current=current, tank={"kind": "open_water"}, run=run, **sections)


def states(result) -> np.ndarray:
    return np.column_stack([result.column(c) for c in STATE_COLUMNS])


def state_error(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    err = a - b
    err[:, 3:6] = wrap_angle(err[:, 3:6])
    return np.abs(err)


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


# --- the force law in relative motion ----------------------------------------------------------
def test_force_law_uses_the_relative_velocity_and_the_waters_acceleration(vehicle):
    """generalized_force with a current = the still-water law at nu_r, plus F_CC(nu) -
    F_CC(nu_r), plus M_A [v_c_dot; 0]; and F_CC(nu) - F_CC(nu_r) = M_RB [-omega x v_c; 0], the
    identity that makes a constant current Galilean."""
    law = ForceLaw.from_params(vehicle.params, terms=Terms(added_mass_coriolis=True))
    cc_only = law.with_terms(
        damping=False, restoring=False, thrust=False, added_mass_coriolis=False
    )
    rng = np.random.default_rng(5)
    worst = 0.0
    for _ in range(20):
        nu = np.concatenate([rng.normal([1.0, 0, 0], 0.3), rng.normal(0, 0.2, 3)])
        R = rotation_ned(*rng.normal(0, [0.3, 0.3, 2.0]))
        n = rng.uniform(-2.6, 5.2, 4)
        vc, ac = rng.normal(0, 0.3, 3), rng.normal(0, 0.05, 3)
        wet = Water(tuple(vc), tuple(ac))
        nu_r = nu - np.concatenate([vc, np.zeros(3)])
        got = generalized_force(law, nu, R, n, water=wet)
        cc = generalized_force(cc_only, nu, R, n) - generalized_force(cc_only, nu_r, R, n)
        want = generalized_force(law, nu_r, R, n) + cc + law.M_A[:, :3] @ ac
        worst = max(worst, float(np.abs(got - want).max() / np.abs(want).max()))
        identity = law.M_RB[:, :3] @ -np.cross(nu[3:], vc)
        np.testing.assert_allclose(cc, identity, rtol=1e-12, atol=1e-10)
    print(f"measured force law in a current against its parts: max rel {worst:.3g}")
    assert worst < 1e-13


def test_plugin_and_python_accelerations_equal_in_a_current(vehicle):
    """At random states, times, depths and current inputs (base velocity, rate, profile), the
    plugin's acceleration equals the Python path's, and both equal the pure law's."""
    rng = np.random.default_rng(3)
    worst = 0.0
    profiles = [
        Profile("linear", shear_per_m=-0.3, z_ref_m=1.0),
        Profile("table", depths_m=(0.0, 1.0, 2.5), factors=(1.3, 0.9, 0.2)),
        Profile(),
    ]
    for profile in profiles:
        py = AUVPhysics.from_files(VEHICLE_XML, vehicle, current=profile)
        nat = Native(plugin.build_model(VEHICLE_XML, vehicle.params, current=profile), vehicle)
        for _ in range(12):
            eta = np.concatenate([rng.normal(0, 2, 2), rng.uniform(-0.5, 3.0, 1)])
            eta = np.concatenate([eta, rng.normal(0, [0.3, 0.25, 1.5])])
            nu = np.concatenate([rng.normal([0.8, 0, 0], 0.3), rng.normal(0, 0.1, 3)])
            n = rng.uniform(-2.6, 5.2, 4)
            inputs = sample_inputs(rng.normal(0, 0.4, 3), rng.normal(0, 0.4, 3), 4.0, 0.1)
            t = 4.0 + rng.uniform(0, 0.1)
            py.set_current(inputs)
            nat.data.userdata[nat.userdata["current"]] = inputs
            for ph in (py, nat):
                ph.data.time = t
                ph.set_state(eta, nu, n=n)
            a, b = py.body_acceleration(), nat.body_acceleration()
            R = rotation_ned(*eta[3:])
            z_dot = float((R @ nu[:3])[2])
            wet = water(profile, inputs, t, float(eta[2]), z_dot, R, nu[3:])
            pure = body_acceleration(py.law, nu, R, py.propeller_speed(), water=wet)
            still = body_acceleration(py.law, nu, R, py.propeller_speed())
            assert np.abs(pure - still).max() > 1e-3  # the current matters here
            scale = np.abs(a).max()
            worst = max(worst, float(np.abs(b - a).max() / scale))
            worst = max(worst, float(np.abs(pure - a).max() / scale))
    print(f"measured plugin vs Python vs pure law in a current, 36 states: max rel {worst:.3g}")
    assert worst < 1e-9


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


def test_plugin_equals_python_through_the_runner_in_a_varying_current():
    """The closed-loop tank test in open water in a current that varies in time (Gauss-Markov
    speed and direction) and with depth (a table crossed at its nodes): the plugin and the
    Python path agree to 1e-10 in every column of every sample over 60 s."""
    current = {**VARYING, "profile": TABLE}
    fast = run_scenario(open_water_tank_test(current=current, run={"physics": "plugin"}))
    slow = run_scenario(open_water_tank_test(current=current, run={"physics": "python"}))
    assert fast.columns == slow.columns and fast.columns[-3:] == CURRENT_COLUMNS
    err = np.abs(fast.table - slow.table).max()
    print(f"measured plugin vs Python in a varying current, 60 s closed loop: max {err:.3g}")
    assert err < 1e-10
    depth = fast.column("z")
    assert depth.min() < 0.0 < depth.max()  # it dives through the table's node at 0 m
    assert np.ptp(fast.column("u") - fast.column("u_r")) > 0.05  # the current varied


@pytest.mark.parametrize(("profile", "bound"), [("linear", 1e-6), ("table", 5e-5)])
def test_plugin_agrees_with_the_reference_in_a_varying_current(vehicle, profile, bound):
    """The open-loop manoeuvre from 1.5 m deep in a current varying in time and with depth,
    against the scipy reference of the same field (the same knots, the same profile), 12
    states over 60 s. With the linear shear: 1e-6. A table's slope jumps at its nodes, so the
    added-mass force of the water's acceleration jumps where the vehicle crosses one, and
    RK4 is first order over that step: measured 2.0e-5 m (the reference itself changes by
    2e-8 with tighter tolerances); a linear shear has no such jump."""
    current = {**VARYING, "profile": {"linear": LINEAR, "table": TABLE}[profile]}
    sc = scenario(MANOEUVRE, current=current, initial={"z_m": 1.5})
    result = run_scenario(sc)
    prep = prepare(sc)
    history = CurrentHistory.of(current_field(sc), sc.run.control_dt_s, sc.run.samples)
    schedule = [(s.t_s, s.n_rps) for s in sc.open_loop.steps]
    ref = simulate_reference(
        prep.physics.law, prep.eta0, prep.nu0, schedule, result.column("t"), current=history
    )
    err = state_error(states(result), np.hstack([ref.eta, ref.nu]))
    print(f"measured plugin vs reference in a varying current [{profile}]: max {err.max():.3g}")
    assert err.max() < bound, err.max(axis=0)
    depth = result.column("z")
    assert depth.min() < 1.0 and depth.max() > 2.0  # the table's nodes are crossed
    # The current mattered: the same run in still water ends metres away.
    still = run_scenario(scenario(MANOEUVRE, initial={"z_m": 1.5}))
    assert np.hypot(*(states(still)[-1, :2] - states(result)[-1, :2])) > 5.0


def test_a_batch_in_currents_equals_its_single_runs_bit_for_bit():
    """Three vehicles (two varying currents with their own seeds, one in still water) as one
    batch equal their runs alone: each vehicle's variation depends on its own seed only."""
    short = {"run": {"duration_s": 20.0}}
    seeds = [{**VARYING, "variation": {**VARYING["variation"], "seed": s}} for s in (1, 2)]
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


@pytest.mark.parametrize("reference", ["water", "ground"])
def test_the_speed_loop_holds_the_speed_it_is_given(reference):
    """A 0.2 m/s head current, 1 m/s commanded: with "water" the vehicle holds 1 m/s through
    the water (0.8 over the ground); with "ground" 1 m/s over the ground (1.2 through the
    water), though eq. (10)'s inversion then uses the wrong speed."""
    sc = open_water_tank_test(
        current={"speed_mps": 0.2, "direction_deg": 240.0},  # against the 60 deg heading
        controller={"speed_reference": reference},
        commands=[{"t_s": 0.0, "speed_mps": 1.0, "depth_m": 1.0, "heading_deg": 60.0}],
        initial={"preset": "table1", "u_mps": 0.8, "z_m": 1.0},
    )
    result = run_scenario(sc)
    last = result.column("t") >= 50.0
    through, over = result.column("u_r")[last].mean(), result.column("u")[last].mean()
    print(f"measured speed loop [{reference}]: {through:.4f} m/s through, {over:.4f} over ground")
    held, other = (through, over) if reference == "water" else (over, through)
    assert held == pytest.approx(1.0, abs=0.005)
    assert other == pytest.approx(1.0 + (-0.2 if reference == "water" else 0.2), abs=0.01)


def test_the_recording_shows_the_current_as_an_arrow(tmp_path):
    """/world/current follows the vehicle (above it); its arrow is static for a current the
    same everywhere and always, one per sample for a varying one, one hull length per m/s."""
    steady = run_scenario(
        scenario(
            MANOEUVRE, current={"speed_mps": 0.3, "direction_deg": 90.0}, run={"duration_s": 5.0}
        )
    )
    record_run(steady, tmp_path / "steady.rrd")
    rec = read_recording(tmp_path / "steady.rrd")
    scale = current_arrow_metres_per_mps(steady.geometry)
    [[vector]] = rec["/world/current"].static["Arrows3D:vectors"]
    np.testing.assert_allclose(vector, [0.0, 0.3 * scale, 0.0], atol=1e-12)
    assert "Arrows3D:vectors" not in rec["/world/current"].columns
    pos = np.array(rec["/world/current"].rows("Transform3D:translation"))[:, 0]
    np.testing.assert_allclose(pos[:, :2], states(steady)[:, :2], atol=1e-6)
    assert np.all(pos[:, 2] < states(steady)[:, 2])  # above the vehicle (NED: up is -z)
    assert "/series/speed/u_r" in rec.entities

    varying = run_scenario(scenario(MANOEUVRE, current=VARYING, run={"duration_s": 5.0}))
    record_run(varying, tmp_path / "varying.rrd")
    entity = read_recording(tmp_path / "varying.rrd")["/world/current"]
    assert "Arrows3D:vectors" not in entity.static
    vectors = np.array([r[0] for r in entity.rows("Arrows3D:vectors") if r is not None])
    assert vectors.shape == (varying.table.shape[0], 3)
    R = rotations_ned(varying.column("phi"), varying.column("theta"), varying.column("psi"))
    rel = np.column_stack([varying.column(k) for k in ("u", "v", "w")]) - np.column_stack(
        [varying.column(k) for k in CURRENT_COLUMNS]
    )
    np.testing.assert_allclose(vectors, np.einsum("nij,nj->ni", R, rel) * scale, atol=1e-6)
    assert np.ptp(vectors[:, 1]) > 1e-3  # it varies


def test_the_cross_current_the_tutorial_describes():
    """docs/tutorial.md, "Currents": scenarios/cross_current.toml holds 90 deg and 1 m/s
    through the water; over the ground it makes 1.044 m/s on a course of 73.3 deg and ends
    18.0 m north of the line it points along."""
    result = run_scenario(load_scenario(SCENARIOS / "cross_current.toml"))
    assert result.status == "ok"
    np.testing.assert_allclose(np.degrees(result.column("psi")), 90.0, atol=1e-3)
    np.testing.assert_allclose(result.column("u_r"), 1.0, atol=1e-3)
    x, y, t = result.column("x"), result.column("y"), result.column("t")
    course = math.degrees(math.atan2(y[-1] - y[0], x[-1] - x[0]))
    speed = math.hypot(x[-1] - x[0], y[-1] - y[0]) / (t[-1] - t[0])
    print(f"measured cross current: course {course:.2f} deg, {speed:.4f} m/s, {x[-1]:.2f} m N")
    assert round(course, 1) == 73.3 and round(speed, 3) == 1.044 and round(x[-1], 1) == 18.0


# --- bad input ----------------------------------------------------------------------------------
@pytest.mark.parametrize(
    ("current", "key"),
    [
        ({"speed_mps": -0.1, "direction_deg": 0.0}, "current.speed_mps"),
        ({"speed_mps": 0.1}, "current.direction_deg"),
        ({"speed_mps": 0.1, "direction_deg": 0.0, "north_mps": 0.1}, "current.north_mps"),
        ({}, "current"),
        ({"north_mps": 0.1, "profile": {"kind": "log"}}, "current.profile.kind"),
        (
            {"north_mps": 0.1, "profile": {"kind": "linear", "z_ref_m": 0.0}},
            "current.profile.shear_per_m",
        ),
        (
            {"north_mps": 0.1, "profile": {"kind": "uniform", "factors": [1.0]}},
            "current.profile.factors",
        ),
        (
            {
                "north_mps": 0.1,
                "profile": {"kind": "table", "depths_m": [0.0, 2.0, 1.0], "factors": [1, 1, 1.0]},
            },
            "current.profile.depths_m[2]",
        ),
        (
            {
                "north_mps": 0.1,
                "profile": {"kind": "table", "depths_m": [0.0, 2.0], "factors": [1.0]},
            },
            "current.profile.factors",
        ),
        (
            {"north_mps": 0.1, "variation": {"speed_std_mps": 0.1, "speed_tau_s": 0.0}},
            "current.variation.speed_tau_s",
        ),
        (
            {"north_mps": 0.1, "variation": {"direction_std_deg": 5.0}},
            "current.variation.direction_tau_s",
        ),
        ({"north_mps": 0.1, "variation": {"seed": -1}}, "current.variation.seed"),
        ({"north_mps": "fast"}, "current.north_mps"),
        ({"north_mps": 0.1, "swirl": 1.0}, "current.swirl"),
    ],
    ids=[
        "negative-speed",
        "speed-without-direction",
        "both-forms",
        "empty",
        "unknown-profile",
        "linear-without-shear",
        "key-of-another-kind",
        "depths-not-increasing",
        "factors-short",
        "zero-time-constant",
        "std-without-time-constant",
        "negative-seed",
        "string",
        "unknown-key",
    ],
)
def test_bad_current_input_names_the_key(current, key):
    with pytest.raises(InputError) as info:
        scenario(MANOEUVRE, current=current)
    assert info.value.key == key, str(info.value)


def test_bad_current_input_exits_2(tmp_path, capsys):
    text = (
        MANOEUVRE.read_text(encoding="utf-8")
        + "\n[current]\nspeed_mps = -1.0\ndirection_deg = 0.0\n"
    )
    path = tmp_path / "bad.toml"
    path.write_text(text, encoding="utf-8")
    assert main(["run", str(path), "--out", str(tmp_path / "out")]) == 2
    err = capsys.readouterr().err.strip()
    assert "current.speed_mps" in err and len(err.splitlines()) == 1
    with pytest.raises(InputError, match=r"controller\.speed_reference"):
        scenario(TANK_TEST, controller={"speed_reference": "air"})


def test_the_plugin_rejects_a_bad_profile_at_load(vehicle):
    def spec_with(profile: Profile) -> mujoco.MjSpec:
        spec = mujoco.MjSpec.from_file(str(VEHICLE_XML))
        plugin.add_hydrodynamics(spec, vehicle.params, current=profile)
        return spec

    table = Profile("table", depths_m=(0.0, 1.0, 2.0), factors=(1.0, 0.5, 0.2))
    model = spec_with(table).compile()
    assert list(model.numeric("auvsim.current.factors").data) == [1.0, 0.5, 0.2]
    assert model.numeric("auvsim.current.profile").data[0] == 2.0
    bad = spec_with(table)
    bad.numeric("auvsim.current.depths_m").data = [0.0, 2.0, 1.0]
    with pytest.raises(ValueError, match=r"'auvsim.current.depths_m' must increase"):
        bad.compile()
    short = spec_with(table)
    short.numeric("auvsim.current.factors").data = [1.0, 0.5]
    with pytest.raises(ValueError, match=r"'auvsim.current.factors' has size 2, expected 3"):
        short.compile()
    kind = spec_with(table)
    kind.numeric("auvsim.current.profile").data = [3.0]
    with pytest.raises(ValueError, match=r"'auvsim.current.profile' must be 0 \(uniform\)"):
        kind.compile()
