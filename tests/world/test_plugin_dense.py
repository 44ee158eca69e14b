"""The plugin against the Python path with every coefficient non-zero.

The paper's vehicle has a dozen coefficients at zero (the offsets of G and B but z_B, the
products of inertia, Y_pdot, N_pdot, K_p, the constant terms of eq. (10)). A term of the law
that multiplies one of them could be wrong in C, or missing, and every comparison on the
paper's vehicle would still pass. Here each of them is given a value, each is shown to move
the acceleration, and the plugin, the Python path and the pure law agree at random states.
"""

from __future__ import annotations

import numpy as np
import pytest

from sim.dynamics.hydro import Terms, body_acceleration
from sim.dynamics.kinematics import rotation_ned
from sim.dynamics.vehicle import Vehicle, physical_problem
from sim.world import plugin
from sim.world.python_physics import AUVPhysics
from tests.conftest import VEHICLE_XML
from tests.world.test_plugin import Native

# A value for each coefficient the paper leaves at zero, of the size of its neighbours.
DENSE = {
    "rigid_body": {
        "I_xy": 1.5,
        "I_yz": -2.0,
        "I_xz": 3.0,
        "x_G": 0.02,
        "y_G": -0.01,
        "z_G": 0.015,
        "x_B": -0.03,
        "y_B": 0.012,
    },
    # Non-dimensional, as the file's (Appendix A's primes).
    "added_mass": {"Y_pdot": 0.0012, "N_pdot": -0.0008},
    "damping": {"K_p": -0.002},
    "thrust": {"a_X": 0.02, "a_M": 0.0001, "a_N": -0.00008},
}
TERMS = Terms(added_mass_coriolis=True)
# Unequal thrusters: with four equal ones the constant terms a_M and a_N cancel across the
# signs of eq. (10) (sign_M and sign_N each sum to zero), and would guard nothing.
FACTOR = np.array([1.0, 0.55, 0.0, 0.8])


def dense_vehicle(vehicle: Vehicle, skip: tuple[str, str] | None = None) -> Vehicle:
    params = vehicle.params
    for section, values in DENSE.items():
        kept = {k: v for k, v in values.items() if (section, k) != skip}
        params = params.replace(section, **kept)
    return Vehicle(params, vehicle.provenance, vehicle.path)


def _states(n: int, seed: int = 11):
    rng = np.random.default_rng(seed)
    for _ in range(n):
        eta = np.concatenate([rng.normal(0, 2, 2), rng.uniform(0.5, 3.0, 1)])
        eta = np.concatenate([eta, rng.normal(0, [0.3, 0.25, 1.5])])
        nu = np.concatenate([rng.normal([0.8, 0, 0], 0.3), rng.normal(0, 0.2, 3)])
        yield eta, nu, rng.uniform(-2.6, 5.2, 4)


def _python_accelerations(v: Vehicle, states) -> np.ndarray:
    py = AUVPhysics.from_files(VEHICLE_XML, v, terms=TERMS)
    py.thrust_factor = FACTOR
    out = []
    for eta, nu, n in states:
        py.set_state(eta, nu, n=n)
        out.append(py.body_acceleration())
    return np.array(out)


def test_the_dense_vehicle_is_a_vehicle(vehicle):
    assert physical_problem(dense_vehicle(vehicle).params) is None


@pytest.mark.parametrize(
    ("section", "key"),
    [(s, k) for s, values in DENSE.items() for k in values],
    ids=[f"{s}.{k}" for s, values in DENSE.items() for k in values],
)
def test_each_dense_coefficient_moves_the_acceleration(vehicle, section, key):
    """Else the comparison below would not guard its term."""
    states = list(_states(6))
    with_it = _python_accelerations(dense_vehicle(vehicle), states)
    without = _python_accelerations(dense_vehicle(vehicle, skip=(section, key)), states)
    change = np.abs(with_it - without).max() / np.abs(with_it).max()
    assert change > 1e-5, change


def test_plugin_python_and_pure_law_agree_with_every_coefficient_non_zero(vehicle):
    v = dense_vehicle(vehicle)
    py = AUVPhysics.from_files(VEHICLE_XML, v, terms=TERMS)
    nat = Native(plugin.build_model(VEHICLE_XML, v.params, terms=TERMS), v)
    py.thrust_factor = FACTOR
    nat.data.userdata[nat.userdata["thrust_factor"]] = FACTOR
    worst = 0.0
    for eta, nu, n in _states(24):
        for ph in (py, nat):
            ph.data.time = 1.0
            ph.set_state(eta, nu, n=n)
        a, b = py.body_acceleration(), nat.body_acceleration()
        R = rotation_ned(*eta[3:])
        pure = body_acceleration(py.law, nu, R, py.propeller_speed(), thrust_scale=FACTOR)
        scale = np.abs(a).max()
        worst = max(
            worst, float(np.abs(b - a).max() / scale), float(np.abs(pure - a).max() / scale)
        )
    print(f"measured plugin vs Python vs pure law, every coefficient non-zero: max rel {worst:.3g}")
    assert worst < 1e-9
