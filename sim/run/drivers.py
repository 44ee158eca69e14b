"""What sets the propeller commands each control sample, for N vehicles at once: the open-loop
schedule, or the LQ servo wired to the sensors (the diagram's wiring; the controller itself
is the pure `controllers.lq.lq_step`, vectorised over vehicles).
"""

from __future__ import annotations

import functools
import hashlib
import importlib.metadata
import json
import os
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Protocol

import numpy as np

import controllers
from controllers.config import (
    LoadedLQConfig,
    LQConfig,
    build_controller,
    check_design_speeds,
    load_lq_config,
)
from controllers.lq import LQController, LQDesign, LQOutput, lq_step, stack_controllers
from controllers.reconfigure import (
    ControllerState,
    DesignPlan,
    ReconfigurableLQ,
    build_reconfigurable,
    describe,
    design_index_at,
    plan_designs,
    reconfigurable_step,
    switch_design,
)
from controllers.reconfigure import initial_state as initial_controller_state
from sim.dynamics.faults import Fault, FaultSchedule, schedule_from_faults
from sim.dynamics.kinematics import wrap_angle
from sim.dynamics.params import VehicleParams
from sim.dynamics.vehicle import Vehicle
from sim.errors import InputError, one_line
from sim.run.commands import CommandSchedule
from sim.run.guidance import LOSGuidance
from sim.run.scenario import Scenario
from sim.run.sensing import LQ_COLUMNS, Sensing, build_sensing
from sim.world.vehicle_model import SensorReadings

# With [[faults]] and a controller: the controller's propeller commands (before the faults
# act; n1..n4 are what the propellers do), its integrator states after the sample, and the
# design it ran (0 nominal; controllers/reconfigure.py).
FAULT_COLUMNS = ("ncmd1", "ncmd2", "ncmd3", "ncmd4", "int_u", "int_Z", "int_psi", "design")


class Driver(Protocol):
    """What sets the propeller commands each control sample. The runner reads exactly this."""

    # Names of the values the driver logs each sample (its commands, its outputs).
    columns: tuple[str, ...]
    # Per vehicle, its waypoint guidance (its events and report), or None.
    guidance: list[LOSGuidance | None]
    # The instruments and estimators between the truth and the controller, or None.
    sensing: Sensing | None

    def __call__(self, t: float, meas: SensorReadings) -> tuple[np.ndarray, np.ndarray]:
        """From every vehicle's readings (rows), return (n_cmd (N, 4), values (N, columns))."""
        ...


def _groups(keys: list[str]) -> list[np.ndarray]:
    """Indices of the vehicles that share each key, in first-seen order."""
    seen: dict[str, list[int]] = {}
    for i, key in enumerate(keys):
        seen.setdefault(key, []).append(i)
    return [np.array(v) for v in seen.values()]


@dataclass
class OpenLoopDriver:
    """Piecewise-constant propeller speeds from `[open_loop]`, per vehicle."""

    times: list[np.ndarray]
    speeds: list[np.ndarray]
    columns: tuple[str, ...] = ()
    guidance: list[LOSGuidance | None] = field(default_factory=list)
    sensing: Sensing | None = None

    def __call__(self, t: float, meas: SensorReadings) -> tuple[np.ndarray, np.ndarray]:
        n = np.array(
            [
                s[int(np.searchsorted(ts, t + 1e-9, side="right")) - 1]
                for ts, s in zip(self.times, self.speeds, strict=True)
            ]
        )
        return n, np.empty((n.shape[0], 0))


