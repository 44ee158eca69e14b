"""Writing a run's Rerun recording (sim/outputs/recording/write.py): read back through
`sim.outputs.recording.read_recording` and compared with trajectory.csv and the model: every
series, the hull's pose and shape, the basin, the thruster arrows, the events, the current's
arrow and the filter's estimates. The current's comparison prints what it measured:

    python -m pytest tests/outputs/recording/test_write.py -q -s | grep measured
"""

from __future__ import annotations

import copy
import dataclasses
import math
from typing import ClassVar

import mujoco
import numpy as np
import pytest
import rerun as rr

from sim.dynamics import kinematics
from sim.dynamics.hydro import (
    ForceLaw,
    thruster_loads,
)
from sim.dynamics.kinematics import rotations_ned
from sim.events import Contact, ContactEnd, Event
from sim.outputs.angles import heading_deg
from sim.outputs.recording import read_recording, record_run
from sim.outputs.recording.layout import (
    DEAD_RGBA,
    EVENT_LABELS,
    LIMIT_SERIES,
    SHROUDS,
    THRUSTER_RGBA,
    WORLD_EVENTS,
    saturation_series,
)
from sim.outputs.recording.write import (
    _Event,
    arrow_metres_per_newton,
    collect_events,
    current_arrow_metres_per_mps,
    dead_thrusters,
    event_label_spacing,
    event_labels,
    saturation_intervals,
)
from sim.run.result import CURRENT_COLUMNS, STATE_COLUMNS
from sim.run.runner import run_scenario
from sim.run.scenario import load_scenario, parse_scenario
from sim.tomlfile import read_toml
from sim.world.tank import make_tank
from sim.world.vehicle_model import load_spec, spec_vehicle_body, vehicle_geometry
from tests.conftest import SCENARIOS, VARYING_CURRENT, VEHICLE_XML, scenario_with, short_tank_test

MANOEUVRE = SCENARIOS / "open_loop_manoeuvre.toml"


def states(result) -> np.ndarray:
    return np.column_stack([result.column(c) for c in STATE_COLUMNS])


def test_the_recording_shows_the_current_as_an_arrow(tmp_path):
    """/world/current follows the vehicle (above it); its arrow is static for a current the
    same everywhere and always, one per sample for a varying one, one hull length per m/s."""
    steady = run_scenario(
        scenario_with(
            MANOEUVRE, current={"speed_mps": 0.3, "direction_deg": 90.0}, run={"duration_s": 5.0}
        )
    )
    record_run(steady, tmp_path / "steady.rrd")
    rec = read_recording(tmp_path / "steady.rrd")
    scale = current_arrow_metres_per_mps(steady.geometry)
    [[vector]] = rec["/world/current"].static["Arrows3D:vectors"]
    np.testing.assert_allclose(vector, [0.0, 0.3 * scale, 0.0], atol=1e-12)
    assert "Arrows3D:vectors" not in rec["/world/current"].columns
    pos = np.array(rec["/world/current"].rows("Transform3D:translation"))[:, 0]
    np.testing.assert_allclose(pos[:, :2], states(steady)[:, :2], atol=1e-6)
    assert np.all(pos[:, 2] < states(steady)[:, 2])  # above the vehicle (NED: up is -z)
    assert "/series/speed/u_r" in rec.entities

    varying = run_scenario(
        scenario_with(MANOEUVRE, current=VARYING_CURRENT, run={"duration_s": 5.0})
    )
    record_run(varying, tmp_path / "varying.rrd")
    entity = read_recording(tmp_path / "varying.rrd")["/world/current"]
    assert "Arrows3D:vectors" not in entity.static
    vectors = np.array([r[0] for r in entity.rows("Arrows3D:vectors") if r is not None])
    assert vectors.shape == (varying.table.shape[0], 3)
    R = rotations_ned(varying.column("phi"), varying.column("theta"), varying.column("psi"))
    rel = np.column_stack([varying.column(k) for k in ("u", "v", "w")]) - np.column_stack(
        [varying.column(k) for k in CURRENT_COLUMNS]
    )
    np.testing.assert_allclose(vectors, np.einsum("nij,nj->ni", R, rel) * scale, atol=1e-6)
    assert np.ptp(vectors[:, 1]) > 1e-3  # it varies


SERIES = {
    "/series/speed/u": "u",
    "/series/speed/u_cmd": "u_cmd",
    "/series/depth/z": "z",
    "/series/depth/z_cmd": "z_cmd",
    "/series/heading/psi": "psi",
    "/series/heading/psi_cmd": "psi_cmd",
    **{f"/series/propellers/n{i}": f"n{i}" for i in range(1, 5)},
    **{f"/series/lq/uT{i}": f"uT{i}" for i in range(1, 5)},
    "/series/attitude/phi": "phi",
    "/series/attitude/theta": "theta",
}


# The tank test's limits (models/dusauv/dusauv.toml): the test recomputes saturation from the CSV.
N_MIN, N_MAX = -2.6, 5.2


