"""What a run needs before its loop, built once and checked.

`setup(scenario)`: the vehicle's coefficients with the scenario's overrides, the commands it
can follow, the physics switches, the surface laws, the current's field (`current_field`, built
once here and handed to the physics and the water part), the initial state (no MuJoCo yet). The
MuJoCo models: `build_plugin_model` (the native path, one model for a batch) and
`build_physics` (the Python path's `AUVPhysics`), with the scenario's basin written into them;
`check_initial_pose` holds the initial pose against the basin (bad input naming the key).
`prepare(scenario)` is the Python path's physics placed at the initial pose, for the static
check and for tests that step the vehicle by hand.
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from typing import Any, ClassVar

import mujoco
import numpy as np

from sim.dynamics.current import Change, CurrentField, Profile, Variation, polar_velocity
from sim.dynamics.faults import Fault, FaultSchedule, schedule_from_faults
from sim.dynamics.hydro import Terms
from sim.dynamics.kinematics import rotation_ned
from sim.dynamics.surface import (
    LoadedSurfaceParams,
    SurfaceModel,
    capsule_top_and_bottom,
    load_surface_params,
)
from sim.dynamics.vehicle import Vehicle, load_vehicle, roll_trim_y_G
from sim.errors import InputError, one_line
from sim.run.feasibility import check_commands
from sim.run.instruments import InstrumentModel, LoadedSensors, instrument_model, load_sensors
from sim.run.result import STATE_COLUMNS, thruster_columns
from sim.run.scenario import Scenario
from sim.run.sections.current import CurrentSection
from sim.run.vehicle_files import vehicle_files
from sim.tomlfile import derived
from sim.world import frames, plugin
from sim.world.clearance import Margins, distances_at
from sim.world.plant import per_simulation_inertia
from sim.world.python_physics import AUVPhysics
from sim.world.scene import scene_spec
from sim.world.tank import BASIN_GEOMS, Tank
from sim.world.vehicle_model import FreeSurface, hull_capsule, surface_model

_NS_WALLS = ("basin_wall_south", "basin_wall_north")


def load_vehicle_for(scenario: Scenario) -> Vehicle:
    """The coefficient file with the scenario's overrides (and roll bias) applied."""
    vs = scenario.vehicle
    vehicle = load_vehicle(
        vehicle_files(scenario).data,
        overrides=vs.overrides,
        overrides_source=scenario.path,
    )
    if vs.roll_bias_deg is not None:
        if "y_G" in vs.overrides.get("rigid_body", {}):
            raise InputError(
                scenario.path, "vehicle.roll_bias_deg", "conflicts with overrides.rigid_body.y_G"
            )
        y_G = roll_trim_y_G(vehicle.params, vs.roll_bias_deg)
        try:  # a y_G so far off the axis that the inertia is no rigid body's
            base = vehicle.params
            params = derived((base,), ("y_G", y_G), lambda: base.replace("rigid_body", y_G=y_G))
        except ValueError as exc:
            key, why = "vehicle.roll_bias_deg", f"y_G = {y_G:.4g} m: {exc}"
            raise InputError(scenario.path, key, why) from None
        provenance = {
            **vehicle.provenance,
            "rigid_body.y_G": f"derived: static roll equilibrium at roll_bias_deg = "
            f"{vs.roll_bias_deg} (section 5), {scenario.path}",
        }
        vehicle = Vehicle(params=params, provenance=provenance, path=vehicle.path)
    return vehicle


def margins_of(scenario: Scenario) -> Margins:
    """The scenario's `[checks]` margins."""
    c = scenario.checks
    return Margins(
        wall_m=c.wall_m, floor_m=c.floor_m, surface_m=c.surface_m, surface_from_s=c.surface_from_s
    )


def load_surface_for(scenario: Scenario) -> LoadedSurfaceParams:
    """The surface-effects file with the scenario's `[surface.overrides]` applied."""
    s = scenario.surface
    return load_surface_params(
        scenario.resolve(s.parameters), overrides=s.overrides, overrides_source=scenario.path
    )


