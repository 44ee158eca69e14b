"""The LQ servo redesigned for a detected thruster fault, and the bumpless switch to it.

Design (`design_for_health`): the linear model of `controllers.config.model_at` with B
changed for what the controller knows (`sim.dynamics.faults.Health`): the column of a lost or stuck
thruster removed (it is no longer an input; its force is a disturbance for the integrators),
the column of a degraded thruster scaled by its thrust factor. Augmented and discretised as
the nominal design (`controllers.lq.augmented_discrete`), solved with python-control's
`dlqr` with the reconfigured weights of the weights file, and gain-scheduled over the same
speeds as `build_controller`. The gain is expanded back to four rows, zero for a removed
thruster. A plant whose B is unchanged (a `limited` fault: the same B, a narrower range)
keeps the nominal gains; only its known speed range changes.

Runtime (`reconfigurable_step`): the nominal `lq_step` with a per-vehicle design index into
a table of designs, per-thruster known limits, pinned thrusters and a fading output offset:

    u_T = -K_x[d] (x - x_ref) - K_i[d] z + delta,   delta[k+1] = exp(-dt/tau) delta[k]

The switch (`switch_design`) is bumpless: the integrator states z carry over unchanged, and
delta is set so that at the switching sample the output on every live thruster equals what
the old design gives there; it then fades with the time constant `bumpless_tau_s`. A pinned
(lost or stuck) thruster is never commanded by the controller: its command is the fault's
speed. The controller state (`ControllerState`) is plain arrays over vehicles.

Cost helpers (`compare_costs`): on a faulty linear plant, the reconfigured design's Riccati
cost against the nominal gain's cost there (a discrete Lyapunov solve, `control.dlyap`).
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass, replace

import numpy as np

from controllers.config import (
    Q_KEYS,
    LQConfig,
    build_controller,
    design_at,
    model_at,
    schedule_speeds,
)
from controllers.linear import LinearModel
from controllers.lq import (
    N_INPUT,
    N_OUTPUT,
    N_STATE,
    LQController,
    LQOutput,
    augmented_discrete,
    propeller_speed,
    servo_errors,
    stable_dlqr,
)
from sim.dynamics.faults import FaultSchedule, Health, change_times, known_health
from sim.dynamics.hydro import smooth_abs
from sim.dynamics.params import VehicleParams

N_AUG = N_STATE + N_OUTPUT


# --- what the controller knows ---------------------------------------------------------------
def healthy(*, n_min: float, n_max: float) -> Health:
    """All four thrusters healthy, (4,) arrays."""
    return Health(
        pinned=np.zeros(N_INPUT, dtype=bool),
        pinned_rps=np.full(N_INPUT, np.nan),
        scale=np.ones(N_INPUT),
        n_lo=np.full(N_INPUT, float(n_min)),
        n_hi=np.full(N_INPUT, float(n_max)),
    )


def with_lost(*thrusters: int, n_min: float, n_max: float) -> Health:
    """The controller's view with `thrusters` (1..4) lost and detected, (4,) arrays."""
    h = healthy(n_min=n_min, n_max=n_max)
    pinned = np.isin(np.arange(1, N_INPUT + 1), thrusters)
    return replace(h, pinned=pinned, pinned_rps=np.where(pinned, 0.0, np.nan))


def changes_B(health: Health) -> bool:
    """True if the health removes or scales a column of B (lost, stuck, degraded)."""
    return bool(np.any(health.pinned) or np.any(health.scale != 1.0))


def describe(health: Health) -> str:
    """`thruster 2 removed, thruster 3 scaled 0.5`, or `nominal`."""
    parts = [f"thruster {j + 1} removed" for j in np.flatnonzero(health.pinned)]
    parts += [
        f"thruster {j + 1} scaled {health.scale[j]:g}"
        for j in range(N_INPUT)
        if not health.pinned[j] and health.scale[j] != 1.0
    ]
    return ", ".join(parts) or "nominal"


