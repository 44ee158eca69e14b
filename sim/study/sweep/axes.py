"""A sweep's axes resolved against its base scenario: each input's column name, where its
value goes in a run's scenario, its distribution and mode, and the base's nominal value.

Checks that need the base are here: coefficient names (`section.key` of the coefficient
file), a relative change of a zero value, and supports that could make a mass or an inertia
non-positive, a Q weight negative or R zero.
"""

from __future__ import annotations

import itertools
import math
from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np

from controllers.config import Q_KEYS
from sim.errors import InputError
from sim.lazy import lazy_import
from sim.run.control import load_controller_config
from sim.run.families import family_of
from sim.run.families import setup as family_setup
from sim.run.instruments import INSTRUMENTS, load_sensors
from sim.run.perturbed import plant_scenario
from sim.run.scenario import Scenario
from sim.run.setup import load_vehicle_for, loaded_sensors
from sim.study.sweep.spec import Axis, SweepSpec

# scipy.stats and pyarrow take most of a second to import: only sweeps need them.
pa = lazy_import("pyarrow")
stats = lazy_import("scipy.stats")

# "Every PMM coefficient": the planar-motion-mechanism derivatives, added mass and damping.
# The thrust polynomial comes from propeller tests, not the PMM: name its coefficients.
PMM_SECTIONS = ("added_mass", "damping")
# Sections of the coefficient file whose numbers an axis may perturb.
COEFFICIENT_SECTIONS = ("constants", "rigid_body", "added_mass", "damping", "thrust")
# [initial] key -> (index into (eta, nu), whether the key is in degrees).
_INITIAL = {
    "x_m": (0, False),
    "y_m": (1, False),
    "z_m": (2, False),
    "phi_deg": (3, True),
    "theta_deg": (4, True),
    "psi_deg": (5, True),
    "u_mps": (6, False),
    "v_mps": (7, False),
    "w_mps": (8, False),
    "p_radps": (9, False),
    "q_radps": (10, False),
    "r_radps": (11, False),
}
# Diagonal of M = M_RB + M_A: (mass or inertia, added-mass coefficient, power of l).
_M_DIAGONAL = (
    ("m", "X_udot", 3),
    ("m", "Y_vdot", 3),
    ("m", "Z_wdot", 3),
    ("I_x", "K_pdot", 5),
    ("I_y", "M_qdot", 5),
    ("I_z", "N_rdot", 5),
)
_INERTIA = ("I_x", "I_y", "I_z", "I_xy", "I_yz", "I_xz")


@dataclass(frozen=True)
class AxisPlan:
    """One sampled input: its column (`input.<name>`), the sweep-file key that defined it,
    where its value goes in a run's scenario, its distribution and the base's value."""

    name: str
    key: str
    target: tuple[str, ...]
    axis: Axis
    nominal: Any = None

    @property
    def levels(self) -> int | None:
        return len(self.axis.values or ()) if self.axis.kind == "choice" else self.axis.levels

    def values(self, u: np.ndarray) -> list[Any]:
        """The run values of unit-cube coordinates `u` (n,)."""
        ax = self.axis
        if ax.kind == "choice":
            vals = list(ax.values or ())
            idx = np.minimum((u * len(vals)).astype(int), len(vals) - 1)
            return [_plain(vals[i], vals) for i in idx]
        return [float(v) for v in _apply(ax.mode, self.nominal, _draw(ax, u))]

    def support(self) -> tuple[float, float]:
        """The smallest and largest value a run can get (numbers)."""
        ax = self.axis
        if ax.kind == "choice":
            nums = [float(v) for v in ax.values or () if not isinstance(v, (bool, str))]
            return (min(nums), max(nums)) if nums else (math.nan, math.nan)
        ends = _apply(ax.mode, self.nominal, _draw(ax, np.array([0.0, 1.0])))
        return float(min(ends)), float(max(ends))

    def arrow_type(self) -> pa.DataType:
        vals = self.axis.values
        if self.axis.kind != "choice" or vals is None:
            return pa.float64()
        if all(isinstance(v, bool) for v in vals):
            return pa.bool_()
        if all(isinstance(v, str) for v in vals):
            return pa.string()
        return pa.int64() if all(isinstance(v, int) for v in vals) else pa.float64()

    def describe(self) -> dict[str, Any]:
        ax = self.axis.model_dump(exclude_none=True, exclude_defaults=True)
        out: dict[str, Any] = {"input": self.name, "key": self.key, **ax}
        if self.nominal is not None:
            out["nominal"] = self.nominal
        if self.axis.kind != "choice":
            out["support"] = list(self.support())
        return out


