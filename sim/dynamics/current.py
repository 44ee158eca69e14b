"""The water's motion: a current field c(z, t) = f(z) b(t) in NED, as pure numbers (no MuJoCo).

- **b(t)**, the base velocity (NED, m/s): constant, or with a first-order Gauss-Markov
  variation of its horizontal speed and direction (each an Ornstein-Uhlenbeck process with a
  time constant and a stationary standard deviation, started at the given value), drawn from
  its own seeded generator and discretised exactly at the control sample h:
  d[k+1] = a d[k] + sigma sqrt(1 - a^2) xi[k], a = exp(-h/tau). Between samples b is linear in
  time, so that its rate (b[k+1] - b[k]) / h is defined and constant over each sample.
- **f(z)**, the depth profile (dimensionless, z the NED depth of the body origin, m): uniform
  (f = 1), a linear shear f = 1 + k (z - z_ref), or a table of factors at increasing depths,
  piecewise linear and constant beyond its ends.

The force law (sim/dynamics/hydro.py) takes the water at the vehicle in the body frame
(`hydro.Water`): v_c = R^T c and its time derivative along the vehicle's path,
R^T c_dot - omega x v_c, with c_dot = f(z) b_dot(t) + f'(z) z_dot b(t). `water` computes it
from the per-sample inputs (b at the sample start, its rate, the sample start time) at any
time and depth, which is what both physics paths do at every RK4 stage (the plugin's C
mirror is sim/dynamics/native/current.c) and what the scipy reference does at every call.
"""

from __future__ import annotations

import bisect
import itertools
import math
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from sim.dynamics.hydro import Water

PROFILE_KINDS = ("uniform", "linear", "table")
# The per-sample input block (the plugin's userdata `current` slot): b at the sample start
# (3, NED m/s), its rate over the sample (3, NED m/s^2), the sample's start time (s).
INPUT_SIZE = 7


@dataclass(frozen=True)
class Profile:
    """f(z), the factor on the base velocity at NED depth z (m).

    kind "uniform": f = 1; "linear": f = 1 + shear_per_m (z - z_ref_m) (a reversal where it is
    negative); "table": piecewise linear through (depths_m[i], factors[i]), depths strictly
    increasing, constant beyond the first and last depth."""

    kind: str = "uniform"
    shear_per_m: float = 0.0
    z_ref_m: float = 0.0
    depths_m: tuple[float, ...] = (0.0,)
    factors: tuple[float, ...] = (1.0,)

    def __post_init__(self) -> None:
        if self.kind not in PROFILE_KINDS:
            raise ValueError(f"profile kind must be one of {PROFILE_KINDS}; got {self.kind!r}")
        d, f = self.depths_m, self.factors
        if len(d) != len(f) or not d:
            raise ValueError("a profile table needs as many factors as depths, at least one")
        if any(not b > a for a, b in itertools.pairwise(d)):
            raise ValueError("profile depths must increase")

    @property
    def code(self) -> int:
        """The plugin's numeric `auvsim.current.profile`: 0 uniform, 1 linear, 2 table."""
        return PROFILE_KINDS.index(self.kind)

    def factor(self, z: float) -> tuple[float, float]:
        """(f(z), df/dz). The table's slope is that of the piece z lies in (right-continuous
        at a node); 0 beyond its ends."""
        if self.kind == "uniform":
            return 1.0, 0.0
        if self.kind == "linear":
            k = self.shear_per_m
            return 1.0 + k * (z - self.z_ref_m), k
        d, f = self.depths_m, self.factors
        if z <= d[0]:
            return f[0], 0.0
        if z >= d[-1]:
            return f[-1], 0.0
        i = bisect.bisect_right(d, z) - 1  # d[i] <= z < d[i + 1]
        s = (f[i + 1] - f[i]) / (d[i + 1] - d[i])
        return f[i] + s * (z - d[i]), s


@dataclass(frozen=True)
class Variation:
    """First-order Gauss-Markov variation of the base velocity's horizontal speed and
    direction: each deviation is an Ornstein-Uhlenbeck process with time constant tau (s) and
    stationary standard deviation std, starting at 0 (the field's given value). A standard
    deviation of 0 switches that one off (its time constant may then be None)."""

    speed_std_mps: float
    speed_tau_s: float | None
    direction_std_rad: float
    direction_tau_s: float | None
    seed: int

    def __post_init__(self) -> None:
        for std, tau in (
            (self.speed_std_mps, self.speed_tau_s),
            (self.direction_std_rad, self.direction_tau_s),
        ):
            if std < 0.0 or (std > 0.0 and not (tau is not None and tau > 0.0)):
                raise ValueError("a variation needs std >= 0, and a time constant > 0 if std > 0")


