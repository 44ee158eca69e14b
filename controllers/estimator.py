"""A discrete Kalman filter between the instruments and the LQ: the LQ becomes an LQG.

The filter runs on the LQ's own linear model (`controllers.linear`), x = [u, q, r, Z, theta,
psi] with the inputs u_T1..u_T4: the ZOH discretisation at the control sample that the LQ
design uses (Phi, Gamma of `LQDesign`), at the LQ's scheduled speeds, interpolated at the
commanded speed like the gains:

    x[k+1] = Phi x[k] + Gamma u_T[k] + w[k],   w ~ N(0, Q_d)
    y[k]   = x[k] + v[k],                      v ~ N(0, R)

Every state is measured (C = I): DVL u, gyro q and r, depth, compass pitch and heading. R is
diagonal, from the instruments' grade (`sim.run.instruments.lq_measurement_std`). Q_d comes from
the LQ weights file's `[kalman]` table: white noise on each state derivative, held over each
sample like the input and discretised with the same ZOH (`discrete_process_noise`); it is
the error of the linear model the filter allows for. u_T is the input actually applied: the
saturated propeller speeds mapped back through eq. (10) with the speed the LQ used
(`applied_input`).

The runtime filter is the time-varying one (`kalman_step`): a reading that is not fresh (a
slower sensor between updates, a DVL dropout) is left out of the update, so a sample without
the DVL is a predict-only step for the speed and its covariance grows. python-control's `dlqe`
gives the steady-state design at each speed (`KalmanFilter.P_ss`, `L_ss`), which the
time-varying filter converges to when every reading is fresh. Heading innovations are wrapped
to (-pi, pi] and the heading estimate is kept there.

Everything is a pure function over leading batch dimensions (N vehicles): the filter design is
data, the per-vehicle state (x_hat (N, 6), P (N, 6, 6)) is arrays the runner carries.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from controllers.lq import N_INPUT, N_STATE, LQController, LQDesign
from sim.dynamics.hydro import smooth_abs
from sim.dynamics.kinematics import wrap_angle

STATES = ("u", "q", "r", "Z", "theta", "psi")
_PSI = 5


@dataclass(frozen=True)
class KalmanFilter:
    """The filter's model, noise and steady-state designs on a table of speeds (S,)."""

    speeds: np.ndarray  # (S,) m/s, increasing (the LQ's schedule)
    Phi: np.ndarray  # (S, 6, 6) ZOH state matrix at the control sample (the LQ's)
    Gamma: np.ndarray  # (S, 6, 4) ZOH input matrix (the LQ's)
    Qd: np.ndarray  # (S, 6, 6) discrete process noise
    R: np.ndarray  # (6, 6) diagonal measurement noise
    P_ss: np.ndarray  # (S, 6, 6) dlqe: steady-state a-priori covariance
    L_ss: np.ndarray  # (S, 6, 6) dlqe: steady-state predictor gain, |eig(Phi - L)| < 1
    process_std: np.ndarray  # (6,) the densities Q_d was built from
    dt: float


def discrete_process_noise(A: np.ndarray, process_std: np.ndarray, dt: float) -> np.ndarray:
    """Q_d = G diag(process_std^2 / dt) G^T, G = int_0^dt e^(A s) ds (python-control `c2d`).

    The process noise is white from sample to sample and held over each sample, as the input
    is (the discrete white-noise model): a density s on a derivative gives an increment of
    variance s^2 dt over one sample."""
    n = A.shape[0]
    # python-control loads slowly (it imports matplotlib): only a filter's design needs it.
    import control

    G = np.asarray(control.c2d(control.ss(A, np.eye(n), np.eye(n), 0), dt, method="zoh").B)
    Qd = G @ np.diag(np.asarray(process_std, dtype=float) ** 2 / dt) @ G.T
    return 0.5 * (Qd + Qd.T)


