"""An independent reference: eq. (1)-(3) integrated by scipy's `solve_ivp`, no MuJoCo.

Its only purpose is to verify the MuJoCo path (tests/dynamics/test_reference.py). It calls the same
force law (`sim.dynamics.hydro`) but does its own kinematics: Euler angles through J1 and J2 of
Appendix A, where MuJoCo integrates a quaternion. The propeller command is piecewise
constant; integration restarts at every change so the adaptive steps never straddle one.

With a current (`CurrentHistory`, sim/dynamics/current.py) the force law gets the water at
the vehicle at every call, from the same per-sample inputs the physics paths take, evaluated
at the call's time and depth; a varying current's base velocity has a kink at every control
sample, so integration restarts there too.
"""

from __future__ import annotations

import itertools
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np
from scipy.integrate import solve_ivp

from sim.dynamics.current import CurrentHistory, Profile, water
from sim.dynamics.hydro import ForceLaw, body_acceleration, rotor_rate, saturate
from sim.dynamics.kinematics import euler_rate_matrix, rotation_ned

# Two segment edges closer than this (s) are one: sample times k h and command times differ
# by rounding only.
_SAME_TIME_S = 1e-9


@dataclass(frozen=True)
class ReferenceResult:
    t: np.ndarray  # (N,)
    eta: np.ndarray  # (N, 6) NED position (m), zyx Euler angles (rad)
    nu: np.ndarray  # (N, 6) body velocity
    n: np.ndarray  # (N, 4) propeller speeds acting
    nfev: int


def state_derivative(
    law: ForceLaw,
    y: np.ndarray,
    n_cmd: np.ndarray,
    wrench: np.ndarray | None = None,
    *,
    t: float = 0.0,
    current: tuple[Profile, np.ndarray] | None = None,
) -> np.ndarray:
    """dy/dt for y = [eta (6), nu (6)] plus the four propeller speeds when there is rotor lag.

    `current` = (profile, the sample's input block) puts the vehicle in a current at time t;
    nu stays the absolute body velocity, so the position integrates J1 nu."""
    eta, nu = y[:6], y[6:12]
    phi, theta, psi = eta[3], eta[4], eta[5]
    J1 = rotation_ned(phi, theta, psi)
    if law.rotor_tau > 0.0:
        n = y[12:16]
    else:
        n = saturate(law, n_cmd)
    dy = np.empty_like(y)
    dy[:3] = J1 @ nu[:3]
    dy[3:6] = euler_rate_matrix(phi, theta) @ nu[3:6]
    wet = None
    if current is not None:
        z_dot = float(dy[2])  # NED depth rate of the body origin
        wet = water(current[0], current[1], t, float(eta[2]), z_dot, J1, nu[3:6])
    dy[6:12] = body_acceleration(law, nu, J1, n, wrench=wrench, water=wet)
    if law.rotor_tau > 0.0:
        dy[12:16] = rotor_rate(law, n, n_cmd)
    return dy


def simulate_reference(
    law: ForceLaw,
    eta0: np.ndarray,
    nu0: np.ndarray,
    schedule: Sequence[tuple[float, np.ndarray]],
    t_eval: np.ndarray,
    *,
    n0: np.ndarray | None = None,
    wrench: np.ndarray | None = None,
    current: CurrentHistory | None = None,
    rtol: float = 1e-11,
    atol: float = 1e-12,
    method: str = "DOP853",
) -> ReferenceResult:
    """Integrate from (eta0, nu0) at t_eval[0] over the sorted times `t_eval`.

    `schedule` is [(t_start, n_cmd(4)), ...] sorted by time, the first at or before t_eval[0]:
    each command holds until the next start. `n0` is the initial propeller speed (rotor lag
    only; default the first command). `current`: the water's motion (None: still water)."""
    t_eval = np.asarray(t_eval, dtype=float)
    t0, tf = float(t_eval[0]), float(t_eval[-1])
    starts = np.array([t for t, _ in schedule], dtype=float)
    commands = [saturate(law, np.asarray(c, dtype=float)) for _, c in schedule]
    lag = law.rotor_tau > 0.0
    y = np.concatenate([eta0, nu0]).astype(float)
    if lag:
        active0 = commands[int(np.searchsorted(starts, t0, side="right")) - 1]
        y = np.concatenate([y, active0 if n0 is None else np.asarray(n0, dtype=float)])
    edges = np.unique(np.concatenate([[t0], starts[(starts > t0) & (starts < tf)], [tf]]))
    if current is not None and current.knots.shape[0] > 1:
        # The knots of a varying current, except those that (to rounding) are an edge already.
        knots = current.times
        knots = knots[(knots > t0) & (knots < tf)]
        near = np.abs(knots[:, None] - edges[None, :]).min(axis=1) < _SAME_TIME_S
        edges = np.unique(np.concatenate([edges, knots[~near]]))
    out_y = np.empty((t_eval.size, y.size))
    out_n = np.empty((t_eval.size, 4))
    nfev = 0
    for a, b in itertools.pairwise(edges):
        n_cmd = commands[int(np.searchsorted(starts, a, side="right")) - 1]
        wet = None
        if current is not None:
            k = int(np.searchsorted(current.times, a + _SAME_TIME_S, side="right")) - 1
            wet = (current.profile, current.inputs(k))
        last = b == tf
        mask = (t_eval >= a) & ((t_eval <= b) if last else (t_eval < b))
        sol = solve_ivp(
            lambda tt, yy, n_cmd=n_cmd, wet=wet: state_derivative(
                law, yy, n_cmd, wrench, t=tt, current=wet
            ),
            (a, b),
            y,
            method=method,
            rtol=rtol,
            atol=atol,
            t_eval=np.append(t_eval[mask], b) if not last else t_eval[mask],
        )
        if not sol.success:
            raise RuntimeError(f"reference integration failed near t = {a}: {sol.message}")
        nfev += sol.nfev
        ys = sol.y.T
        out_y[mask] = ys[: mask.sum()]
        out_n[mask] = ys[: mask.sum(), 12:16] if lag else n_cmd
        y = ys[-1].copy()
    return ReferenceResult(t=t_eval, eta=out_y[:, :6], nu=out_y[:, 6:12], n=out_n, nfev=nfev)
