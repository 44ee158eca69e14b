"""The controller of a run, built for its N vehicles before the loop starts.

`build_control(...)` reads the scenarios' `[open_loop]` or `[controller]`: the open-loop
schedule (controllers/open_loop.py), the LQ servo (controllers/servo.py) with its gain tables
designed for each vehicle's controller model (cached: controllers/design_cache.py), its
Kalman filters when `estimator = "kalman"` and its fault designs when `reconfigure = true`
(given to it here, when it is built), the PID autopilot (`type = "pid"`, controllers/pid.py)
with its gains file, or a user's own controller (`type = "python"`,
sim/run/user_controller.py). A controller object passed by the caller replaces the
scenario's. What the loop gets is a `Control`: the controller, the columns it logs, and what
it did (its events, its filters' and designs' records).
"""

from __future__ import annotations

import json
import math
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from controllers.allocation import ThrustAllocator
from controllers.config import (
    LoadedLQConfig,
    build_controller,
    check_design_speeds,
    load_lq_config,
)
from controllers.depth_heading import DepthHeadingAutopilot, load_depth_heading_gains
from controllers.design_cache import (
    Provenance,
    cached_kalman,
    cached_reconfigurable,
    controller_with_provenance,
    design_key,
)
from controllers.dp_pid import N_ERRORS, dp_pid_step
from controllers.estimator import FilterBank, FilterGroup, KalmanFilter
from controllers.fossen_lq import (
    TUNING_FILE,
    design_fossen_lq,
    fossen_lq_step,
    load_controller_tuning,
)
from controllers.lq import LQController, stack_controllers
from controllers.open_loop import OpenLoop
from controllers.pid import (
    PID_TABLES,
    LoadedPIDConfig,
    PIDAutopilot,
    load_pid_gains,
    pid_controller,
    stack_pid,
)
from controllers.protocol import COMMANDED, POSITION_COMMANDED, Controller, ControllerSpec
from controllers.reconfigure import plan_designs
from controllers.servo import LQ_STATES, LQServo, Reconfiguration
from controllers.station_keeping import LawGroup, StationKeeping
from sim.dynamics.faults import FaultSchedule, known_health
from sim.dynamics.fossen_data import FossenVehicle
from sim.dynamics.vehicle import Vehicle
from sim.errors import InputError, one_line
from sim.events import Event
from sim.run.alos import ALOS_COLUMNS
from sim.run.grouping import groups
from sim.run.instruments import (
    MEAS_COLUMNS,
    LoadedSensors,
    instrument_model,
    load_sensors,
    lq_measurement_std,
)
from sim.run.records import NAV_COLUMNS, KalmanRecord
from sim.run.result import CURRENT_COLUMNS, base_columns, surface_columns
from sim.run.scenario import Scenario
from sim.run.sections.commands import POSITION_CONTROLLERS
from sim.run.setup import instrument_models
from sim.run.user_controller import UserController, load_entry
from sim.run.vehicle_files import vehicle_files
from sim.world.vehicle_model import load_spec, spec_thruster_names


def run_columns(thrusters: int) -> frozenset[str]:
    """Every column a run of a vehicle with `thrusters` thrusters may log besides its
    controller's (the states and propellers, the commands, the instruments, the navigation,
    the water track, the surface factors): a user's controller may name none of them, whatever
    the scenario turns on."""
    return frozenset(
        base_columns(thrusters)
        + base_columns(thrusters, "T")[13:]
        + COMMANDED
        + POSITION_COMMANDED
        + ALOS_COLUMNS
        + MEAS_COLUMNS
        + NAV_COLUMNS
        + CURRENT_COLUMNS
        + surface_columns(thrusters)
    )


def model_thrusters(scenarios: Sequence[Scenario]) -> tuple[str, ...]:
    """The thrusters of the scenarios' vehicle model, in its order (`spec_thruster_names` of
    its MJCF): what a caller that has no compiled model builds the controller for. The
    scenarios of a batch share them."""
    named = {spec_thruster_names(load_spec(vehicle_files(sc).mjcf)) for sc in scenarios}
    if len(named) != 1:
        raise ValueError("a batch's vehicles must share their thrusters")
    return named.pop()