def shown(column: str, values: np.ndarray) -> np.ndarray:
    """A trajectory column as the recording's time series show it: heading from north in
    degrees, [0, 360); roll and pitch in degrees; depth as -z (down is deeper)."""
    if column in ("psi", "psi_cmd"):
        return np.mod(np.degrees(values), 360.0)
    if column in ("phi", "theta"):
        return np.degrees(values)
    if column in ("z", "z_cmd"):
        return -values
    return values


def test_row_count_of_each_series(tank_run):
    _, traj, rec = tank_run
    rows = traj["t"].size
    assert rows == 451  # 45 s at 0.1 s, both ends
    for entity, column in SERIES.items():
        e = rec[entity]
        assert len(e.rows("Scalars:scalars")) == rows, entity
        np.testing.assert_allclose(e.times, traj["t"], atol=1e-9)
        np.testing.assert_allclose(e.scalars(), shown(column, traj[column]), rtol=1e-11, atol=1e-9)
    assert len(rec["/world/vehicle"].rows("Transform3D:translation")) == rows
    assert len(rec["/world/vehicle/thrusters"].rows("Arrows3D:vectors")) == rows
    assert all(len(r) == 4 for r in rec["/world/vehicle/thrusters"].rows("Arrows3D:vectors"))
    trail = rec["/world/trail"]
    assert len(trail.rows("LineStrips3D:strips")) == rows - 1
    # Segment k joins samples k and k + 1 and appears at the later one's time.
    pos = np.stack([traj[c] for c in ("x", "y", "z")], axis=1)
    segments = np.array([row[0] for row in trail.rows("LineStrips3D:strips")])
    np.testing.assert_allclose(segments[:, 0], pos[:-1], atol=1e-5)
    np.testing.assert_allclose(segments[:, 1], pos[1:], atol=1e-5)
    np.testing.assert_allclose(trail.times, traj["t"][1:], atol=1e-9)
    for entity, value in zip(LIMIT_SERIES, (N_MIN, N_MAX), strict=True):
        assert rec[entity].scalars().tolist() == [value, value]
        assert rec[entity].times.tolist() == [0.0, 45.0]


def test_logged_depth_is_minus_trajectory_csv_z(tank_run):
    """Depth points down, as in the figures: Rerun cannot turn an axis over, so the series is
    -z, and deeper is lower."""
    _, traj, rec = tank_run
    depth = rec["/series/depth/z"]
    # trajectory.csv holds 12 significant digits; the recording holds the run's float64.
    np.testing.assert_allclose(depth.scalars(), -traj["z"], rtol=1e-11, atol=1e-12)
    np.testing.assert_allclose(depth.times, traj["t"], atol=1e-9)
    assert depth.scalars()[0] == pytest.approx(0.3674, abs=1e-4)  # Table 1's start, Z < 0
    assert depth.scalars()[-1] == pytest.approx(-0.5, abs=0.02)  # the depth command, below
    np.testing.assert_allclose(rec["/series/depth/z_cmd"].scalars(), -traj["z_cmd"])


def test_heading_roll_and_pitch_series_are_in_degrees(tank_run):
    _, traj, rec = tank_run
    heading = rec["/series/heading/psi"].scalars()
    np.testing.assert_allclose(heading, heading_deg(traj["psi"]), atol=1e-9)
    assert heading.min() >= 0.0 and heading.max() < 360.0
    assert heading[0] == pytest.approx(75.4, abs=1e-6)  # Table 1's heading
    assert rec["/series/heading/psi_cmd"].scalars()[-1] == pytest.approx(80.0)
    np.testing.assert_allclose(
        rec["/series/attitude/phi"].scalars(), np.degrees(traj["phi"]), atol=1e-9
    )
    np.testing.assert_allclose(
        rec["/series/attitude/theta"].scalars(), np.degrees(traj["theta"]), atol=1e-9
    )
    # Fig. 11's 8.4 deg roll bias, in degrees.
    assert np.mean(rec["/series/attitude/phi"].scalars()[-100:]) == pytest.approx(8.4, abs=0.5)


def test_hull_pose_at_30_s_is_the_trajectory_pose(tank_run):
    _, traj, rec = tank_run
    vehicle = rec["/world/vehicle"]
    k = int(np.flatnonzero(np.isclose(vehicle.times, 30.0))[0])
    j = int(np.flatnonzero(np.isclose(traj["t"], 30.0))[0])
    translation = np.array(vehicle.rows("Transform3D:translation")[k][0])
    # Rerun stores the translation as float32: about 1e-6 m over a 50 m basin.
    np.testing.assert_allclose(translation, [traj[c][j] for c in ("x", "y", "z")], atol=1e-5)
    qx, qy, qz, qw = vehicle.rows("Transform3D:quaternion")[k][0]
    R_logged = _matrix_xyzw(qx, qy, qz, qw)
    R_paper = kinematics.rotation_ned(traj["phi"][j], traj["theta"][j], traj["psi"][j])
    np.testing.assert_allclose(R_logged, R_paper, atol=1e-6)
    # The same pose read as the paper's angles: heading from north, nose-up pitch, roll.
    np.testing.assert_allclose(
        kinematics.euler_from_rotation(R_logged),
        [traj[c][j] for c in ("phi", "theta", "psi")],
        atol=2e-6,
    )


