"""The force law of eq. (1), written once: M nu_dot = F_CC + F_DL + F_rest + F_thrust.

Everything here is a pure function of plain numbers: the body velocity nu = [u, v, w, p, q, r]
(body frame x forward, y starboard, z down), the body-to-NED rotation matrix R, and the four
propeller speeds n. MuJoCo (sim/world/python_physics.py) and the scipy reference
(sim/dynamics/reference.py) call the same functions; nothing here imports MuJoCo, so the law
can move into a native plugin.

Currents (docs/physics.md, "Currents"): with the water moving, `generalized_force` takes the
water at the vehicle (`Water`: its body-frame velocity v_c and that velocity's derivative) and
uses nu_r = [v - v_c; omega] in every hydrodynamic term (damping and lift, C_A, eq. (10)'s
advance ratio), nu in the rigid-body F_CC, and adds the added-mass force of the water's
acceleration, M_A [v_c_dot; 0]: Fossen's relative-motion form for an irrotational current.

The low-speed treatment (docs/physics.md): eq. (10) is u^2 P(eta - 1) with
eta - 1 = (n u0/n0 - u) / u. Written out, its cubic term is d (n u0/n0 - u)^3 / u, which
diverges at u = 0. We replace u by a C2 smooth |u| that equals |u| for |u| >= u_low, so the
paper's law is reproduced exactly above u_low, and thrust stays finite and smooth through
u = 0 and for reversed motion.
"""

from __future__ import annotations

from dataclasses import dataclass, field, replace

import numpy as np

from sim.dynamics.matrices import (
    added_mass_matrix,
    centre_of_buoyancy,
    centre_of_gravity,
    inertia_tensor,
    mass_matrix,
    rigid_body_mass_matrix,
)
from sim.dynamics.params import VehicleParams


@dataclass(frozen=True)
class Terms:
    """The physics switches: which terms of eq. (1) are on, and which surface effects
    (sim.dynamics.surface) act on top. The paper's model is the default: its five terms,
    no Kirchhoff C_A, no surface effects. This is the one set of switches; a scenario's
    `[surface]` keys and the vehicle file's `options` fill it in."""

    coriolis: bool = True
    damping: bool = True
    restoring: bool = True
    thrust: bool = True
    added_mass_coriolis: bool = False
    # Surface effects: propeller emergence (with optional ventilation), buoyancy loss of a
    # hull piercing the surface, and free-surface damping.
    emergence: bool = False
    ventilation: bool = False
    buoyancy: bool = False
    surface_damping: bool = False

    @property
    def surface_effects(self) -> bool:
        """Whether any surface effect is on (ventilation only modifies emergence)."""
        return self.emergence or self.buoyancy or self.surface_damping


@dataclass(frozen=True)
class Water:
    """The water at the vehicle, in the body frame (FRD): its velocity v_c = R^T c (m/s) and
    the time derivative of v_c along the vehicle's motion, R^T c_dot - omega x v_c (m/s^2),
    with c the current (NED) at the body origin (sim/dynamics/current.py computes both)."""

    velocity: tuple[float, float, float]
    acceleration: tuple[float, float, float]