@dataclass
class Control:
    """The controller of a batch as the loop sees it: `controller(meas, cmd)`, the columns it
    logs (after the commands') and their values after each call (`logged`), what it did per
    vehicle (`events(i)`), its filters' records (`kalman[i]`) and what each of its fault
    designs knows of the thrusters (`designs`, None without reconfiguration)."""

    controller: Controller
    columns: tuple[str, ...] = ()
    logged: Callable[[], np.ndarray] | None = None
    events: Callable[[int], list[Event]] = lambda i: []
    kalman: list[KalmanRecord | None] = field(default_factory=list)
    designs: list[str] | None = None
    # Per vehicle, where each of its controller's designs came from.
    provenance: list[list[Provenance]] = field(default_factory=list)
    # Start the vehicles `which` (indices) again with their new run seeds `seeds` (one
    # each): what the controller keeps of them goes back to its start (None: it keeps
    # nothing, or it is not ours to restart).
    restart: Callable[[np.ndarray, np.ndarray], None] | None = None


def load_controller_config(scenario: Scenario) -> LoadedLQConfig:
    """The scenario's LQ weights file with its `[controller]` overrides."""
    c = scenario.controller
    if c is None:
        raise ValueError("the scenario has no [controller]")
    sections = (
        ("design", c.design),
        ("Q", c.Q),
        ("R", c.R),
        ("kalman", c.kalman),
        ("reconfigured_Q", c.reconfigured_Q),
        ("reconfigured_R", c.reconfigured_R),
        ("reconfiguration", c.reconfiguration),
    )
    overrides: dict[str, Any] = {k: v for k, v in sections if v}
    return load_lq_config(
        scenario.resolve(c.weights),
        overrides=overrides,
        overrides_source=scenario.path,
        overrides_prefix="controller",
        named_by=(scenario.path, "controller.weights"),
    )


def load_pid_config(scenario: Scenario) -> LoadedPIDConfig:
    """The scenario's PID gains file with its `[controller.<table>]` overrides."""
    c = scenario.controller
    if c is None:
        raise ValueError("the scenario has no [controller]")
    overrides: dict[str, Any] = {t: getattr(c, t) for t in PID_TABLES if getattr(c, t)}
    return load_pid_gains(
        scenario.resolve(c.gains),
        overrides=overrides,
        overrides_source=scenario.path,
        overrides_prefix="controller",
        named_by=(scenario.path, "controller.gains"),
    )


def _design_error(
    scenario: Scenario, loaded: LoadedLQConfig, vehicle: Vehicle, exc: ValueError
) -> InputError:
    """The LQ design failed: blame the scenario's [controller] overrides if the weights file
    alone designs a stable servo for this vehicle, else the weights file's Q."""
    message = one_line(exc)
    c = scenario.controller
    given = [k for k, v in (("Q", c.Q), ("R", c.R), ("design", c.design)) if v] if c else []
    if given:
        try:
            build_controller(load_lq_config(loaded.path).config, vehicle.params)
        except (ValueError, InputError):
            pass
        else:
            return InputError(scenario.path, f"controller.{given[0]}", message)
    return InputError(loaded.path, "Q", message)


def controller_for(scenario: Scenario, vehicle: Vehicle) -> LQController:
    """The gain-scheduled LQ controller of a scenario for a vehicle (memoised, and cached on
    disk). Its design speeds must be ones the vehicle can reach, and its sample period the
    scenario's control period."""
    return _controller(scenario, vehicle)[0]


def _controller(scenario: Scenario, vehicle: Vehicle) -> tuple[LQController, Provenance]:
    loaded = load_controller_config(scenario)
    check_design_speeds(loaded, vehicle.params)
    sample_s, control_dt_s = loaded.config.design.sample_s, scenario.run.control_dt_s
    if abs(sample_s - control_dt_s) > 1e-9 * control_dt_s:
        raise InputError(
            scenario.path,
            "run.control_dt_s",
            f"{control_dt_s:g} s is not the LQ design's sample period design.sample_s = "
            f"{sample_s:g} s ({loaded.path.name}): the discrete gains hold only at that period",
        )
    try:
        return controller_with_provenance(loaded.config, vehicle.params)
    except ValueError as exc:
        raise _design_error(scenario, loaded, vehicle, exc) from None


