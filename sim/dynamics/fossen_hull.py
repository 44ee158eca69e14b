"""The hull terms of a slender (torpedo-shaped) vehicle in Fossen's matrix model, as Fossen
(2021, §8.4.2) writes them for the REMUS 100 and PVS's `remus100.py` uses them (the `fossen`
family; docs/vehicles.md, "REMUS 100"). Each term is switched on by its table in the vehicle
file and parameterised by it:

- `LiftDrag`: the hull as a wing of span b and area S at the angle of attack
  alpha = atan2(w_r, u_r) (Beard & McLain 2012, in Fossen 2021 §8.4.2): CL = CL_alpha alpha
  with CL_alpha = pi A / (1 + sqrt(1 + (A/2)^2)) and A = b^2 / S the aspect ratio, CD = CD_0 +
  CL^2 / (pi e A) with e Oswald's efficiency; lift and drag 1/2 rho U_r^2 S C act against the
  flow and are turned into the body frame by alpha.
- `CrossFlow`: strip theory's cross-flow drag in sway and yaw (Fossen 2021, §6.6.2): strips of
  width dx at x_i from -L/2 to L/2, each with the 2-D drag coefficient Cd_2D (Hoerner's curve at
  B / 2T), the relative sway velocity v_r + x_i r of the strip squared.
- `LowSpeedDamping`: a diagonal linear damping set by time constants (surge, sway, heave, yaw:
  D_ii = M_ii / T_i) and damping ratios (roll, pitch: D_ii = 2 zeta_i omega_i M_ii, omega_i the
  natural frequency of the restoring moment), the entries named in `faded` multiplied by
  exp(-rate U_r) so that they vanish at speed, where the quadratic terms take over.

Pure functions over one vehicle's arrays or over leading axes (N vehicles); no MuJoCo.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from sim.dynamics import libm


@dataclass(frozen=True)
class LiftDrag:
    """The hull's lift and drag with the angle of attack: span b (m, the hull's diameter for
    a body of revolution), area S (m^2), the parasitic drag coefficient CD_0 at alpha = 0,
    Oswald's efficiency e and the water's density rho (kg/m^3)."""

    span_m: float
    area_m2: float
    CD_0: float
    oswald: float
    rho: float

    @property
    def aspect_ratio(self) -> float:
        return self.span_m**2 / self.area_m2

    @property
    def lift_slope(self) -> float:
        """CL_alpha (1/rad) of a finite wing of aspect ratio A (Fossen 2021, eq. 8.221)."""
        A = self.aspect_ratio
        return math.pi * A / (1.0 + math.sqrt(1.0 + (A / 2.0) ** 2))


def lift_drag_force(p: LiftDrag, nu_r: np.ndarray) -> np.ndarray:
    """The hull's lift and drag (..., 6) in N (surge and heave; no moment), from the velocity
    through the water nu_r (..., 6): with alpha = atan2(w_r, u_r) and U_r = |nu_r[:3]|,

        X = -cos(alpha) F_drag + sin(alpha) F_lift,   Z = -sin(alpha) F_drag - cos(alpha) F_lift,

    F = 1/2 rho U_r^2 S C for the drag and lift coefficients of `LiftDrag`."""
    nu_r = np.asarray(nu_r, dtype=float)
    u, w = nu_r[..., 0], nu_r[..., 2]
    alpha = np.arctan2(w, u)
    U2 = nu_r[..., 0] ** 2 + nu_r[..., 1] ** 2 + nu_r[..., 2] ** 2
    A = p.aspect_ratio
    CL = p.lift_slope * alpha
    CD = p.CD_0 + CL**2 / (math.pi * p.oswald * A)
    q = 0.5 * p.rho * U2 * p.area_m2
    drag, lift = q * CD, q * CL
    out = np.zeros(nu_r.shape)
    out[..., 0] = np.cos(alpha) * (-drag) - np.sin(alpha) * (-lift)
    out[..., 2] = np.sin(alpha) * (-drag) + np.cos(alpha) * (-lift)
    return out


@dataclass(frozen=True)
class CrossFlow:
    """Strip theory's cross-flow drag: the hull's length L, draft T (m), the 2-D drag
    coefficient Cd_2D of its section, the strips' stations x_i (m, body x) and width dx (m),
    and the water's density rho (kg/m^3)."""

    draft_m: float
    Cd_2D: float
    stations_m: np.ndarray
    strip_m: float
    rho: float


def hoerner_coefficient(beam_m: float, draft_m: float, table_ratio, table_cd) -> float:
    """Hoerner's 2-D cross-flow drag coefficient at B / (2 T), linear between the curve's
    digitised points (`table_ratio` increasing) and constant beyond its ends (numpy.interp)."""
    return float(np.interp(beam_m / (2.0 * draft_m), table_ratio, table_cd))


