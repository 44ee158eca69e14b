"""The inertia matrix of eq. (1) (sim/dynamics/matrices.py): M = M_RB + M_A laid out as
Appendix A, against independent computations."""

from __future__ import annotations

import numpy as np
import pytest

from sim.dynamics.matrices import (
    added_mass_matrix,
    centre_of_buoyancy,
    centre_of_gravity,
    inertia_tensor,
    mass_matrix,
    rigid_body_mass_matrix,
    skew,
)


def test_mass_matrix_layout(vehicle):
    p = vehicle.params
    h, l = 0.5 * p.constants.rho, p.constants.l
    M = mass_matrix(p)
    # Diagonal and couplings as READING.md's Appendix A rows.
    assert M[0, 0] == pytest.approx(652.8 - h * l**3 * -0.0024, rel=1e-14)
    assert M[2, 4] == pytest.approx(-h * l**4 * -0.00477980, rel=1e-14)  # Z_qdot
    assert M[4, 2] == pytest.approx(-h * l**4 * -0.00632000, rel=1e-14)  # M_wdot
    assert M[1, 5] == pytest.approx(-h * l**4 * 0.00750169, rel=1e-14)  # Y_rdot
    assert M[5, 1] == pytest.approx(-h * l**4 * 0.00523318, rel=1e-14)  # N_vdot
    assert M[3, 1] == pytest.approx(-h * l**4 * 0.00154146, rel=1e-14)  # K_vdot
    assert M[3, 3] == pytest.approx(29.16 - h * l**5 * -0.01, rel=1e-14)
    # Measured (PMM) added mass is not symmetric, but M is well conditioned.
    A = added_mass_matrix(p)
    assert abs(A[1, 5] - A[5, 1]) > 10.0
    assert np.linalg.cond(M) < 100.0


def test_skew_is_the_cross_product():
    rng = np.random.default_rng(0)
    for _ in range(10):
        a, b = rng.normal(size=3), rng.normal(size=3)
        np.testing.assert_allclose(skew(a) @ b, np.cross(a, b), atol=1e-15)
        np.testing.assert_array_equal(skew(a), -skew(a).T)


def test_rigid_body_mass_matrix_gives_the_momentum_about_the_origin(vehicle):
    """M_RB nu = [m (v + w x r_G), I_o w + m r_G x v]: the linear momentum and the angular
    momentum about the body origin of a rigid body whose centre of gravity is off it."""
    p = vehicle.params.replace("rigid_body", x_G=0.03, y_G=-0.01, z_G=0.02, I_xz=1.5, I_xy=0.4)
    rb = p.rigid_body
    r_G = centre_of_gravity(p)
    np.testing.assert_array_equal(r_G, [0.03, -0.01, 0.02])
    I_o = inertia_tensor(p)
    np.testing.assert_array_equal(I_o, rb.inertia_tensor())
    assert I_o[0, 2] == -1.5 and I_o[0, 1] == -0.4  # Appendix A's product-of-inertia signs
    M = rigid_body_mass_matrix(p)
    np.testing.assert_allclose(M, M.T, atol=1e-12)
    assert np.linalg.eigvalsh(M).min() > 0.0
    rng = np.random.default_rng(1)
    for _ in range(10):
        v, w = rng.normal(size=3), rng.normal(size=3)
        momentum = M @ np.concatenate([v, w])
        np.testing.assert_allclose(momentum[:3], rb.m * (v + np.cross(w, r_G)), rtol=1e-12)
        np.testing.assert_allclose(momentum[3:], I_o @ w + rb.m * np.cross(r_G, v), rtol=1e-12)
    np.testing.assert_array_equal(centre_of_buoyancy(p), [rb.x_B, rb.y_B, rb.z_B])


def test_mass_matrix_is_the_sum_and_added_mass_scales_with_rho_and_l(vehicle):
    p = vehicle.params
    np.testing.assert_array_equal(mass_matrix(p), rigid_body_mass_matrix(p) + added_mass_matrix(p))
    A = added_mass_matrix(p)
    doubled = added_mass_matrix(p.replace("constants", rho=2.0 * p.constants.rho))
    np.testing.assert_allclose(doubled, 2.0 * A, rtol=1e-15)
    # A translational entry grows with l^3, a rotational one with l^5, a coupling with l^4.
    longer = added_mass_matrix(p.replace("constants", l=2.0 * p.constants.l))
    assert longer[0, 0] == pytest.approx(8.0 * A[0, 0], rel=1e-15)
    assert longer[4, 4] == pytest.approx(32.0 * A[4, 4], rel=1e-15)
    assert longer[2, 4] == pytest.approx(16.0 * A[2, 4], rel=1e-15)
    # Zero added mass where Appendix A has no derivative (surge couples to nothing).
    assert np.count_nonzero(A[0]) == 1 and np.count_nonzero(A[:, 0]) == 1
