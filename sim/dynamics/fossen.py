"""Fossen's matrix model of a vehicle (the `fossen` force-law family; docs/vehicles.md):

    M_RB nu_dot + M_A nu_r_dot + C_RB(nu) nu + C_A(nu_r) nu_r + D(nu_r) nu_r + g(eta) = tau

with nu = [u, v, w, p, q, r] in the body frame (FRD) about the body origin, nu_r = nu - nu_c
the velocity relative to the water (an irrotational current: nu_c = [v_c; 0]),
D(nu_r) = D_linear + D_quadratic diag(|nu_r|), g(eta) the restoring forces of the weight W
at r_G and the buoyancy B at r_B, and tau = T f the thrusters' forces f (K,) along their axes
at their positions (T the 6 x K thrust-configuration matrix).

Pure functions over arrays; nothing here imports MuJoCo, so the MuJoCo paths, the native
plugin and the scipy reference (sim/dynamics/fossen_reference.py) share one law.

Reference: T. I. Fossen (2021), *Handbook of Marine Craft Hydrodynamics and Motion Control*,
2nd ed., Wiley ("Fossen (2021)" below). Each function is one term of the equation above; the
native C form mirrors them one for one. Velocities may carry leading axes (N vehicles: nu
(N, 6), R (N, 3, 3), f (N, K)); the model's matrices are shared.
"""

from __future__ import annotations

from dataclasses import dataclass
from functools import cached_property

import numpy as np

from sim.dynamics.fossen_actuators import Fin, Propeller, fin_force, propeller_force
from sim.dynamics.fossen_hull import NO_HULL, HullTerms, hull_force
from sim.dynamics.hydro import Water
from sim.dynamics.matrices import skew


@dataclass(frozen=True)
class Formulation:
    """How the equation of motion is written, where formulations differ (docs/vehicles.md):

    `rigid_body_velocity`: "absolute", M_RB nu_dot + C_RB(nu) nu (Fossen 2021, eq. 10.6), or
    "relative", M_RB nu_r_dot + C_RB(nu_r) nu_r (eq. 10.7, the same for an irrotational current
    by Property 10.1 when nu_c is exact; PVS's `remus100.py`).
    `current_frame`: "body", nu_c = R^T c with rate R^T c_dot - omega x nu_c (exact); or
    "heading", nu_c = R_z(psi)^T c with c's vertical part dropped and rate R_z(psi)^T c_dot -
    r e_z x nu_c (PVS's `remus100.py`: roll and pitch ignored).
    `zeroed_added_mass_coriolis`: entries (row, column) of C_A(nu_r) set to 0 (PVS zeroes the
    Munk moments and the pitching quadratic terms, which destabilise a model without quadratic
    rotational damping)."""

    rigid_body_velocity: str = "absolute"
    current_frame: str = "body"
    zeroed_added_mass_coriolis: tuple[tuple[int, int], ...] = ()


STANDARD = Formulation()


