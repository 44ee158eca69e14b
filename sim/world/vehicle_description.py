"""What a vehicle is, from its data alone (`auvsim vehicle describe MODEL`, docs/vehicles.md):
its mass, weight and buoyancy and their centres, the eigenvalues of M = M_RB + M_A, the
thrust-configuration matrix T (6 x K) and its rank, and the largest force and moment in each
degree of freedom that the thrusters' limits allow; `as_json()` holds what a reader needs to
re-derive a `fossen`-family vehicle's dynamics independently (body frame FRD about the body
origin, SI).

A vehicle is named as a scenario's `[vehicle] model` names it: a folder of models/ by its name
("bluerov2_heavy"), a vehicle folder or its vehicle.toml by path, or the paper's DUSAUV
("dusauv": models/dusauv/dusauv.toml and models/dusauv/dusauv.xml, the `jun2005` family). The
loaders refuse bad data with an `InputError` naming the key: an M that is not positive
definite, a missing actuator site, an axis that is not a unit vector. `describe` also runs the
sanity checks of sim/world/vehicle_sanity.py (the hull's volume against m / rho, actuator sites
the force law does not use, the paper's lever-arm note): printed, in the JSON's `volumes` and
`warnings`, never an error; `vehicle_warnings` gives the warnings in a run's form.
"""

from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from sim.dynamics.fossen import rigid_body_mass_matrix as fossen_rigid_body
from sim.dynamics.fossen import thrust_configuration
from sim.dynamics.fossen_data import FAMILY as FOSSEN
from sim.dynamics.fossen_data import VEHICLE_FILE, FossenVehicle, load_fossen_vehicle
from sim.dynamics.hydro import ForceLaw, thruster_loads
from sim.dynamics.matrices import (
    added_mass_matrix,
    centre_of_buoyancy,
    centre_of_gravity,
    rigid_body_mass_matrix,
)
from sim.dynamics.vehicle import load_vehicle, physical_problem
from sim.errors import InputError
from sim.paths import MODELS_DIR
from sim.tomlfile import read_toml
from sim.world.vehicle_model import (
    apply_vehicle_params,
    load_spec,
    thruster_names,
    thruster_sites,
)
from sim.world.vehicle_sanity import SanityReport, check_vehicle, report_text

# The paper's law (the DUSAUV files: coefficients beside their MJCF, no family key).
JUN2005 = "jun2005"
JSON_SCHEMA = "auvsim.vehicle_description/1"
DOFS = ("X", "Y", "Z", "K", "M", "N")
DOF_UNITS = ("N", "N", "N", "N m", "N m", "N m")
# A thrust-configuration entry this small against the largest is rounding (decision: far
# below any lever arm or axis component a layout means, far above float64's eps).
ROUNDING = 1e-12
# T's rank is counted with numpy's default tolerance (matrix_rank: S.max() * max(T.shape) *
# eps), so a layout that is rank-deficient only by rounding still counts as deficient.


@dataclass(frozen=True)
class Thruster:
    """One thruster: name, position (m) and unit axis (body FRD), thrust limits (N)."""

    name: str
    position_m: np.ndarray
    axis: np.ndarray
    min_N: float
    max_N: float