def field_of(section: CurrentSection) -> CurrentField:
    """The current field of a validated `[current]` section."""
    down = section.down_mps or 0.0
    if section.speed_mps is not None and section.direction_deg is not None:
        velocity = polar_velocity(section.speed_mps, math.radians(section.direction_deg), down)
    else:
        velocity = (section.north_mps or 0.0, section.east_mps or 0.0, down)
    p = section.profile
    if p.kind == "linear":
        assert p.shear_per_m is not None and p.z_ref_m is not None
        profile = Profile("linear", shear_per_m=p.shear_per_m, z_ref_m=p.z_ref_m)
    elif p.kind == "table":
        assert p.depths_m is not None and p.factors is not None
        profile = Profile("table", depths_m=tuple(p.depths_m), factors=tuple(p.factors))
    else:
        profile = Profile()
    v = section.variation
    variation = None
    if v is not None and (v.speed_std_mps > 0.0 or v.direction_std_deg > 0.0):
        variation = Variation(
            speed_std_mps=v.speed_std_mps,
            speed_tau_s=v.speed_tau_s,
            direction_std_rad=math.radians(v.direction_std_deg),
            direction_tau_s=v.direction_tau_s,
            seed=v.seed,
        )
    changes = tuple(
        Change(c.t_s, c.speed_mps, math.radians(c.direction_deg), c.tau_s) for c in section.changes
    )
    return CurrentField(
        velocity_ned=velocity, profile=profile, variation=variation, changes=changes
    )


def current_field(scenario: Scenario) -> CurrentField | None:
    """The scenario's current field, None in still water (no `[current]`). A run builds it
    once, in `setup` (`Setup.field`)."""
    return None if scenario.current is None else field_of(scenario.current)


def profile_of(current: CurrentField | None) -> Profile:
    """The depth profile the physics is built with: the field's, uniform in still water."""
    return Profile() if current is None else current.profile


def terms_for(scenario: Scenario, vehicle: Vehicle) -> Terms:
    """The physics switches of a scenario: the paper's terms, the vehicle file's C_A option and
    the scenario's `[surface]` effects."""
    s = scenario.surface
    return Terms(
        added_mass_coriolis=vehicle.params.options.added_mass_coriolis,
        emergence=s.emergence,
        ventilation=s.ventilation,
        buoyancy=s.buoyancy,
        surface_damping=s.damping,
    )


def free_surface_for(scenario: Scenario, surface: LoadedSurfaceParams) -> FreeSurface:
    """Where the scenario's free surface is, with the surface laws' parameters."""
    return FreeSurface(surface_z_m=scenario.basin.surface_z_m, params=surface.params)


def build_physics(
    scenario: Scenario,
    vehicle: Vehicle | None = None,
    *,
    surface: LoadedSurfaceParams | None = None,
    current: Profile | None = None,
) -> AUVPhysics:
    """The Python path's MuJoCo model of the scenario: the vehicle's MJCF with the coefficient
    file and the scenario's basin (or open water) written into it, its surface effects and
    its current's depth profile `current` (default: the scenario's; a run passes its
    `Setup.current`), whose inputs the runner sets per sample."""
    vehicle = vehicle or load_vehicle_for(scenario)
    surface = surface or load_surface_for(scenario)
    if current is None:
        current = profile_of(current_field(scenario))
    xml = vehicle_files(scenario).mjcf
    physics = AUVPhysics.from_spec(
        scene_spec(xml, vehicle, scenario.basin),
        vehicle,
        terms=terms_for(scenario, vehicle),
        surface=free_surface_for(scenario, surface),
        current=current,
        source=xml,
    )
    physics.model.opt.timestep = scenario.run.dt_s
    return physics


def scene_with_plugin(
    scenario: Scenario,
    vehicle: Vehicle,
    surface: LoadedSurfaceParams,
    *,
    current: Profile | None = None,
) -> mujoco.MjSpec:
    """The scenario's complete scene (vehicle, basin, scenery) with the native force law
    configured in it: a spec that plain MuJoCo simulates. The current's depth profile
    (`current`, default: the scenario's) is in its numerics; its base velocity is an input
    (userdata), which a run sets per sample and an exported scene leaves at zero (still
    water)."""
    if current is None:
        current = profile_of(current_field(scenario))
    xml = vehicle_files(scenario).mjcf
    spec = scene_spec(xml, vehicle, scenario.basin)
    plugin.add_hydrodynamics(
        spec,
        vehicle.params,
        terms=terms_for(scenario, vehicle),
        surface=free_surface_for(scenario, surface),
        current=current,
    )
    spec.option.timestep = scenario.run.dt_s
    return spec