def design_kalman(
    designs: list[LQDesign], *, process_std: np.ndarray, measurement_std: np.ndarray
) -> KalmanFilter:
    """design_kalman(designs, *, process_std, measurement_std) -> KalmanFilter

    Parameters
    ----------
    designs : the LQ designs of the gain table (one per scheduled speed); the filter uses
        their ZOH model (Phi, Gamma) at their sample period.
    process_std : (6,) white-noise densities on the derivatives of [u, q, r, Z, theta, psi]
        ((m/s)/sqrt(s), (rad/s)/sqrt(s), (rad/s)/sqrt(s), m/sqrt(s), rad/sqrt(s),
        rad/sqrt(s)), each >= 0.
    measurement_std : (6,) standard deviation of the readings of [u, q, r, Z, theta, psi],
        each > 0.

    Returns the `KalmanFilter` with python-control's steady-state `dlqe` design per speed.
    """
    process_std = np.asarray(process_std, dtype=float)
    measurement_std = np.asarray(measurement_std, dtype=float)
    if process_std.shape != (N_STATE,) or not np.all(np.isfinite(process_std) & (process_std >= 0)):
        raise ValueError(f"`process_std` must be 6 finite values >= 0; got {process_std}")
    if measurement_std.shape != (N_STATE,) or not np.all(
        np.isfinite(measurement_std) & (measurement_std > 0)
    ):
        raise ValueError(f"`measurement_std` must be 6 finite values > 0; got {measurement_std}")
    if not designs:
        raise ValueError("`designs` must hold at least one LQ design")
    dt = designs[0].dt
    R = np.diag(measurement_std**2)
    C = np.eye(N_STATE)
    Phi, Gamma, Qd, P_ss, L_ss = [], [], [], [], []
    for d in designs:
        if d.dt != dt:
            raise ValueError("`designs` must share one sample period")
        F = d.Phi[:N_STATE, :N_STATE]
        Q = discrete_process_noise(d.model.A, process_std, dt)
        import control  # see discrete_process_noise

        L, P, _E = control.dlqe(F, np.eye(N_STATE), C, Q, R)
        Phi.append(F)
        Gamma.append(d.Gamma[:N_STATE])
        Qd.append(Q)
        P_ss.append(np.asarray(P))
        L_ss.append(np.asarray(L))
    return KalmanFilter(
        speeds=np.array([d.model.speed_mps for d in designs]),
        Phi=np.stack(Phi),
        Gamma=np.stack(Gamma),
        Qd=np.stack(Qd),
        R=R,
        P_ss=np.stack(P_ss),
        L_ss=np.stack(L_ss),
        process_std=process_std,
        dt=dt,
    )