def _plain(v: Any, vals: list[Any]) -> Any:
    """A choice as a plain value; numbers as floats when the list mixes ints and floats."""
    if isinstance(v, int) and not isinstance(v, bool) and any(isinstance(x, float) for x in vals):
        return float(v)
    return v


def _draw(ax: Axis, u: np.ndarray) -> np.ndarray:
    """The distribution's inverse CDF at `u`: draws d."""
    if ax.kind == "uniform":
        lo, hi = (-ax.spread, ax.spread) if ax.spread is not None else (ax.low, ax.high)
        return lo + u * (hi - lo)
    if ax.kind == "normal":
        k = ax.truncate_sd
        return ax.mean + ax.sd * stats.truncnorm.ppf(u, -k, k)
    lo, hi = math.log(ax.low), math.log(ax.high)  # loguniform
    return np.exp(lo + u * (hi - lo))


def _apply(mode: str | None, nominal: Any, d: np.ndarray) -> np.ndarray:
    if mode == "relative":
        return nominal * (1.0 + d)
    if mode == "absolute":
        return nominal + d
    if mode == "scale":
        return nominal * d
    return d


def _coefficient_axes(spec: SweepSpec, params: dict[str, dict[str, Any]]) -> list[AxisPlan]:
    path = spec.path
    named: dict[tuple[str, str], AxisPlan] = {}
    for section, entries in spec.coefficients.items():
        if section not in COEFFICIENT_SECTIONS:
            known = ", ".join(COEFFICIENT_SECTIONS)
            raise InputError(
                path, f"coefficients.{section}", f"unknown coefficient section (known: {known})"
            )
        for key, axis in entries.items():
            where = f"coefficients.{section}.{key}"
            if key not in params[section]:
                raise InputError(path, where, f"unknown coefficient (not in [{section}])")
            value = params[section][key]
            if isinstance(value, bool) or not isinstance(value, (int, float)):
                raise InputError(path, where, "is not a number: it cannot be perturbed")
            _check_nonzero(axis, float(value), path, where)
            named[section, key] = AxisPlan(
                f"{section}.{key}",
                where,
                ("vehicle", "perturbations", section, key),
                axis,
                float(value),
            )
    axes: list[AxisPlan] = []
    if spec.pmm is not None:
        for section in PMM_SECTIONS:
            for key, value in params[section].items():
                if (section, key) in named:
                    axes.append(named.pop((section, key)))
                elif value != 0.0 or spec.pmm.mode in ("absolute", "set"):
                    # A relative spread leaves a zero coefficient zero: it is no axis.
                    target = ("vehicle", "perturbations", section, key)
                    axes.append(AxisPlan(f"{section}.{key}", "pmm", target, spec.pmm, value))
    return axes + list(named.values())


def _check_nonzero(axis: Axis, nominal: float, path: str, where: str) -> None:
    if nominal == 0.0 and axis.mode in ("relative", "scale"):
        raise InputError(
            path,
            f"{where}.mode",
            f"the base value is 0: a {axis.mode} change leaves it 0 (use 'absolute' or 'set')",
        )


def _vehicle_axes(spec: SweepSpec, base: Scenario) -> list[AxisPlan]:
    """The coefficient source of a `fossen` base's vehicle; each name one of its file's."""
    axis = spec.vehicle.spread
    if axis is None:
        return []
    known = family_setup(base).vehicle.spread if family_of(base).name == "fossen" else None
    if known is None:
        raise InputError(
            spec.path, "vehicle.spread", "the base's vehicle is not of the fossen family"
        )
    for i, name in enumerate(axis.values or ()):
        if name not in known:
            names = ", ".join(sorted(known))
            raise InputError(spec.path, f"vehicle.spread.values[{i}]", f"no such source ({names})")
    return [AxisPlan("vehicle.spread", "vehicle.spread", ("vehicle", "spread"), axis)]


def _initial_axes(spec: SweepSpec, base: Scenario) -> list[AxisPlan]:
    given = {k: a for k, a in spec.initial if a is not None}
    if not given:
        return []
    s = family_setup(base)
    eta, nu = s.eta0, s.nu0
    state = np.concatenate([eta, nu])
    axes = []
    for key, axis in given.items():
        index, degrees = _INITIAL[key]
        value = math.degrees(state[index]) if degrees else float(state[index])
        _check_nonzero(axis, value, spec.path, f"initial.{key}")
        axes.append(AxisPlan(f"initial.{key}", f"initial.{key}", ("initial", key), axis, value))
    return axes


