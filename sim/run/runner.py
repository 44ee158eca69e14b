"""Running scenarios headless: `run_batch` runs N vehicles at once and returns a `RunResult`
each; `run_scenario` is a batch of one (one runner, not two).

The loop is the paper's: every control sample (0.1 s) the driver reads every vehicle's sensors
and sets its four propeller commands, which hold (zero-order hold) over the sample's physics
steps. The plant (sim/world/plant.py) advances all vehicles by a whole sample in one call and
returns every step's state; the clearances to the basin, the contact events and the divergence
check come from those records, vectorised (sim/world/clearance.py). One trajectory row per
sample, in the paper's frames and SI units.
"""

from __future__ import annotations

import time
from collections.abc import Callable, Sequence
from dataclasses import dataclass

import mujoco
import numpy as np

from controllers.reconfigure import describe
from sim.dynamics.faults import FaultSchedule, apply_faults, fault_events
from sim.dynamics.kinematics import rotation_ned
from sim.dynamics.vehicle import Vehicle
from sim.run.current import Currents
from sim.run.drivers import Driver, fault_schedule_for, make_driver
from sim.run.paper_checks import evaluate_all
from sim.run.perturbed import design_vehicle, plant_scenario
from sim.run.prepare import (
    Setup,
    build_physics,
    build_plugin_model,
    check_initial_pose,
    load_vehicle_for,
    margins_of,
    setup,
)
from sim.run.result import BASE_COLUMNS, SURFACE_COLUMNS, RunResult
from sim.run.scenario import Scenario
from sim.world import frames
from sim.world.clearance import ClearanceTracker
from sim.world.plant import Plant, PluginPlant, PluginVehicle, PythonPlant, Steps
from sim.world.vehicle_model import (
    SensorReadings,
    VehicleGeometry,
    hull_capsule,
    readings_from_sensordata,
    sensor_slices,
    surface_model,
    vehicle_geometry,
)

# How many vehicle-samples of physics steps the clearance tracker takes at a time: enough
# that numpy's per-call cost vanishes, few enough to stay small in memory (about 10 MB).
_TRACK_CHUNK_VEHICLE_SAMPLES = 4096


@dataclass
class _Grid:
    """The time grid every vehicle of a batch shares."""

    dt_s: float
    control_dt_s: float
    samples: int
    substeps: int


def _grid(scenarios: Sequence[Scenario]) -> _Grid:
    grids = {
        (sc.run.dt_s, sc.run.control_dt_s, sc.run.samples, sc.run.substeps) for sc in scenarios
    }
    if len(grids) != 1:
        raise ValueError("a batch's scenarios must share dt_s, control_dt_s and duration_s")
    return _Grid(*grids.pop())


def run_scenario(
    scenario: Scenario,
    *,
    progress: Callable[[float, float], None] | None = None,
) -> RunResult:
    """Run a scenario to its end (or until it diverges) and return its trajectory.

    `progress(t, duration)` is called after every control sample."""
    return run_batch([scenario], progress=progress)[0]


