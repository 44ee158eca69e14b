"""The sweep file (`schema = "auvsim.sweep/1"`, docs/sweeps.md) as validated, typed objects.

A sweep names a base scenario and its axes: coefficient perturbations by name, one spread for
every PMM coefficient, initial-state perturbations, Q and R weights, surface switches, the
instruments' values, the navigation's keys and the current's speed and direction; and how to
sample them. Each axis is a
distribution (uniform, normal truncated at `truncate_sd` standard deviations, log-uniform, or a
list of values) and a mode that says how a draw d
becomes the run's value from the base's nominal value v: `relative` v (1 + d), `absolute`
v + d, `scale` v d, `set` d. Unknown keys, wrong types and incomplete axes are `InputError`s
naming the file and the key; the checks that need the base scenario (coefficient names, a
spread that makes a mass non-positive) are in `sim.study.sweep.plan`.
"""

from __future__ import annotations

from pathlib import Path
from typing import Annotated, Any, Literal

from pydantic import (
    BaseModel,
    ConfigDict,
    Field,
    StrictBool,
    StrictInt,
    StrictStr,
    ValidationError,
    field_validator,
    model_validator,
)

from sim.errors import InputError
from sim.tomlfile import input_error_from, read_toml

Finite = Annotated[float, Field(allow_inf_nan=False, strict=True)]
PositiveF = Annotated[float, Field(gt=0.0, allow_inf_nan=False, strict=True)]
Count = Annotated[int, Field(ge=1, strict=True)]
# The largest number of runs one sweep file may ask for.
MAX_RUNS = 1_000_000


class _Table(BaseModel):
    model_config = ConfigDict(extra="forbid", frozen=True, allow_inf_nan=False)


class Axis(_Table):
    """One input's distribution, and how a draw becomes the run's value."""

    dist: Literal["uniform", "normal", "loguniform", "choice"] | None = None
    mode: Literal["relative", "absolute", "scale", "set"] | None = None
    low: Finite | None = None
    high: Finite | None = None
    spread: PositiveF | None = None  # uniform: [-spread, spread]
    mean: Finite = 0.0
    sd: PositiveF | None = None
    truncate_sd: PositiveF = 3.0  # normal draws lie within mean +- truncate_sd * sd
    values: list[StrictBool | StrictInt | Finite | StrictStr] | None = None
    levels: Count | None = None  # grid: points on this axis (default: [sampling] levels)

    @model_validator(mode="after")
    def _complete(self) -> Axis:
        kind = self.kind
        given = {k for k in ("low", "high", "spread", "sd") if getattr(self, k) is not None}
        if kind == "choice":
            if self.values is None:
                raise ValueError("dist 'choice' needs 'values'")
            if not self.values:
                raise ValueError("empty axis: 'values' is []")
            types = {"number" if type(v) in (int, float) else type(v) for v in self.values}
            if len(types) > 1:
                raise ValueError("'values' must be all booleans, all numbers or all strings")
            if given or self.levels is not None:
                raise ValueError("a list of values takes no low, high, spread, sd or levels")
            if self.mode not in (None, "set"):
                raise ValueError("a list of values is used as given: mode must be 'set'")
            return self
        if self.values is not None:
            raise ValueError(f"dist '{kind}' takes no 'values'")
        if self.mode is None:
            raise ValueError("missing key 'mode' (relative, absolute, scale or set)")
        allowed = {
            "uniform": {"low", "high", "spread"},
            "normal": {"sd"},
            "loguniform": {"low", "high"},
        }[kind]
        if given - allowed:
            raise ValueError(f"dist '{kind}' takes no '{sorted(given - allowed)[0]}'")
        if kind == "normal" and self.sd is None:
            raise ValueError("dist 'normal' needs 'sd'")
        if kind in ("uniform", "loguniform") and self.spread is None:
            if self.low is None or self.high is None:
                raise ValueError(
                    f"dist '{kind}' needs 'low' and 'high'"
                    + (" (or 'spread')" if kind == "uniform" else "")
                )
            if not self.low < self.high:
                raise ValueError(f"empty axis: low ({self.low}) must be below high ({self.high})")
        if kind == "uniform" and self.spread is not None and given & {"low", "high"}:
            raise ValueError("give 'spread' or 'low' and 'high', not both")
        if kind == "loguniform" and self.low is not None and self.low <= 0.0:
            raise ValueError(f"dist 'loguniform' needs low > 0, got {self.low}")
        return self

    @property
    def kind(self) -> str:
        if self.dist is not None:
            return self.dist
        return "choice" if self.values is not None else "missing"

    @model_validator(mode="before")
    @classmethod
    def _dist_given(cls, data: Any) -> Any:
        if isinstance(data, dict) and "dist" not in data and "values" not in data:
            raise ValueError("missing key 'dist' (uniform, normal, loguniform or choice)")
        return data


