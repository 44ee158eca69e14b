"""The clearance tracker as a part of the loop: the hull's distance to the basin's walls,
floor and surface after every physics step, from the poses the plant recorded
(sim/world/clearance.py::ClearanceTracker), fed in vectorised chunks; at the end, each
vehicle's clearance report and its contact events."""

from __future__ import annotations

from collections.abc import Callable

import numpy as np

from sim.dynamics.surface import Capsule
from sim.run.parts.base import Context, Part
from sim.run.result import RunResult
from sim.run.scenario import Scenario
from sim.run.setup import margins_of
from sim.world import frames
from sim.world.clearance import ClearanceTracker
from sim.world.plant import Plant, Steps
from sim.world.tank import Tank
from sim.world.vehicle_model import hull_capsule

# How many vehicle-samples of physics steps the clearance tracker takes at a time: enough
# that numpy's per-call cost vanishes, few enough to stay small in memory (about 10 MB).
_TRACK_CHUNK_VEHICLE_SAMPLES = 4096


def rotations(qpos: np.ndarray) -> np.ndarray:
    """Body-to-NED rotations (..., 3, 3) of free-joint qpos (..., 7)."""
    return frames.rotation_ned_from_mj(frames.rotation_mj_from_quat(qpos[..., 3:7]))


class ClearancePart(Part):
    """The clearances of N vehicles in `tank`, from their hull capsule, against each
    scenario's `[checks]` margins; the per-step series is kept for a single run."""

    def __init__(
        self,
        scenarios: list[Scenario],
        tank: Tank,
        capsule: Capsule,
        plant: Plant,
        *,
        keep_series: bool | None = None,
        loop_time: Callable[[], float] | None = None,
    ) -> None:
        """`keep_series` (default: for a single run) keeps every step's clearances;
        `loop_time()` the loop's time, at which vehicles started again (`restart`) start."""
        n = len(scenarios)
        self.scenarios = scenarios
        self.plant = plant
        self._loop_time = loop_time
        self.tracker = ClearanceTracker(
            tank,
            capsule,
            nsim=n,
            margins=[margins_of(sc) for sc in scenarios],
            keep_series=n == 1 if keep_series is None else keep_series,
        )
        self._pending: list[Steps] = []
        self._n = n
        qpos, _ = plant.joint_state()
        pos0 = frames.FLIP * qpos[:, None, :3]
        self.tracker.update(
            np.zeros(1), pos0, rotations(qpos)[:, None], np.ones((n, 1), dtype=bool)
        )

    def after_physics(self, k: int, steps: Steps) -> None:
        self._pending.append(steps)
        if len(self._pending) * self._n >= _TRACK_CHUNK_VEHICLE_SAMPLES:
            self.flush()

    def flush(self) -> None:
        """Feed the recorded steps to the tracker in one vectorised call, and forget them."""
        pending = self._pending
        if not pending:
            return
        t = np.concatenate([s.t for s in pending])
        qpos = np.concatenate([s.qpos for s in pending], axis=1)
        valid = np.concatenate([s.valid for s in pending], axis=1)
        self.tracker.update(t, frames.FLIP * qpos[..., :3], rotations(qpos), valid)
        pending.clear()

    def flush_if_near(self) -> None:
        """Flush the recorded steps where they may matter now (a vehicle in contact, or near
        enough to a face to touch it or to break a margin: `ClearanceTracker.may_matter`), so
        that the tracker's `in_contact`, `margin_broken` and contact events are current after
        every sample; steps far from every face wait for a larger chunk (what the tracker
        makes of its steps does not depend on how they are chunked). Called after every
        sample, it looks at that sample's steps only: the earlier ones waiting were far."""
        pending = self._pending
        if not pending:
            return
        last = pending[-1]
        near = self.tracker.in_contact.any() or self.tracker.may_matter(
            last.t, last.qpos, last.valid
        )
        if near:
            self.flush()

    def restart(self, which: np.ndarray, seeds: np.ndarray) -> None:
        """The vehicles `which` start again now, at the loop's time (`restart_at`)."""
        if self._loop_time is None:
            raise ValueError("a clearance part restarts vehicles at the loop's time: loop_time")
        self.restart_at(which, self._loop_time())

    def restart_at(self, which: np.ndarray, t0: float) -> None:
        """The vehicles `which` start again at the steps' time t0 (s), placed at their
        initial poses: their clearances and contacts count from those on, as a fresh run's
        (their margins' windows start with them)."""
        self.flush()
        qpos, _ = self.plant.joint_state()
        qpos = qpos[which]
        self.tracker.restart(which, t0, frames.FLIP * qpos[:, :3], rotations(qpos))

    def finish(self, i: int, result: RunResult) -> RunResult:
        self.flush()
        sc = self.scenarios[i]
        result.clearance = self.tracker.report(
            i,
            scenario=sc.name,
            path=sc.path,
            tank=result.tank,
            dt_s=sc.run.dt_s,
            status=result.status,
            message=result.message,
        )
        result.events = [*self.tracker.events[i], *result.events]
        return result


def build(context: Context) -> ClearancePart:
    """Every batch's clearances, of its hull's capsule in its basin; the per-step series kept
    for a single run that logs its rows."""
    return ClearancePart(
        context.scenarios,
        context.tank,
        hull_capsule(context.model),
        context.plant,
        keep_series=None if context.log else False,
        loop_time=context.loop_time,
    )
