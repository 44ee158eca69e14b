"""The multivariable LQ servo of section 3: one gain distributes the four stern thrusters.

Design (`design_lq`): the linear model of `controllers.linear` is discretized with a
zero-order hold at the control sample period (python-control `c2d`), augmented with the
discrete integrals of the speed, depth and heading errors, and solved with `control.dlqr`.
The gain splits into a state-feedback part K_x (eq. 18) and an integral part K_i (eq. 19):

    u_T[k] = -K_x (x[k] - x_ref[k]) - K_i z[k],    z[k+1] = z[k] + dt (C x[k] - r[k])

x = [u, q, r, Z, theta, psi], r = [u_cmd, Z_cmd, psi_cmd], x_ref = [u_cmd, 0, 0, Z_cmd, 0,
psi_cmd]; every constant speed, depth and heading is an equilibrium with u_T = 0. The four-
thruster distribution comes out of the LQ itself: there is no separate allocator.

Runtime (`lq_step`): a pure function of (controller, measurement, command, state), written
over leading batch dimensions so that many vehicles can be stepped at once.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from controllers.linear import C_OUT, LinearModel
from sim.dynamics.hydro import smooth_abs
from sim.dynamics.kinematics import wrap_angle

N_STATE, N_INPUT, N_OUTPUT = 6, 4, 3


@dataclass(frozen=True)
class LQDesign:
    """One discrete LQ servo design at one operating speed."""

    model: LinearModel
    dt: float
    Phi: np.ndarray  # (9, 9) augmented discrete state matrix
    Gamma: np.ndarray  # (9, 4)
    Q: np.ndarray  # (9, 9)
    R: np.ndarray  # (4, 4)
    K: np.ndarray  # (4, 9) = [K_x, K_i]
    P: np.ndarray  # (9, 9) Riccati solution
    eigenvalues: np.ndarray  # (9,) closed-loop, discrete (|z| < 1 is stable)

    @property
    def Kx(self) -> np.ndarray:
        """State-feedback gain (4, 6), eq. (18)."""
        return self.K[:, :N_STATE]

    @property
    def Ki(self) -> np.ndarray:
        """Integral gain (4, 3), eq. (19)."""
        return self.K[:, N_STATE:]

    @property
    def spectral_radius(self) -> float:
        return float(np.abs(self.eigenvalues).max())


def _check_matrix(M: np.ndarray, name: str, shape: tuple[int, int], *, definite: bool) -> None:
    if M.shape != shape:
        raise ValueError(f"`{name}` must be {shape[0]}x{shape[1]}; got {M.shape[0]}x{M.shape[1]}")
    if not np.all(np.isfinite(M)):
        raise ValueError(f"`{name}` must be finite")
    if not np.allclose(M, M.T, rtol=0, atol=1e-12 * max(1.0, np.abs(M).max())):
        raise ValueError(f"`{name}` must be symmetric")
    low = np.linalg.eigvalsh(M).min()
    if definite and low <= 0:
        raise ValueError(f"`{name}` must be positive definite; smallest eigenvalue {low:.3g}")
    if not definite and low < -1e-12 * max(1.0, np.abs(M).max()):
        raise ValueError(f"`{name}` must be positive semidefinite; smallest eigenvalue {low:.3g}")


def augmented_discrete(model: LinearModel, dt: float) -> tuple[np.ndarray, np.ndarray]:
    """ZOH discretization of (A, B) augmented with the error integrals z += dt (C x - r).

    B may have fewer than four columns (a plant with a thruster removed, controllers/
    reconfigure.py); Gamma then has as many."""
    # python-control takes about a second to import (it loads matplotlib): only a design
    # needs it, and a run whose designs are cached never does.
    import control

    m = model.B.shape[1]
    sys_c = control.ss(model.A, model.B, np.eye(N_STATE), np.zeros((N_STATE, m)))
    sys_d = control.c2d(sys_c, dt, method="zoh")
    Phi = np.zeros((N_STATE + N_OUTPUT, N_STATE + N_OUTPUT))
    Phi[:N_STATE, :N_STATE] = sys_d.A
    Phi[N_STATE:, :N_STATE] = dt * C_OUT
    Phi[N_STATE:, N_STATE:] = np.eye(N_OUTPUT)
    Gamma = np.zeros((N_STATE + N_OUTPUT, m))
    Gamma[:N_STATE] = sys_d.B
    return Phi, Gamma


def design_lq(model: LinearModel, Q: np.ndarray, R: np.ndarray, *, dt: float) -> LQDesign:
    """design_lq(model, Q, R, *, dt) -> LQDesign

    Minimizes sum_k (xa[k]^T Q xa[k] + u_T[k]^T R u_T[k]) over the augmented discrete system
    xa = [x - x_ref (6), z (3)] at sample period `dt` (s).

    Parameters
    ----------
    model : LinearModel
        Continuous-time (A, B) with x = [u, q, r, Z, theta, psi] (m/s, rad/s, rad/s, m, rad, rad)
        and inputs u_T1..u_T4 (dimensionless slip, eq. 10).
    Q : (9, 9) array
        Positive semidefinite state weight; the last three are the integrals of the speed
        (m), depth (m s) and heading (rad s) errors.
    R : (4, 4) array
        Positive definite input weight.
    dt : float
        Sample period (s), > 0: the design is discrete (the paper's controller runs at 0.1 s).

    Returns
    -------
    LQDesign with K = [K_x, K_i] such that u_T = -K xa, the Riccati solution P and the
    closed-loop eigenvalues of Phi - Gamma K.

    Raises
    ------
    ValueError if Q is not 9x9 symmetric positive semidefinite, R not 4x4 positive definite,
    dt is not positive, or the closed loop is not stable.
    """
    if not dt > 0:
        raise ValueError(f"`dt` must be > 0 (the design is discrete); got {dt}")
    Q = np.asarray(Q, dtype=float)
    R = np.asarray(R, dtype=float)
    _check_matrix(Q, "Q", (N_STATE + N_OUTPUT,) * 2, definite=False)
    _check_matrix(R, "R", (N_INPUT, N_INPUT), definite=True)
    Phi, Gamma = augmented_discrete(model, dt)
    K, P, eig = stable_dlqr(Phi, Gamma, Q, R, f"the LQ closed loop at {model.speed_mps} m/s")
    return LQDesign(model=model, dt=dt, Phi=Phi, Gamma=Gamma, Q=Q, R=R, K=K, P=P, eigenvalues=eig)


def stable_dlqr(
    Phi: np.ndarray, Gamma: np.ndarray, Q: np.ndarray, R: np.ndarray, what: str
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """`control.dlqr` on (Phi, Gamma, Q, R): (K, P, the eigenvalues of Phi - Gamma K), or a
    ValueError saying that `what` is not stable when a closed-loop pole is not inside the
    unit circle."""
    import control  # see augmented_discrete

    K, P, _E = control.dlqr(Phi, Gamma, Q, R)
    K = np.asarray(K)
    eig = np.linalg.eigvals(Phi - Gamma @ K)
    if np.abs(eig).max() >= 1.0:
        raise ValueError(f"{what} is not stable (spectral radius {np.abs(eig).max():.6f})")
    return K, np.asarray(P), eig


# --- runtime ---------------------------------------------------------------------------------
@dataclass(frozen=True)
class LQController:
    """Everything `lq_step` needs: a gain table over speed and the thrusters' eq. (10) data.

    With one speed in the table the gains are fixed (the paper's design at u0 = 2 m/s);
    with several they are interpolated linearly at the commanded speed (gain scheduling).
    Many vehicles' controllers stack (`stack_controllers`): the tables gain a leading vehicle
    axis, (V, S, 4, 6), and the eq. (10) data become (V, 1) columns where they differ."""

    speeds: np.ndarray  # (S,) m/s, increasing
    Kx: np.ndarray  # (S, 4, 6), or (V, S, 4, 6) for V vehicles
    Ki: np.ndarray  # (S, 4, 3), or (V, S, 4, 3)
    dt: float
    u0: float | np.ndarray
    n0: float | np.ndarray
    u_low: float | np.ndarray
    n_min: float | np.ndarray
    n_max: float | np.ndarray


def stack_controllers(ctrls: list[LQController]) -> LQController:
    """One controller for many vehicles (rows of `lq_step`'s arrays), vehicle i running
    `ctrls[i]`. They must share the speed grid and the sample period."""
    first = ctrls[0]
    for c in ctrls[1:]:
        if not (np.array_equal(c.speeds, first.speeds) and c.dt == first.dt):
            raise ValueError("stacked controllers must share the speed grid and the sample")
    if all(c is first for c in ctrls):
        return first

    def column(name: str) -> float | np.ndarray:
        values = [getattr(c, name) for c in ctrls]
        if all(v == values[0] for v in values):
            return values[0]
        return np.array(values, dtype=float)[:, None]

    return LQController(
        speeds=first.speeds,
        Kx=np.stack([c.Kx for c in ctrls]),
        Ki=np.stack([c.Ki for c in ctrls]),
        dt=first.dt,
        u0=column("u0"),
        n0=column("n0"),
        u_low=column("u_low"),
        n_min=column("n_min"),
        n_max=column("n_max"),
    )


@dataclass(frozen=True)
class LQOutput:
    n_cmd: np.ndarray  # (..., 4) propeller speed commands, saturated (rev/s)
    u_T: np.ndarray  # (..., 4) the LQ's outputs u_Ti before saturation
    saturated: np.ndarray  # (..., 4) bool
    integral: np.ndarray  # (..., 3) the next integrator state


def gains_at(ctrl: LQController, speed: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """(K_x, K_i) interpolated at `speed` (..., ), clamped to the table's range."""
    speed = np.asarray(speed, dtype=float)
    per_vehicle = ctrl.Kx.ndim == 4
    if ctrl.speeds.size == 1:
        shape = speed.shape
        Kx, Ki = (ctrl.Kx[:, 0], ctrl.Ki[:, 0]) if per_vehicle else (ctrl.Kx[0], ctrl.Ki[0])
        return np.broadcast_to(Kx, (*shape, 4, 6)), np.broadcast_to(Ki, (*shape, 4, 3))
    s = ctrl.speeds
    i = np.minimum(np.maximum(np.searchsorted(s, speed, side="right") - 1, 0), s.size - 2)
    w = np.minimum(np.maximum((speed - s[i]) / (s[i + 1] - s[i]), 0.0), 1.0)[..., None, None]
    if per_vehicle:
        # speed is (V,): vehicle v interpolates its own table.
        v = np.arange(ctrl.Kx.shape[0])
        Kx0, Kx1, Ki0, Ki1 = ctrl.Kx[v, i], ctrl.Kx[v, i + 1], ctrl.Ki[v, i], ctrl.Ki[v, i + 1]
    else:
        Kx0, Kx1, Ki0, Ki1 = ctrl.Kx[i], ctrl.Kx[i + 1], ctrl.Ki[i], ctrl.Ki[i + 1]
    return (1 - w) * Kx0 + w * Kx1, (1 - w) * Ki0 + w * Ki1


def servo_errors(y: np.ndarray, cmd: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """(err (..., 3), dx (..., 6)) of the measurement `y` (..., 6) against `cmd` (..., 3):
    err = [u - u_cmd, Z - Z_cmd, wrap(psi - psi_cmd)], the integrators' input, and
    dx = x - x_ref, the state feedback's input."""
    y = np.asarray(y, dtype=float)
    cmd = np.asarray(cmd, dtype=float)
    err = np.stack(
        [y[..., 0] - cmd[..., 0], y[..., 3] - cmd[..., 1], wrap_angle(y[..., 5] - cmd[..., 2])],
        axis=-1,
    )
    dx = y.copy()
    dx[..., 0] = err[..., 0]
    dx[..., 3] = err[..., 1]
    dx[..., 5] = err[..., 2]
    return err, dx


def propeller_speed(ctrl: LQController, u: np.ndarray, u_T: np.ndarray) -> np.ndarray:
    """Eq. (10) inverted with the measured surge speed `u` (..., 1) and the simulator's
    low-speed guard: n_i = n0/u0 (u + s(u) u_Ti), unsaturated (rev/s)."""
    return (ctrl.n0 / ctrl.u0) * (u + smooth_abs(u, ctrl.u_low) * u_T)


def lq_step(
    ctrl: LQController,
    y: np.ndarray,
    cmd: np.ndarray,
    integral: np.ndarray,
    gains: tuple[np.ndarray, np.ndarray] | None = None,
) -> LQOutput:
    """One control sample. Pure: the same inputs give the same outputs, nothing is kept.

    Parameters
    ----------
    y : (..., 6) measured [u, q, r, Z, theta, psi] (DVL, gyro, depth sensor, compass).
    cmd : (..., 3) commanded [u_cmd (m/s), Z_cmd (m), psi_cmd (rad)].
    integral : (..., 3) integrals of the [u, Z, psi] errors so far.
    gains : `gains_at(ctrl, cmd[..., 0])` if the caller has it (the commanded speed did not
        change since it was computed), else computed here.

    The heading error is wrapped to (-pi, pi]. u_T is mapped to propeller speed by inverting
    eq. (10) with the measured u and the simulator's low-speed guard,
    n_i = n0/u0 (u + s(u) u_Ti), then saturated in [n_min, n_max]. Anti-windup: while any
    thruster is saturated the integrators hold (conditional integration)."""
    err, dx = servo_errors(y, cmd)
    Kx, Ki = gains_at(ctrl, cmd[..., 0]) if gains is None else gains
    u_T = -(Kx @ dx[..., None])[..., 0] - (Ki @ integral[..., None])[..., 0]
    n = propeller_speed(ctrl, y[..., 0:1], u_T)
    n_cmd = np.minimum(np.maximum(n, ctrl.n_min), ctrl.n_max)  # np.clip, without its overhead
    saturated = (n <= ctrl.n_min) | (n >= ctrl.n_max)
    hold = saturated.any(axis=-1, keepdims=True)
    new_integral = np.where(hold, integral, integral + ctrl.dt * err)
    return LQOutput(n_cmd=n_cmd, u_T=u_T, saturated=saturated, integral=new_integral)
