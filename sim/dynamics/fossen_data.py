"""Loading a `fossen`-family vehicle folder (models/<name>/vehicle.toml and its MJCF) into a
`FossenVehicle`: the `FossenModel` of sim/dynamics/fossen.py, the thrusters (names, MJCF sites,
thrust curves, command limits, time constants) and the provenance of every value.

Every number of the file is a table `{ value, unit, source }` (docs/vehicles.md walks through
the sections). The hydrodynamic derivatives are named as SNAME names them: `<F>_<v>dot` (added
mass), `<F>_<v>` (linear damping), `<F>_<v>a<v>` (quadratic damping, `a<v>` read |v|), with F
in X Y Z K M N and v in u v w p q r; M_A[i, j] = -<F_i>_<v_j>dot and likewise for the damping,
an entry not given being 0, so a source's full 6 x 6 matrices are written entry by entry.

`load_fossen_vehicle` refuses, each as an `InputError(path, key, message)` naming the key:
unknown and missing keys, a value that is not a finite number, a rigid body no body has,
M = M_RB + M_A not symmetric positive definite, an axis that is not a unit vector, a thrust
table that is no curve, a thruster site the MJCF lacks (or places elsewhere), and an inertia
that the TOML and the MJCF disagree on. The MJCF is read with `xml.etree` (this layer has no
MuJoCo); sim/world/vehicle_model.py compiles it.

`[spread.NAME]` tables keep the values other sources give where they disagree with the chosen
ones; `load_fossen_vehicle(path, spread=NAME)` puts a source's values in their place.
"""

from __future__ import annotations

import math
import re
import xml.etree.ElementTree as ET
from dataclasses import dataclass, field, replace
from pathlib import Path
from typing import Any

import numpy as np
from pydantic import BaseModel, ConfigDict, ValidationError, model_validator

from sim.dynamics.fossen import FossenModel, mass_matrix, rigid_body_mass_matrix
from sim.dynamics.fossen_actuators import Fin, Propeller
from sim.dynamics.fossen_sections import (
    SECTIONS as SLENDER_SECTIONS,
)
from sim.dynamics.fossen_sections import (
    read_fins,
    read_formulation,
    read_hull,
    read_propellers,
)
from sim.dynamics.thruster_curve import ThrustCurve
from sim.errors import InputError, one_line
from sim.tomlfile import (
    NonNegativeNumber,
    Number,
    PositiveNumber,
    input_error_from,
    read_toml,
    unwrap_section,
)

SCHEMA = "auvsim.vehicle.fossen/1"
FAMILY = "fossen"
VEHICLE_FILE = "vehicle.toml"

# An axis is a unit vector within this: written to 16 digits (or as 1/sqrt(2) to 7) its norm
# is 1 to well inside 1e-6, while a typo or an unnormalised direction misses it by far more.
AXIS_TOLERANCE = 1e-6
# M_A[i, j] and M_A[j, i] agree within this fraction of M_A's largest entry: sources print
# both from one computation, so any larger difference is a wrong entry, not rounding.
SYMMETRY_TOLERANCE = 1e-9
# The MJCF repeats vehicle.toml's decimal numbers (mass, centre of gravity, inertia, sites):
# they agree to float parsing, so a relative difference beyond this is an edit in one file.
MJCF_MATCH_RTOL = 1e-9
MJCF_MATCH_ATOL = 1e-12  # for entries that are 0 in one file

# MuJoCo's body frame is FLU, the FRD body frame turned by 180 deg about x (docs/frames.md;
# sim.world.frames.FLIP, which this layer cannot import): a vector maps as a_mj = FLIP a.
FLIP = np.array([1.0, -1.0, -1.0])