def run_batch(
    scenarios: Sequence[Scenario],
    *,
    controller_vehicles: Sequence[Vehicle] | None = None,
    progress: Callable[[float, float], None] | None = None,
) -> list[RunResult]:
    """Run N scenarios side by side, one vehicle each, and return their results in order.

    They must share the time grid, the basin and the kind of driver; anything else may differ
    (initial state, coefficients, weights, surface effects, sensors and seeds, commands).
    `controller_vehicles[i]` is the vehicle vehicle i's controller is designed for (default:
    as `[controller] design_vehicle` says: without the scenario's `[vehicle.perturbations]`,
    or with them). A vehicle that diverges stops there; the others go on."""
    wall0 = time.perf_counter()
    given = list(scenarios)
    # [vehicle.perturbations] change the simulated vehicle only (sim/run/perturbed.py).
    scenarios = [plant_scenario(sc) for sc in given]
    if controller_vehicles is None:
        designs = [design_vehicle(sc) for sc in given]
        if any(d is not None for d in designs):
            controller_vehicles = [
                d if d is not None else load_vehicle_for(p)
                for d, p in zip(designs, scenarios, strict=True)
            ]
    grid = _grid(scenarios)
    setups = [setup(sc) for sc in scenarios]
    tank = setups[0].tank
    if any(s.tank != tank for s in setups):
        raise ValueError("a batch's scenarios must share the basin")
    kinds = {sc.run.physics for sc in scenarios}
    if len(kinds) != 1:
        raise ValueError("a batch's scenarios must share [run] physics")
    physics_kind = kinds.pop()
    plant, model = _plant(physics_kind, setups)
    N = len(setups)
    vehicles = [s.vehicle for s in setups]
    # Thruster faults (sim/dynamics/faults.py): what the propellers do with the commands.
    faults = fault_schedule_for(scenarios, vehicles)
    driver = make_driver(scenarios, list(controller_vehicles or vehicles), faults)

    def actuate(t: float, n_cmd: np.ndarray) -> np.ndarray:
        """Command the propellers as the faults at time t let them act; the speeds applied."""
        if faults is None:
            plant.set_commands(n_cmd)
            return n_cmd
        n, factor = apply_faults(faults, t, n_cmd)
        plant.set_commands(n)
        plant.set_inputs(thrust_factor=factor)
        return n

    sensors = sensor_slices(model)
    geometry = vehicle_geometry(model)
    tracker = ClearanceTracker(
        tank,
        hull_capsule(model),
        nsim=N,
        margins=[margins_of(sc) for sc in scenarios],
        keep_series=N == 1,
    )
    surfaces = [surface_model(model, s.vehicle.params, s.terms, s.free_surface) for s in setups]
    # --- currents (sim/run/current.py): the water's inputs per sample, the water-track DVL,
    # the relative-velocity columns; None when no vehicle has a [current].
    water = Currents.build(scenarios, grid.control_dt_s)
    if water is not None:
        plant.set_inputs(current=water.inputs(0))
    # --- end currents

    def measure() -> SensorReadings:
        meas = readings_from_sensordata(plant.sensordata(), sensors)
        if water is not None:  # currents: what a water-track DVL reads
            meas = water.water_track(meas, plant.joint_state()[0])
        return meas

    qpos, _ = plant.joint_state()
    pos0 = frames.FLIP * qpos[:, None, :3]
    tracker.update(np.zeros(1), pos0, _rot(qpos)[:, None], np.ones((N, 1), dtype=bool))
    # The first command comes from the first measurement; without given initial propeller
    # speeds it is also the propellers' initial state (it matters with a rotor lag).
    n_cmd, extra = driver(0.0, measure())
    plant.set_propellers(
        actuate(0.0, n_cmd), np.array([sc.initial.n_rps is None for sc in scenarios])
    )

    active = np.ones(N, dtype=bool)
    # Per sample, what the rows need (converted to the paper's frames at the end, in one
    # vectorised pass) and the sample's steps (fed to the clearance tracker in chunks): the
    # loop itself does only what the next command depends on.
    joints: list[tuple[np.ndarray, np.ndarray]] = []
    logged: list[np.ndarray] = []
    pending: list[Steps] = []
    nrows = np.zeros(N, dtype=int)
    steps_done = np.zeros(N, dtype=int)
    status, message = ["ok"] * N, [""] * N
    for k in range(grid.samples + 1):
        t = k * grid.control_dt_s
        if k and water is not None:  # currents: this sample's inputs
            plant.set_inputs(current=water.inputs(k))
        if k:
            n_cmd, extra = driver(t, measure())
        actuate(t, n_cmd)
        joints.append(plant.joint_state())
        logged.append(np.concatenate([plant.propeller_speeds(), extra], axis=1))
        nrows[active] = k + 1
        if k == grid.samples:
            break
        steps = plant.advance(grid.substeps, active)
        pending.append(steps)
        if len(pending) * N >= _TRACK_CHUNK_VEHICLE_SAMPLES:
            _track(tracker, pending)
        steps_done += np.where(active, steps.done, 0)
        for i in np.flatnonzero(active & (steps.done < grid.substeps)):
            active[i] = False
            status[i], message[i] = "diverged", steps.failure[i]
        if not active.any():
            break
        if progress is not None:
            progress(t + grid.control_dt_s, grid.samples * grid.control_dt_s)
    _track(tracker, pending)
    qpos = np.stack([j[0] for j in joints], axis=1)  # (N, rows, 7)
    qvel = np.stack([j[1] for j in joints], axis=1)
    eta, nu = frames.states_from_qpos_qvel(qpos, qvel)
    times = np.broadcast_to(
        (np.arange(len(joints)) * grid.control_dt_s)[None, :, None], (N, len(joints), 1)
    )
    rows = [times, eta, nu, np.stack(logged, axis=1)]
    table = np.concatenate(rows, axis=2)  # (N, rows, columns)
    wall = time.perf_counter() - wall0
    results = [
        _result(
            setups[i],
            geometry,
            physics_kind,
            table[i, : nrows[i]],
            tuple(driver.columns),
            surfaces[i],
            driver.guidance[i],
            tracker,
            i,
            driver_events=_driver_events(driver, faults, i),
            faults=_fault_summary(scenarios[i], driver, faults),
            steps=int(steps_done[i]),
            wall_time_s=wall,
            status=status[i],
            message=message[i],
        )
        for i in range(N)
    ]
    if water is not None:  # currents: u_r, v_r, w_r for the vehicles that have one
        results = [water.with_columns(r, i) for i, r in enumerate(results)]
    for i, (result, sc) in enumerate(zip(results, given, strict=True)):
        result.scenario = sc  # the scenario as given, perturbations and all
        if driver.sensing is not None:
            result.sensors = driver.sensing.summary(i)
    return results