def _matrix_xyzw(x: float, y: float, z: float, w: float) -> np.ndarray:
    """Rotation matrix of a Rerun (x, y, z, w) quaternion, via MuJoCo's (w, x, y, z)."""
    R = np.empty(9)
    q = np.array([w, x, y, z])
    mujoco.mju_quat2Mat(R, q / np.linalg.norm(q))
    return R.reshape(3, 3)


def test_hull_is_the_mjcf_capsule(tank_run):
    _, _, rec = tank_run
    model = mujoco.MjModel.from_xml_path(str(VEHICLE_XML))
    radius, half_length = model.geom("hull").size[:2]
    hull = rec["/world/vehicle/hull"].static
    assert hull["Capsules3D:radii"][0] == [pytest.approx(radius)]
    assert hull["Capsules3D:lengths"][0] == [pytest.approx(2 * half_length)]
    # The capsule's segment starts at the translation and runs along the rotated +z.
    start = np.array(hull["Capsules3D:translations"][0][0])
    end = start + 2 * half_length * _matrix_xyzw(*hull["Capsules3D:quaternions"][0][0])[:, 2]
    ends = sorted([start.tolist(), end.tolist()])
    np.testing.assert_allclose(ends, [[-half_length, 0, 0], [half_length, 0, 0]], atol=1e-6)
    shrouds = rec["/world/vehicle/shrouds"].static
    assert len(shrouds["Cylinders3D:centers"][0]) == 4


def test_world_is_ned_with_depth_down(tank_run):
    _, _, rec = tank_run
    # NED is Rerun's FRD: x north (forward), y east (right), z down (depth), right-handed.
    [batch] = rr.ViewCoordinates.FRD.as_component_batches()
    frd = batch.as_arrow_array().to_pylist()
    assert rec["/world"].static["ViewCoordinates:xyz"] == [frd]
    assert frd == [[5, 3, 2]]  # rerun's ViewDir codes: Forward = 5, Right = 3, Down = 2


def test_basin_and_surface_are_the_tank(tank_run):
    _, _, rec = tank_run
    tank = make_tank({}, source="default")
    basin = rec["/world/basin"].static
    center = np.array(basin["Boxes3D:centers"][0][0])
    half = np.array(basin["Boxes3D:half_sizes"][0][0])
    np.testing.assert_allclose(
        center - half, [tank.north_min_m, tank.east_min_m, tank.surface_z_m], atol=1e-5
    )
    np.testing.assert_allclose(
        center + half, [tank.north_max_m, tank.east_max_m, tank.floor_z_m], atol=1e-5
    )
    assert basin["Boxes3D:fill_mode"] == [[rr.components.FillMode.MajorWireframe.value]]
    surface = np.array(rec["/world/water_surface"].static["Mesh3D:vertex_positions"][0])
    np.testing.assert_allclose(surface[:, 2], tank.surface_z_m, atol=1e-6)
    assert np.ptp(surface[:, 0]) == pytest.approx(tank.width_m)
    assert np.ptp(surface[:, 1]) == pytest.approx(tank.length_m)


def test_thruster_arrows_scale_with_surge_force_and_turn_red_when_saturated(tank_run, tank_result):
    _, traj, rec = tank_run
    thrusters = rec["/world/vehicle/thrusters"]
    geometry = tank_result.geometry
    scale = arrow_metres_per_newton(tank_result, geometry)
    law = ForceLaw.from_params(tank_result.vehicle.params)
    red = _rgba_u32((230, 30, 30, 255))
    for t_s in (5.0, 22.0, 40.0):
        k = int(np.flatnonzero(np.isclose(thrusters.times, t_s))[0])
        n = np.array([traj[f"n{i}"][k] for i in range(1, 5)])
        X = thruster_loads(law, traj["u"][k], n)[0]
        vectors = np.array(thrusters.rows("Arrows3D:vectors")[k])
        origins = np.array(thrusters.rows("Arrows3D:origins")[k])
        np.testing.assert_allclose(vectors[:, 0], X * scale, rtol=1e-5, atol=1e-6)
        # Each arrow lies aft of its site and touches it (head or tail).
        np.testing.assert_allclose(
            np.maximum(origins[:, 0], origins[:, 0] + vectors[:, 0]),
            geometry.thruster_positions[:, 0],
            atol=1e-5,
        )
        saturated = (np.abs(n - N_MAX) < 1e-9) | (np.abs(n - N_MIN) < 1e-9)
        colors = np.array(thrusters.rows("Arrows3D:colors")[k])
        assert ((colors == red) == saturated).all(), (t_s, n, colors)
    # Section 5: all four saturate after the heading step at 20 s.
    k = int(np.flatnonzero(np.isclose(thrusters.times, 22.0))[0])
    assert (np.array(thrusters.rows("Arrows3D:colors")[k]) == red).all()


def _rgba_u32(rgba: tuple[int, int, int, int]) -> int:
    r, g, b, a = rgba
    return (r << 24) | (g << 16) | (b << 8) | a