@dataclass(frozen=True)
class Change:
    """A change of the current's horizontal speed and direction: from `t_s` (s) each moves
    towards its new value (m/s; rad, where the water goes to) as a first-order response of
    time constant `tau_s` (s; 0: at once), as MSS's SIMremus100ALOS turns and strengthens its
    current. A direction turns the short way round."""

    t_s: float
    speed_mps: float
    direction_rad: float
    tau_s: float


def changed_polar(
    speed_mps: float, direction_rad: float, changes: tuple[Change, ...], t: float
) -> tuple[float, float]:
    """(speed, direction) at time t of a current that starts at (speed_mps, direction_rad)
    and follows `changes` (in time order), each the first-order response from the value its
    start finds: exact at any t."""
    s, d = speed_mps, direction_rad
    for j, c in enumerate(changes):
        if t <= c.t_s:
            break
        end = changes[j + 1].t_s if j + 1 < len(changes) else math.inf
        held = min(t, end) - c.t_s
        decay = math.exp(-held / c.tau_s) if c.tau_s > 0.0 else 0.0
        target_d = d + (math.remainder(c.direction_rad - d, 2.0 * math.pi))
        s = c.speed_mps + (s - c.speed_mps) * decay
        d = target_d + (d - target_d) * decay
    return s, d


@dataclass(frozen=True)
class CurrentField:
    """c(z, t) = f(z) b(t): the base velocity at t = 0 (NED, m/s), its depth profile, its
    optional variation and its scheduled changes."""

    velocity_ned: tuple[float, float, float]
    profile: Profile = Profile()
    variation: Variation | None = None
    changes: tuple[Change, ...] = ()

    @property
    def steady(self) -> bool:
        """Whether b is constant in time."""
        return self.variation is None and not self.changes

    @property
    def uniform(self) -> bool:
        """Whether f = 1 at every depth."""
        return self.profile.kind == "uniform"


def polar_velocity(speed_mps: float, direction_rad: float, down_mps: float = 0.0):
    """The NED velocity of a horizontal speed toward a direction (rad clockwise from north,
    where the water goes to), plus a vertical component."""
    return (
        speed_mps * math.cos(direction_rad),
        speed_mps * math.sin(direction_rad),
        down_mps,
    )


class BaseProcess:
    """b(t_k) at the control samples t_k = k h, k = 0, 1, 2, ...: `next()` returns b_k (NED,
    (3,)) and moves on to k + 1. Deterministic: with a variation, every step draws two
    standard normals (speed, then direction) from the variation's own seeded generator, even
    where a standard deviation is 0, so that switching one on leaves the other's draws."""

    def __init__(self, field: CurrentField, sample_s: float) -> None:
        if not sample_s > 0.0:
            raise ValueError(f"`sample_s` must be > 0; got {sample_s}")
        self.field = field
        self.sample_s = sample_s
        north, east, down = (float(x) for x in field.velocity_ned)
        self._steady = np.array([north, east, down])
        var = field.variation
        self._rng = None if var is None else np.random.default_rng(var.seed)
        self._changes = field.changes
        self._k = 0
        self._speed0 = math.hypot(north, east)
        self._direction0 = math.atan2(east, north)
        self._down = down
        if var is not None:
            self._a, self._q = [], []
            for std, tau in (
                (var.speed_std_mps, var.speed_tau_s),
                (var.direction_std_rad, var.direction_tau_s),
            ):
                a = math.exp(-sample_s / tau) if std > 0.0 and tau is not None else 0.0
                self._a.append(a)
                self._q.append(std * math.sqrt(1.0 - a * a) if std > 0.0 else 0.0)
            self._dev = [0.0, 0.0]

    def next(self) -> np.ndarray:
        if self._rng is None and not self._changes:
            return self._steady.copy()
        speed, direction = self._speed0, self._direction0
        if self._changes:
            t = self._k * self.sample_s
            self._k += 1
            speed, direction = changed_polar(speed, direction, self._changes, t)
            if self._rng is None:
                return np.array(polar_velocity(speed, direction, self._down))
        speed = max(0.0, speed + self._dev[0])
        b = np.array(polar_velocity(speed, direction + self._dev[1], self._down))
        xi = self._rng.standard_normal(2)
        self._dev = [self._a[j] * self._dev[j] + self._q[j] * float(xi[j]) for j in range(2)]
        return b

    def knots(self, count: int) -> np.ndarray:
        """The next `count` values of b, (count, 3)."""
        return np.array([self.next() for _ in range(count)])