class Sampling(_Table):
    method: Literal["grid", "random", "lhs", "sobol"]
    n: Annotated[int, Field(ge=1, le=MAX_RUNS, strict=True)] | None = None
    seed: Annotated[int, Field(ge=0, strict=True)] = 0
    levels: Count = 3
    # "per_run": every run's [run] seed (its sensor noise) drawn from (seed, run index).
    run_seed: Literal["base", "per_run"] = "base"

    @model_validator(mode="after")
    def _size(self) -> Sampling:
        if self.method == "grid":
            if self.n is not None:
                raise ValueError("a grid's size is the product of its axes' levels: remove 'n'")
        elif self.n is None:
            raise ValueError(f"method '{self.method}' needs 'n', the number of runs")
        elif self.method == "sobol" and self.n & (self.n - 1):
            lo = 1 << (self.n.bit_length() - 1)
            raise ValueError(
                f"Sobol points are balanced in powers of two: n = {lo} or {2 * lo}, not {self.n}"
            )
        return self


class InitialAxes(_Table):
    """Perturbations of `[initial]`: the start's keys (angles in degrees)."""

    x_m: Axis | None = None
    y_m: Axis | None = None
    z_m: Axis | None = None
    phi_deg: Axis | None = None
    theta_deg: Axis | None = None
    psi_deg: Axis | None = None
    u_mps: Axis | None = None
    v_mps: Axis | None = None
    w_mps: Axis | None = None
    p_radps: Axis | None = None
    q_radps: Axis | None = None
    r_radps: Axis | None = None


class QAxes(_Table):
    u: Axis | None = None
    q: Axis | None = None
    r: Axis | None = None
    Z: Axis | None = None
    theta: Axis | None = None
    psi: Axis | None = None
    int_u: Axis | None = None
    int_Z: Axis | None = None
    int_psi: Axis | None = None


class RAxes(_Table):
    uT: Axis | None = None


class ControllerAxes(_Table):
    Q: QAxes = QAxes()
    R: RAxes = RAxes()


class SurfaceAxes(_Table):
    """Surface-effect switches (each a list of booleans)."""

    emergence: Axis | None = None
    ventilation: Axis | None = None
    buoyancy: Axis | None = None
    damping: Axis | None = None

    @model_validator(mode="after")
    def _switches(self) -> SurfaceAxes:
        for name in ("emergence", "ventilation", "buoyancy", "damping"):
            axis = getattr(self, name)
            if axis is not None and (
                axis.kind != "choice" or not all(isinstance(v, bool) for v in axis.values or ())
            ):
                raise ValueError(f"'{name}' is a switch: give values = [false, true]")
        return self


class VehicleAxes(_Table):
    """The coefficient source of a `fossen` vehicle (`[vehicle] spread`, docs/vehicles.md):
    `values = ["vonbenzon2022", "wu2018"]`, names of its file's [spread] sources."""

    spread: Axis | None = None

    @field_validator("spread")
    @classmethod
    def _sources(cls, axis: Axis | None) -> Axis | None:
        if axis is not None and (
            axis.kind != "choice" or not all(isinstance(v, str) for v in axis.values or ())
        ):
            raise ValueError('spread is a choice: give values = ["source", ...] (names)')
        return axis