def model_at(filt: KalmanFilter, speed: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(Phi, Gamma, Q_d) interpolated linearly at `speed` (...,), clamped to the table (the
    LQ's gain schedule, `controllers.lq.gains_at`)."""
    speed = np.asarray(speed, dtype=float)
    if filt.speeds.size == 1:
        shape = speed.shape
        return (
            np.broadcast_to(filt.Phi[0], (*shape, N_STATE, N_STATE)),
            np.broadcast_to(filt.Gamma[0], (*shape, N_STATE, N_INPUT)),
            np.broadcast_to(filt.Qd[0], (*shape, N_STATE, N_STATE)),
        )
    s = filt.speeds
    i = np.clip(np.searchsorted(s, speed, side="right") - 1, 0, s.size - 2)
    w = np.clip((speed - s[i]) / (s[i + 1] - s[i]), 0.0, 1.0)[..., None, None]
    return tuple((1 - w) * M[i] + w * M[i + 1] for M in (filt.Phi, filt.Gamma, filt.Qd))


def kalman_init(filt: KalmanFilter, y: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """(x_hat (..., 6), P (..., 6, 6)) from the first readings y (..., 6): x_hat = y, P = R
    (every state is measured)."""
    x = np.asarray(y, dtype=float).copy()
    x[..., _PSI] = wrap_angle(x[..., _PSI])
    return x, np.broadcast_to(filt.R, (*x.shape[:-1], N_STATE, N_STATE)).copy()


def kalman_step(
    filt: KalmanFilter,
    x_hat: np.ndarray,
    P: np.ndarray,
    y: np.ndarray,
    valid: np.ndarray,
    u_applied: np.ndarray,
    speed: np.ndarray,
    model: tuple[np.ndarray, np.ndarray, np.ndarray] | None = None,
) -> tuple[np.ndarray, np.ndarray]:
    """kalman_step(filt, x_hat, P, y, valid, u_applied, speed, model=None) -> (x_hat, P)

    One sample: predict from the last estimate with the input applied over the last sample
    period, then update with the fresh readings.

    Parameters
    ----------
    x_hat : (N, 6) the estimate at the previous sample (after its update).
    P : (N, 6, 6) its covariance.
    y : (N, 6) readings of [u, q, r, Z, theta, psi] at this sample.
    valid : (N, 6) bool, True where a reading is fresh; the others are left out (a
        predict-only step where none is).
    u_applied : (N, 4) the u_Ti actually applied over the last sample (`applied_input`).
    speed : (N,) the speed the model is scheduled at (the commanded speed, as the LQ gains).

    model : `model_at(filt, speed)` when the caller has it already (the speeds unchanged since
        the last sample: the same arrays, so the same bits).

    Returns the estimate and covariance at this sample. The heading innovation is wrapped to
    (-pi, pi], the heading estimate too; P is updated in Joseph form and kept symmetric.
    """
    x_hat = np.asarray(x_hat, dtype=float)
    u_applied = np.asarray(u_applied, dtype=float)
    Phi, Gamma, Qd = model_at(filt, speed) if model is None else model
    x_pred = np.einsum("...ij,...j->...i", Phi, x_hat) + np.einsum(
        "...ij,...j->...i", Gamma, u_applied
    )
    P_pred = Phi @ P @ np.swapaxes(Phi, -1, -2) + Qd
    return measurement_update(filt.R, x_pred, P_pred, y, valid)


def measurement_update(
    R: np.ndarray, x_pred: np.ndarray, P_pred: np.ndarray, y: np.ndarray, valid: np.ndarray
) -> tuple[np.ndarray, np.ndarray]:
    """The update with the fresh readings of y = x + v, v ~ N(0, R) (6, 6) diagonal: the rows
    of C = I of readings that are not fresh are left out; Joseph form; the heading innovation
    and estimate are wrapped."""
    y = np.asarray(y, dtype=float)
    valid = np.asarray(valid, dtype=bool)
    innov = y - x_pred
    innov[..., _PSI] = wrap_angle(innov[..., _PSI])
    innov = np.where(valid, innov, 0.0)
    H = valid[..., :, None] * np.eye(N_STATE)  # the rows of C of the fresh readings
    r = np.diagonal(R)
    R_eff = np.where(valid, r, 1.0)[..., :, None] * np.eye(N_STATE)  # any value off the update
    HP = H @ P_pred
    S = HP @ np.swapaxes(H, -1, -2) + R_eff
    K = np.swapaxes(np.linalg.solve(S, HP), -1, -2)  # P H^T S^-1 (S symmetric)
    x_new = x_pred + np.einsum("...ij,...j->...i", K, innov)
    x_new[..., _PSI] = wrap_angle(x_new[..., _PSI])
    I_KH = np.eye(N_STATE) - K @ H
    P_new = I_KH @ P_pred @ np.swapaxes(I_KH, -1, -2) + K @ R_eff @ np.swapaxes(K, -1, -2)
    return x_new, 0.5 * (P_new + np.swapaxes(P_new, -1, -2))


def applied_input(ctrl: LQController, n_cmd: np.ndarray, speed_used: np.ndarray) -> np.ndarray:
    """(..., 4) the u_Ti that the saturated propeller speeds n_cmd (..., 4) apply: eq. (10)
    inverted the way `lq_step` maps u_T to n, with the speed u (...,) it used,
    u_T = (n u0 / n0 - u) / s(u). Unsaturated, this is the LQ's own u_T."""
    u = np.asarray(speed_used, dtype=float)[..., None]
    return (np.asarray(n_cmd, dtype=float) * ctrl.u0 / ctrl.n0 - u) / smooth_abs(u, ctrl.u_low)


def estimation_error(x: np.ndarray, x_hat: np.ndarray) -> np.ndarray:
    """x - x_hat (..., 6) with the heading difference wrapped to (-pi, pi]."""
    e = np.asarray(x, dtype=float) - np.asarray(x_hat, dtype=float)
    e[..., _PSI] = wrap_angle(e[..., _PSI])
    return e


def nees(x: np.ndarray, x_hat: np.ndarray, P: np.ndarray) -> np.ndarray:
    """(...,) normalised estimation error squared e^T P^-1 e (chi-square with 6 degrees of
    freedom for a consistent filter)."""
    e = estimation_error(x, x_hat)
    return np.einsum("...i,...i->...", e, np.linalg.solve(P, e[..., None])[..., 0])


def prediction_residuals(
    filt: KalmanFilter, x: np.ndarray, u_applied: np.ndarray, speed: np.ndarray
) -> np.ndarray:
    """(K - 1, 6) one-step prediction errors of the filter's model along a trajectory:
    x[k+1] - (Phi x[k] + Gamma u_applied[k]) for x (K, 6), the applied u_T (K, 4) and the
    scheduling speeds (K,), the heading wrapped. Their RMS along the ideal tank test is what
    the `[kalman]` densities are set from."""
    Phi, Gamma, _ = model_at(filt, np.asarray(speed, dtype=float)[:-1])
    x = np.asarray(x, dtype=float)
    pred = np.einsum("kij,kj->ki", Phi, x[:-1]) + np.einsum(
        "kij,kj->ki", Gamma, np.asarray(u_applied, dtype=float)[:-1]
    )
    return estimation_error(x[1:], pred)


# --- a bank of filters for a batch ---------------------------------------------------------
@dataclass
class FilterGroup:
    """The vehicles `idx` that share one Kalman filter: its estimate x_hat (n, 6), covariance
    P (n, 6, 6) and the u_T applied over the last sample (n, 4); `grade` names the sensors
    grade the filter's measurement noise is designed for."""

    idx: np.ndarray
    filter: KalmanFilter
    grade: str
    x_hat: np.ndarray | None = None
    P: np.ndarray | None = None
    u_applied: np.ndarray | None = None
    # (n,) bool: the rows that start again from their next readings (a restarted vehicle).
    pending: np.ndarray | None = None
    # The scheduled model and the speeds it is at: interpolated again only when they change
    # (the commanded speed is constant over most samples).
    _model_speed: np.ndarray | None = None
    _model: tuple[np.ndarray, np.ndarray, np.ndarray] | None = None

    def model(self, speed: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        if self._model is None or not np.array_equal(speed, self._model_speed):
            self._model_speed = np.array(speed, dtype=float, copy=True)
            self._model = model_at(self.filter, self._model_speed)
        return self._model


@dataclass
class FilterBank:
    """The Kalman filters of N vehicles, vehicles that share a filter stepped together."""

    n_vehicles: int
    groups: list[FilterGroup]

    def estimate(self, y: np.ndarray, valid: np.ndarray, speed_cmd: np.ndarray) -> np.ndarray:
        """(N, 6) the estimate at this sample from the readings y (N, 6) and whether each is
        fresh: the first sample initialises from the readings, then predict with the
        applied input and update."""
        out = y.copy()
        for f in self.groups:
            i = f.idx
            if f.x_hat is None:
                f.x_hat, f.P = kalman_init(f.filter, y[i])
                f.pending = None  # a vehicle started again before its first sample: this is it
            else:
                speed = speed_cmd[i]
                f.x_hat, f.P = kalman_step(
                    f.filter, f.x_hat, f.P, y[i], valid[i], f.u_applied, speed, f.model(speed)
                )
                if f.pending is not None and f.pending.any():
                    x0, P0 = kalman_init(f.filter, y[i][f.pending])
                    f.x_hat[f.pending], f.P[f.pending] = x0, P0
                    f.pending = None
            out[i] = f.x_hat
        return out

    def restart(self, which: np.ndarray) -> None:
        """The vehicles `which` (indices) start their estimates again from their next
        readings."""
        chosen = set(int(w) for w in which)
        for f in self.groups:
            rows = np.array([int(i) in chosen for i in f.idx])
            if rows.any():
                f.pending = rows if f.pending is None else (f.pending | rows)

    def remember(self, ctrl: LQController, n_cmd: np.ndarray, speed_used: np.ndarray) -> None:
        """The u_T the saturated propeller commands apply, for each filter's next prediction."""
        u_T = applied_input(ctrl, n_cmd, speed_used)
        for f in self.groups:
            f.u_applied = u_T[f.idx]

    def values(self) -> tuple[np.ndarray, np.ndarray]:
        """(x_hat (N, 6), its 1-sigma (N, 6)) of every vehicle."""
        x_hat, sd = np.empty((self.n_vehicles, 6)), np.empty((self.n_vehicles, 6))
        for f in self.groups:
            x_hat[f.idx] = f.x_hat
            sd[f.idx] = np.sqrt(np.diagonal(f.P, axis1=-2, axis2=-1))
        return x_hat, sd

    def group_of(self, i: int) -> FilterGroup:
        return next(f for f in self.groups if i in f.idx)
