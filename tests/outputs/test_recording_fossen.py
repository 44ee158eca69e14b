"""The Rerun recording of a `fossen`-family run (sim/outputs/recording/): the BlueROV2 Heavy's
frame, eight shrouds and eight thrust arrows of T_k along each axis, the thrusters' plot in N
with the T200's limits, saturations in N, and a recording id that tells coefficient sets apart.
DUSAUV's recording is held by tests/outputs/recording/."""

from __future__ import annotations

import dataclasses
import xml.etree.ElementTree as ET

import numpy as np
import pytest

from sim.dynamics.fossen_data import load_fossen_vehicle
from sim.outputs.recording import read_recording
from sim.outputs.recording.layout import (
    FRAME_BOXES,
    FRAME_CYLINDERS,
    SHROUDS,
    THRUST_LIMIT_SERIES,
    THRUSTERS,
    axis_range,
    panel_values,
    plot_groups,
    recording_ids,
    saturation_series,
)
from sim.outputs.recording.write import (
    arrow_metres_per_newton,
    collect_events,
    record_run,
    thruster_forces,
)
from sim.paths import MODELS_DIR
from sim.run.runner import run_scenario
from sim.run.scenario import load_scenario, with_overrides
from tests.conftest import SCENARIOS

HEAVY = MODELS_DIR / "bluerov2_heavy"
# Five seconds of station keeping with the push early (the scenario's is at 30-40 s), so the
# disturbance's arrow is in the recording too; the scenario's statements are about later times.
SHORT = {
    "run": {"duration_s": 5.0},
    "statements": [],
    "disturbances": [{"t_s": 2.0, "duration_s": 2.0, "frame": "earth", "force_N": [0, 20, 0]}],
}


# Logging mistakes raise instead of warning.
pytestmark = pytest.mark.usefixtures("strict_rerun")


@pytest.fixture(scope="module")
def heavy():
    scenario = load_scenario(SCENARIOS / "bluerov2_station_keeping.toml")
    return run_scenario(with_overrides(scenario, SHORT))


@pytest.fixture(scope="module")
def heavy_rrd(heavy, tmp_path_factory):
    path = tmp_path_factory.mktemp("heavy") / "recording.rrd"
    record_run(heavy, path)
    return read_recording(path)


def _t200_limits() -> tuple[float, float]:
    """The least and greatest thrust of the Heavy's thrusters, from its data (N)."""
    limits = np.array([t.thrust_limits_N for t in load_fossen_vehicle(HEAVY).thrusters])
    # All eight are T200s: one pair of limits.
    assert np.ptp(limits[:, 0]) == 0.0 and np.ptp(limits[:, 1]) == 0.0
    return float(limits[0, 0]), float(limits[0, 1])


def test_the_arrows_are_each_thrust_along_its_axis_at_one_hull_diameter_per_largest_limit(
    heavy, heavy_rrd
):
    lo, hi = _t200_limits()
    assert lo == pytest.approx(-39.9, abs=0.05) and hi == pytest.approx(51.4, abs=0.05)
    radius = heavy.geometry.hull.radius
    scale = 2.0 * radius / max(abs(lo), abs(hi))
    assert arrow_metres_per_newton(heavy, heavy.geometry) == pytest.approx(scale, rel=1e-15)
    T = np.stack([heavy.column(f"T{k}") for k in range(1, 9)], axis=1)
    arrows = heavy_rrd[THRUSTERS]
    assert len(arrows.times) == heavy.table.shape[0]
    axes = heavy.geometry.thruster_axes
    for row in (10, 25, heavy.table.shape[0] - 1):
        vectors = np.array(arrows.rows("Arrows3D:vectors")[row], dtype=float)
        assert vectors.shape == (8, 3)
        # |arrow| = |T_k| x scale, pointing along the axis for a push, against it for a pull
        # (float32 in the file).
        np.testing.assert_allclose(
            np.linalg.norm(vectors, axis=1), np.abs(T[row]) * scale, rtol=1e-6, atol=1e-7
        )
        np.testing.assert_allclose(vectors, (T[row][:, None] * axes) * scale, atol=1e-7)
    assert np.abs(T).max() > 1.0  # the arrows are not all zero
    forces = thruster_forces(heavy, heavy.geometry)
    np.testing.assert_array_equal(forces, T[:, :, None] * axes[None])


