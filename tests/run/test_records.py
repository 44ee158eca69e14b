"""The typed records of a run (sim/run/records.py): the faults' record answers what each
thruster does at any time from its schedule, and each record's summary.json form."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np

from sim.dynamics.faults import Fault, schedule_from_faults
from sim.run.records import (
    FaultsRecord,
    GuidanceRecord,
    KalmanRecord,
    SensingRecord,
    SurfaceRecord,
    WaypointStatus,
)
from sim.run.scenario import FaultEntry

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
