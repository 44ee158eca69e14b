"""The Rerun recording of a run of named actuators (sim/outputs/recording/): the REMUS 100's
hull from its MJCF's visual geoms, each fin's boxes turned about the fin's axis through its
site by the logged deflection, an arrow per actuator, one plot per actuator in the unit it is
shown in (a fin's angle in degrees, as the attitude's) against its limits, and saturation in
those units. The run is tests/outputs/remus_runs.py's: the rudder held at its 15 deg limit
from 1.2 s, the stern planes from -5 deg to 0, the propeller at 20 rev/s."""

from __future__ import annotations

import math
import xml.etree.ElementTree as ET

import numpy as np
import pytest

from sim.dynamics.fossen_data import load_fossen_vehicle
from sim.outputs.recording import read_recording
from sim.outputs.recording.layout import (
    FINS,
    FRAME_BOXES,
    FRAME_CYLINDERS,
    FRAME_ELLIPSOIDS,
    HULL,
    HULL_ENVELOPE_RGBA,
    SATURATED_RGBA,
    THRUSTERS,
    actuator_plots,
    plot_groups,
)
from sim.outputs.recording.write import (
    arrow_metres_per_newton,
    collect_events,
    fin_of_box,
    record_run,
)
from tests.outputs.remus_runs import (
    PROPELLER_RPS,
    REMUS,
    RUDDER_STEP_S,
    remus_run,
)

# float32 in the file.
F32 = 1e-6


# Logging mistakes raise instead of warning.
pytestmark = pytest.mark.usefixtures("strict_rerun")


@pytest.fixture(scope="module")
def remus(tmp_path_factory):
    return remus_run(tmp_path_factory.mktemp("remus"))


@pytest.fixture(scope="module")
def remus_rrd(remus, tmp_path_factory):
    path = tmp_path_factory.mktemp("remus_rrd") / "recording.rrd"
    record_run(remus, path)
    return read_recording(path)


@pytest.fixture(scope="module")
def vehicle():
    return load_fossen_vehicle(REMUS)


def _mjcf_geoms() -> dict[str, ET.Element]:
    root = ET.parse(REMUS / "remus100.xml").getroot()
    body = root.find(".//body[@name='remus100']")
    return {g.get("name"): g for g in body.findall("geom")}


def _frd(text: str) -> np.ndarray:
    """An MJCF position (body FLU) in body FRD."""
    return np.array([1.0, -1.0, -1.0]) * np.array(text.split(), dtype=float)


def _rotation(q: np.ndarray) -> np.ndarray:
    """The rotation matrix of an (x, y, z, w) unit quaternion."""
    x, y, z, w = q
    return np.array(
        [
            [1 - 2 * (y * y + z * z), 2 * (x * y - z * w), 2 * (x * z + y * w)],
            [2 * (x * y + z * w), 1 - 2 * (x * x + z * z), 2 * (y * z - x * w)],
            [2 * (x * z - y * w), 2 * (y * z + x * w), 1 - 2 * (x * x + y * y)],
        ]
    )


def _packed(rgba) -> int:
    """An RGBA colour as Rerun stores it (0xRRGGBBAA)."""
    r, g, b, a = rgba
    return (r << 24) | (g << 16) | (b << 8) | a


def _fin_transforms(remus_rrd, name: str) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(times, translations, quaternions) of a fin's entity, one per sample."""
    data = remus_rrd[f"{FINS}/{name}"]
    q_rows = data.rows("Transform3D:quaternion")
    keep = [k for k, q in enumerate(q_rows) if q is not None]
    times = data.times[keep]
    translations = np.array([data.rows("Transform3D:translation")[k][0] for k in keep])
    quaternions = np.array([q_rows[k][0] for k in keep], dtype=float)
    return times, translations, quaternions


