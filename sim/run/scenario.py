"""Scenario files (TOML) as validated, typed objects (docs/scenarios.md).

A scenario is data: which vehicle, in which basin, where it starts, what drives it (an
open-loop propeller schedule, or the LQ controller with a command schedule and optional
waypoints), which surface effects are on, whether the water moves (`[current]`), how long
it runs and which clearance margins `auvsim check` holds it to. Units are in the key names
(`depth_m`, `heading_deg`). Unknown keys, wrong types, non-finite numbers, impossible values
and times out of order are `InputError`s naming the file and the key; `parse_scenario`
raises nothing else, for any TOML-like input (tests/run/test_scenario_fuzz.py). Paths are
relative to the scenario file.

`extends = "other.toml"` makes a scenario a variant of another (which must be valid on its
own): tables merge key by key, and any other value (numbers, strings, arrays such as
`[[commands]]`) replaces the base's. Checks that need the vehicle and its MJCF (the initial
pose against the basin's walls) run when the run is built (`sim.run.setup.check_initial_pose`).
"""

from __future__ import annotations

import itertools
from collections.abc import Mapping
from pathlib import Path
from typing import Annotated, Any, Literal

from pydantic import (
    BaseModel,
    ConfigDict,
    Field,
    PrivateAttr,
    StrictBool,
    ValidationError,
    field_validator,
    model_validator,
)

from sim.errors import InputError, shown_path
from sim.paths import MODELS_DIR
from sim.tomlfile import check_depth, input_error_from, read_toml, within
from sim.world.tank import MAX_EXTENT_M, Tank, make_tank

# Times on the control grid are compared with this slack (s): TOML decimals are not exact.
_TIME_SLACK_S = 1e-9

# TOML has real types: a number is not accepted as a string, nor a bool as a number.
Finite = Annotated[float, Field(allow_inf_nan=False, strict=True)]
NonNegative = Annotated[float, Field(ge=0.0, allow_inf_nan=False, strict=True)]
Positive = Annotated[float, Field(gt=0.0, allow_inf_nan=False, strict=True)]
Quad = tuple[Finite, Finite, Finite, Finite]
# A position (m): no farther from the origin than a basin may reach (sim.world.tank).
Position = Annotated[
    Finite, within(-MAX_EXTENT_M, MAX_EXTENT_M, "m (MAX_EXTENT_M, the farthest a basin reaches)")
]
# Initial velocities no faster than the runner's divergence bounds (sim/world/vehicle_model.py: a
# state beyond them is taken as a diverged integration), so a run does not fail at once.
MAX_SPEED_MPS = 100.0
MAX_RATE_RADPS = 100.0
_DIVERGED = "(faster is a diverged state to the runner)"
Velocity = Annotated[Finite, within(-MAX_SPEED_MPS, MAX_SPEED_MPS, f"m/s {_DIVERGED}")]
Rate = Annotated[Finite, within(-MAX_RATE_RADPS, MAX_RATE_RADPS, f"rad/s {_DIVERGED}")]
# The most physics steps (run.duration_s / run.dt_s) a run may take. The clearance monitor
# keeps every step (about 0.4 kB each) and a step costs about 0.2 ms, so this is at most about
# 0.4 GB and a few minutes; a longer run is refused at parse, before anything is allocated.
# The trajectory has one row per control sample, never more rows than steps.
MAX_PHYSICS_STEPS = 1_000_000
# Keys of a scenario holding paths, relative to the file that gives them.
_PATH_KEYS = (
    ("vehicle", "model"),
    ("vehicle", "coefficients"),
    ("controller", "weights"),
    ("controller", "gains"),
    ("surface", "parameters"),
    ("sensors", "parameters"),
)
# How many levels of `extends` a scenario may have: the file the user gives extends a base,
# which may extend another, up to this many (a cycle is an error before this is reached).
_MAX_EXTENDS_DEPTH = 8


class _TooDeep(Exception):
    """An `extends` past `_MAX_EXTENDS_DEPTH`, found in a base: the scenario the user gave
    (the chain's first file) is the one to blame, so it travels up to there."""


class _Table(BaseModel):
    model_config = ConfigDict(extra="forbid", frozen=True, allow_inf_nan=False)


class VehicleSection(_Table):
    model: str = str(MODELS_DIR / "dusauv.xml")
    coefficients: str = str(MODELS_DIR / "dusauv.toml")
    # {section: {key: value}} replacing values of the coefficient file.
    overrides: dict[str, dict[str, Any]] = {}
    # {section: {key: value}} applied last, to the simulated vehicle only (sim/run/perturbed.py):
    # the vehicle in the water differs from the one its controller is designed for.
    perturbations: dict[str, dict[str, Any]] = {}
    # Sets y_G so that the static roll equilibrium is this angle (section 5: 8.4 deg).
    roll_bias_deg: Finite | None = Field(default=None, gt=-45.0, lt=45.0)


class InitialSection(_Table):
    """Initial state: a preset from the coefficient file (Table 1), then per-key values."""

    preset: str | None = None
    x_m: Position | None = None
    y_m: Position | None = None
    z_m: Position | None = None
    phi_deg: Finite | None = Field(default=None, gt=-180.0, le=180.0)
    theta_deg: Finite | None = Field(default=None, gt=-90.0, lt=90.0)
    psi_deg: Finite | None = Field(default=None, ge=-360.0, le=360.0)
    u_mps: Velocity | None = None
    v_mps: Velocity | None = None
    w_mps: Velocity | None = None
    p_radps: Rate | None = None
    q_radps: Rate | None = None
    r_radps: Rate | None = None
    # Initial propeller speeds (rev/s); they matter with a rotor lag. Default: the first command.
    n_rps: Quad | None = None


class TankSection(_Table):
    """The basin: every key defaults to `models/kordi_basin.toml` (sim/world/tank.py)."""

    kind: Literal["basin", "open_water"] | None = None
    width_m: Finite | None = None
    length_m: Finite | None = None
    water_depth_m: Finite | None = None
    north_min_m: Finite | None = None
    east_min_m: Finite | None = None
    surface_z_m: Finite | None = None
    wall_thickness_m: Finite | None = None
    freeboard_m: Finite | None = None


