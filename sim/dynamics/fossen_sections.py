"""The optional sections of a `fossen`-family vehicle file that a slender vehicle with fins and
a propeller has (the REMUS 100, models/remus100/vehicle.toml; docs/vehicles.md): the hull's
terms `[hull.lift_drag]`, `[hull.cross_flow]`, `[hull.low_speed_damping]`, the
`[formulation]`, and the actuators `[[fins]]` and `[[propellers]]`. Each is read into the
objects of sim/dynamics/fossen_hull.py, fossen_actuators.py and fossen.py::Formulation, every
number a `{ value, unit, source }` table, every error an `InputError(path, key, ...)` naming
its key: an unknown or missing key, NaN, a negative area, an angle limit beyond +-90 deg, an
axis that is not a unit vector, a time constant below 0.
"""

from __future__ import annotations

import math
from pathlib import Path
from typing import Any, Literal

import numpy as np
from pydantic import BaseModel, ConfigDict, Field, ValidationError

from sim.dynamics.fossen import Formulation
from sim.dynamics.fossen_actuators import Fin, Propeller
from sim.dynamics.fossen_hull import (
    CrossFlow,
    HullTerms,
    LiftDrag,
    LowSpeedDamping,
    cross_flow_stations,
    hoerner_coefficient,
    low_speed_damping_diagonal,
)
from sim.errors import InputError
from sim.tomlfile import NonNegativeNumber, Number, PositiveNumber, input_error_from, unwrap_section

# An axis is a unit vector within this (as sim/dynamics/fossen_data.py::AXIS_TOLERANCE).
AXIS_TOLERANCE = 1e-6
# A control surface turns less than a right angle either way: beyond it the "lift slope" of a
# thin plate has long stalled and the fin's chord no longer meets the flow from ahead.
FIN_LIMIT_MAX_RAD = math.pi / 2
DOFS = ("surge", "sway", "heave", "roll", "pitch", "yaw")
SECTIONS = ("hull", "formulation", "fins", "propellers")
HULL_TERMS = ("lift_drag", "cross_flow", "low_speed_damping")


class _Table(BaseModel):
    model_config = ConfigDict(extra="forbid", frozen=True, allow_inf_nan=False)


class LiftDragTable(_Table):
    span: PositiveNumber
    area: PositiveNumber
    CD_0: NonNegativeNumber
    oswald: PositiveNumber


class CrossFlowTable(_Table):
    length: PositiveNumber
    beam: PositiveNumber
    draft: PositiveNumber
    strips: int = Field(gt=0, strict=True)
    # Stations at both ends (strips + 1 of them, each of width L / strips), as PVS sums them.
    both_ends: bool
    hoerner_ratio: list[Number] = Field(min_length=2)
    hoerner_cd: list[Number] = Field(min_length=2)


class LowSpeedDampingTable(_Table):
    T_surge: PositiveNumber
    T_sway: PositiveNumber
    T_heave: PositiveNumber
    zeta_roll: NonNegativeNumber
    zeta_pitch: NonNegativeNumber
    T_yaw: PositiveNumber
    fade_rate: NonNegativeNumber
    faded: list[Literal["surge", "sway", "heave", "roll", "pitch", "yaw"]]


class FormulationTable(_Table):
    rigid_body_velocity: Literal["absolute", "relative"] = "absolute"
    current_frame: Literal["body", "heading"] = "body"
    zeroed_added_mass_coriolis: list[tuple[int, int]] = []


class FinTable(_Table):
    name: str = Field(min_length=1)
    site: str = Field(min_length=1)
    position: tuple[Number, Number, Number]
    axis: tuple[Number, Number, Number]
    area: NonNegativeNumber
    lift_slope: Number
    drag_slope: NonNegativeNumber
    angle_limit: PositiveNumber
    time_constant: NonNegativeNumber


