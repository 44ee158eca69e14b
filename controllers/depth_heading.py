"""The depth-and-heading autopilot of Fossen's REMUS 100, over N vehicles at once.

Two decoupled loops, sampled at the controller's call period h (`dt`), written from the
equations of Fossen (2021, *Handbook of Marine Craft Hydrodynamics and Motion Control*, 2nd
ed.) in the discrete form of PythonVehicleSimulator's `remus100.depthHeadingAutopilot` (PVS
@c717e073d7a839dcb5956cf20c595132f1fa249a, vehicles/remus100.py lines 427-503 with
lib/control.py::integralSMC and lib/guidance.py::refModel3), whose calls it reproduces one
for one (tests/controllers/test_depth_heading.py against tests/fixtures/pvs/
remus100_autopilot_calls.npz). ssa(x) = ((x + pi) mod 2 pi) - pi, the smallest signed angle
in [-pi, pi).

**Depth, by successive loop closure** (an outer PI loop depth -> pitch, an inner PID loop
pitch -> stern planes with heave-velocity feedback):

    (1) z_d      <- exp(-h wn_z) z_d + (1 - exp(-h wn_z)) z_ref
                    the setpoint's first-order low-pass (z_d' = wn_z (z_ref - z_d)), exact
                    over a held sample; updated first, and (2)-(4) use the new z_d
    (2) theta_d   = Kp_z ((z - z_d) + z_int / T_z)                          outer PI
    (3) delta_s   = -Kp_theta ssa(theta - theta_d) - Kd_theta q - Ki_theta theta_int - K_w w
    (4) z_int    <- z_int + h (z - z_d);  theta_int <- theta_int + h ssa(theta - theta_d)

The stern planes are commanded as -delta_s (PVS's actuator sign: its `u_control` holds
-delta_s); (4) comes after (2)-(3), so the command uses the integrals of the samples before.

**Heading, integral sliding-mode control with a third-order reference model** (Fossen 2021,
eq. 16.479, as PVS's remus100.py line 222 cites it, on the Nomoto model T r' + r = K delta_r;
the reference model of Fossen 2021 §12.1.1, as MSS's refModel.m cites it). With
the reference (psi_d, r_d, a_d) and the integral e_psi_int as they are at the call, before
any update:

    (5) e_psi     = psi - psi_d;  e_r = r - r_d
    (6) sigma     = e_r + 2 lam ssa(e_psi) + lam^2 e_psi_int                sliding surface
    (7) r_r       = r_d - 2 lam ssa(e_psi) - lam^2 e_psi_int                virtual reference
        r_r'      = a_d - 2 lam e_r - lam^2 ssa(e_psi)
    (8) delta_r   = (T r_r' + r_r - K_d sigma - K_sigma sat(sigma / phi_b)) / K
                    sat(s) = sign(s) where |s| > 1, else s (the boundary layer phi_b)
    (9) e_psi_int <- e_psi_int + h ssa(e_psi)
   (10) j_d       = wn^3 (psi_ref - psi_d) - (2 zeta + 1) wn^2 r_d - (2 zeta + 1) wn a_d
                    (the reference model psi_d''' + (2 zeta + 1) wn psi_d'' + (2 zeta + 1)
                    wn^2 psi_d' + wn^3 psi_d = wn^3 psi_ref, three poles at -wn for zeta = 1)
   (11) psi_d    <- psi_d + h r_d;  r_d <- r_d + h a_d;  a_d <- a_d + h j_d    forward Euler
   (12) r_d      <- clip(r_d, -r_max, r_max)                      the rate's saturation

psi, psi_d and psi_ref are not wrapped (ssa wraps only the errors it is written on): a
heading measured across +-pi changes e_psi by 2 pi and none of (6)-(9), while the reference
model steers psi_d towards psi_ref as given, the long way round if psi_ref says so.

The propeller is not this law's: its command (`DepthHeadingGains.propeller_rps`, rev/s) is
held constant and passed through, as PVS's `ref_n` is.

Public API:

- `DepthHeadingGains`: the gains (SI units, radians), the propeller command and the names of
  the three actuators in the vehicle's model (`actuators`: rudder, stern planes, propeller),
  with the provenance of each number;
- `load_depth_heading_gains(path)`: the `[depth_heading]` table of a vehicle folder's
  controllers.toml (the folder or the file); every number `{ value, unit, source }`, the
  actuator names plain strings in `[depth_heading.actuators]`; an unknown or missing key, a
  value that is not a finite number, a non-positive time constant, bandwidth (lam's too),
  damping ratio, rate limit, boundary layer or Nomoto gain, or a negative gain is an
  `InputError` naming the file and key;
- `DepthHeadingState`: the seven states as (N,) arrays; `DepthHeadingState.zeros(n)` is
  PVS's start (everything 0: z_d starts at the surface and psi_d at north, whatever the
  vehicle's own depth and heading);
- `depth_heading_step(gains, state, dt, z, theta, psi, w, q, r, z_ref, psi_ref)` ->
  `(delta_r, delta_s_command)`, (N,) arrays in rad in the actuators' sign, after updating
  `state`'s arrays in place. Inputs are (N,) arrays (or scalars) in m, rad, m/s, rad/s; `dt`
  is the call period in s (PVS calls it every simulation step). The commands are not
  limited: the fins' angle limits are the actuators' (PVS saturates the fin positions, not
  the autopilot's commands).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
from pydantic import BaseModel, ConfigDict, ValidationError

from sim.errors import InputError
from sim.tomlfile import (
    NonNegativeNumber,
    Number,
    PositiveNumber,
    input_error_from,
    read_toml,
    unwrap_section,
)

TUNING_FILE = "controllers.toml"
SECTION = "depth_heading"
ACTUATORS = "actuators"
# The seven states, in the order the fixtures and PVS's attributes name them.
STATE_NAMES = ("psi_d", "r_d", "a_d", "z_d", "e_psi_int", "z_int", "theta_int")


class _Section(BaseModel):
    model_config = ConfigDict(extra="forbid", frozen=True, allow_inf_nan=False)


class _GainsTable(_Section):
    # heading: reference model (10)-(12)
    wn_d: PositiveNumber
    zeta_d: PositiveNumber
    r_max: PositiveNumber
    # heading: sliding surface and law (6)-(8)
    lam: PositiveNumber
    phi_b: PositiveNumber
    K_d: NonNegativeNumber
    K_sigma: NonNegativeNumber
    K_nomoto: PositiveNumber
    T_nomoto: PositiveNumber
    # depth (1)-(4)
    wn_d_z: PositiveNumber
    Kp_z: NonNegativeNumber
    T_z: PositiveNumber
    Kp_theta: NonNegativeNumber
    Kd_theta: NonNegativeNumber
    Ki_theta: NonNegativeNumber
    K_w: NonNegativeNumber
    # passed through
    propeller_rps: Number


class _ActuatorsTable(_Section):
    rudder: str
    stern_planes: str
    propeller: str


@dataclass(frozen=True)
class ActuatorNames:
    """The actuators the autopilot drives, by their names in the vehicle's model."""

    rudder: str
    stern_planes: str
    propeller: str


