"""The Rerun recording of a run (`auvsim run ... --rrd`): read back with rerun.chunk.RrdReader
(through `sim.outputs.recording.read_recording`) and compared with trajectory.csv and the model."""

from __future__ import annotations

import copy
import dataclasses
import io
import math
import sys
from typing import ClassVar

import mujoco
import numpy as np
import pytest
import rerun as rr

from sim.cli import main
from sim.dynamics import kinematics
from sim.dynamics.hydro import ForceLaw, thruster_loads
from sim.errors import InputError
from sim.events import Contact, ContactEnd, Event
from sim.outputs.angles import heading_deg
from sim.outputs.files import read_trajectory
from sim.outputs.recording import check_rrd, read_recording, record_run, recording_ids
from sim.outputs.recording.layout import (
    FOLLOW_VIEW_NAME,
    LIMIT_SERIES,
    RRD_NAME,
    SATURATION_SERIES,
)
from sim.outputs.recording.write import arrow_metres_per_newton, saturation_intervals
from sim.run.runner import run_scenario
from sim.run.scenario import load_scenario, parse_scenario
from sim.tomlfile import read_toml
from sim.world.tank import make_tank

from .conftest import SCENARIOS, VEHICLE_XML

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
WORLD = {
    "/world",
    "/world/basin",
    "/world/water_surface",
    "/world/vehicle",
    "/world/vehicle/hull",
    "/world/vehicle/shrouds",
    "/world/vehicle/thrusters",
    "/world/trail",
}
# The tank test's limits (models/dusauv.toml): the test recomputes saturation from the CSV.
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


@pytest.fixture(autouse=True)
def _strict_rerun():
    """Logging mistakes raise instead of warning."""
    previous = rr.strict_mode()
    rr.set_strict_mode(True)
    yield
    rr.set_strict_mode(previous)


@pytest.fixture(scope="module")
def tank_run(tmp_path_factory):
    """The tank test run through the CLI, with its default recording."""
    out = tmp_path_factory.mktemp("tank") / "run"
    assert main(["run", str(SCENARIOS / "tank_test.toml"), "--out", str(out)]) == 0
    return out, read_trajectory(out / "trajectory.csv"), read_recording(out / RRD_NAME)


@pytest.fixture(scope="module")
def tank_result():
    return run_scenario(load_scenario(SCENARIOS / "tank_test.toml"))


def test_entity_paths(tank_run):
    _, _, rec = tank_run
    data = {e for e in rec.entities if not e.startswith("/__properties")}
    # All four propellers saturate in the tank test, so each has its saturation markers.
    expected = (
        WORLD
        | set(SERIES)
        | set(LIMIT_SERIES)
        | set(SATURATION_SERIES)
        | {"/events", "/world/events/saturation"}
    )
    assert data == expected
    assert {"/__properties", "/__properties/scenario"} <= set(rec.entities)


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


def test_heading_wraps_to_0_360():
    psi = np.radians([350.0, 359.9, 360.1, -0.1, -1e-17, 725.0])
    np.testing.assert_allclose(heading_deg(psi), [350.0, 359.9, 0.1, 359.9, 0.0, 5.0], atol=1e-9)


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
    for i, entity in enumerate(SATURATION_SERIES):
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


def test_ids_come_from_the_scenario(tank_run, tank_result):
    _, _, rec = tank_run
    app, rec_id = recording_ids(tank_result)
    assert rec.application_id == app == "auvsim_tank_test"
    assert rec.recording_id == rec_id
    assert rec_id.startswith("tank_test-") and len(rec_id) == len("tank_test-") + 16
    other = run_scenario(load_scenario(SCENARIOS / "open_loop_cruise.toml"))
    assert recording_ids(other)[1] != rec_id


def _blueprint(path) -> dict[str, dict[str, object]]:
    """{blueprint entity: {component: pyarrow array of its last row}}."""
    from rerun.chunk import RrdReader

    reader = RrdReader(path)
    [store] = reader.blueprints()
    out: dict[str, dict[str, object]] = {}
    for chunk in reader.stream(store=store):
        batch = chunk.to_record_batch()
        for f, col in zip(batch.schema, batch.columns, strict=True):
            if (f.metadata or {}).get(b"rerun:kind") == b"data":
                out.setdefault(chunk.entity_path, {})[f.name] = col[len(col) - 1]
    return out


def _union_variants(union) -> list[str]:
    """The variant names of a dense-union array (TimeRangeBoundary: Infinite, ...). Read on
    the array: pyarrow's scalars of a union inside a struct lose their type code."""
    names = [union.type.field(i).name for i in range(union.type.num_fields)]
    return [names[union.type.type_codes.index(int(c))] for c in union.type_codes.to_pylist()]


