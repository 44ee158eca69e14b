"""The two linear models of the LQ design: the paper's eq. (4)-(9) and the full model's
Jacobian, and where they agree."""

from __future__ import annotations

import numpy as np
import pytest

from controllers.linear import jacobian_model, paper_model

# Couplings eq. (4)-(9) leave out: off-diagonal added mass (through M^-1 they carry the heave
# force Z_q u q + m u q into pitch, and the sway force into yaw).
DIAGONAL_M = {
    "Y_rdot": 0.0, "N_vdot": 0.0, "Z_qdot": 0.0, "M_wdot": 0.0,
    "K_vdot": 0.0, "K_rdot": 0.0, "Y_pdot": 0.0, "N_pdot": 0.0,
}  # fmt: skip


SHARED = [(1, 1), (1, 4), (2, 2), (3, 4), (4, 1), (5, 2)]  # non-zero entries of the paper's A


@pytest.mark.parametrize("speed", [0.5, 1.0, 2.0])
def test_paper_model_equals_jacobian_under_its_assumptions(vehicle, speed):
    params = vehicle.params.replace("added_mass", **DIAGONAL_M)
    # A small difference step: the central difference of q|q| at 0 is step * coefficient.
    a, b = paper_model(params, speed), jacobian_model(params, speed, step=1e-8)
    for i, j in SHARED:
        assert a.A[i, j] == pytest.approx(b.A[i, j], rel=1e-6), (i, j)
    np.testing.assert_allclose(a.B, b.B, rtol=1e-6, atol=1e-12)
    # And the entries the paper's model sets to zero are zero in the full model too.
    mask = np.ones((6, 6), bool)
    for i, j in SHARED:
        mask[i, j] = False
    assert np.abs(b.A[mask]).max() < 1e-6


@pytest.mark.parametrize("speed", [0.5, 1.0, 2.0])
def test_paper_model_against_the_full_jacobian(vehicle, speed):
    """With the paper's measured coefficients the kinematics and the thrust gains agree; the
    damping entries differ by the added-mass couplings eq. (4)-(9) drop (< 20%)."""
    a, b = paper_model(vehicle.params, speed), jacobian_model(vehicle.params, speed)
    for i, j in [(3, 4), (4, 1), (5, 2)]:  # Z_dot = -U theta, theta_dot = q, psi_dot = r
        assert a.A[i, j] == pytest.approx(b.A[i, j], rel=1e-6)
    np.testing.assert_allclose(a.B[0], b.B[0], rtol=1e-6)
    np.testing.assert_allclose(a.B, b.B, rtol=0.03)
    for i, j in [(1, 1), (1, 4), (2, 2)]:
        assert a.A[i, j] == pytest.approx(b.A[i, j], rel=0.2)
        assert np.sign(a.A[i, j]) == np.sign(b.A[i, j])


def test_thrust_gains_carry_the_lost_u_squared(vehicle):
    b1, b2 = paper_model(vehicle.params, 1.0).B, paper_model(vehicle.params, 2.0).B
    np.testing.assert_allclose(b2, 4.0 * b1, rtol=1e-12)
    # Damping grows with u, the kinematic Z_dot = -u theta too.
    a1, a2 = paper_model(vehicle.params, 1.0).A, paper_model(vehicle.params, 2.0).A
    assert a2[1, 1] == pytest.approx(2 * a1[1, 1]) and a2[3, 4] == pytest.approx(2 * a1[3, 4])


def test_restoring_is_switchable(vehicle):
    with_r = paper_model(vehicle.params, 1.0, restoring=True).A
    without = paper_model(vehicle.params, 1.0, restoring=False).A
    p = vehicle.params
    W = p.rigid_body.m * p.constants.g
    I_q = p.rigid_body.I_y - 0.5 * p.constants.rho * p.constants.l**5 * p.added_mass.M_qdot
    assert with_r[1, 4] == pytest.approx(-W * 0.02 / I_q)  # B is 0.02 m above G
    assert without[1, 4] == 0.0
    np.testing.assert_array_equal(np.delete(with_r, 4, axis=1), np.delete(without, 4, axis=1))


def test_signs_of_the_thrust_inputs(vehicle):
    B = paper_model(vehicle.params, 1.0).B
    assert np.all(B[0] > 0)  # every thruster pushes forward
    assert list(np.sign(B[1])) == [-1, -1, 1, 1]  # upper thrusters pitch nose down
    assert list(np.sign(B[2])) == [1, -1, 1, -1]  # port thrusters yaw to starboard


def test_bad_speed_is_rejected(vehicle):
    with pytest.raises(ValueError, match="speed_mps"):
        paper_model(vehicle.params, 0.0)