def _controller_axes(spec: SweepSpec, base: Scenario) -> list[AxisPlan]:
    given = [("Q", k, getattr(spec.controller.Q, k)) for k in Q_KEYS] + [
        ("R", "uT", spec.controller.R.uT)
    ]
    given = [g for g in given if g[2] is not None]
    if not given:
        return []
    if base.controller is None:
        raise InputError(spec.path, "controller", "the base scenario has no [controller]")
    config = load_controller_config(base).config
    axes = []
    for table, key, axis in given:
        where = f"controller.{table}.{key}"
        nominal = float(getattr(getattr(config, table), key))
        _check_nonzero(axis, nominal, spec.path, where)
        plan = AxisPlan(where, where, ("controller", table, key), axis, nominal)
        lo = plan.support()[0]
        if table == "Q" and lo < 0.0:
            raise InputError(spec.path, where, f"can make the weight negative (down to {lo:g})")
        if table == "R" and not lo > 0.0:
            raise InputError(spec.path, where, f"can make R non-positive (down to {lo:g})")
        axes.append(plan)
    return axes


def _surface_axes(spec: SweepSpec) -> list[AxisPlan]:
    return [
        AxisPlan(f"surface.{name}", f"surface.{name}", ("surface", name), axis)
        for name, axis in spec.surface
        if axis is not None
    ]


def _sensor_axes(spec: SweepSpec, base: Scenario) -> list[AxisPlan]:
    """Axes on the base's instruments: `[sensors.<instrument>.<key>]`, each a value of the
    base's `[sensors]` grade (with its overrides) by name; every value its support can reach
    must be one the instrument takes (a noise >= 0, a DVL scale error within +-50%)."""
    if not spec.sensors:
        return []
    base_sensors = loaded_sensors(base)
    values = base_sensors.params.model_dump()
    axes = []
    for instrument, entries in spec.sensors.items():
        if instrument not in INSTRUMENTS:
            known = ", ".join(INSTRUMENTS)
            raise InputError(
                spec.path, f"sensors.{instrument}", f"unknown instrument (known: {known})"
            )
        for key, axis in entries.items():
            where = f"sensors.{instrument}.{key}"
            if key not in values[instrument]:
                raise InputError(spec.path, where, f"unknown key of [sensors.{instrument}]")
            nominal = values[instrument][key]
            if isinstance(nominal, bool) or not isinstance(nominal, (int, float)):
                raise InputError(spec.path, where, "is not a number: it cannot be swept")
            _check_nonzero(axis, float(nominal), spec.path, where)
            plan = AxisPlan(where, where, ("sensors", instrument, key), axis, float(nominal))
            if axis.kind == "choice":
                ends = [float(v) for v in axis.values or () if not isinstance(v, (bool, str))]
            else:
                ends = list(plan.support())
            sc = base.sensors
            for end in ends:
                over = {**sc.overrides, instrument: {**sc.overrides.get(instrument, {}), key: end}}
                try:
                    load_sensors(
                        base.resolve(sc.parameters),
                        sc.grade,
                        overrides=over,
                        overrides_source=spec.path,
                    )
                except InputError as exc:
                    raise InputError(
                        spec.path, where, f"can reach {end:g}, which {exc.detail}"
                    ) from None
            axes.append(plan)
    return axes


# The [navigation] keys a sweep may vary, and whether each is a number.
_NAVIGATION_NUMBERS = ("initial_sd_m", "gate_probability", "dropout_accel_sd_mps2")


def _navigation_axes(spec: SweepSpec, base: Scenario) -> list[AxisPlan]:
    """Axes on the base's `[navigation]` (which must have one): its fixes, dead reckoning and
    the filter's numbers; a number's support must stay valid (>= 0; a gate probability
    inside (0, 1))."""
    given = [(k, a) for k, a in spec.navigation if a is not None]
    if not given:
        return []
    nav = base.navigation
    if nav is None:
        raise InputError(spec.path, "navigation", "the base scenario has no [navigation]")
    axes = []
    for key, axis in given:
        where = f"navigation.{key}"
        nominal = getattr(nav, key)
        plan = AxisPlan(where, where, ("navigation", key), axis, nominal)
        if key in _NAVIGATION_NUMBERS:
            _check_nonzero(axis, float(nominal), spec.path, where)
            if axis.kind == "choice":
                nums = [float(v) for v in axis.values or () if not isinstance(v, (bool, str))]
                if len(nums) != len(axis.values or ()):
                    raise InputError(spec.path, where, "is a number: give numbers")
                lo, hi = min(nums), max(nums)
            else:
                lo, hi = plan.support()
            ok = 0.0 < lo and hi < 1.0 if key == "gate_probability" else lo >= 0.0
            if not ok:
                raise InputError(
                    spec.path, where, f"can leave its range (support [{lo:g}, {hi:g}])"
                )
        axes.append(plan)
    return axes


