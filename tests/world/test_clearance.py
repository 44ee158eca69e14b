"""Clearance of the hull from the basin (sim/world/clearance.py): the tracker's distances
from recorded poses against MuJoCo's own `mj_geomDistance` and against closed forms, contacts
dated at the crossing, margins held for their own geoms and dated, and the report; a run's
clearances against the per-step monitor of the first release (tests/world/reference_monitor.py)
and against the analytic distance along a wall."""

from __future__ import annotations

import copy

import numpy as np
import pytest

from sim.dynamics.kinematics import rotation_ned
from sim.dynamics.surface import Capsule
from sim.run.checks import check_scenario
from sim.run.runner import run_scenario
from sim.run.scenario import parse_scenario
from sim.run.setup import build_physics, prepare
from sim.tomlfile import read_toml
from sim.world import frames
from sim.world.clearance import ClearanceTracker, Margins, basin_faces, distances_at
from sim.world.tank import (
    BASIN_GEOMS,
    SURFACE,
    WORLD_GEOMS,
    make_tank,
)
from tests.conftest import SCENARIOS, TEST_SCENARIOS, scenario_with
from tests.world.reference_monitor import monitored_run

HULL_RADIUS_M, HULL_REACH_M = 0.3, 0.95 + 0.3  # capsule radius; bow tip ahead of the origin


WALL_STRIKE = TEST_SCENARIOS / "wall_strike.toml"


def test_clearance_along_a_wall_is_the_analytic_distance_minus_the_half_width():
    """Due north at a steady 1 m/s, 3 m from the east wall and 1.2 m deep: at every physics
    step the hull-to-wall clearance is 3 m minus the hull's half-width, to 1 mm."""
    data = copy.deepcopy(read_toml(WALL_STRIKE))
    data["initial"].update(x_m=0.0, y_m=44.0, z_m=1.2, psi_deg=0.0)
    data["commands"] = [{"t_s": 0.0, "speed_mps": 1.0, "depth_m": 1.2, "heading_deg": 0.0}]
    sc = parse_scenario(data, WALL_STRIKE)
    result = run_scenario(sc)
    tank = sc.basin
    t, east = result.clearance.series("basin_wall_east")
    assert t.size == 2001  # every 0.01 s step and t = 0
    np.testing.assert_allclose(east, tank.east_max_m - 44.0 - HULL_RADIUS_M, atol=1e-3)
    _, floor = result.clearance.series("basin_floor")
    np.testing.assert_allclose(floor, tank.floor_z_m - 1.2 - HULL_RADIUS_M, atol=1e-3)
    # It did travel: 20 m north, so the north wall's clearance fell by 20 m.
    _, north = result.clearance.series("basin_wall_north")
    assert north[0] - north[-1] == pytest.approx(20.0, abs=0.01)
    report = check_scenario(sc)
    east_min = report.clearance("basin_wall_east")
    assert east_min.min_m == pytest.approx(2.7, abs=1e-3)
    assert report.passed


def test_each_margin_is_held_for_its_own_geom():
    """Margins that differ: the walls are judged against wall_m, the floor against floor_m,
    the surface against surface_m from surface_from_s on."""
    m = Margins(wall_m=2.9, floor_m=1.0, surface_m=0.2, surface_from_s=5.0)
    for wall in ("basin_wall_south", "basin_wall_north", "basin_wall_west", "basin_wall_east"):
        assert m.for_geom(wall) == (2.9, 0.0)
    assert m.for_geom("basin_floor") == (1.0, 0.0)
    assert m.for_geom("water_surface") == (0.2, 5.0)


