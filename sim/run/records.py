"""Typed records of a run beyond its table: the thruster faults, the instruments and the
filter, the waypoint guidance's progress, the surface effects. The runner's parts make them
(sim/run/parts/), the readers (the warnings, the recording, summary.json) read their fields,
and `as_json()` is summary.json's form of each.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from sim.dynamics.faults import FaultSchedule, failed_mask, thrust_factors
from sim.run.scenario import FaultEntry


@dataclass(frozen=True)
class FaultsRecord:
    """A vehicle's thruster faults (`entries`, as the scenario gives them; `schedule`, the
    one-vehicle schedule they make), whether its LQ reconfigures, and what each of the
    controller's designs knows of the thrusters (None without a reconfigurable LQ)."""

    entries: tuple[FaultEntry, ...]
    schedule: FaultSchedule
    reconfigure: bool
    designs: tuple[str, ...] | None = None

    def failed(self, t: np.ndarray) -> np.ndarray:
        """(len(t), 4) bool: the thruster is lost or stuck at each time (its fault has begun,
        its propeller no longer follows the command)."""
        return failed_mask(self.schedule, np.asarray(t, dtype=float))[:, 0, :]

    def thrust_factor(self, t: np.ndarray) -> np.ndarray:
        """(len(t), 4) each thruster's thrust factor at each time (a degraded one's, once its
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
class KalmanRecord:
    """The LQG's filter of a vehicle: the sensors grade its measurement noise is designed for,
    that noise (1-sigma of each state's reading) and the states it estimates."""

    designed_for_grade: str
    measurement_std: tuple[float, ...]
    states: tuple[str, ...]

    def as_json(self) -> dict[str, Any]:
        return {
            "designed_for_grade": self.designed_for_grade,
            "measurement_std": list(self.measurement_std),
            "states": list(self.states),
        }


@dataclass(frozen=True)
class SensingRecord:
    """A vehicle's instruments: their grade, the file and values they came from with each
    value's provenance, and the estimator between them and the controller."""

    grade: str
    parameters_file: Path
    values: dict[str, Any]
    provenance: dict[str, str]
    estimator: str  # "kalman" or "none"
    kalman: KalmanRecord | None = None

    def as_json(self) -> dict[str, Any]:
        out: dict[str, Any] = {
            "grade": self.grade,
            "parameters_file": str(self.parameters_file),
            "values": self.values,
            "provenance": self.provenance,
            "estimator": self.estimator,
        }
        if self.kalman is not None:
            out["kalman"] = self.kalman.as_json()
        return out


@dataclass(frozen=True)
class WaypointStatus:
    """One waypoint (NED, m; depth None: the schedule's) and when it was reached (None: not)."""

    index: int
    x_m: float
    y_m: float
    depth_m: float | None
    reached_s: float | None

    def as_json(self) -> dict[str, Any]:
        return {
            "index": self.index,
            "x_m": self.x_m,
            "y_m": self.y_m,
            "depth_m": self.depth_m,
            "reached_s": self.reached_s,
        }


@dataclass(frozen=True)
class GuidanceRecord:
    """The waypoint guidance's progress: each waypoint, and whether the last was reached."""

    waypoints: tuple[WaypointStatus, ...]
    finished: bool

    def as_json(self) -> dict[str, Any]:
        return {"waypoints": [w.as_json() for w in self.waypoints], "finished": self.finished}


@dataclass(frozen=True)
class SurfaceRecord:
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