@dataclass(frozen=True)
class DepthHeadingGains:
    """The autopilot's gains, in SI units and radians (the equations' symbols in the module
    docstring: wn_d = wn, zeta_d = zeta, K_nomoto = K, T_nomoto = T, wn_d_z = wn_z)."""

    wn_d: float  # rad/s, heading reference model's natural frequency
    zeta_d: float  # 1, its damping ratio
    r_max: float  # rad/s, its rate limit
    lam: float  # 1/s, the sliding surface's bandwidth
    phi_b: float  # rad/s, the boundary layer's thickness
    K_d: float  # 1, the gain on sigma
    K_sigma: float  # rad/s, the switching gain
    K_nomoto: float  # 1/s, Nomoto's gain (yaw rate per rudder angle)
    T_nomoto: float  # s, Nomoto's time constant
    wn_d_z: float  # rad/s, the depth setpoint's low-pass bandwidth
    Kp_z: float  # rad/m, outer loop's proportional gain
    T_z: float  # s, outer loop's integral time
    Kp_theta: float  # 1, inner loop's proportional gain
    Kd_theta: float  # s, inner loop's derivative gain
    Ki_theta: float  # 1/s, inner loop's integral gain
    K_w: float  # rad s/m, heave-velocity feedback
    propeller_rps: float  # rev/s, the propeller's constant command
    actuators: ActuatorNames
    # `depth_heading.<key>` -> its source in the file
    provenance: dict[str, str] = field(default_factory=dict, compare=False, repr=False)


