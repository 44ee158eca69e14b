"""MuJoCo against the independent scipy reference of eq. (1)-(3)."""

from __future__ import annotations

import numpy as np
import pytest

from sim.dynamics.kinematics import wrap_angle
from sim.dynamics.reference import simulate_reference
from sim.dynamics.vehicle import Vehicle
from sim.world.python_physics import AUVPhysics

from .conftest import VEHICLE_XML, run_open_loop, table1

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