class SurfaceSection(_Table):
    """Surface effects (sim/dynamics/surface.py), each off by default as in the paper's
    simulation."""

    emergence: StrictBool = False
    ventilation: StrictBool = False
    buoyancy: StrictBool = False
    damping: StrictBool = False
    parameters: str = str(MODELS_DIR / "surface_effects.toml")
    # {section: {key: value}} replacing values of the parameter file.
    overrides: dict[str, dict[str, Any]] = {}

    @model_validator(mode="after")
    def _ventilation_needs_emergence(self) -> SurfaceSection:
        if self.ventilation and not self.emergence:
            raise ValueError("ventilation is a factor on the emergence law: set emergence = true")
        return self

    @property
    def any(self) -> bool:
        return self.emergence or self.buoyancy or self.damping


class CurrentProfileSection(_Table):
    """The current's depth profile: c(z, t) = f(z) b(t) (sim/dynamics/current.py).

    uniform: f = 1. linear: f = 1 + shear_per_m (z - z_ref_m), z the NED depth (m, the depth
    sensor's datum). table: f piecewise linear through `factors` at `depths_m` (increasing),
    constant beyond the first and last depth. The keys of the other kinds are errors."""

    kind: Literal["uniform", "linear", "table"] = "uniform"
    shear_per_m: Finite | None = None
    z_ref_m: Finite | None = None
    depths_m: list[Finite] | None = None
    factors: list[Finite] | None = None


class CurrentVariationSection(_Table):
    """First-order Gauss-Markov variation of the current's horizontal speed and direction:
    each deviation from the given value (at which it starts) has a time constant and a
    stationary standard deviation; a standard deviation of 0 (the default) is no variation.
    Drawn from its own generator, seeded by `seed`."""

    speed_std_mps: NonNegative = 0.0
    speed_tau_s: Positive | None = None
    direction_std_deg: NonNegative = Field(default=0.0, le=180.0)
    direction_tau_s: Positive | None = None
    seed: int = Field(default=0, ge=0, strict=True)


class CurrentSection(_Table):
    """A current: the water's velocity in NED, as a horizontal speed toward a direction
    (degrees clockwise from north, where the water goes to) or as components, plus an
    optional vertical component, a depth profile and a variation in time."""

    speed_mps: NonNegative | None = None
    direction_deg: Finite | None = Field(default=None, ge=-360.0, le=360.0)
    north_mps: Finite | None = None
    east_mps: Finite | None = None
    down_mps: Finite | None = None
    profile: CurrentProfileSection = CurrentProfileSection()
    variation: CurrentVariationSection | None = None


class ChecksSection(_Table):
    """Clearance margins for `auvsim check` (m), from the hull geometry to each basin geom:
    it fails when a clearance falls below its margin. The surface clearance is positive when
    the hull is fully below the surface; `surface_m` unset means the surface is not checked,
    and it applies from `surface_from_s` on (a run that starts awash, as Table 1's does)."""

    wall_m: NonNegative = 0.0
    floor_m: NonNegative = 0.0
    surface_m: Finite | None = None
    surface_from_s: NonNegative = 0.0


# The largest reward weight. Only the weights' ratios shape what a policy learns, and 1e6
# leaves six orders of magnitude between any two terms; a larger one could overflow: 1e308
# times a squared error is -inf, where 1e6 times any error a run can reach stays finite (its
# speeds are bounded by the divergence check, its duration by [run]'s 1e6 s).
MAX_REWARD_WEIGHT = 1e6
Weight = Annotated[float, Field(ge=0.0, le=MAX_REWARD_WEIGHT, allow_inf_nan=False, strict=True)]


class RewardSection(_Table):
    """The weights of the reward of the step-by-step environment (sim/envs/reward.py,
    docs/controllers.md): per step, `alive` minus each weight times its term (the squared
    speed, depth and wrapped heading errors in SI units, the mean squared propeller speed as
    a fraction of the largest, 1 for a contact and 1 for a broken `[checks]` margin), each in
    [0, MAX_REWARD_WEIGHT]. A run (`auvsim run`, `check`, `sweep`) does not read it."""

    alive: Weight = 1.0
    speed: Weight = 1.0
    depth: Weight = 1.0
    heading: Weight = 1.0
    effort: Weight = 0.1
    contact: Weight = 100.0
    margin: Weight = 10.0


# The white-noise keys that `[sensors]` had before the instrument models replaced them.
_OLD_SENSOR_KEYS = (
    "gyro_radps",
    "accel_mps2",
    "depth_m",
    "velocity_mps",
    "attitude_deg",
    "position_m",
)


class SensorsSection(_Table):
    """The instruments (sim/run/instruments.py, docs/estimation.md): a grade of the sensors file
    ("ideal" by default: every state measured exactly, as the paper's simulation), with
    per-instrument overrides of single values, and forced DVL dropouts. Seeded by [run] seed."""

    grade: str = Field(default="ideal", min_length=1, max_length=64, pattern=r"^[A-Za-z0-9_-]+$")
    parameters: str = str(MODELS_DIR / "sensors.toml")
    # {key: value} replacing the grade's values of one instrument (checked when built).
    gyro: dict[str, Any] = {}
    accel: dict[str, Any] = {}
    dvl: dict[str, Any] = {}
    depth: dict[str, Any] = {}
    compass: dict[str, Any] = {}
    # Forced loss of bottom lock: [start, end) windows in s, each starting after t = 0.
    dvl_dropouts_s: list[tuple[NonNegative, NonNegative]] = []

    @model_validator(mode="before")
    @classmethod
    def _replaced_keys(cls, data: Any) -> Any:
        if isinstance(data, dict):
            old = [k for k in _OLD_SENSOR_KEYS if k in data]
            if old:
                raise ValueError(
                    f"{old[0]!r} is gone: the white-noise keys were replaced by instrument "
                    'models, grade = "paper" | "degraded" | "ideal" and per-instrument tables '
                    "(docs/scenarios.md)"
                )
        return data

    @field_validator("dvl_dropouts_s")
    @classmethod
    def _windows(cls, windows: list[tuple[float, float]]) -> list[tuple[float, float]]:
        for i, (a, b) in enumerate(windows):
            if not 0.0 < a < b:
                raise ValueError(
                    f"window {i} must be [start, end] with 0 < start < end (the DVL's first "
                    "ping at t = 0 gives the initial reading)"
                )
        return windows

    @property
    def overrides(self) -> dict[str, dict[str, Any]]:
        """{instrument: {key: value}} for the instruments given."""
        return {
            name: getattr(self, name)
            for name in ("gyro", "accel", "dvl", "depth", "compass")
            if getattr(self, name)
        }