@dataclass
class DepthHeadingState:
    """The autopilot's states, each an (N,) float array, updated in place by the step."""

    psi_d: np.ndarray  # rad, the reference heading (not wrapped)
    r_d: np.ndarray  # rad/s, its rate
    a_d: np.ndarray  # rad/s^2, its acceleration
    z_d: np.ndarray  # m, the low-passed depth setpoint
    e_psi_int: np.ndarray  # rad s, the integral of ssa(psi - psi_d)
    z_int: np.ndarray  # m s, the integral of z - z_d
    theta_int: np.ndarray  # rad s, the integral of ssa(theta - theta_d)

    @classmethod
    def zeros(cls, n: int) -> DepthHeadingState:
        """PVS's initial state for `n` vehicles: all seven states 0."""
        return cls(*(np.zeros(n) for _ in STATE_NAMES))

    def as_array(self) -> np.ndarray:
        """(N, 7) in `STATE_NAMES` order (a copy)."""
        return np.column_stack([getattr(self, k) for k in STATE_NAMES])


def load_depth_heading_gains(
    path: str | Path,
    overrides: dict[str, Any] | None = None,
    *,
    overrides_source: str | Path | None = None,
) -> DepthHeadingGains:
    """The `[depth_heading]` table of a controllers.toml (or of a vehicle folder's). The
    file's other tables are not this loader's and are not read. `overrides`: plain numbers
    replacing gains of the table (a scenario's `[controller.depth_heading]`), validated as the
    file's are, an error naming `controller.depth_heading.<key>` in `overrides_source`."""
    path = Path(path)
    if path.is_dir():
        path = path / TUNING_FILE
    raw = read_toml(path, what="controller tuning file")
    if SECTION not in raw:
        raise InputError(path, SECTION, "missing key")
    table = raw[SECTION]
    if not isinstance(table, dict):
        raise InputError(path, SECTION, "expected a table")
    numbers = {k: v for k, v in table.items() if k != ACTUATORS}
    if ACTUATORS not in table:
        raise InputError(path, f"{SECTION}.{ACTUATORS}", "missing key")
    names = table[ACTUATORS]
    if not isinstance(names, dict):
        raise InputError(path, f"{SECTION}.{ACTUATORS}", "expected a table of names")
    # an unknown key first: a misspelt key is also a missing one, and the misspelling is the fix
    for where, keys, model in (
        (SECTION, numbers, _GainsTable),
        (ACTUATORS, names, _ActuatorsTable),
    ):
        for key in keys:
            if key not in model.model_fields:
                prefix = SECTION if where == SECTION else f"{SECTION}.{ACTUATORS}"
                raise InputError(path, f"{prefix}.{key}", "unknown key")
    provenance: dict[str, str] = {}
    values = unwrap_section(numbers, path, SECTION, provenance)
    if overrides:
        where = Path(overrides_source) if overrides_source is not None else path
        for key, value in overrides.items():
            if key not in _GainsTable.model_fields:
                raise InputError(where, f"controller.depth_heading.{key}", "unknown key")
            values[key] = value
            provenance[f"{SECTION}.{key}"] = f"{where}: [controller.depth_heading] {key}"
        _validated(_GainsTable, values, where, ("controller", "depth_heading"))
    gains = _validated(_GainsTable, values, path, (SECTION,))
    actuators = _validated(_ActuatorsTable, names, path, (SECTION, ACTUATORS))
    for key in _ActuatorsTable.model_fields:
        if not getattr(actuators, key).strip():
            raise InputError(path, f"{SECTION}.{ACTUATORS}.{key}", "must be a non-empty string")
    return DepthHeadingGains(
        **gains.model_dump(),
        actuators=ActuatorNames(**actuators.model_dump()),
        provenance=provenance,
    )