@dataclass(frozen=True, eq=False)
class ForceLaw:
    """Dimensional coefficients of eq. (1), precomputed once from `VehicleParams`."""

    M: np.ndarray
    M_inv: np.ndarray
    M_RB: np.ndarray
    M_A: np.ndarray
    M_A_sym: np.ndarray
    m: float
    I_o: np.ndarray
    r_G: np.ndarray
    r_B: np.ndarray
    W: float
    B: float
    # F_DL coefficients already multiplied by rho/2 l^k.
    dl: dict[str, float]
    # Thrust: rho/2 l^2 [a, b, c, d]_X and rho/2 l^3 [a, b, c, d]_M, _N.
    tX: tuple[float, float, float, float]
    tM: tuple[float, float, float, float]
    tN: tuple[float, float, float, float]
    sign_M: np.ndarray
    sign_N: np.ndarray
    u0: float
    n0: float
    n_min: float
    n_max: float
    u_low: float
    rotor_tau: float
    terms: Terms = field(default_factory=Terms)
    # Unit thrust axis of each thruster in the body frame (rows); the sites give them.
    thruster_axes: np.ndarray = field(default_factory=lambda: np.tile([1.0, 0.0, 0.0], (4, 1)))

    @classmethod
    def from_params(cls, params: VehicleParams, *, terms: Terms | None = None) -> ForceLaw:
        """Build the law; `terms=None` uses the paper's terms and the file's C_A option."""
        if terms is None:
            terms = Terms(added_mass_coriolis=params.options.added_mass_coriolis)
        c, rb, d, t = params.constants, params.rigid_body, params.damping, params.thrust
        h = 0.5 * c.rho
        l2, l3, l4, l5 = c.l**2, c.l**3, c.l**4, c.l**5
        M = mass_matrix(params)
        M_A = added_mass_matrix(params)
        W = rb.m * c.g
        dl = {
            "X_vv": h * l2 * d.X_vv,
            "X_ww": h * l2 * d.X_ww,
            "X_qq": h * l4 * d.X_qq,
            "X_rr": h * l4 * d.X_rr,
            "Y_v": h * l2 * d.Y_v,
            "Y_vav": h * l2 * d.Y_vav,
            "Y_r": h * l3 * d.Y_r,
            "Y_rar": h * l4 * d.Y_rar,
            "Z_vv": h * l2 * d.Z_vv,
            "Z_w": h * l2 * d.Z_w,
            "Z_waw": h * l2 * d.Z_waw,
            "Z_q": h * l3 * d.Z_q,
            "Z_qaq": h * l4 * d.Z_qaq,
            "K_v": h * l3 * d.K_v,
            "K_r": h * l4 * d.K_r,
            "K_rar": h * l5 * d.K_rar,
            "K_p": h * l4 * d.K_p,
            "M_vv": h * l3 * d.M_vv,
            "M_w": h * l3 * d.M_w,
            "M_waw": h * l3 * d.M_waw,
            "M_q": h * l4 * d.M_q,
            "M_qaq": h * l5 * d.M_qaq,
            "N_v": h * l3 * d.N_v,
            "N_vav": h * l3 * d.N_vav,
            "N_r": h * l4 * d.N_r,
            "N_rar": h * l5 * d.N_rar,
        }
        return cls(
            M=M,
            M_inv=np.linalg.inv(M),
            M_RB=rigid_body_mass_matrix(params),
            M_A=M_A,
            M_A_sym=0.5 * (M_A + M_A.T),
            m=rb.m,
            I_o=inertia_tensor(params),
            r_G=centre_of_gravity(params),
            r_B=centre_of_buoyancy(params),
            W=W,
            B=W * rb.B_over_W,
            dl=dl,
            tX=(h * l2 * t.a_X, h * l2 * t.b_X, h * l2 * t.c_X, h * l2 * t.d_X),
            tM=(h * l3 * t.a_M, h * l3 * t.b_M, h * l3 * t.c_M, h * l3 * t.d_M),
            tN=(h * l3 * t.a_N, h * l3 * t.b_N, h * l3 * t.c_N, h * l3 * t.d_N),
            sign_M=np.array(t.sign_M, dtype=float),
            sign_N=np.array(t.sign_N, dtype=float),
            u0=t.u0,
            n0=t.n0,
            n_min=t.n_min,
            n_max=t.n_max,
            u_low=t.u_low,
            rotor_tau=t.rotor_tau,
            terms=terms,
        )

    def __post_init__(self) -> None:
        # Plain-float copies for the hot path: Python float arithmetic beats numpy on 3-vectors.
        object.__setattr__(self, "r_G_t", tuple(float(x) for x in self.r_G))
        object.__setattr__(self, "r_B_t", tuple(float(x) for x in self.r_B))
        object.__setattr__(self, "I_o_t", tuple(float(x) for x in self.I_o.reshape(9)))
        object.__setattr__(self, "sign_M_t", tuple(float(x) for x in self.sign_M))
        object.__setattr__(self, "sign_N_t", tuple(float(x) for x in self.sign_N))
        # The columns of M_A that the water's acceleration [v_c_dot; 0] meets, row by row.
        object.__setattr__(
            self, "M_A_v_t", tuple(tuple(float(x) for x in row[:3]) for row in self.M_A)
        )
        object.__setattr__(
            self, "axes_t", tuple(tuple(float(x) for x in a) for a in self.thruster_axes)
        )

    def with_terms(self, **changes: bool) -> ForceLaw:
        """The same law with some terms switched."""
        return replace(self, terms=replace(self.terms, **changes))