# A probability (outliers, dropouts of the acoustic fixes).
Probability = Annotated[float, Field(ge=0.0, le=1.0, allow_inf_nan=False, strict=True)]
# The most beacons an LBL may have (each is one scalar update of the filter per cycle).
MAX_BEACONS = 64
# The largest noise, outlier length or speed a navigation key takes (m, m/s, m/s^2): far beyond
# any instrument's, and small enough that the filter's squares of them stay finite.
_NAV_MAX = 1.0e6
NavValue = Annotated[
    NonNegative, within(0.0, _NAV_MAX, "(far beyond any acoustic instrument or vehicle)")
]
NavPositive = Annotated[
    Positive, within(0.0, _NAV_MAX, "(far beyond any acoustic instrument or vehicle)")
]


class Beacon(_Table):
    """An LBL beacon (NED, m): inside the basin, its walls and floor included."""

    x_m: Position
    y_m: Position
    z_m: Position


class LBLSection(_Table):
    """Long-baseline ranging (sim/run/acoustics.py): the beacons, and any value of the sensors
    file's [lbl] at the run's grade replaced (each the value used, SI units)."""

    beacons: list[Beacon] = Field(min_length=1, max_length=MAX_BEACONS)
    range_noise_std: NavValue | None = None
    rate_hz: NavPositive | None = None
    outlier_probability: Probability | None = None
    outlier_max_m: NavValue | None = None
    dropout_probability: Probability | None = None


class USBLSection(_Table):
    """An ultra-short-baseline fix from a transceiver at (x_m, y_m, z_m), NED: the slant range
    and the bearing to the vehicle; any value of the sensors file's [usbl] replaced."""

    x_m: Position
    y_m: Position
    z_m: Position
    range_noise_std: NavValue | None = None
    bearing_noise_std: NavValue | None = None  # rad
    rate_hz: NavPositive | None = None
    outlier_probability: Probability | None = None
    outlier_max_m: NavValue | None = None
    dropout_probability: Probability | None = None


class NavigationSection(_Table):
    """Where the vehicle thinks it is (docs/navigation.md): guidance and the controller read
    the estimate as the measurement's x, y. `type = "ekf"`: dead reckoning on the run's
    instruments ([sensors]: the DVL's bottom track rotated by the compass's and the gyros'
    attitude) fused with acoustic fixes (`fixes`) in an extended Kalman filter
    (controllers/navigation.py); `type = "ideal"`: the estimate is the truth, as without
    [navigation] (only its columns are added)."""

    type: Literal["ekf", "ideal"] = "ekf"
    dead_reckoning: StrictBool = True
    # Which acoustic fixes the filter fuses; a table of the other kind may be given unused.
    fixes: Literal["none", "lbl", "usbl"] = "none"
    lbl: LBLSection | None = None
    usbl: USBLSection | None = None
    # How well the start is known (1 sigma per axis, m): the estimate starts off the truth by a
    # draw of this (seeded by [run] seed), and the filter's variance starts at its square.
    initial_sd_m: NavValue = 0.1
    # A fix whose normalised innovation squared exceeds the chi-square quantile of this
    # probability is rejected (innovation gating).
    gate_probability: float = Field(default=0.999, gt=0.0, lt=1.0, allow_inf_nan=False, strict=True)
    # While the DVL has no bottom lock its last reading is held; the filter's velocity
    # uncertainty grows with this unknown acceleration (1 sigma per axis).
    dropout_accel_sd_mps2: NavValue = 0.1
    # Without dead reckoning the filter knows no velocity: the position walks with this speed
    # (1 sigma per axis).
    speed_sd_mps: NavPositive = 1.0


class Waypoint(_Table):
    x_m: Position
    y_m: Position
    # While steering to this waypoint the depth command is this (default: the schedule's).
    depth_m: Position | None = None


class GuidanceSection(_Table):
    """Line-of-sight heading to waypoints (Fossen 2011, section 10.3.2, lookahead-based):
    from `from_s` on, the heading command is the LOS angle to the current leg."""

    type: Literal["los"] = "los"
    from_s: NonNegative = 0.0
    lookahead_m: Positive = 5.0
    acceptance_radius_m: Positive = 2.0
    waypoints: list[Waypoint] = Field(min_length=1)


class OpenLoopStep(_Table):
    t_s: NonNegative
    n_rps: Quad


class OpenLoopSection(_Table):
    """Piecewise-constant propeller speeds: each step holds from t_s until the next one."""

    steps: list[OpenLoopStep] = Field(min_length=1)

    @field_validator("steps")
    @classmethod
    def _ordered(cls, steps: list[OpenLoopStep]) -> list[OpenLoopStep]:
        if steps[0].t_s != 0.0:
            raise ValueError("the first step must start at t_s = 0")
        for a, b in itertools.pairwise(steps):
            if not b.t_s > a.t_s:
                raise ValueError(f"step times must increase (t_s {b.t_s} after {a.t_s})")
        return steps


