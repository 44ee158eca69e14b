"""The paper's loop for N vehicles at once, one control sample at a time.

Every control sample (0.1 s) the vehicles' instruments are read, the controller sets the K propeller
commands (one per thruster of the vehicle's model), and the commands hold (zero-order hold) over the
sample's physics steps. `Loop` is that and nothing else: the features of a run are parts
(sim/run/parts/) with named stages, built before the loop starts, and the controller is one object
behind the protocol of controllers/protocol.py. The runner (sim/run/runner.py) drives a `Loop` with
the scenario's controller; a caller can drive it with its own commands (`observe`, then `act`).

    loop = Loop(scenarios)
    while not loop.done:
        measurement, command = loop.observe()
        loop.act(controller(measurement, command))
    results = loop.finish()

The plant (sim/world/plant.py) advances all vehicles by a whole sample in one call and
returns every step's state; the clearances, contacts and the divergence check come from those
records, vectorised. One trajectory row per sample, in the paper's frames and SI units.
"""

from __future__ import annotations

import time
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from controllers.protocol import MEASURED, Command, Controller, Measurement
from sim.dynamics.vehicle import Vehicle
from sim.events import sorted_events
from sim.run.control import Control, build_control
from sim.run.families import build_plant, design_vehicle, family_of, setup
from sim.run.paper_checks import evaluate_all
from sim.run.parts.base import Clock, Context, Part
from sim.run.perturbed import plant_scenario
from sim.run.registry import (
    COLUMNS,
    FINISH,
    PARTS,
    STAGES,
    PartSpec,
    build_parts,
    ordered,
    with_stage,
)
from sim.run.result import STATE_COLUMNS, RunResult
from sim.run.scenario import Scenario
from sim.run.setup import fault_schedule_for, initial_speeds
from sim.world import frames
from sim.world.clearance import ClearanceReport
from sim.world.vehicle_model import (
    COMPASS,
    linear_reading_columns,
    sensor_slices,
    thruster_names,
    vehicle_geometry,
)

# Where each truth of the sensors goes in the measurement buffer (controllers/protocol.py).
_ROW = {name: i for i, name in enumerate(MEASURED)}
_ATTITUDE_ROWS = [_ROW[n] for n in ("phi", "theta", "psi")]
# The measurement's rows that are a reading's components: the position fix and the depth,
# the DVL in bottom track and (in still water; a current's part corrects it) in water track,
# the gyros and the accelerometers.
_READING_ROWS = (
    ("position", ("x", "y", "z")),
    ("velocity", ("u", "v", "w")),
    ("velocity", ("u_r", "v_r", "w_r")),
    ("gyro", ("p", "q", "r")),
    ("accel", ("ax", "ay", "az")),
)


