"""Vehicle families: what a run of a vehicle of each force-law family needs of it, registered
in one place so that the loop (sim/run/loop.py) names none.

A family is its vehicle files (found from `[vehicle] model`: `vehicle_files`), its `setup`
(the vehicle loaded with the scenario's choices, its initial state, its water: a `Setup`-like
object with `family`, `vehicle`, `tank`, `terms`, `eta0`, `nu0`, `field`, `current`,
`command_limits()`, `actuator_columns()` (the trajectory's columns of what its actuators do:
n1..nK, T1..TK, or each by name) and `surface_model(model)`) and its
`build_plant(kind, setups)` (the plant on the Python or the plugin path and the compiled
model). `jun2005` is the paper's law (DUSAUV: an MJCF and its coefficient file); `fossen` is
Fossen's matrix model (a folder of models/ with a vehicle.toml: the BlueROV2 Heavy, the
REMUS 100).
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from dataclasses import dataclass
from typing import Any

import mujoco

from sim.run.families import fossen, jun2005
from sim.run.scenario import Scenario
from sim.run.vehicle_files import VehicleFiles, vehicle_files
from sim.world.plant import Plant


@dataclass(frozen=True)
class Family:
    """One force-law family's pieces (module docstring)."""

    name: str
    setup: Callable[[Scenario], Any]
    build_plant: Callable[[str, list[Any]], tuple[Plant, mujoco.MjModel]]
    # The vehicle a scenario's controller is designed for when it is not the simulated one.
    design_vehicle: Callable[[Scenario], Any]
    # The scenario's complete scene with the family's native plugin in it (`auvsim
    # export-mjcf`, `auvsim mjview`), and that plugin's name.
    scene_for_export: Callable[[Scenario], mujoco.MjSpec]
    plugin: str


FAMILIES: dict[str, Family] = {
    f.name: f
    for f in (
        Family(
            "jun2005",
            jun2005.setup,
            jun2005.build_plant,
            jun2005.design_vehicle,
            jun2005.scene_for_export,
            jun2005.PLUGIN,
        ),
        Family(
            "fossen",
            fossen.setup,
            fossen.build_plant,
            fossen.design_vehicle,
            fossen.scene_for_export,
            fossen.PLUGIN,
        ),
    )
}


def family_of(scenario: Scenario) -> Family:
    """The family of the scenario's vehicle."""
    return FAMILIES[vehicle_files(scenario).family]


def design_vehicle(scenario: Scenario) -> Any:
    """The vehicle the scenario's controller is designed for, when it is not the simulated
    one (None: the simulated vehicle's own)."""
    return family_of(scenario).design_vehicle(scenario)


def scene_for_export(scenario: Scenario) -> mujoco.MjSpec:
    """The scenario's complete scene with its family's native plugin configured in it, its
    initial state the keyframe `initial`."""
    return family_of(scenario).scene_for_export(scenario)


def setup(scenario: Scenario) -> Any:
    """Everything a run of `scenario` needs but its MuJoCo model, as its family loads it."""
    return family_of(scenario).setup(scenario)


def build_plant(kind: str, setups: Sequence[Any]) -> tuple[Plant, mujoco.MjModel]:
    """The plant of a batch (whose vehicles share a family), its vehicles placed."""
    names = {s.family for s in setups}
    if len(names) != 1:
        raise ValueError(f"a batch's vehicles must share a force-law family; got {sorted(names)}")
    return FAMILIES[names.pop()].build_plant(kind, list(setups))


__all__ = [
    "FAMILIES",
    "Family",
    "VehicleFiles",
    "build_plant",
    "design_vehicle",
    "family_of",
    "scene_for_export",
    "setup",
]
