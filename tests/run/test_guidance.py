"""Line-of-sight waypoint guidance (sim/run/guidance.py)."""

from __future__ import annotations

import math

import pytest

from sim.run.guidance import LOSGuidance


# --- waypoint guidance -------------------------------------------------------------------
def test_los_heading_is_the_path_angle_plus_the_lookahead_correction():
    g = LOSGuidance(
        waypoints=[(10.0, 0.0, None)], lookahead_m=5.0, acceptance_radius_m=1.0, from_s=0.0
    )
    psi, _ = g.update(0.0, 0.0, 0.0)
    assert psi == pytest.approx(0.0)  # on the path, pointing at the waypoint (north)
    psi, _ = g.update(0.1, 2.0, 1.0)  # 1 m east of the leg: steer back west
    assert psi == pytest.approx(-math.atan(1.0 / 5.0))
    psi, _ = g.update(0.2, 9.5, 0.0)  # within the acceptance radius: done, heading held
    assert g.finished and psi == pytest.approx(0.0)
    assert [e.index for e in g.events] == [0]


def _square() -> LOSGuidance:
    """Three waypoints, depths given for the first two only."""
    return LOSGuidance(
        waypoints=[(10.0, 0.0, 1.0), (10.0, 10.0, 1.5), (0.0, 10.0, None)],
        lookahead_m=4.0,
        acceptance_radius_m=1.0,
        from_s=2.0,
    )


def test_nothing_is_commanded_before_from_s_and_the_first_leg_starts_where_the_vehicle_is():
    g = _square()
    assert g.update(1.9, 3.0, 3.0) == (None, None)
    assert g.start is None
    psi, depth = g.update(2.0, 0.0, 2.0)
    assert g.start == (0.0, 2.0) and depth == 1.0
    assert psi == pytest.approx(math.atan2(-2.0, 10.0))  # on the leg from (0, 2) to (10, 0)


def test_the_cross_track_error_is_measured_from_the_leg():
    g = _square()
    g.update(2.0, 0.0, 0.0)
    for offset in (-3.0, -0.5, 0.5, 3.0):
        psi, _ = g.update(3.0, 4.0, offset)  # the leg runs north along y = 0
        assert psi == pytest.approx(math.atan(-offset / 4.0))


def test_a_waypoint_passed_along_the_leg_counts_and_the_last_heading_is_held():
    g = _square()
    g.update(2.0, 0.0, 0.0)
    # 11 m north (past waypoint 0 along its leg) and 3 m off: reached, on to the next leg.
    psi, depth = g.update(5.0, 11.0, 3.0, 1.2)
    assert [e.index for e in g.events] == [0] and depth == 1.5
    assert g.events[0].position == (11.0, 3.0, 1.2) and g.events[0].t_s == 5.0
    # The leg east from (10, 0): 1 m north of it is a cross-track error of -1 m, steered back.
    assert psi == pytest.approx(math.pi / 2 + math.atan(1.0 / 4.0))
    g.update(8.0, 10.0, 9.5)  # within 1 m of waypoint 1
    psi, depth = g.update(12.0, 0.5, 10.0)  # and of waypoint 2
    assert g.finished and [e.index for e in g.events] == [0, 1, 2]
    assert depth is None and psi == pytest.approx(math.pi)  # the last leg's heading, west
    assert g.update(13.0, -5.0, 0.0) == (pytest.approx(math.pi), None)


def test_the_report_says_which_waypoints_were_reached_and_when():
    g = _square()
    g.update(2.0, 0.0, 0.0)
    g.update(4.0, 9.5, 0.0)
    report = g.report()
    assert not report.finished
    assert [(w.index, w.reached_s) for w in report.waypoints] == [(0, 4.0), (1, None), (2, None)]
    assert [(w.x_m, w.y_m, w.depth_m) for w in report.waypoints] == g.waypoints


def test_a_waypoint_at_the_acceptance_radius_is_reached_and_just_outside_it_is_not():
    """The acceptance circle is closed: 2 m short of a waypoint with a 2 m radius (exactly,
    in binary) reaches it; one ulp farther, on the leg, does not."""

    def guidance() -> LOSGuidance:
        g = LOSGuidance(
            waypoints=[(16.0, 0.0, None), (16.0, 8.0, None)],
            lookahead_m=4.0,
            acceptance_radius_m=2.0,
            from_s=0.0,
        )
        g.update(0.0, 0.0, 0.0)
        return g

    at = guidance()
    at.update(1.0, 14.0, 0.0)
    assert [e.index for e in at.events] == [0] and at.leg == 1
    outside = guidance()
    psi, _ = outside.update(1.0, math.nextafter(14.0, 0.0), 0.0)
    assert outside.events == [] and outside.leg == 0 and psi == 0.0