FORCES = "XYZKMN"  # the rows of M_A and D: surge force ... yaw moment
VELOCITIES = "uvwpqr"  # the columns
DERIVATIVE_SECTIONS = {
    "added_mass": re.compile(r"^([XYZKMN])_([uvwpqr])dot$"),
    "linear_damping": re.compile(r"^([XYZKMN])_([uvwpqr])$"),
    "quadratic_damping": re.compile(r"^([XYZKMN])_([uvwpqr])a([uvwpqr])$"),
}
_PLAIN_KEYS = ("schema", "name", "family", "mjcf")
_SECTIONS = (
    "constants",
    "rigid_body",
    *DERIVATIVE_SECTIONS,
)
# A vehicle has thrusters, or fins and propellers (sim/dynamics/fossen_sections.py), or both.
_THRUSTER_SECTIONS = ("thruster_models", "thrusters")
_OPTIONAL_SECTIONS = ("spread", *_THRUSTER_SECTIONS, *SLENDER_SECTIONS)
# The sections a [spread] source may replace values of (not the thrusters: their geometry is
# one layout, and docs/vehicles.md lists the others').
SPREADABLE = ("constants", "rigid_body", *DERIVATIVE_SECTIONS)


class _Section(BaseModel):
    model_config = ConfigDict(extra="forbid", frozen=True, allow_inf_nan=False)


class Constants(_Section):
    rho: PositiveNumber
    g: PositiveNumber


class RigidBody(_Section):
    """Mass, displaced volume, inertia about the centre of gravity (body axes) and the centres
    of gravity and buoyancy (body FRD, m)."""

    m: PositiveNumber
    volume: PositiveNumber
    I_x: PositiveNumber
    I_y: PositiveNumber
    I_z: PositiveNumber
    I_xy: Number
    I_xz: Number
    I_yz: Number
    x_G: Number
    y_G: Number
    z_G: Number
    x_B: Number
    y_B: Number
    z_B: Number

    def inertia_tensor(self) -> np.ndarray:
        """I_G (kg m^2), the products of inertia with Fossen's signs (I_xy = int xy dm)."""
        return np.array(
            [
                [self.I_x, -self.I_xy, -self.I_xz],
                [-self.I_xy, self.I_y, -self.I_yz],
                [-self.I_xz, -self.I_yz, self.I_z],
            ]
        )

    @property
    def r_G(self) -> np.ndarray:
        return np.array([self.x_G, self.y_G, self.z_G])

    @property
    def r_B(self) -> np.ndarray:
        return np.array([self.x_B, self.y_B, self.z_B])

    @model_validator(mode="after")
    def _physical(self) -> RigidBody:
        a, b, c = np.linalg.eigvalsh(self.inertia_tensor())
        if a <= 0.0:
            raise ValueError("the inertia tensor (I_x ... I_yz) is not positive definite")
        if a + b < c * (1.0 - 1e-12):
            raise ValueError(
                f"the principal moments of inertia ({a:.6g}, {b:.6g}, {c:.6g} kg m^2) break "
                f"the triangle inequality A + B >= C, which every rigid body satisfies"
            )
        return self


class ThrusterModel(_Section):
    """A thruster type: its thrust table in the source's units and how commands map onto it."""

    pwm_us: list[Number]
    thrust_kgf: list[Number]
    pwm_neutral_us: Number
    pwm_per_unit_command_us: PositiveNumber
    kgf: PositiveNumber
    dead_band_us: tuple[Number, Number]
    command_min: Number
    command_max: Number
    time_constant: NonNegativeNumber
    lag_numerator: list[Number] | None = None
    lag_denominator: list[Number] | None = None


class ThrusterEntry(_Section):
    name: str
    site: str
    model: str
    position: tuple[Number, Number, Number]
    axis: tuple[Number, Number, Number]


@dataclass(frozen=True)
class FossenThruster:
    """One thruster: its name, its MJCF site, where it is and along which unit axis it pushes
    (body FRD), its thrust curve (with the lag's time constant) and its command limits."""

    name: str
    site: str
    position_m: np.ndarray
    axis: np.ndarray
    curve: ThrustCurve
    command_limits: tuple[float, float]

    @property
    def time_constant_s(self) -> float:
        return self.curve.time_constant_s

    @property
    def thrust_limits_N(self) -> tuple[float, float]:
        """The thrust at the lowest and at the highest command (N)."""
        lo, hi = self.curve.thrust(np.array(self.command_limits))
        return float(lo), float(hi)