def _driver_events(driver: Driver, faults: FaultSchedule | None, i: int) -> list[dict]:
    """Vehicle i's fault onsets and detections, and what its controller did about them."""
    if faults is None:
        return []
    return fault_events(faults, i) + list(getattr(driver, "events", [[]] * (i + 1))[i])


def _fault_summary(scenario: Scenario, driver: Driver, faults: FaultSchedule | None) -> dict | None:
    """summary.json's `faults`: the scenario's faults, whether the LQ reconfigures, and the
    designs it could run."""
    if faults is None or not scenario.faults:
        return None
    out: dict = {
        "faults": [f.model_dump(mode="json", exclude_none=True) for f in scenario.faults],
        "reconfigure": bool(scenario.controller and scenario.controller.reconfigure),
    }
    reconfig = getattr(driver, "reconfig", None)
    if reconfig is not None:
        out["designs"] = [describe(h) for h in reconfig.healths]
    return out


def _track(tracker: ClearanceTracker, pending: list[Steps]) -> None:
    """Feed the recorded steps to the tracker in one vectorised call, and forget them."""
    if not pending:
        return
    t = np.concatenate([s.t for s in pending])
    qpos = np.concatenate([s.qpos for s in pending], axis=1)
    valid = np.concatenate([s.valid for s in pending], axis=1)
    tracker.update(t, frames.FLIP * qpos[..., :3], _rot(qpos), valid)
    pending.clear()


def _rot(qpos: np.ndarray) -> np.ndarray:
    """Body-to-NED rotations (..., 3, 3) of free-joint qpos (..., 7)."""
    return frames.rotation_ned_from_mj(frames.rotation_mj_from_quat(qpos[..., 3:7]))


