"""The recording's layout and blueprint (sim/outputs/recording/layout.py): the entity tree,
the ids from the scenario, the default blueprint and short legend names."""

from __future__ import annotations

import numpy as np
import pytest

from sim.outputs.kinds import RRD_NAME
from sim.outputs.recording import read_recording, record_run, recording_ids
from sim.outputs.recording.layout import (
    EVENT_LABELS,
    FOLLOW_ANCHOR,
    FOLLOW_VIEW_NAME,
    LIMIT_SERIES,
    MIN_SPAN,
    RERUN_TRACKING_RADIUS_FACTOR,
    SHROUDS,
    axis_range,
    saturation_series,
)
from sim.run.runner import run_scenario
from sim.run.scenario import load_scenario
from tests.conftest import SCENARIOS

# DUSAUV's thrusters, as its MJCF places them (sim/outputs/thruster_places.py).
THRUSTER_KEYS = ("up P", "up S", "lo P", "lo S")
SATURATION_SERIES = saturation_series(len(THRUSTER_KEYS))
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


def test_entity_paths(tank_run):
    _, _, rec = tank_run
    data = {e for e in rec.entities if not e.startswith("/__properties")}
    # The events' labels, one entity each (`EVENT_LABELS/<k>`, k from 0).
    labels = {e for e in data if e.startswith(f"{EVENT_LABELS}/")}
    assert labels == {f"{EVENT_LABELS}/{k}" for k in range(len(labels))} and labels
    # All four propellers saturate in the tank test, so each has its saturation markers.
    expected = (
        WORLD
        | set(SERIES)
        | set(LIMIT_SERIES)
        | set(SATURATION_SERIES)
        | {"/events", "/world/events/saturation"}
        # The follow view's own, smaller arrows and markers.
        | {"/world/vehicle/near/thrusters", "/world/near/events/saturation", FOLLOW_ANCHOR}
        | labels
    )
    assert data == expected
    assert {"/__properties", "/__properties/scenario"} <= set(rec.entities)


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
    assert follow_eye["EyeControls3D:tracking_entity"].as_py() == [FOLLOW_ANCHOR]
    overview_eye = bp[f"/{view3d_ref}/EyeControls3D"]
    assert "EyeControls3D:tracking_entity" not in overview_eye
    # The follow view's eye starts a few hull lengths from the start, looking at it.
    start = np.array([-0.0, 0.0, -0.3674])
    np.testing.assert_allclose(follow_eye["EyeControls3D:look_target"].as_py()[0], start, atol=1e-5)
    distance = np.linalg.norm(np.array(follow_eye["EyeControls3D:position"].as_py()[0]) - start)
    assert 5.0 < distance < 10.0  # 2.5 m hull: (2, 1.5, 1) hull lengths away
    # rerun puts a tracking eye 1.5 bounding-sphere radii of the tracked entity's box from its
    # middle, whatever the blueprint says: the anchor's box must give the blueprint's
    # distance about the vehicle's origin in every attitude.
    [anchor] = rec[FOLLOW_ANCHOR].static["Points3D:positions"]
    anchor = np.array(anchor, dtype=float)
    assert rec[FOLLOW_ANCHOR].static["Points3D:radii"] == [[0.0]]
    from scipy.spatial.transform import Rotation

    for rotation in Rotation.random(50, random_state=3):
        turned = rotation.apply(anchor)
        lo, hi = turned.min(axis=0), turned.max(axis=0)
        np.testing.assert_allclose(0.5 * (lo + hi), 0.0, atol=1e-6)
        sphere = 0.5 * np.linalg.norm(hi - lo)
        assert RERUN_TRACKING_RADIUS_FACTOR * sphere == pytest.approx(distance, rel=1e-6)
    assert entity(log_ref)["ViewBlueprint:space_origin"].as_py() == ["/events"]
    plots = [entity(r) for r in right["ContainerBlueprint:contents"].as_py()]
    assert [p["ViewBlueprint:class_identifier"].as_py() for p in plots] == [["TimeSeries"]] * 6
    assert [p["ViewBlueprint:space_origin"].as_py()[0] for p in plots] == [
        f"/series/{g}" for g in ("speed", "depth", "heading", "propellers", "lq", "attitude")
    ]
    # Legends sit small in a corner, on every plot: on the propellers' and the LQ's they are
    # the key to the thrusters' colours.
    plot_refs = right["ContainerBlueprint:contents"].as_py()
    legends = [bp[f"/{r}/PlotLegend"] for r in plot_refs]
    corner = int(rrb.components.Corner2D.RightBottom.value)
    assert [lg["PlotLegend:corner"].as_py() for lg in legends] == [[corner]] * 6
    assert [lg["PlotLegend:visible"].as_py()[0] for lg in legends] == [True] * 6
    # Each 3-D view shows its own arrows and event markers: the follow view the smaller ones
    # (the overview's covered the hull seen from two hull lengths), the overview the large.
    queries = {
        ref: bp[f"/{ref}/ViewContents"]["ViewContents:query"].as_py()
        for ref in (view3d_ref, follow_ref)
    }
    assert queries[view3d_ref] == ["+ /world/**", "- /world/vehicle/near/**", "- /world/near/**"]
    assert queries[follow_ref] == [
        "+ /world/**",
        "- /world/vehicle/thrusters",
        "- /world/events/**",
    ]
    # The trail and the event markers keep their history: sim_time from -inf to the cursor.
    for ref, path in (
        (view3d_ref, "world/trail"),
        (view3d_ref, "world/events/saturation"),
        (follow_ref, "world/trail"),
        (follow_ref, "world/near/events/saturation"),
    ):
        key = f"/{ref}/ViewContents/overrides/{path}/visualizers"
        ranges = bp[key]["VisibleTimeRanges:ranges"].values
        assert ranges.field("timeline").to_pylist() == ["sim_time"]
        bounds = ranges.field("range")
        assert _union_variants(bounds.field("start")) == ["Infinite"]
        assert _union_variants(bounds.field("end")) == ["CursorRelative"]
        assert bounds.field("end").to_pylist() == [0]  # at the cursor