class ControllerSection(_Table):
    """What drives the vehicle: the LQ servo (`type = "lq"`: its weights file plus
    per-scenario overrides of its tables; with `reconfigure`, the LQ is redesigned for each
    fault when it is detected, controllers/reconfigure.py), the PID autopilot (`type =
    "pid"`: its gains file plus per-scenario overrides of its tables, controllers/pid.py), or
    a user's own controller (`type = "python"`: `entry` names it, `params` is handed to it;
    sim/run/user_controller.py, docs/controllers.md)."""

    type: Literal["lq", "pid", "python"] = "lq"
    # type = "python": "FILE.py:NAME" (the file relative to the scenario) or
    # "package.module:NAME"; NAME(spec) returns the controller.
    entry: str | None = Field(default=None, min_length=3, max_length=4096)
    params: dict[str, Any] = {}
    weights: str = str(MODELS_DIR / "dusauv_lq.toml")
    # Which surge speed the speed loop holds (and eq. (10)'s inversion uses): through the
    # water (the paper's u: a water-track DVL) or over the ground (a bottom-track DVL).
    # They differ only in a current (docs/scenarios.md, "[current]").
    speed_reference: Literal["water", "ground"] = "water"
    design: dict[str, Any] = {}
    Q: dict[str, Any] = {}
    R: dict[str, Any] = {}
    # The coefficients the gains are designed for: "nominal" (without [vehicle.perturbations],
    # what a real vehicle's controller knows) or "perturbed" (the simulated vehicle's own).
    design_vehicle: Literal["nominal", "perturbed"] = "nominal"
    # What the LQ sees: the readings ("none", the paper's LQ) or a Kalman filter's estimate
    # (the LQG, controllers/estimator.py); [controller.kalman] overrides its process noise.
    estimator: Literal["none", "kalman"] = "none"
    kalman: dict[str, Any] = {}
    # The sensors grade the filter's measurement noise is designed for (default: the run's
    # [sensors], with its overrides); the instruments of the run stay those of [sensors].
    estimator_grade: str | None = Field(
        default=None, min_length=1, max_length=64, pattern=r"^[A-Za-z0-9_-]+$"
    )
    reconfigure: StrictBool = False
    reconfigured_Q: dict[str, Any] = {}
    reconfigured_R: dict[str, Any] = {}
    reconfiguration: dict[str, Any] = {}
    # type = "pid": the gains file and [controller.<table>] overrides of its tables.
    gains: str = str(MODELS_DIR / "dusauv_pid.toml")
    speed: dict[str, Any] = {}
    depth: dict[str, Any] = {}
    pitch: dict[str, Any] = {}
    heading: dict[str, Any] = {}


# The keys each fault kind needs (sim/dynamics/faults.py); the others must be absent.
_FAULT_KEYS = {
    "lost": (),
    "stuck": ("n_rps",),
    "degraded": ("thrust_factor",),
    "limited": ("n_min_rps", "n_max_rps"),
}


class FaultEntry(_Table):
    """From t_s on, thruster `thruster` (1..4, the paper's numbering) is lost, stuck at
    `n_rps`, degraded by `thrust_factor`, or limited to [n_min_rps, n_max_rps]; the
    controller learns of it `detection_delay_s` later."""

    thruster: int = Field(ge=1, le=4, strict=True)
    kind: Literal["lost", "stuck", "degraded", "limited"]
    t_s: NonNegative
    detection_delay_s: NonNegative = 0.0
    n_rps: Finite | None = None
    thrust_factor: Finite | None = Field(default=None, ge=0.0, le=1.0)
    n_min_rps: Finite | None = None
    n_max_rps: Finite | None = None

    @model_validator(mode="after")
    def _keys_of_kind(self) -> FaultEntry:
        need = _FAULT_KEYS[self.kind]
        for key in need:
            if getattr(self, key) is None:
                raise ValueError(f"kind '{self.kind}' needs '{key}'")
        for key in ("n_rps", "thrust_factor", "n_min_rps", "n_max_rps"):
            if key not in need and getattr(self, key) is not None:
                raise ValueError(f"'{key}' does not apply to kind '{self.kind}'")
        if self.kind == "limited" and not self.n_min_rps < self.n_max_rps:  # type: ignore[operator]
            raise ValueError("n_min_rps must be below n_max_rps")
        return self


class CommandEntry(_Table):
    """From t_s on: any of speed, depth and heading; a ramp makes the change linear."""

    t_s: NonNegative
    speed_mps: Positive | None = None
    depth_m: Position | None = None
    heading_deg: Finite | None = Field(default=None, ge=-360.0, le=360.0)
    ramp_s: NonNegative = 0.0


Signal = Literal["speed", "depth", "heading", "roll"]


class PaperCheck(_Table):
    """One statement of the paper checked on the run (sim/run/paper_checks.py)."""

    id: str = Field(pattern=r"^[a-z0-9_]+$")
    statement: str = Field(min_length=1)
    kind: Literal["max_error", "error_at", "min_in_window", "mean_in_window", "all_saturated"]
    signal: Signal | None = None
    window_s: tuple[NonNegative, NonNegative] | None = None
    t_s: NonNegative | None = None
    limit: Positive | None = None
    range: tuple[Finite, Finite] | None = None
    target: Finite | None = None
    min_duration_s: NonNegative | None = None

    @model_validator(mode="after")
    def _complete(self) -> PaperCheck:
        need = {
            "max_error": ("signal", "window_s", "limit"),
            "error_at": ("signal", "t_s", "limit"),
            "min_in_window": ("signal", "window_s", "range"),
            "mean_in_window": ("signal", "window_s", "target", "limit"),
            "all_saturated": ("window_s", "min_duration_s"),
        }[self.kind]
        for key in need:
            if getattr(self, key) is None:
                raise ValueError(f"kind '{self.kind}' needs '{key}'")
        if self.window_s is not None and not self.window_s[0] < self.window_s[1]:
            raise ValueError("window_s must be [start, end] with start < end")
        return self