def _plant(kind: str, setups: list[Setup]) -> tuple[Plant, mujoco.MjModel]:
    """The plant of a batch, its vehicles placed: one plugin model for all of them (their
    coefficients are per-simulation fields), or one Python-path physics each."""
    first = setups[0]
    if kind == "python":
        physics = []
        for s in setups:
            ph = build_physics(s.scenario, s.vehicle, surface=s.surface_params)
            check_initial_pose(s.scenario, ph.model, s.tank, s.eta0)
            n0 = s.scenario.initial.n_rps
            ph.set_state(s.eta0, s.nu0, n=None if n0 is None else np.asarray(n0, dtype=float))
            physics.append(ph)
        return PythonPlant(physics), physics[0].model
    lag = {s.vehicle.params.thrust.rotor_tau > 0.0 for s in setups}
    xml = {str(s.scenario.resolve(s.scenario.vehicle.model)) for s in setups}
    if len(lag) != 1 or len(xml) != 1:
        raise ValueError("a batch's vehicles must share the MJCF and rotor lag on or off")
    model = build_plugin_model(first.scenario, first.vehicle, first.surface_params)
    scratch = mujoco.MjData(model)
    for s in setups:
        check_initial_pose(s.scenario, model, s.tank, s.eta0, scratch=scratch)
    plant = PluginPlant(
        model,
        [PluginVehicle(s.vehicle.params, s.terms, s.free_surface, s.current) for s in setups],
    )
    qpos = np.array([frames.qpos_from_eta(s.eta0) for s in setups])
    R_mj = frames.rotation_mj_from_quat(qpos[:, 3:7])
    qvel = np.array([frames.qvel_from_nu(s.nu0, R) for s, R in zip(setups, R_mj, strict=True)])
    plant.set_joint_state(qpos, qvel)
    given = np.array([s.scenario.initial.n_rps is not None for s in setups])
    if given.any():
        n0 = np.array([s.scenario.initial.n_rps or [0.0] * 4 for s in setups], dtype=float)
        plant.set_propellers(n0, given)
    return plant, model


def _result(
    setup: Setup,
    geometry: VehicleGeometry,
    physics: str,
    table: np.ndarray,
    driver_columns: tuple[str, ...],
    surface,
    guidance,
    tracker: ClearanceTracker,
    i: int,
    *,
    driver_events: list[dict],
    faults: dict | None,
    steps: int,
    wall_time_s: float,
    status: str,
    message: str,
) -> RunResult:
    scenario = setup.scenario
    columns = BASE_COLUMNS + driver_columns
    if surface is not None:
        # Each row's emergence factors and buoyancy fraction at its pose.
        eta = table[:, 1:7]
        factors = np.array([surface.factors(e[:3], rotation_ned(*e[3:6])) for e in eta])
        table = np.concatenate([table, factors], axis=1)
        columns = columns + SURFACE_COLUMNS
    events = list(tracker.events[i]) + (list(guidance.events) if guidance is not None else [])
    events += driver_events
    events.sort(key=lambda e: (e["t_s"], e["kind"]))
    result = RunResult(
        scenario=scenario,
        vehicle=setup.vehicle,
        tank=setup.tank,
        geometry=geometry,
        physics=physics,
        columns=columns,
        table=table,
        steps=steps,
        wall_time_s=wall_time_s,
        clearance=tracker.report(
            i,
            scenario=scenario.name,
            path=scenario.path,
            tank=setup.tank,
            dt_s=scenario.run.dt_s,
            status=status,
            message=message,
        ),
        status=status,
        message=message,
        events=events,
        guidance=guidance.report() if guidance is not None else None,
        faults=faults,
    )
    if scenario.paper_checks:
        result.paper_checks = evaluate_all(result)
    if surface is not None:
        loaded = setup.surface_params
        result.surface_effects = {
            **scenario.surface.model_dump(
                include={"emergence", "ventilation", "buoyancy", "damping"}
            ),
            "parameters_file": str(loaded.path),
            "values": loaded.params.model_dump(mode="json", by_alias=True),
            "provenance": loaded.provenance,
        }
    return result