# --- design ----------------------------------------------------------------------------------
def reconfigured_weights(config: LQConfig) -> tuple[np.ndarray, np.ndarray, float]:
    """(Q (9, 9), R (4, 4), bumpless_tau_s) of the weights file's reconfigured sections.

    Raises ValueError naming the missing section."""
    for name in ("reconfigured_Q", "reconfigured_R", "reconfiguration"):
        if getattr(config, name) is None:
            raise ValueError(f"`{name}` is missing: reconfiguration needs it")
    assert config.reconfigured_Q and config.reconfigured_R and config.reconfiguration
    Q = np.diag([getattr(config.reconfigured_Q, k) for k in Q_KEYS])
    R = config.reconfigured_R.uT * np.eye(N_INPUT)
    return Q, R, config.reconfiguration.bumpless_tau_s


def faulty_model(model: LinearModel, health: Health) -> tuple[LinearModel, np.ndarray]:
    """The plant the controller has left: B's columns scaled by the known thrust factors and
    those of pinned (lost, stuck) thrusters removed. Returns (model with B (6, m), indices of
    the m kept thrusters, 0-based)."""
    keep = np.flatnonzero(~np.asarray(health.pinned, dtype=bool))
    B = model.B * np.asarray(health.scale, dtype=float)[None, :]
    return (
        replace(model, B=B[:, keep], source=f"{model.source}; {describe(health)}"),
        keep,
    )


@dataclass(frozen=True)
class FaultDesign:
    """One discrete LQ servo design on a faulty plant (m thrusters kept)."""

    health: Health
    keep: np.ndarray  # (m,) kept thrusters, 0-based
    Phi: np.ndarray  # (9, 9)
    Gamma: np.ndarray  # (9, m)
    Q: np.ndarray  # (9, 9)
    R: np.ndarray  # (m, m)
    K_reduced: np.ndarray  # (m, 9)
    P: np.ndarray  # (9, 9) Riccati solution
    eigenvalues: np.ndarray  # (9,)

    @property
    def K(self) -> np.ndarray:
        """(4, 9): the gain on all four thrusters, zero rows for removed ones."""
        K = np.zeros((N_INPUT, N_AUG))
        K[self.keep] = self.K_reduced
        return K

    @property
    def spectral_radius(self) -> float:
        return float(np.abs(self.eigenvalues).max())


def is_stabilisable(Phi: np.ndarray, Gamma: np.ndarray, *, tol: float = 1e-9) -> bool:
    """PBH test for a discrete pair: rank [lambda I - Phi, Gamma] = n for every eigenvalue
    lambda of Phi with |lambda| >= 1."""
    n = Phi.shape[0]
    for lam in np.linalg.eigvals(Phi):
        if abs(lam) < 1.0 - 1e-12:
            continue
        M = np.hstack([lam * np.eye(n) - Phi, Gamma.astype(complex)])
        sv = np.linalg.svd(M, compute_uv=False)
        if sv[-1] <= tol * max(1.0, sv[0]):
            return False
    return True


def design_for_health(
    model: LinearModel, health: Health, Q: np.ndarray, R: np.ndarray, *, dt: float
) -> FaultDesign:
    """dlqr on the faulty plant of `model` (B reduced or scaled by `health`), with Q (9, 9)
    and the kept thrusters' block of R (4, 4); the cost is that of `design_lq`.

    Raises ValueError if fewer than one thruster is left, the reduced augmented plant is not
    stabilisable, or the closed loop is not stable."""
    reduced, keep = faulty_model(model, health)
    if keep.size == 0:
        raise ValueError("no thruster left to command")
    Phi, Gamma = augmented_discrete(reduced, dt)
    if not is_stabilisable(Phi, Gamma):
        raise ValueError(
            f"with {describe(health)} the plant at {model.speed_mps} m/s cannot hold speed, "
            "depth and heading (the augmented (A, B) is not stabilisable)"
        )
    Rr = np.asarray(R, dtype=float)[np.ix_(keep, keep)]
    what = f"the reconfigured LQ ({describe(health)}) at {model.speed_mps} m/s"
    K, P, eig = stable_dlqr(Phi, Gamma, Q, Rr, what)
    return FaultDesign(
        health=health,
        keep=keep,
        Phi=Phi,
        Gamma=Gamma,
        Q=np.asarray(Q, dtype=float),
        R=Rr,
        K_reduced=K,
        P=P,
        eigenvalues=eig,
    )