def test_clearances_and_contacts_equal_the_per_step_monitor():
    """wall_strike.toml: the runner's clearance minima (from the recorded poses) equal MuJoCo's
    own per-step `mj_geomDistance` to 1 mm, and its contacts are the same events at the same
    times to one physics step (the commands of the run replayed on the Python path)."""
    scenario = scenario_with(WALL_STRIKE)
    result = run_scenario(scenario)
    prep = prepare(scenario_with(WALL_STRIKE, run={"physics": "python"}))
    n = np.column_stack([result.column(f"n{i}") for i in range(1, 5)])
    run = scenario.run
    reference = monitored_run(
        prep.physics, lambda k: n[k], substeps=run.substeps, samples=run.samples
    )
    minima = reference.minima()
    report = result.clearance
    assert {c.geom for c in report.clearances} == set(minima)
    for c in report.clearances:
        low, t_low = minima[c.geom]
        assert c.min_m == pytest.approx(low, abs=1e-3), c.geom
        if low < 1.0:  # a clear minimum has a well-defined time
            assert c.t_s == pytest.approx(t_low, abs=run.dt_s + 1e-9), c.geom
    ours = [(e.kind, e.geom) for e in result.events if e.kind.startswith("contact")]
    theirs = [(e["kind"], e["geom"]) for e in reference.events]
    assert ours == theirs and ours  # the hull hits the east wall
    times = [e.t_s for e in result.events if e.kind.startswith("contact")]
    for t, ref in zip(times, reference.events, strict=True):
        assert t == pytest.approx(ref["t_s"], abs=run.dt_s)


CRUISE = read_toml(SCENARIOS / "open_loop_cruise.toml")


HULL_RADIUS_M, HULL_HALF_M = 0.3, 0.95  # dusauv.xml's capsule


def scenario(**sections):
    data = copy.deepcopy(CRUISE)
    for key, value in sections.items():
        data[key] = value
    return parse_scenario(data, SCENARIOS / "open_loop_cruise.toml")


@pytest.mark.parametrize("depth", [1.0, -0.5, -0.75])
def test_surface_distance_is_the_hull_top_below_the_surface(vehicle, depth):
    """MuJoCo's distance to the (downward-facing) surface plane works although the plane
    never collides: positive = hull fully under, by the depth of its highest point."""
    sc = scenario()
    physics = build_physics(sc, vehicle)
    tank = sc.basin
    from sim.world.clearance import distances_at

    theta = np.radians(10.0)
    eta = np.array([5.0, 5.0, depth, 0.0, theta, 0.3])
    dist, ft = distances_at(physics, eta, [SURFACE])[SURFACE]
    top = depth - HULL_HALF_M * np.sin(theta) - HULL_RADIUS_M  # the bow cap is highest
    assert dist == pytest.approx(top - tank.surface_z_m, abs=1e-9)
    # The closest points: the hull's highest point, and the surface straight above it.
    assert -ft[2] == pytest.approx(top, abs=1e-9)
    assert -ft[5] == pytest.approx(tank.surface_z_m, abs=1e-12)


# --- the tracker on poses given by hand ---------------------------------------------------------
TANK = make_tank({}, source="default")
CAPSULE = Capsule(np.zeros(3), np.array([1.0, 0.0, 0.0]), HULL_HALF_M, HULL_RADIUS_M)


def _tracker(**kw) -> ClearanceTracker:
    return ClearanceTracker(TANK, CAPSULE, nsim=1, margins=kw.pop("margins", Margins()), **kw)


def _feed(tracker, t, eta):
    """Feed poses eta (S, 6) at times t (S,) for one vehicle."""
    eta = np.asarray(eta, dtype=float)
    R = np.array([rotation_ned(*e[3:]) for e in eta])[None]
    tracker.update(
        np.asarray(t, dtype=float), eta[None, :, :3], R, np.ones((1, len(t)), dtype=bool)
    )


def test_the_tracker_is_mujocos_distance_at_any_pose():
    """At random poses inside the basin, the tracker's capsule-to-face distances equal
    MuJoCo's `mj_geomDistance` between the hull geom and each basin geom, to 1e-9 m."""
    prep = prepare(scenario())
    model = prep.physics.model
    names = [n for n in WORLD_GEOMS if n in BASIN_GEOMS]
    rng = np.random.default_rng(0)
    tracker = _tracker(keep_series=True)
    poses = []
    for _ in range(40):
        x = rng.uniform(TANK.north_min_m + 1.5, TANK.north_max_m - 1.5)
        y = rng.uniform(TANK.east_min_m + 1.5, TANK.east_max_m - 1.5)
        z = rng.uniform(TANK.surface_z_m + 0.4, TANK.floor_z_m - 0.4)
        poses.append([x, y, z, *rng.uniform(-0.4, 0.4, 2), rng.uniform(-np.pi, np.pi)])
    _feed(tracker, np.arange(40) * 0.01, poses)
    for name in names:
        _, ours = tracker.series(name)
        theirs = [distances_at(model, eta, [name])[name][0] for eta in poses]
        np.testing.assert_allclose(ours, theirs, rtol=0, atol=1e-9, err_msg=name)