def _filter(
    scenario: Scenario, vehicle: Vehicle, loaded_lq: LoadedLQConfig, run: LoadedSensors, dt: float
) -> tuple[KalmanFilter, str, Provenance]:
    """The Kalman filter on the LQ's designs: R from the sensors grade it is designed for,
    process noise from the weights file's [kalman] table."""
    c = scenario.controller
    assert c is not None
    noise = loaded_lq.config.kalman
    if noise is None:
        raise InputError(loaded_lq.path, "kalman", 'missing: estimator = "kalman" needs it')
    key = "controller.estimator_grade" if c.estimator_grade else "sensors.grade"
    params = run.params
    grade = c.estimator_grade or scenario.sensors.grade
    if c.estimator_grade is not None:
        params = load_sensors(
            scenario.resolve(scenario.sensors.parameters),
            c.estimator_grade,
            overrides_source=scenario.path,
            grade_key=key,
        ).params
    std = lq_measurement_std(instrument_model(params, dt_s=dt))
    if not np.all(std > 0):
        zero = ", ".join(n for n, v in zip(LQ_STATES, std, strict=True) if v <= 0)
        raise InputError(
            scenario.path, key, f"the Kalman filter needs noisy readings; none on {zero}"
        )
    try:
        f, prov = cached_kalman(
            loaded_lq.config, vehicle.params, process_std=noise.vector, measurement_std=std
        )
    except ValueError as exc:
        raise _design_error(scenario, loaded_lq, vehicle, exc) from None
    return f, grade, prov


def _filters(
    scenarios: list[Scenario], vehicles: list[Vehicle]
) -> tuple[FilterBank, list[Provenance]]:
    """The LQG's filters: vehicles whose filters are the same share one."""
    dt = scenarios[0].run.control_dt_s
    loaded, _ = instrument_models(scenarios)
    made, keys, provenance = [], [], []
    for sc, v, ls in zip(scenarios, vehicles, loaded, strict=True):
        lq = load_controller_config(sc)
        f, grade, prov = _filter(sc, v, lq, ls, dt)
        made.append((f, grade))
        provenance.append(prov)
        key = design_key(lq.config, v.params)
        keys.append(json.dumps([key, f.R.tolist(), f.process_std.tolist()]))
    bank = []
    for idx in groups(keys):
        f, grade = made[idx[0]]
        bank.append(FilterGroup(idx, f, grade))
    return FilterBank(len(scenarios), bank), provenance


def _reconfiguration(
    scenarios: list[Scenario], vehicles: list[Vehicle], faults: FaultSchedule
) -> tuple[Reconfiguration, Provenance]:
    """The design table for the faults the vehicles will detect. The vehicles of a
    reconfiguring batch share their controller's design."""
    keys = {
        design_key(load_controller_config(sc).config, v.params)
        for sc, v in zip(scenarios, vehicles, strict=True)
    }
    if len(keys) > 1:
        raise ValueError("a reconfiguring batch's vehicles must share the controller's design")
    loaded, vehicle = load_controller_config(scenarios[0]), vehicles[0]
    t = vehicle.params.thrust
    plan = plan_designs(faults, n_min=t.n_min, n_max=t.n_max)
    try:
        table, prov = cached_reconfigurable(loaded.config, vehicle.params, plan.healths)
    except ValueError as exc:
        raise InputError(scenarios[0].path, "faults", one_line(exc)) from None
    return Reconfiguration(table=table, plan=plan), prov


def _lq(
    scenarios: list[Scenario], vehicles: list[Vehicle], faults: FaultSchedule | None
) -> Control:
    made = [_controller(sc, v) for sc, v in zip(scenarios, vehicles, strict=True)]
    ctrls = [c for c, _ in made]
    provenance = [[p] for _, p in made]
    kalman = {sc.controller is not None and sc.controller.estimator == "kalman" for sc in scenarios}
    if len(kalman) > 1:
        raise ValueError("a batch's vehicles must agree on the estimator")
    bank = None
    if kalman.pop():
        bank, filters = _filters(scenarios, vehicles)
        for p, f in zip(provenance, filters, strict=True):
            p.append(f)
    reconfigure = {bool(sc.controller and sc.controller.reconfigure) for sc in scenarios}
    reconfiguration = None
    if faults is not None and True in reconfigure:
        if len(reconfigure) > 1:
            raise ValueError("a batch mixes reconfiguring and nominal controllers")
        reconfiguration, table = _reconfiguration(scenarios, vehicles, faults)
        for p in provenance:
            p.append(table)
    servo = LQServo(
        controller=stack_controllers(ctrls),
        through_water=np.array(
            [sc.controller is None or sc.controller.speed_reference == "water" for sc in scenarios]
        ),
        estimator=bank,
        reconfiguration=reconfiguration,
        log_faults=faults is not None,
    )
    records: list[KalmanRecord | None] = [None] * len(scenarios)
    if bank is not None:
        for i in range(len(scenarios)):
            g = bank.group_of(i)
            records[i] = KalmanRecord(
                designed_for_grade=g.grade,
                measurement_std=tuple(np.sqrt(np.diagonal(g.filter.R)).tolist()),
                states=LQ_STATES,
            )
    return Control(
        controller=servo,
        columns=servo.columns,
        logged=servo.logged,
        events=lambda i: list(servo.events[i]),
        kalman=records,
        designs=None if reconfiguration is None else reconfiguration.designs(),
        provenance=provenance,
        restart=lambda which, seeds: servo.restart(which),  # nothing of it is random
    )