def test_default_blueprint(tank_run):
    import rerun.blueprint as rrb
    from rerun.chunk import RrdReader

    out, _, rec = tank_run
    [store] = RrdReader(out / RRD_NAME).blueprints()
    assert store.application_id == rec.application_id
    bp = _blueprint(out / RRD_NAME)
    assert bp["/time_panel"]["TimePanelBlueprint:timeline"].as_py() == ["sim_time"]

    def entity(ref: str) -> dict:
        return bp[f"/{ref}"]

    def kind(name: str) -> int:
        return int(getattr(rrb.components.ContainerKind, name).value)

    root_id = bytes(bp["/viewport"]["ViewportBlueprint:root_container"].as_py()[0])
    [root_ref] = [k[1:] for k in bp if k.startswith("/container/") and _uuid(k) == root_id]
    root = entity(root_ref)
    # The root: the 3-D view (above the event log) beside a grid of the time series.
    assert root["ContainerBlueprint:container_kind"].as_py() == [kind("Horizontal")]
    left_ref, right_ref = root["ContainerBlueprint:contents"].as_py()
    left, right = entity(left_ref), entity(right_ref)
    assert left["ContainerBlueprint:container_kind"].as_py() == [kind("Vertical")]
    assert right["ContainerBlueprint:container_kind"].as_py() == [kind("Grid")]
    views_ref, log_ref = left["ContainerBlueprint:contents"].as_py()
    views = entity(views_ref)
    assert views["ContainerBlueprint:container_kind"].as_py() == [kind("Horizontal")]
    # The basin overview beside a view that follows the hull.
    view3d_ref, follow_ref = views["ContainerBlueprint:contents"].as_py()
    for ref in (view3d_ref, follow_ref):
        assert entity(ref)["ViewBlueprint:class_identifier"].as_py() == ["3D"]
        assert entity(ref)["ViewBlueprint:space_origin"].as_py() == ["/world"]
    assert entity(follow_ref)["ViewBlueprint:display_name"].as_py() == [FOLLOW_VIEW_NAME]
    follow_eye = bp[f"/{follow_ref}/EyeControls3D"]
    assert follow_eye["EyeControls3D:tracking_entity"].as_py() == ["/world/vehicle"]
    overview_eye = bp[f"/{view3d_ref}/EyeControls3D"]
    assert "EyeControls3D:tracking_entity" not in overview_eye
    # The follow view's eye starts a few hull lengths from the start, looking at it.
    start = np.array([-0.0, 0.0, -0.3674])
    np.testing.assert_allclose(follow_eye["EyeControls3D:look_target"].as_py()[0], start, atol=1e-5)
    distance = np.linalg.norm(np.array(follow_eye["EyeControls3D:position"].as_py()[0]) - start)
    assert 5.0 < distance < 10.0  # 2.5 m hull: (2, 1.5, 1) hull lengths away
    assert entity(log_ref)["ViewBlueprint:space_origin"].as_py() == ["/events"]
    plots = [entity(r) for r in right["ContainerBlueprint:contents"].as_py()]
    assert [p["ViewBlueprint:class_identifier"].as_py() for p in plots] == [["TimeSeries"]] * 6
    assert [p["ViewBlueprint:space_origin"].as_py()[0] for p in plots] == [
        f"/series/{g}" for g in ("speed", "depth", "heading", "propellers", "lq", "attitude")
    ]
    # Legends sit small in a corner, and only where the colours need one.
    plot_refs = right["ContainerBlueprint:contents"].as_py()
    legends = [bp[f"/{r}/PlotLegend"] for r in plot_refs]
    corner = int(rrb.components.Corner2D.RightBottom.value)
    assert [lg["PlotLegend:corner"].as_py() for lg in legends] == [[corner]] * 6
    assert [lg["PlotLegend:visible"].as_py()[0] for lg in legends] == [
        True,
        True,
        True,
        False,
        False,
        True,
    ]
    # The trail and the event markers keep their history: sim_time from -inf to the cursor.
    for path in ("world/trail", "world/events/saturation"):
        key = f"/{view3d_ref}/ViewContents/overrides/{path}/visualizers"
        ranges = bp[key]["VisibleTimeRanges:ranges"].values
        assert ranges.field("timeline").to_pylist() == ["sim_time"]
        bounds = ranges.field("range")
        assert _union_variants(bounds.field("start")) == ["Infinite"]
        assert _union_variants(bounds.field("end")) == ["CursorRelative"]
        assert bounds.field("end").to_pylist() == [0]  # at the cursor


def _uuid(container_path: str) -> bytes:
    import uuid

    return uuid.UUID(container_path.rsplit("/", 1)[1]).bytes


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


