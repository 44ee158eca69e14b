"""The `fossen` family: Fossen's matrix model (a folder of models/ with a vehicle.toml, the
BlueROV2 Heavy; sim/dynamics/fossen_data.py). Its setup loads the vehicle with the scenario's
coefficient set (`[vehicle] spread`) and refuses what the family does not have (the paper's
coefficient overrides and perturbations, the free surface's effects, a current that varies
in depth or time), each naming its key; its plant is `FossenPlant` on the Python path and
`FossenBatchPlant` (the native plugin `auvsim.fossen`, one model for a batch) on the plugin
path, in the scenario's basin.

The vehicle's actuators are thrusters told a thrust: the commands n_cmd of the controller
protocol are thrusts in N here (the columns T1..TK), saturated at each thruster's curve.
"""

from __future__ import annotations

import functools
import math
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path
from typing import ClassVar

import mujoco
import numpy as np

from sim.dynamics.current import CurrentField, Profile
from sim.dynamics.fossen import ALL_TERMS, FossenTerms
from sim.dynamics.fossen_data import FossenVehicle, load_fossen_vehicle
from sim.errors import InputError
from sim.run.scenario import Scenario
from sim.run.setup import check_initial_pose, current_field, initial_speeds, initial_state_from
from sim.run.vehicle_files import vehicle_files
from sim.world import frames
from sim.world.fossen_batch import FossenBatchPlant, batch_model
from sim.world.fossen_physics import FossenPhysics, thrust_actuators
from sim.world.fossen_plant import FossenPlant
from sim.world.fossen_plugin import add_fossen
from sim.world.plant import Plant
from sim.world.tank import Tank, add_scenery, add_world
from sim.world.vehicle_model import load_spec

__all__ = [
    "FossenSetup",
    "build_plant",
    "design_vehicle",
    "load_fossen_for",
    "scene_for_export",
    "setup",
]
PLUGIN = "auvsim.fossen"

# The [vehicle] keys of the paper's family only (its coefficient file and what edits it).
_PAPER_VEHICLE_KEYS = ("coefficients", "overrides", "perturbations", "roll_bias_deg")
_SURFACE_EFFECTS = ("emergence", "ventilation", "buoyancy", "damping")


@dataclass
class FossenSetup:
    """A `fossen` scenario's vehicle, basin, initial state and water, validated; nothing
    compiled (what sim/run/setup.py::Setup is for the paper's family)."""

    scenario: Scenario
    vehicle: FossenVehicle
    tank: Tank
    terms: FossenTerms
    eta0: np.ndarray
    nu0: np.ndarray
    field: CurrentField | None
    family: ClassVar[str] = "fossen"
    surface_params: ClassVar[None] = None

    @property
    def current(self) -> Profile:
        """The current's depth profile: uniform (the only one the family takes)."""
        return Profile()

    @property
    def thruster_count(self) -> int:
        """K, the vehicle's actuators (its thrusters, or its fins and propellers)."""
        return len(self.vehicle.actuator_names)

    def actuator_columns(self) -> tuple[str, ...]:
        """What its actuators do, one trajectory column each: T1..TK (N) for thrusters told a
        thrust, else each actuator by name: delta_<fin> (rad), n_<propeller> (rev/s)."""
        return self.vehicle.actuator_columns

    def command_limits(self) -> tuple[float, float]:
        """The range of the thrust commands (N): the widest any thruster takes (each still
        saturates at its own curve's). For fins and propellers, the widest of their ranges in
        their units (`vehicle.actuator_limits` has each one's)."""
        return self.vehicle.thrust_range_N

    def surface_model(self, model: mujoco.MjModel) -> None:
        """None: the free surface's effects are the paper's family's."""
        return None