@dataclass(frozen=True)
class FossenVehicle:
    """A loaded `fossen`-family vehicle: its model, thrusters, files and provenance
    (`"section.key"` -> source; `"thrusters[i].axis"` for a thruster's). `spread` holds each
    [spread] source's values by `"section.key"`; `spread_used` the one applied, if any."""

    name: str
    path: Path
    mjcf_path: Path
    model: FossenModel
    thrusters: tuple[FossenThruster, ...]
    provenance: dict[str, str]
    spread: dict[str, dict[str, float]] = field(default_factory=dict)
    spread_used: str | None = None

    @property
    def thrust_range_N(self) -> tuple[float, float]:
        """The widest range of thrusts any of its thrusters takes (N): what a command of the
        vehicle may be (each thruster still saturates at its own curve's). For a vehicle with
        fins or propellers, the widest of its actuators' ranges, each in its unit."""
        limits = self.actuator_limits
        return float(limits[:, 0].min()), float(limits[:, 1].max())

    @property
    def thruster_names(self) -> tuple[str, ...]:
        return tuple(t.name for t in self.thrusters)

    @property
    def fins(self) -> tuple[Fin, ...]:
        return self.model.fins

    @property
    def propellers(self) -> tuple[Propeller, ...]:
        return self.model.propellers

    @property
    def told_thrust(self) -> bool:
        """Whether every actuator is a thruster told a thrust (N)."""
        return self.model.told_thrust

    @property
    def actuator_names(self) -> tuple[str, ...]:
        """Every actuator in the model's order: the thrusters, the fins, the propellers."""
        return (*self.thruster_names, *(a.name for a in (*self.fins, *self.propellers)))

    @property
    def actuator_columns(self) -> tuple[str, ...]:
        """What its actuators do, one trajectory column each: T1..TK (N) for thrusters told a
        thrust, else each actuator by name: T_<thruster> (N), delta_<fin> (rad),
        n_<propeller> (rev/s)."""
        if self.told_thrust:
            return tuple(f"T{k + 1}" for k in range(len(self.thrusters)))
        return (
            *(f"T_{t.name}" for t in self.thrusters),
            *(f"delta_{f.name}" for f in self.fins),
            *(f"n_{p.name}" for p in self.propellers),
        )

    @property
    def actuator_sites(self) -> tuple[str, ...]:
        return tuple(a.site for a in (*self.thrusters, *self.fins, *self.propellers))

    @property
    def actuator_units(self) -> tuple[str, ...]:
        """Each actuator's unit: N (a thrust), rad (a fin's deflection), rev/s (a propeller)."""
        return (*("N" for _ in self.thrusters), *(a.unit for a in (*self.fins, *self.propellers)))

    @property
    def actuator_limits(self) -> np.ndarray:
        """(K, 2) each actuator's range in its unit: a thruster's thrusts, a fin's angle
        limit, a propeller's speeds."""
        rows = [t.thrust_limits_N for t in self.thrusters]
        rows += [a.limits for a in (*self.fins, *self.propellers)]
        return np.array(rows, dtype=float).reshape(-1, 2)

    @property
    def actuator_time_constants(self) -> np.ndarray:
        """(K,) each actuator's lag (s): a thruster's, a fin's or a propeller's servo."""
        return np.array(
            [a.time_constant_s for a in (*self.thrusters, *self.fins, *self.propellers)]
        )

    @property
    def M_RB(self) -> np.ndarray:
        """M_RB (6 x 6) about the body origin (sim.dynamics.fossen.rigid_body_mass_matrix)."""
        return rigid_body_mass_matrix(self.model)

    @property
    def M(self) -> np.ndarray:
        """M = M_RB + M_A (6 x 6) about the body origin."""
        return mass_matrix(self.model)