# --- auvsim run: --rrd, --no-rrd, progress -------------------------------------------------------
def test_run_rrd_option_writes_there_and_not_in_the_run_dir(tmp_path, capsys):
    out, rrd = tmp_path / "run", tmp_path / "elsewhere" / "cruise.rrd"
    code = main(
        ["run", str(SCENARIOS / "open_loop_cruise.toml"), "--out", str(out), "--rrd", str(rrd)]
    )
    assert code == 0
    assert f"recording: {rrd}" in capsys.readouterr().out
    assert sorted(p.name for p in out.iterdir()) == ["summary.json", "trajectory.csv"]
    assert len(read_recording(rrd)["/series/depth/z"].rows("Scalars:scalars")) == 301
    assert not [p for p in rrd.parent.iterdir() if p.name != "cruise.rrd"]  # no temp file left


def test_a_diverged_run_is_recorded_up_to_where_it_stopped(tmp_path, capsys):
    # As in test_cli: without the low-speed guard, eq. (10)'s 1/u makes the start explode.
    text = (
        (SCENARIOS / "open_loop_cruise.toml")
        .read_text()
        .replace("[initial]\n", "[vehicle.overrides.thrust]\nu_low = 1e-9\n\n[initial]\n")
        .replace("n_rps = [2.6, 2.6, 2.6, 2.6]", "n_rps = [5.2, 5.2, 5.2, 5.2]")
    )
    scenario = tmp_path / "diverging.toml"
    scenario.write_text(text)
    out = tmp_path / "run"
    assert main(["run", str(scenario), "--out", str(out)]) == 3
    traj = read_trajectory(out / "trajectory.csv")
    rec = read_recording(out / RRD_NAME)
    assert 1 <= traj["t"].size < 301
    assert len(rec["/series/depth/z"].rows("Scalars:scalars")) == traj["t"].size
    assert rec["/__properties/scenario"].static["status"] == [["diverged"]]


def test_no_rrd_writes_no_recording(tmp_path):
    out = tmp_path / "run"
    assert (
        main(["run", str(SCENARIOS / "open_loop_cruise.toml"), "--out", str(out), "--no-rrd"]) == 0
    )
    assert sorted(p.name for p in out.iterdir()) == ["summary.json", "trajectory.csv"]


@pytest.mark.parametrize(
    ("extra", "needle"),
    [
        (["--rrd", "{tmp}/run.txt"], "--rrd: must end in .rrd"),
        (["--rrd", "{tmp}/a.rrd", "--no-rrd"], "not allowed with argument"),
    ],
    ids=["not-rrd", "both"],
)
def test_bad_rrd_option_exits_2_and_writes_nothing(tmp_path, capsys, extra, needle):
    out = tmp_path / "run"
    args = [a.replace("{tmp}", str(tmp_path)) for a in extra]
    try:
        code = main(["run", str(SCENARIOS / "open_loop_cruise.toml"), "--out", str(out), *args])
    except SystemExit as exc:  # argparse's usage errors exit with 2 themselves
        code = exc.code
    assert code == 2
    assert needle in capsys.readouterr().err
    assert list(tmp_path.iterdir()) == []


def test_check_rrd_rejects_what_is_not_a_recording(tmp_path):
    with pytest.raises(InputError, match="recording not found"):
        check_rrd(tmp_path / "none.rrd")
    (tmp_path / "x.txt").write_text("hello")
    with pytest.raises(InputError, match=r"x.txt: not an \.rrd file"):
        check_rrd(tmp_path / "x.txt")
    (tmp_path / "bad.rrd").write_bytes(b"not a recording at all")
    with pytest.raises(InputError, match=r"bad\.rrd: not a Rerun recording"):
        check_rrd(tmp_path / "bad.rrd")
    with pytest.raises(InputError, match="is a directory"):
        check_rrd(tmp_path)


def test_progress_bar_is_silent_off_a_terminal(monkeypatch):
    from sim.cli.run import _progress_printer

    monkeypatch.setattr(sys, "stderr", io.StringIO())
    assert _progress_printer() is None

    class Tty(io.StringIO):
        def isatty(self) -> bool:
            return True

    tty = Tty()
    monkeypatch.setattr(sys, "stderr", tty)
    show = _progress_printer()
    assert show is not None
    show(22.5, 45.0)
    show(45.0, 45.0)
    lines = tty.getvalue().split("\r")[1:]
    assert lines[0] == "[" + "#" * 15 + " " * 15 + "]   22.5 / 45.0 s"
    assert lines[1] == "[" + "#" * 30 + "]   45.0 / 45.0 s\n"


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


def test_legend_names_are_short(tank_run):
    """Legends must not cover the plots: each series' legend name is a few characters (the
    plot's title carries the units)."""
    _, _, rec = tank_run
    names = {}
    for entity in (*SERIES, *LIMIT_SERIES, *SATURATION_SERIES):
        static = rec[entity].static
        key = "SeriesLines:names" if "SeriesLines:names" in static else "SeriesPoints:names"
        [[name]] = static[key]
        names[entity] = name
    assert max(len(n) for n in names.values()) <= 8, names
    assert names["/series/heading/psi"] == "ψ" and names["/series/depth/z"] == "−z"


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
