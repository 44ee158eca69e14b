"""Typed records of a run beyond its table: the thruster faults, the instruments and the
filter, the waypoint guidance's progress, the surface effects. The runner's parts make them
(sim/run/parts/), the readers (the warnings, the recording, summary.json) read their fields,
and `as_json()` is summary.json's form of each: its fields as they are
(`sim.events.fields_json`) where summary.json holds them so, its own layout where it does not.

A feature's own record (`Record`) goes into `RunResult.records` under its summary.json key:
the readers take it from there without naming it, its `as_json()` into summary.json, its
`warnings()` into the run's warnings, its `arrows()` into the recording.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from sim.dynamics.faults import FaultSchedule, failed_mask, thrust_factors
from sim.events import fields_json
from sim.run.sections.faults import FaultEntry

# Digits kept in warnings (as in the clearance report): stable JSON.
WARNING_DIGITS = 9


def rounded(x: float | None) -> float | None:
    """A warning's value, rounded to `WARNING_DIGITS` (None stays None)."""
    return None if x is None else round(float(x), WARNING_DIGITS)


def warning(kind: str, message: str, t_s: float | None, position_m: Any, **values: Any) -> dict:
    """One warning of a run (sim/run/warnings.py): its `kind`, one-line `message`, when and
    where (NED, m) it began, then the values of its kind, each key with its unit's suffix."""
    pos = None if position_m is None else [rounded(v) for v in position_m]
    return {"kind": kind, "message": message, "t_s": rounded(t_s), "position_m": pos, **values}


@dataclass(frozen=True)
class ForceArrows:
    """A force the recording draws as an arrow on the vehicle, one per trajectory row:
    `force_N` (rows, 3) in the earth frame (NED, N), drawn at the thrusters' arrows' scale
    with its tip at the body origin (a push on the hull), under /world/`name`."""

    name: str
    label: str
    rgba: tuple[int, int, int, int]
    force_N: np.ndarray


class JsonRecord:
    """A typed result a user reads of a run (its fields are attributes); `as_dict()` gives
    summary.json's form of it, `as_json()`."""

    def as_json(self) -> Any:
        raise NotImplementedError

    def as_dict(self) -> Any:
        """`as_json()`: summary.json's form (JSON values, keys with their units' suffixes)."""
        return self.as_json()


class Record(JsonRecord):
    """A feature's record of one vehicle's run, in `RunResult.records` under its summary.json
    key (the part that makes it puts it there in its `finish`)."""

    def as_json(self) -> Any:
        """summary.json's form of the record (JSON values, keys with their units' suffixes)."""
        raise NotImplementedError

    def warnings(self) -> list[dict[str, Any]]:
        """What the record has to warn of (`warning(...)` dicts), after the run's own kinds
        up to `paper_check` (sim/run/warnings.py)."""
        return []

    def arrows(self) -> tuple[ForceArrows, ...]:
        """The forces the recording draws of it."""
        return ()


@dataclass(frozen=True)
class FaultsRecord(JsonRecord):
    """A vehicle's thruster faults (`entries`, as the scenario gives them; `schedule`, the
    one-vehicle schedule they make), whether its LQ reconfigures, and what each of the
    controller's designs knows of the thrusters (None without a reconfigurable LQ)."""

    entries: tuple[FaultEntry, ...]
    schedule: FaultSchedule
    reconfigure: bool
    designs: tuple[str, ...] | None = None

    def failed(self, t: np.ndarray) -> np.ndarray:
        """(len(t), K) bool: the thruster is lost or stuck at each time (its fault has begun,
        its propeller no longer follows the command)."""
        return failed_mask(self.schedule, np.asarray(t, dtype=float))[:, 0, :]

    def thrust_factor(self, t: np.ndarray) -> np.ndarray:
        """(len(t), K) each thruster's thrust factor at each time (a degraded one's, once its
        fault has begun; 1 otherwise)."""
        return thrust_factors(self.schedule, np.asarray(t, dtype=float))[:, 0, :]

    def as_json(self) -> dict[str, Any]:
        out: dict[str, Any] = {
            "faults": [f.model_dump(mode="json", exclude_none=True) for f in self.entries],
            "reconfigure": self.reconfigure,
        }
        if self.designs is not None:
            out["designs"] = list(self.designs)
        return out