def test_saturation_events_and_markers(tank_run):
    _, traj, rec = tank_run
    n = np.stack([traj[f"n{i}"] for i in range(1, 5)], axis=1)
    intervals = saturation_intervals(traj["t"], n, n_min=N_MIN, n_max=N_MAX)
    log = rec["/events"]
    texts = [row[0] for row in log.rows("TextLog:text")]
    assert len(texts) == len(intervals) > 0
    at_20 = [txt for t, txt in zip(log.times, texts, strict=True) if math.isclose(t, 20.0)]
    assert sorted(int(txt.split()[2]) for txt in at_20) == [1, 2, 3, 4]
    markers = rec["/world/events/saturation"]
    assert markers.times.tolist() == [s.start_s for s in intervals]
    # A marker sits where the vehicle was when its interval began.
    k20 = int(np.flatnonzero(np.isclose(traj["t"], 20.0))[0])
    p = np.array(markers.rows("Points3D:positions")[int(np.argmax(markers.times >= 20.0))][0])
    np.testing.assert_allclose(p, [traj[c][k20] for c in ("x", "y", "z")], atol=1e-5)
    for i, entity in enumerate(saturation_series(4)):
        rows = (np.abs(n[:, i] - N_MAX) < 1e-9) | (np.abs(n[:, i] - N_MIN) < 1e-9)
        assert len(rec[entity].rows("Scalars:scalars")) == int(rows.sum())


def test_saturation_intervals_on_a_synthetic_signal():
    t = np.arange(10) * 0.1
    n = np.zeros((10, 4))
    n[2:5, 0] = 5.2
    n[7:, 0] = -2.6
    n[:, 3] = 5.2
    got = saturation_intervals(t, n, n_min=-2.6, n_max=5.2)
    assert [(s.thruster, s.limit, round(s.start_s, 9), round(s.end_s, 9)) for s in got] == [
        (4, "n_max", 0.0, 1.0),
        (1, "n_max", 0.2, 0.5),
        (1, "n_min", 0.7, 1.0),
    ]


def test_recordings_of_the_same_scenario_read_back_identical(tmp_path):
    a = run_scenario(load_scenario(SCENARIOS / "open_loop_cruise.toml"))
    b = run_scenario(load_scenario(SCENARIOS / "open_loop_cruise.toml"))
    pa, pb = record_run(a, tmp_path / "a.rrd"), record_run(b, tmp_path / "b.rrd")
    ra, rb = read_recording(pa), read_recording(pb)
    assert (ra.application_id, ra.recording_id) == (rb.application_id, rb.recording_id)
    assert list(ra.entities) == list(rb.entities)
    for entity, ea in ra.entities.items():
        eb = rb.entities[entity]
        assert ea.static == eb.static, entity
        assert ea.columns == eb.columns, entity
        assert (ea.times is None and eb.times is None) or (ea.times == eb.times).all(), entity


def test_open_loop_run_has_no_commands_or_lq(tmp_path):
    result = run_scenario(load_scenario(SCENARIOS / "open_loop_cruise.toml"))
    rec = read_recording(record_run(result, tmp_path / "cruise.rrd"))
    assert "/series/speed/u" in rec.entities
    assert not [e for e in rec.entities if e.endswith("_cmd") or "/lq/" in e]
    assert len(rec["/series/speed/u"].rows("Scalars:scalars")) == 301


def test_run_events_become_markers_and_log_entries(tmp_path, tank_result):
    @dataclasses.dataclass(frozen=True)
    class Violation(Event):
        kind: ClassVar[str] = "violation"

    events = [
        Contact(t_s=5.0, what="floor", geom="basin_floor", position=(1.0, 2.0, 2.9)),
        Violation(t_s=6.05, what="depth above the surface"),
        ContactEnd(t_s=7.0, what="hull leaves the floor", geom="basin_floor", duration_s=2.0),
    ]
    result = dataclasses.replace(tank_result, events=events)
    rec = read_recording(record_run(result, tmp_path / "events.rrd"))
    contact = rec["/world/events/contact"]
    assert contact.times.tolist() == [5.0]
    np.testing.assert_allclose(contact.rows("Points3D:positions")[0][0], [1.0, 2.0, 2.9])
    # Without a position, the marker goes where the vehicle was (interpolated in time).
    t = result.column("t")
    expected = [np.interp(6.05, t, result.column(c)) for c in ("x", "y", "z")]
    violation = rec["/world/events/violation"]
    np.testing.assert_allclose(violation.rows("Points3D:positions")[0][0], expected, atol=1e-5)
    log = rec["/events"]
    entries = {
        row[0]: lvl[0]
        for row, lvl in zip(log.rows("TextLog:text"), log.rows("TextLog:level"), strict=True)
    }
    assert entries[next(k for k in entries if k.startswith("contact: floor"))] == "WARN"
    assert entries["violation: depth above the surface"] == "ERROR"
    assert (
        entries[
            'contact_end: hull leaves the floor {"geom": "basin_floor", "duration_s": 2.0, '
            '"max_penetration_m": 0.0}'
        ]
        == "INFO"
    )
    assert rec["/world/events/violation"].rows("Points3D:colors") == [
        [_rgba_u32((220, 0, 220, 255))]
    ]