def _sign_blame(scenario: Scenario, vehicle: Vehicle) -> tuple[str | Path, str]:
    """(file, key) of thrust signs the PID cannot mix: sign_M if it is the same for every
    thruster (no pitch apart from speed), else sign_N; in the scenario's [vehicle.overrides]
    if it gives it, else in the coefficient file."""
    t = vehicle.params.thrust
    key = "sign_M" if len(set(t.sign_M)) == 1 else "sign_N"
    if key in scenario.vehicle.overrides.get("thrust", {}):
        return scenario.path, f"vehicle.overrides.thrust.{key}"
    return vehicle.path, f"thrust.{key}"


def _pid(scenarios: list[Scenario], vehicles: list[Vehicle]) -> Control:
    """The PID autopilot of each vehicle: its scenario's gains, the mixer of its controller
    vehicle's thrust signs, its propeller range."""
    ctrls = []
    for sc, v in zip(scenarios, vehicles, strict=True):
        config = load_pid_config(sc).config
        try:
            ctrls.append(pid_controller(config, v.params.thrust, sc.run.control_dt_s))
        except ValueError as exc:
            raise InputError(*_sign_blame(sc, v), one_line(exc)) from None
    autopilot = PIDAutopilot(
        controller=stack_pid(ctrls),
        through_water=np.array([sc.controller.speed_reference == "water" for sc in scenarios]),
    )
    return Control(
        controller=autopilot,
        columns=autopilot.columns,
        logged=autopilot.logged,
        restart=lambda which, seeds: autopilot.restart(which),  # nothing of it is random
    )


def _depth_heading(
    scenarios: list[Scenario], vehicles: list[Vehicle], actuators: tuple[str, ...]
) -> Control:
    """The depth-and-heading autopilot through a vehicle's fins (controllers/depth_heading.py),
    its gains from the tuning file (`[controller] tuning`, else the vehicle folder's), run at
    the scenario's control sample; a guidance law's headings unwrapped onto its reference."""
    v = vehicles[0]
    sc = scenarios[0]
    if not isinstance(v, FossenVehicle) or v.told_thrust:
        raise InputError(
            sc.path, "controller.type", '"depth_heading" steers with fins: a vehicle with none'
        )
    paths = {tuning_path(s, v) for s in scenarios}
    if len(paths) != 1:
        raise ValueError("a batch's depth_heading vehicles must share the tuning file")
    path = paths.pop()
    overrides = [dict(s.controller.depth_heading) for s in scenarios]
    if any(o != overrides[0] for o in overrides[1:]):
        raise ValueError("a batch's depth_heading vehicles must share [controller.depth_heading]")
    gains = load_depth_heading_gains(path, overrides[0], overrides_source=sc.path)
    given = [s.controller.propeller_rps for s in scenarios]
    rps = np.array([gains.propeller_rps if g is None else g for g in given], dtype=float)
    try:
        autopilot = DepthHeadingAutopilot(
            gains,
            len(scenarios),
            actuators,
            sc.run.control_dt_s,
            propeller_rps=rps,
            unwrap_heading=sc.guidance is not None,
        )
    except ValueError as exc:
        raise InputError(path, "depth_heading.actuators", one_line(exc)) from None
    return Control(
        controller=autopilot,
        columns=autopilot.columns,
        logged=autopilot.logged,
        restart=lambda which, seeds: autopilot.restart(which),  # nothing of it is random
    )