@dataclass(frozen=True)
class KalmanRecord(JsonRecord):
    """The LQG's filter of a vehicle: the sensors grade its measurement noise is designed for,
    that noise (1-sigma of each state's reading) and the states it estimates."""

    designed_for_grade: str
    measurement_std: tuple[float, ...]
    states: tuple[str, ...]

    def as_json(self) -> dict[str, Any]:
        return fields_json(self)


@dataclass(frozen=True)
class SensingRecord(JsonRecord):
    """A vehicle's instruments: their grade, the file and values they came from with each
    value's provenance, and the estimator between them and the controller."""

    grade: str
    parameters_file: Path
    values: dict[str, Any]
    provenance: dict[str, str]
    estimator: str  # "kalman" or "none"
    kalman: KalmanRecord | None = None
    # Dotted keys of the sensors file left out of `values`, `provenance` and summary.json's
    # units: what only navigation reads, in a run that uses none of it
    # (sim.run.instruments.navigation_only_keys).
    hidden: frozenset[str] = frozenset()

    def as_json(self) -> dict[str, Any]:
        values = {
            name: (
                {k: v for k, v in entries.items() if f"{name}.{k}" not in self.hidden}
                if isinstance(entries, dict)
                else entries
            )
            for name, entries in self.values.items()
        }
        out: dict[str, Any] = {
            "grade": self.grade,
            "parameters_file": str(self.parameters_file),
            "values": values,
            "provenance": {k: v for k, v in self.provenance.items() if k not in self.hidden},
            "estimator": self.estimator,
        }
        if self.kalman is not None:
            out["kalman"] = self.kalman.as_json()
        return out


# [navigation]'s trajectory columns (sim/run/parts/navigation.py logs them): the estimate and
# its 1-sigma, the correlation of its x and y errors, the calibration errors estimated, and the
# fixes used and rejected at the sample.
NAV_COLUMNS = (
    "x_hat",
    "y_hat",
    "x_hat_sd",
    "y_hat_sd",
    "xy_hat_corr",
    "dvl_scale_hat",
    "heading_error_hat",
    "fixes_used",
    "fixes_rejected",
)