def smooth_abs(u: float | np.ndarray, u_low: float) -> float | np.ndarray:
    """|u| for |u| >= u_low; below, the even quartic that meets it with matching 1st and 2nd
    derivatives: 3 u_low/8 + 3 u^2/(4 u_low) - u^4/(8 u_low^3), which is >= 3 u_low/8 > 0.
    Works on floats (the force law's hot path) and elementwise on arrays (the controller)."""
    a = abs(u)
    x2 = (u * u) / (u_low * u_low)
    quartic = u_low * (0.375 + 0.75 * x2 - 0.125 * x2 * x2)
    if isinstance(a, np.ndarray):
        return np.where(a >= u_low, a, quartic)
    return a if a >= u_low else quartic


def saturate(law: ForceLaw, n: np.ndarray) -> np.ndarray:
    """Propeller speeds clipped to [n_min, n_max]."""
    return np.clip(n, law.n_min, law.n_max)


def _cross(a: tuple[float, float, float], b: tuple[float, float, float]):
    return (a[1] * b[2] - a[2] * b[1], a[2] * b[0] - a[0] * b[2], a[0] * b[1] - a[1] * b[0])


def _loads(law: ForceLaw, u: float, n: list[float]) -> tuple[list[float], ...]:
    """Eq. (10) for each thruster: ([X_Ti], [M_Ti], [N_Ti]) for already saturated n."""
    s = smooth_abs(u, law.u_low)
    s2 = s * s
    k = law.u0 / law.n0
    X, M, N = [], [], []
    aX, bX, cX, dX = law.tX
    aM, bM, cM, dM = law.tM
    aN, bN, cN, dN = law.tN
    for ni in n:
        e = (ni * k - u) / s
        X.append(s2 * (aX + e * (bX + e * (cX + e * dX))))
        M.append(s2 * (aM + e * (bM + e * (cM + e * dM))))
        N.append(s2 * (aN + e * (bN + e * (cN + e * dN))))
    return X, M, N


def thruster_loads(law: ForceLaw, u: float, n: np.ndarray) -> np.ndarray:
    """Eq. (10) per thruster: rows X_Ti (N), M_Ti (N m), N_Ti (N m), shape (3, 4).

    u^2 P(eta - 1) is evaluated as s^2 P(e) with s = smooth |u| and e = (n u0/n0 - u)/s,
    which is exactly the paper's expression when u >= u_low. `n` is saturated first."""
    return np.array(_loads(law, float(u), saturate(law, np.asarray(n, dtype=float)).tolist()))