def test_each_fin_turns_by_its_logged_deflection_about_its_axis_through_its_site(
    remus, remus_rrd, vehicle
):
    t = remus.column("t")
    for fin in vehicle.fins:
        times, translations, q = _fin_transforms(remus_rrd, fin.name)
        np.testing.assert_allclose(times, t, atol=1e-9)
        delta = remus.column(f"delta_{fin.name}")
        # The turn is about the fin's axis, by the logged angle.
        np.testing.assert_allclose(np.cross(q[:, :3], fin.axis), 0.0, atol=F32)
        angle = 2.0 * np.arctan2(q[:, :3] @ fin.axis, q[:, 3])
        np.testing.assert_allclose(angle, delta, atol=F32)
        # About the fin's site: the site stays where it is.
        for k in (0, len(t) // 2, len(t) - 1):
            moved = translations[k] + _rotation(q[k]) @ fin.position_m
            np.testing.assert_allclose(moved, fin.position_m, atol=F32)
    # The rudder moved: 5 deg, then held at its 15 deg limit (its servo stops there).
    rudder = remus.column("delta_rudder")
    _, _, q = _fin_transforms(remus_rrd, "rudder")
    angle = np.degrees(2.0 * np.arctan2(q[:, :3] @ vehicle.fins[0].axis, q[:, 3]))
    assert angle[0] == pytest.approx(5.0, abs=1e-5)
    assert angle[-1] == pytest.approx(15.0, abs=1e-5)
    assert rudder.max() == vehicle.fins[0].limit_rad == pytest.approx(math.radians(15.0))


def test_a_positive_rudder_turns_its_leading_edge_to_port_and_the_stern_planes_up(remus, remus_rrd):
    """Where the recording puts a fin's leading edge, by hand: turned about the fin's axis
    through its site (x = -0.8 m) by the angle, a point 0.13 m ahead of it (the box's front,
    at x = -0.67 m) moves sideways by 0.13 m sin(angle)."""
    geoms = _mjcf_geoms()
    site = np.array([-0.8, 0.0, 0.0])
    for fin, box, row, lateral, expected_sign in (
        # The rudder at +15 deg (the last sample): its leading edge to port (-y).
        ("rudder", "rudder_top", -1, 1, -1.0),
        # The stern planes at -5 deg (the first sample): the leading edge down (+z).
        ("stern_planes", "stern_port", 0, 2, 1.0),
    ):
        centre = _frd(geoms[box].get("pos"))
        half = np.array(geoms[box].get("size").split(), dtype=float)
        leading = centre + np.array([half[0], 0.0, 0.0])
        ahead = leading[0] - site[0]
        assert ahead == pytest.approx(0.13)
        _, translations, q = _fin_transforms(remus_rrd, fin)
        moved = translations[row] + _rotation(q[row]) @ leading
        delta = abs(remus.column(f"delta_{fin}")[row])
        assert moved[lateral] - leading[lateral] == pytest.approx(
            expected_sign * ahead * math.sin(delta), abs=F32
        )
        assert moved[0] == pytest.approx(site[0] + ahead * math.cos(delta), abs=F32)


def test_the_hull_is_the_mjcfs_spheroid_nose_and_propeller_disc_and_the_fins_its_boxes(
    remus, remus_rrd
):
    geoms = _mjcf_geoms()
    ellipsoids = remus_rrd[FRAME_ELLIPSOIDS].static
    np.testing.assert_allclose(
        ellipsoids["Ellipsoids3D:half_sizes"][0], [[0.8, 0.095, 0.095], [0.03, 0.03, 0.03]], F32
    )
    np.testing.assert_allclose(
        ellipsoids["Ellipsoids3D:centers"][0], [[0.0, 0.0, 0.0], [0.72, 0.0, 0.0]], atol=F32
    )
    disc = remus_rrd[FRAME_CYLINDERS].static
    assert disc["Cylinders3D:radii"][0] == [pytest.approx(0.07)]
    assert disc["Cylinders3D:lengths"][0] == [pytest.approx(0.01)]
    np.testing.assert_allclose(disc["Cylinders3D:centers"][0], [[-0.81, 0.0, 0.0]], atol=F32)
    # All four boxes are fins': none is left to the frame.
    assert FRAME_BOXES not in remus_rrd.entities
    for fin, boxes in (
        ("rudder", ("rudder_top", "rudder_bottom")),
        ("stern_planes", ("stern_port", "stern_starboard")),
    ):
        static = remus_rrd[f"{FINS}/{fin}"].static
        np.testing.assert_allclose(
            static["Boxes3D:centers"][0], [_frd(geoms[b].get("pos")) for b in boxes], atol=F32
        )
        np.testing.assert_allclose(
            static["Boxes3D:half_sizes"][0],
            [np.array(geoms[b].get("size").split(), dtype=float) for b in boxes],
            rtol=F32,
        )
    # The capsule is the clearance's envelope, translucent about the spheroid.
    [[colour]] = remus_rrd[HULL].static["Capsules3D:colors"]
    assert colour & 0xFF == HULL_ENVELOPE_RGBA[3]


def test_a_box_is_a_fins_plate_when_the_fins_axis_lies_in_it(vehicle):
    rudder, stern = vehicle.fins
    # A plate thin across y, above the hull: the rudder's (its axis z lies in it).
    assert fin_of_box(np.array([0.0, 1.0, 0.0]), np.array([-0.72, 0.0, -0.1]), (rudder, stern)) == 0
    # Thin across z, to port: the stern planes'.
    assert fin_of_box(np.array([0.0, 0.0, 1.0]), np.array([-0.72, -0.1, 0.0]), (rudder, stern)) == 1
    # A plate thin across x (normal to both axes) on the hull's axis: no fin's.
    assert (
        fin_of_box(np.array([1.0, 0.0, 0.0]), np.array([-0.72, 0.0, 0.0]), (rudder, stern)) is None
    )


def test_a_fin_turns_red_while_at_its_limit(remus, remus_rrd):
    rudder = remus_rrd[f"{FINS}/rudder"]
    rows = [(t, c) for t, c in zip(rudder.times, rudder.rows("Boxes3D:colors"), strict=True) if c]
    # At the start in the MJCF's colour (0.15 0.15 0.15 1), red from the first sample at 15 deg.
    assert [t for t, _ in rows] == pytest.approx([0.0, 1.2])
    grey, red = _packed((38, 38, 38, 255)), _packed(SATURATED_RGBA)
    assert rows[0][1] == [grey, grey]
    assert rows[1][1] == [red, red]
    stern = remus_rrd[f"{FINS}/stern_planes"]
    assert [c for c in stern.rows("Boxes3D:colors") if c] == [[grey, grey]]


def test_each_actuator_has_its_plot_in_its_unit_against_its_limits(remus, remus_rrd, vehicle):
    assert plot_groups(remus) == (
        "speed",
        "depth",
        "heading",
        "delta_rudder",
        "delta_stern_planes",
        "n_propeller",
        "attitude",
    )
    assert len(actuator_plots(remus)) == len(vehicle.actuator_names) == 3
    assert not any(e.startswith("/series/propellers") for e in remus_rrd.entities)
    for fin in ("rudder", "stern_planes"):
        column = f"delta_{fin}"
        np.testing.assert_allclose(
            remus_rrd[f"/series/{column}/{column}"].scalars(),
            np.degrees(remus.column(column)),
            rtol=F32,
            atol=F32,
        )
        np.testing.assert_allclose(remus_rrd[f"/series/{column}/max"].scalars(), [15.0, 15.0])
        np.testing.assert_allclose(remus_rrd[f"/series/{column}/min"].scalars(), [-15.0, -15.0])
    np.testing.assert_allclose(
        remus_rrd["/series/n_propeller/n_propeller"].scalars(), PROPELLER_RPS, rtol=F32
    )
    # PVS's nMax = 1525 rpm.
    np.testing.assert_allclose(remus_rrd["/series/n_propeller/max"].scalars(), [1525 / 60] * 2)
    np.testing.assert_allclose(remus_rrd["/series/n_propeller/min"].scalars(), [-1525 / 60] * 2)
    # The rudder's saturated samples, from 1.2 s (the servo reaches 15 deg 0.1 ln 3 s after
    # the step at 1 s) to the end; the others never saturate.
    saturated = remus_rrd["/series/delta_rudder/saturated"]
    t = remus.column("t")
    first = RUDDER_STEP_S + vehicle.fins[0].time_constant_s * math.log(3.0)
    expected = t[t >= first]
    assert expected[0] == pytest.approx(1.2)
    np.testing.assert_allclose(saturated.times, expected, atol=1e-9)
    np.testing.assert_allclose(saturated.scalars(), 15.0, rtol=F32)
    assert "/series/delta_stern_planes/saturated" not in remus_rrd.entities
    assert "/series/n_propeller/saturated" not in remus_rrd.entities


def test_the_arrows_are_the_propellers_thrust_and_the_fins_lift(remus, remus_rrd, vehicle):
    """Each actuator's arrow, by the laws of sim/dynamics/fossen_actuators.py's docstring
    written out here: the propeller's (1 - t) rho D^4 (KT_0 n^2 + KT_J (V_a / D) n) along +x,
    V_a = (1 - w) |v|; the rudder's lift 1/2 rho (u^2 + v^2) A CL delta to port and drag
    1/2 rho (u^2 + v^2) A CD delta^2 aft; one hull diameter at the propeller's bollard pull."""
    rho = vehicle.model.rho
    [prop] = vehicle.propellers
    rudder = vehicle.fins[0]
    D = prop.diameter_m
    n_max = prop.speed_limits_rps[1]
    bollard = rho * (1.0 - prop.thrust_deduction) * D**4 * prop.KT_0 * n_max**2
    assert bollard == pytest.approx(104.6, abs=0.1)
    scale = 2.0 * 0.095 / bollard
    assert arrow_metres_per_newton(remus, remus.geometry) == pytest.approx(scale, rel=1e-12)
    u, v, w = (remus.column(c) for c in ("u", "v", "w"))
    n = remus.column("n_propeller")
    V_a = (1.0 - prop.wake_fraction) * np.sqrt(u**2 + v**2 + w**2)
    thrust = (
        rho * (1.0 - prop.thrust_deduction) * D**4 * (prop.KT_0 * n**2 + prop.KT_J * V_a / D * n)
    )
    delta = remus.column("delta_rudder")
    q = 0.5 * rho * (u**2 + v**2) * rudder.area_m2
    arrows = remus_rrd[THRUSTERS]
    assert arrows.static["Arrows3D:labels"][0] == ["rudder", "stern_planes", "propeller"]
    for row in (5, 20, len(u) - 1):
        vectors = np.array(arrows.rows("Arrows3D:vectors")[row], dtype=float)
        np.testing.assert_allclose(vectors[2], [thrust[row] * scale, 0.0, 0.0], rtol=1e-6)
        np.testing.assert_allclose(
            vectors[0],
            [
                -q[row] * rudder.drag_slope * delta[row] ** 2 * scale,
                -q[row] * rudder.lift_slope * delta[row] * scale,
                0.0,
            ],
            rtol=1e-5,
            atol=1e-9,
        )
    assert thrust[-1] > 20.0  # the propeller pushes: the arrow is not zero


def test_the_saturation_event_names_the_fin_and_its_limit_in_degrees_and_radians(remus):
    [event] = [e for e in collect_events(remus) if e.kind == "saturation"]
    # From 1.2 s; the last sample holds for one period (to 4.1 s).
    assert (
        event.text
        == "saturation: delta_rudder at its max 15 deg (0.2618 rad) for 2.9 s (1.2-4.1 s)"
    )
    assert event.t_s == pytest.approx(1.2)