@dataclass(frozen=True)
class VehicleDescription:
    """A vehicle's data as `describe` reads it; see the module's docstring."""

    name: str
    family: str
    path: Path
    mjcf_path: Path
    mass_kg: float
    weight_N: float
    buoyancy_N: float
    r_G_m: np.ndarray
    r_B_m: np.ndarray
    M_RB: np.ndarray
    M_A: np.ndarray
    D_linear: np.ndarray | None
    D_quadratic: np.ndarray | None
    thrusters: tuple[Thruster, ...]
    # A slender vehicle's fins and propellers, its hull terms and its formulation
    # (sim/dynamics/fossen_sections.py), as JSON-ready tables; empty for the others.
    fins: tuple[dict[str, Any], ...] = ()
    propellers: tuple[dict[str, Any], ...] = ()
    hull: dict[str, Any] = field(default_factory=dict)
    formulation: dict[str, Any] = field(default_factory=dict)
    # The sanity checks (`describe` runs them; None where a description is built for a run's
    # files, whose JSON stays as it was).
    sanity: SanityReport | None = None

    @property
    def M(self) -> np.ndarray:
        return self.M_RB + self.M_A

    @property
    def eigenvalues(self) -> np.ndarray:
        """The eigenvalues of M's symmetric part (kg, kg m, kg m^2 mixed), ascending."""
        return np.linalg.eigvalsh(0.5 * (self.M + self.M.T))

    @property
    def T(self) -> np.ndarray:
        """(6, K) the thrust-configuration matrix: column k = [a_k; r_k x a_k], its entries
        below `ROUNDING` of its largest set to 0 (an MJCF's axes carry rounding from their
        quaternions)."""
        if not self.thrusters:
            return np.zeros((6, 0))
        T = thrust_configuration(
            np.array([t.position_m for t in self.thrusters]),
            np.array([t.axis for t in self.thrusters]),
        )
        return np.where(np.abs(T) < ROUNDING * np.abs(T).max(), 0.0, T)

    @property
    def rank(self) -> int:
        return int(np.linalg.matrix_rank(self.T)) if self.thrusters else 0

    def extremes(self) -> tuple[np.ndarray, np.ndarray]:
        """(6,) the most negative and the most positive force or moment in each degree of
        freedom that the thrust limits allow, each thruster at whichever limit serves it."""
        T = self.T
        lo = np.array([t.min_N for t in self.thrusters])
        hi = np.array([t.max_N for t in self.thrusters])
        return np.minimum(T * lo, T * hi).sum(axis=1), np.maximum(T * lo, T * hi).sum(axis=1)

    def text(self) -> str:
        """The printed description (every value with its unit)."""
        lines = [
            f"{self.name} ({self.family} family): {self.path}",
            f"  MJCF: {self.mjcf_path}",
            f"  mass {self.mass_kg:.6g} kg, weight W = {self.weight_N:.6g} N, buoyancy "
            f"B = {self.buoyancy_N:.6g} N (W - B = {self.weight_N - self.buoyancy_N:.4g} N)",
            f"  r_G = {_vec(self.r_G_m)} m, r_B = {_vec(self.r_B_m)} m (body FRD)",
            f"  eigenvalues of M = M_RB + M_A: {_vec(self.eigenvalues)} (kg; kg m^2)",
        ]
        for f in self.fins:
            lines.append(
                f"  fin {f['name']}: at {_vec(f['position_m'])} m about {_vec(f['axis'])}, "
                f"{f['area_m2']:.4g} m^2, CL_delta {f['lift_slope']:.4g}/rad, "
                f"limit {math.degrees(f['limit_rad']):.4g} deg, servo {f['time_constant_s']:.4g} s"
            )
        for p in self.propellers:
            lines.append(
                f"  propeller {p['name']}: at {_vec(p['position_m'])} m along {_vec(p['axis'])}, "
                f"D = {p['diameter_m']:.4g} m, {p['speed_min_rps']:.4g} .. "
                f"{p['speed_max_rps']:.4g} rev/s, servo {p['time_constant_s']:.4g} s"
            )
        for name in self.hull:
            lines.append(f"  hull term {name}: on")
        if self.sanity is not None:
            lines += report_text(self.sanity)
        if not self.thrusters:
            return "\n".join(lines)
        lines.append(
            f"  thrust-configuration matrix T (6 x {len(self.thrusters)}), rank {self.rank}:"
        )
        names = "".join(f"{t.name:>10}" for t in self.thrusters)
        lines.append(f"        {names}")
        for i, dof in enumerate(DOFS):
            lines.append(f"    {dof:>2}  " + "".join(f"{x:10.4f}" for x in self.T[i]))
        low, high = self.extremes()
        lines.append("  largest force and moment from the thrust limits:")
        for i, dof in enumerate(DOFS):
            lines.append(f"    {dof}: {low[i]:+.4g} .. {high[i]:+.4g} {DOF_UNITS[i]}")
        return "\n".join(lines)

    def as_json(self) -> dict[str, Any]:
        """What a reader needs to re-derive the dynamics: body frame FRD about the body
        origin, SI; the damping force is -(D_linear nu_r + D_quadratic (|nu_r| o nu_r)).
        The `jun2005` family's damping and lift are not of that form: null, with a note."""
        out: dict[str, Any] = {
            "schema": JSON_SCHEMA,
            "name": self.name,
            "family": self.family,
            "frame": "body FRD (x forward, y starboard, z down) about the body origin; SI",
            "M_RB": _listed(self.M_RB),
            "M_A": _listed(self.M_A),
            "D_linear": None if self.D_linear is None else _listed(self.D_linear),
            "D_quadratic": None if self.D_quadratic is None else _listed(self.D_quadratic),
            "weight_N": self.weight_N,
            "buoyancy_N": self.buoyancy_N,
            "r_G_m": _listed(self.r_G_m),
            "r_B_m": _listed(self.r_B_m),
            "thrusters": [
                {
                    "name": t.name,
                    "position_m": _listed(t.position_m),
                    "axis": _listed(t.axis),
                    "min_thrust_N": t.min_N,
                    "max_thrust_N": t.max_N,
                }
                for t in self.thrusters
            ],
            "thrust_configuration": _listed(self.T),
            "rank": self.rank,
            "M_eigenvalues": self.eigenvalues.tolist(),
        }
        if self.fins or self.propellers or self.hull or self.formulation:
            out["fins"] = [dict(f) for f in self.fins]
            out["propellers"] = [dict(p) for p in self.propellers]
            out["hull"] = dict(self.hull)
            out["formulation"] = dict(self.formulation)
        if self.sanity is not None:
            out["volumes"] = self.sanity.volumes_json()
            out["warnings"] = [f.as_dict() for f in self.sanity.findings]
        if self.D_linear is None:
            out["damping_note"] = (
                "the paper's eq. (1) damping and lift (sim/dynamics/hydro.py) are not of the "
                "form -(D_linear nu_r + D_quadratic (|nu_r| o nu_r))"
            )
        return out