class RunSection(_Table):
    duration_s: Positive = Field(le=1e6)
    dt_s: Positive = 0.01
    # The paper's control sample period (section 5: 0.1 s); one trajectory row per sample.
    control_dt_s: Positive = 0.1
    seed: int = Field(default=0, ge=0, strict=True)
    # Which force-law path steps the vehicle: the native plugin (fast, mujoco.batch) or the
    # readable Python law injected through MuJoCo's control callback (the reference, to debug
    # with). The two agree to 1e-10 (tests/world/test_plugin.py).
    physics: Literal["plugin", "python"] = "plugin"

    @model_validator(mode="after")
    def _grid(self) -> RunSection:
        if self.dt_s > self.control_dt_s:
            raise ValueError(f"dt_s ({self.dt_s}) must not exceed control_dt_s")
        steps = self.duration_s / self.dt_s
        if steps > MAX_PHYSICS_STEPS * (1.0 + 1e-9):
            raise ValueError(
                f"duration_s / dt_s = {steps:.4g} physics steps is over the limit of "
                f"{MAX_PHYSICS_STEPS:,} (MAX_PHYSICS_STEPS: every step is logged, about 0.4 kB "
                f"and 0.2 ms each): shorten the run or lengthen dt_s"
            )
        ratio = self.control_dt_s / self.dt_s
        if abs(ratio - round(ratio)) > 1e-9 * ratio or round(ratio) < 1:
            raise ValueError(
                f"control_dt_s ({self.control_dt_s}) must be a whole multiple of dt_s ({self.dt_s})"
            )
        rows = self.duration_s / self.control_dt_s
        if abs(rows - round(rows)) > 1e-9 * rows:
            raise ValueError(
                f"duration_s ({self.duration_s}) must be a whole multiple of control_dt_s "
                f"({self.control_dt_s})"
            )
        return self

    @property
    def substeps(self) -> int:
        """Physics steps per control sample."""
        return round(self.control_dt_s / self.dt_s)

    @property
    def samples(self) -> int:
        """Control samples in the run (rows after t = 0)."""
        return round(self.duration_s / self.control_dt_s)


class Scenario(_Table):
    """A validated scenario; `path` is the file it came from."""

    schema_: Literal["auvsim.scenario/1"] = Field(alias="schema", default="auvsim.scenario/1")
    name: str = Field(min_length=1, max_length=200, pattern=r"^[A-Za-z0-9_.-]+$")
    description: str = ""
    extends: str | None = None
    vehicle: VehicleSection = VehicleSection()
    tank: TankSection = TankSection()
    surface: SurfaceSection = SurfaceSection()
    current: CurrentSection | None = None
    initial: InitialSection = InitialSection()
    open_loop: OpenLoopSection | None = None
    controller: ControllerSection | None = None
    commands: list[CommandEntry] = []
    guidance: GuidanceSection | None = None
    checks: ChecksSection = ChecksSection()
    reward: RewardSection = RewardSection()
    sensors: SensorsSection = SensorsSection()
    navigation: NavigationSection | None = None
    paper_checks: list[PaperCheck] = []
    faults: list[FaultEntry] = []
    run: RunSection
    # Set by the parser, not by the file: where it came from and the merged content.
    path: str = ""
    raw: dict[str, Any] = {}
    bases: list[str] = []
    # What it inherits but leaves out: its base's statements and commands past its own end.
    dropped: list[str] = []

    model_config = ConfigDict(extra="forbid", frozen=True, populate_by_name=True)
    _basin: Tank | None = PrivateAttr(default=None)

    def resolve(self, relative: str) -> Path:
        """A path of the scenario, relative to the scenario file."""
        p = Path(relative)
        return p if p.is_absolute() else (Path(self.path).parent / p)

    @property
    def basin(self) -> Tank:
        """The validated basin (or open water) of this scenario, built once at parse."""
        if self._basin is None:
            self._basin = make_tank(self.tank.model_dump(exclude_none=True), source=self.path)
        return self._basin


def _check_on_grid(t: float, dt: float, path: Path, key: str, grid: str) -> None:
    k = t / dt
    if abs(k - round(k)) > _TIME_SLACK_S / dt:
        raise InputError(path, key, f"{t} is not a whole multiple of {grid} = {dt}")


def _cross_checks(sc: Scenario, path: Path) -> None:
    """Checks that span sections, each naming its key."""
    tank = sc.basin
    if (sc.open_loop is None) == (sc.controller is None):
        raise InputError(path, "controller", "give exactly one driver: [open_loop] or [controller]")
    if sc.open_loop is not None:
        if sc.commands:
            raise InputError(path, "commands", "only a [controller] follows commands")
        if sc.sensors != SensorsSection():
            raise InputError(path, "sensors", "only a [controller] reads the instruments")
        if sc.guidance is not None:
            raise InputError(path, "guidance", "only a [controller] follows waypoints")
        for i, step in enumerate(sc.open_loop.steps):
            _check_on_grid(
                step.t_s, sc.run.control_dt_s, path, f"open_loop.steps[{i}].t_s", "run.control_dt_s"
            )
    else:
        _check_commands(sc, path, tank)
        c = sc.controller
        if c is not None:
            _check_controller_keys(c, path)
        if c is not None and c.estimator == "none":
            for key in ("estimator_grade", "kalman"):
                if getattr(c, key):
                    raise InputError(path, f"controller.{key}", 'needs estimator = "kalman"')
    if sc.guidance is not None:
        _check_guidance(sc, path, tank)
    if sc.navigation is not None:
        _check_navigation(sc, path, tank)
    _check_faults(sc, path)
    if sc.current is not None:
        _check_current(sc.current, path)
    if sc.checks.surface_from_s > sc.run.duration_s + _TIME_SLACK_S:
        raise InputError(path, "checks.surface_from_s", "is after the run ends")
    for i, chk in enumerate(sc.paper_checks):
        times = list(chk.window_s or ()) + ([chk.t_s] if chk.t_s is not None else [])
        if any(t > sc.run.duration_s + _TIME_SLACK_S for t in times):
            raise InputError(path, f"paper_checks[{i}]", "refers to a time after the run ends")


