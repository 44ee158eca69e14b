"""`AUVPhysics` (sim/world/python_physics.py): the force law injected exactly. Added mass is
exact (the hull's acceleration satisfies eq. (1) at every RK4 stage), an ideal fluid conserves
the kinetic energy 1/2 nu^T M nu (the Kirchhoff equations are conservative), a thrust factor
scales one thruster's loads, and the keyframes are equilibria."""

from __future__ import annotations

import numpy as np
import pytest

from sim.dynamics.hydro import Terms, thrust_wrench
from sim.dynamics.vehicle import Vehicle
from sim.errors import SimulationError
from sim.world.python_physics import AUVPhysics
from tests.conftest import VEHICLE_XML
from tests.dynamics.test_hydro import paper_thrust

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


def test_degraded_thrust_factor_scales_the_injected_loads(vehicle):
    """AUVPhysics.thrust_factor multiplies one thruster's eq. (10) loads in the injection."""
    ph = AUVPhysics.from_files(VEHICLE_XML, vehicle)
    ph.set_state(np.array([0, 0, 1.0, 0, 0, 0]), np.array([1.0, 0, 0, 0, 0, 0]), n=np.full(4, 4.0))
    a_full = ph.body_acceleration()
    ph.thrust_factor = np.array([1.0, 1.0, 0.25, 1.0])
    ph.forward()
    a_deg = ph.body_acceleration()
    law = ph.law
    only3 = np.array([0.0, 0.0, 1.0, 0.0])
    w3 = thrust_wrench(law, 1.0, np.full(4, 4.0), scale=only3)
    # The change in M nu_dot is -0.75 of thruster 3's wrench, to the injection's accuracy.
    np.testing.assert_allclose(law.M @ (a_deg - a_full), -0.75 * w3, atol=1e-6 * np.abs(w3).max())
    assert abs(w3[0]) > 100.0


@pytest.mark.parametrize("key", ["neutral", "cruise"])
def test_keyframes_are_equilibria(physics, key):
    physics.reset(key)
    assert np.abs(physics.body_acceleration()).max() < 1e-12


# --- the state and the step ---------------------------------------------------------------
def test_the_state_set_is_the_state_read(physics):
    eta = np.array([1.0, -2.0, 1.5, 0.2, -0.1, 2.5])
    nu = np.array([1.2, -0.1, 0.05, 0.02, -0.03, 0.04])
    physics.set_state(eta, nu, n=np.array([1.0, 2.0, 3.0, 4.0]))
    np.testing.assert_allclose(physics.state(), np.concatenate([eta, nu]), atol=1e-12)
    assert physics.depth() == pytest.approx(1.5, abs=1e-15)
    assert physics.heading() == pytest.approx(2.5) and physics.pitch() == pytest.approx(-0.1)
    np.testing.assert_array_equal(physics.command(), [1.0, 2.0, 3.0, 4.0])
    with pytest.raises(ValueError, match=r"`eta` and `nu` must have shape \(6,\)"):
        physics.set_state(eta[:3], nu)
    with pytest.raises(ValueError, match=r"`n_cmd` must have shape \(4,\); got \(3,\)"):
        physics.set_command(np.ones(3))


def test_a_step_records_every_state_it_takes(physics):
    physics.set_state(np.array([0, 0, 1.0, 0, 0, 0.3]), np.array([1.0, 0, 0, 0, 0, 0]))
    physics.set_command(np.full(4, 4.0))
    qpos, qvel = np.zeros((5, 7)), np.zeros((5, 6))
    physics.step(5, qpos=qpos, qvel=qvel)
    np.testing.assert_array_equal(
        qpos[-1], physics.data.qpos[physics.qpos_adr : physics.qpos_adr + 7]
    )
    np.testing.assert_array_equal(
        qvel[-1], physics.data.qvel[physics.dof_adr : physics.dof_adr + 6]
    )
    assert physics.time == pytest.approx(0.05)
    assert np.all(np.diff(qpos[:, 0]) > 0)  # moving north at 1 m/s, every step


def test_a_diverging_state_raises_naming_the_step(physics):
    physics.set_state(np.array([0, 0, 1.0, 0, 0, 0]), np.zeros(6))
    physics.external_wrench = np.array([1e7, 0, 0, 0, 0, 0])
    with pytest.raises(SimulationError, match=r"^t = 0\.\d{3} s: diverged: speed ") as info:
        physics.step(100)
    assert 0.0 < info.value.time_s <= 1.0
    assert info.value.time_s == pytest.approx(physics.time, abs=physics.model.opt.timestep + 1e-12)


def test_still_water_is_no_current_input(physics):
    physics.set_current(np.zeros(7))
    assert physics.current_input is None
    physics.set_current(np.array([0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 5.0]))  # a time, no water
    assert physics.current_input is None
    physics.set_current(np.array([0.2, 0.0, 0.0, 0.0, 0.0, 0.0, 5.0]))
    assert physics.current_input == (0.2, 0.0, 0.0, 0.0, 0.0, 0.0, 5.0)
    with pytest.raises(ValueError, match="must have 7 values"):
        physics.set_current(np.array([0.2, 0.0, 0.0]))