def cross_flow_stations(length_m: float, strips: int, closed: bool) -> tuple[np.ndarray, float]:
    """The strips' stations and width: `strips` strips of width L / strips, at the stations
    -L/2 + i L / strips, i = 0 .. strips - 1, or i = 0 .. strips (`closed`: both ends, one
    station more than strips, as PVS's `crossFlowDrag` sums them)."""
    dx = length_m / strips
    count = strips + 1 if closed else strips
    return -length_m / 2.0 + dx * np.arange(count), dx


def cross_flow_force(p: CrossFlow, nu_r: np.ndarray) -> np.ndarray:
    """The cross-flow drag (..., 6) in N and N m, sway and yaw (Fossen 2021, eq. 6.127):

        Y = -1/2 rho T Cd_2D sum_i |v_r + x_i r| (v_r + x_i r) dx,   N = the same with x_i.

    nu_r (..., 6) is the velocity through the water."""
    nu_r = np.asarray(nu_r, dtype=float)
    v, r = nu_r[..., 1:2], nu_r[..., 5:6]
    x = np.asarray(p.stations_m, dtype=float)
    rel = v + x * r
    ucf = np.abs(rel) * rel
    k = -0.5 * p.rho * p.draft_m * p.Cd_2D * p.strip_m
    out = np.zeros(nu_r.shape)
    out[..., 1] = k * ucf.sum(axis=-1)
    out[..., 5] = k * (x * ucf).sum(axis=-1)
    return out


@dataclass(frozen=True)
class LowSpeedDamping:
    """A diagonal linear damping (6,), N s/m and N m s/rad, whose entries `faded` (6,, bool)
    fade with the speed through the water as exp(-fade_rate U_r) (fade_rate in s/m)."""

    diagonal: np.ndarray
    faded: np.ndarray
    fade_rate_s_per_m: float


def low_speed_damping_diagonal(
    M: np.ndarray,
    time_constants_s: dict[int, float],
    damping_ratios: dict[int, float],
    restoring_stiffness: dict[int, float],
) -> np.ndarray:
    """The diagonal (6,) of D from the system inertia M (6, 6): M_ii / T_i for the entries of
    `time_constants_s`, 2 zeta_i omega_i M_ii for those of `damping_ratios`, with omega_i =
    sqrt(G_ii / M_ii) the natural frequency of the restoring stiffness G_ii (N m/rad: W BG_z in
    roll and pitch). Indices 0..5 are surge .. yaw."""
    d = np.zeros(6)
    for i, T in time_constants_s.items():
        d[i] = M[i, i] / T
    for i, zeta in damping_ratios.items():
        omega = math.sqrt(restoring_stiffness[i] / M[i, i])
        d[i] = M[i, i] * 2.0 * zeta * omega
    return d


def low_speed_damping_force(p: LowSpeedDamping, nu_r: np.ndarray) -> np.ndarray:
    """-D(U_r) nu_r (..., 6) in N and N m: D's faded entries times exp(-fade_rate U_r), U_r the
    speed through the water |nu_r[:3]|."""
    nu_r = np.asarray(nu_r, dtype=float)
    U_r = np.sqrt(nu_r[..., 0] ** 2 + nu_r[..., 1] ** 2 + nu_r[..., 2] ** 2)
    fade = libm.exp(-p.fade_rate_s_per_m * U_r)[..., None]
    d = np.where(p.faded, p.diagonal * fade, p.diagonal)
    return -d * nu_r


@dataclass(frozen=True)
class HullTerms:
    """The slender hull's terms a vehicle file switches on (None: off)."""

    lift_drag: LiftDrag | None = None
    cross_flow: CrossFlow | None = None
    low_speed_damping: LowSpeedDamping | None = None

    @property
    def any(self) -> bool:
        return any(t is not None for t in (self.lift_drag, self.cross_flow, self.low_speed_damping))


NO_HULL = HullTerms()


def hull_force(h: HullTerms, nu_r: np.ndarray) -> np.ndarray:
    """The sum (..., 6) of the hull terms that are on, in N and N m."""
    nu_r = np.asarray(nu_r, dtype=float)
    out = np.zeros(nu_r.shape)
    if h.lift_drag is not None:
        out = out + lift_drag_force(h.lift_drag, nu_r)
    if h.cross_flow is not None:
        out = out + cross_flow_force(h.cross_flow, nu_r)
    if h.low_speed_damping is not None:
        out = out + low_speed_damping_force(h.low_speed_damping, nu_r)
    return out