def command_limits(vehicle: Vehicle | FossenVehicle) -> tuple[float, float]:
    """The range of a vehicle's commands: its propeller speeds (rev/s), or for thrusters told
    a thrust the widest range of their curves (N)."""
    if isinstance(vehicle, FossenVehicle):
        return vehicle.thrust_range_N
    return vehicle.params.thrust.n_min, vehicle.params.thrust.n_max


def tuning_path(scenario: Scenario, vehicle: FossenVehicle) -> Path:
    """The station-keeping tuning file: `[controller] tuning`, else the vehicle folder's."""
    c = scenario.controller
    if c is not None and c.tuning is not None:
        return scenario.resolve(c.tuning)
    return vehicle.path.parent / TUNING_FILE


def _station_keeping(
    kind: str,
    scenarios: list[Scenario],
    vehicles: list[FossenVehicle],
    faults: FaultSchedule | None,
) -> Control:
    """The DP PID or the LQ-I with the thrust allocation (controllers/station_keeping.py), one
    law per distinct vehicle and tuning file of the batch, what each vehicle knows of its
    thrusters from its detected faults."""
    dt = scenarios[0].run.control_dt_s
    keys = [
        f"{v.path}|{v.spread_used}|{tuning_path(sc, v)}"
        for sc, v in zip(scenarios, vehicles, strict=True)
    ]
    laws = []
    for idx in groups(keys):
        sc, v = scenarios[idx[0]], vehicles[idx[0]]
        path = tuning_path(sc, v)
        tuning = load_controller_tuning(path, v.model)
        limits = np.array([t.thrust_limits_N for t in v.thrusters])
        allocator = ThrustAllocator(T=v.model.thrust_matrix, f_min=limits[:, 0], f_max=limits[:, 1])
        if kind == "dp_pid":
            gains, integrals, where = tuning.dp_pid, N_ERRORS, "dp_pid.design.sample_s"

            def step(eta, nu, sp, integral, available, g=gains, a=allocator):
                return dp_pid_step(g, a, eta, nu, sp, integral, available)

            sample = gains.dt
        else:
            where = "lq.design.sample_s"
            try:
                lq = design_fossen_lq(v.model, tuning.lq, depth_m=float(sc.commands[0].depth_m))
            except ValueError as exc:
                raise InputError(path, "lq", one_line(exc)) from None
            integrals = len(lq.weights.outputs)

            def step(eta, nu, sp, integral, available, lq=lq, a=allocator):
                return fossen_lq_step(lq, a, eta, nu, sp, integral, available)

            sample = lq.dt
        if not math.isclose(sample, dt, rel_tol=1e-12):
            raise InputError(
                path, where, f"{sample:g} s is not the scenario's run.control_dt_s = {dt:g} s"
            )
        laws.append(LawGroup(rows=np.array(idx), step=step, integrals=integrals))
    K = len(vehicles[0].thrusters)
    health = None
    if faults is not None:
        schedule = faults

        def health(t: np.ndarray) -> np.ndarray:
            return ~known_health(schedule, np.asarray(t, dtype=float)[:, None]).pinned

    sk = StationKeeping(laws, len(scenarios), K, health=health)
    return Control(
        controller=sk,
        columns=sk.columns,
        logged=sk.logged,
        restart=lambda which, seeds: sk.restart(which),  # nothing of it is random
    )


def controller_spec(
    scenarios: list[Scenario],
    vehicles: list[Vehicle],
    thrusters: Sequence[str] | None = None,
) -> ControllerSpec:
    """What a user's controller is built for: the vehicles' count, sample period, command
    ranges (propeller speeds, rev/s; thrusts, N, for thrusters told a thrust), seeds, the
    `[controller.params]` table (which the batch's vehicles share) and the thrusters of their
    model (default: `model_thrusters`), one column of n_cmd each."""
    params = [dict(sc.controller.params) if sc.controller else {} for sc in scenarios]
    if any(p != params[0] for p in params[1:]):
        raise ValueError("a batch's vehicles must share [controller.params]")
    limits = np.array([command_limits(v) for v in vehicles])
    named = isinstance(vehicles[0], FossenVehicle) and not vehicles[0].told_thrust
    return ControllerSpec(
        n_vehicles=len(scenarios),
        control_dt_s=scenarios[0].run.control_dt_s,
        n_min_rps=limits[:, 0],
        n_max_rps=limits[:, 1],
        seeds=np.array([sc.run.seed for sc in scenarios], dtype=np.int64),
        params=params[0],
        thrusters=tuple(model_thrusters(scenarios) if thrusters is None else thrusters),
        actuator_limits=np.array([v.actuator_limits for v in vehicles]) if named else None,
        actuator_units=vehicles[0].actuator_units if named else (),
    )