# --- the gain table over designs -------------------------------------------------------------
@dataclass(frozen=True)
class ReconfigurableLQ:
    """The nominal controller plus a table of C designs (design 0 is the nominal one), each
    gain-scheduled over the same S speeds, with what each design knows of the thrusters."""

    base: LQController  # speeds, dt, eq. (10) data; its Kx, Ki are design 0's
    Kx: np.ndarray  # (C, S, 4, 6)
    Ki: np.ndarray  # (C, S, 4, 3)
    pinned: np.ndarray  # (C, 4) bool
    pinned_rps: np.ndarray  # (C, 4), nan where not pinned
    n_lo: np.ndarray  # (C, 4) known speed range
    n_hi: np.ndarray  # (C, 4)
    offset_decay: float  # exp(-dt / bumpless_tau_s), per sample
    healths: tuple[Health, ...]  # (C)

    @property
    def n_designs(self) -> int:
        return int(self.Kx.shape[0])


def build_reconfigurable(
    config: LQConfig, params: VehicleParams, healths: Sequence[Health]
) -> tuple[ReconfigurableLQ, list[list[FaultDesign]]]:
    """The design table for `healths` (healths[0] must be healthy): the nominal gains of
    `build_controller` for design 0 and every health that leaves B unchanged, and
    `design_for_health` with the reconfigured weights, at every scheduled speed, for the others.
    Returns the table and the fault designs behind it (per health; empty for the nominal)."""
    base, _ = build_controller(config, params)
    if changes_B(healths[0]) or np.any(healths[0].n_lo != base.n_min):
        raise ValueError("`healths[0]` must be the healthy vehicle")
    Qr, Rr, tau = reconfigured_weights(config)
    speeds = schedule_speeds(config)
    Kx, Ki, fault_designs = [], [], []
    for h in healths:
        if not changes_B(h):
            Kx.append(base.Kx)
            Ki.append(base.Ki)
            fault_designs.append([])
            continue
        ds = [
            design_for_health(model_at(config, params, s), h, Qr, Rr, dt=config.design.sample_s)
            for s in speeds
        ]
        Kx.append(np.stack([d.K[:, :N_STATE] for d in ds]))
        Ki.append(np.stack([d.K[:, N_STATE:] for d in ds]))
        fault_designs.append(ds)
    table = ReconfigurableLQ(
        base=base,
        Kx=np.stack(Kx),
        Ki=np.stack(Ki),
        pinned=np.stack([np.asarray(h.pinned, dtype=bool) for h in healths]),
        pinned_rps=np.stack([np.asarray(h.pinned_rps, dtype=float) for h in healths]),
        n_lo=np.stack([np.asarray(h.n_lo, dtype=float) for h in healths]),
        n_hi=np.stack([np.asarray(h.n_hi, dtype=float) for h in healths]),
        offset_decay=math.exp(-config.design.sample_s / tau),
        healths=tuple(healths),
    )
    return table, fault_designs


# --- which design when -----------------------------------------------------------------------
@dataclass(frozen=True)
class DesignPlan:
    """When each vehicle's controller switches design: from switch_s[v, k] on it runs design
    index[v, k] (inf-padded; column 0 is design 0 from the start)."""

    healths: tuple[Health, ...]  # (C) distinct healths; 0 is healthy
    switch_s: np.ndarray  # (N, K)
    index: np.ndarray  # (N, K) int


def plan_designs(schedule: FaultSchedule, *, n_min: float, n_max: float) -> DesignPlan:
    """The distinct healths the detections of `schedule` lead to, and when each vehicle
    switches to which: a design per new set of detected faults."""
    healths = [healthy(n_min=n_min, n_max=n_max)]
    keys = {healths[0].key(): 0}
    times = [change_times(schedule, v) for v in range(schedule.n_vehicles)]
    width = 1 + max((len(t) for t in times), default=0)
    switch_s = np.full((schedule.n_vehicles, width), np.inf)
    index = np.zeros((schedule.n_vehicles, width), dtype=int)
    switch_s[:, 0] = -np.inf
    for v, tv in enumerate(times):
        for k, t in enumerate(tv, start=1):
            h = known_health(schedule, t).row(v)
            key = h.key()
            if key not in keys:
                keys[key] = len(healths)
                healths.append(h)
            switch_s[v, k] = t
            index[v, k] = keys[key]
    # Padding repeats the last design, so counting the switches passed picks the right one.
    for v, tv in enumerate(times):
        index[v, len(tv) + 1 :] = index[v, len(tv)]
    return DesignPlan(healths=tuple(healths), switch_s=switch_s, index=index)


