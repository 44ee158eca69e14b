"""The REMUS 100 (models/remus100) through the run loop, held to Fossen's PythonVehicleSimulator
(PVS) on its two manoeuvres (issue 27, "Held to PVS"; docs/vehicles.md, "The bound"):

- scenarios/remus100_steps.toml (PVS's `stepInput`, open loop) against PVS's runs at 0.001 s
  and 0.0005 s (tests/fixtures/pvs/remus100_steps.npz);
- scenarios/remus100_autopilot.toml (main.py's case 9) against PVS's
  (tests/fixtures/pvs/remus100_autopilot.npz), the autopilot at two sample times;
- the ALOS survey's errors, and the bad fin and propeller data a vehicle file refuses.

The bound. Every part of PVS's scheme is first order, so its error at step h is e(h) ~ c h and
`max_diff` = max_t |PVS(0.001) - PVS(0.0005)| ~ c 0.0005 estimates, per state, PVS's error at
0.0005 s; R = 2 PVS(0.0005) - PVS(0.001) cancels the first-order term (Richardson), leaving
O(h^2). The open loop has no sampled part here (MuJoCo's RK4 at 0.02 s, the servos' exact
response, the steps at their times), so our run is within its own error, far below max_diff,
of the h -> 0 solution: it must be within 1.25 max_diff of PVS(0.0005) and within 0.05
max_diff of R. The autopilot is a sampled controller whose sample time h_c is part of the
closed loop in both simulators (forward-Euler integrators and reference model, a held
command): our run at h_c carries its first-order error c_c h_c. The same Richardson step over
h_c (runs at h_c and h_c / 2) cancels it, and the two extrapolations must agree within
max_diff, the size of the first-order error both removed. (A single run at PVS's own step,
dt = control_dt = 0.0005 s, is within 1.7 max_diff of PVS(0.0005): docs/vehicles.md; 400 000
samples are too many for CI.)
"""

from __future__ import annotations

import numpy as np
import pytest

from sim.api import run_scenario
from sim.dynamics.fossen_data import load_fossen_vehicle
from sim.errors import InputError
from sim.paths import REPO_ROOT
from sim.run.control import controller_spec
from sim.run.scenario import load_scenario, with_overrides

SCENARIOS = REPO_ROOT / "scenarios"
FIXTURES = REPO_ROOT / "tests" / "fixtures" / "pvs"
STATE = ("x", "y", "z", "phi", "theta", "psi", "u", "v", "w", "p", "q", "r")
ACTUATORS = ("delta_rudder", "delta_stern_planes", "n_propeller")
RPM_PER_RPS = 60.0
PSI = STATE.index("psi")


def _pvs(name: str) -> dict[str, np.ndarray]:
    with np.load(FIXTURES / f"remus100_{name}.npz") as f:
        return {k: f[k] for k in f.files}


def _table(result, grid: np.ndarray) -> np.ndarray:
    """Our run on PVS's 0.1 s grid, in PVS's 15 states (the propeller in rpm)."""
    t = result.column("t")
    idx = np.searchsorted(t, grid - 1e-9)
    assert np.allclose(t[idx], grid, atol=1e-9)
    cols = [result.column(c)[idx] for c in (*STATE, *ACTUATORS)]
    out = np.column_stack(cols)
    out[:, -1] *= RPM_PER_RPS
    return out


def _pvs_table(f: dict[str, np.ndarray], k: int) -> np.ndarray:
    return np.hstack([f["eta"][k], f["nu"][k], f["actuator_position"][k]])