def test_open_water_has_a_surface_and_no_basin(tmp_path):
    from sim.world.tank import Tank

    if "kind" not in Tank.model_fields:
        pytest.skip("this tank module has no open water")
    text = (SCENARIOS / "open_loop_cruise.toml").read_text()
    data = __import__("tomllib").loads(text)
    data["tank"] = {"kind": "open_water"}
    scenario = parse_scenario(data, SCENARIOS / "open_loop_cruise.toml")
    result = run_scenario(scenario)
    rec = read_recording(record_run(result, tmp_path / "open.rrd"))
    assert "/world/basin" not in rec.entities
    surface = np.array(rec["/world/water_surface"].static["Mesh3D:vertex_positions"][0])
    path = np.stack([result.column("x"), result.column("y")], axis=1)
    assert (surface[:, :2].min(axis=0) < path.min(axis=0)).all()
    assert (surface[:, :2].max(axis=0) > path.max(axis=0)).all()


def test_thruster_arrows_use_the_recorded_emergence_factors(tmp_path):
    """With surface effects on, each arrow is X_Ti (eq. 10) times the kT_i the run recorded:
    an emerged propeller's arrow shrinks with its thrust."""
    result = run_scenario(load_scenario(SCENARIOS / "tank_test_surface.toml"))
    rec = read_recording(record_run(result, tmp_path / "surface.rrd"))
    thrusters = rec["/world/vehicle/thrusters"]
    scale = arrow_metres_per_newton(result, result.geometry)
    law = ForceLaw.from_params(result.vehicle.params)
    kT = np.stack([result.column(f"kT{i}") for i in range(1, 5)], axis=1)
    emerged = np.flatnonzero(kT.min(axis=1) < 0.9)
    assert emerged.size > 5  # the upper propellers break the surface during the dive
    for k in (*emerged[:: max(1, emerged.size // 4)], 300):
        n = np.array([result.column(f"n{i}")[k] for i in range(1, 5)])
        X = thruster_loads(law, result.column("u")[k], n)[0]
        j = int(np.flatnonzero(np.isclose(thrusters.times, result.column("t")[k]))[0])
        vectors = np.array(thrusters.rows("Arrows3D:vectors")[j])
        np.testing.assert_allclose(vectors[:, 0], X * kT[k] * scale, rtol=1e-5, atol=1e-6)


def test_the_filter_estimates_are_logged_beside_the_truth(tmp_path):
    """An LQG run (paper-grade instruments, Kalman filter): the recording's estimate series are
    the trajectory's *_hat columns as the plots show them (depth down, angles in degrees)."""
    data = copy.deepcopy(read_toml(SCENARIOS / "tank_test.toml"))
    data.update(copy.deepcopy(read_toml(SCENARIOS / "tank_test_noisy.toml")))
    data.pop("extends")
    data["controller"] = {
        **read_toml(SCENARIOS / "tank_test.toml")["controller"],
        "estimator": "kalman",
    }
    data["run"]["duration_s"] = 6.0
    data["commands"] = data["commands"][:1]
    data["paper_checks"] = []
    data["checks"]["surface_from_s"] = 0.0
    result = run_scenario(parse_scenario(data, SCENARIOS / "tank_test_noisy.toml"))
    rec = read_recording(record_run(result, tmp_path / "lqg.rrd"))
    for entity, column, shown in (
        ("/series/depth/z_hat", "z_hat", lambda v: -v),
        ("/series/speed/u_hat", "u_hat", lambda v: v),
        ("/series/attitude/theta_hat", "theta_hat", np.degrees),
        ("/series/heading/psi_hat", "psi_hat", lambda v: np.mod(np.degrees(v), 360.0)),
    ):
        logged = rec[entity].scalars()
        np.testing.assert_allclose(logged, shown(result.column(column)), atol=1e-9)
    # An estimate is not the truth: the filter smooths the noisy readings.
    assert np.abs(result.column("z_hat") - result.column("z")).max() > 1e-5


def test_the_navigation_is_drawn_beside_the_truth(tmp_path):
    """With [navigation]: the estimate's trail (where it thought it was) beside the true one,
    its 2-sigma ellipse at each fix (and once a second without), whose half-axes are twice
    the square roots of the x, y covariance's eigenvalues, and the error beside its 2-sigma;
    none of it without [navigation]."""
    from sim.outputs.recording.layout import (
        ESTIMATE_ELLIPSE,
        ESTIMATE_TRAIL,
        NAVIGATION_SERIES,
        TRAIL,
    )
    from sim.outputs.recording.write import ellipse_rows, uncertainty_ellipses
    from sim.run.scenario import with_overrides

    sc = with_overrides(load_scenario(SCENARIOS / "tank_nav.toml"), {"run": {"duration_s": 6.0}})
    result = run_scenario(sc)
    rec = read_recording(record_run(result, tmp_path / "nav.rrd"))
    trail = rec[ESTIMATE_TRAIL].rows("LineStrips3D:strips")
    assert len(trail) == len(rec[TRAIL].rows("LineStrips3D:strips")) == len(result.table) - 1
    np.testing.assert_allclose(
        trail[-1][0][1][:2], [result.column("x_hat")[-1], result.column("y_hat")[-1]], rtol=1e-6
    )
    rows = ellipse_rows(result)
    used = np.flatnonzero(result.column("fixes_used") > 0)
    assert set(used) <= set(rows) and rows[0] == 0
    ell = rec[ESTIMATE_ELLIPSE]
    np.testing.assert_allclose(ell.times, result.column("t")[rows], atol=1e-9)
    half, angle = uncertainty_ellipses(result, rows)
    got = np.array([r[0] for r in ell.rows("Ellipsoids3D:half_sizes")])
    np.testing.assert_allclose(got[:, :2], np.maximum(half, got[0, 2]), rtol=1e-6)
    quats = np.array([r[0] for r in ell.rows("Ellipsoids3D:quaternions")])
    expected = np.column_stack([0 * angle, 0 * angle, np.sin(angle / 2), np.cos(angle / 2)])
    np.testing.assert_allclose(quats, expected, atol=1e-6)
    k = rows[-1]
    P = np.array(
        [
            [result.column("x_hat_sd")[k] ** 2, 0.0],
            [0.0, result.column("y_hat_sd")[k] ** 2],
        ]
    )
    P[0, 1] = P[1, 0] = result.column("xy_hat_corr")[k] * np.sqrt(P[0, 0] * P[1, 1])
    np.testing.assert_allclose(
        sorted(half[-1]), sorted(2 * np.sqrt(np.linalg.eigvalsh(P))), rtol=1e-9
    )
    error = rec[NAVIGATION_SERIES[0]].scalars()
    np.testing.assert_allclose(
        error,
        np.hypot(
            result.column("x") - result.column("x_hat"), result.column("y") - result.column("y_hat")
        ),
        rtol=1e-6,
        atol=1e-9,
    )
    assert (rec[NAVIGATION_SERIES[1]].scalars() > 0).all()
    plain = read_recording(
        record_run(
            run_scenario(load_scenario(SCENARIOS / "tank_waypoints.toml")), tmp_path / "wp.rrd"
        )
    )
    assert not any(e.startswith(("/world/estimate", "/series/navigation")) for e in plain.entities)


def _latest(entity, component: str, t_s: float):
    """The entity's `component` as of `t_s` (the viewer's latest-at)."""
    k = int(np.searchsorted(entity.times, t_s + 1e-9)) - 1
    return entity.rows(component)[k]


def test_a_dead_thrusters_shroud_turns_grey_at_the_onset(tmp_path):
    """scenarios/tank_fault.toml loses thruster 2 at 15 s: its shroud is its thruster's colour
    before, the dead grey from the onset on, like its arrow; the other shrouds keep theirs."""
    result = run_scenario(load_scenario(SCENARIOS / "tank_fault.toml"))
    rec = read_recording(record_run(result, tmp_path / "fault.rrd"))
    [onset] = [f.t_s for f in result.faults.entries]
    assert onset == 15.0
    shrouds = rec[SHROUDS]
    live = [_rgba_u32(c) for c in THRUSTER_RGBA[: result.thrusters]]
    dead = _rgba_u32(DEAD_RGBA)
    for t_s in (0.0, onset - 0.1):
        assert _latest(shrouds, "Cylinders3D:colors", t_s) == live, t_s
    for t_s in (onset, onset + 0.1, 45.0):
        assert _latest(shrouds, "Cylinders3D:colors", t_s) == [live[0], dead, *live[2:]], t_s
    arrows = rec["/world/vehicle/thrusters"]
    assert _latest(arrows, "Arrows3D:colors", onset)[1] == dead


def test_a_thruster_degraded_to_no_thrust_is_dead():
    """A degraded thruster whose thrust factor is 0 gives nothing from its onset: grey like a
    lost one (a factor above 0 leaves it live)."""
    faults = [
        {"thruster": 1, "kind": "degraded", "thrust_factor": 0.0, "t_s": 1.0},
        {"thruster": 3, "kind": "degraded", "thrust_factor": 0.5, "t_s": 1.0},
    ]
    result = run_scenario(short_tank_test(2.0, faults=faults))
    t = result.column("t")
    dead = dead_thrusters(result)
    np.testing.assert_array_equal(dead[:, 0], t >= 1.0 - 1e-9)
    assert not dead[:, 1:].any()


def _counts(text: str) -> dict[str, int]:
    """A label's text ("saturation ×4, waypoint_reached") as {kind: count}."""
    out = {}
    for part in text.split(", "):
        kind, _, n = part.partition(" ×")
        out[kind] = int(n or 1)
    return out


def test_event_labels_do_not_pile_up(tmp_path):
    """The navigated waypoint run along the wall has over a hundred events (saturations a few
    tenths of a second apart, waypoints): their labels stand at least the label spacing apart,
    each counting the events near it up to the cursor and no later one, every event counted
    once; the markers carry no labels."""
    result = run_scenario(load_scenario(SCENARIOS / "tank_nav_wall.toml"))
    rec = read_recording(record_run(result, tmp_path / "wall.rrd"))
    events = collect_events(result)
    assert len(events) > 100
    spacing = event_label_spacing(result, result.geometry)
    entities = [rec[e] for e in rec.entities if e.startswith(f"{EVENT_LABELS}/")]
    anchors = np.array([e.rows("Points3D:positions")[0][0] for e in entities])
    gaps = np.linalg.norm(anchors[:, None] - anchors[None, :], axis=-1)
    assert gaps[np.triu_indices(len(anchors), 1)].min() >= spacing * (1 - 1e-6)
    total: dict[str, int] = {}
    for e in entities:
        assert all(
            row == [e.rows("Points3D:positions")[0][0]] for row in e.rows("Points3D:positions")
        )
        for t_s, [text] in zip(e.times, e.rows("Points3D:labels"), strict=True):
            so_far = sum(1 for ev in events if ev.t_s <= t_s + 1e-9)
            assert sum(_counts(text).values()) <= so_far
        for kind, n in _counts(e.rows("Points3D:labels")[-1][0]).items():
            total[kind] = total.get(kind, 0) + n
    kinds = {ev.kind for ev in events}
    assert total == {k: sum(ev.kind == k for ev in events) for k in kinds}
    for kind in kinds:
        assert "Points3D:labels" not in rec[f"{WORLD_EVENTS}/{kind}"].columns


def test_events_near_each_other_share_a_label():
    near = [
        _Event(1.0, "fault", "", np.zeros(3)),
        _Event(1.5, "fault_detected", "", np.array([0.5, 0.0, 0.0])),
        _Event(1.5, "reconfigured", "", np.array([0.5, 0.0, 0.0])),
        _Event(2.0, "saturation", "", np.array([9.0, 0.0, 0.0])),
        _Event(3.0, "saturation", "", np.array([0.0, 0.9, 0.0])),
    ]
    labels = event_labels(near, spacing=1.0)
    assert [(lb.times, lb.texts) for lb in labels] == [
        (
            [1.0, 1.5, 3.0],
            [
                "fault",
                "fault, fault_detected, reconfigured",
                "fault, fault_detected, reconfigured, saturation",
            ],
        ),
        ([2.0], ["saturation"]),
    ]
    np.testing.assert_allclose(labels[1].anchor, [9.0, 0.0, 0.0])


def test_the_recording_draws_a_disturbance_as_an_arrow_pushing_on_the_hull(tmp_path):
    """/world/disturbance follows the vehicle; one arrow a sample, the applied force (NED)
    at the thrusters' scale with its tip at the body origin, zero outside the window."""
    push = [{"t_s": 1.0, "duration_s": 2.0, "force_N": [0.0, 20.0, 0.0]}]
    result = run_scenario(scenario_with(MANOEUVRE, run={"duration_s": 4.0}, disturbances=push))
    record_run(result, tmp_path / "pushed.rrd")
    entity = read_recording(tmp_path / "pushed.rrd")["/world/disturbance"]
    vectors = np.array([r[0] for r in entity.rows("Arrows3D:vectors") if r is not None])
    origins = np.array([r[0] for r in entity.rows("Arrows3D:origins") if r is not None])
    assert vectors.shape == (result.table.shape[0], 3)
    force = np.column_stack([result.column(c) for c in ("dist_X_N", "dist_Y_N", "dist_Z_N")])
    scale = arrow_metres_per_newton(result, result.geometry)
    np.testing.assert_allclose(vectors, force * scale, atol=1e-6)
    np.testing.assert_allclose(origins, -vectors, atol=1e-6)
    t = result.column("t")
    on = np.linalg.norm(vectors, axis=1) > 0
    assert on.sum() == 20 and np.isclose(t[on].min(), 1.0) and np.isclose(t[on].max(), 2.9)
    # Without [[disturbances]] there is no such entity.
    record_run(run_scenario(scenario_with(MANOEUVRE, run={"duration_s": 1.0})), tmp_path / "a.rrd")
    assert "/world/disturbance" not in read_recording(tmp_path / "a.rrd").entities


def _six_thruster_geometry():
    """DUSAUV's geometry with two more thrusters amidships pushing to port (MJCF: their sites'
    z axes along +y), from an MJCF of six actuators at sites (the paper's law has four; the
    recording draws any K)."""
    spec = load_spec(VEHICLE_XML)
    body = spec_vehicle_body(spec)
    half = 0.5**0.5
    for k, y in ((5, 0.3), (6, -0.3)):
        name = f"thruster_{k}"
        body.add_site(
            name=name, pos=[0.0, y, 0.0], size=[0.08, 0.04, 0.0], quat=[half, -half, 0, 0]
        )
        spec.add_actuator(name=name, target=name, trntype=mujoco.mjtTrn.mjTRN_SITE)
    return vehicle_geometry(spec.compile())


def test_a_run_of_six_thrusters_records_six_arrows_series_and_colours(tmp_path, tank_result):
    """K from the result's geometry: six arrows a row, each X_Ti along its own axis at the
    bollard scale (thruster 6 at n_max pushing to port: -y in FRD), n5 and n6 plotted in their
    own colours with their places' keys, thruster 6's saturation marked."""
    r = tank_result
    geometry = _six_thruster_geometry()
    at = r.columns.index("n4") + 1
    n5 = 0.5 * r.column("n1")
    n6 = np.full_like(n5, N_MAX)
    six = dataclasses.replace(
        r,
        geometry=geometry,
        columns=(*r.columns[:at], "n5", "n6", *r.columns[at:]),
        table=np.column_stack([r.table[:, :at], n5, n6, r.table[:, at:]]),
        faults=None,
    )
    assert six.thrusters == 6
    rec = read_recording(record_run(six, tmp_path / "six.rrd"))
    arrows = rec["/world/vehicle/thrusters"]
    assert arrows.static["Arrows3D:labels"] == [["T1", "T2", "T3", "T4", "T5", "T6"]]
    rows = arrows.rows("Arrows3D:vectors")
    assert len(rows) == r.table.shape[0] and all(len(v) == 6 for v in rows)
    law = ForceLaw.from_params(r.vehicle.params)
    scale = arrow_metres_per_newton(six, geometry)
    u = r.column("u")
    for k in (50, 220):
        n = np.array([six.column(f"n{i}")[k] for i in range(1, 7)])
        X = thruster_loads(law, u[k], n)[0]
        expected = X[:, None] * geometry.thruster_axes * scale
        np.testing.assert_allclose(np.array(rows[k]), expected, rtol=1e-5, atol=1e-6)
    assert np.array(rows[50])[5, 1] < 0.0 < X[5]  # n6 at n_max: forward thrust, to port
    colours = {
        i: rec[f"/series/propellers/n{i}"].static["SeriesLines:colors"][0][0] for i in (5, 6)
    }
    assert colours == {5: _rgba_u32(THRUSTER_RGBA[4]), 6: _rgba_u32(THRUSTER_RGBA[5])}
    assert rec["/series/propellers/n6"].static["SeriesLines:names"] == [["n6 FS"]]
    np.testing.assert_allclose(rec["/series/propellers/n5"].scalars(), n5, rtol=1e-12)
    assert len(rec["/series/propellers/saturated_n6"].rows("Scalars:scalars")) == n6.size
    saturated_6 = [s for s in collect_events(six) if "thruster 6 " in s.text]
    assert len(saturated_6) == 1 and "n_max" in saturated_6[0].text


def test_the_follow_view_has_its_own_shorter_arrows_and_smaller_markers(tank_run, tank_result):
    """In the view that follows the hull (some two hull lengths away) the overview's arrows,
    a hull diameter long at the bollard pull, and its event spheres, of the hull's radius,
    covered the hull: its own are 0.35 as long, half as thick, and a fifth the size."""
    _, _, rec = tank_run
    geometry = tank_result.geometry
    big, near = rec["/world/vehicle/thrusters"], rec["/world/vehicle/near/thrusters"]
    np.testing.assert_array_equal(near.times, big.times)
    for k in (50, 220, 400):
        vb = np.array(big.rows("Arrows3D:vectors")[k])
        vn = np.array(near.rows("Arrows3D:vectors")[k])
        np.testing.assert_allclose(vn, 0.35 * vb, rtol=1e-6, atol=1e-7)
        # Each near arrow still touches its site, aft of it.
        on = np.array(near.rows("Arrows3D:origins")[k])
        np.testing.assert_allclose(
            np.maximum(on[:, 0], on[:, 0] + vn[:, 0]), geometry.thruster_positions[:, 0], atol=1e-5
        )
        assert near.rows("Arrows3D:colors")[k] == big.rows("Arrows3D:colors")[k]
    # DUSAUV's hull radius (its MJCF capsule, 0.3 m): arrows 24 and 12 mm thick.
    radius = geometry.hull.radius
    assert radius == pytest.approx(0.3)
    assert big.static["Arrows3D:radii"][0] == [pytest.approx(0.08 * radius)] * 4
    assert near.static["Arrows3D:radii"][0] == [pytest.approx(0.04 * radius)] * 4
    # The longest overview arrow of the tank test (reverse thrust at speed) is 3.08 m, five
    # hull diameters; the follow view's 1.08 m.
    norms = [np.linalg.norm(np.array(v), axis=1).max() for v in big.rows("Arrows3D:vectors")]
    near_norms = [np.linalg.norm(np.array(v), axis=1).max() for v in near.rows("Arrows3D:vectors")]
    assert max(norms) == pytest.approx(3.08, abs=0.01)
    assert max(near_norms) == pytest.approx(0.35 * 3.08, abs=0.01)
    markers, small = rec["/world/events/saturation"], rec["/world/near/events/saturation"]
    assert small.times.tolist() == markers.times.tolist()
    assert small.rows("Points3D:positions") == markers.rows("Points3D:positions")
    big_r = np.array([r for row in markers.rows("Points3D:radii") for r in row])
    small_r = np.array([r for row in small.rows("Points3D:radii") for r in row])
    np.testing.assert_allclose(big_r, 0.5 * radius, rtol=1e-6)  # 0.15 m spheres
    np.testing.assert_allclose(small_r, 0.1 * radius, rtol=1e-6)  # 0.03 m