def _validated(model: type[BaseModel], values: dict[str, Any], path: Path, where: tuple) -> Any:
    try:
        return model.model_validate(values)
    except ValidationError as exc:
        raise input_error_from(exc, path, prefix=where) from None


def ssa(angle: np.ndarray) -> np.ndarray:
    """The smallest signed angle, in [-pi, pi)."""
    return np.mod(angle + math.pi, 2.0 * math.pi) - math.pi


def depth_heading_step(
    gains: DepthHeadingGains,
    state: DepthHeadingState,
    dt: float,
    z: np.ndarray,
    theta: np.ndarray,
    psi: np.ndarray,
    w: np.ndarray,
    q: np.ndarray,
    r: np.ndarray,
    z_ref: np.ndarray,
    psi_ref: np.ndarray,
) -> tuple[np.ndarray, np.ndarray]:
    """One sample of eqs. (1)-(12) for N vehicles: `(delta_r, delta_s_command)` in rad, the
    rudder's and the stern planes' commands in the actuators' sign (the stern planes' is
    -delta_s of eq. (3)). `state` is updated in place: z_d before its use, the integrators
    and the reference model after the commands (which use their values at the call)."""
    if not dt > 0.0:
        raise ValueError(f"dt must be a positive sample time, got {dt!r}")
    g = gains
    # (1): the factor of an exact first-order hold, per sample
    decay = math.exp(-dt * g.wn_d_z)
    state.z_d[...] = decay * state.z_d + (1.0 - decay) * z_ref
    # (2)-(3)
    depth_error = z - state.z_d
    theta_d = g.Kp_z * (depth_error + (1.0 / g.T_z) * state.z_int)
    pitch_error = ssa(theta - theta_d)
    delta_s = -g.Kp_theta * pitch_error - g.Kd_theta * q - g.Ki_theta * state.theta_int - g.K_w * w

    # (5)-(8), on the reference and integral as they are at the call
    e_psi = psi - state.psi_d
    e_r = r - state.r_d
    wrapped = ssa(e_psi)
    two_lam, lam2 = 2.0 * g.lam, g.lam**2
    r_r_dot = state.a_d - two_lam * e_r - lam2 * wrapped
    r_r = state.r_d - two_lam * wrapped - lam2 * state.e_psi_int
    sigma = e_r + two_lam * wrapped + lam2 * state.e_psi_int
    layer = sigma / g.phi_b
    switching = np.where(np.abs(layer) > 1.0, np.sign(sigma), layer)
    delta_r = (g.T_nomoto * r_r_dot + r_r - g.K_d * sigma - g.K_sigma * switching) / g.K_nomoto

    # (4) and (9): forward Euler, after the commands
    state.z_int[...] = state.z_int + dt * depth_error
    state.theta_int[...] = state.theta_int + dt * pitch_error
    state.e_psi_int[...] = state.e_psi_int + dt * wrapped

    # (10)-(12)
    c3, c2, c1 = g.wn_d**3, (2 * g.zeta_d + 1) * g.wn_d**2, (2 * g.zeta_d + 1) * g.wn_d
    jerk = c3 * (psi_ref - state.psi_d) - c2 * state.r_d - c1 * state.a_d
    state.psi_d[...] = state.psi_d + dt * state.r_d
    state.r_d[...] = np.clip(state.r_d + dt * state.a_d, -g.r_max, g.r_max)
    state.a_d[...] = state.a_d + dt * jerk
    return np.asarray(delta_r, dtype=float), np.asarray(-delta_s, dtype=float)