def design_index_at(plan: DesignPlan, t: float | np.ndarray) -> np.ndarray:
    """(N,) the design each vehicle runs at time t (s; or each vehicle's own time, (N,))."""
    when = t if np.ndim(t) == 0 else np.asarray(t)[:, None]
    k = (plan.switch_s <= when + 1e-9).sum(axis=1) - 1
    return plan.index[np.arange(plan.index.shape[0]), k]


# --- runtime ---------------------------------------------------------------------------------
@dataclass(frozen=True)
class ControllerState:
    """What the controller carries from sample to sample, (N, ...) arrays."""

    integral: np.ndarray  # (N, 3) integrals of the [u, Z, psi] errors
    design: np.ndarray  # (N,) int, the active design
    offset: np.ndarray  # (N, 4) the fading bumpless-transfer offset on u_T


def initial_state(n_vehicles: int) -> ControllerState:
    """Zero integrators, the nominal design, no offset."""
    return ControllerState(
        integral=np.zeros((n_vehicles, N_OUTPUT)),
        design=np.zeros(n_vehicles, dtype=int),
        offset=np.zeros((n_vehicles, N_INPUT)),
    )


def gains_for(
    ctrl: ReconfigurableLQ, design: np.ndarray, speed: np.ndarray
) -> tuple[np.ndarray, np.ndarray]:
    """(K_x (N, 4, 6), K_i (N, 4, 3)) of each vehicle's design, interpolated at `speed` (N,)
    as `controllers.lq.gains_at` does, clamped to the table's range."""
    design = np.asarray(design, dtype=int)
    speed = np.asarray(speed, dtype=float)
    s = ctrl.base.speeds
    if s.size == 1:
        return ctrl.Kx[design, 0], ctrl.Ki[design, 0]
    i = np.clip(np.searchsorted(s, speed, side="right") - 1, 0, s.size - 2)
    w = np.clip((speed - s[i]) / (s[i + 1] - s[i]), 0.0, 1.0)[..., None, None]
    Kx = (1 - w) * ctrl.Kx[design, i] + w * ctrl.Kx[design, i + 1]
    Ki = (1 - w) * ctrl.Ki[design, i] + w * ctrl.Ki[design, i + 1]
    return Kx, Ki


def _feedback(
    ctrl: ReconfigurableLQ, y: np.ndarray, cmd: np.ndarray, design: np.ndarray, z: np.ndarray
) -> np.ndarray:
    """-K_x dx - K_i z of `design`, (N, 4), without the offset."""
    _, dx = servo_errors(y, cmd)
    Kx, Ki = gains_for(ctrl, design, cmd[..., 0])
    # The same products as `lq_step`'s, so that design 0 gives its numbers bit for bit.
    return -(Kx @ dx[..., None])[..., 0] - (Ki @ z[..., None])[..., 0]


def switch_design(
    ctrl: ReconfigurableLQ,
    y: np.ndarray,
    cmd: np.ndarray,
    state: ControllerState,
    design: np.ndarray,
) -> ControllerState:
    """Bumpless switch of each vehicle to `design` (N,) at this sample (y (N, 6), cmd (N, 3)):
    the integrators carry over; the offset makes the new design's output on its live
    thrusters equal to the old design's at this sample. Vehicles whose design does not
    change keep their state."""
    y = np.asarray(y, dtype=float)
    cmd = np.asarray(cmd, dtype=float)
    design = np.asarray(design, dtype=int)
    changed = (design != state.design)[:, None]
    old = _feedback(ctrl, y, cmd, state.design, state.integral) + state.offset
    new = _feedback(ctrl, y, cmd, design, state.integral)
    offset = np.where(changed, old - new, state.offset)
    offset = np.where(ctrl.pinned[design], 0.0, offset)
    return ControllerState(integral=state.integral.copy(), design=design, offset=offset)


