"""Thruster faults as a part of the loop: what the propellers do with the controller's commands
(sim/dynamics/faults.py), for N vehicles.

`actuate` turns the commands into what a lost, stuck, degraded or limited thruster does with
them, and gives the plant each thruster's thrust factor; `finish` adds each fault's onset and
detection to the events and the `FaultsRecord` (with what the reconfigurable LQ's designs know
of the thrusters, given when the part is built).
"""

from __future__ import annotations

import numpy as np

from sim.dynamics.faults import (
    Fault,
    FaultSchedule,
    apply_faults,
    fault_events,
    schedule_from_faults,
)
from sim.dynamics.vehicle import Vehicle
from sim.errors import InputError
from sim.run.parts.base import Part
from sim.run.records import FaultsRecord
from sim.run.result import RunResult
from sim.run.scenario import Scenario
from sim.world.plant import Plant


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


class FaultPart(Part):
    """The faults of a batch (`schedule`), acting on `plant`. `designs`: what each of the
    reconfigurable LQ's designs knows of the thrusters (None: no reconfiguration)."""

    def __init__(
        self,
        scenarios: list[Scenario],
        schedule: FaultSchedule,
        plant: Plant,
        *,
        designs: list[str] | None = None,
    ) -> None:
        self.scenarios = scenarios
        self.schedule = schedule
        self.plant = plant
        self.designs = designs
        self._factor: np.ndarray | None = None  # the thrust factors given last

    def actuate(self, k: int, t: float | np.ndarray, n_cmd: np.ndarray) -> np.ndarray:
        when = t if np.ndim(t) == 0 else np.asarray(t)[:, None]  # each vehicle's own time
        n, factor = apply_faults(self.schedule, when, n_cmd)
        self.plant.set_inputs(thrust_factor=factor)
        self._factor = factor
        return n

    def restart(self, which: np.ndarray, seeds: np.ndarray) -> None:
        """The vehicles `which` start again with every thruster whole, as a fresh run's first
        measurement sees them (their faults come again at their times)."""
        if self._factor is not None:
            factor = np.array(self._factor, dtype=float)
            factor[which] = 1.0
            self.plant.set_inputs(thrust_factor=factor)
            self._factor = factor

    def finish(self, i: int, result: RunResult) -> RunResult:
        sc = self.scenarios[i]
        result.events = [*result.events, *fault_events(self.schedule, i)]
        if sc.faults:
            result.faults = FaultsRecord(
                entries=tuple(sc.faults),
                schedule=self.schedule.vehicles(slice(i, i + 1)),
                reconfigure=bool(sc.controller and sc.controller.reconfigure),
                designs=None if self.designs is None else tuple(self.designs),
            )
        return result