def test_the_thrusters_plot_is_in_newtons_with_the_t200_limits(heavy, heavy_rrd):
    lo, hi = _t200_limits()
    low, high = (heavy_rrd[e].scalars() for e in THRUST_LIMIT_SERIES)
    np.testing.assert_allclose(low, [lo, lo], rtol=1e-7)
    np.testing.assert_allclose(high, [hi, hi], rtol=1e-7)
    for k in range(1, 9):
        np.testing.assert_allclose(
            heavy_rrd[f"/series/thrusters/T{k}"].scalars(), heavy.column(f"T{k}"), rtol=1e-6
        )
    assert not any(e.startswith("/series/propellers") for e in heavy_rrd.entities)
    groups = plot_groups(heavy)
    assert groups == ("north", "east", "depth", "heading", "thrusters", "attitude")
    span = axis_range(panel_values(heavy)["thrusters"], 1.0)
    assert span[0] < lo and span[1] > hi
    np.testing.assert_allclose(heavy_rrd["/series/north/x_cmd"].scalars(), 5.0)
    np.testing.assert_allclose(heavy_rrd["/series/east/y"].scalars(), heavy.column("y"))


def test_the_frame_eight_shrouds_and_the_hull_are_drawn(heavy_rrd):
    root = ET.parse(HEAVY / "bluerov2_heavy.xml").getroot()
    body = root.find(".//body[@name='bluerov2_heavy']")
    boxes = [g for g in body.findall("geom") if g.get("type") == "box"]
    frd = np.array([1.0, -1.0, -1.0])  # the MJCF's FLU body frame to FRD
    centres = np.array(heavy_rrd[FRAME_BOXES].static["Boxes3D:centers"][0], dtype=float)
    halves = np.array(heavy_rrd[FRAME_BOXES].static["Boxes3D:half_sizes"][0], dtype=float)
    assert len(boxes) == len(centres) == 3
    for g, c, h in zip(boxes, centres, halves, strict=True):
        np.testing.assert_allclose(c, frd * np.array(g.get("pos").split(), dtype=float), atol=1e-7)
        np.testing.assert_allclose(h, np.array(g.get("size").split(), dtype=float), rtol=1e-6)
    # The electronics tube, the one cylinder that holds no thruster, 0.3 m long.
    assert heavy_rrd[FRAME_CYLINDERS].static["Cylinders3D:lengths"][0] == [pytest.approx(0.3)]
    shrouds = heavy_rrd[SHROUDS].static
    assert len(shrouds["Cylinders3D:centers"][0]) == 8
    assert [lb.split()[0] for lb in shrouds["Cylinders3D:labels"][0]] == [
        f"T{k}" for k in range(1, 9)
    ]
    hull = heavy_rrd["/world/vehicle/hull"].static
    assert hull["Capsules3D:radii"][0] == [pytest.approx(0.127)]
    assert "/world/disturbance" in heavy_rrd.entities


def test_saturations_are_reported_in_newtons(heavy):
    lo, hi = _t200_limits()
    table = heavy.table.copy()
    rows = slice(10, 21)  # 11 samples of 0.1 s
    table[rows, heavy.columns.index("T3")] = hi
    table[rows, heavy.columns.index("T6")] = lo
    saturated = dataclasses.replace(heavy, table=table)
    events = [e for e in collect_events(saturated) if e.kind == "saturation"]
    assert [e.text.split(" for ")[0] for e in events] == [
        f"saturation: thruster 3 at T_max = {hi:g} N",
        f"saturation: thruster 6 at T_min = {lo:g} N",
    ]
    for e in events:
        assert e.t_s == pytest.approx(1.0)
        assert "for 1.1 s (1.0-2.1 s)" in e.text
    assert saturation_series(8, "T")[2] == "/series/thrusters/saturated_T3"


def test_the_recording_id_tells_the_coefficient_sets_apart(heavy):
    app, own = recording_ids(heavy)
    assert app == "auvsim_bluerov2_station_keeping"
    again = dataclasses.replace(heavy, vehicle=load_fossen_vehicle(HEAVY))
    assert recording_ids(again)[1] == own
    ids = {own}
    for spread in ("wu2018", "bluerov2_ignition"):
        other = dataclasses.replace(heavy, vehicle=load_fossen_vehicle(HEAVY, spread=spread))
        ids.add(recording_ids(other)[1])
    # The same trajectory with each coefficient set: three ids.
    assert len(ids) == 3