# What the autopilot logs each sample: its reference heading and filtered depth as they are
# when the sample's command is computed (PVS's states before the call).
AUTOPILOT_COLUMNS = ("psi_d", "r_d", "z_d")


class DepthHeadingAutopilot:
    """The autopilot of N vehicles behind the controller protocol (controllers/protocol.py):
    each sample it reads the depth, attitude, heave velocity and rates measured and the depth
    and heading commanded, and returns (N, K) commands in the vehicle model's actuator order
    (the rudder's and stern planes' angles in rad, the propeller's speed in rev/s; any other
    actuator 0). `columns` it logs (`AUTOPILOT_COLUMNS`).

    `unwrap_heading`: the commanded heading is taken as the one nearest the reference model's
    (psi_d + ssa(psi_cmd - psi_d)), for a guidance law whose headings are wrapped to +-pi and
    would otherwise send the reference the long way round at the wrap; False gives the law
    the command as it is, as PVS does with its setpoint."""

    columns = AUTOPILOT_COLUMNS

    def __init__(
        self,
        gains: DepthHeadingGains,
        n_vehicles: int,
        actuators: tuple[str, ...],
        dt: float,
        *,
        propeller_rps: np.ndarray | None = None,
        unwrap_heading: bool = False,
    ) -> None:
        names = gains.actuators
        for role in ("rudder", "stern_planes", "propeller"):
            if getattr(names, role) not in actuators:
                raise ValueError(
                    f"the autopilot's {role} {getattr(names, role)!r} is not an actuator of the "
                    f"vehicle ({', '.join(actuators)})"
                )
        self.gains = gains
        self.n = n_vehicles
        self.dt = float(dt)
        self.K = len(actuators)
        self._cols = [actuators.index(getattr(names, r)) for r in ("rudder", "stern_planes")]
        self._prop = actuators.index(names.propeller)
        self._n_cmd = (
            np.full(n_vehicles, gains.propeller_rps)
            if propeller_rps is None
            else np.asarray(propeller_rps, dtype=float)
        )
        self.unwrap_heading = unwrap_heading
        self.state = DepthHeadingState.zeros(n_vehicles)
        self._logged = np.zeros((n_vehicles, len(AUTOPILOT_COLUMNS)))
        self._out = np.zeros((n_vehicles, self.K))

    def __call__(self, measurement: Any, command: Any) -> np.ndarray:
        m, c, s = measurement, command, self.state
        self._logged[:] = np.column_stack([s.psi_d, s.r_d, s.z_d])
        psi_ref = np.asarray(c.psi_cmd, dtype=float)
        if self.unwrap_heading:
            psi_ref = s.psi_d + ssa(psi_ref - s.psi_d)
        delta_r, delta_s = depth_heading_step(
            self.gains, s, self.dt, m.z, m.theta, m.psi, m.w, m.q, m.r, c.z_cmd, psi_ref
        )
        out = self._out
        out[:] = 0.0
        out[:, self._cols[0]] = delta_r
        out[:, self._cols[1]] = delta_s
        out[:, self._prop] = self._n_cmd
        return out.copy()

    def logged(self) -> np.ndarray:
        """(N, 3) psi_d (rad), r_d (rad/s), z_d (m) at the last call, before its update."""
        return self._logged.copy()

    def restart(self, which: np.ndarray) -> None:
        """The vehicles `which` start again from PVS's initial state (all 0)."""
        for name in STATE_NAMES:
            getattr(self.state, name)[which] = 0.0