@dataclass(frozen=True)
class NavigationRecord(JsonRecord):
    """A vehicle's navigation (sim/run/parts/navigation.py): the filter's kind and settings,
    the acoustic instrument's values with their provenance, what its fixes did, the
    instruments' calibration residuals drawn for the run (the truth the filter had to find),
    and where it thought it was against where it was: the largest horizontal error, its time
    and both positions, the final and RMS errors, and the fraction of samples whose true x
    (and y) lay within 2 sigma of the estimate."""

    type: str
    fixes: str
    dead_reckoning: bool
    states: tuple[str, ...]
    settings: dict[str, Any]
    acoustic_values: dict[str, Any] | None
    acoustic_provenance: dict[str, str] | None
    counts: dict[str, int]
    residuals: dict[str, float] | None
    gates: dict[str, float]
    max_error_m: float
    max_error_t_s: float
    max_error_position_m: tuple[float, float]
    max_error_estimate_m: tuple[float, float]
    final_error_m: float
    rms_error_m: float
    within_2sd_x: float
    within_2sd_y: float

    @classmethod
    def from_run(
        cls,
        result: Any,
        *,
        section: Any,
        states: tuple[str, ...],
        acoustic_values: dict[str, Any] | None,
        acoustic_provenance: dict[str, str] | None,
        counts: dict[str, int],
        residuals: dict[str, float] | None,
        gates: dict[str, float],
    ) -> NavigationRecord:
        """The record of `result` (a RunResult with the navigation's columns)."""
        t = result.column("t")
        x, y = result.column("x"), result.column("y")
        xh, yh = result.column("x_hat"), result.column("y_hat")
        sx, sy = result.column("x_hat_sd"), result.column("y_hat_sd")
        err = np.hypot(x - xh, y - yh)
        k = int(np.argmax(err)) if err.size else 0
        empty = err.size == 0
        settings = section.model_dump(mode="json", exclude={"lbl", "usbl"})
        if section.lbl is not None:
            settings["lbl"] = section.lbl.model_dump(mode="json", exclude_none=True)
        if section.usbl is not None:
            settings["usbl"] = section.usbl.model_dump(mode="json", exclude_none=True)
        return cls(
            type=section.type,
            fixes=section.fixes,
            dead_reckoning=section.dead_reckoning,
            states=tuple(states),
            settings=settings,
            acoustic_values=acoustic_values,
            acoustic_provenance=acoustic_provenance,
            counts=dict(counts),
            residuals=residuals,
            gates=gates,
            max_error_m=0.0 if empty else float(err[k]),
            max_error_t_s=0.0 if empty else round(float(t[k]), 9),
            max_error_position_m=(0.0, 0.0) if empty else (float(x[k]), float(y[k])),
            max_error_estimate_m=(0.0, 0.0) if empty else (float(xh[k]), float(yh[k])),
            final_error_m=0.0 if empty else float(err[-1]),
            rms_error_m=0.0 if empty else float(np.sqrt(np.mean(err**2))),
            within_2sd_x=1.0 if empty else float(np.mean(np.abs(x - xh) <= 2.0 * sx)),
            within_2sd_y=1.0 if empty else float(np.mean(np.abs(y - yh) <= 2.0 * sy)),
        )

    def as_json(self) -> dict[str, Any]:
        out: dict[str, Any] = {
            "type": self.type,
            "fixes": self.fixes,
            "dead_reckoning": self.dead_reckoning,
            "states": list(self.states),
            "settings": self.settings,
        }
        if self.acoustic_values is not None:
            out["acoustic"] = {
                "values": self.acoustic_values,
                "provenance": self.acoustic_provenance,
            }
        out["fixes_count"] = dict(self.counts)
        if self.residuals is not None:
            out["residuals"] = dict(self.residuals)
        out["gates_nis"] = dict(self.gates)
        out["error"] = {
            "max_m": self.max_error_m,
            "t_s": self.max_error_t_s,
            "position_m": list(self.max_error_position_m),
            "estimate_m": list(self.max_error_estimate_m),
            "final_m": self.final_error_m,
            "rms_m": self.rms_error_m,
            "within_2sd_x_frac": self.within_2sd_x,
            "within_2sd_y_frac": self.within_2sd_y,
        }
        return out


@dataclass(frozen=True)
class WaypointStatus(JsonRecord):
    """One waypoint (NED, m; depth None: the schedule's) and when it was reached (None: not)."""

    index: int
    x_m: float
    y_m: float
    depth_m: float | None
    reached_s: float | None

    def as_json(self) -> dict[str, Any]:
        return fields_json(self)


@dataclass(frozen=True)
class GuidanceRecord(JsonRecord):
    """The waypoint guidance's progress: each waypoint, and whether the last was reached."""

    waypoints: tuple[WaypointStatus, ...]
    finished: bool

    def as_json(self) -> dict[str, Any]:
        return fields_json(self)


@dataclass(frozen=True)
class SurfaceRecord(JsonRecord):
    """The surface effects switched on, and the surface laws' parameters with provenance."""

    switches: dict[str, bool]
    parameters_file: Path
    values: dict[str, Any]
    provenance: dict[str, str] = field(default_factory=dict)

    def as_json(self) -> dict[str, Any]:
        return {
            **self.switches,
            "parameters_file": str(self.parameters_file),
            "values": self.values,
            "provenance": self.provenance,
        }