def _reading_gather(sensors: dict[str, slice]) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(rows, sensordata columns, signs) so that meas.values[rows] = signs * sensordata[:,
    cols].T is every linear reading at once."""
    rows, cols, signs = [], [], []
    for reading, names in _READING_ROWS:
        c, sign = linear_reading_columns(sensors, reading)
        rows += [_ROW[n] for n in names]
        cols += c
        signs += list(sign)
    return np.array(rows), np.array(cols), np.array(signs, dtype=float)[:, None]


@dataclass(frozen=True)
class Grid:
    """The time grid every vehicle of a batch shares."""

    dt_s: float
    control_dt_s: float
    samples: int
    substeps: int


def grid_of(scenarios: Sequence[Scenario]) -> Grid:
    grids = {
        (sc.run.dt_s, sc.run.control_dt_s, sc.run.samples, sc.run.substeps) for sc in scenarios
    }
    if len(grids) != 1:
        raise ValueError("a batch's scenarios must share dt_s, control_dt_s and duration_s")
    return Grid(*grids.pop())


class Loop:
    """N scenarios side by side, one vehicle each, sample by sample.

    They must share the time grid, the basin, the physics path and the kind of controller;
    anything else may differ (initial state, coefficients, weights, surface effects, sensors
    and seeds, commands). `controller_vehicles[i]` is the vehicle vehicle i's controller is
    designed for (default: as `[controller] design_vehicle` says). `controller` replaces the
    scenarios' own (controllers/protocol.py). A vehicle that diverges stops there; the others
    go on."""

    def __init__(
        self,
        scenarios: Sequence[Scenario],
        *,
        controller_vehicles: Sequence[Vehicle] | None = None,
        controller: Controller | None = None,
        log: bool = True,
        parts: tuple[PartSpec, ...] = PARTS,
    ) -> None:
        """`log`: keep every sample's row for `finish` (the runner); without, the loop keeps
        only the sample at hand and runs on past the scenarios' end, its vehicles started
        again by `restart` (a step-by-step environment). `parts`: the registry of the run's
        features (sim/run/registry.py)."""
        self.wall0 = time.perf_counter()
        self.log = log
        self.given = list(scenarios)
        # [vehicle.perturbations] change the simulated vehicle only (sim/run/perturbed.py).
        self.scenarios = scenarios = [plant_scenario(sc) for sc in self.given]
        self.grid = grid_of(scenarios)
        self.setups = setups = [setup(sc) for sc in scenarios]
        if controller_vehicles is None:
            designs = [design_vehicle(sc) for sc in self.given]
            if any(d is not None for d in designs):
                controller_vehicles = [
                    d if d is not None else s.vehicle for d, s in zip(designs, setups, strict=True)
                ]
        # The force-law family of the batch's vehicles (sim/run/families/): the first letter
        # of the columns of what their actuators do.
        self.family = family_of(scenarios[0])
        self.tank = setups[0].tank
        if any(s.tank != self.tank for s in setups):
            raise ValueError("a batch's scenarios must share the basin")
        kinds = {sc.run.physics for sc in scenarios}
        if len(kinds) != 1:
            raise ValueError("a batch's scenarios must share [run] physics")
        self.physics_kind = kinds.pop()
        self.plant, model = build_plant(self.physics_kind, setups)
        # The batch's compiled scene (one plugin model, or vehicle 0's on the Python path).
        self.model = model
        self.n = N = len(setups)
        # The vehicle's thrusters, in its model's order: every (N, K) array of the run.
        self.thrusters = thruster_names(model)
        self._n0 = initial_speeds(setups, len(self.thrusters))
        vehicles = [s.vehicle for s in setups]
        limits = [(*s.command_limits(), s.thruster_count) for s in setups]
        faults = fault_schedule_for(scenarios, vehicles, limits=limits)
        self.control: Control = build_control(
            scenarios,
            list(controller_vehicles or vehicles),
            faults,
            controller=controller,
            thrusters=self.thrusters,
        )
        self.sensors = sensor_slices(model)
        self._gather = _reading_gather(self.sensors)
        compass = self.sensors[COMPASS]
        self._compass = list(range(compass.start, compass.stop))
        self.geometry = vehicle_geometry(model)
        context = Context(
            scenarios=scenarios,
            setups=setups,
            plant=self.plant,
            model=model,
            tank=self.tank,
            control_dt_s=self.grid.control_dt_s,
            log=log,
            closed_loop=any(sc.controller is not None for sc in scenarios),
            faults=faults,
            control=self.control,
            loop_time=lambda: self.t,
            thrusters=self.thrusters,
        )
        # The features of the run, in the registry's order (sim/run/registry.py): each
        # sample's stages call only the parts that have them.
        self.parts: dict[str, Part] = build_parts(context, parts)
        self._stages = {stage: with_stage(self.parts, stage) for stage in STAGES}
        # What each sample logs after t, the states and n1..nK, in the registry's order of
        # columns: the commands, the controller's own columns, the instruments' readings.
        self._logging = [p for p in ordered(self.parts, COLUMNS) if p.columns]
        self._finishing = ordered(self.parts, FINISH)
        self.actuator_columns = setups[0].actuator_columns()
        logged = tuple(c for p in self._logging for c in p.columns)
        self.columns = ("t", *STATE_COLUMNS, *self.actuator_columns, *logged)
        self.meas = Measurement.empty(N)
        self.cmd = Command.empty(N)
        rows = self.grid.samples + 1 if log else 1
        self._joints_q = np.zeros((N, rows, 7))
        self._joints_v = np.zeros((N, rows, 6))
        self._logged = np.zeros((N, rows, len(self.columns) - 13))
        self.clock = Clock(N)
        self.active = np.ones(N, dtype=bool)
        self.nrows = np.zeros(N, dtype=int)
        self.steps_done = np.zeros(N, dtype=int)
        self.status, self.message = ["ok"] * N, [""] * N
        self.mujoco_warnings: list[list[str]] = [[] for _ in range(N)]
        self.k = 0
        self.done = False
        # The first command comes from the first measurement; without given initial
        # propeller speeds it is also the propellers' initial state (it matters with a lag).
        self._initial = np.array([sc.initial.n_rps is None for sc in scenarios])
        self._first = np.ones(N, dtype=bool)  # at the first sample of their run

    @property
    def finishing(self) -> list[Part]:
        """The batch's parts in the registry's order of finishing (`FINISH`)."""
        return self._finishing

    def part(self, name: str) -> Part | None:
        """The batch's part of that name in the registry (sim/run/registry.py), None where
        the batch does not have the feature."""
        return self.parts.get(name)

    @property
    def t(self) -> float:
        """The time of the sample the loop is at (s), on its clock."""
        return self.k * self.grid.control_dt_s

    @property
    def run_time(self) -> float | np.ndarray:
        """Each vehicle's time in its own run (s): the loop's time until a vehicle is
        started again, then an (N,) array."""
        return self.clock.run_time_at(self.k, self.grid.control_dt_s)

    def _measure(self, t: float | np.ndarray) -> None:
        """The truth at the sensors into the measurement buffer, then what the parts make of
        it (the water-track truth, the instruments' readings): `readings_from_sensordata`'s
        readings, gathered straight into the buffer's rows."""
        s = self.plant.sensordata()
        values = self.meas.values
        values[_ROW["t"]] = t
        rows, cols, signs = self._gather
        values[rows] = s[:, cols].T * signs
        values[_ATTITUDE_ROWS] = frames.euler_from_quat(s[:, self._compass]).T
        self.meas.valid[:] = True

    def observe(self) -> tuple[Measurement, Command]:
        """The measurement and the command of the current sample (the loop's own buffers,
        overwritten at the next sample)."""
        k, t = self.k, self.run_time
        stages = self._stages
        for p in stages["begin"]:
            p.begin(k, t)
        self._measure(t)
        for p in stages["sense"]:
            p.sense(k, t, self.meas)
        for p in stages["command"]:
            p.command(k, t, self.meas, self.cmd)
        return self.meas, self.cmd

    def act(self, n_cmd: np.ndarray) -> None:
        """Hold the propeller commands n_cmd (N, K) over this sample's physics steps, log the
        sample, and move to the next (or finish the run after the last)."""
        k, t = self.k, self.run_time
        n = n_cmd
        for p in self._stages["actuate"]:
            n = p.actuate(k, t, n)
        plant = self.plant
        plant.set_commands(n)
        if self._first.any():
            plant.set_propellers(n, self._first & self._initial)
            plant.set_commands(n)
            self._first[:] = False
        row = k if self.log else 0
        self._joints_q[:, row], self._joints_v[:, row] = plant.joint_state()
        self._log(row)
        self.nrows[self.active] = k + 1
        if self.log and k == self.grid.samples:
            self.done = True
            return
        steps = plant.advance(self.grid.substeps, self.active)
        for p in self._stages["after_physics"]:
            p.after_physics(k, steps)
        self.steps_done += np.where(self.active, steps.done, 0)
        for i, said in enumerate(steps.mujoco_warnings):
            self.mujoco_warnings[i] += said
        for i in np.flatnonzero(self.active & (steps.done < self.grid.substeps)):
            self.active[i] = False
            self.status[i], self.message[i] = "diverged", steps.failure[i]
        self.k = k + 1
        if not self.active.any():
            self.done = True

    def _log(self, k: int) -> None:
        row = [self.plant.propeller_speeds()]
        row += [p.log() for p in self._logging]
        self._logged[:, k] = np.concatenate(row, axis=1)

    def restart(self, which: np.ndarray, seeds: np.ndarray | None = None) -> None:
        """Start the vehicles `which` (indices) again from their scenario's beginning at this
        sample: placed at their initial state, their commands, faults and margins' windows
        from their time 0, their instruments (and the scenario's own controller) started
        again, seeded by `seeds` (one run seed each; default: their scenarios' seeds), which a
        user's `restart(which, seeds)` is given too, and their water (a varying current's
        process from its own seed). Only a loop that does not log rows (`log=False`)
        restarts."""
        if self.log:
            raise ValueError("a loop that logs its rows runs each vehicle once: log=False")
        which = np.asarray(which, dtype=int)
        if seeds is None:
            seeds = np.array([self.scenarios[i].run.seed for i in which], dtype=np.int64)
        qpos = np.array([frames.qpos_from_eta(self.setups[i].eta0) for i in which])
        R_mj = frames.rotation_mj_from_quat(qpos[:, 3:7])
        qvel = np.array(
            [frames.qvel_from_nu(self.setups[i].nu0, R) for i, R in zip(which, R_mj, strict=True)]
        )
        self.plant.place(which, qpos, qvel)
        # The propellers as a fresh run has them before its first command: the scenario's
        # initial speeds, else at rest (the first measurement's accelerations see them).
        again = np.zeros(self.n, dtype=bool)
        again[which] = True
        self.plant.set_propellers(self._n0, again)
        self.clock.restart(which, self.k, self.grid.control_dt_s)
        self._first[which] = True
        self.active[which] = True
        for i in which:
            self.status[i], self.message[i] = "ok", ""
        seeds = np.asarray(seeds)
        for p in self._stages["restart"]:
            p.restart(which, seeds)

    def rewind(self) -> None:
        """Set the loop's clock, and the plant's, back to the first sample, before every
        vehicle is started again (`restart`): what reads the time (a varying current within a
        sample, b0 + rate (t - t0)) then rounds as in a fresh run, so that the run that follows
        is that fresh run to the bit."""
        if self.log:
            raise ValueError("a loop that logs its rows runs each vehicle once: log=False")
        self.k = 0
        self.plant.rewind()

    def state(self) -> np.ndarray:
        """(N, 12) every vehicle's true state now, [x, y, z, phi, theta, psi, u, v, w, p, q,
        r] in the paper's frames (trajectory.csv's state columns)."""
        qpos, qvel = self.plant.joint_state()
        eta, nu = frames.states_from_qpos_qvel(qpos, qvel)
        return np.concatenate([eta, nu], axis=1)

    def last_logged(self) -> np.ndarray:
        """(N, len(columns) - 13) a copy of what the last `act` logged after the states: its
        sample's n1..nK, commands, controller's and instruments' columns. Only a loop that
        does not log rows (`log=False`, which keeps that one sample) has it."""
        if self.log:
            raise ValueError("a loop that logs its rows hands them over in finish()")
        return self._logged[:, 0].copy()

    def stop(self, status: str, message: str) -> None:
        """Stop every vehicle still running at the current sample (its partial log kept)."""
        for i in np.flatnonzero(self.active):
            self.status[i], self.message[i] = status, message
        self.active[:] = False
        self.done = True

    def result_of(
        self,
        i: int,
        table: np.ndarray,
        *,
        steps: int,
        wall_time_s: float,
        status: str,
        message: str,
        clearance: ClearanceReport | None = None,
        mujoco_warnings: Sequence[str] = (),
    ) -> RunResult:
        """Vehicle i's `RunResult` of the rows `table` (the loop's `columns`), before the parts
        add what they recorded: the one place a result is assembled (`finish`, and the
        environment's episode, sim/envs/scenario_env.py). Its scenario is the simulated one
        (the parts read it); the caller puts the one as given (`given[i]`) last."""
        s = self.setups[i]
        return RunResult(
            scenario=s.scenario,
            vehicle=s.vehicle,
            tank=s.tank,
            geometry=self.geometry,
            physics=self.physics_kind,
            columns=self.columns,
            table=table,
            steps=steps,
            wall_time_s=wall_time_s,
            clearance=clearance,  # type: ignore[arg-type]  # None: the clearance part's, next
            status=status,
            message=message,
            mujoco_warnings=list(mujoco_warnings),
        )

    def finish(self) -> list[RunResult]:
        """Every vehicle's `RunResult`: its rows, and what the parts recorded."""
        rows = int(self.nrows.max()) if self.nrows.any() else 0
        eta, nu = frames.states_from_qpos_qvel(self._joints_q[:, :rows], self._joints_v[:, :rows])
        times = np.broadcast_to(
            (np.arange(rows) * self.grid.control_dt_s)[None, :, None], (self.n, rows, 1)
        )
        table = np.concatenate([times, eta, nu, self._logged[:, :rows]], axis=2)
        wall = time.perf_counter() - self.wall0
        results = []
        for i in range(self.n):
            result = self.result_of(
                i,
                table[i, : self.nrows[i]],
                steps=int(self.steps_done[i]),
                wall_time_s=wall,
                status=self.status[i],
                message=self.message[i],
                mujoco_warnings=self.mujoco_warnings[i],
            )
            # The events in the registry's order of finishing (a stable sort by time keeps
            # it): contacts, waypoints, faults, then what the controller did.
            for p in self._finishing:
                result = p.finish(i, result)
            result.events = sorted_events(result.events)
            result.scenario = self.given[i]  # the scenario as given, perturbations and all
            if result.scenario.paper_checks:
                result.paper_checks = evaluate_all(result)
            results.append(result)
        return results