def _diff(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """max over the grid of |a - b| per state, the heading's difference wrapped (PVS does not
    wrap psi)."""
    d = np.abs(a - b)
    d[:, PSI] = np.abs(np.remainder(a[:, PSI] - b[:, PSI] + np.pi, 2 * np.pi) - np.pi)
    return d.max(axis=0)


def _run(name: str, **overrides):
    sc = load_scenario(SCENARIOS / f"{name}.toml")
    return run_scenario(with_overrides(sc, overrides) if overrides else sc)


@pytest.fixture(scope="module")
def steps():
    return _run("remus100_steps")


def test_step_inputs_agree_with_pvs_within_its_own_convergence(steps):
    f = _pvs("steps")
    assert steps.status == "ok"
    ours = _table(steps, f["time"])
    fine = _pvs_table(f, 1)
    richardson = 2.0 * fine - _pvs_table(f, 0)
    md = f["max_diff"]
    ratio = _diff(ours, fine) / md
    assert ratio.max() < 1.25, dict(zip(f["state_names"], ratio.round(3), strict=True))
    # the h -> 0 limit: far closer than PVS's own error at its finest step
    ratio_r = _diff(ours, richardson) / md
    assert ratio_r.max() < 0.05, dict(zip(f["state_names"], ratio_r.round(4), strict=True))
    # not trivially close: the manoeuvre moves
    assert np.ptp(ours[:, 1]) > 50.0 and np.ptp(ours[:, 2]) > 10.0


def test_step_inputs_statement(steps):
    (check,) = [c for c in steps.paper_checks if c["id"] == "cruise_speed"]
    assert check["pass"]
    # the mean speed over the last 50 s: 2.53 m/s (PVS's header says 2.5 m/s at 1525 rpm)
    assert 2.5 < check["measured"] < 2.56


def test_autopilot_agrees_with_pvs_once_both_are_converged_in_their_sample_time():
    f = _pvs("autopilot")
    h = 0.02
    coarse = _run("remus100_autopilot")
    fine = _run("remus100_autopilot", run={"dt_s": h / 2, "control_dt_s": h / 2})
    assert coarse.status == fine.status == "ok"
    a, b = _table(coarse, f["time"]), _table(fine, f["time"])
    ours = 2.0 * b - a
    theirs = 2.0 * _pvs_table(f, 1) - _pvs_table(f, 0)
    md = f["max_diff"]
    ratio = _diff(ours, theirs) / md
    assert ratio.max() < 1.0, dict(zip(f["state_names"], ratio.round(3), strict=True))
    # each run alone carries the autopilot's first-order error: halving h_c halves it
    halved = _diff(b, _pvs_table(f, 1)) / _diff(a, _pvs_table(f, 1))
    assert np.all(halved[[0, 1, 2, 5]] < 0.6)
    # its statements hold (case 9 reaches 30 m and 50 deg)
    assert all(c["pass"] for c in coarse.paper_checks)


def test_alos_survey_reaches_every_waypoint_with_its_errors_reported():
    result = _run("remus100_alos")
    assert result.status == "ok"
    g = result.guidance
    assert g is not None and g.finished
    assert g.as_dict() == g.as_json() and g.as_dict()["finished"] is True
    assert all(w.reached_s is not None for w in g.waypoints)
    # the survey's errors as summary.json reports them (measured: docs/vehicles.md)
    assert g.cross_track_rms_m < 8.0
    assert g.vertical_track_rms_m < 4.0
    for column in ("y_e", "z_e", "beta_hat", "alpha_hat"):
        assert np.isfinite(result.column(column)[-1])
    # the current turned and strengthened: the crab estimate moved
    beta = result.column("beta_hat")
    assert np.ptp(beta) > np.radians(5.0)


@pytest.mark.parametrize(
    ("edit", "key"),
    [
        (("area = { value = 0.0133", "area = { value = -0.0133"), "fins[0].area"),
        (
            ("angle_limit = { value = 0.2617993877991494", "angle_limit = { value = 1.7"),
            "fins[0].angle_limit",
        ),
        (("lift_slope = { value = 0.5", "lift_slope = { value = nan"), "fins[0].lift_slope"),
        (("diameter = { value = 0.14", "diameter = { value = 0.0"), "propellers[0].diameter"),
        (
            ("axis = { value = [0.0, 0.0, -1.0]", "axis = { value = [0.0, 0.5, -1.0]"),
            "fins[0].axis",
        ),
        (("wake_fraction = { value = 0.056", "wake_fraction = { value = 1.5"), None),
    ],
)
def test_bad_fin_and_propeller_data_names_the_key(tmp_path, edit, key):
    folder = REPO_ROOT / "models" / "remus100"
    text = (folder / "vehicle.toml").read_text()
    old, new = edit
    assert old in text
    (tmp_path / "vehicle.toml").write_text(text.replace(old, new, 1))
    (tmp_path / "remus100.xml").write_text((folder / "remus100.xml").read_text())
    with pytest.raises(InputError) as err:
        load_fossen_vehicle(tmp_path)
    expected = key or "propellers[0].wake_fraction"
    assert err.value.key == expected
    assert "\n" not in str(err.value)


def test_a_users_controller_is_told_each_actuators_range_and_unit():
    """controllers/protocol.py::ControllerSpec for a vehicle with fins and a propeller: each
    column's range and unit, in the model's order."""
    sc = load_scenario(SCENARIOS / "remus100_autopilot.toml")
    vehicle = load_fossen_vehicle(REPO_ROOT / "models" / "remus100")
    spec = controller_spec([sc, sc], [vehicle, vehicle])
    assert spec.thrusters == ("rudder", "stern_planes", "propeller")
    assert spec.actuator_units == ("rad", "rad", "rev/s")
    assert spec.actuator_limits.shape == (2, 3, 2)
    np.testing.assert_array_equal(spec.actuator_limits[1], vehicle.actuator_limits)
    assert spec.actuator_limits[0, 2, 1] == pytest.approx(1525.0 / 60.0)


def test_a_stuck_rudder_holds_its_angle_and_the_heading_runs_past_its_command():
    """A fault on a fin acts on its angle (docs/scenarios.md, "On a vehicle with fins"):
    the rudder stuck at 0.1 rad from 20 s holds there through its servo, and the heading runs
    on past the commanded 50 deg, which the autopilot alone approaches from below."""
    base = with_overrides(
        load_scenario(SCENARIOS / "remus100_autopilot.toml"), {"run": {"duration_s": 40.0}}
    )
    stuck = with_overrides(
        base, {"faults": [{"thruster": 1, "kind": "stuck", "t_s": 20.0, "n_rps": 0.1}]}
    )
    nominal, faulty = run_scenario(base), run_scenario(stuck)
    t = faulty.column("t")
    rudder = faulty.column("delta_rudder")
    # The servo's time constant (models/remus100) brings it there within a second.
    assert np.allclose(rudder[t >= 21.5], 0.1, atol=1e-6)
    assert np.array_equal(nominal.column("delta_rudder")[t < 20.0], rudder[t < 20.0])
    # At 40 s the autopilot's own turn, behind its reference model, is at 38 deg of 50; the
    # stuck rudder has taken the vehicle past 90.
    assert 30.0 < np.degrees(nominal.column("psi")[-1]) < 50.0
    assert np.degrees(faulty.column("psi")[-1]) > 90.0