def scene_for_export(scenario: Scenario) -> mujoco.MjSpec:
    """`scene_with_plugin` for the scenario's own vehicle, with its initial state as the
    keyframe `initial` (pose, velocity and the first propeller speeds it gives, else 0)."""
    s = setup(scenario)
    spec = scene_with_plugin(scenario, s.vehicle, s.surface_params, current=s.current)
    qpos = frames.qpos_from_eta(s.eta0)
    R_mj = frames.rotation_mj_from_quat(qpos[3:7])
    n0 = scenario.initial.n_rps
    if n0 is None and scenario.open_loop is not None:
        n0 = scenario.open_loop.steps[0].n_rps
    spec.add_key(
        name="initial",
        qpos=qpos.tolist(),
        qvel=frames.qvel_from_nu(s.nu0, R_mj).tolist(),
        ctrl=list(n0) if n0 is not None else [0.0] * s.vehicle.params.thrust.count,
    )
    return spec


def build_plugin_model(
    scenario: Scenario,
    vehicle: Vehicle,
    surface: LoadedSurfaceParams,
    *,
    current: Profile | None = None,
) -> mujoco.MjModel:
    """`scene_with_plugin`, compiled for a batch whose vehicles may differ in inertia."""
    spec = scene_with_plugin(scenario, vehicle, surface, current=current)
    per_simulation_inertia(spec)
    try:
        return spec.compile()
    except ValueError as exc:  # the plugin's own validation of its configuration
        raise InputError(vehicle_files(scenario).mjcf, None, one_line(exc)) from None


def initial_state(scenario: Scenario, vehicle: Vehicle) -> tuple[np.ndarray, np.ndarray]:
    """(eta0, nu0) from the preset and the scenario's per-key values."""
    return initial_state_from(scenario, vehicle.params.initial_states)


def initial_state_from(
    scenario: Scenario, presets: Mapping[str, Any]
) -> tuple[np.ndarray, np.ndarray]:
    """(eta0, nu0) from the preset of `presets` the scenario names and its per-key values."""
    ini = scenario.initial
    base = dict.fromkeys(STATE_COLUMNS, 0.0)
    if ini.preset is not None:
        if ini.preset not in presets:
            known = ", ".join(sorted(presets)) or "none"
            raise InputError(scenario.path, "initial.preset", f"unknown preset (known: {known})")
        p = presets[ini.preset]
        base.update(
            x=p.x,
            y=p.y,
            z=p.z,
            u=p.u,
            v=p.v,
            w=p.w,
            p=p.p,
            q=p.q,
            r=p.r,
            phi=math.radians(p.phi),
            theta=math.radians(p.theta),
            psi=math.radians(p.psi),
        )
    for key, name in (
        ("x_m", "x"),
        ("y_m", "y"),
        ("z_m", "z"),
        ("u_mps", "u"),
        ("v_mps", "v"),
        ("w_mps", "w"),
        ("p_radps", "p"),
        ("q_radps", "q"),
        ("r_radps", "r"),
    ):
        value = getattr(ini, key)
        if value is not None:
            base[name] = value
    for key, name in (("phi_deg", "phi"), ("theta_deg", "theta"), ("psi_deg", "psi")):
        value = getattr(ini, key)
        if value is not None:
            base[name] = math.radians(value)
    state = np.array([base[c] for c in STATE_COLUMNS])
    return state[:6], state[6:]