def _uuid(container_path: str) -> bytes:
    import uuid

    return uuid.UUID(container_path.rsplit("/", 1)[1]).bytes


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


def _plot_ranges(path) -> dict[str, tuple[float, float]]:
    """{series group: the blueprint's vertical range of its plot}."""
    bp = _blueprint(path)
    out = {}
    for key, components in bp.items():
        origin = components.get("ViewBlueprint:space_origin")
        if origin is None or not origin.as_py()[0].startswith("/series/"):
            continue
        [(lo, hi)] = bp[f"{key}/ScalarAxis"]["ScalarAxis:range"].as_py()
        out[origin.as_py()[0].removeprefix("/series/")] = (lo, hi)
    return out


def _drawn(rec, group: str) -> np.ndarray:
    """Every value the recording plots in `group`'s plot."""
    return np.concatenate(
        [
            np.array([row[0] for row in rec[e].rows("Scalars:scalars")])
            for e in rec.entities
            if e.startswith(f"/series/{group}/")
        ]
    )


def test_a_steady_series_gets_the_plots_minimum_span(tmp_path):
    """The open-loop cruise keeps its depth, heading and attitude to rounding noise (roll
    spans 4e-15 rad): each of those plots is its minimum span tall, centred on the data, not
    an autoscaled sawtooth."""
    result = run_scenario(load_scenario(SCENARIOS / "open_loop_cruise.toml"))
    path = record_run(result, tmp_path / "cruise.rrd")
    rec = read_recording(path)
    ranges = _plot_ranges(path)
    for group in ("depth", "heading", "attitude"):
        values = _drawn(rec, group)
        assert np.ptp(values) < 1e-9, group  # steady to rounding
        lo, hi = ranges[group]
        assert hi - lo == pytest.approx(MIN_SPAN[group]), group
        assert (lo + hi) / 2 == pytest.approx((values.min() + values.max()) / 2, abs=1e-9)


def test_a_plot_with_large_motion_covers_its_data(tank_run):
    """The tank test moves in every plot: each range holds everything the plot draws, with a
    margin, and is wider than the minimum span."""
    out, _, rec = tank_run
    ranges = _plot_ranges(out / RRD_NAME)
    assert set(ranges) == {"speed", "depth", "heading", "propellers", "lq", "attitude"}
    for group, (lo, hi) in ranges.items():
        values = _drawn(rec, group)
        assert lo < values.min() and values.max() < hi, group
        assert hi - lo > MIN_SPAN[group], group


def test_axis_range_is_centred_and_at_least_the_minimum():
    assert axis_range([np.full(5, 2.0)], 0.1) == pytest.approx((1.95, 2.05))
    assert axis_range([np.array([0.0, 10.0]), np.array([np.nan, 4.0])], 0.1) == pytest.approx(
        (-0.5, 10.5)
    )
    assert axis_range([np.array([np.nan])], 0.1) is None


def test_the_propeller_plots_key_is_the_shrouds_colours(tank_run):
    """Each propeller (and LQ) series is named after its thruster and drawn in the colour of
    that thruster's shroud in the 3-D scene (before any fault)."""
    _, _, rec = tank_run
    shrouds = rec[SHROUDS]
    colours = shrouds.rows("Cylinders3D:colors")[0]  # at the first sample
    places = shrouds.static["Cylinders3D:labels"][0]
    for i in range(1, 5):
        for entity, name in (
            (f"/series/propellers/n{i}", f"n{i} {THRUSTER_KEYS[i - 1]}"),
            (f"/series/lq/uT{i}", f"uT{i} {THRUSTER_KEYS[i - 1]}"),
        ):
            static = rec[entity].static
            assert static["SeriesLines:names"] == [[name]], entity
            assert static["SeriesLines:colors"] == [[colours[i - 1]]], entity
        assert places[i - 1].startswith(f"T{i} ")
    assert len(set(colours)) == 4  # four thrusters, four colours