def vehicle_file(path: str | Path) -> Path:
    """The vehicle.toml of a vehicle folder, or `path` itself if it names a file."""
    path = Path(path)
    return path / VEHICLE_FILE if path.is_dir() else path


def load_fossen_vehicle(
    path: str | Path, *, spread: str | None = None, sections: tuple[str, ...] | None = None
) -> FossenVehicle:
    """Load a `fossen`-family vehicle from its folder (or its vehicle.toml) and its MJCF,
    checked as the module docstring says; `spread` names a [spread] source whose values
    replace the chosen ones, all of them or those of the `sections` only (e.g. the damping:
    ("linear_damping", "quadratic_damping"); each one of `SPREADABLE`)."""
    path = vehicle_file(path)
    raw = read_toml(path, what="vehicle file")
    for key in raw:
        if key not in (*_PLAIN_KEYS, *_SECTIONS, *_OPTIONAL_SECTIONS):
            raise InputError(path, key, "unknown key")
    for key in (*_PLAIN_KEYS, *_SECTIONS):
        if key not in raw:
            raise InputError(path, key, "missing key")
    _check_plain(raw, path)

    provenance: dict[str, str] = {}
    values = {
        name: unwrap_section(raw[name], path, name, provenance)
        for name in ("constants", "rigid_body", *DERIVATIVE_SECTIONS)
    }
    spreads, spread_sources = _read_spread(raw.get("spread", {}), path, values, raw)
    # The MJCF is the file's own vehicle: it is checked against the chosen values, and a
    # spread's mass and inertia reach MuJoCo as the coefficients do (written into the spec).
    body_in_file = _validated(RigidBody, values["rigid_body"], path, "rigid_body")
    if spread is not None:
        if spread not in spreads:
            known = ", ".join(sorted(spreads)) or "none"
            raise InputError(path, f"spread.{spread}", f"no such source (the file has: {known})")
        for full, value in spreads[spread].items():
            section, key = full.split(".", 1)
            if sections is not None and section not in sections:
                continue  # a source's values of these sections only (its damping alone)
            values[section] = {**values[section], key: value}
            provenance[full] = f"spread.{spread}: {spread_sources[spread][full]}"

    constants = _validated(Constants, values["constants"], path, "constants")
    body = _validated(RigidBody, values["rigid_body"], path, "rigid_body")
    M_A = _derivative_matrix(values["added_mass"], path, "added_mass")
    D_linear = _derivative_matrix(values["linear_damping"], path, "linear_damping")
    D_quadratic = _derivative_matrix(values["quadratic_damping"], path, "quadratic_damping")

    fins = read_fins(raw, path, provenance)
    propellers = read_propellers(raw, path, provenance)
    if fins or propellers:
        present = [k for k in _THRUSTER_SECTIONS if k in raw]
        if len(present) == 1:
            raise InputError(path, present[0], "thrusters and thruster_models go together")
    else:
        for key in _THRUSTER_SECTIONS:
            if key not in raw:
                raise InputError(path, key, "missing key (a vehicle needs actuators)")
    if "thrusters" in raw:
        curves = _thruster_models(raw["thruster_models"], path, provenance)
        thrusters = _thrusters(raw["thrusters"], path, provenance, curves)
    else:
        thrusters = ()
    names = [a.name for a in (*thrusters, *fins, *propellers)]
    sites = [a.site for a in (*thrusters, *fins, *propellers)]
    for label, seen in (("name", names), ("site", sites)):
        twice = sorted({x for x in seen if seen.count(x) > 1})
        if twice:
            raise InputError(path, "fins", f"actuator {label} {twice[0]!r} is used twice")

    model = FossenModel(
        mass_kg=body.m,
        inertia_kg_m2=body.inertia_tensor(),
        r_G_m=body.r_G,
        r_B_m=body.r_B,
        weight_N=body.m * constants.g,
        buoyancy_N=constants.rho * constants.g * body.volume,
        M_A=M_A,
        D_linear=D_linear,
        D_quadratic=D_quadratic,
        thruster_positions_m=np.array([t.position_m for t in thrusters]).reshape(-1, 3),
        thruster_axes=np.array([t.axis for t in thrusters]).reshape(-1, 3),
        fins=fins,
        propellers=propellers,
        formulation=read_formulation(raw, path),
        rho=constants.rho,
    )
    _check_mass_matrix(rigid_body_mass_matrix(model), M_A, values["added_mass"], path)
    # Symmetric within SYMMETRY_TOLERANCE: its symmetric part exactly, so that every path
    # (numpy's solve, the C form's Cholesky factor) solves the same M.
    model = replace(model, M_A=0.5 * (M_A + M_A.T))
    hull = read_hull(
        raw,
        path,
        provenance,
        rho=constants.rho,
        M=mass_matrix(model),
        weight_N=model.weight_N,
        metacentric_m=float(body.z_G - body.z_B),
    )
    model = replace(model, hull=hull)
    mjcf_path = path.parent / raw["mjcf"]
    _check_mjcf(mjcf_path, path, body_in_file, thrusters, (*fins, *propellers))
    return FossenVehicle(
        name=raw["name"],
        path=path,
        mjcf_path=mjcf_path,
        model=model,
        thrusters=thrusters,
        provenance=provenance,
        spread=spreads,
        spread_used=spread,
    )