def test_a_level_hull_is_its_radius_and_half_length_from_each_face():
    tracker = _tracker(keep_series=True)
    eta = [5.0, 10.0, 1.0, 0.0, 0.0, 0.0]  # level, heading north
    _feed(tracker, [0.0], [eta])
    expect = {
        "basin_floor": TANK.floor_z_m - 1.0 - HULL_RADIUS_M,
        "basin_wall_north": TANK.north_max_m - 5.0 - HULL_HALF_M - HULL_RADIUS_M,
        "basin_wall_south": 5.0 - TANK.north_min_m - HULL_HALF_M - HULL_RADIUS_M,
        "basin_wall_east": TANK.east_max_m - 10.0 - HULL_RADIUS_M,
        "basin_wall_west": 10.0 - TANK.east_min_m - HULL_RADIUS_M,
        "water_surface": 1.0 - TANK.surface_z_m - HULL_RADIUS_M,
    }
    for name, d in expect.items():
        assert tracker.series(name)[1][0] == pytest.approx(d, abs=1e-12), name


def test_a_contact_is_dated_where_the_hull_crosses_the_face():
    """Straight down at 0.5 m/s onto the floor, then back up: the contact is dated at the
    exact crossing (linear motion, linear interpolation), with the approach speed, and its
    end with how long and how deep it was."""
    z_touch = TANK.floor_z_m - HULL_RADIUS_M
    t = np.arange(0, 101) * 0.01
    z = z_touch - 0.1975 + 0.5 * t  # at the floor at t = 0.395 s, 0.3025 m in at 1 s
    up = z[::-1][1:]
    tracker = _tracker(keep_series=True)
    eta = [[5.0, 10.0, zk, 0.0, 0.0, 0.0] for zk in np.concatenate([z, up])]
    times = np.concatenate([t, 1.0 + t[1:]])
    _feed(tracker, times[:60], eta[:60])  # fed in two chunks: the state carries over
    _feed(tracker, times[60:], eta[60:])
    [hit, end] = tracker.events[0]
    assert (hit.kind, hit.geom) == ("contact", "basin_floor")
    assert hit.t_s == pytest.approx(0.395, abs=1e-9)
    assert hit.approach_speed_mps == pytest.approx(0.5, abs=1e-9)
    assert hit.position[2] == pytest.approx(TANK.floor_z_m, abs=0.02)
    assert hit.vehicle_position == pytest.approx((5.0, 10.0, z[40]), abs=1e-9)  # the 0.4 s step
    # Out again on the way up at 1.605 s: the first step clear of it, at 1.61 s, ends it.
    assert end.kind == "contact_end" and end.t_s == pytest.approx(1.61, abs=1e-9)
    assert end.duration_s == pytest.approx(1.61 - 0.395, abs=1e-9)
    assert end.max_penetration_m == pytest.approx(0.3025, abs=1e-9)
    report = tracker.report(0, scenario="down", path="down.toml", tank=TANK, dt_s=0.01)
    floor = report.clearance("basin_floor")
    assert floor.min_m == pytest.approx(-0.3025, abs=1e-9) and floor.t_s == pytest.approx(1.0)