@dataclass
class LQDriver:
    """The LQ servo in the loop for N vehicles: sensors in, propeller commands out. With
    waypoint guidance, a vehicle's heading (and any waypoint depth) command comes from line of
    sight to its current leg. Vehicles with the same command schedule share its evaluation.

    The surge speed the servo measures (and `lq_step` inverts eq. (10) with) is, per vehicle,
    `[controller] speed_reference`: "water" (True in `through_water`) takes the water-track
    DVL's u_r when the measurement has one (a current), "ground" the bottom-track DVL's u.
    In still water they are the same reading."""

    controller: LQController
    schedules: list[CommandSchedule]
    schedule_keys: list[str]
    guidance: list[LOSGuidance | None]
    integral: np.ndarray
    sensing: Sensing
    through_water: np.ndarray | None = None  # (N,) bool; None: all "water"
    # With [[faults]]: the controller's commands, integrators and design are logged; with
    # `[controller] reconfigure = true` it runs `reconfigurable_step`, switching design
    # (bumplessly) when `plan` says (controllers/reconfigure.py).
    log_faults: bool = False
    reconfig: ReconfigurableLQ | None = None
    plan: DesignPlan | None = None
    state: ControllerState | None = None
    # Per vehicle, what the driver did (a design switch), {t_s, kind, ...}.
    events: list[list[dict[str, Any]]] = field(default_factory=list)

    def __post_init__(self) -> None:
        self._groups = _groups(self.schedule_keys)
        if not self.events:
            self.events = [[] for _ in self.schedules]

    @property
    def columns(self) -> tuple[str, ...]:
        faults = FAULT_COLUMNS if self.log_faults else ()
        return LQ_COLUMNS + faults + self.sensing.columns

    def commands(self, t: float, meas: SensorReadings) -> np.ndarray:
        """(N, 3) [u_cmd, Z_cmd, psi_cmd] of every vehicle at t."""
        cmd = np.empty((len(self.schedules), 3))
        for idx in self._groups:
            cmd[idx] = self.schedules[idx[0]].at(t)
        for i, g in enumerate(self.guidance):
            if g is None or meas.position is None:
                continue
            x, y, z = (float(v) for v in meas.position[i])
            psi, depth = g.update(t, x, y, z)
            if psi is not None:
                cmd[i, 2] = float(wrap_angle(psi))
            if depth is not None:
                cmd[i, 1] = depth
        return cmd

    def __call__(self, t: float, meas: SensorReadings) -> tuple[np.ndarray, np.ndarray]:
        cmd = self.commands(t, meas)
        surge = meas.velocity[:, 0]  # DVL in bottom-track: over the ground
        if meas.water_track is not None:  # in a current: through the water where chosen
            through = True if self.through_water is None else self.through_water
            surge = np.where(through, meas.water_track[:, 0], surge)
        # The instruments' readings of [u, q, r, Z, theta, psi]: DVL surge, IMU pitch and yaw
        # rates, depth sensor, compass pitch and heading; the LQ sees them or the filter's
        # estimate.
        y, fresh = self.sensing.sense(meas, surge, t)
        seen = self.sensing.estimate(y, fresh, cmd[:, 0])
        design = np.zeros((len(self.schedules), 1))
        if self.reconfig is None:
            out = lq_step(self.controller, seen, cmd, self.integral)
        else:
            out, design = self._reconfigured(t, seen, cmd)
        self.integral = out.integral
        self.sensing.remember(self.controller, out.n_cmd, seen[:, 0])
        values = [cmd, out.u_T]
        if self.log_faults:
            values += [out.n_cmd, out.integral, design]
        return out.n_cmd, np.concatenate([*values, *self.sensing.values(y)], axis=1)

    def _reconfigured(
        self, t: float, y: np.ndarray, cmd: np.ndarray
    ) -> tuple[LQOutput, np.ndarray]:
        """One sample of the reconfigurable LQ: switch design bumplessly where a detection
        says so, then step. Returns the output and each vehicle's design (N, 1)."""
        assert self.reconfig is not None and self.plan is not None and self.state is not None
        want = design_index_at(self.plan, t)
        changed = np.flatnonzero(want != self.state.design)
        if changed.size:
            self.state = switch_design(self.reconfig, y, cmd, self.state, want)
            for i in changed:
                d = int(want[i])
                self.events[i].append(
                    {
                        "t_s": round(t, 9),
                        "kind": "reconfigured",
                        "what": f"LQ design {d}: {describe(self.reconfig.healths[d])}",
                        "design": d,
                    }
                )
        out, self.state = reconfigurable_step(self.reconfig, y, cmd, self.state)
        return out, self.state.design[:, None].astype(float)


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
    )


# Designs are pure functions of the weights and the coefficients: computed once per process,
# and kept on disk between processes (a run whose designs are cached imports no
# python-control). The cache holds the exact float64 gains, so a cached run is bit-identical.
_DESIGNS: dict[str, LQController] = {}
_DESIGN_SOURCES = ("linear.py", "lq.py", "config.py")
_DESIGN_LIBRARIES = ("control", "numpy", "scipy")


