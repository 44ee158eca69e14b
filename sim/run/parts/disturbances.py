"""External disturbances as a part of the loop (`[[disturbances]]`,
sim/run/sections/disturbances.py): a force and moment about each vehicle's body origin over
time windows, given to the physics as the plant's wrench input.

At `begin` of each control sample the part sums, per vehicle, the entries whose window holds
the vehicle's own run time t (a ramp at its fraction (t - t_s) / duration_s), turns the
earth-frame ones into the body frame with the attitude at the start of the sample, and holds
the sum over the sample's physics steps (zero-order hold), in every path: the plugin and the
Python force law add it to the surface effects' own wrench. Its columns (`DIST_COLUMNS`) are
the applied force and moment in the earth frame (NED). The wrench is a function of each
vehicle's run time alone, so a vehicle started again (`restart`) needs nothing of the part:
its next `begin` reads its new time.
"""

from __future__ import annotations

import numpy as np

from sim.run.parts.base import Context, Part
from sim.run.scenario import Scenario
from sim.run.sections.base import TIME_SLACK_S
from sim.run.sections.disturbances import DIST_COLUMNS
from sim.world import frames
from sim.world.plant import Plant


class DisturbancePart(Part):
    """The disturbances of the batch's `scenarios`, given to `plant` as its wrench input; its
    columns: the applied force and moment in the earth frame (NED), what acted over the
    sample that starts at the row's time."""

    columns = DIST_COLUMNS

    def __init__(self, scenarios: list[Scenario], plant: Plant) -> None:
        self.plant = plant
        self.n = len(scenarios)
        rows = [(i, d) for i, sc in enumerate(scenarios) for d in sc.disturbances]
        self._vehicle = np.array([i for i, _ in rows], dtype=np.int64)
        self._start = np.array([d.t_s for _, d in rows])
        self._duration = np.array([d.duration_s for _, d in rows])
        self._earth = np.array([d.frame == "earth" for _, d in rows])
        self._ramp = np.array([d.shape == "ramp" for _, d in rows])
        self._wrench = np.array([[*d.force_N, *d.moment_Nm] for _, d in rows]).reshape(-1, 6)
        self._applied = np.zeros((self.n, 6))  # the earth-frame wrench of the last `begin`

    def factors(self, t: float | np.ndarray) -> np.ndarray:
        """Each entry's fraction of its full value at its vehicle's run time t (s): 1 over a
        step's window, (t - t_s) / duration_s over a ramp's, 0 outside (the window's start
        and end on the control grid, compared with the schema's slack)."""
        when = np.broadcast_to(np.asarray(t, dtype=float), (self.n,))[self._vehicle]
        since = when - self._start
        inside = (since > -TIME_SLACK_S) & (since < self._duration - TIME_SLACK_S)
        ramp = np.clip(since / self._duration, 0.0, 1.0)
        return np.where(inside, np.where(self._ramp, ramp, 1.0), 0.0)

    def begin(self, k: int, t: float | np.ndarray) -> None:
        weighted = self._wrench * self.factors(t)[:, None]
        body = np.zeros((self.n, 6))
        earth = np.zeros((self.n, 6))
        np.add.at(body, self._vehicle[~self._earth], weighted[~self._earth])
        np.add.at(earth, self._vehicle[self._earth], weighted[self._earth])
        qpos, _ = self.plant.joint_state()
        # Body to NED at the start of the sample (frames: R_mj = T R_ned T).
        R = frames.rotation_ned_from_mj(frames.rotation_mj_from_quat(qpos[:, 3:7]))
        Rt = np.swapaxes(R, 1, 2)
        wrench = body.copy()
        applied = earth.copy()
        for j in (slice(0, 3), slice(3, 6)):  # the force, then the moment: vectors alike
            wrench[:, j] += np.einsum("nij,nj->ni", Rt, earth[:, j])
            applied[:, j] += np.einsum("nij,nj->ni", R, body[:, j])
        self.plant.set_inputs(wrench=wrench)
        self._applied = applied

    def log(self) -> np.ndarray:
        return self._applied.copy()


def build(context: Context) -> DisturbancePart | None:
    """The disturbances' part of a batch where any scenario has `[[disturbances]]`."""
    if not any(sc.disturbances for sc in context.scenarios):
        return None
    return DisturbancePart(context.scenarios, context.plant)