def _listed(x: np.ndarray) -> list:
    """An array as JSON lists, -0.0 written as 0.0 (adding 0.0 turns it into +0.0)."""
    return (np.asarray(x, dtype=float) + 0.0).tolist()


def _vec(x: np.ndarray) -> str:
    return "[" + ", ".join(f"{v:.5g}" for v in np.asarray(x, dtype=float)) + "]"


def vehicle_files(ref: str | Path) -> tuple[str, Path]:
    """(family, its vehicle file) of a vehicle named as `[vehicle] model` names it; an
    `InputError` naming MODEL if there is none."""
    p = Path(ref)
    candidates = [p, MODELS_DIR / p] if not p.is_absolute() else [p]
    for c in candidates:
        if c.is_dir() and (c / VEHICLE_FILE).is_file():
            return FOSSEN, c / VEHICLE_FILE
        if c.is_dir() and (c / f"{c.name}.toml").is_file():  # the paper's: models/dusauv/
            return _family_of(c / f"{c.name}.toml"), c / f"{c.name}.toml"
        if c.is_file() and c.suffix == ".toml":
            return _family_of(c), c
        toml = c.with_suffix(".toml")
        if c.suffix == "" and toml.is_file():
            return _family_of(toml), toml
    known = sorted(
        d.name
        for d in MODELS_DIR.iterdir()
        if (d / VEHICLE_FILE).is_file() or (d / f"{d.name}.toml").is_file()
    )
    raise InputError(p, "MODEL", f"no such vehicle (models/ has: {', '.join(known)})")


def _family_of(path: Path) -> str:
    family = read_toml(path, what="vehicle file").get("family", JUN2005)
    if family not in (JUN2005, FOSSEN):
        raise InputError(path, "family", f"must be {JUN2005!r} or {FOSSEN!r}; got {family!r}")
    return family


def describe(ref: str | Path) -> VehicleDescription:
    """The description of the vehicle `ref` names (`vehicle_files`), its data checked and its
    sanity checks run (`VehicleDescription.sanity`)."""
    family, path = vehicle_files(ref)
    if family == FOSSEN:
        return _fossen(path)
    return _jun2005(path)


def vehicle_warnings(ref: str | Path) -> list[dict[str, Any]]:
    """The sanity warnings (not the notes) of the vehicle `ref` names, each in the form of a
    run's warnings (`SanityFinding.as_run_warning`); empty for the shipped vehicles."""
    sanity = describe(ref).sanity
    return [] if sanity is None else [f.as_run_warning() for f in sanity.warnings]


def _fossen(path: Path) -> VehicleDescription:
    v = load_fossen_vehicle(path)
    m = v.model
    g = m.weight_N / m.mass_kg
    sanity = check_vehicle(
        paper=False,
        path=v.path,
        mjcf_path=v.mjcf_path,
        mass_kg=m.mass_kg,
        rho=m.rho,
        g=g,
        displaced_m3=m.buoyancy_N / (m.rho * g),
        volume_key="rigid_body.volume",
        used_sites=v.actuator_sites,
    )
    return dataclasses.replace(fossen_description(v), sanity=sanity)