def design_cache_dir() -> Path | None:
    """Where designs are cached: $AUVSIM_CACHE_DIR, else $XDG_CACHE_HOME/auvsim, else
    ~/.cache/auvsim; AUVSIM_CACHE_DIR="" switches the disk cache off."""
    env = os.environ.get("AUVSIM_CACHE_DIR")
    if env is not None:
        return Path(env) if env else None
    base = os.environ.get("XDG_CACHE_HOME") or str(Path.home() / ".cache")
    return Path(base) / "auvsim"


@functools.cache
def _design_code() -> bytes:
    """What, besides its inputs, a design depends on: the code that computes it and the
    libraries' versions (read once per process)."""
    folder = Path(controllers.__file__).parent
    parts = [(folder / name).read_bytes() for name in _DESIGN_SOURCES]
    parts += [importlib.metadata.version(lib).encode() for lib in _DESIGN_LIBRARIES]
    return b"\0".join(parts)


def _design_key(config: LQConfig, params: VehicleParams) -> str:
    h = hashlib.sha256()
    h.update(json.dumps([config.model_dump(mode="json"), params.model_dump(mode="json")]).encode())
    h.update(_design_code())
    return h.hexdigest()[:32]


def _load_cached(path: Path) -> LQController | None:
    try:
        with np.load(path) as f:
            return LQController(
                speeds=f["speeds"],
                Kx=f["Kx"],
                Ki=f["Ki"],
                **{k: float(f[k]) for k in ("dt", "u0", "n0", "u_low", "n_min", "n_max")},
            )
    except (OSError, KeyError, ValueError):
        return None


def _store_cached(path: Path, ctrl: LQController) -> None:
    try:
        path.parent.mkdir(parents=True, exist_ok=True)
        tmp = path.with_name(f".{path.name}.{os.getpid()}.tmp")
        with tmp.open("wb") as f:
            np.savez(f, **{k: np.asarray(v) for k, v in vars(ctrl).items()})
        os.replace(tmp, path)
    except OSError:
        pass  # a cache that cannot be written is only slower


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
    disk under `design_cache_dir()`). Its design speeds must be ones the vehicle can reach,
    and its sample period the scenario's control period."""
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
    config: LQConfig = loaded.config
    params = vehicle.params
    key = _design_key(config, params)
    if key in _DESIGNS:
        return _DESIGNS[key]
    folder = design_cache_dir()
    path = None if folder is None else folder / "lq" / f"{key}.npz"
    ctrl = None if path is None or not path.is_file() else _load_cached(path)
    if ctrl is None:
        try:
            ctrl, _ = build_controller(config, params)
        except ValueError as exc:
            raise _design_error(scenario, loaded, vehicle, exc) from None
        if path is not None:
            _store_cached(path, ctrl)
    _DESIGNS[key] = ctrl
    return ctrl


# The LQ designs behind a controller (the filter is built on them), once per process.
_DESIGN_LISTS: dict[str, list[LQDesign]] = {}


def designs_for(scenario: Scenario, vehicle: Vehicle) -> tuple[str, list[LQDesign]]:
    """(the design's key, the LQ designs of its gain table) of a scenario's controller."""
    loaded = load_controller_config(scenario)
    key = _design_key(loaded.config, vehicle.params)
    if key not in _DESIGN_LISTS:
        try:
            _, _DESIGN_LISTS[key] = build_controller(loaded.config, vehicle.params)
        except ValueError as exc:
            raise _design_error(scenario, loaded, vehicle, exc) from None
    return key, _DESIGN_LISTS[key]


def fault_schedule_for(scenarios: list[Scenario], vehicles: list[Vehicle]) -> FaultSchedule | None:
    """The `[[faults]]` of every vehicle as one schedule (None when no vehicle has any); a
    speed outside a vehicle's propeller range is an `InputError` naming the key."""
    if not any(sc.faults for sc in scenarios):
        return None
    ranges = {(v.params.thrust.n_min, v.params.thrust.n_max) for v in vehicles}
    if len(ranges) > 1:
        raise ValueError("a batch with [[faults]] must share the propeller range")
    n_min, n_max = ranges.pop()
    per_vehicle = []
    for sc in scenarios:
        rng = f"the propeller range [{n_min:g}, {n_max:g}] rev/s"
        for i, f in enumerate(sc.faults):
            key = f"faults[{i}]"
            if f.n_rps is not None and not n_min <= f.n_rps <= n_max:
                raise InputError(sc.path, f"{key}.n_rps", f"{f.n_rps} is outside {rng}")
            for name in ("n_min_rps", "n_max_rps"):
                value = getattr(f, name)
                if value is not None and not n_min <= value <= n_max:
                    raise InputError(sc.path, f"{key}.{name}", f"{value} is outside {rng}")
        per_vehicle.append([Fault(**f.model_dump()) for f in sc.faults])
    return schedule_from_faults(per_vehicle, n_min=n_min, n_max=n_max)