def load_fossen_for(scenario: Scenario, *, nominal: bool = False) -> FossenVehicle:
    """The scenario's `fossen` vehicle with its coefficient set (`[vehicle] spread`, of its
    `spread_sections`), or with the file's own choice (`nominal`: what the controller is
    designed for under `[controller] design_vehicle = "nominal"`)."""
    files = vehicle_files(scenario)
    vs = scenario.vehicle
    if vs.spread_sections is not None and vs.spread is None:
        raise InputError(scenario.path, "vehicle.spread_sections", "needs vehicle.spread")
    stamp = files.data.stat().st_mtime_ns
    if nominal:
        return _loaded(files.data, stamp, None, None)
    if vs.spread is not None:
        known = _loaded(files.data, stamp, None, None).spread
        if vs.spread not in known:
            names = ", ".join(sorted(known)) or "none"
            raise InputError(
                scenario.path, "vehicle.spread", f"the vehicle has no such source ({names})"
            )
    sections = None if vs.spread_sections is None else tuple(vs.spread_sections)
    return _loaded(files.data, stamp, vs.spread, sections)


@functools.lru_cache(maxsize=32)
def _loaded(
    path: Path, stamp: int, spread: str | None, sections: tuple[str, ...] | None
) -> FossenVehicle:
    """`load_fossen_vehicle`, once per version of the file (`stamp`, its modification time)
    and coefficient set: the vehicles of a batch share one loaded (and checked) vehicle,
    which nothing changes (its arrays are read, never written)."""
    return load_fossen_vehicle(path, spread=spread, sections=sections)


def design_vehicle(scenario: Scenario) -> FossenVehicle | None:
    """The vehicle the controller is designed for when it is not the simulated one: the
    file's own choice, for a scenario whose `[vehicle] spread` puts another source's values
    in the water and whose controller knows the nominal vehicle (`design_vehicle =
    "nominal"`, the default, as for the paper's `[vehicle.perturbations]`)."""
    c = scenario.controller
    if c is None or scenario.vehicle.spread is None or c.design_vehicle == "perturbed":
        return None
    return load_fossen_for(scenario, nominal=True)


def _refuse_paper_keys(scenario: Scenario) -> None:
    vs = scenario.vehicle
    for key in _PAPER_VEHICLE_KEYS:
        if key in vs.model_fields_set and getattr(vs, key):
            raise InputError(
                scenario.path, f"vehicle.{key}", "applies to the paper's (jun2005) family only"
            )
    for key in _SURFACE_EFFECTS:
        if getattr(scenario.surface, key):
            raise InputError(
                scenario.path, f"surface.{key}", "applies to the paper's (jun2005) family only"
            )
    c = scenario.current
    if c is not None:
        if c.profile.kind != "uniform":
            raise InputError(
                scenario.path, "current.profile", "a fossen vehicle's current is uniform in depth"
            )
        v = c.variation
        if v is not None and (v.speed_std_mps > 0.0 or v.direction_std_deg > 0.0):
            raise InputError(
                scenario.path, "current.variation", "a fossen vehicle's current is constant"
            )
    if scenario.initial.preset is not None:
        raise InputError(scenario.path, "initial.preset", "a fossen vehicle has no presets")


def setup(scenario: Scenario) -> FossenSetup:
    """Load and check everything a run of a `fossen` scenario needs but its MuJoCo model."""
    _refuse_paper_keys(scenario)
    vehicle = load_fossen_for(scenario)
    _check_initial_thrust(scenario, vehicle)
    eta0, nu0 = initial_state_from(scenario, {})
    return FossenSetup(
        scenario, vehicle, scenario.basin, ALL_TERMS, eta0, nu0, current_field(scenario)
    )


def _check_initial_thrust(scenario: Scenario, vehicle: FossenVehicle) -> None:
    """`[initial] n_rps` and open-loop steps are what the actuators do here, in their units:
    one per actuator, each in its range (a thrust in N within its curve's; a fin's angle in
    rad or a propeller's speed in rev/s within its limits)."""
    given: list[tuple[str, list[float]]] = []
    if scenario.initial.n_rps is not None:
        given.append(("initial.n_rps", scenario.initial.n_rps))
    if scenario.open_loop is not None:
        given += [
            (f"open_loop.steps[{i}].n_rps", s.n_rps) for i, s in enumerate(scenario.open_loop.steps)
        ]
    names, units = vehicle.actuator_names, vehicle.actuator_units
    limits = vehicle.actuator_limits
    K = len(names)
    what, which = ("thrusts", "thrusters") if vehicle.told_thrust else ("values", "actuators")
    for key, values in given:
        if len(values) != K:
            raise InputError(
                scenario.path, key, f"gives {len(values)} {what}; the vehicle has {K} {which}"
            )
        for j, f in enumerate(values):
            (lo, hi), unit = limits[j], units[j]
            if not (math.isfinite(f) and lo <= f <= hi):
                kind = "thruster" if unit == "N" else "actuator"
                raise InputError(
                    scenario.path,
                    f"{key}[{j}]",
                    f"{f:g} {unit} is outside {kind} {names[j]}'s range "
                    f"[{lo:.4g}, {hi:.4g}] {unit}",
                )


