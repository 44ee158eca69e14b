"""Control surfaces and propellers of a `fossen`-family vehicle (docs/vehicles.md, "Fins and
propellers"): their forces from their positions (a fin's deflection in rad, a propeller's
speed in rev/s) and the flow, and the first-order servo that moves them.

A fin is a site with a rotation axis a (unit, body FRD), an area A, a lift slope CL_delta and a
drag slope CD_delta. Its zero-deflection chord lies along body x; a positive deflection delta
turns its leading edge about a by the right-hand rule, towards a x e_x, and the lift acts that
way. From the flow in the fin's plane (the plane normal to a), speed U_f^2 = |v_r|^2 -
(a . v_r)^2 with v_r the hull's velocity through the water at the body origin (Fossen 2021,
§8.4.2; PVS's `remus100.py`, which neglects the rotation's part omega x r at the fin):

    F = 1/2 rho U_f^2 A (CL_delta delta (a x e_x) - CD_delta delta^2 e_x),   moment r x F.

A propeller is a site on its axis a with diameter D, thrust and torque coefficients linear in
the advance ratio J = V_a / (n D) (Fossen 2021, §9.1), V_a = (1 - w) U with w the wake
fraction and U the vehicle's speed, and a thrust deduction t:

    T = rho D^4 (KT_0 |n| n + KT_J (V_a / D) |n|)  for n > 0,  rho D^4 KT_0 |n| n otherwise,
    Q = rho D^5 (KQ_0 |n| n + KQ_J (V_a / D) |n|)  likewise,

acting as the force (1 - t) T a at the site and the moment (r x a)(1 - t) T + k_Q Q a, k_Q the
share of the shaft torque the hull feels (PVS scales it by 1/10 to match experiments).

Each position is clamped to its limit where it acts (a position beyond it acts as the limit),
and its servo is first order: d(position)/dt = (command - clamp(position)) / T_servo.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from sim.dynamics import libm

EX = np.array([1.0, 0.0, 0.0])


@dataclass(frozen=True)
class Fin:
    """One control surface (module docstring): name, site, position (m) and rotation axis
    (unit) in the body frame, area (m^2), lift and drag slopes (1/rad, 1/rad^2), the angle
    limit (rad) and the servo's time constant (s)."""

    name: str
    site: str
    position_m: np.ndarray
    axis: np.ndarray
    area_m2: float
    lift_slope: float
    drag_slope: float
    limit_rad: float
    time_constant_s: float

    @property
    def limits(self) -> tuple[float, float]:
        return -self.limit_rad, self.limit_rad

    @property
    def unit(self) -> str:
        return "rad"


@dataclass(frozen=True)
class Propeller:
    """One propeller (module docstring): name, site, position (m) and axis (unit), diameter
    (m), the coefficients KT_0, KT_J = dKT/dJ, KQ_0, KQ_J, the wake fraction w and thrust
    deduction t, the hull's share k_Q of the torque, which speed the advance speed is made
    of ("ground": the speed over the ground |nu[:3]|, as PVS; "water": through the water),
    the speed limits (rev/s) and the servo's time constant (s)."""

    name: str
    site: str
    position_m: np.ndarray
    axis: np.ndarray
    diameter_m: float
    KT_0: float
    KT_J: float
    KQ_0: float
    KQ_J: float
    wake_fraction: float
    thrust_deduction: float
    torque_share: float
    advance_speed: str
    speed_limits_rps: tuple[float, float]
    time_constant_s: float

    @property
    def limits(self) -> tuple[float, float]:
        return self.speed_limits_rps

    @property
    def unit(self) -> str:
        return "rev/s"


def fin_force(fins: tuple[Fin, ...], delta: np.ndarray, nu_r: np.ndarray, rho: float):
    """The fins' force and moment (..., 6) about the body origin, N and N m, for deflections
    delta (..., F) in rad (clamped to each fin's limit) and the velocity through the water
    nu_r (..., 6)."""
    nu_r = np.asarray(nu_r, dtype=float)
    out = np.zeros(nu_r.shape)
    v = nu_r[..., :3]
    speed2 = np.einsum("...i,...i->...", v, v)
    for j, fin in enumerate(fins):
        d = np.clip(np.asarray(delta, dtype=float)[..., j], -fin.limit_rad, fin.limit_rad)
        along = v @ fin.axis
        q = 0.5 * rho * (speed2 - along**2) * fin.area_m2
        lift_dir = np.cross(fin.axis, EX)
        F = (q * fin.lift_slope * d)[..., None] * lift_dir - (q * fin.drag_slope * d**2)[
            ..., None
        ] * EX
        out[..., :3] += F
        out[..., 3:] += np.cross(fin.position_m, F)
    return out


def propeller_thrust_torque(p: Propeller, n: np.ndarray, advance_mps: np.ndarray):
    """(T, Q): the open-water thrust (N) and torque (N m) at speed n (rev/s, clamped to the
    limits) and advance speed V_a (m/s), the module docstring's linear-in-J law."""
    lo, hi = p.speed_limits_rps
    n = np.clip(np.asarray(n, dtype=float), lo, hi)
    D = p.diameter_m
    an = np.abs(n)
    ahead = n > 0.0
    j_term = np.where(ahead, (advance_mps / D) * an, 0.0)
    T = D**4 * (p.KT_0 * an * n + p.KT_J * j_term)
    Q = D**5 * (p.KQ_0 * an * n + p.KQ_J * j_term)
    return T, Q


def propeller_force(
    props: tuple[Propeller, ...], n: np.ndarray, nu: np.ndarray, nu_r: np.ndarray, rho: float
):
    """The propellers' force and moment (..., 6) about the body origin, N and N m, at speeds n
    (..., P) in rev/s, for the velocities over the ground nu and through the water nu_r."""
    nu = np.asarray(nu, dtype=float)
    nu_r = np.asarray(nu_r, dtype=float)
    out = np.zeros(nu.shape)
    for j, p in enumerate(props):
        v = nu[..., :3] if p.advance_speed == "ground" else nu_r[..., :3]
        U = np.sqrt(np.einsum("...i,...i->...", v, v))
        T, Q = propeller_thrust_torque(
            p, np.asarray(n, dtype=float)[..., j], (1.0 - p.wake_fraction) * U
        )
        thrust = rho * (1.0 - p.thrust_deduction) * T
        F = thrust[..., None] * p.axis
        out[..., :3] += F
        out[..., 3:] += np.cross(p.position_m, F) + (rho * p.torque_share * Q)[..., None] * p.axis
    return out


def servo_positions(
    start: np.ndarray, command: np.ndarray, limits: np.ndarray, tau_s: np.ndarray, elapsed_s
) -> np.ndarray:
    """The positions (K,) of first-order servos `elapsed_s` after `start`, held on `command`:
    the exact response clamp(c + (clamp(p0) - c) exp(-t / tau)) of d p / dt = (c - clamp(p)) /
    tau while within the limits (K, 2), and the limit once it is reached; tau = 0 follows the
    command at once (clamped)."""
    lo, hi = limits[:, 0], limits[:, 1]
    p0 = np.clip(start, lo, hi)
    lagged = tau_s > 0.0
    decay = libm.exp(-elapsed_s / np.where(lagged, tau_s, 1.0))
    p = np.where(lagged, command + (p0 - command) * decay, command)
    return np.clip(p, lo, hi)
