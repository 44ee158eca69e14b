"""The inertia matrix of eq. (1), M = M_RB + M_A, assembled from named coefficients.

The layout is the Appendix A matrix (Gertler-Hagen form, docs/paper.md): body frame x forward,
y starboard, z down; nu = [u, v, w, p, q, r]. The paper's M_A comes from PMM tests and is not
symmetric (Y_rdot != N_vdot); M is solved at run time, never expanded by hand.
"""

from __future__ import annotations

import numpy as np

from sim.dynamics.params import VehicleParams


def skew(a: np.ndarray) -> np.ndarray:
    """S(a) with S(a) b = a x b."""
    return np.array([[0.0, -a[2], a[1]], [a[2], 0.0, -a[0]], [-a[1], a[0], 0.0]])


def inertia_tensor(params: VehicleParams) -> np.ndarray:
    """I_o about the body origin (kg m^2), with Appendix A's product-of-inertia signs."""
    return params.rigid_body.inertia_tensor()


def centre_of_gravity(params: VehicleParams) -> np.ndarray:
    rb = params.rigid_body
    return np.array([rb.x_G, rb.y_G, rb.z_G])


def centre_of_buoyancy(params: VehicleParams) -> np.ndarray:
    rb = params.rigid_body
    return np.array([rb.x_B, rb.y_B, rb.z_B])


def rigid_body_mass_matrix(params: VehicleParams) -> np.ndarray:
    """M_RB = [[m 1, -m S(r_G)], [m S(r_G), I_o]]."""
    m = params.rigid_body.m
    S = skew(centre_of_gravity(params))
    M = np.zeros((6, 6))
    M[:3, :3] = m * np.eye(3)
    M[:3, 3:] = -m * S
    M[3:, :3] = m * S
    M[3:, 3:] = inertia_tensor(params)
    return M


def added_mass_matrix(params: VehicleParams) -> np.ndarray:
    """M_A = -rho/2 [l^k X_udot ...] as in Appendix A (k = 3, 4, 5 by the derivative's kind)."""
    a = params.added_mass
    rho, l = params.constants.rho, params.constants.l
    h = 0.5 * rho
    l3, l4, l5 = l**3, l**4, l**5
    A = np.zeros((6, 6))
    A[0, 0] = l3 * a.X_udot
    A[1, 1] = l3 * a.Y_vdot
    A[1, 3] = l4 * a.Y_pdot
    A[1, 5] = l4 * a.Y_rdot
    A[2, 2] = l3 * a.Z_wdot
    A[2, 4] = l4 * a.Z_qdot
    A[3, 1] = l4 * a.K_vdot
    A[3, 3] = l5 * a.K_pdot
    A[3, 5] = l5 * a.K_rdot
    A[4, 2] = l4 * a.M_wdot
    A[4, 4] = l5 * a.M_qdot
    A[5, 1] = l4 * a.N_vdot
    A[5, 3] = l5 * a.N_pdot
    A[5, 5] = l5 * a.N_rdot
    return -h * A


def mass_matrix(params: VehicleParams) -> np.ndarray:
    """M = M_RB + M_A of eq. (1)."""
    return rigid_body_mass_matrix(params) + added_mass_matrix(params)