# The [controller] keys of each type (besides `type`); the others are errors. Every key
# not named here is the LQ's.
_PYTHON_KEYS = ("entry", "params")
_PID_KEYS = ("gains", "speed", "depth", "pitch", "heading")
# The speed loop's reference and the vehicle the controller is built for: the LQ's and the PID's.
_LQ_AND_PID_KEYS = ("speed_reference", "design_vehicle")


def _types_of(key: str) -> tuple[str, ...]:
    """The controller types that take the [controller] key `key`."""
    if key in _PYTHON_KEYS:
        return ("python",)
    if key in _PID_KEYS:
        return ("pid",)
    return ("lq", "pid") if key in _LQ_AND_PID_KEYS else ("lq",)


def _check_controller_keys(c: ControllerSection, path: Path) -> None:
    given = c.model_fields_set - {"type"}
    if c.type == "python":
        if c.entry is None:
            raise InputError(path, "controller.entry", 'missing: type = "python" needs it')
        where, sep, name = c.entry.rpartition(":")
        if not sep or not where or not name.isidentifier():
            raise InputError(
                path,
                "controller.entry",
                f"{c.entry!r} is not 'FILE.py:NAME' (a file relative to the scenario) or "
                "'package.module:NAME'",
            )
    for key in sorted(given):
        types = _types_of(key)
        if c.type not in types:
            names = " or ".join(f'"{t}"' for t in types)
            raise InputError(path, f"controller.{key}", f"applies to type = {names} only")


def _check_faults(sc: Scenario, path: Path) -> None:
    """Fault and detection times on the control grid and within the run; one fault per
    thruster. (Speeds against the vehicle's propeller range:
    `sim.run.parts.faults.fault_schedule_for`.)"""
    seen: dict[int, int] = {}
    for i, f in enumerate(sc.faults):
        key = f"faults[{i}]"
        if f.t_s > sc.run.duration_s + _TIME_SLACK_S:
            raise InputError(path, f"{key}.t_s", "is after the run ends")
        if f.t_s + f.detection_delay_s > sc.run.duration_s + _TIME_SLACK_S:
            raise InputError(
                path,
                f"{key}.detection_delay_s",
                f"the fault would be detected at {f.t_s + f.detection_delay_s:g} s, after "
                f"the run ends at {sc.run.duration_s:g} s",
            )
        _check_on_grid(f.t_s, sc.run.control_dt_s, path, f"{key}.t_s", "run.control_dt_s")
        _check_on_grid(
            f.t_s + f.detection_delay_s,
            sc.run.control_dt_s,
            path,
            f"{key}.detection_delay_s",
            "run.control_dt_s (detection at t_s + detection_delay_s)",
        )
        if f.thruster in seen:
            raise InputError(
                path,
                f"{key}.thruster",
                f"thruster {f.thruster} already has faults[{seen[f.thruster]}]",
            )
        seen[f.thruster] = i


def _check_depth(depth: float, tank: Any, path: Path, key: str) -> None:
    if tank.is_basin and depth >= tank.floor_z_m:
        raise InputError(
            path, key, f"{depth} m is at or below the basin floor (Z = {tank.floor_z_m:g} m)"
        )
    if depth <= tank.surface_z_m:
        raise InputError(
            path, key, f"{depth} m is above the water surface (Z = {tank.surface_z_m:g} m)"
        )


def _check_commands(sc: Scenario, path: Path, tank: Any) -> None:
    if not sc.commands:
        raise InputError(path, "commands", "missing: a [controller] needs [[commands]]")
    first = sc.commands[0]
    if first.t_s != 0.0:
        raise InputError(path, "commands[0].t_s", "the first command must start at 0")
    for key in ("speed_mps", "depth_m", "heading_deg"):
        if getattr(first, key) is None:
            raise InputError(
                path, f"commands[0].{key}", "missing: the first command sets all three"
            )
    for i, c in enumerate(sc.commands):
        if i and not c.t_s > sc.commands[i - 1].t_s:
            raise InputError(path, f"commands[{i}].t_s", "command times must increase")
        if c.t_s > sc.run.duration_s + _TIME_SLACK_S:
            raise InputError(path, f"commands[{i}].t_s", "is after the run ends")
        _check_on_grid(c.t_s, sc.run.control_dt_s, path, f"commands[{i}].t_s", "run.control_dt_s")
        if c.depth_m is not None:
            _check_depth(c.depth_m, tank, path, f"commands[{i}].depth_m")


def _check_guidance(sc: Scenario, path: Path, tank: Any) -> None:
    g = sc.guidance
    assert g is not None
    if g.from_s > sc.run.duration_s + _TIME_SLACK_S:
        raise InputError(path, "guidance.from_s", "is after the run ends")
    _check_on_grid(g.from_s, sc.run.control_dt_s, path, "guidance.from_s", "run.control_dt_s")
    for i, wp in enumerate(g.waypoints):
        key = f"guidance.waypoints[{i}]"
        if tank.is_basin:
            if not tank.north_min_m < wp.x_m < tank.north_max_m:
                raise InputError(
                    path,
                    f"{key}.x_m",
                    f"{wp.x_m} m is outside the basin (x in [{tank.north_min_m:g}, "
                    f"{tank.north_max_m:g}] m)",
                )
            if not tank.east_min_m < wp.y_m < tank.east_max_m:
                raise InputError(
                    path,
                    f"{key}.y_m",
                    f"{wp.y_m} m is outside the basin (y in [{tank.east_min_m:g}, "
                    f"{tank.east_max_m:g}] m)",
                )
        if wp.depth_m is not None:
            _check_depth(wp.depth_m, tank, path, f"{key}.depth_m")