def check_initial_pose(
    scenario: Scenario,
    model: mujoco.MjModel,
    tank: Tank,
    eta0: np.ndarray,
    *,
    scratch: mujoco.MjData | None = None,
) -> None:
    """Bad input (`InputError` naming the key) if the initial position is outside the basin,
    the hull intersects a wall or the floor (MuJoCo's signed distance below zero), or the
    hull is entirely out of the water. `model` is any compiled model of the scenario's scene."""
    x, y, z = (float(v) for v in eta0[:3])
    ini = scenario.initial

    def key(name: str) -> str:
        given = getattr(ini, name) is not None
        return f"initial.{name}" if given or ini.preset is None else "initial.preset"

    if tank.is_basin:
        for value, lo, hi, name, axis in (
            (x, tank.north_min_m, tank.north_max_m, "x_m", "x"),
            (y, tank.east_min_m, tank.east_max_m, "y_m", "y"),
        ):
            if not lo < value < hi:
                raise InputError(
                    scenario.path,
                    key(name),
                    f"the initial position ({axis} = {value:g} m) is outside the basin "
                    f"({axis} in [{lo:g}, {hi:g}] m)",
                )
        if not z < tank.floor_z_m:
            raise InputError(
                scenario.path,
                key("z_m"),
                f"the initial depth Z = {z:g} m is below the basin floor "
                f"(Z = {tank.floor_z_m:g} m)",
            )
    capsule = hull_capsule(model)
    down = rotation_ned(*eta0[3:6])[2]
    _, bottom = capsule_top_and_bottom(
        capsule, down, z + float(down @ capsule.centre) - tank.surface_z_m
    )
    if bottom <= 0.0:
        raise InputError(scenario.path, key("z_m"), "the hull is entirely above the water surface")
    present = [n for n in BASIN_GEOMS if mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_GEOM, n) >= 0]
    dist = distances_at(model, eta0, present, scratch=scratch)
    for name in present:
        value, _ = dist[name]
        if value < 0.0:
            coord = "z_m" if name == "basin_floor" else ("x_m" if name in _NS_WALLS else "y_m")
            raise InputError(
                scenario.path,
                key(coord),
                f"the hull intersects the {BASIN_GEOMS[name]} ({name}) by {-value:.3f} m "
                f"at the initial pose",
            )


def initial_speeds(setups: list[Setup], thrusters: int) -> np.ndarray:
    """(N, K) each vehicle's `[initial] n_rps`, zero where a scenario gives none (its count,
    K, is checked with the vehicle: sim/run/feasibility.py)."""
    n0 = np.zeros((len(setups), thrusters))
    for i, s in enumerate(setups):
        if s.scenario.initial.n_rps is not None:
            n0[i] = s.scenario.initial.n_rps
    return n0


@dataclass
class Setup:
    """A scenario's vehicle, surface effects, current and initial state, validated; nothing
    compiled. `field` is the scenario's current field (None in still water), built once: the
    physics takes its depth profile (`current`), the water part the field itself."""

    scenario: Scenario
    vehicle: Vehicle
    tank: Tank
    terms: Terms
    surface_params: LoadedSurfaceParams
    eta0: np.ndarray
    nu0: np.ndarray
    field: CurrentField | None
    # The force-law family (sim/run/families/): the paper's.
    family: ClassVar[str] = "jun2005"

    def command_limits(self) -> tuple[float, float]:
        """The range of what the controller commands each thruster: the propeller speeds
        [n_min, n_max] (rev/s)."""
        t = self.vehicle.params.thrust
        return t.n_min, t.n_max

    @property
    def thruster_count(self) -> int:
        return self.vehicle.params.thrust.count

    def actuator_columns(self) -> tuple[str, ...]:
        """What its thrusters do, one trajectory column each: the propeller speeds n1..nK."""
        return thruster_columns("n", self.thruster_count)

    def surface_model(self, model: mujoco.MjModel) -> SurfaceModel | None:
        """The surface-effects hook on `model` (None with every effect off)."""
        return surface_model(model, self.vehicle.params, self.terms, self.free_surface)

    @property
    def free_surface(self) -> FreeSurface:
        return free_surface_for(self.scenario, self.surface_params)

    @property
    def current(self) -> Profile:
        """The current's depth profile (uniform without a `[current]`)."""
        return profile_of(self.field)


def setup(scenario: Scenario) -> Setup:
    """Load and check everything a run of `scenario` needs but its MuJoCo model."""
    vehicle = load_vehicle_for(scenario)
    check_commands(scenario, vehicle)
    surface = load_surface_for(scenario)
    eta0, nu0 = initial_state(scenario, vehicle)
    terms = terms_for(scenario, vehicle)
    return Setup(
        scenario, vehicle, scenario.basin, terms, surface, eta0, nu0, current_field(scenario)
    )