def fossen_description(v: FossenVehicle) -> VehicleDescription:
    """The description of a loaded `fossen` vehicle (its coefficient set as loaded)."""
    m = v.model
    return VehicleDescription(
        name=v.name,
        family=FOSSEN,
        path=v.path,
        mjcf_path=v.mjcf_path,
        mass_kg=m.mass_kg,
        weight_N=m.weight_N,
        buoyancy_N=m.buoyancy_N,
        r_G_m=np.asarray(m.r_G_m, dtype=float),
        r_B_m=np.asarray(m.r_B_m, dtype=float),
        M_RB=fossen_rigid_body(m),
        M_A=np.asarray(m.M_A, dtype=float),
        D_linear=np.asarray(m.D_linear, dtype=float),
        D_quadratic=np.asarray(m.D_quadratic, dtype=float),
        thrusters=tuple(
            Thruster(t.name, t.position_m, t.axis, *t.thrust_limits_N) for t in v.thrusters
        ),
        fins=tuple(_jsonable(f, drop=("site",)) for f in m.fins),
        propellers=tuple(_propeller_json(p) for p in m.propellers),
        hull={
            name: _jsonable(term)
            for name, term in (
                ("lift_drag", m.hull.lift_drag),
                ("cross_flow", m.hull.cross_flow),
                ("low_speed_damping", m.hull.low_speed_damping),
            )
            if term is not None
        },
        formulation={}
        if m.told_thrust and not m.hull.any
        else {
            "rigid_body_velocity": m.formulation.rigid_body_velocity,
            "current_frame": m.formulation.current_frame,
            "zeroed_added_mass_coriolis": [
                list(e) for e in m.formulation.zeroed_added_mass_coriolis
            ],
        },
    )


def _jsonable(obj: Any, drop: tuple[str, ...] = ()) -> dict[str, Any]:
    """A dataclass's fields as JSON values (arrays as lists, -0.0 as 0.0)."""
    out: dict[str, Any] = {}
    for f in dataclasses.fields(obj):
        if f.name in drop:
            continue
        value = getattr(obj, f.name)
        if isinstance(value, np.ndarray):
            value = _listed(value)
        elif isinstance(value, tuple):
            value = list(value)
        out[f.name] = value
    return out


def _propeller_json(p: Any) -> dict[str, Any]:
    out = _jsonable(p, drop=("site", "speed_limits_rps"))
    out["speed_min_rps"], out["speed_max_rps"] = p.speed_limits_rps
    return out


def _jun2005(path: Path) -> VehicleDescription:
    """The paper's vehicle: its coefficients file and the MJCF beside it (same name, .xml),
    whose thruster sites give the layout; the thrust limits are eq. (10)'s loads at rest
    (u = 0) at n_min and n_max."""
    vehicle = load_vehicle(path)
    problem = physical_problem(vehicle.params)
    if problem is not None:
        raise InputError(path, "added_mass", problem)
    mjcf = path.with_suffix(".xml")
    spec = load_spec(mjcf)
    apply_vehicle_params(spec, vehicle.params)
    model = spec.compile()
    sites = thruster_sites(model)
    law = ForceLaw.from_params(vehicle.params)
    thrust = vehicle.params.thrust
    at_max = thruster_loads(law, 0.0, np.full(len(sites.axes), thrust.n_max))[0]
    at_min = thruster_loads(law, 0.0, np.full(len(sites.axes), thrust.n_min))[0]
    p = vehicle.params
    weight = p.rigid_body.m * p.constants.g
    sanity = check_vehicle(
        paper=True,
        path=path,
        mjcf_path=mjcf,
        mass_kg=p.rigid_body.m,
        rho=p.constants.rho,
        g=p.constants.g,
        displaced_m3=p.rigid_body.m * p.rigid_body.B_over_W / p.constants.rho,
        volume_key="rigid_body.B_over_W",
        # The paper's law acts at its four thrusters' sites (eq. 10 has four).
        used_sites=thruster_names(model)[: len(law.thruster_axes)],
    )
    return VehicleDescription(
        name=p.name,
        family=JUN2005,
        path=path,
        mjcf_path=mjcf,
        mass_kg=p.rigid_body.m,
        weight_N=weight,
        buoyancy_N=weight * p.rigid_body.B_over_W,
        r_G_m=centre_of_gravity(p),
        r_B_m=centre_of_buoyancy(p),
        M_RB=rigid_body_mass_matrix(p),
        M_A=added_mass_matrix(p),
        D_linear=None,
        D_quadratic=None,
        thrusters=tuple(
            Thruster(f"T{k + 1}", sites.positions[k], sites.axes[k], min(lo, hi), max(lo, hi))
            for k, (lo, hi) in enumerate(zip(at_min.tolist(), at_max.tolist(), strict=True))
        ),
        sanity=sanity,
    )