class NavigationAxes(_Table):
    """Inputs of `[navigation]` (docs/navigation.md): which fixes (`values = ["lbl",
    "none"]`), dead reckoning on or off, and the filter's numbers."""

    fixes: Axis | None = None
    dead_reckoning: Axis | None = None
    initial_sd_m: Axis | None = None
    gate_probability: Axis | None = None
    dropout_accel_sd_mps2: Axis | None = None

    @field_validator("fixes")
    @classmethod
    def _fixes(cls, axis: Axis | None) -> Axis | None:
        if axis is not None and (
            axis.kind != "choice"
            or not all(v in ("none", "lbl", "usbl") for v in axis.values or ())
        ):
            raise ValueError('fixes is a choice: give values from "none", "lbl", "usbl"')
        return axis

    @field_validator("dead_reckoning")
    @classmethod
    def _switch(cls, axis: Axis | None) -> Axis | None:
        if axis is not None and (
            axis.kind != "choice" or not all(isinstance(v, bool) for v in axis.values or ())
        ):
            raise ValueError("dead_reckoning is a switch: give values = [true, false]")
        return axis


class CurrentAxes(_Table):
    """Inputs of `[current]` (docs/scenarios.md): its horizontal speed (m/s) and direction
    (deg, where the water goes to), on a base whose current is given by them."""

    speed_mps: Axis | None = None
    direction_deg: Axis | None = None


class SweepSpec(_Table):
    """A validated sweep file; `path` is where it came from."""

    schema_: Literal["auvsim.sweep/1"] = Field(alias="schema")
    name: str = Field(min_length=1, max_length=120, pattern=r"^[A-Za-z0-9_.-]+$")
    description: str = ""
    base: str = Field(pattern=r"\.toml$")
    # "nominal": each run's controller is designed for the base's coefficients (what a real
    # vehicle's controller knows); "perturbed": for the run's own.
    controller_model: Literal["nominal", "perturbed"] = "nominal"
    sampling: Sampling
    # One spread for every PMM coefficient: the [added_mass] and [damping] sections.
    pmm: Axis | None = None
    # {section: {key: axis}}: coefficients of the vehicle file by name (damping.Z_w).
    coefficients: dict[str, dict[str, Axis]] = {}
    initial: InitialAxes = InitialAxes()
    controller: ControllerAxes = ControllerAxes()
    surface: SurfaceAxes = SurfaceAxes()
    # {instrument: {key: axis}}: values of the base's instruments ([sensors.dvl] scale_error).
    sensors: dict[str, dict[str, Axis]] = {}
    navigation: NavigationAxes = NavigationAxes()
    vehicle: VehicleAxes = VehicleAxes()
    current: CurrentAxes = CurrentAxes()
    path: str = ""

    model_config = ConfigDict(extra="forbid", frozen=True, populate_by_name=True)

    @field_validator("pmm")
    @classmethod
    def _pmm(cls, pmm: Axis | None) -> Axis | None:
        if pmm is not None and pmm.kind == "choice":
            raise ValueError("one spread for many coefficients: give dist and mode, not values")
        return pmm

    def resolve(self, relative: str) -> Path:
        p = Path(relative)
        return p if p.is_absolute() else Path(self.path).parent / p


def parse_sweep(data: Any, path: str | Path) -> SweepSpec:
    """Validate a sweep table; errors are `InputError`s naming `path` and the key."""
    path = Path(path)
    if not isinstance(data, dict):
        raise InputError(path, None, "a sweep must be a TOML table")
    if "path" in data:
        raise InputError(path, "path", "unknown key")
    data = {"name": path.stem, **data, "path": str(path)}
    try:
        return SweepSpec.model_validate(data)
    except ValidationError as exc:
        raise input_error_from(exc, path) from None


def load_sweep(path: str | Path) -> SweepSpec:
    """Read and validate a sweep file."""
    return parse_sweep(read_toml(path, what="sweep file"), path)