class PropellerTable(_Table):
    name: str = Field(min_length=1)
    site: str = Field(min_length=1)
    position: tuple[Number, Number, Number]
    axis: tuple[Number, Number, Number]
    diameter: PositiveNumber
    KT_0: Number
    KT_J: Number
    KQ_0: Number
    KQ_J: Number
    wake_fraction: float = Field(ge=0.0, lt=1.0, allow_inf_nan=False)
    thrust_deduction: float = Field(ge=0.0, lt=1.0, allow_inf_nan=False)
    torque_share: Number
    advance_speed: Literal["ground", "water"]
    speed_min: Number
    speed_max: Number
    time_constant: NonNegativeNumber


# The keys of each table that are plain strings, lists or booleans rather than numbers with
# their unit and source.
_PLAIN = {
    "fins": ("name", "site"),
    "propellers": ("name", "site", "advance_speed"),
    "cross_flow": ("strips", "both_ends"),
    "low_speed_damping": ("faded",),
}


def _validated(model: type[BaseModel], values: dict[str, Any], path: Path, where: str) -> Any:
    try:
        return model.model_validate(values)
    except ValidationError as exc:
        raise input_error_from(exc, path, prefix=tuple(where.split("."))) from None


def _read(
    model: type[BaseModel],
    table: Any,
    path: Path,
    where: str,
    plain: tuple[str, ...],
    provenance: dict[str, str],
) -> Any:
    """A table as `model`: its numbers unwrapped from their `{ value, unit, source }` (their
    provenance kept), its plain keys as they are."""
    if not isinstance(table, dict):
        raise InputError(path, where, "expected a table")
    kept = {k: v for k, v in table.items() if k in plain}
    numbers = {k: v for k, v in table.items() if k not in plain}
    values = {**kept, **unwrap_section(numbers, path, where, provenance)}
    return _validated(model, values, path, where)


def _unit(axis: tuple[float, float, float], path: Path, key: str) -> np.ndarray:
    a = np.array(axis, dtype=float)
    norm = float(np.linalg.norm(a))
    if abs(norm - 1.0) > AXIS_TOLERANCE:
        raise InputError(path, key, f"not a unit vector: its norm is {norm:.9g}")
    return a


def read_formulation(raw: dict[str, Any], path: Path) -> Formulation:
    """`[formulation]` (plain keys): Fossen's standard form where absent."""
    table = raw.get("formulation")
    if table is None:
        return Formulation()
    if not isinstance(table, dict):
        raise InputError(path, "formulation", "expected a table")
    f = _validated(FormulationTable, table, path, "formulation")
    for k, (i, j) in enumerate(f.zeroed_added_mass_coriolis):
        if not (0 <= i < 6 and 0 <= j < 6):
            raise InputError(
                path, f"formulation.zeroed_added_mass_coriolis[{k}]", "entries are 0..5"
            )
    return Formulation(
        rigid_body_velocity=f.rigid_body_velocity,
        current_frame=f.current_frame,
        zeroed_added_mass_coriolis=tuple(tuple(e) for e in f.zeroed_added_mass_coriolis),
    )