def sample_inputs(b_start: np.ndarray, b_end: np.ndarray, t_start: float, sample_s: float):
    """The per-sample input block (INPUT_SIZE): b at the sample start, its rate over the
    sample (b_end - b_start) / sample_s, the sample start time."""
    rate = (np.asarray(b_end, dtype=float) - np.asarray(b_start, dtype=float)) / sample_s
    return np.concatenate([np.asarray(b_start, dtype=float), rate, [float(t_start)]])


def water_at(
    profile: Profile, inputs: Sequence[float], t: float, z: float, z_dot: float
) -> tuple[tuple[float, float, float], tuple[float, float, float]]:
    """(c, c_dot) in NED at time t and depth z for the vehicle's depth rate z_dot:
    b = b0 + rate (t - t0), c = f(z) b, c_dot = f(z) rate + f'(z) z_dot b (the water's
    acceleration along the vehicle's path). `inputs` is the per-sample block."""
    b0x, b0y, b0z, rx, ry, rz, t0 = (float(x) for x in inputs[:INPUT_SIZE])
    dt = t - t0
    bx, by, bz = b0x + rx * dt, b0y + ry * dt, b0z + rz * dt
    f, df = profile.factor(z)
    g = df * z_dot
    c = (f * bx, f * by, f * bz)
    c_dot = (f * rx + g * bx, f * ry + g * by, f * rz + g * bz)
    return c, c_dot


def water_in_body(c, c_dot, R, omega) -> Water:
    """The water at the vehicle in the body frame: v_c = R^T c and its derivative
    R^T c_dot - omega x v_c (R body-to-NED as rows, omega = [p, q, r])."""
    r0, r1, r2 = R[0], R[1], R[2]
    vc = tuple(float(r0[j] * c[0] + r1[j] * c[1] + r2[j] * c[2]) for j in range(3))
    rc = tuple(float(r0[j] * c_dot[0] + r1[j] * c_dot[1] + r2[j] * c_dot[2]) for j in range(3))
    p, q, r = (float(x) for x in omega)
    oxv = (q * vc[2] - r * vc[1], r * vc[0] - p * vc[2], p * vc[1] - q * vc[0])
    return Water(velocity=vc, acceleration=(rc[0] - oxv[0], rc[1] - oxv[1], rc[2] - oxv[2]))


def water(
    profile: Profile,
    inputs: Sequence[float],
    t: float,
    z: float,
    z_dot: float,
    R,
    omega,
) -> Water:
    """`water_in_body(*water_at(...))`: what the force law takes at a stage."""
    c, c_dot = water_at(profile, inputs, t, z, z_dot)
    return water_in_body(c, c_dot, R, omega)


@dataclass(frozen=True, eq=False)
class CurrentHistory:
    """A current as the physics paths see it over a run: the profile and the base velocity's
    knots b_k at t_k = k h (linear in between), for the scipy reference. `of` draws the knots
    with the same `BaseProcess` as the runner, so both integrate the same field."""

    profile: Profile
    sample_s: float
    knots: np.ndarray  # (K, 3) b_k, K >= 1; constant after the last

    @classmethod
    def of(cls, field: CurrentField, sample_s: float, samples: int) -> CurrentHistory:
        """The knots b_0 ... b_samples (a steady field: b_0 alone)."""
        count = 1 if field.steady else samples + 1
        return cls(field.profile, sample_s, BaseProcess(field, sample_s).knots(count))

    @property
    def times(self) -> np.ndarray:
        return np.arange(self.knots.shape[0]) * self.sample_s

    def inputs(self, k: int) -> np.ndarray:
        """The input block of sample k (after the last knot: b held constant)."""
        K = self.knots.shape[0]
        k = min(max(k, 0), K - 1)
        end = self.knots[k + 1] if k + 1 < K else self.knots[k]
        return sample_inputs(self.knots[k], end, k * self.sample_s, self.sample_s)