def test_margins_date_the_first_time_under_them_and_judge_each_geom():
    tracker = _tracker(margins=Margins(wall_m=1.0, floor_m=0.5, surface_m=0.2, surface_from_s=0.5))
    t = np.arange(0, 11) * 0.1
    # Heading north along x toward the north wall; rising toward the surface.
    eta = [
        [TANK.north_max_m - 3.0 + 0.2 * k, 10.0, 1.0 - 0.15 * k, 0.0, 0.0, 0.0] for k in range(11)
    ]
    _feed(tracker, t, eta)
    report = tracker.report(0, scenario="s", path="s.toml", tank=TANK, dt_s=0.1)
    north = report.clearance("basin_wall_north")
    # The bow is 1 m off the north wall when 3 - 0.2 k - 1.25 = 1, k = 3.75: first under at 0.4 s.
    assert north.first_below_s == pytest.approx(0.4)
    assert north.min_m == pytest.approx(3.0 - 2.0 - HULL_HALF_M - HULL_RADIUS_M, abs=1e-9)
    assert not north.ok and north.margin_m == 1.0
    surface = report.clearance("water_surface")
    assert surface.window_s == (0.5, 1.0)  # judged from 0.5 s only
    assert surface.t_s == pytest.approx(1.0)
    # The hull's top (Z - 0.3 m) 0.2 m under the surface (-0.7 m) until Z = -0.2 m: 0.9 s.
    assert surface.first_below_s == pytest.approx(0.9)
    assert surface.min_m == pytest.approx(1.0 - 1.5 - TANK.surface_z_m - HULL_RADIUS_M, abs=1e-9)
    assert report.clearance("basin_floor").ok
    assert [v.geom for v in report.violations] == ["basin_wall_north", "water_surface"]
    assert not report.passed and report.lines()[-1] == "FAIL"
    with pytest.raises(ValueError, match="kept no series"):
        tracker.series("basin_floor")


def _level_at_surface_clearances(clearances):
    """Level poses north-bound in mid-basin whose hull clears the surface by `clearances` (m)."""
    return [[5.0, 10.0, TANK.surface_z_m + HULL_RADIUS_M + c, 0.0, 0.0, 0.0] for c in clearances]


def test_under_the_margin_before_its_window_is_not_below_it():
    """The surface margin (0.2 m from 0.5 s): awash until 0.4 s (0.05 m), clear from 0.5 s
    (0.5 m), then 0.1 m at 0.8 s. The first time below the margin is 0.8 s, inside the
    window, not 0 s; the minimum is the window's. Awash only before the window, the margin
    holds and no time below it is given."""
    margins = Margins(surface_m=0.2, surface_from_s=0.5)
    t = np.arange(0, 11) * 0.1
    dips = [0.05] * 5 + [0.5, 0.5, 0.5, 0.1, 0.3, 0.3]
    tracker = _tracker(margins=margins)
    _feed(tracker, t, _level_at_surface_clearances(dips))
    surface = tracker.report(0, scenario="s", path="s.toml", tank=TANK, dt_s=0.1).clearance(SURFACE)
    assert surface.first_below_s == pytest.approx(0.8)
    assert surface.min_m == pytest.approx(0.1, abs=1e-9) and surface.t_s == pytest.approx(0.8)
    assert surface.window_s == (0.5, 1.0) and not surface.ok
    assert surface.as_dict()["first_below_s"] == pytest.approx(0.8)
    early = _tracker(margins=margins)
    _feed(early, t, _level_at_surface_clearances([0.05] * 5 + [0.5] * 6))
    report = early.report(0, scenario="s", path="s.toml", tank=TANK, dt_s=0.1)
    surface = report.clearance(SURFACE)
    assert surface.first_below_s is None and surface.as_dict()["first_below_s"] is None
    assert surface.ok and surface.min_m == pytest.approx(0.5, abs=1e-9)
    assert not early.margin_broken[0] and report.passed
    # Started again at 7 s awash: its window starts at 7.5 s, so that first pose is not below.
    again = _tracker(margins=margins)
    _feed(again, t, _level_at_surface_clearances([0.5] * 11))
    [awash] = _level_at_surface_clearances([0.05])
    again.restart(np.array([0]), 7.0, np.array([awash[:3]]), np.array([np.eye(3)]))
    assert not again.margin_broken[0]
    _feed(again, 7.0 + t[1:], _level_at_surface_clearances([0.05] * 4 + [0.5] * 6))
    surface = again.report(0, scenario="s", path="s.toml", tank=TANK, dt_s=0.1).clearance(SURFACE)
    assert surface.first_below_s is None and surface.window_s == (7.5, 8.0)
    assert not again.margin_broken[0]


def test_open_water_has_only_the_surface():
    tank = make_tank({"kind": "open_water"}, source="test")
    assert [f.name for f in basin_faces(tank)] == ["water_surface"]
    assert [f.name for f in basin_faces(TANK)] == list(WORLD_GEOMS)


