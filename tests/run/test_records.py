"""The typed records of a run (sim/run/records.py): the faults' record answers what each
thruster does at any time from its schedule, and each record's summary.json form."""

from __future__ import annotations

import json
import math
from pathlib import Path

import numpy as np
import pytest

from sim.dynamics.faults import Fault, schedule_from_faults
from sim.run.records import (
    FaultsRecord,
    GuidanceRecord,
    KalmanRecord,
    NavigationRecord,
    SensingRecord,
    SurfaceRecord,
    WaypointStatus,
)
from sim.run.scenario import load_scenario
from sim.run.sections.faults import FaultEntry
from tests.conftest import SCENARIOS

ENTRIES = (
    FaultEntry(thruster=2, kind="lost", t_s=1.0, detection_delay_s=0.5),
    FaultEntry(thruster=1, kind="stuck", t_s=2.0, n_rps=4.0),
    FaultEntry(thruster=3, kind="degraded", t_s=1.5, thrust_factor=0.4),
    FaultEntry(thruster=4, kind="limited", t_s=0.5, n_min_rps=0.0, n_max_rps=3.0),
)


def _record(designs=None) -> FaultsRecord:
    schedule = schedule_from_faults(
        [[Fault(**e.model_dump()) for e in ENTRIES]], n_min=-2.6, n_max=5.2
    )
    return FaultsRecord(
        entries=ENTRIES, schedule=schedule, reconfigure=designs is not None, designs=designs
    )


def test_the_faults_record_says_which_thrusters_have_failed_and_when():
    r = _record()
    t = np.array([0.0, 0.99, 1.0, 1.7, 2.0, 10.0])
    failed = r.failed(t)
    assert failed.shape == (6, 4)
    # Lost (2) and stuck (1) no longer follow the command from their onset; a degraded or a
    # limited thruster still does.
    np.testing.assert_array_equal(failed[:, 1], [False, False, True, True, True, True])
    np.testing.assert_array_equal(failed[:, 0], [False, False, False, False, True, True])
    assert not failed[:, 2:].any()
    factors = r.thrust_factor(t)
    np.testing.assert_array_equal(factors[:, 2], [1.0, 1.0, 1.0, 0.4, 0.4, 0.4])
    np.testing.assert_array_equal(np.delete(factors, 2, axis=1), 1.0)


def test_the_faults_record_as_summary_json_writes():
    assert _record().as_json() == {
        "faults": [
            {"thruster": 2, "kind": "lost", "t_s": 1.0, "detection_delay_s": 0.5},
            {"thruster": 1, "kind": "stuck", "t_s": 2.0, "detection_delay_s": 0.0, "n_rps": 4.0},
            {
                "thruster": 3,
                "kind": "degraded",
                "t_s": 1.5,
                "detection_delay_s": 0.0,
                "thrust_factor": 0.4,
            },
            {
                "thruster": 4,
                "kind": "limited",
                "t_s": 0.5,
                "detection_delay_s": 0.0,
                "n_min_rps": 0.0,
                "n_max_rps": 3.0,
            },
        ],
        "reconfigure": False,
    }
    reconfigured = _record(designs=("nominal", "thruster 2 removed")).as_json()
    assert reconfigured["reconfigure"] is True
    assert reconfigured["designs"] == ["nominal", "thruster 2 removed"]


def test_the_instruments_record_and_its_filter():
    kalman = KalmanRecord(
        designed_for_grade="paper", measurement_std=(0.008, 1e-4), states=("u", "q")
    )
    assert kalman.as_json() == {
        "designed_for_grade": "paper",
        "measurement_std": [0.008, 1e-4],
        "states": ["u", "q"],
    }
    sensing = SensingRecord(
        grade="paper",
        parameters_file=Path("models/sensors.toml"),
        values={"dvl": {"rate_hz": 5.0}},
        provenance={"dvl.rate_hz": "datasheet"},
        estimator="none",
    )
    out = sensing.as_json()
    assert out == {
        "grade": "paper",
        "parameters_file": "models/sensors.toml",
        "values": {"dvl": {"rate_hz": 5.0}},
        "provenance": {"dvl.rate_hz": "datasheet"},
        "estimator": "none",
    }
    with_filter = SensingRecord(**{**sensing.__dict__, "estimator": "kalman", "kalman": kalman})
    assert with_filter.as_json()["kalman"] == kalman.as_json()
    json.dumps(with_filter.as_json(), allow_nan=False)  # plain JSON through and through