def scene_edit(scenario: Scenario) -> Callable[[mujoco.MjSpec], None]:
    """What the vehicle's MJCF gets for a run of `scenario`: its basin (or open water), the
    scenery, the run's physics time step."""

    def edit(spec: mujoco.MjSpec) -> None:
        add_world(spec, scenario.basin)
        add_scenery(spec, scenario.basin)
        spec.option.timestep = scenario.run.dt_s

    return edit


def scene_for_export(scenario: Scenario) -> mujoco.MjSpec:
    """The scenario's complete scene with the native plugin `auvsim.fossen` configured in it
    (the vehicle, its thrust actuators, the basin, the scenery), its initial state the
    keyframe `initial` (pose, velocity and the initial thrusts it gives, else 0): a spec that
    plain MuJoCo simulates once the plugin library is loaded. Still water: the current is an
    input (userdata), zero in the file."""
    s = setup(scenario)
    spec = load_spec(s.vehicle.mjcf_path)
    thrust_actuators(spec, s.vehicle)
    scene_edit(scenario)(spec)
    add_fossen(spec, s.vehicle, terms=s.terms)
    qpos = frames.qpos_from_eta(s.eta0)
    R_mj = frames.rotation_mj_from_quat(qpos[3:7])
    f0 = initial_speeds([s], s.thruster_count)
    # each actuator's control in the model's order: the thrusters' are on their sites
    ctrl = np.zeros(len(spec.actuators))
    on_site = {a.target: i for i, a in enumerate(spec.actuators)}
    for site, f in zip(s.vehicle.actuator_sites, f0[0], strict=True):
        ctrl[on_site[site]] = f
    spec.add_key(
        name="initial",
        qpos=qpos.tolist(),
        qvel=frames.qvel_from_nu(s.nu0, R_mj).tolist(),
        ctrl=ctrl.tolist(),
    )
    return spec


def build_plant(kind: str, setups: list[FossenSetup]) -> tuple[Plant, mujoco.MjModel]:
    """The plant of a batch of `fossen` vehicles, placed: one `FossenPhysics` each on the
    Python path, one plugin model for all of them on the plugin path (their coefficients
    per-simulation fields)."""
    # `[initial] n_rps` are thrusts here (N), one per thruster, zero where none is given
    f0 = initial_speeds(setups, setups[0].thruster_count)
    given = np.array([s.scenario.initial.n_rps is not None for s in setups])
    if kind == "python":
        physics = []
        for s in setups:
            ph = FossenPhysics.from_vehicle(s.vehicle, terms=s.terms, edit=scene_edit(s.scenario))
            check_initial_pose(s.scenario, ph.model, s.tank, s.eta0)
            physics.append(ph)
        plant: FossenPlant | FossenBatchPlant = FossenPlant(physics)
        model = physics[0].model
    else:
        mjcf = {str(s.vehicle.mjcf_path) for s in setups}
        if len(mjcf) != 1:
            raise ValueError("a batch's vehicles must share the MJCF")
        first = setups[0]
        model = batch_model(first.vehicle, terms=first.terms, edit=scene_edit(first.scenario))
        scratch = mujoco.MjData(model)
        for s in setups:
            check_initial_pose(s.scenario, model, s.tank, s.eta0, scratch=scratch)
        plant = FossenBatchPlant(model, [s.vehicle for s in setups])
    qpos = np.array([frames.qpos_from_eta(s.eta0) for s in setups])
    R_mj = frames.rotation_mj_from_quat(qpos[:, 3:7])
    qvel = np.array([frames.qvel_from_nu(s.nu0, R) for s, R in zip(setups, R_mj, strict=True)])
    plant.set_joint_state(qpos, qvel)
    if given.any():
        plant.set_thrusts(f0, given)
    return plant, model