@dataclass(frozen=True)
class FossenModel:
    """The data of Fossen's model of one vehicle, body frame (FRD) about the body origin, SI:

    `mass_kg`; `inertia_kg_m2` (3, 3) the rigid body's inertia tensor about its centre of
    gravity in body axes; `r_G_m`, `r_B_m` (3,) the centres of gravity and buoyancy;
    `weight_N`, `buoyancy_N`; `M_A` (6, 6) the added mass; `D_linear`, `D_quadratic` (6, 6)
    the damping (force -(D_linear nu_r + D_quadratic (|nu_r| o nu_r))); `thruster_positions_m`
    (K, 3) and `thruster_axes` (K, 3, unit vectors) where and along which each thruster
    pushes.

    The matrices the equation of motion needs at every call (M_RB, M^-1, T) are derived from
    these on first use and kept (`rigid_body`, `mass_inverse`, `thrust_matrix`): treat the
    arrays as immutable once the model is used; `dataclasses.replace` makes a fresh model."""

    mass_kg: float
    inertia_kg_m2: np.ndarray
    r_G_m: np.ndarray
    r_B_m: np.ndarray
    weight_N: float
    buoyancy_N: float
    M_A: np.ndarray
    D_linear: np.ndarray
    D_quadratic: np.ndarray
    thruster_positions_m: np.ndarray
    thruster_axes: np.ndarray
    # The slender hull's terms, the fins and propellers (sim/dynamics/fossen_hull.py,
    # fossen_actuators.py) and the formulation: none, and Fossen's standard form, unless the
    # vehicle file has them. `rho` (kg/m^3) is the water the fins and propellers act in.
    hull: HullTerms = NO_HULL
    fins: tuple[Fin, ...] = ()
    propellers: tuple[Propeller, ...] = ()
    formulation: Formulation = STANDARD
    rho: float = 1000.0

    @property
    def thrusters(self) -> int:
        """K_T, the number of thrusters (the first actuators)."""
        return int(self.thruster_axes.shape[0])

    @property
    def actuators(self) -> int:
        """K, the actuators: the thrusters, then the fins, then the propellers."""
        return self.thrusters + len(self.fins) + len(self.propellers)

    @property
    def told_thrust(self) -> bool:
        """Whether every actuator is a thruster told a thrust (f in N: tau = T f)."""
        return not self.fins and not self.propellers

    @cached_property
    def rigid_body(self) -> np.ndarray:
        """M_RB (6, 6), `rigid_body_mass_matrix` of this model, computed once."""
        return rigid_body_mass_matrix(self)

    @cached_property
    def mass(self) -> np.ndarray:
        """M = M_RB + M_A (6, 6), `mass_matrix` of this model, computed once."""
        return mass_matrix(self)

    @cached_property
    def mass_inverse(self) -> np.ndarray:
        """(M_RB + M_A)^-1 (6, 6), of `mass_matrix`, computed once."""
        return np.linalg.inv(mass_matrix(self))

    @cached_property
    def thrust_matrix(self) -> np.ndarray:
        """T (6, K), `model_thrust_configuration` of this model, computed once."""
        return model_thrust_configuration(self)


@dataclass(frozen=True)
class FossenTerms:
    """Which terms of the model are on (all by default): `coriolis` C_RB(nu) nu,
    `added_mass_coriolis` C_A(nu_r) nu_r, `damping` D(nu_r) nu_r, `restoring` g(eta),
    `thrust` T f. The inertia M_RB + M_A (and with it the added mass of the current's rate,
    M_A nu_c_dot) is always on: it is the left-hand side the others are solved against."""

    coriolis: bool = True
    added_mass_coriolis: bool = True
    damping: bool = True
    restoring: bool = True
    thrust: bool = True


ALL_TERMS = FossenTerms()


# --- the matrices --------------------------------------------------------------------------
def thrust_configuration(positions_m: np.ndarray, axes: np.ndarray) -> np.ndarray:
    """T (6, K), the thrust-configuration matrix (Fossen 2021, §11.2, control allocation):
    column k = [a_k; r_k x a_k] for a thruster at r_k (m, body frame) pushing along the unit
    axis a_k, so that tau = T f (N, N m about the body origin) for thrusts f (K,) in N.

    positions_m, axes: (K, 3). Raises ValueError on other shapes."""
    r = np.asarray(positions_m, dtype=float)
    a = np.asarray(axes, dtype=float)
    if r.ndim != 2 or r.shape[1] != 3 or a.shape != r.shape:
        raise ValueError(f"positions {r.shape} and axes {a.shape} must both be (K, 3)")
    return np.vstack([a.T, np.cross(r, a).T])


def model_thrust_configuration(model: FossenModel) -> np.ndarray:
    """T (6, K) of the model's thrusters (`thrust_configuration` of its positions and axes)."""
    return thrust_configuration(model.thruster_positions_m, model.thruster_axes)


def inertia_about_origin(model: FossenModel) -> np.ndarray:
    """I_b (3, 3, kg m^2), the inertia tensor about the body origin from the one about the
    centre of gravity: I_b = I_g - m S(r_G)^2, the parallel-axes theorem (Fossen 2021,
    Theorem 3.1)."""
    S = skew(np.asarray(model.r_G_m, dtype=float))
    return np.asarray(model.inertia_kg_m2, dtype=float) - model.mass_kg * (S @ S)