def _user(
    controller: Controller,
    name: str,
    spec: ControllerSpec,
    *,
    source: Path | str | None = None,
    key: str = "controller",
) -> Control:
    """A user's controller behind its guard (sim/run/user_controller.py): its columns, its
    log and its restart read and checked once, here, before the run (bad input naming `key`
    in `source`)."""
    user = UserController(
        controller,
        name=name,
        n_vehicles=spec.n_vehicles,
        thrusters=spec.n_thrusters,
        source=source,
        key=key,
        reserved=run_columns(spec.n_thrusters),
    )
    return Control(
        user,
        columns=user.columns,
        logged=user.logged if user.logging else None,
        restart=user.restart if user.restarts else None,
    )


def build_control(
    scenarios: list[Scenario],
    vehicles: list[Vehicle],
    faults: FaultSchedule | None,
    *,
    controller: Controller | None = None,
    thrusters: Sequence[str] | None = None,
) -> Control:
    """The controller of every vehicle, as its scenario says (or `controller`, the caller's
    own, for all of them); all scenarios must use the same kind. `vehicles[i]` is what
    vehicle i's controller is designed for; `thrusters` the vehicles' thrusters in their
    model's order, one column of the commands each (default: `model_thrusters`); with
    `faults`, the LQ logs what it commands and, where `[controller] reconfigure = true`, is
    given a design for each fault it will detect."""
    names = tuple(model_thrusters(scenarios) if thrusters is None else thrusters)
    if controller is not None:
        spec = controller_spec(scenarios, vehicles, names)
        return _user(controller, "the controller given", spec)
    kinds = {"open_loop" if sc.open_loop is not None else sc.controller.type for sc in scenarios}
    if len(kinds) > 1:
        raise ValueError(f"a batch mixes controllers ({', '.join(sorted(kinds))})")
    kind = kinds.pop()
    if kind == "open_loop":
        steps = [sc.open_loop.steps for sc in scenarios if sc.open_loop is not None]
        # Each step's speeds, one per thruster: checked with the vehicle (sim/run/feasibility.py).
        return Control(
            OpenLoop(
                times=[np.array([s.t_s for s in st]) for st in steps],
                speeds=[np.array([s.n_rps for s in st], dtype=float) for st in steps],
            )
        )
    fossen = isinstance(vehicles[0], FossenVehicle)
    if kind == "depth_heading":
        return _depth_heading(scenarios, vehicles, names)
    if fossen and not vehicles[0].told_thrust and kind != "python":
        raise InputError(
            scenarios[0].path,
            "controller.type",
            f'"{kind}" drives thrusters; a vehicle with fins takes "depth_heading" or "python"',
        )
    if kind in POSITION_CONTROLLERS:
        if not fossen:
            raise InputError(
                scenarios[0].path,
                "controller.type",
                f'"{kind}" drives a vehicle told thrusts (the fossen family); this vehicle '
                'takes "lq", "pid" or "python"',
            )
        return _station_keeping(kind, scenarios, vehicles, faults)
    if fossen and kind in ("lq", "pid"):
        raise InputError(
            scenarios[0].path,
            "controller.type",
            f'"{kind}" is the paper\'s vehicle\'s; a fossen vehicle takes "dp_pid", '
            '"fossen_lq" or "python"',
        )
    if kind == "lq":
        return _lq(scenarios, vehicles, faults)
    if kind == "pid":
        return _pid(scenarios, vehicles)
    entries = {sc.controller.entry for sc in scenarios}
    if len(entries) > 1:
        raise ValueError("a batch's vehicles must share [controller] entry")
    first = scenarios[0]
    spec = controller_spec(scenarios, vehicles, names)
    built = load_entry(first, spec)
    name = f"the controller {str(first.controller.entry)!r}"
    return _user(built, name, spec, source=first.path, key="controller.entry")