def _check_plain(raw: dict[str, Any], path: Path) -> None:
    if raw["schema"] != SCHEMA:
        raise InputError(path, "schema", f"unknown schema {raw['schema']!r}; expected {SCHEMA!r}")
    if raw["family"] != FAMILY:
        raise InputError(
            path, "family", f"{raw['family']!r} is not a {FAMILY!r} vehicle (this loader's)"
        )
    for key in ("name", "mjcf"):
        if not isinstance(raw[key], str) or not raw[key].strip():
            raise InputError(path, key, "must be a non-empty string")


def _validated(model: type[BaseModel], values: dict[str, Any], path: Path, where: str) -> Any:
    try:
        return model.model_validate(values)
    except ValidationError as exc:
        raise input_error_from(exc, path, prefix=tuple(where.split("."))) from None


def _finite_number(value: Any, path: Path, key: str) -> float:
    if isinstance(value, bool) or not isinstance(value, int | float):
        raise InputError(path, key, f"must be a number, got {value!r}")
    if not math.isfinite(value):
        raise InputError(path, key, f"must be a finite number, got {value!r}")
    return float(value)


def _derivative_index(section: str, key: str) -> tuple[int, int] | None:
    """(row, column) of a derivative's name in its section's matrix, None if not a name."""
    match = DERIVATIVE_SECTIONS[section].match(key)
    if match is None:
        return None
    groups = match.groups()
    if len(groups) == 3 and groups[1] != groups[2]:  # X_uav: no |v| u term in D_quadratic
        return None
    return FORCES.index(groups[0]), VELOCITIES.index(groups[1])


def _derivative_matrix(values: dict[str, Any], path: Path, section: str) -> np.ndarray:
    """The 6 x 6 matrix of a derivative section: entry (i, j) = -value (SNAME signs)."""
    out = np.zeros((6, 6))
    for key, value in values.items():
        where = _derivative_index(section, key)
        if where is None:
            raise InputError(path, f"{section}.{key}", "unknown key (not a derivative's name)")
        out[where] = -_finite_number(value, path, f"{section}.{key}")
    return out


def _key_is_known(section: str, key: str) -> bool:
    if section in DERIVATIVE_SECTIONS:
        return _derivative_index(section, key) is not None
    model = Constants if section == "constants" else RigidBody
    return key in model.model_fields