def rigid_body_mass_matrix(model: FossenModel) -> np.ndarray:
    """M_RB (6, 6) about the body origin (Fossen 2021, eq. 3.44):

        M_RB = [[m 1,      -m S(r_G)],
                [m S(r_G),  I_b     ]]

    with m in kg, r_G in m and I_b = I_g - m S(r_G)^2 (`inertia_about_origin`, kg m^2).
    Symmetric and positive definite for m > 0 and I_g positive definite."""
    m = float(model.mass_kg)
    S = skew(np.asarray(model.r_G_m, dtype=float))
    M = np.zeros((6, 6))
    M[:3, :3] = m * np.eye(3)
    M[:3, 3:] = -m * S
    M[3:, :3] = m * S
    M[3:, 3:] = inertia_about_origin(model)
    return M


def mass_matrix(model: FossenModel) -> np.ndarray:
    """M = M_RB + M_A (6, 6), the system inertia matrix (Fossen 2021, Ch. 6)."""
    return rigid_body_mass_matrix(model) + np.asarray(model.M_A, dtype=float)


def kinetic_energy(model: FossenModel, nu: np.ndarray) -> np.ndarray | float:
    """T = 1/2 nu^T M nu (J) of the vehicle and its added mass, nu (..., 6) in m/s, rad/s.
    (Only M's symmetric part counts: nu^T A nu = 0 for an antisymmetric A.)"""
    nu = np.asarray(nu, dtype=float)
    return 0.5 * np.einsum("...i,ij,...j->...", nu, mass_matrix(model), nu)


