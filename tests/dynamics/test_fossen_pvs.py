"""The REMUS 100 of models/remus100 against PVS's `remus100.dynamics` (issue 27, "Held to
PVS"): nu_dot of our force law (sim/dynamics/fossen.py with the hull terms, fins and propeller)
for the 1008 states, currents and actuator positions of tests/fixtures/pvs/
remus100_dynamics.npz, and each term beside PVS's. The fixture's propeller speeds are in rpm
(PVS's unit); ours are rev/s."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from sim.dynamics.fossen import (
    accelerations,
    actuator_force,
    heading_current,
    restoring_force,
)
from sim.dynamics.fossen_data import load_fossen_vehicle
from sim.dynamics.fossen_hull import cross_flow_force, lift_drag_force, low_speed_damping_force
from sim.dynamics.kinematics import rotation_ned

ROOT = Path(__file__).resolve().parents[2]
FIXTURE = ROOT / "tests" / "fixtures" / "pvs" / "remus100_dynamics.npz"
RPM_PER_RPS = 60.0
# The bound on nu_dot: 1e-9 relative, here of each row's largest |nu_dot| (a row at
# rest has nu_dot = 0 exactly and is held to 1e-12 absolute).
RTOL = 1e-9


@pytest.fixture(scope="module")
def pvs() -> dict[str, np.ndarray]:
    with np.load(FIXTURE) as f:
        return {k: f[k] for k in f.files}


@pytest.fixture(scope="module")
def remus():
    return load_fossen_vehicle(ROOT / "models" / "remus100")


def _inputs(pvs: dict[str, np.ndarray]):
    eta, nu = pvs["eta"], pvs["nu"]
    R = np.array([rotation_ned(*e[3:]) for e in eta])
    speed, direction = pvs["current_speed"], pvs["current_direction"]
    c = np.column_stack([speed * np.cos(direction), speed * np.sin(direction), 0 * speed])
    f = pvs["actuator_position"] / np.array([1.0, 1.0, RPM_PER_RPS])
    return R, nu, c, f


def _relative_error(ours: np.ndarray, theirs: np.ndarray) -> np.ndarray:
    scale = np.maximum(np.abs(theirs).max(axis=1), 1e-3)
    return np.abs(ours - theirs).max(axis=1) / scale


def test_nu_dot_matches_pvs_to_1e_9(pvs, remus):
    R, nu, c, f = _inputs(pvs)
    ours = np.array(
        [accelerations(remus.model, R[i], nu[i], f[i], v_c_ned=c[i]) for i in range(len(nu))]
    )
    theirs = pvs["nu_dot"]
    assert len(theirs) >= 1000
    moving = np.abs(theirs).max(axis=1) > 0.0
    err = np.abs(ours - theirs).max(axis=1) / np.where(moving, np.abs(theirs).max(axis=1), 1.0)
    assert err[moving].max() < RTOL, f"row {int(err.argmax())}: {err.max():.3g}"
    assert np.abs(ours[~moving]).max() < 1e-12
    # The law is not trivially right: the terms matter at this tolerance.
    assert np.abs(theirs).max() > 1.0


def test_batched_law_matches_the_row_by_row_one(pvs, remus):
    R, nu, _c, f = _inputs(pvs)
    # The rows in still water, batched at once (a current is one per call).
    still = pvs["current_speed"] == 0.0
    batch = accelerations(remus.model, R[still], nu[still], f[still])
    rows = np.array([accelerations(remus.model, R[i], nu[i], f[i]) for i in np.flatnonzero(still)])
    np.testing.assert_allclose(batch, rows, rtol=1e-13, atol=1e-13)


def test_each_term_matches_pvs(pvs, remus):
    """Every term beside PVS's own arrays (its diagnostics, 5e-15 of max|nu_dot| together)."""
    R, nu, c, f = _inputs(pvs)
    m = remus.model
    water = [heading_current(R[i], nu[i], c[i]) for i in range(len(nu))]
    nu_c = np.array([np.r_[w.velocity, 0, 0, 0] for w in water])
    nu_r = nu - nu_c
    h = m.hull
    cases = {
        "tau_liftdrag": lift_drag_force(h.lift_drag, nu_r),
        "tau_crossflow": cross_flow_force(h.cross_flow, nu_r),
        "damping": -low_speed_damping_force(h.low_speed_damping, nu_r),
        "restoring": restoring_force(m, R),
        "tau_actuators": actuator_force(m, f, nu, nu_r),
        "current_rate": np.array([np.r_[w.acceleration, 0, 0, 0] for w in water]),
    }
    for name, ours in cases.items():
        err = np.abs(ours - pvs[name]).max()
        scale = np.abs(pvs[name]).max()
        assert err <= 1e-12 * max(scale, 1.0), f"{name}: {err:.3g} of {scale:.3g}"


def test_saturated_positions_act_as_their_limits(pvs, remus):
    """Row 1003 has every actuator beyond its limit: the law clamps them as PVS does."""
    R, nu, c, f = _inputs(pvs)
    i = 1003
    assert np.all(np.abs(f[i]) > remus.actuator_limits[:, 1])
    clamped = np.clip(f[i], remus.actuator_limits[:, 0], remus.actuator_limits[:, 1])
    a = accelerations(remus.model, R[i], nu[i], f[i], v_c_ned=c[i])
    b = accelerations(remus.model, R[i], nu[i], clamped, v_c_ned=c[i])
    np.testing.assert_array_equal(a, b)
    assert _relative_error(a[None], pvs["nu_dot"][i][None])[0] < RTOL
