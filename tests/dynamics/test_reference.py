"""MuJoCo against the independent scipy reference of eq. (1)-(3) (sim/dynamics/reference.py),
in still water and in a current that varies in time and with depth. The current's comparison
prints what it measured:

    python -m pytest tests/dynamics/test_reference.py -q -s | grep measured
"""

from __future__ import annotations

import numpy as np
import pytest

from sim.dynamics.current import (
    CurrentHistory,
)
from sim.dynamics.kinematics import wrap_angle
from sim.dynamics.reference import simulate_reference
from sim.dynamics.vehicle import Vehicle
from sim.run.result import STATE_COLUMNS
from sim.run.runner import run_scenario
from sim.run.setup import current_field, prepare
from sim.world.python_physics import AUVPhysics
from tests.conftest import (
    SCENARIOS,
    VARYING_CURRENT,
    VEHICLE_XML,
    run_open_loop,
    scenario_with,
    table1,
)

MANOEUVRE = SCENARIOS / "open_loop_manoeuvre.toml"


# The table's nodes lie inside the depths the manoeuvre below crosses (0.9 to 2.1 m).
TABLE = {"kind": "table", "depths_m": [0.0, 1.0, 2.0, 3.0], "factors": [1.2, 1.0, 0.6, 0.3]}


LINEAR = {"kind": "linear", "shear_per_m": -0.3, "z_ref_m": 1.5}


def states(result) -> np.ndarray:
    return np.column_stack([result.column(c) for c in STATE_COLUMNS])


def state_error(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    err = a - b
    err[:, 3:6] = wrap_angle(err[:, 3:6])
    return np.abs(err)


@pytest.mark.parametrize(("profile", "bound"), [("linear", 1e-6), ("table", 5e-5)])
def test_plugin_agrees_with_the_reference_in_a_varying_current(vehicle, profile, bound):
    """The open-loop manoeuvre from 1.5 m deep in a current varying in time and with depth,
    against the scipy reference of the same field (the same knots, the same profile), 12
    states over 60 s. With the linear shear: 1e-6. A table's slope jumps at its nodes, so the
    added-mass force of the water's acceleration jumps where the vehicle crosses one, and
    RK4 is first order over that step: measured 2.0e-5 m (the reference itself changes by
    2e-8 with tighter tolerances); a linear shear has no such jump."""
    current = {**VARYING_CURRENT, "profile": {"linear": LINEAR, "table": TABLE}[profile]}
    sc = scenario_with(MANOEUVRE, current=current, initial={"z_m": 1.5})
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
    still = run_scenario(scenario_with(MANOEUVRE, initial={"z_m": 1.5}))
    assert np.hypot(*(states(still)[-1, :2] - states(result)[-1, :2])) > 5.0


# Common mode, yaw differential, pitch differential, reversed port thrusters, common mode.
SCHEDULE = [
    (0.0, [5.2, 5.2, 5.2, 5.2]),
    (10.0, [5.2, 3.0, 5.2, 3.0]),
    (20.0, [5.2, 5.2, 2.0, 2.0]),
    (30.0, [-2.6, 5.2, -2.6, 5.2]),
    (40.0, [4.0, 4.0, 4.0, 4.0]),
]


def compare(physics: AUVPhysics, duration_s: float = 60.0):
    eta0, nu0 = table1(physics.vehicle)
    physics.set_state(eta0, nu0, n=np.array(SCHEDULE[0][1]))
    physics.data.time = 0.0
    t, mj = run_open_loop(physics, SCHEDULE, duration_s)
    ref = simulate_reference(physics.law, eta0, nu0, SCHEDULE, t)
    err = mj - np.hstack([ref.eta, ref.nu])
    err[:, 3:6] = wrap_angle(err[:, 3:6])
    return mj, ref, err


def test_mujoco_agrees_with_the_reference_for_60_s(physics):
    mj, ref, err = compare(physics)
    # Every one of the 12 states, at every 0.1 s sample, to 1e-6 (m, rad, m/s, rad/s).
    assert np.abs(err).max() < 1e-6, np.abs(err).max(axis=0)
    # The run is not trivial: it turned, pitched, reversed and travelled tens of metres.
    assert np.ptp(mj[:, 5]) > 0.5 and np.ptp(mj[:, 4]) > 0.05
    assert np.linalg.norm(mj[-1, :2]) > 50.0
    assert mj[:, 6].min() < 0.1 < 1.5 < mj[:, 6].max()
    # The reference stays a cheap, non-stiff integration (a regression here means stiffness).
    assert ref.nfev < 20000


def test_agreement_with_rotor_lag(vehicle):
    params = vehicle.params.replace("thrust", rotor_tau=0.3)
    ph = AUVPhysics.from_files(VEHICLE_XML, Vehicle(params, vehicle.provenance, vehicle.path))
    assert ph.model.na == 4
    _mj, ref, err = compare(ph, duration_s=40.0)
    assert np.abs(err).max() < 1e-6
    # The lag is real: right after the 10 s step the propellers are still between commands.
    k = round(10.2 / 0.1)
    assert 3.0 < ref.n[k, 1] < 5.2


def test_reference_integrator_is_converged(physics):
    """The reference itself: tightening its tolerances changes it by far less than the 1e-6
    agreement asked of MuJoCo."""
    eta0, nu0 = table1(physics.vehicle)
    t = np.arange(0, 201) * 0.1
    a = simulate_reference(physics.law, eta0, nu0, SCHEDULE, t)
    b = simulate_reference(physics.law, eta0, nu0, SCHEDULE, t, rtol=1e-12, atol=1e-13)
    assert np.abs(np.hstack([a.eta - b.eta, a.nu - b.nu])).max() < 1e-8


@pytest.mark.parametrize("dt", [0.02, 0.01])
def test_error_shrinks_with_the_step(vehicle, dt):
    """RK4 with exact stage forces converges fast: halving dt cuts the error several-fold."""
    ph = AUVPhysics.from_files(VEHICLE_XML, vehicle)
    ph.model.opt.timestep = dt
    _, _, err = compare(ph, duration_s=20.0)
    bound = {0.02: 2e-6, 0.01: 2e-7}[dt]
    assert np.abs(err).max() < bound
