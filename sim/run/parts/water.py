"""The current as a part of the loop: each vehicle's water field (scenario `[current]`; the
field itself is sim/dynamics/current.py, built from the scenario once, by
sim/run/setup.py::setup), evaluated once per control sample for N vehicles.

Its stages: `begin` gives the plant the sample's input block (`set_inputs(current=...)`,
evaluated by both physics paths at every RK4 stage); `sense` makes the truth of the DVL's
water-track reading (the velocity relative to the water at the body origin); `finish` gives a
vehicle with a current the trajectory columns u_r, v_r, w_r; `restart` starts a vehicle's
water again with its run (a step-by-step environment's reset): a varying current's process
from its own `[current.variation] seed`, as a fresh run of the scenario draws it whatever its
`[run] seed`.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import replace

import numpy as np

from controllers.protocol import MEASURED, Measurement
from sim.dynamics.current import BaseProcess, CurrentField, sample_inputs
from sim.dynamics.kinematics import rotations_ned
from sim.run.parts.base import Context, Part
from sim.run.result import CURRENT_COLUMNS, RunResult
from sim.world import frames
from sim.world.plant import Plant

_WATER_ROWS = [MEASURED.index(n) for n in ("u_r", "v_r", "w_r")]


class WaterPart(Part):
    """The currents of a batch's N vehicles (None where a vehicle has none), on the control
    grid of period `sample_s`, given to `plant`. Each vehicle's base velocity comes from its
    own `BaseProcess` (its own seed), so a batch equals its single runs."""

    def __init__(
        self,
        fields: list[CurrentField | None],
        sample_s: float,
        plant: Plant,
        *,
        keep_history: bool = True,
    ) -> None:
        """`keep_history`: keep every sample's base velocity (what `finish` needs for the
        u_r columns); a loop that does not log rows keeps only the samples at hand."""
        self.fields = fields
        self.sample_s = sample_s
        self.plant = plant
        self.keep_history = keep_history
        self._processes = [None if f is None else BaseProcess(f, sample_s) for f in fields]
        # The depth profile's factor: 0 without a current, 1 for a uniform one (the same at
        # every depth), looked up per sample for the vehicles with a profile (`_profiled`).
        self._factors = np.array([0.0 if f is None else 1.0 for f in fields])
        self._profiled = [i for i, f in enumerate(fields) if f is not None and not f.uniform]
        self._knots: dict[int, np.ndarray] = {}  # b_k, each (N, 3)
        self._next = 0  # the next sample whose knot the processes give
        self._k = 0
        # Vehicles started again whose process starts afresh at the next `begin`: the part
        # learns the loop's sample there (a restart may come before or after the sample's
        # knots were drawn).
        self._pending = np.zeros(len(fields), dtype=bool)

    @classmethod
    def build(
        cls,
        fields: Sequence[CurrentField | None],
        sample_s: float,
        plant: Plant,
        *,
        keep_history: bool = True,
    ) -> WaterPart | None:
        """The batch's currents, each vehicle's field as its setup built it
        (sim/run/setup.py::Setup.field), or None when no vehicle has a `[current]`."""
        if all(f is None for f in fields):
            return None
        return cls(list(fields), sample_s, plant, keep_history=keep_history)

    def has(self, i: int) -> bool:
        return self.fields[i] is not None

    def _knot(self, k: int) -> np.ndarray:
        while self._next <= k:
            self._knots[self._next] = np.array(
                [np.zeros(3) if p is None else p.next() for p in self._processes]
            )
            self._next += 1
        return self._knots[k]

    def inputs(self, k: int) -> np.ndarray:
        """(N, 7) the input block of sample k for every vehicle: b_k, (b_k+1 - b_k)/h and
        t_k = k h (zeros for a vehicle without a current: still water). The measurement that
        follows is at t_k."""
        self._k = k
        t_k = k * self.sample_s
        start, end = self._knot(k), self._knot(k + 1)
        if len(start) == 1:
            return sample_inputs(start[0], end[0], t_k, self.sample_s)[None, :]
        # sample_inputs for every vehicle at once: the same elementwise arithmetic
        rate = (end - start) / self.sample_s
        return np.concatenate([start, rate, np.full((len(start), 1), float(t_k))], axis=1)

    def restart(self, which: np.ndarray, seeds: np.ndarray) -> None:
        """The vehicles `which` start their runs again at the next sample: there each one's
        base velocity is b_0 of a fresh `BaseProcess` of its field. Its seed is the field's
        own (`[current.variation] seed`), not the run seeds `seeds`: a run's water does not
        depend on `[run] seed`, so an episode is the run of the scenario with that seed."""
        self._pending[np.asarray(which, dtype=int)] = True

    def _start_again(self, k: int) -> None:
        """The pending vehicles' processes afresh from sample k: the knots already drawn
        from sample k on (the loop has read sample k - 1: at most k + 1) are redrawn for
        them, in order, the others' kept. With every vehicle pending the knots from k on are
        forgotten: the loop may start again from an earlier sample (its clock too)."""
        pending = self._pending
        if pending.all():
            self._processes = [
                None if f is None else BaseProcess(f, self.sample_s) for f in self.fields
            ]
            self._knots = {j: b for j, b in self._knots.items() if j < k}
            self._next = k
            pending[:] = False
            return
        for i in np.flatnonzero(pending):
            f = self.fields[i]
            if f is None or f.steady:
                continue  # b is the same at every sample: nothing to start again
            process = BaseProcess(f, self.sample_s)
            self._processes[i] = process
            for j in range(k, self._next):
                self._knots[j][i] = process.next()
        pending[:] = False

    def begin(self, k: int, t: float | np.ndarray) -> None:
        if self._pending.any():
            self._start_again(k)
        if not self.keep_history:
            for old in [j for j in self._knots if j < k]:
                del self._knots[old]
        self.plant.set_inputs(current=self.inputs(k))

    def velocity_in_body(self, k: int, z: np.ndarray, R_ned: np.ndarray) -> np.ndarray:
        """(N, 3) v_c = R^T f(z) b_k for every vehicle at sample k (body FRD, m/s), for the
        NED depths z (N,) and body-to-NED rotations R_ned (N, 3, 3)."""
        b = self._knot(k)
        factor = self._factors.copy()
        for i in self._profiled:
            factor[i] = self.fields[i].profile.factor(float(z[i]))[0]  # type: ignore[union-attr]
        c = factor[:, None] * b
        return np.einsum("nji,nj->ni", R_ned, c)

    def sense(self, k: int, t: float | np.ndarray, meas: Measurement) -> None:
        """The truth of the DVL's water-track reading: the bottom-track velocity minus the
        current at each vehicle's body origin, at the latest sample given to `inputs`."""
        qpos, _ = self.plant.joint_state()
        R_ned = frames.rotation_ned_from_mj(frames.rotation_mj_from_quat(qpos[:, 3:7]))
        z = -qpos[:, 2]  # NED depth of the body origin (MuJoCo's world z is up)
        water = self.velocity_in_body(self._k, z, R_ned)
        velocity = meas.rows(("u", "v", "w"))
        meas.values[_WATER_ROWS] = (velocity - water).T

    def finish(self, i: int, result: RunResult) -> RunResult:
        """Vehicle i's result with the relative-velocity columns u_r, v_r, w_r (body FRD,
        m/s: the velocity through the water at each row), if it has a current."""
        if not self.has(i):
            return result
        table = result.table
        rows = table.shape[0]
        f = self.fields[i]
        assert f is not None
        b = np.array([self._knot(k)[i] for k in range(rows)])
        z = result.column("z")
        factor = np.array([f.profile.factor(float(zk))[0] for zk in z])
        c = factor[:, None] * b
        R = rotations_ned(result.column("phi"), result.column("theta"), result.column("psi"))
        v = np.column_stack([result.column(n) for n in ("u", "v", "w")])
        relative = v - np.einsum("nji,nj->ni", R, c)
        return replace(
            result,
            table=np.concatenate([table, relative], axis=1),
            columns=(*result.columns, *CURRENT_COLUMNS),
        )


def build(context: Context) -> WaterPart | None:
    """The batch's currents, each vehicle's field as its setup built it; None in still water.
    A loop that does not log rows keeps only the samples at hand."""
    fields = [s.field for s in context.setups]
    return WaterPart.build(fields, context.control_dt_s, context.plant, keep_history=context.log)