def _read_spread(
    spread: Any, path: Path, values: dict[str, dict[str, Any]], raw: dict[str, Any]
) -> tuple[dict[str, dict[str, float]], dict[str, dict[str, str]]]:
    """Each [spread.NAME]'s values by "section.key", and each value's source."""
    if not isinstance(spread, dict):
        raise InputError(path, "spread", "expected a table of sources")
    out: dict[str, dict[str, float]] = {}
    sources: dict[str, dict[str, str]] = {}
    for name, table in spread.items():
        where = f"spread.{name}"
        if not isinstance(table, dict):
            raise InputError(path, where, "expected a table")
        table = dict(table)
        source = table.pop("source", None)
        if not isinstance(source, str) or not source.strip():
            raise InputError(path, f"{where}.source", "must be a non-empty string")
        provenance: dict[str, str] = {}
        entries = unwrap_section(table, path, where, provenance)
        out[name], sources[name] = {}, {}
        for full, value in entries.items():
            key_name = f"{where}.{full}"
            section, _, key = full.partition(".")
            if section not in SPREADABLE or not _key_is_known(section, key):
                raise InputError(path, key_name, "unknown key (not a coefficient of the file)")
            unit = table[full]["unit"]
            chosen = raw[section].get(key)
            if isinstance(chosen, dict) and chosen.get("unit") != unit:
                raise InputError(
                    path,
                    f"{key_name}.unit",
                    f"{unit!r} is not the unit of {full} ({chosen['unit']!r})",
                )
            out[name][full] = _finite_number(value, path, key_name)
            sources[name][full] = provenance[key_name]
    return out, sources


def _thruster_models(
    models: Any, path: Path, provenance: dict[str, str]
) -> dict[str, tuple[ThrustCurve, tuple[float, float]]]:
    """Each thruster model's curve (commands normalised, thrust in N) and command limits."""
    if not isinstance(models, dict) or not models:
        raise InputError(path, "thruster_models", "expected a table of thruster models")
    out = {}
    for name, table in models.items():
        where = f"thruster_models.{name}"
        tm = _validated(ThrusterModel, unwrap_section(table, path, where, provenance), path, where)
        pwm = np.array(tm.pwm_us)
        if len(tm.thrust_kgf) != pwm.size or pwm.size < 2:
            raise InputError(
                path, f"{where}.thrust_kgf", f"must have as many entries as pwm_us ({pwm.size})"
            )
        if not np.all(np.diff(pwm) > 0.0):
            raise InputError(path, f"{where}.pwm_us", "must increase strictly")
        command = (pwm - tm.pwm_neutral_us) / tm.pwm_per_unit_command_us
        band = tuple((np.array(tm.dead_band_us) - tm.pwm_neutral_us) / tm.pwm_per_unit_command_us)
        if not (command[0] < band[0] <= 0.0 <= band[1] < command[-1]):
            raise InputError(
                path,
                f"{where}.dead_band_us",
                "must hold pwm_neutral_us and lie inside the table's pulse widths",
            )
        try:
            curve = ThrustCurve.from_table(
                command, np.array(tm.thrust_kgf) * tm.kgf, band, tm.time_constant
            )
        except ValueError as exc:
            raise InputError(path, f"{where}.thrust_kgf", str(exc)) from None
        lo, hi = tm.command_min, tm.command_max
        if not (command[0] <= lo < hi <= command[-1]):
            raise InputError(
                path,
                f"{where}.command_min",
                f"command_min < command_max must lie within the table's commands "
                f"[{command[0]:g}, {command[-1]:g}]",
            )
        out[name] = (curve, (lo, hi))
    return out


