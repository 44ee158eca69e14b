"""Between MuJoCo's truth and the LQ, for N vehicles: the instruments the paper names
(sim/run/instruments.py) and, with `[controller] estimator = "kalman"`, the Kalman filter
on the LQ's own linear model (controllers/estimator.py): the LQ becomes an LQG.

The pure functions work on arrays over vehicles; `Sensing` carries those arrays for a batch.
Vehicles that share an instrument model (their grade and overrides) are stepped together, as
are vehicles that share a filter; each vehicle's noise comes from its own seed, so a batch
equals its single runs bit for bit. The ideal grade (the default, the paper's simulation) is
every state measured exactly: the readings are the truth, and no instrument is stepped.
"""

from __future__ import annotations

import json
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from controllers.config import LoadedLQConfig
from controllers.estimator import (
    KalmanFilter,
    applied_input,
    design_kalman,
    kalman_init,
    kalman_step,
)
from controllers.lq import LQController, LQDesign
from sim.errors import InputError
from sim.run.instruments import (
    InstrumentModel,
    InstrumentState,
    LoadedSensors,
    instrument_model,
    instruments_init,
    instruments_step,
    load_sensors,
    lq_measurement,
    lq_measurement_std,
    truth_channels,
)
from sim.run.scenario import Scenario
from sim.world.vehicle_model import SensorReadings

LQ_COLUMNS = ("u_cmd", "z_cmd", "psi_cmd", "uT1", "uT2", "uT3", "uT4")
# The LQ's states as trajectory columns: estimates, their 1-sigma, and the raw readings.
_LQ_STATE_COLUMNS = ("u", "q", "r", "z", "theta", "psi")
HAT_COLUMNS = tuple(f"{c}_hat" for c in _LQ_STATE_COLUMNS) + tuple(
    f"{c}_hat_sd" for c in _LQ_STATE_COLUMNS
)
MEAS_COLUMNS = tuple(f"{c}_meas" for c in _LQ_STATE_COLUMNS)


@dataclass
class _Instruments:
    """The vehicles `idx` that share one instrument model, and their state."""

    idx: np.ndarray
    model: InstrumentModel
    state: InstrumentState
    loaded: LoadedSensors


@dataclass
class _Filter:
    """The vehicles `idx` that share one Kalman filter: its estimate x_hat (n, 6), covariance
    P (n, 6, 6) and the last applied input u_applied (n, 4)."""

    idx: np.ndarray
    filter: KalmanFilter
    grade: str
    x_hat: np.ndarray | None = None
    P: np.ndarray | None = None
    u_applied: np.ndarray | None = None


@dataclass
class Sensing:
    """The instruments and filters of N vehicles."""

    nsim: int
    instruments: list[_Instruments]
    filters: list[_Filter] = field(default_factory=list)
    exact: bool = True

    @property
    def columns(self) -> tuple[str, ...]:
        """The trajectory columns this adds: estimates with a filter, readings when the
        instruments are not exact."""
        return (HAT_COLUMNS if self.filters else ()) + (() if self.exact else MEAS_COLUMNS)

    def sense(self, meas: SensorReadings, surge: np.ndarray, t: float) -> tuple[np.ndarray, ...]:
        """(y, valid) (N, 6): the readings of the LQ's [u, q, r, Z, theta, psi] at time t and
        whether each is fresh. `surge` (N,) is the DVL's surge truth (over the ground, or
        through the water in a water-track mode)."""
        velocity = meas.velocity.copy()
        velocity[:, 0] = surge
        truth = truth_channels(
            gyro=meas.gyro,
            accel=meas.accel,
            velocity=velocity,
            depth=meas.depth,
            attitude=meas.attitude,
        )
        if self.exact:
            y, valid = lq_measurement(truth, np.ones(truth.shape, dtype=bool))
            return y, valid
        readings = np.empty_like(truth)
        fresh = np.empty(truth.shape, dtype=bool)
        for g in self.instruments:
            readings[g.idx], fresh[g.idx], g.state = instruments_step(
                g.model, truth[g.idx], g.state, t
            )
        return lq_measurement(readings, fresh)

    def estimate(self, y: np.ndarray, valid: np.ndarray, speed_cmd: np.ndarray) -> np.ndarray:
        """What the LQ sees (N, 6): the readings, or the filter's estimate (its first sample
        initialised from the readings, then predict with the applied input and update)."""
        if not self.filters:
            return y
        out = y.copy()
        for f in self.filters:
            i = f.idx
            if f.x_hat is None:
                f.x_hat, f.P = kalman_init(f.filter, y[i])
            else:
                f.x_hat, f.P = kalman_step(
                    f.filter, f.x_hat, f.P, y[i], valid[i], f.u_applied, speed_cmd[i]
                )
            out[i] = f.x_hat
        return out

    def remember(self, ctrl: LQController, n_cmd: np.ndarray, speed_used: np.ndarray) -> None:
        """The u_T the saturated propeller commands apply, for each filter's next prediction."""
        if self.filters:
            u_T = applied_input(ctrl, n_cmd, speed_used)
            for f in self.filters:
                f.u_applied = u_T[f.idx]

    def values(self, y: np.ndarray) -> list[np.ndarray]:
        """The values of `columns` at this sample, (N, k) each."""
        out = []
        if self.filters:
            x_hat, sd = np.empty((self.nsim, 6)), np.empty((self.nsim, 6))
            for f in self.filters:
                x_hat[f.idx] = f.x_hat
                sd[f.idx] = np.sqrt(np.diagonal(f.P, axis1=-2, axis2=-1))
            out += [x_hat, sd]
        if not self.exact:
            out.append(y)
        return out

    def summary(self, i: int) -> dict[str, Any] | None:
        """summary.json's `sensors` of vehicle i: the grade, every instrument value with its
        source, and the filter's noise; None with ideal instruments and no filter."""
        if self.exact and not self.filters:
            return None
        g = next(g for g in self.instruments if i in g.idx)
        out: dict[str, Any] = {
            "grade": g.loaded.grade,
            "parameters_file": str(g.loaded.path),
            "values": g.loaded.params.model_dump(mode="json"),
            "provenance": g.loaded.provenance,
            "estimator": "kalman" if self.filters else "none",
        }
        for f in self.filters:
            if i in f.idx:
                out["kalman"] = {
                    "designed_for_grade": f.grade,
                    "measurement_std": np.sqrt(np.diagonal(f.filter.R)).tolist(),
                    "states": list(_LQ_STATE_COLUMNS),
                }
        return out