@dataclass
class Prepared:
    """A scenario's vehicle on the Python path, placed at its initial state (`prepare`)."""

    scenario: Scenario
    vehicle: Vehicle
    tank: Tank
    physics: AUVPhysics
    eta0: np.ndarray
    nu0: np.ndarray
    surface_params: LoadedSurfaceParams

    @property
    def surface(self) -> SurfaceModel | None:
        """The surface-effects hook the physics was given (None with every effect off)."""
        return self.physics.surface


def prepare(scenario: Scenario) -> Prepared:
    """Build the scenario's vehicle, basin and surface effects on the Python path, check the
    initial pose against the basin (an `InputError` naming the key) and place the vehicle
    there."""
    s = setup(scenario)
    physics = build_physics(scenario, s.vehicle, surface=s.surface_params, current=s.current)
    check_initial_pose(scenario, physics.model, scenario.basin, s.eta0)
    n0 = scenario.initial.n_rps
    physics.set_state(s.eta0, s.nu0, n=None if n0 is None else np.asarray(n0, dtype=float))
    return Prepared(scenario, s.vehicle, scenario.basin, physics, s.eta0, s.nu0, s.surface_params)


def fault_schedule_for(
    scenarios: list[Scenario],
    vehicles: list[Vehicle],
    *,
    limits: Sequence[tuple[float, float, int]] | None = None,
) -> FaultSchedule | None:
    """The `[[faults]]` of every vehicle as one schedule (None when no vehicle has any); a
    speed outside a vehicle's propeller range is an `InputError` naming the key. `limits`:
    each vehicle's command range and thruster count (lo, hi, K), for a vehicle of any family
    (default: the paper's vehicles' propeller ranges)."""
    if not any(sc.faults for sc in scenarios):
        return None
    if limits is None:
        limits = [
            (v.params.thrust.n_min, v.params.thrust.n_max, v.params.thrust.count) for v in vehicles
        ]
    ranges = {(lo, hi) for lo, hi, _ in limits}
    if len(ranges) > 1:
        raise ValueError("a batch with [[faults]] must share the propeller range")
    n_min, n_max = ranges.pop()
    counts = {k for _, _, k in limits}
    if len(counts) > 1:
        raise ValueError("a batch with [[faults]] must share the thruster count")
    thrusters = counts.pop()
    per_vehicle = []
    for sc in scenarios:
        rng = f"the propeller range [{n_min:g}, {n_max:g}] rev/s"
        for i, f in enumerate(sc.faults):
            key = f"faults[{i}]"
            if f.thruster > thrusters:
                raise InputError(
                    sc.path, f"{key}.thruster", f"the vehicle has {thrusters} thrusters"
                )
            if f.n_rps is not None and not n_min <= f.n_rps <= n_max:
                raise InputError(sc.path, f"{key}.n_rps", f"{f.n_rps} is outside {rng}")
            for name in ("n_min_rps", "n_max_rps"):
                value = getattr(f, name)
                if value is not None and not n_min <= value <= n_max:
                    raise InputError(sc.path, f"{key}.{name}", f"{value} is outside {rng}")
        per_vehicle.append([Fault(**f.model_dump()) for f in sc.faults])
    return schedule_from_faults(per_vehicle, n_min=n_min, n_max=n_max, thrusters=thrusters)


def loaded_sensors(scenario: Scenario) -> LoadedSensors:
    """The scenario's `[sensors]`: its grade of the sensors file with its overrides."""
    sc = scenario.sensors
    return load_sensors(
        scenario.resolve(sc.parameters),
        sc.grade,
        overrides=sc.overrides,
        overrides_source=scenario.path,
    )


def instrument_models(
    scenarios: list[Scenario],
) -> tuple[list[LoadedSensors], list[InstrumentModel]]:
    """Each scenario's sensors and their instrument model at the control sample."""
    dt = scenarios[0].run.control_dt_s
    loaded = [loaded_sensors(sc) for sc in scenarios]
    models = [
        instrument_model(ls.params, dt_s=dt, dvl_dropouts_s=sc.sensors.dvl_dropouts_s)
        for ls, sc in zip(loaded, scenarios, strict=True)
    ]
    return loaded, models