def test_may_matter_is_whether_update_would_see_a_contact_or_a_broken_margin():
    """At random poses of a capsule off the body origin and tilted, near every face: True
    exactly where feeding the step to `update` contacts a wall or the floor or breaks a
    margin within its window."""
    axis = np.array([1.0, 0.1, -0.05]) / np.linalg.norm([1.0, 0.1, -0.05])
    capsule = Capsule(np.array([0.1, 0.05, -0.04]), axis, HULL_HALF_M, HULL_RADIUS_M)
    margins = Margins(wall_m=1.0, floor_m=0.5, surface_m=0.2, surface_from_s=0.5)
    rng = np.random.default_rng(3)
    answers = []
    for _ in range(300):
        x = rng.uniform(TANK.north_min_m - 0.5, TANK.north_min_m + 8.0)
        y = rng.uniform(TANK.east_max_m - 8.0, TANK.east_max_m + 0.5)
        z = rng.uniform(TANK.surface_z_m, TANK.floor_z_m)
        eta = np.array([x, y, z, *rng.uniform(-0.6, 0.6, 2), rng.uniform(-np.pi, np.pi)])
        t = np.array([rng.choice([0.2, 0.8])])
        tracker = ClearanceTracker(TANK, capsule, nsim=1, margins=margins)
        qpos = frames.qpos_from_eta(eta)[None, None, :]
        said = tracker.may_matter(t, qpos, np.ones((1, 1), dtype=bool))
        assert not tracker.may_matter(t, qpos, np.zeros((1, 1), dtype=bool))  # not taken
        R = rotation_ned(*eta[3:])[None, None]
        tracker.update(t, eta[None, None, :3], R, np.ones((1, 1), dtype=bool))
        seen = bool(tracker.in_contact[0] or tracker.margin_broken[0] or tracker.events[0])
        assert said == seen, eta
        answers.append(said)
    assert 20 < sum(answers) < 280  # both answers, many times


def test_a_restart_with_its_pose_is_a_fresh_trackers_first_step():
    margins = Margins(wall_m=1.0, floor_m=0.5, surface_m=0.2, surface_from_s=0.0)
    # The first vehicle starts 0.75 m off the north wall (its bow 1.25 m ahead): under margin.
    poses = [[TANK.north_max_m - 2.0, 10.0, 0.3, 0.1, -0.05, 0.2], [5.0, 10.0, 1.0, 0.0, 0.0, 1.0]]
    later = [[TANK.north_max_m - 2.1, 10.0, 0.31, 0.1, -0.05, 0.2], [5.1, 10.0, 1.0, 0.0, 0.0, 1.0]]

    def feed(tracker, t, etas):
        etas = np.asarray(etas, dtype=float)
        R = np.array([rotation_ned(*e[3:]) for e in etas])[:, None]
        tracker.update(np.array([t]), etas[:, None, :3], R, np.ones((2, 1), dtype=bool))

    fresh = ClearanceTracker(TANK, CAPSULE, nsim=2, margins=margins)
    feed(fresh, 0.0, poses)
    feed(fresh, 0.01, later)
    again = ClearanceTracker(TANK, CAPSULE, nsim=2, margins=margins)
    feed(again, 0.0, [[3.0, 3.0, 2.0, 0.0, 0.0, 0.0]] * 2)  # elsewhere, before the restart
    feed(again, 7.0, [[3.0, 3.0, 2.0, 0.0, 0.0, 0.0]] * 2)
    etas = np.asarray(poses, dtype=float)
    R = np.array([rotation_ned(*e[3:]) for e in etas])
    again.restart(np.arange(2), 7.0, etas[:, :3], R)
    feed(again, 7.01, later)
    for sim in range(2):
        a = fresh.report(sim, scenario="s", path="s.toml", tank=TANK, dt_s=0.01).as_dict()
        b = again.report(sim, scenario="s", path="s.toml", tank=TANK, dt_s=0.01).as_dict()
        for ca, cb in zip(a["clearances"], b["clearances"], strict=True):
            assert cb["min_m"] == ca["min_m"] and cb["hull_point"] == ca["hull_point"]
            assert cb["t_s"] == pytest.approx(ca["t_s"] + 7.0, abs=1e-9)
            if ca["first_below_s"] is None:
                assert cb["first_below_s"] is None
            else:
                assert cb["first_below_s"] == pytest.approx(ca["first_below_s"] + 7.0, abs=1e-9)
    assert fresh.margin_broken.tolist() == again.margin_broken.tolist() == [True, False]