def _check_navigation(sc: Scenario, path: Path, tank: Any) -> None:
    """[navigation]: a vehicle with a controller, something to navigate with, the tables its
    fixes need, and every beacon or transceiver inside the basin."""
    nav = sc.navigation
    assert nav is not None
    if sc.controller is None:
        raise InputError(path, "navigation", "only a [controller] steers on an estimate")
    given = nav.model_fields_set - {"type"}
    if nav.type == "ideal":
        for key in sorted(given):
            raise InputError(path, f"navigation.{key}", 'applies to type = "ekf" only')
        return
    if nav.fixes == "none" and not nav.dead_reckoning:
        raise InputError(
            path,
            "navigation.fixes",
            "no instrument to navigate with: dead_reckoning = false and no acoustic fixes "
            '(fixes = "lbl" or "usbl")',
        )
    if nav.fixes == "lbl" and nav.lbl is None:
        raise InputError(path, "navigation.lbl", 'missing: fixes = "lbl" needs its beacons')
    if nav.fixes == "usbl" and nav.usbl is None:
        raise InputError(path, "navigation.usbl", 'missing: fixes = "usbl" needs its transceiver')
    places = (
        [(f"navigation.lbl.beacons[{i}]", b) for i, b in enumerate(nav.lbl.beacons)]
        if (nav.lbl is not None)
        else []
    )
    if nav.usbl is not None:
        places.append(("navigation.usbl", nav.usbl))
    if tank.is_basin:
        bounds = (
            ("x_m", tank.north_min_m, tank.north_max_m),
            ("y_m", tank.east_min_m, tank.east_max_m),
            ("z_m", tank.surface_z_m, tank.floor_z_m),
        )
        for key, where in places:
            for name, lo, hi in bounds:
                value = getattr(where, name)
                if not lo <= value <= hi:
                    raise InputError(
                        path,
                        f"{key}.{name}",
                        f"{value} m is outside the basin ({name[0]} in [{lo:g}, {hi:g}] m)",
                    )


def _check_current(c: CurrentSection, path: Path) -> None:
    polar = {k: getattr(c, k) for k in ("speed_mps", "direction_deg")}
    parts = {k: getattr(c, k) for k in ("north_mps", "east_mps")}
    given_polar = [k for k, v in polar.items() if v is not None]
    given_parts = [k for k, v in parts.items() if v is not None]
    if given_polar and given_parts:
        raise InputError(
            path,
            f"current.{given_parts[0]}",
            "give either speed_mps and direction_deg or the components north_mps and "
            "east_mps, not both",
        )
    if not given_polar and not given_parts:
        raise InputError(
            path, "current", "give speed_mps and direction_deg, or north_mps and east_mps"
        )
    for key, value in polar.items():
        if given_polar and value is None:
            raise InputError(
                path, f"current.{key}", "missing: speed_mps and direction_deg go together"
            )
    p = c.profile
    needs = {"uniform": (), "linear": ("shear_per_m", "z_ref_m"), "table": ("depths_m", "factors")}
    for key in ("shear_per_m", "z_ref_m", "depths_m", "factors"):
        value = getattr(p, key)
        if key in needs[p.kind] and value is None:
            raise InputError(path, f"current.profile.{key}", f"missing: kind '{p.kind}' needs it")
        if key not in needs[p.kind] and value is not None:
            raise InputError(path, f"current.profile.{key}", f"not a key of kind '{p.kind}'")
    if p.kind == "table":
        assert p.depths_m is not None and p.factors is not None
        if len(p.depths_m) < 2:
            raise InputError(path, "current.profile.depths_m", "a table needs at least 2 depths")
        if len(p.factors) != len(p.depths_m):
            raise InputError(
                path,
                "current.profile.factors",
                f"needs one factor per depth ({len(p.depths_m)}), got {len(p.factors)}",
            )
        for i in range(1, len(p.depths_m)):
            if not p.depths_m[i] > p.depths_m[i - 1]:
                raise InputError(
                    path,
                    f"current.profile.depths_m[{i}]",
                    f"depths must increase ({p.depths_m[i]} after {p.depths_m[i - 1]})",
                )
    v = c.variation
    if v is not None:
        for std, tau in (
            ("speed_std_mps", "speed_tau_s"),
            ("direction_std_deg", "direction_tau_s"),
        ):
            if getattr(v, std) > 0.0 and getattr(v, tau) is None:
                raise InputError(
                    path, f"current.variation.{tau}", f"missing: {std} > 0 needs its time constant"
                )


def deep_merge(base: dict[str, Any], over: dict[str, Any]) -> dict[str, Any]:
    """Tables merge key by key; any other value replaces the base's (the rule of `extends`)."""
    out = dict(base)
    for key, value in over.items():
        if isinstance(value, dict) and isinstance(out.get(key), dict):
            out[key] = deep_merge(out[key], value)
        else:
            out[key] = value
    return out


def _absolute_paths(data: dict[str, Any], folder: Path) -> dict[str, Any]:
    """`data` with its relative path values made absolute against `folder`."""
    out = dict(data)
    for section, key in _PATH_KEYS:
        table = out.get(section)
        if isinstance(table, dict) and isinstance(table.get(key), str):
            p = Path(table[key])
            if not p.is_absolute():
                out[section] = {**table, key: str(folder / p)}
    # A Python controller's "FILE.py:NAME": the file part is a path too.
    table = out.get("controller")
    if isinstance(table, dict) and isinstance(table.get("entry"), str):
        where, sep, name = table["entry"].rpartition(":")
        if sep and where.endswith(".py") and not Path(where).is_absolute():
            out["controller"] = {**table, "entry": f"{folder / where}:{name}"}
    return out


def standalone_content(scenario: Scenario) -> dict[str, Any]:
    """The scenario's merged content, its relative paths made absolute, without `extends`: a
    table that parses, from any path, to the same scenario. It is what a variant that
    `extends` the scenario's file merges its own tables into."""
    data = _absolute_paths(scenario.raw, Path(scenario.path).parent)
    data.pop("extends", None)
    return data


