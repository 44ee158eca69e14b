"""Linear models for the LQ design: state x = [u, q, r, Z, theta, psi], inputs u_T1..u_T4.

The input u_Ti = eta_i - 1 of eq. (10) is the thruster's slip: at u_Ti = 0 a thruster gives
no net surge force and no moment, so every speed, depth and heading is an equilibrium.

Two ways to get (A, B) at an operating speed U:

- `paper_model`: eq. (4)-(9) and (11) assembled from the coefficient file, with the factor u^2
  of the thrust terms that the printed equations lost, and optional restoring terms.
- `jacobian_model`: a central-difference Jacobian of the full nonlinear 6-DOF model (the
  force law of `sim.dynamics.hydro` with J1, J2 kinematics) at the trim point, reduced to the
  same six states.
"""

from __future__ import annotations

from dataclasses import dataclass, replace

import numpy as np

from sim.dynamics.hydro import ForceLaw, body_acceleration, smooth_abs
from sim.dynamics.kinematics import euler_rate_matrix, rotation_ned
from sim.dynamics.params import VehicleParams

STATES = ("u", "q", "r", "Z", "theta", "psi")
INPUTS = ("uT1", "uT2", "uT3", "uT4")
OUTPUTS = ("u", "Z", "psi")
# Rows of the reduced state inside the 12-state [x, y, z, phi, theta, psi, u, v, w, p, q, r].
_FULL_INDEX = (6, 10, 11, 2, 4, 5)
# C picks the controlled outputs [u, Z, psi] out of x.
C_OUT = np.array([[1.0, 0, 0, 0, 0, 0], [0, 0, 0, 1.0, 0, 0], [0, 0, 0, 0, 0, 1.0]])


@dataclass(frozen=True)
class LinearModel:
    """dx/dt = A x + B u_T about the operating speed `speed_mps` (x as in `STATES`)."""

    A: np.ndarray
    B: np.ndarray
    speed_mps: float
    source: str


def paper_model(params: VehicleParams, speed_mps: float, *, restoring: bool = True) -> LinearModel:
    """Eq. (4)-(9), (11) at u = U, theta = 0.

    (m - rho/2 l^3 X_udot) u_dot = rho/2 l^2 b_X U^2 sum(u_Ti)                          (4)
    (I_y - rho/2 l^5 M_qdot) q_dot = rho/2 l^4 U M_q q + rho/2 l^3 b_M U^2 sum(sM_i u_Ti)
                                     - (z_G W - z_B B) theta   [restoring]              (5)
    (I_z - rho/2 l^5 N_rdot) r_dot = rho/2 l^4 U N_r r + rho/2 l^3 b_N U^2 sum(sN_i u_Ti) (6)
    Z_dot = -U theta, theta_dot = q, psi_dot = r                                  (7)-(9)

    sM = (-1, -1, 1, 1) and sN = (1, -1, 1, -1) are Appendix A's signs. Eq. (5) prints l^3 on
    M_qdot; docs/paper.md's Gertler-Hagen powers give l^5, as in Appendix A's M."""
    if not speed_mps > 0:
        raise ValueError(f"`speed_mps` must be > 0; got {speed_mps}")
    c, rb, a, d, t = (
        params.constants,
        params.rigid_body,
        params.added_mass,
        params.damping,
        params.thrust,
    )
    h, l = 0.5 * c.rho, c.l
    U = speed_mps
    s = smooth_abs(U, t.u_low)  # = U above the low-speed threshold
    m_u = rb.m - h * l**3 * a.X_udot
    I_q = rb.I_y - h * l**5 * a.M_qdot
    I_r = rb.I_z - h * l**5 * a.N_rdot
    W = rb.m * c.g
    Bf = W * rb.B_over_W
    A = np.zeros((6, 6))
    A[1, 1] = h * l**4 * U * d.M_q / I_q
    if restoring:
        A[1, 4] = -(rb.z_G * W - rb.z_B * Bf) / I_q
    A[2, 2] = h * l**4 * U * d.N_r / I_r
    A[3, 4] = -U
    A[4, 1] = 1.0
    A[5, 2] = 1.0
    B = np.zeros((6, 4))
    B[0, :] = h * l**2 * t.b_X * s * s / m_u
    B[1, :] = h * l**3 * t.b_M * s * s / I_q * np.array(t.sign_M, dtype=float)
    B[2, :] = h * l**3 * t.b_N * s * s / I_r * np.array(t.sign_N, dtype=float)
    return LinearModel(A=A, B=B, speed_mps=U, source="paper eq. (4)-(9), (11)")


def _full_derivative(law: ForceLaw, y: np.ndarray, uT: np.ndarray) -> np.ndarray:
    """d/dt [eta, nu] of the nonlinear model with the thruster inputs u_Ti (eq. 10 inverted:
    n_i = n0/u0 (u + s(u) u_Ti), unsaturated)."""
    eta, nu = y[:6], y[6:]
    u = float(nu[0])
    n = (law.n0 / law.u0) * (u + smooth_abs(u, law.u_low) * uT)
    J1 = rotation_ned(*eta[3:6])
    dy = np.empty(12)
    dy[:3] = J1 @ nu[:3]
    dy[3:6] = euler_rate_matrix(eta[3], eta[4]) @ nu[3:]
    dy[6:] = body_acceleration(law, nu, J1, n)
    return dy


def trim_state(params: VehicleParams, speed_mps: float, *, depth_m: float = 1.0) -> np.ndarray:
    """The 12-state trim [eta, nu] at speed U, heading 0: level in pitch, rolled to the static
    roll equilibrium (non-zero when y_G != 0), u_T = 0."""
    rb = params.rigid_body
    W = 1.0
    Bf = rb.B_over_W
    # K_rest = (y_G W - y_B B) c(phi) - (z_G W - z_B B) s(phi) = 0 at theta = 0.
    phi = float(np.arctan2(rb.y_G * W - rb.y_B * Bf, rb.z_G * W - rb.z_B * Bf))
    y = np.zeros(12)
    y[2] = depth_m
    y[3] = phi
    y[6] = speed_mps
    return y


def jacobian_model(
    params: VehicleParams, speed_mps: float, *, step: float = 1e-6, law: ForceLaw | None = None
) -> LinearModel:
    """Central-difference Jacobian of the full nonlinear model at the trim point, reduced to
    x = [u, q, r, Z, theta, psi] (rows and columns of the other six states dropped).

    The quadratic damping terms (q|q| ...) have zero slope at the trim; their central
    difference is `step` times their coefficient, hence the small default step."""
    # The Jacobian is of the unsaturated model: saturation is not part of the linearization.
    law = replace(law or ForceLaw.from_params(params), n_min=-np.inf, n_max=np.inf)
    y0 = trim_state(params, speed_mps)
    u0 = np.zeros(4)
    Afull = np.empty((12, 12))
    for j in range(12):
        dy = np.zeros(12)
        dy[j] = step
        Afull[:, j] = (_full_derivative(law, y0 + dy, u0) - _full_derivative(law, y0 - dy, u0)) / (
            2 * step
        )
    Bfull = np.empty((12, 4))
    for j in range(4):
        du = np.zeros(4)
        du[j] = step
        Bfull[:, j] = (_full_derivative(law, y0, u0 + du) - _full_derivative(law, y0, u0 - du)) / (
            2 * step
        )
    idx = list(_FULL_INDEX)
    return LinearModel(
        A=Afull[np.ix_(idx, idx)],
        B=Bfull[idx, :],
        speed_mps=speed_mps,
        source="Jacobian of the nonlinear 6-DOF model",
    )
