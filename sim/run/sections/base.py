"""What the sections of the scenario's schema share (sim/run/scenario.py composes them from
sim/run/sections/registry.py): what a section is (`Section`), the strict table, the number
types with the limits they hold, and the checks of times and depths that several sections'
cross-checks make."""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path
from typing import Annotated, Any

from pydantic import BaseModel, ConfigDict, Field

from sim.errors import InputError
from sim.tomlfile import within
from sim.world.tank import MAX_EXTENT_M, Tank

# Times on the control grid are compared with this slack (s): TOML decimals are not exact.
TIME_SLACK_S = 1e-9

# TOML has real types: a number is not accepted as a string, nor a bool as a number.
Finite = Annotated[float, Field(allow_inf_nan=False, strict=True)]
NonNegative = Annotated[float, Field(ge=0.0, allow_inf_nan=False, strict=True)]
Positive = Annotated[float, Field(gt=0.0, allow_inf_nan=False, strict=True)]
# The most thrusters a vehicle may have (decision: beyond any vehicle of the field, a bound
# that stops a typo at the schema); a vehicle's own count is held when the run is built
# (sim/run/feasibility.py, sim/run/setup.py::fault_schedule_for).
MAX_THRUSTERS = 64
# One value per thruster (propeller speeds): as many as the vehicle has, checked against it.
PerThruster = Annotated[list[Finite], Field(min_length=1, max_length=MAX_THRUSTERS)]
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


class Table(BaseModel):
    """A table of the scenario file: unknown keys are errors, values are frozen once parsed."""

    model_config = ConfigDict(extra="forbid", frozen=True, allow_inf_nan=False)


def check_on_grid(t: float, dt: float, path: Path, key: str, grid: str) -> None:
    """`t` (the value of `key`) a whole multiple of the period `dt` (the key `grid`)."""
    k = t / dt
    if abs(k - round(k)) > TIME_SLACK_S / dt:
        raise InputError(path, key, f"{t} is not a whole multiple of {grid} = {dt}")


def check_in_water(depth: float, tank: Tank, path: Path, key: str) -> None:
    """A depth command (the value of `key`) below the surface and above the basin's floor."""
    if tank.is_basin and depth >= tank.floor_z_m:
        raise InputError(
            path, key, f"{depth} m is at or below the basin floor (Z = {tank.floor_z_m:g} m)"
        )
    if depth <= tank.surface_z_m:
        raise InputError(
            path, key, f"{depth} m is above the water surface (Z = {tank.surface_z_m:g} m)"
        )


# A section's `default` when the file must give it.
REQUIRED: Any = ...


@dataclass(frozen=True)
class Section:
    """One section of the scenario's schema, as its module declares it (`SECTION`) and
    sim/run/sections/registry.py lists it: the scenario composes these and names none.

    `key`: its key in the file; `annotation` and `default`: its value's type and default, as
    a pydantic field has them (`REQUIRED`: the file must give it). `check(sc, path, tank)`:
    its checks that span the scenario, each error naming its key. `paths`: its keys whose
    value is a path relative to the scenario file. `driver`: it is one of what drives the run
    (a scenario gives exactly one). Two hooks, where a section has more to say:
    `rebase(value, table, folder)` is its table with the relative paths that `paths` cannot
    name made absolute (a Python controller's entry, "FILE.py:NAME"), from its parsed `value`;
    `past_end(own, merged, duration_s, where, name)` is what a variant that shortens its base's
    run to `duration_s` keeps of its merged table `merged` (its own file's is `own`, None if it
    gives none), with what it left out, each said (`where`: the base file's name; `name`: the
    section's name in the file, its key or its alias). `alias`:
    another name of the section in the file."""

    key: str
    annotation: Any
    default: Any = REQUIRED
    check: Callable[[Any, Path, Tank], None] | None = None
    paths: tuple[str, ...] = ()
    driver: bool = False
    rebase: Callable[[Any, dict[str, Any], Path], dict[str, Any]] | None = None
    past_end: Callable[[Any, Any, float, str, str], tuple[Any, list[str]]] | None = None
    # Another name the file may give the section under (never both): the scenario records
    # which it was (`Scenario.given_as`), and what reports the section names it so.
    alias: str | None = None
