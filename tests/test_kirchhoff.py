"""Ideal fluid: with C_A on and no damping, restoring or thrust, the kinetic energy
1/2 nu^T M nu is conserved (the Kirchhoff equations are conservative)."""

from __future__ import annotations

import numpy as np
import pytest

from sim.dynamics.hydro import Terms
from sim.dynamics.vehicle import Vehicle
from sim.world.python_physics import AUVPhysics

from .conftest import VEHICLE_XML

IDEAL = Terms(coriolis=True, damping=False, restoring=False, thrust=False, added_mass_coriolis=True)


def symmetric_vehicle(vehicle) -> Vehicle:
    """DUSAUV with a symmetric M_A that keeps off-diagonal couplings, an off-centre CG and a
    product of inertia, so that every term of C_RB and C_A is exercised."""
    p = vehicle.params.replace(
        "added_mass",
        Y_rdot=0.0052,
        N_vdot=0.0052,
        Z_qdot=-0.0055,
        M_wdot=-0.0055,
        K_vdot=0.0015,
        Y_pdot=0.0015,
        K_rdot=0.0004,
        N_pdot=0.0004,
    ).replace("rigid_body", x_G=0.01, y_G=0.003, z_G=0.02, I_xz=1.5)
    return Vehicle(p, vehicle.provenance, vehicle.path)


@pytest.mark.parametrize("seed", [0, 1, 2])
def test_energy_is_conserved_in_an_ideal_fluid(vehicle, seed):
    v = symmetric_vehicle(vehicle)
    ph = AUVPhysics.from_files(VEHICLE_XML, v, terms=IDEAL)
    M = ph.law.M
    np.testing.assert_allclose(M, M.T, atol=1e-12)
    rng = np.random.default_rng(seed)
    nu0 = np.concatenate([rng.normal(0, 0.7, 3), rng.normal(0, 0.25, 3)])
    ph.set_state(np.array([0, 0, 1.0, 0, 0, 0]), nu0)

    def energy() -> float:
        nu = ph.nu()
        return 0.5 * nu @ M @ nu

    E0 = energy()
    worst = 0.0
    for _ in range(60):
        ph.step(100)  # 60 s at dt = 0.01
        worst = max(worst, abs(energy() - E0) / E0)
    assert worst < 1e-8
    # The motion is not trivial: the velocity direction changed substantially.
    assert np.linalg.norm(ph.nu() - nu0) > 0.1 * np.linalg.norm(nu0)