def generalized_force(
    law: ForceLaw,
    nu: np.ndarray,
    R: np.ndarray,
    n: np.ndarray,
    *,
    wrench: np.ndarray | None = None,
    thrust_scale: np.ndarray | None = None,
    buoyancy: tuple[float, np.ndarray] | None = None,
    water: Water | None = None,
) -> np.ndarray:
    """The right-hand side of eq. (1), F_CC + F_DL + F_rest + F_thrust, in the body frame.

    nu: [u, v, w, p, q, r] (m/s, rad/s); R: body-to-NED rotation; n: propeller speeds, clipped
    to [n_min, n_max]. `wrench`: an extra body-frame wrench about the origin (tests,
    disturbances). `thrust_scale` (4,) multiplies each thruster's loads (surface emergence).
    `buoyancy` = (B, r_B) replaces the buoyancy and its centre (a hull partly out of water).
    `water`: the current at the vehicle (None: still water); then F_CC takes nu, the damping
    and lift, C_A and the thrust's advance ratio take nu_r = [v - v_c; omega], and
    M_A [v_c_dot; 0] is added. Terms switched off in `law.terms` contribute nothing.
    Returns [X, Y, Z, K, M, N]."""
    t = law.terms
    u, v, w, p, q, r = nu.tolist() if isinstance(nu, np.ndarray) else (float(x) for x in nu)
    if water is None:
        ur, vr, wr = u, v, w
    else:
        vc = water.velocity
        ur, vr, wr = u - vc[0], v - vc[1], w - vc[2]
    F = [0.0] * 6

    if t.coriolis:
        # F_CC = -[m (om x v + om x (om x r_G)); m r_G x (om x v) + om x (I_o om)], which is
        # Appendix A's X_CC ... N_CC written for any centre of gravity and inertia tensor.
        m = law.m
        om = (p, q, r)
        rG = law.r_G_t
        oxv = _cross(om, (u, v, w))
        oxoxr = _cross(om, _cross(om, rG))
        rxoxv = _cross(rG, oxv)
        I = law.I_o_t
        Iom = (
            I[0] * p + I[1] * q + I[2] * r,
            I[3] * p + I[4] * q + I[5] * r,
            I[6] * p + I[7] * q + I[8] * r,
        )
        oxIo = _cross(om, Iom)
        for i in range(3):
            F[i] -= m * (oxv[i] + oxoxr[i])
            F[3 + i] -= m * rxoxv[i] + oxIo[i]

    if t.added_mass_coriolis:
        # -C_A(nu) nu, Kirchhoff form from the symmetric part of M_A (Fossen 2011, eq. 6.43):
        # with [a1; a2] = M_A nu, the force is a1 x om and the moment a1 x v + a2 x om.
        # With a current it is C_A(nu_r) nu_r (Fossen 2011, §8.3).
        a = (law.M_A_sym @ np.array([ur, vr, wr, p, q, r])).tolist()
        a1, a2 = (a[0], a[1], a[2]), (a[3], a[4], a[5])
        f = _cross(a1, (p, q, r))
        g1 = _cross(a1, (ur, vr, wr))
        g2 = _cross(a2, (p, q, r))
        for i in range(3):
            F[i] += f[i]
            F[3 + i] += g1[i] + g2[i]

    if t.damping:
        # F_DL of Appendix A, each coefficient already times rho/2 l^k (docs/paper.md), in the
        # velocity relative to the water.
        u, v, w = ur, vr, wr
        c = law.dl
        va, wa, qa, ra = v * abs(v), w * abs(w), q * abs(q), r * abs(r)
        F[0] += c["X_vv"] * v * v + c["X_ww"] * w * w + c["X_qq"] * q * q + c["X_rr"] * r * r
        F[1] += c["Y_v"] * u * v + c["Y_vav"] * va + c["Y_r"] * u * r + c["Y_rar"] * ra
        F[2] += (
            c["Z_vv"] * v * v
            + c["Z_w"] * u * w
            + c["Z_waw"] * wa
            + c["Z_q"] * u * q
            + c["Z_qaq"] * qa
        )
        F[3] += c["K_v"] * u * v + c["K_r"] * u * r + c["K_rar"] * ra + c["K_p"] * u * p
        F[4] += (
            c["M_vv"] * v * v
            + c["M_w"] * u * w
            + c["M_waw"] * wa
            + c["M_q"] * u * q
            + c["M_qaq"] * qa
        )
        F[5] += c["N_v"] * u * v + c["N_vav"] * va + c["N_r"] * u * r + c["N_rar"] * ra

    if t.restoring:
        # Weight W at r_G and buoyancy B at r_B, both along NED z seen in the body frame,
        # (-s theta, c theta s phi, c theta c phi) = the third row of R: Appendix A's F_rest.
        if buoyancy is None:
            B, rB = law.B, law.r_B_t
        else:
            B, rB = float(buoyancy[0]), tuple(float(x) for x in buoyancy[1])
        W = law.W
        down = (float(R[2, 0]), float(R[2, 1]), float(R[2, 2]))
        fW = (W * down[0], W * down[1], W * down[2])
        fB = (-B * down[0], -B * down[1], -B * down[2])
        mW = _cross(law.r_G_t, fW)
        mB = _cross(rB, fB)
        for i in range(3):
            F[i] += fW[i] + fB[i]
            F[3 + i] += mW[i] + mB[i]

    if t.thrust:
        # X_thrust = sum X_Ti (along each thruster's axis), M_thrust and N_thrust with the
        # signs of Appendix A, about the body origin.
        lo, hi = law.n_min, law.n_max
        n_sat = [min(max(x, lo), hi) for x in (n.tolist() if isinstance(n, np.ndarray) else n)]
        X, M, N = _loads(law, ur, n_sat)  # eq. (10)'s advance ratio: speed through the water
        scale = [1.0] * 4 if thrust_scale is None else [float(x) for x in thrust_scale]
        axes = law.axes_t
        for i in range(4):
            xs = X[i] * scale[i]
            F[0] += xs * axes[i][0]
            F[1] += xs * axes[i][1]
            F[2] += xs * axes[i][2]
            F[4] += law.sign_M_t[i] * M[i] * scale[i]
            F[5] += law.sign_N_t[i] * N[i] * scale[i]

    if water is not None:
        # The added mass of the water's acceleration: M_A [v_c_dot; 0] (Fossen 2011, §8.3:
        # M_RB nu_dot + M_A nu_r_dot written as M nu_dot = ... + M_A nu_c_dot; M_A as in M).
        a0, a1, a2 = water.acceleration
        for i, row in enumerate(law.M_A_v_t):
            F[i] += row[0] * a0 + row[1] * a1 + row[2] * a2

    out = np.array(F)
    if wrench is not None:
        out += wrench
    return out


