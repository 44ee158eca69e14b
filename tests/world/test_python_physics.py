"""Added mass is exact in MuJoCo: the hull's acceleration satisfies eq. (1) at every stage."""

from __future__ import annotations

import numpy as np
import pytest

from sim.dynamics.hydro import Terms
from sim.world.python_physics import AUVPhysics

from .conftest import VEHICLE_XML
from .test_hydro import paper_thrust

NONE = Terms(coriolis=False, damping=False, restoring=False, thrust=False)
AXES = ["X", "Y", "Z", "K", "M", "N"]


@pytest.fixture
def bare(vehicle) -> AUVPhysics:
    return AUVPhysics.from_files(VEHICLE_XML, vehicle, terms=NONE)


@pytest.mark.parametrize("axis", range(6), ids=AXES)
def test_constant_body_wrench_gives_M_inverse_F(bare, axis):
    F = np.zeros(6)
    F[axis] = 250.0 if axis < 3 else 80.0
    bare.external_wrench = F
    # From rest, at an arbitrary attitude: the body-frame answer must not depend on it.
    bare.set_state(np.array([3.0, -2.0, 1.5, 0.3, -0.2, 1.1]), np.zeros(6))
    expected = np.linalg.solve(bare.law.M, F)
    measured = bare.body_acceleration()
    assert np.linalg.norm(measured - expected) <= 1e-9 * np.linalg.norm(expected)
    # Couplings through the off-diagonal added mass (Z_qdot, M_wdot, Y_rdot, N_vdot, K_vdot):
    # every non-zero entry of the column of M^-1 appears, each to 1e-9.
    nz = np.abs(expected) > 1e-12 * np.abs(expected).max()
    # Sway/yaw force reaches v, p and r; heave/pitch reach w and q; surge and roll stay alone.
    assert nz.sum() == {0: 1, 1: 3, 2: 2, 3: 1, 4: 2, 5: 3}[axis]
    np.testing.assert_allclose(measured[nz], expected[nz], rtol=1e-9)
    assert np.abs(measured[~nz]).max(initial=0.0) < 1e-12 * np.abs(expected).max()


def test_couplings_are_present(bare):
    # The paper's M couples heave with pitch and sway with roll and yaw.
    Minv = np.linalg.inv(bare.law.M)
    assert abs(Minv[4, 2]) > 1e-5 and abs(Minv[2, 4]) > 1e-5  # Z_qdot, M_wdot
    assert abs(Minv[5, 1]) > 1e-5 and abs(Minv[1, 5]) > 1e-5  # N_vdot, Y_rdot
    assert abs(Minv[3, 1]) > 1e-5  # K_vdot


@pytest.mark.parametrize("axis", range(6), ids=AXES)
def test_every_rk4_stage_sees_the_exact_acceleration(bare, axis):
    """With no velocity-dependent terms, nu(t) = M^-1 F t exactly; RK4 reproduces a linear
    solution exactly only if every stage gets the exact acceleration."""
    F = np.zeros(6)
    F[axis] = 250.0 if axis < 3 else 20.0
    bare.external_wrench = F
    bare.set_state(np.array([0.0, 0.0, 1.0, 0.0, 0.0, 0.4]), np.zeros(6))
    bare.step(100)
    expected = np.linalg.solve(bare.law.M, F) * 1.0
    np.testing.assert_allclose(bare.nu(), expected, rtol=1e-9, atol=1e-12)


def test_thrust_reaches_the_hull_exactly(vehicle):
    """Only thrust on, at u = 1.2 m/s: MuJoCo's acceleration is M^-1 of eq. (10) as printed."""
    ph = AUVPhysics.from_files(
        VEHICLE_XML, vehicle, terms=Terms(coriolis=False, damping=False, restoring=False)
    )
    n = np.array([5.2, 3.1, -1.0, 4.4])
    ph.set_state(np.array([0, 0, 1.0, 0.1, -0.1, 0.5]), np.array([1.2, 0, 0, 0, 0, 0]), n=n)
    _, F = paper_thrust(vehicle, 1.2, n)
    np.testing.assert_allclose(ph.body_acceleration(), np.linalg.solve(ph.law.M, F), rtol=1e-9)