def _wire_reconfiguration(
    driver: LQDriver, scenarios: list[Scenario], vehicles: list[Vehicle], faults: FaultSchedule
) -> None:
    """Give the driver the design table for the faults its vehicles will detect, and its
    state. The vehicles of a reconfiguring batch share their controller's design."""
    keys = {
        _design_key(load_controller_config(sc).config, v.params)
        for sc, v in zip(scenarios, vehicles, strict=True)
    }
    if len(keys) > 1:
        raise ValueError("a reconfiguring batch's vehicles must share the controller's design")
    loaded, vehicle = load_controller_config(scenarios[0]), vehicles[0]
    t = vehicle.params.thrust
    plan = plan_designs(faults, n_min=t.n_min, n_max=t.n_max)
    try:
        reconfig, _ = build_reconfigurable(loaded.config, vehicle.params, plan.healths)
    except ValueError as exc:
        raise InputError(scenarios[0].path, "faults", one_line(exc)) from None
    driver.reconfig = reconfig
    driver.plan = plan
    driver.state = initial_controller_state(len(scenarios))


def make_driver(
    scenarios: list[Scenario], vehicles: list[Vehicle], faults: FaultSchedule | None = None
) -> Driver:
    """The open-loop schedules or the LQ servo of every vehicle, as its scenario says; all
    scenarios must use the same kind of driver. `vehicles[i]` is what vehicle i's controller
    is designed for; with `faults`, the controller logs what it commands and, where
    `[controller] reconfigure = true`, is redesigned for each fault it detects."""
    kinds = {sc.open_loop is None for sc in scenarios}
    if len(kinds) > 1:
        raise ValueError("a batch mixes open-loop and closed-loop scenarios")
    if scenarios[0].open_loop is not None:
        steps = [sc.open_loop.steps for sc in scenarios if sc.open_loop is not None]
        return OpenLoopDriver(
            times=[np.array([s.t_s for s in st]) for st in steps],
            speeds=[np.array([s.n_rps for s in st], dtype=float) for st in steps],
            guidance=[None] * len(scenarios),
        )
    ctrls = [controller_for(sc, v) for sc, v in zip(scenarios, vehicles, strict=True)]
    schedules, keys, guidance = [], [], []
    for sc in scenarios:
        entries = [c.model_dump() for c in sc.commands]
        schedules.append(CommandSchedule.from_entries(entries))
        keys.append(json.dumps(entries, sort_keys=True))
        g = sc.guidance
        guidance.append(
            None
            if g is None
            else LOSGuidance(
                waypoints=[(w.x_m, w.y_m, w.depth_m) for w in g.waypoints],
                lookahead_m=g.lookahead_m,
                acceptance_radius_m=g.acceptance_radius_m,
                from_s=g.from_s,
            )
        )
    filtering = [
        sc.controller is not None and sc.controller.estimator == "kalman" for sc in scenarios
    ]
    sensing = build_sensing(
        scenarios,
        [load_controller_config(sc) for sc in scenarios],
        [
            designs_for(sc, v) if f else None
            for sc, v, f in zip(scenarios, vehicles, filtering, strict=True)
        ],
    )
    driver = LQDriver(
        controller=stack_controllers(ctrls),
        schedules=schedules,
        schedule_keys=keys,
        guidance=guidance,
        integral=np.zeros((len(scenarios), 3)),
        sensing=sensing,
        log_faults=faults is not None,
        through_water=np.array(
            [sc.controller is None or sc.controller.speed_reference == "water" for sc in scenarios]
        ),
    )
    reconfigure = {bool(sc.controller and sc.controller.reconfigure) for sc in scenarios}
    if faults is not None and True in reconfigure:
        if len(reconfigure) > 1:
            raise ValueError("a batch mixes reconfiguring and nominal controllers")
        _wire_reconfiguration(driver, scenarios, vehicles, faults)
    return driver