def reconfigurable_step(
    ctrl: ReconfigurableLQ, y: np.ndarray, cmd: np.ndarray, state: ControllerState
) -> tuple[LQOutput, ControllerState]:
    """One control sample of N vehicles, y (N, 6), cmd (N, 3); pure.

    As `lq_step`, with each vehicle's design: u_T from its gains plus the fading offset;
    eq. (10) inverted; each live thruster saturated in its known range; a pinned thruster's
    command is its fault's speed (its u_T is reported as the slip that speed gives, eq. 10);
    anti-windup holds the integrators while any live thruster is saturated."""
    y = np.asarray(y, dtype=float)
    cmd = np.asarray(cmd, dtype=float)
    err, _ = servo_errors(y, cmd)
    d = state.design
    u_T = _feedback(ctrl, y, cmd, d, state.integral) + state.offset
    base = ctrl.base
    u = y[..., 0:1]
    n = propeller_speed(base, u, u_T)
    lo, hi, pinned = ctrl.n_lo[d], ctrl.n_hi[d], ctrl.pinned[d]
    n_cmd = np.where(pinned, ctrl.pinned_rps[d], np.clip(n, lo, hi))
    slip = (np.nan_to_num(ctrl.pinned_rps[d]) * base.u0 / base.n0 - u) / smooth_abs(u, base.u_low)
    u_T = np.where(pinned, slip, u_T)
    saturated = ((n <= lo) | (n >= hi)) & ~pinned
    hold = saturated.any(axis=-1, keepdims=True)
    integral = np.where(hold, state.integral, state.integral + base.dt * err)
    out = LQOutput(n_cmd=n_cmd, u_T=u_T, saturated=saturated, integral=integral)
    return out, ControllerState(
        integral=integral, design=d.copy(), offset=state.offset * ctrl.offset_decay
    )


# --- the linear cost comparison --------------------------------------------------------------
def lyapunov_cost(
    Phi: np.ndarray, Gamma: np.ndarray, K: np.ndarray, Q: np.ndarray, R: np.ndarray
) -> np.ndarray | None:
    """P with x0' P x0 = sum_k (x' Q x + u' R u) under u = -K x on (Phi, Gamma): the discrete
    Lyapunov equation P = Acl' P Acl + Q + K' R K, Acl = Phi - Gamma K (`control.dlyap`).
    None when Acl is not stable (the cost is infinite)."""
    Acl = Phi - Gamma @ K
    if np.abs(np.linalg.eigvals(Acl)).max() >= 1.0:
        return None
    import control  # see design_for_health

    P = np.asarray(control.dlyap(Acl.T, Q + K.T @ R @ K))
    return 0.5 * (P + P.T)


@dataclass(frozen=True)
class CostComparison:
    """The reconfigured design against the nominal gain on one faulty linear plant, both
    measured with the reconfigured design's cost (its Q and the kept thrusters' R)."""

    speed_mps: float
    health: Health
    P_reconfigured: np.ndarray  # (9, 9) Riccati solution
    P_nominal: np.ndarray | None  # (9, 9) Lyapunov solution; None: destabilised
    radius_reconfigured: float
    radius_nominal: float  # spectral radius of the nominal gain on the faulty plant

    @property
    def nominal_stable(self) -> bool:
        return self.P_nominal is not None

    def cost(self, x0: np.ndarray) -> tuple[float, float]:
        """(reconfigured, nominal) cost x0' P x0 from the augmented initial state x0 (9,);
        the nominal is inf when it destabilises the plant."""
        x0 = np.asarray(x0, dtype=float)
        nominal = math.inf if self.P_nominal is None else float(x0 @ self.P_nominal @ x0)
        return float(x0 @ self.P_reconfigured @ x0), nominal


def compare_costs(
    config: LQConfig, params: VehicleParams, speed_mps: float, health: Health
) -> CostComparison:
    """The faulty linear plant at `speed_mps` (the config's model with B reduced or scaled by
    `health`): the reconfigured design's Riccati cost, and the nominal design's gain applied
    to that plant (its rows for the kept thrusters), by a Lyapunov solve."""
    Qr, Rr, _ = reconfigured_weights(config)
    model = model_at(config, params, speed_mps)
    fd = design_for_health(model, health, Qr, Rr, dt=config.design.sample_s)
    K_nom = design_at(config, params, speed_mps).K[fd.keep]
    P_nom = lyapunov_cost(fd.Phi, fd.Gamma, K_nom, fd.Q, fd.R)
    radius = float(np.abs(np.linalg.eigvals(fd.Phi - fd.Gamma @ K_nom)).max())
    return CostComparison(
        speed_mps=speed_mps,
        health=health,
        P_reconfigured=fd.P,
        P_nominal=P_nom,
        radius_reconfigured=fd.spectral_radius,
        radius_nominal=radius,
    )