def with_overrides(scenario: Scenario, overrides: Mapping[str, Any]) -> Scenario:
    """The scenario with `overrides` merged into its tables as a scenario that `extends` it
    would merge them (tables key by key; any other value replaced), validated again."""
    content = deep_merge(standalone_content(scenario), dict(overrides))
    # As a variant file: what it inherits past a shortened run's end is left out.
    content, dropped = _drop_inherited_after_end(dict(overrides), content, scenario.path)
    path = Path(scenario.path)
    try:
        check_depth(content, path)
        return _parse(content, path, (path.resolve(),), (*scenario.dropped, *dropped))
    except RecursionError:
        raise InputError(path, None, "nested too deeply") from None


def _with_base(
    data: dict[str, Any], path: Path, chain: tuple[Path, ...]
) -> tuple[dict[str, Any], list[str]]:
    """Resolve `extends`: the base scenario's content merged under `data`."""
    ext = data.get("extends")
    if ext is None:
        return data, []
    if not isinstance(ext, str) or not ext.endswith(".toml"):
        raise InputError(path, "extends", "must be the path of a .toml scenario file")
    if "name" not in data:
        raise InputError(path, "name", "missing: a scenario that extends another needs a name")
    base_path = Path(ext) if Path(ext).is_absolute() else path.parent / ext
    try:
        resolved = base_path.resolve()
        is_file = base_path.is_file()
    except (OSError, RuntimeError, ValueError):
        raise InputError(path, "extends", f"cannot read {ext!r}") from None
    if resolved in chain:
        raise InputError(path, "extends", f"{ext!r} extends itself (a cycle)")
    # `chain` holds this file and those that extend it: this `extends` is level len(chain).
    if len(chain) > _MAX_EXTENDS_DEPTH:
        raise _TooDeep(
            f"more than {_MAX_EXTENDS_DEPTH} levels of extends (level {len(chain)}: "
            f"{shown_path(path)} extends {ext!r})"
        )
    if not is_file:
        raise InputError(path, "extends", f"scenario file {ext!r} not found")
    try:
        base = _parse(read_toml(base_path, what="scenario file"), base_path, (*chain, resolved))
    except _TooDeep as exc:
        if len(chain) > 1:
            raise
        raise InputError(path, "extends", str(exc)) from None
    base_raw = _absolute_paths(base.raw, base_path.parent)
    base_raw.pop("extends", None)
    over = {k: v for k, v in data.items() if k != "extends"}
    return {**deep_merge(base_raw, over), "extends": ext}, [str(base_path), *base.bases]


def _parse(
    data: Any, path: Path, chain: tuple[Path, ...], dropped: tuple[str, ...] = ()
) -> Scenario:
    if not isinstance(data, dict):
        raise InputError(path, None, "a scenario must be a TOML table")
    for reserved in ("path", "raw", "bases", "dropped"):
        if reserved in data:
            raise InputError(path, reserved, "unknown key")
    if not all(isinstance(k, str) for k in data):
        raise InputError(path, None, "keys must be strings")
    merged, bases = _with_base(data, path, chain)
    left_out = list(dropped)
    if bases:
        merged, more = _drop_inherited_after_end(data, merged, bases[0])
        left_out += more
    try:
        sc = Scenario.model_validate(
            {**merged, "path": str(path), "raw": merged, "bases": bases, "dropped": left_out}
        )
    except ValidationError as exc:
        raise input_error_from(exc, path) from None
    _cross_checks(sc, path)
    return sc


def _drop_inherited_after_end(
    data: dict[str, Any], merged: dict[str, Any], base: str
) -> tuple[dict[str, Any], list[str]]:
    """A variant that shortens its base's run keeps what still fits: the `[[paper_checks]]`
    and `[[commands]]` it inherits (its own file does not give them) that lie after its end,
    and an inherited surface margin that would apply only after it, are left out, each named
    in the list returned. What the variant's own file gives after its end stays an error
    (`_cross_checks`)."""
    run = merged.get("run")
    duration = run.get("duration_s") if isinstance(run, dict) else None
    if not isinstance(duration, int | float) or isinstance(duration, bool):
        return merged, []
    end = float(duration) + _TIME_SLACK_S
    where = Path(base).name
    out, dropped = dict(merged), []
    checks = merged.get("paper_checks")
    if "paper_checks" not in data and isinstance(checks, list):
        keep = []
        for chk in checks:
            times = []
            if isinstance(chk, dict):
                times = [t for t in (*(chk.get("window_s") or ()), chk.get("t_s")) if t is not None]
            if any(isinstance(t, int | float) and t > end for t in times):
                dropped.append(
                    f"paper check {chk.get('id')!r} (from {where}): it looks past the run's "
                    f"end at {duration:g} s"
                )
            else:
                keep.append(chk)
        out["paper_checks"] = keep
    commands = merged.get("commands")
    if "commands" not in data and isinstance(commands, list):
        keep = []
        for i, cmd in enumerate(commands):
            t = cmd.get("t_s") if isinstance(cmd, dict) else None
            if i and isinstance(t, int | float) and t > end:
                dropped.append(f"commands[{i}] (from {where}) at t = {t:g} s: after the run's end")
            else:
                keep.append(cmd)
        out["commands"] = keep
    checks = merged.get("checks")
    own = data.get("checks") if isinstance(data.get("checks"), dict) else {}
    start = checks.get("surface_from_s") if isinstance(checks, dict) else None
    if isinstance(start, int | float) and start > end and "surface_from_s" not in own:
        out["checks"] = {
            k: v for k, v in checks.items() if k not in ("surface_m", "surface_from_s")
        }
        dropped.append(
            f"checks.surface_m (from {where}): it applies from {start:g} s, after the run's end"
        )
    return out, dropped


def parse_scenario(data: dict[str, Any], path: str | Path) -> Scenario:
    """Validate an already-parsed scenario table; errors name `path` and the key.

    Any input gives either a `Scenario` or an `InputError`, never another exception."""
    path = Path(path)
    try:
        check_depth(data, path)
        return _parse(data, path, (path.resolve(),))
    except InputError:
        raise
    except RecursionError:
        raise InputError(path, None, "nested too deeply") from None


def load_scenario(path: str | Path) -> Scenario:
    """Read and validate a scenario file."""
    return parse_scenario(read_toml(path, what="scenario file"), path)