def _current_axes(spec: SweepSpec, base: Scenario) -> list[AxisPlan]:
    """Axes on the base's `[current]`, given as a speed and a direction: a speed's support
    stays >= 0, a direction's within +-360 deg (the section's bounds)."""
    given = [(k, a) for k, a in spec.current if a is not None]
    if not given:
        return []
    c = base.current
    if c is None or c.speed_mps is None or c.direction_deg is None:
        raise InputError(
            spec.path, "current", "the base scenario has no [current] speed_mps and direction_deg"
        )
    axes = []
    for key, axis in given:
        where = f"current.{key}"
        plan = AxisPlan(where, where, ("current", key), axis, float(getattr(c, key)))
        if axis.kind == "choice":
            nums = [v for v in axis.values or () if isinstance(v, int | float)]
            if len(nums) != len(axis.values or ()) or any(isinstance(v, bool) for v in nums):
                raise InputError(spec.path, where, "is a number: give numbers")
            lo, hi = float(min(nums)), float(max(nums))
        else:
            lo, hi = plan.support()
        ok = lo >= 0.0 if key == "speed_mps" else -360.0 <= lo and hi <= 360.0
        if not ok:
            raise InputError(spec.path, where, f"can leave its range (support [{lo:g}, {hi:g}])")
        axes.append(plan)
    return axes


def _check_masses(spec: SweepSpec, axes: Sequence[AxisPlan], params: dict[str, Any]) -> None:
    """No run may get a non-positive mass or inertia: m, I_x, I_y, I_z, the diagonal of
    M = M_RB + M_A and the rigid-body inertia tensor stay positive (definite) over every
    axis's support. Each is monotone (or affine) in each coefficient, so checking the corners
    of the supports is exact."""
    by_name = {a.name: a for a in axes if a.target[:2] == ("vehicle", "perturbations")}

    def span(section: str, key: str) -> tuple[float, ...]:
        axis = by_name.get(f"{section}.{key}")
        return axis.support() if axis is not None else (float(params[section][key]),)

    def key_of(*names: str) -> str:
        return next((by_name[n].key for n in names if n in by_name), "coefficients")

    for name in ("m", "I_x", "I_y", "I_z"):
        lo = min(span("rigid_body", name))
        if not lo > 0.0:
            raise InputError(
                spec.path,
                key_of(f"rigid_body.{name}"),
                f"the spread can make rigid_body.{name} non-positive (down to {lo:g})",
            )
    rho, length = span("constants", "rho"), span("constants", "l")
    for mass, coeff, power in _M_DIAGONAL:
        corners = itertools.product(
            span("rigid_body", mass), span("added_mass", coeff), rho, length
        )
        worst = min(m - 0.5 * r * ell**power * c for m, c, r, ell in corners)
        if not worst > 0.0:
            raise InputError(
                spec.path,
                key_of(f"added_mass.{coeff}", f"rigid_body.{mass}"),
                f"the spread can make the effective {'mass' if mass == 'm' else 'inertia'} "
                f"{mass} - rho/2 l^{power} {coeff} of M non-positive (down to {worst:g})",
            )
    spans = [span("rigid_body", k) for k in _INERTIA]
    if any(f"rigid_body.{k}" in by_name for k in _INERTIA):
        for ix, iy, iz, ixy, iyz, ixz in itertools.product(*spans):
            tensor = np.array([[ix, -ixy, -ixz], [-ixy, iy, -iyz], [-ixz, -iyz, iz]])
            if not np.linalg.eigvalsh(tensor).min() > 0.0:
                raise InputError(
                    spec.path,
                    key_of(*(f"rigid_body.{k}" for k in _INERTIA)),
                    "the spread can make the inertia tensor (I_x ... I_xz) not positive definite",
                )


def resolve_axes(spec: SweepSpec, base: Scenario) -> list[AxisPlan]:
    """The sweep's axes in order (coefficients, the start, Q and R, surface switches, the
    instruments, the navigation, the current), each with its nominal value from the base; bad
    input is an
    `InputError` naming the key."""
    axes: list[AxisPlan] = []
    if spec.coefficients or spec.pmm is not None:  # the paper's coefficient file's
        params = load_vehicle_for(plant_scenario(base)).params.model_dump()
        axes = _coefficient_axes(spec, params)
        _check_masses(spec, axes, params)
    return (
        axes
        + _vehicle_axes(spec, base)
        + _initial_axes(spec, base)
        + _controller_axes(spec, base)
        + _surface_axes(spec)
        + _sensor_axes(spec, base)
        + _navigation_axes(spec, base)
        + _current_axes(spec, base)
    )