# --- the terms -----------------------------------------------------------------------------
def _cross(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """a x b over the last axis. One vehicle's 3-vectors go through S(a) b: np.cross costs
    about ten times more on them, and the reference calls this a million times."""
    if a.ndim == 1 and b.ndim == 1:
        return skew(a) @ b
    return np.cross(a, b)


def _momenta(M: np.ndarray, nu: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """[a1; a2] = sym(M) nu, the partial derivatives of the kinetic energy by the linear and
    the angular velocity (Fossen 2021, Theorem 3.2's M11 nu1 + M12 nu2, M21 nu1 + M22 nu2)."""
    Ms = 0.5 * (np.asarray(M, dtype=float) + np.asarray(M, dtype=float).T)
    a = np.einsum("ij,...j->...i", Ms, np.asarray(nu, dtype=float))
    return a[..., :3], a[..., 3:]


def coriolis_from_mass(M: np.ndarray, nu: np.ndarray) -> np.ndarray:
    """C(nu) (6, 6), or (N, 6, 6) for nu (N, 6), of Fossen (2021), Theorem 3.2:

        C(nu) = [[0,         -S(a1)],
                 [-S(a1),    -S(a2)]],   [a1; a2] = M nu,

    for the symmetric part of M (6, 6) (a non-symmetric M, e.g. an added mass from tank tests,
    enters the kinetic energy only through it). C(nu) is skew-symmetric for every nu, so
    nu^T C(nu) nu = 0. With M = M_RB it is C_RB(nu); with M = M_A and nu_r it is C_A(nu_r),
    the Kirchhoff form (eq. 6.43 of the 1st edition, Fossen 2011). The product C_RB(nu) nu is
    the same in every parametrisation of C_RB (e.g. the linear-velocity-independent one);
    only the matrix differs. Units: M's times nu's, so that C(nu) nu is in N and N m."""
    nu = np.asarray(nu, dtype=float)
    if nu.ndim > 1:
        flat = nu.reshape(-1, 6)
        return np.stack([coriolis_from_mass(M, row) for row in flat]).reshape(
            (*nu.shape[:-1], 6, 6)
        )
    a1, a2 = _momenta(M, nu)
    C = np.zeros((6, 6))
    C[:3, 3:] = -skew(a1)
    C[3:, :3] = -skew(a1)
    C[3:, 3:] = -skew(a2)
    return C


def coriolis_term(M: np.ndarray, nu: np.ndarray) -> np.ndarray:
    """C(nu) nu (..., 6) of `coriolis_from_mass` without the matrix:
    [omega x a1; v x a1 + omega x a2] with [a1; a2] = sym(M) nu, nu = [v; omega]. It sits on
    the left of the equation of motion (the force on the body is its negative)."""
    nu = np.asarray(nu, dtype=float)
    a1, a2 = _momenta(M, nu)
    v, omega = nu[..., :3], nu[..., 3:]
    return np.concatenate([_cross(omega, a1), _cross(v, a1) + _cross(omega, a2)], axis=-1)


def damping_matrix(model: FossenModel, nu_r: np.ndarray) -> np.ndarray:
    """D(nu_r) = D_linear + D_quadratic diag(|nu_r|) (6, 6), or (N, 6, 6) for nu_r (N, 6)
    (Fossen 2021, Ch. 6: linear plus quadratic damping): D(nu_r) nu_r is the damping
    term of the equation of motion. D_linear in N s/m (N m s/rad), D_quadratic in N s^2/m^2."""
    nu_r = np.asarray(nu_r, dtype=float)
    Dq = np.asarray(model.D_quadratic, dtype=float) * np.abs(nu_r)[..., None, :]
    return np.asarray(model.D_linear, dtype=float) + Dq


def damping_force(model: FossenModel, nu_r: np.ndarray) -> np.ndarray:
    """The damping force on the body, -D(nu_r) nu_r = -(D_linear nu_r + D_quadratic
    (|nu_r| o nu_r)) (..., 6) in N and N m, nu_r the velocity through the water (m/s,
    rad/s). Dissipative (nu_r^T . <= 0) for positive semi-definite D_linear and D_quadratic."""
    nu_r = np.asarray(nu_r, dtype=float)
    lin = np.einsum("ij,...j->...i", np.asarray(model.D_linear, dtype=float), nu_r)
    quad = np.einsum(
        "ij,...j->...i", np.asarray(model.D_quadratic, dtype=float), np.abs(nu_r) * nu_r
    )
    return -(lin + quad)


def restoring_force(model: FossenModel, R: np.ndarray) -> np.ndarray:
    """g(eta) (..., 6) in N and N m, for a submerged body (Fossen 2021, §4.1, eq. 4.6),
    written from the body-to-NED rotation R (..., 3, 3) rather than Euler angles: the weight
    W (N) at r_G and the buoyancy B (N) at r_B act along NED z, which is R^T e_z = R[2, :] in
    the body frame, so the force on the body is

        -g = [(W - B) R^T e_z;  r_G x W R^T e_z - r_B x B R^T e_z].

    g sits on the left of the equation of motion, as in Fossen's form."""
    down = np.asarray(R, dtype=float)[..., 2, :]
    W, B = model.weight_N, model.buoyancy_N
    # r_G x W k - r_B x B k = (W r_G - B r_B) x k: the weight's and buoyancy's moments at once.
    lever = W * np.asarray(model.r_G_m, dtype=float) - B * np.asarray(model.r_B_m, dtype=float)
    return -np.concatenate([(W - B) * down, _cross(lever, down)], axis=-1)


def thrust_force(model: FossenModel, f: np.ndarray) -> np.ndarray:
    """tau = T f (..., 6) in N and N m about the body origin, for thrusts f (..., K) in N along
    the thrusters' axes at their positions (`thrust_configuration`)."""
    return np.einsum("ik,...k->...i", model.thrust_matrix, np.asarray(f, dtype=float))


def constant_current(R: np.ndarray, nu: np.ndarray, v_c_ned: np.ndarray) -> Water:
    """The water at the vehicle for a current v_c (NED, m/s, constant and irrotational):
    velocity v_c_b = R^T v_c (body frame) and its rate along the vehicle's motion,
    d/dt (R^T v_c) = -S(omega) R^T v_c = -omega x v_c_b, since R_dot = R S(omega) (Fossen
    2021, Ch. 10, ocean currents; §2.2 for R_dot). R (..., 3, 3), nu (..., 6) give arrays of the
    same leading axes in the `Water`'s fields."""
    R = np.asarray(R, dtype=float)
    v_c_b = np.einsum("...ji,...j->...i", R, np.asarray(v_c_ned, dtype=float))
    omega = np.asarray(nu, dtype=float)[..., 3:]
    return Water(velocity=v_c_b, acceleration=-_cross(omega, v_c_b))


def heading_current(
    R: np.ndarray, nu: np.ndarray, v_c_ned: np.ndarray, v_c_rate_ned: np.ndarray | None = None
) -> Water:
    """The water at the vehicle as `Formulation.current_frame = "heading"` has it: the current's
    horizontal part turned by the heading psi alone, v_c_b = R_z(psi)^T [c_N, c_E, 0] (roll and
    pitch ignored, its vertical part dropped), and its rate R_z(psi)^T c_dot - r e_z x v_c_b
    with the yaw rate r standing for psi_dot (PVS's `remus100.py`). psi = atan2(R[1, 0],
    R[0, 0]) of the body-to-NED rotation R (..., 3, 3)."""
    R = np.asarray(R, dtype=float)
    nu = np.asarray(nu, dtype=float)
    psi = np.arctan2(R[..., 1, 0], R[..., 0, 0])
    c, s = np.cos(psi), np.sin(psi)
    cn, ce = float(v_c_ned[0]), float(v_c_ned[1])
    u_c = c * cn + s * ce
    v_c = -s * cn + c * ce
    r = nu[..., 5]
    du, dv = r * v_c, -r * u_c
    if v_c_rate_ned is not None:
        rn, re = float(v_c_rate_ned[0]), float(v_c_rate_ned[1])
        du = du + c * rn + s * re
        dv = dv - s * rn + c * re
    zero = np.zeros_like(u_c)
    return Water(
        velocity=np.stack([u_c, v_c, zero], axis=-1),
        acceleration=np.stack([du, dv, zero], axis=-1),
    )


def water_of(
    model: FossenModel,
    R: np.ndarray,
    nu: np.ndarray,
    v_c_ned: np.ndarray,
    v_c_rate_ned: np.ndarray | None = None,
) -> Water:
    """The water at the vehicle for a uniform current c (NED, m/s) changing at `v_c_rate_ned`
    (m/s^2, None: constant), in the model's `Formulation.current_frame`."""
    if model.formulation.current_frame == "heading":
        return heading_current(R, nu, v_c_ned, v_c_rate_ned)
    water = constant_current(R, nu, v_c_ned)
    if v_c_rate_ned is None:
        return water
    R = np.asarray(R, dtype=float)
    turned = np.einsum("...ji,...j->...i", R, np.asarray(v_c_rate_ned, dtype=float))
    return Water(velocity=water.velocity, acceleration=np.asarray(water.acceleration) + turned)


def actuator_force(model: FossenModel, f: np.ndarray, nu: np.ndarray, nu_r: np.ndarray):
    """tau (..., 6) in N and N m of the actuators' states f (..., K) in the model's order: the
    thrusters' thrusts (N, tau = T f), then the fins' deflections (rad), then the propellers'
    speeds (rev/s) (sim/dynamics/fossen_actuators.py)."""
    f = np.asarray(f, dtype=float)
    K_T = model.thrusters
    if model.told_thrust:
        return thrust_force(model, f)
    out = np.zeros(np.asarray(nu_r).shape)
    if K_T:
        out = out + thrust_force(model, f[..., :K_T])
    F = len(model.fins)
    if F:
        out = out + fin_force(model.fins, f[..., K_T : K_T + F], nu_r, model.rho)
    if model.propellers:
        out = out + propeller_force(model.propellers, f[..., K_T + F :], nu, nu_r, model.rho)
    return out


def _added_mass_coriolis(model: FossenModel, nu_r: np.ndarray) -> np.ndarray:
    """C_A(nu_r) nu_r (..., 6), with the formulation's zeroed entries of C_A."""
    M_A = np.asarray(model.M_A, dtype=float)
    zeroed = model.formulation.zeroed_added_mass_coriolis
    if not zeroed:
        return coriolis_term(M_A, nu_r)
    C = coriolis_from_mass(M_A, nu_r)
    for i, j in zeroed:
        C[..., i, j] = 0.0
    return np.einsum("...ij,...j->...i", C, nu_r)


def generalized_force(
    model: FossenModel,
    R: np.ndarray,
    nu: np.ndarray,
    f: np.ndarray | None = None,
    *,
    v_c_ned: np.ndarray | None = None,
    water: Water | None = None,
    terms: FossenTerms = ALL_TERMS,
    wrench: np.ndarray | None = None,
) -> np.ndarray:
    """F (..., 6) in N and N m with M nu_dot = F, M = M_RB + M_A: the equation of motion
    M_RB nu_dot + M_A nu_r_dot + C_RB(nu) nu + C_A(nu_r) nu_r + D(nu_r) nu_r + g(eta) = tau
    (Fossen 2021, Ch. 10, ocean currents: the relative-velocity form for an irrotational
    current) rearranged with nu_r_dot = nu_dot - nu_c_dot:

        F = tau - C_RB(nu) nu - C_A(nu_r) nu_r - D(nu_r) nu_r - tau_hull - g(eta) + M_A nu_c_dot,

    or, with `Formulation.rigid_body_velocity = "relative"`, C_RB(nu_r) nu_r and M nu_c_dot in
    their place. tau is the actuators' (`actuator_force`), tau_hull the slender hull's terms
    (sim/dynamics/fossen_hull.py; switched with the damping).

    R: body-to-NED rotation (..., 3, 3); nu: [u, v, w, p, q, r] (..., 6) in m/s and rad/s;
    f: the actuators' states (..., K) (None: none). The water: `v_c_ned` a constant NED
    current (3,) m/s (in the model's current frame), or `water` the body-frame current at the
    vehicle and its rate (a `Water`, e.g. from `water_of`); neither: still water. nu_c =
    [v_c_b; 0], nu_c_dot = [v_c_b_dot; 0]. `terms` switches terms off; `wrench` (..., 6) is
    an extra body-frame force and moment about the origin (N, N m), added as is."""
    nu = np.asarray(nu, dtype=float)
    if v_c_ned is not None and water is not None:
        raise ValueError("give the current as v_c_ned or as water, not both")
    if v_c_ned is not None:
        water = water_of(model, R, nu, v_c_ned)
    relative = model.formulation.rigid_body_velocity == "relative"
    M_A = np.asarray(model.M_A, dtype=float)
    F = np.zeros(np.broadcast_shapes(nu.shape, (*np.shape(R)[:-2], 6)))
    if water is None:
        nu_r = nu
    else:
        v_c_b = np.asarray(water.velocity, dtype=float)
        nu_c = np.concatenate([v_c_b, np.zeros_like(v_c_b)], axis=-1)
        v_c_b_dot = np.asarray(water.acceleration, dtype=float)
        nu_c_dot = np.concatenate([v_c_b_dot, np.zeros_like(v_c_b_dot)], axis=-1)
        nu_r = nu - nu_c
        # M_A nu_r_dot = M_A nu_dot - M_A nu_c_dot: the water's rate moves to the right (all
        # of M's where the rigid body is written in nu_r too).
        inertia = model.mass if relative else M_A
        F = F + np.einsum("ij,...j->...i", inertia, nu_c_dot)
    if terms.thrust and f is not None:
        F = F + actuator_force(model, f, nu, nu_r)
    if terms.coriolis:
        F = F - coriolis_term(model.rigid_body, nu_r if relative else nu)
    if terms.added_mass_coriolis:
        F = F - _added_mass_coriolis(model, nu_r)
    if terms.damping:
        F = F + damping_force(model, nu_r)
        if model.hull.any:
            F = F + hull_force(model.hull, nu_r)
    if terms.restoring:
        F = F - restoring_force(model, R)
    if wrench is not None:
        F = F + np.asarray(wrench, dtype=float)
    return F


def accelerations(
    model: FossenModel,
    R: np.ndarray,
    nu: np.ndarray,
    f: np.ndarray | None = None,
    *,
    v_c_ned: np.ndarray | None = None,
    water: Water | None = None,
    terms: FossenTerms = ALL_TERMS,
    wrench: np.ndarray | None = None,
) -> np.ndarray:
    """nu_dot (..., 6) in m/s^2 and rad/s^2: M^-1 F with M = M_RB + M_A (`mass_matrix`; its
    inverse kept on the model) and F of `generalized_force`, whose arguments these are."""
    F = generalized_force(model, R, nu, f, v_c_ned=v_c_ned, water=water, terms=terms, wrench=wrench)
    return np.einsum("ij,...j->...i", model.mass_inverse, F)