def test_the_guidance_and_surface_records():
    g = GuidanceRecord(
        waypoints=(
            WaypointStatus(index=0, x_m=6.0, y_m=14.0, depth_m=1.0, reached_s=14.4),
            WaypointStatus(index=1, x_m=16.0, y_m=28.0, depth_m=None, reached_s=None),
        ),
        finished=False,
    )
    assert g.as_json() == {
        "waypoints": [
            {"index": 0, "x_m": 6.0, "y_m": 14.0, "depth_m": 1.0, "reached_s": 14.4},
            {"index": 1, "x_m": 16.0, "y_m": 28.0, "depth_m": None, "reached_s": None},
        ],
        "finished": False,
    }
    s = SurfaceRecord(
        switches={"emergence": True, "ventilation": False, "buoyancy": True, "damping": True},
        parameters_file=Path("models/surface_effects.toml"),
        values={"damping": {"time_constant_s": 0.1}},
    )
    # The switches sit at the top of the record, beside the file and its values.
    assert s.as_json() == {
        "emergence": True,
        "ventilation": False,
        "buoyancy": True,
        "damping": True,
        "parameters_file": "models/surface_effects.toml",
        "values": {"damping": {"time_constant_s": 0.1}},
        "provenance": {},
    }


# --- the navigation record: hand-made truth and estimates --------------------------------------
class _Columns:
    """A run's table as `NavigationRecord.from_run` reads it: columns by name."""

    def __init__(self, **columns: list[float]) -> None:
        self._columns = {k: np.array(v, dtype=float) for k, v in columns.items()}

    def column(self, name: str) -> np.ndarray:
        return self._columns[name]


# Five samples. The errors x - x_hat = [0, -0.5, 3, 0, 1] and y - y_hat = [0, 0.3, 4, 0.25, 0]
# m: the horizontal errors [0, 0.583, 5, 0.25, 1] m, the largest (a 3-4-5 triangle) at the
# middle sample. Within 2 sigma: x at samples 0, 1 (exactly at 2 sigma: 0.5 = 2 x 0.25), 3;
# y at samples 0 and 4 (0.3 > 0.2, 4 > 2, 0.25 > 0.2).
NAV_COLUMNS = {
    "t": [0.0, 0.1, 0.2, 0.3, 0.4],
    "x": [1.0, 2.0, 5.0, 4.0, 5.0],
    "x_hat": [1.0, 2.5, 2.0, 4.0, 4.0],
    "x_hat_sd": [0.1, 0.25, 1.0, 0.1, 0.25],
    "y": [10.0, 10.0, 10.0, 10.0, 10.0],
    "y_hat": [10.0, 9.7, 6.0, 9.75, 10.0],
    "y_hat_sd": [0.1, 0.1, 1.0, 0.1, 0.125],
}


def _navigation(**columns: list[float]) -> NavigationRecord:
    section = load_scenario(SCENARIOS / "tank_nav.toml").navigation
    return NavigationRecord.from_run(
        _Columns(**columns),
        section=section,
        states=("x", "y"),
        acoustic_values=None,
        acoustic_provenance=None,
        counts={"accepted": 3, "rejected": 1},
        residuals=None,
        gates={"lbl": 9.0},
    )


def test_the_navigation_record_pins_the_largest_error_and_the_2_sigma_fractions():
    r = _navigation(**NAV_COLUMNS)
    assert r.max_error_m == 5.0 and r.max_error_t_s == 0.2
    assert r.max_error_position_m == (5.0, 10.0) and r.max_error_estimate_m == (2.0, 6.0)
    assert r.final_error_m == 1.0
    squares = [0.0, 0.5**2 + 0.3**2, 25.0, 0.25**2, 1.0]
    assert r.rms_error_m == pytest.approx(math.sqrt(sum(squares) / 5), rel=1e-12)
    assert r.within_2sd_x == 0.6 and r.within_2sd_y == 0.4
    error = r.as_json()["error"]
    assert error == {
        "max_m": 5.0,
        "t_s": 0.2,
        "position_m": [5.0, 10.0],
        "estimate_m": [2.0, 6.0],
        "final_m": 1.0,
        "rms_m": r.rms_error_m,
        "within_2sd_x_frac": 0.6,
        "within_2sd_y_frac": 0.4,
    }
    assert r.type == "ekf" and r.fixes == "lbl" and len(r.settings["lbl"]["beacons"]) == 4
    assert r.as_json()["fixes_count"] == {"accepted": 3, "rejected": 1}


def test_the_navigation_record_of_a_run_with_no_samples():
    """Nothing logged: no error, and every (none) sample within 2 sigma."""
    r = _navigation(**{k: [] for k in NAV_COLUMNS})
    assert (r.max_error_m, r.max_error_t_s, r.final_error_m, r.rms_error_m) == (0.0,) * 4
    assert r.max_error_position_m == (0.0, 0.0) == r.max_error_estimate_m
    assert r.within_2sd_x == 1.0 and r.within_2sd_y == 1.0
