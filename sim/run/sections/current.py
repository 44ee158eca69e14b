"""`[current]`: the water's velocity, its depth profile and its variation in time
(sim/dynamics/current.py, docs/scenarios.md)."""

from __future__ import annotations

from pathlib import Path
from typing import Literal, Protocol

from pydantic import Field

from sim.errors import InputError
from sim.run.sections.base import Finite, NonNegative, Positive, Section, Table
from sim.world.tank import Tank


class CurrentProfileSection(Table):
    """The current's depth profile: c(z, t) = f(z) b(t) (sim/dynamics/current.py).

    uniform: f = 1. linear: f = 1 + shear_per_m (z - z_ref_m), z the NED depth (m, the depth
    sensor's datum). table: f piecewise linear through `factors` at `depths_m` (increasing),
    constant beyond the first and last depth. The keys of the other kinds are errors."""

    kind: Literal["uniform", "linear", "table"] = "uniform"
    shear_per_m: Finite | None = None
    z_ref_m: Finite | None = None
    depths_m: list[Finite] | None = None
    factors: list[Finite] | None = None


class CurrentVariationSection(Table):
    """First-order Gauss-Markov variation of the current's horizontal speed and direction:
    each deviation from the given value (at which it starts) has a time constant and a
    stationary standard deviation; a standard deviation of 0 (the default) is no variation.
    Drawn from its own generator, seeded by `seed`."""

    speed_std_mps: NonNegative = 0.0
    speed_tau_s: Positive | None = None
    direction_std_deg: NonNegative = Field(default=0.0, le=180.0)
    direction_tau_s: Positive | None = None
    seed: int = Field(default=0, ge=0, strict=True)


class CurrentChangeSection(Table):
    """A scheduled change of the current (sim/dynamics/current.py::Change): from `t_s` its
    speed and direction approach these with the time constant `tau_s` (0: at once)."""

    t_s: NonNegative
    speed_mps: NonNegative
    direction_deg: Finite = Field(ge=-360.0, le=360.0)
    tau_s: NonNegative = 0.0


class CurrentSection(Table):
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
    changes: list[CurrentChangeSection] = Field(default_factory=list)


class Reads(Protocol):
    """What `check` reads of the scenario (sim/run/scenario.py::Scenario, which composes the
    sections and so is not imported here)."""

    current: CurrentSection | None


def check(sc: Reads, path: Path, tank: Tank) -> None:
    """One form of the horizontal current (polar or components, each whole), the keys of the
    profile's kind, an increasing table, and a time constant for each variation."""
    c = sc.current
    if c is None:
        return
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
    for i in range(1, len(c.changes)):
        if not c.changes[i].t_s > c.changes[i - 1].t_s:
            raise InputError(path, f"current.changes[{i}].t_s", "changes must come in time order")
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


SECTION = Section("current", CurrentSection | None, None, check=check)