def _thrusters(
    entries: Any,
    path: Path,
    provenance: dict[str, str],
    curves: dict[str, tuple[ThrustCurve, tuple[float, float]]],
) -> tuple[FossenThruster, ...]:
    if not isinstance(entries, list) or not entries:
        raise InputError(path, "thrusters", "expected one [[thrusters]] table per thruster")
    out: list[FossenThruster] = []
    for i, table in enumerate(entries):
        where = f"thrusters[{i}]"
        if not isinstance(table, dict):
            raise InputError(path, where, "expected a table")
        for key in table:
            if key not in ThrusterEntry.model_fields:
                raise InputError(path, f"{where}.{key}", "unknown key")
        plain = {k: v for k, v in table.items() if k in ("name", "site", "model")}
        numbers = {k: v for k, v in table.items() if k not in plain}
        values = {**plain, **unwrap_section(numbers, path, where, provenance)}
        entry = _validated(ThrusterEntry, values, path, where)
        axis = np.array(entry.axis)
        norm = float(np.linalg.norm(axis))
        if abs(norm - 1.0) > AXIS_TOLERANCE:
            raise InputError(path, f"{where}.axis", f"not a unit vector: its norm is {norm:.9g}")
        if entry.model not in curves:
            known = ", ".join(sorted(curves))
            raise InputError(path, f"{where}.model", f"no thruster model {entry.model!r} ({known})")
        for key in ("name", "site"):
            if any(getattr(t, key) == getattr(entry, key) for t in out):
                raise InputError(path, f"{where}.{key}", f"{getattr(entry, key)!r} is used twice")
        curve, limits = curves[entry.model]
        out.append(
            FossenThruster(
                name=entry.name,
                site=entry.site,
                position_m=np.array(entry.position),
                axis=axis,
                curve=curve,
                command_limits=limits,
            )
        )
    return tuple(out)


def _check_mass_matrix(
    M_RB: np.ndarray, M_A: np.ndarray, added: dict[str, Any], path: Path
) -> None:
    """M_A symmetric and M = M_RB + M_A positive definite, else an error naming the entry."""
    scale = max(1.0, float(np.abs(M_A).max()))
    for i in range(6):
        for j in range(i + 1, 6):
            if abs(M_A[i, j] - M_A[j, i]) > SYMMETRY_TOLERANCE * scale:
                a = f"{FORCES[i]}_{VELOCITIES[j]}dot"
                b = f"{FORCES[j]}_{VELOCITIES[i]}dot"
                key = a if a in added else b
                raise InputError(
                    path,
                    f"added_mass.{key}",
                    f"M_A is not symmetric: {a} = {-M_A[i, j]:g} but {b} = {-M_A[j, i]:g}",
                )
    smallest = float(np.linalg.eigvalsh(M_RB + M_A).min())
    if smallest <= 0.0:
        raise InputError(
            path,
            "added_mass",
            f"M = M_RB + M_A is not positive definite (its smallest eigenvalue is {smallest:.6g})",
        )


def _vector(text: str | None, n: int) -> np.ndarray | None:
    if text is None:
        return None
    parts = text.split()
    if len(parts) != n:
        raise ValueError(f"expected {n} numbers, got {text!r}")
    return np.array([float(p) for p in parts])


def _vehicle_body(root: ET.Element, mjcf: Path) -> ET.Element:
    """The one body of the worldbody that has a free joint: the vehicle."""
    world = root.find("worldbody")
    bodies = [] if world is None else world.findall("body")
    free = [
        b
        for b in bodies
        if b.find("freejoint") is not None
        or any(j.get("type") == "free" for j in b.findall("joint"))
    ]
    if len(free) != 1:
        raise InputError(
            mjcf,
            "worldbody",
            f"expected one body with a free joint (the vehicle), found {len(free)}",
        )
    return free[0]


