"""The navigation filter: where N vehicles are in the horizontal plane, from dead reckoning and
acoustic fixes, as an extended Kalman filter over arrays (docs/navigation.md).

States (per vehicle), `STATES`:

    x, y        the position, NED (m)
    k           the DVL's scale-factor error (reading = (1 + k) truth)
    gamma       the heading error of the dead-reckoned velocity (rad): the DVL's yaw
                misalignment to the compass minus the compass's heading bias; only this
                difference moves the position, so it is one state
    b_x, b_y    the DVL's velocity offsets on its x and y axes (m/s)

k, gamma and b are constants (no process noise): over a run of a minute in a basin they do not
change. The model, per control sample of length dt (`nav_predict`):

    a   = the horizontal part of R(phi, theta, psi) r,   r the DVL's bottom-track reading,
          R the attitude estimate (compass and gyros),
    M   = the horizontal rows, first two columns of R (what a DVL offset does),
    p[k] = p[k-1] + dt R2(gamma) (a_mean - M_mean b) / (1 + k) + w,   w ~ N(0, Q_p)

with the means of the previous and the current sample (the trapezoidal rule: a turn does not
bias the integration). Q_p is the caller's: the DVL's white noise and the compass's, as they
enter the increment (sim/run/parts/navigation.py). Without dead reckoning a = 0 and M = 0,
and Q_p is a random walk of the vehicle's speed.

Fixes (`nav_update_ranges`, `nav_update_usbl`): slant ranges to beacons, each a scalar update,
and a USBL's range and bearing, a 2-vector update; each innovation's normalised square
(NIS, nu^2 / S) is compared with the chi-square quantile of the gate probability
(`chi2_gate`) and a fix beyond it is rejected (innovation gating). P is updated in Joseph form.

Pure functions of arrays over vehicles, no simulator: the state is a `NavState` the caller
carries from sample to sample.

Limits (docs/navigation.md): small-angle attitude errors (the misalignment is applied as a
heading rotation, its coupling with roll and pitch of second order, 1e-4 of the speed at the
roll bias); the DVL's vertical offset and the inclinometer's noise are left out (their effect
on the horizontal velocity is below 1e-3 m/s at DUSAUV's pitch); a range closer than
`MIN_RANGE_M` to its beacon is not used (its direction is undefined); a filter whose error has
outgrown its own covariance rejects every fix at the gate and does not recover (the record
counts the rejections).
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from statistics import NormalDist

import numpy as np

STATES = ("x", "y", "k", "gamma", "b_x", "b_y")
N_STATES = len(STATES)
# A fix closer than this to its beacon or transceiver (m) is not used.
MIN_RANGE_M = 1e-3
# The rotation's derivative: d R2(g) / d g = J R2(g).
_J = np.array([[0.0, -1.0], [1.0, 0.0]])


def matmul(A: np.ndarray, B: np.ndarray) -> np.ndarray:
    """(N, i, k) the products A B of stacks of small matrices (N, i, j) and (N, j, k), summed
    over j in order with elementwise operations only: each vehicle's product is the same bit
    for bit whatever the batch and the arrays' layout (einsum and matmul choose kernels by
    shape and stride, whose sums may round differently)."""
    out = A[:, :, 0, None] * B[:, None, 0, :]
    for j in range(1, A.shape[2]):
        out = out + A[:, :, j, None] * B[:, None, j, :]
    return out


def matvec(A: np.ndarray, v: np.ndarray) -> np.ndarray:
    """(N, i) the products A v of (N, i, j) and (N, j), as `matmul`."""
    return matmul(A, v[:, :, None])[:, :, 0]


def transpose(A: np.ndarray) -> np.ndarray:
    """(N, j, i) the transposes of a stack (N, i, j)."""
    return np.swapaxes(A, 1, 2)


def chi2_gate(probability: float, dof: int) -> float:
    """The chi-square quantile of `probability` with `dof` (1 or 2) degrees of freedom: a
    fix whose NIS exceeds it is rejected. Closed forms: dof 1, the normal quantile of
    (1 + p) / 2 squared; dof 2, -2 ln(1 - p)."""
    if not 0.0 < probability < 1.0:
        raise ValueError(f"`probability` must be in (0, 1); got {probability}")
    if dof == 1:
        return NormalDist().inv_cdf((1.0 + probability) / 2.0) ** 2
    if dof == 2:
        return -2.0 * math.log1p(-probability)
    raise ValueError(f"`dof` must be 1 or 2; got {dof}")


@dataclass(frozen=True)
class NavState:
    """The filter of N vehicles: estimates `x` (N, 6) in `STATES` order, covariance `P`
    (N, 6, 6), and the previous sample's dead-reckoning inputs `a_prev` (N, 2) and `M_prev`
    (N, 2, 2) for the trapezoidal rule (None before the first prediction)."""

    x: np.ndarray
    P: np.ndarray
    a_prev: np.ndarray | None = None
    M_prev: np.ndarray | None = None

    @property
    def n_vehicles(self) -> int:
        return self.x.shape[0]

    def position_sd(self) -> np.ndarray:
        """(N, 2) the 1-sigma of x and y (m)."""
        return np.sqrt(np.maximum(self.P[:, [0, 1], [0, 1]], 0.0))

    def position_corr(self) -> np.ndarray:
        """(N,) the correlation of the x and y errors (0 where either sigma is 0)."""
        sd = self.position_sd()
        den = sd[:, 0] * sd[:, 1]
        safe = np.where(den > 0, den, 1.0)
        return np.where(den > 0, self.P[:, 0, 1] / safe, 0.0)


def nav_init(position: np.ndarray, sigma: np.ndarray) -> NavState:
    """The filter at the start: position (N, 2) estimates, the others 0, and a diagonal
    covariance with the 1-sigma `sigma` (N, 6) (or (6,)) of each state."""
    position = np.asarray(position, dtype=float)
    n = position.shape[0]
    x = np.zeros((n, N_STATES))
    x[:, :2] = position
    sig = np.broadcast_to(np.asarray(sigma, dtype=float), (n, N_STATES))
    P = np.zeros((n, N_STATES, N_STATES))
    P[:, np.arange(N_STATES), np.arange(N_STATES)] = sig**2
    return NavState(x, P)


def _rot(gamma: np.ndarray) -> np.ndarray:
    """(N, 2, 2) rotations by gamma (N,)."""
    c, s = np.cos(gamma), np.sin(gamma)
    return np.stack([np.stack([c, -s], axis=-1), np.stack([s, c], axis=-1)], axis=-2)


def dr_velocity(x: np.ndarray, a: np.ndarray, M: np.ndarray) -> np.ndarray:
    """(N, 2) the dead-reckoned NED velocity R2(gamma) (a - M b) / (1 + k) of the estimates
    x (N, 6) for the inputs a (N, 2), M (N, 2, 2)."""
    w = a - matvec(M, x[:, 4:6])
    return matvec(_rot(x[:, 3]), w) / (1.0 + x[:, 2])[:, None]


def nav_predict(
    state: NavState,
    a: np.ndarray,
    M: np.ndarray,
    Q_p: np.ndarray,
    dt: float,
    *,
    active: np.ndarray | None = None,
) -> NavState:
    """The state one sample of `dt` later, from the dead-reckoning inputs of this sample,
    a (N, 2) and M (N, 2, 2), and the previous sample's (kept in `state`); Q_p (N, 2, 2) is
    the position's process noise over the sample. The first call only records the inputs.
    `active` (N,) bool: the vehicles that move on (the others keep their state)."""
    a = np.asarray(a, dtype=float)
    M = np.asarray(M, dtype=float)
    if state.a_prev is None or state.M_prev is None:
        return NavState(state.x, state.P, a.copy(), M.copy())
    x, P = state.x, state.P
    n = x.shape[0]
    a_mean = 0.5 * (state.a_prev + a)
    M_mean = 0.5 * (state.M_prev + M)
    g = dr_velocity(x, a_mean, M_mean)
    scale = 1.0 + x[:, 2]
    F = np.broadcast_to(np.eye(N_STATES), (n, N_STATES, N_STATES)).copy()
    F[:, 0:2, 2] = -dt * g / scale[:, None]
    F[:, 0, 3] = -dt * g[:, 1]  # dt J g
    F[:, 1, 3] = dt * g[:, 0]
    F[:, 0:2, 4:6] = -dt * matmul(_rot(x[:, 3]), M_mean) / scale[:, None, None]
    x_new = x.copy()
    x_new[:, 0:2] += dt * g
    P_new = matmul(matmul(F, P), transpose(F))
    P_new[:, 0:2, 0:2] += Q_p
    P_new = 0.5 * (P_new + np.swapaxes(P_new, 1, 2))
    if active is not None:
        keep = ~np.asarray(active, dtype=bool)
        x_new[keep], P_new[keep] = x[keep], P[keep]
    return NavState(x_new, P_new, a.copy(), M.copy())


def _joseph(P: np.ndarray, K: np.ndarray, H: np.ndarray, R: np.ndarray) -> np.ndarray:
    """(N, 6, 6) (I - K H) P (I - K H)^T + K R K^T for K (N, 6, m), H (N, m, 6), R (N, m, m)."""
    n = P.shape[0]
    A = np.broadcast_to(np.eye(N_STATES), (n, N_STATES, N_STATES)) - matmul(K, H)
    out = matmul(matmul(A, P), transpose(A)) + matmul(matmul(K, R), transpose(K))
    return 0.5 * (out + np.swapaxes(out, 1, 2))


@dataclass(frozen=True)
class Update:
    """What an update did, per vehicle and value: `nis` (N, m) (NaN where nothing came),
    `accepted` (N, m) and `rejected` (N, m) by the gate."""

    nis: np.ndarray
    accepted: np.ndarray
    rejected: np.ndarray


def nav_update_ranges(
    state: NavState,
    beacons: np.ndarray,
    z: np.ndarray,
    ranges: np.ndarray,
    valid: np.ndarray,
    variance: np.ndarray,
    gate: float,
) -> tuple[NavState, Update]:
    """Slant ranges (N, B) to the beacons (B, 3) (NED m) from vehicles at depth z (N,) (the
    depth sensor's), each with its `variance` (N, B) (m^2), where `valid` (N, B): one scalar
    update per beacon in order, gated at NIS <= `gate`."""
    x, P = state.x.copy(), state.P.copy()
    n, nb = ranges.shape
    nis = np.full((n, nb), np.nan)
    accepted = np.zeros((n, nb), dtype=bool)
    for j in range(nb):
        d = np.stack([x[:, 0] - beacons[j, 0], x[:, 1] - beacons[j, 1], z - beacons[j, 2]], 1)
        rho = np.sqrt(np.sum(d**2, axis=1))
        use = valid[:, j] & (rho > MIN_RANGE_M)
        if not use.any():
            continue
        safe = np.where(use, rho, 1.0)
        H = np.zeros((n, 1, N_STATES))
        H[:, 0, 0], H[:, 0, 1] = d[:, 0] / safe, d[:, 1] / safe
        R = variance[:, j].reshape(n, 1, 1)
        S = matmul(matmul(H, P), transpose(H)) + R
        S = np.maximum(S, 1e-300)
        nu = ranges[:, j] - rho
        q = nu**2 / S[:, 0, 0]
        nis[:, j] = np.where(use, q, np.nan)
        ok = use & (q <= gate)
        accepted[:, j] = ok
        if not ok.any():
            continue
        K = matmul(P, transpose(H)) / S
        x_new = x + K[:, :, 0] * nu[:, None]
        P_new = _joseph(P, K, H, R)
        x = np.where(ok[:, None], x_new, x)
        P = np.where(ok[:, None, None], P_new, P)
    rejected = ~np.isnan(nis) & ~accepted
    return NavState(x, P, state.a_prev, state.M_prev), Update(nis, accepted, rejected)


def nav_update_usbl(
    state: NavState,
    site: np.ndarray,
    z: np.ndarray,
    fix: np.ndarray,
    valid: np.ndarray,
    variance: np.ndarray,
    gate: float,
) -> tuple[NavState, Update]:
    """USBL fixes (N, 2) [slant range (m), bearing (rad, from north toward east)] from the
    transceiver at `site` (3,) of vehicles at depth z (N,), their variances (N, 2), where
    `valid` (N,): one 2-vector update each, gated at NIS <= `gate` (2 degrees of freedom)."""
    x, P = state.x, state.P
    n = x.shape[0]
    dx, dy, dz = x[:, 0] - site[0], x[:, 1] - site[1], z - site[2]
    horizontal2 = dx**2 + dy**2
    rho = np.sqrt(horizontal2 + dz**2)
    use = np.asarray(valid, dtype=bool) & (np.sqrt(horizontal2) > MIN_RANGE_M)
    safe_rho = np.where(use, rho, 1.0)
    safe_h2 = np.where(use, horizontal2, 1.0)
    H = np.zeros((n, 2, N_STATES))
    H[:, 0, 0], H[:, 0, 1] = dx / safe_rho, dy / safe_rho
    H[:, 1, 0], H[:, 1, 1] = -dy / safe_h2, dx / safe_h2
    R = np.zeros((n, 2, 2))
    R[:, 0, 0], R[:, 1, 1] = variance[:, 0], variance[:, 1]
    nu = np.stack([fix[:, 0] - rho, _wrap(fix[:, 1] - np.arctan2(dy, dx))], axis=1)
    S = matmul(matmul(H, P), transpose(H)) + R
    det = S[:, 0, 0] * S[:, 1, 1] - S[:, 0, 1] * S[:, 1, 0]
    safe_det = np.where(use & (det > 0), det, 1.0)
    S_inv = (
        np.stack(
            [np.stack([S[:, 1, 1], -S[:, 0, 1]], -1), np.stack([-S[:, 1, 0], S[:, 0, 0]], -1)], -2
        )
        / safe_det[:, None, None]
    )
    q = np.sum(nu * matvec(S_inv, nu), axis=1)
    nis = np.where(use, q, np.nan)
    ok = use & (det > 0) & (q <= gate)
    K = matmul(matmul(P, transpose(H)), S_inv)
    x_new = x + matvec(K, nu)
    P_new = _joseph(P, K, H, R)
    x = np.where(ok[:, None], x_new, x)
    P = np.where(ok[:, None, None], P_new, P)
    update = Update(nis[:, None], ok[:, None], (use & ~ok)[:, None])
    return NavState(x, P, state.a_prev, state.M_prev), update


def _wrap(angle: np.ndarray) -> np.ndarray:
    """Angles in (-pi, pi]."""
    a = np.remainder(np.asarray(angle, dtype=float) + math.pi, 2.0 * math.pi) - math.pi
    return np.where(a == -math.pi, math.pi, a)


def nees(state: NavState, truth: np.ndarray) -> np.ndarray:
    """(N,) the normalised estimation error squared of the position, e^T P_xy^-1 e, for the
    true positions (N, 2) (NaN where P_xy is singular)."""
    e = np.asarray(truth, dtype=float) - state.x[:, :2]
    Pxy = state.P[:, :2, :2]
    det = Pxy[:, 0, 0] * Pxy[:, 1, 1] - Pxy[:, 0, 1] ** 2
    safe = np.where(det > 0, det, 1.0)
    q = (Pxy[:, 1, 1] * e[:, 0] ** 2 - 2 * Pxy[:, 0, 1] * e[:, 0] * e[:, 1]) + Pxy[:, 0, 0] * e[
        :, 1
    ] ** 2
    return np.where(det > 0, q / safe, np.nan)