def read_hull(
    raw: dict[str, Any],
    path: Path,
    provenance: dict[str, str],
    *,
    rho: float,
    M: np.ndarray,
    weight_N: float,
    metacentric_m: float,
) -> HullTerms:
    """`[hull.*]`: each term a table, on where given. The low-speed damping's entries come from
    the system inertia M (6, 6), the weight W (N) and the height BG_z (m) of the centre of
    gravity below the centre of buoyancy, whose restoring moments W BG_z in roll and pitch set
    the natural frequencies its damping ratios refer to."""
    hull = raw.get("hull")
    if hull is None:
        return HullTerms()
    if not isinstance(hull, dict):
        raise InputError(path, "hull", "expected a table of hull terms")
    for key in hull:
        if key not in HULL_TERMS:
            raise InputError(path, f"hull.{key}", f"unknown hull term ({', '.join(HULL_TERMS)})")
    lift = cross = low = None
    if "lift_drag" in hull:
        t = _read(LiftDragTable, hull["lift_drag"], path, "hull.lift_drag", (), provenance)
        lift = LiftDrag(t.span, t.area, t.CD_0, t.oswald, rho)
    if "cross_flow" in hull:
        where = "hull.cross_flow"
        t = _read(CrossFlowTable, hull["cross_flow"], path, where, _PLAIN["cross_flow"], provenance)
        ratio = np.array(t.hoerner_ratio)
        if len(t.hoerner_cd) != ratio.size:
            raise InputError(path, f"{where}.hoerner_cd", "needs one entry per hoerner_ratio")
        if not np.all(np.diff(ratio) > 0.0):
            raise InputError(path, f"{where}.hoerner_ratio", "must increase strictly")
        stations, dx = cross_flow_stations(t.length, t.strips, t.both_ends)
        cd = hoerner_coefficient(t.beam, t.draft, ratio, np.array(t.hoerner_cd))
        cross = CrossFlow(t.draft, cd, stations, dx, rho)
    if "low_speed_damping" in hull:
        where = "hull.low_speed_damping"
        t = _read(
            LowSpeedDampingTable,
            hull["low_speed_damping"],
            path,
            where,
            _PLAIN["low_speed_damping"],
            provenance,
        )
        if metacentric_m <= 0.0 and (t.zeta_roll > 0.0 or t.zeta_pitch > 0.0):
            raise InputError(
                path, f"{where}.zeta_roll", "needs the centre of gravity below the buoyancy's"
            )
        stiffness = weight_N * metacentric_m
        diagonal = low_speed_damping_diagonal(
            M,
            {0: t.T_surge, 1: t.T_sway, 2: t.T_heave, 5: t.T_yaw},
            {3: t.zeta_roll, 4: t.zeta_pitch},
            {3: stiffness, 4: stiffness},
        )
        faded = np.array([d in t.faded for d in DOFS])
        low = LowSpeedDamping(diagonal, faded, t.fade_rate)
    return HullTerms(lift, cross, low)


def read_fins(raw: dict[str, Any], path: Path, provenance: dict[str, str]) -> tuple[Fin, ...]:
    """`[[fins]]`, in their order."""
    out: list[Fin] = []
    for i, table in enumerate(_entries(raw, "fins", path)):
        where = f"fins[{i}]"
        t = _read(FinTable, table, path, where, _PLAIN["fins"], provenance)
        if t.angle_limit > FIN_LIMIT_MAX_RAD:
            raise InputError(
                path,
                f"{where}.angle_limit",
                f"{math.degrees(t.angle_limit):g} deg is beyond 90 deg, a fin's largest turn",
            )
        out.append(
            Fin(
                name=t.name,
                site=t.site,
                position_m=np.array(t.position, dtype=float),
                axis=_unit(t.axis, path, f"{where}.axis"),
                area_m2=t.area,
                lift_slope=t.lift_slope,
                drag_slope=t.drag_slope,
                limit_rad=t.angle_limit,
                time_constant_s=t.time_constant,
            )
        )
    return tuple(out)


def read_propellers(
    raw: dict[str, Any], path: Path, provenance: dict[str, str]
) -> tuple[Propeller, ...]:
    """`[[propellers]]`, in their order."""
    out: list[Propeller] = []
    for i, table in enumerate(_entries(raw, "propellers", path)):
        where = f"propellers[{i}]"
        t = _read(PropellerTable, table, path, where, _PLAIN["propellers"], provenance)
        if not t.speed_min < t.speed_max:
            raise InputError(path, f"{where}.speed_max", "must exceed speed_min")
        out.append(
            Propeller(
                name=t.name,
                site=t.site,
                position_m=np.array(t.position, dtype=float),
                axis=_unit(t.axis, path, f"{where}.axis"),
                diameter_m=t.diameter,
                KT_0=t.KT_0,
                KT_J=t.KT_J,
                KQ_0=t.KQ_0,
                KQ_J=t.KQ_J,
                wake_fraction=t.wake_fraction,
                thrust_deduction=t.thrust_deduction,
                torque_share=t.torque_share,
                advance_speed=t.advance_speed,
                speed_limits_rps=(t.speed_min, t.speed_max),
                time_constant_s=t.time_constant,
            )
        )
    return tuple(out)


def _entries(raw: dict[str, Any], key: str, path: Path) -> list[Any]:
    entries = raw.get(key, [])
    if not isinstance(entries, list):
        raise InputError(path, key, f"expected one [[{key}]] table each")
    return entries