def _check_mjcf(
    mjcf: Path,
    path: Path,
    body: RigidBody,
    thrusters: tuple[FossenThruster, ...],
    others: tuple[Fin | Propeller, ...] = (),
) -> None:
    """The MJCF's vehicle body has the TOML's mass, centre of gravity and inertia, and a site
    per thruster at its position with its axis (MuJoCo's FLU frame)."""
    if not mjcf.is_file():
        raise InputError(path, "mjcf", f"model file {mjcf.name!r} not found beside the file")
    try:
        root = ET.parse(mjcf).getroot()
    except (ET.ParseError, OSError) as exc:
        raise InputError(mjcf, None, f"cannot read MJCF: {one_line(exc)}") from None
    vehicle = _vehicle_body(root, mjcf)
    inertial = vehicle.find("inertial")
    if inertial is None:
        raise InputError(mjcf, "inertial", "the vehicle body needs an explicit <inertial>")
    try:
        _check_inertial(inertial, mjcf, path, body)
        sites = {s.get("name"): s for s in vehicle.iter("site")}
        fins = [a for a in others if isinstance(a, Fin)]
        entries = [(f"thrusters[{i}]", t) for i, t in enumerate(thrusters)]
        entries += [(f"fins[{i}]", a) for i, a in enumerate(fins)]
        entries += [
            (f"propellers[{i}]", a) for i, a in enumerate(a for a in others if a not in fins)
        ]
        for where, t in entries:
            site = sites.get(t.site)
            if site is None:
                raise InputError(path, f"{where}.site", f"no site {t.site!r} in {mjcf.name}")
            pos, zaxis = _vector(site.get("pos"), 3), _vector(site.get("zaxis"), 3)
            if pos is None or zaxis is None:
                raise InputError(
                    mjcf, f"site {t.site}", "must state pos and zaxis (checked against the TOML)"
                )
            if not _close(pos, FLIP * t.position_m):
                raise InputError(
                    path,
                    f"{where}.position",
                    f"disagrees with site {t.site!r} in {mjcf.name}",
                )
            if not _close(zaxis / np.linalg.norm(zaxis), FLIP * t.axis):
                raise InputError(
                    path, f"{where}.axis", f"disagrees with site {t.site!r} in {mjcf.name}"
                )
    except ValueError as exc:
        if isinstance(exc, InputError):
            raise
        raise InputError(mjcf, None, f"cannot read MJCF: {one_line(exc)}") from None


def _close(a: np.ndarray, b: np.ndarray) -> bool:
    return bool(np.allclose(a, b, rtol=MJCF_MATCH_RTOL, atol=MJCF_MATCH_ATOL))


def _check_inertial(inertial: ET.Element, mjcf: Path, path: Path, body: RigidBody) -> None:
    for attr in ("quat", "axisangle", "xyaxes", "zaxis", "euler"):
        if inertial.get(attr) is not None:
            raise InputError(
                mjcf, "inertial", f"state the inertia in body axes ({attr} is not read)"
            )
    mass = _vector(inertial.get("mass"), 1)
    if mass is None or not _close(mass, np.array([body.m])):
        raise InputError(path, "rigid_body.m", f"disagrees with the <inertial> mass in {mjcf.name}")
    pos = _vector(inertial.get("pos") or "0 0 0", 3)
    for k, name in enumerate(("x_G", "y_G", "z_G")):
        if not _close(pos[k], FLIP[k] * body.r_G[k]):
            raise InputError(
                path, f"rigid_body.{name}", f"disagrees with the <inertial> pos in {mjcf.name}"
            )
    I_mj = np.outer(FLIP, FLIP) * body.inertia_tensor()  # R_mj = T R T, T = diag(FLIP)
    diag, full = _vector(inertial.get("diaginertia"), 3), _vector(inertial.get("fullinertia"), 6)
    if (diag is None) == (full is None):
        raise InputError(mjcf, "inertial", "give exactly one of diaginertia and fullinertia")
    if diag is not None:
        stated = np.diag(diag)
    else:
        ixx, iyy, izz, ixy, ixz, iyz = full
        stated = np.array([[ixx, ixy, ixz], [ixy, iyy, iyz], [ixz, iyz, izz]])
    names = {(0, 0): "I_x", (1, 1): "I_y", (2, 2): "I_z", (0, 1): "I_xy", (0, 2): "I_xz"}
    names[(1, 2)] = "I_yz"
    for (r, c), name in names.items():
        if not _close(stated[r, c], I_mj[r, c]):
            raise InputError(
                path, f"rigid_body.{name}", f"disagrees with the <inertial> inertia in {mjcf.name}"
            )