def _loaded_sensors(scenario: Scenario) -> LoadedSensors:
    sc = scenario.sensors
    return load_sensors(
        scenario.resolve(sc.parameters),
        sc.grade,
        overrides=sc.overrides,
        overrides_source=scenario.path,
    )


def _groups(keys: list[str]) -> list[np.ndarray]:
    seen: dict[str, list[int]] = {}
    for i, key in enumerate(keys):
        seen.setdefault(key, []).append(i)
    return [np.array(v) for v in seen.values()]


def build_sensing(
    scenarios: list[Scenario],
    loaded_lq: list[LoadedLQConfig],
    designs: list[tuple[str, list[LQDesign]] | None],
) -> Sensing:
    """The instruments of each scenario's `[sensors]` and, with `estimator = "kalman"`, its
    filter on `designs[i]` (the LQ designs behind vehicle i's gains). The vehicles of a batch
    must agree on whether their instruments are exact and whether they filter (the
    trajectory's columns). `designs[i]` is (the design's key, its designs), or None without
    a filter."""
    N = len(scenarios)
    dt = scenarios[0].run.control_dt_s
    loaded = [_loaded_sensors(sc) for sc in scenarios]
    models = [
        instrument_model(ls.params, dt_s=dt, dvl_dropouts_s=sc.sensors.dvl_dropouts_s)
        for ls, sc in zip(loaded, scenarios, strict=True)
    ]
    keys = [
        json.dumps([ls.params.model_dump(mode="json"), sc.sensors.dvl_dropouts_s])
        for ls, sc in zip(loaded, scenarios, strict=True)
    ]
    instruments = []
    for idx in _groups(keys):
        seeds = [scenarios[i].run.seed for i in idx]
        model = models[idx[0]]
        instruments.append(_Instruments(idx, model, instruments_init(model, seeds), loaded[idx[0]]))
    exact = {m.exact for m in models}
    kalman = {sc.controller is not None and sc.controller.estimator == "kalman" for sc in scenarios}
    if len(exact) > 1 or len(kalman) > 1:
        raise ValueError(
            "a batch's vehicles must agree on ideal instruments or not, and on the estimator"
        )
    sensing = Sensing(nsim=N, instruments=instruments, exact=exact.pop())
    if kalman.pop():
        filters, fkeys = [], []
        for i, sc in enumerate(scenarios):
            design_key, lq_designs = designs[i]
            f, grade = _filter(sc, loaded_lq[i], lq_designs, loaded[i], dt)
            filters.append((f, grade))
            fkeys.append(json.dumps([design_key, f.R.tolist(), f.process_std.tolist()]))
        for idx in _groups(fkeys):
            f, grade = filters[idx[0]]
            sensing.filters.append(_Filter(idx, f, grade))
    return sensing


def _filter(
    scenario: Scenario,
    loaded_lq: LoadedLQConfig,
    designs: list[LQDesign] | None,
    run: LoadedSensors,
    dt: float,
) -> tuple[KalmanFilter, str]:
    """The Kalman filter on the LQ's designs: R from the sensors grade it is designed for,
    process noise from the weights file's [kalman] table."""
    c = scenario.controller
    assert c is not None and designs is not None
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
        zero = ", ".join(n for n, v in zip(_LQ_STATE_COLUMNS, std, strict=True) if v <= 0)
        raise InputError(
            scenario.path, key, f"the Kalman filter needs noisy readings; none on {zero}"
        )
    return design_kalman(designs, process_std=noise.vector, measurement_std=std), grade