def body_acceleration(
    law: ForceLaw, nu: np.ndarray, R: np.ndarray, n: np.ndarray, **kwargs
) -> np.ndarray:
    """nu_dot = M^-1 F of eq. (1); keyword arguments as for `generalized_force`."""
    return law.M_inv @ generalized_force(law, nu, R, n, **kwargs)


def thrust_wrench(
    law: ForceLaw, u: float, n: np.ndarray, scale: np.ndarray | None = None
) -> np.ndarray:
    """F_thrust alone, about the body origin."""
    only = law.with_terms(
        coriolis=False, damping=False, restoring=False, thrust=True, added_mass_coriolis=False
    )
    return generalized_force(only, np.array([u, 0, 0, 0, 0, 0.0]), np.eye(3), n, thrust_scale=scale)


def rotor_rate(law: ForceLaw, n: np.ndarray, n_cmd: np.ndarray) -> np.ndarray:
    """dn/dt of the optional first-order rotor lag: (sat(n_cmd) - n) / tau."""
    return (saturate(law, n_cmd) - n) / law.rotor_tau


def thruster_site_wrenches(
    law: ForceLaw, u: float, n: np.ndarray, positions: np.ndarray
) -> tuple[np.ndarray, np.ndarray]:
    """Each thruster's load as a force at its site plus a free couple (body frame).

    The force is X_Ti along the thruster's axis, applied at `positions[i]`; the couple is
    what makes the moment about the body origin equal the paper's (0, sign_M M_Ti,
    sign_N N_Ti), since eq. (10)'s moments are not a force times a fixed lever arm.
    Returns (forces (4, 3), couples (4, 3))."""
    loads = thruster_loads(law, u, n)
    forces = loads[0][:, None] * law.thruster_axes
    paper_moments = np.zeros((4, 3))
    paper_moments[:, 1] = law.sign_M * loads[1]
    paper_moments[:, 2] = law.sign_N * loads[2]
    couples = paper_moments - np.cross(np.asarray(positions, dtype=float), forces)
    return forces, couples
