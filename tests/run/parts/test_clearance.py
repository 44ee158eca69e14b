"""The clearance tracker as a part of the loop (sim/run/parts/clearance.py): it starts from
the initial pose, is fed the recorded steps in chunks whose size changes nothing, keeps the
per-step series for a single run only, and gives each vehicle its report and contacts."""

from __future__ import annotations

import numpy as np
import pytest

import sim.run.parts.clearance as part
from sim.dynamics.kinematics import rotation_ned
from sim.outputs.files import summary
from sim.run.loop import Loop
from sim.run.runner import run_batch, run_scenario
from sim.world import frames
from tests.conftest import TEST_SCENARIOS, scenario_with, short_tank_test

WALL_STRIKE = TEST_SCENARIOS / "wall_strike.toml"
HULL_RADIUS_M = 0.3


def _strike(**run):
    """The wall strike, to just after the contact (at 15.75 s)."""
    return scenario_with(WALL_STRIKE, run={"duration_s": 16.5, **run})


def test_the_chunk_size_changes_nothing(monkeypatch):
    reference = run_scenario(_strike())
    assert any(e.kind == "contact" for e in reference.events)
    monkeypatch.setattr(part, "_TRACK_CHUNK_VEHICLE_SAMPLES", 1)  # every sample on its own
    small = run_scenario(_strike())
    assert small.clearance.as_dict() == reference.clearance.as_dict()
    assert [e.as_json() for e in small.events] == [e.as_json() for e in reference.events]
    for geom in ("basin_wall_east", "basin_floor"):
        np.testing.assert_array_equal(
            small.clearance.series(geom)[1], reference.clearance.series(geom)[1]
        )


def test_the_series_starts_at_the_initial_pose_and_has_every_step():
    r = run_scenario(scenario_with(WALL_STRIKE, run={"duration_s": 2.0}))
    t, east = r.clearance.series("basin_wall_east")
    assert t.size == r.steps + 1 == 201
    np.testing.assert_allclose(t, np.arange(201) * 0.01, atol=1e-9)
    # At t = 0, heading east at y = 30 m: the bow cap (0.95 m ahead, radius 0.3 m) to the wall.
    assert east[0] == pytest.approx(r.tank.east_max_m - 30.0 - 0.95 - HULL_RADIUS_M, abs=1e-9)
    assert east[-1] < east[0] - 1.9  # 2 m closer after 2 s at 1 m/s


def test_a_batch_keeps_no_series_but_the_same_minima():
    a = scenario_with(WALL_STRIKE, run={"duration_s": 2.0})
    b = scenario_with(WALL_STRIKE, run={"duration_s": 2.0}, initial={"y_m": 25.0})
    ra, rb = run_batch([a, b])
    with pytest.raises(ValueError, match="kept no time series"):
        ra.clearance.series("basin_floor")
    alone = run_scenario(a).clearance
    assert ra.clearance.as_dict() == alone.as_dict()
    east = {c.geom: c.min_m for c in rb.clearance.clearances}["basin_wall_east"]
    assert east == pytest.approx(alone.clearance("basin_wall_east").min_m + 5.0, abs=1e-3)


def test_rotations_of_recorded_poses_are_the_paper_attitudes():
    rng = np.random.default_rng(0)
    eta = np.column_stack([rng.normal(0, 5, (12, 3)), rng.uniform(-1.0, 1.0, (12, 3))])
    qpos = np.array([frames.qpos_from_eta(e) for e in eta]).reshape(3, 4, 7)
    R = part.rotations(qpos)
    assert R.shape == (3, 4, 3, 3)
    for e, Rk in zip(eta, R.reshape(12, 3, 3), strict=True):
        np.testing.assert_allclose(Rk, rotation_ned(*e[3:]), atol=1e-14)


def test_flushing_only_near_a_face_keeps_contacts_and_margins_current():
    """Driven sample by sample (an environment's loop), `flush_if_near` leaves the steps far
    from every face waiting, yet after every sample the contact and margin flags are those of
    a tracker fed every sample, and at the end the reports and events are the same."""
    sc = scenario_with(WALL_STRIKE, run={"duration_s": 16.5}, checks={"wall_m": 0.5})
    near, every = Loop([sc], log=False), Loop([sc], log=False)
    waited = 0
    for _ in range(sc.run.samples):
        for loop in (near, every):
            loop.act(loop.control.controller(*loop.observe()))
        near.part("clearance").flush_if_near()
        every.part("clearance").flush()
        waited = max(waited, len(near.part("clearance")._pending))
        a, b = near.part("clearance").tracker, every.part("clearance").tracker
        assert a.in_contact.tolist() == b.in_contact.tolist()
        assert a.margin_broken.tolist() == b.margin_broken.tolist()
        assert len(a.events[0]) == len(b.events[0])
    assert waited > 100  # most of the way the steps waited
    assert any(
        e.kind == "contact" for e in near.part("clearance").tracker.events[0]
    )  # seen as it came
    near.part("clearance").flush()
    a, b = near.part("clearance").tracker, every.part("clearance").tracker
    ra, rb = (x.report(0, scenario="s", path="s", tank=near.tank, dt_s=0.01) for x in (a, b))
    assert ra.as_dict() == rb.as_dict()
    assert [e.as_json() for e in a.events[0]] == [e.as_json() for e in b.events[0]]


def test_summary_dates_the_surface_margin_within_its_window_only():
    """The tank test starts awash (Table 1): its hull is out of the water for its first
    seconds, under any surface margin. summary.json's clearance gives the first time below
    the margin within the window [surface_from_s, end] alone (None where the run keeps it
    there), and the minimum over that window, from the run's own per-step series."""
    margin = 0.25
    for start in (1.0, 5.0):
        r = run_scenario(
            short_tank_test(6.0, checks={"surface_m": margin, "surface_from_s": start})
        )
        t, d = r.clearance.series("water_surface")
        inwin = t >= start - 1e-9
        assert (d[~inwin] < margin).any()  # awash before the window
        below = inwin & (np.round(d, 9) < margin)
        entry = next(
            c for c in summary(r)["clearance"]["clearances"] if c["geom"] == "water_surface"
        )
        assert entry["window_s"] == [start, 6.0]
        assert entry["min_m"] == pytest.approx(d[inwin].min(), abs=1e-9)
        if below.any():
            assert entry["first_below_s"] == pytest.approx(t[below][0], abs=1e-9)
            assert entry["first_below_s"] >= start and entry["ok"] is False
        else:
            assert entry["first_below_s"] is None and entry["ok"] is True
        assert r.clearance.passed == (not below.any())
