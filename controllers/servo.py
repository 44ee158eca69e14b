"""The LQ servo of section 3 as a controller of the protocol (controllers/protocol.py): the LQ,
the LQG (a Kalman filter between the instruments and the LQ) and the reconfigurable LQ (a
design per detected thruster fault, switched bumplessly), for N vehicles at once.

What the LQ reads of the measurement: the surge speed (per vehicle, through the water, the
DVL's water-track u_r, or over the ground, its bottom-track u: `through_water`), the gyros' q
and r, the depth sensor, the compass's pitch and heading. The pure steps are
`controllers.lq.lq_step` and `controllers.reconfigure.reconfigurable_step`; this class
carries their state from sample to sample and logs u_T (and, where asked, the commands before
the faults act, the integrators and the design; with a filter, its estimates and their
1-sigma).
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from controllers.estimator import FilterBank
from controllers.lq import LQController, LQOutput, gains_at, lq_step
from controllers.protocol import Command, Measurement
from controllers.reconfigure import (
    ControllerState,
    DesignPlan,
    ReconfigurableLQ,
    describe,
    design_index_at,
    initial_state,
    reconfigurable_step,
    switch_design,
)
from sim.events import Reconfigured

# The LQ's outputs u_Ti = eta_i - 1 (eq. 10).
UT_COLUMNS = ("uT1", "uT2", "uT3", "uT4")
# With [[faults]]: the controller's propeller commands (before the faults act; n1..n4 are
# what the propellers do), its integrator states after the sample, and the design it ran
# (0 nominal; controllers/reconfigure.py).
FAULT_COLUMNS = ("ncmd1", "ncmd2", "ncmd3", "ncmd4", "int_u", "int_Z", "int_psi", "design")
# The LQ's states as trajectory columns: the filter's estimates and their 1-sigma.
LQ_STATES = ("u", "q", "r", "z", "theta", "psi")
HAT_COLUMNS = tuple(f"{c}_hat" for c in LQ_STATES) + tuple(f"{c}_hat_sd" for c in LQ_STATES)
# What the LQ reads of a measurement (its surge is chosen per vehicle).
_READ = ("q", "r", "z", "theta", "psi")


@dataclass(frozen=True)
class Reconfiguration:
    """What the reconfigurable LQ is given when it is built: its design table and when each
    vehicle switches design (the detections of the scenario's faults)."""

    table: ReconfigurableLQ
    plan: DesignPlan

    def designs(self) -> list[str]:
        """What each design knows of the thrusters (summary.json's `faults.designs`)."""
        return [describe(h) for h in self.table.healths]


@dataclass
class LQServo:
    """The gain-scheduled LQ servo of N vehicles (`controller`: their stacked gain tables).

    `through_water` (N,) bool: the speed loop holds the speed through the water (the DVL's
    water-track reading) rather than over the ground. `estimator`: the LQG's filters (None:
    the LQ sees the readings). `reconfiguration`: the fault designs and their schedule (None:
    the nominal LQ). `log_faults`: log the fault columns (a scenario with faults)."""

    controller: LQController
    through_water: np.ndarray
    estimator: FilterBank | None = None
    reconfiguration: Reconfiguration | None = None
    log_faults: bool = False
    integral: np.ndarray = field(init=False)
    state: ControllerState | None = field(init=False, default=None)
    # Per vehicle, what the controller did (its design switches).
    events: list[list[Reconfigured]] = field(init=False)
    _logged: np.ndarray = field(init=False)
    _gains_speed: np.ndarray | None = field(init=False, default=None)
    _gains_held: tuple[np.ndarray, np.ndarray] = field(init=False)

    def __post_init__(self) -> None:
        n = len(self.through_water)
        self.integral = np.zeros((n, 3))
        self.events = [[] for _ in range(n)]
        if self.reconfiguration is not None:
            self.state = initial_state(n)
        self._logged = np.zeros((n, len(self.columns)))

    def _gains(self, speed: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """The gains at the commanded speeds, interpolated again only when they change (the
        commands hold for seconds: most samples reuse the last)."""
        if self._gains_speed is None or not np.array_equal(speed, self._gains_speed):
            self._gains_speed = speed.copy()
            self._gains_held = gains_at(self.controller, speed)
        return self._gains_held

    def restart(self, which: np.ndarray) -> None:
        """The vehicles `which` (indices) start again: integrators at 0, the nominal design,
        the filter from the next readings, no events."""
        self.integral[which] = 0.0
        if self.state is not None:
            integral, design, offset = (
                self.state.integral.copy(),
                self.state.design.copy(),
                self.state.offset.copy(),
            )
            integral[which], design[which], offset[which] = 0.0, 0, 0.0
            self.state = ControllerState(integral=integral, design=design, offset=offset)
        if self.estimator is not None:
            self.estimator.restart(which)
        for i in which:
            self.events[i] = []

    @property
    def columns(self) -> tuple[str, ...]:
        faults = FAULT_COLUMNS if self.log_faults else ()
        return UT_COLUMNS + faults + (HAT_COLUMNS if self.estimator is not None else ())

    def logged(self) -> np.ndarray:
        return self._logged

    def __call__(self, measurement: Measurement, command: Command) -> np.ndarray:
        cmd = command.rows()
        surge = np.where(self.through_water, measurement.u_r, measurement.u)
        y = np.column_stack([surge, measurement.rows(_READ)])
        seen = y
        if self.estimator is not None:
            valid = np.column_stack(
                [
                    np.where(self.through_water, measurement.fresh["u_r"], measurement.fresh["u"]),
                    measurement.fresh_rows(_READ),
                ]
            )
            seen = self.estimator.estimate(y, valid, cmd[:, 0])
        design = None
        if self.reconfiguration is None:
            out = lq_step(self.controller, seen, cmd, self.integral, self._gains(cmd[:, 0]))
        else:
            out, design = self._reconfigured(measurement.t, seen, cmd)
        self.integral = out.integral
        values = [out.u_T]
        if self.log_faults:
            d = np.zeros((len(cmd), 1)) if design is None else design
            values += [out.n_cmd, out.integral, d]
        if self.estimator is not None:
            self.estimator.remember(self.controller, out.n_cmd, seen[:, 0])
            values += list(self.estimator.values())
        self._logged = np.concatenate(values, axis=1)
        return out.n_cmd

    def _reconfigured(
        self, t: np.ndarray, y: np.ndarray, cmd: np.ndarray
    ) -> tuple[LQOutput, np.ndarray]:
        """One sample of the reconfigurable LQ at each vehicle's time t (N,): switch design
        bumplessly where a detection says so, then step. Returns the output and each
        vehicle's design (N, 1)."""
        r = self.reconfiguration
        assert r is not None and self.state is not None
        want = design_index_at(r.plan, t)
        changed = np.flatnonzero(want != self.state.design)
        if changed.size:
            self.state = switch_design(r.table, y, cmd, self.state, want)
            for i in changed:
                d = int(want[i])
                self.events[i].append(
                    Reconfigured(
                        t_s=round(float(t[i]), 9),
                        what=f"LQ design {d}: {describe(r.table.healths[d])}",
                        design=d,
                    )
                )
        out, self.state = reconfigurable_step(r.table, y, cmd, self.state)
        return out, self.state.design[:, None].astype(float)
