"""A run says what happened: contact episodes, broken margins, saturation, missed waypoints
(sim/run/warnings.py), in summary.json's `warnings` and on `auvsim run`'s output, every value
with its unit."""

from __future__ import annotations

import dataclasses
import json
import math
from types import SimpleNamespace

import numpy as np
import pytest

from sim.cli import main
from sim.events import Contact, ContactEnd
from sim.run.paper_checks import saturation_mask
from sim.run.runner import run_scenario
from sim.run.scenario import load_scenario, parse_scenario
from sim.run.warnings import (
    CONTACT_EPISODE_GAP_S,
    actuator_range_text,
    actuator_value_text,
    contact_episodes,
    run_warnings,
    vehicle_sanity,
)
from tests.conftest import SCENARIOS, TEST_SCENARIOS, heavy_with_wrong_volume, scenario_with
from tests.outputs.remus_runs import CONTROL_DT_S, DURATION_S, RUDDER_STEP_S, remus_run

CORNER = TEST_SCENARIOS / "corner_chatter.toml"


@pytest.fixture(scope="module")
def corner():
    return run_scenario(load_scenario(CORNER))


def _episodes_by_hand(events: list) -> list[list]:
    """Contacts grouped as the docs say: a new episode once the hull has been clear of every
    basin geom for more than CONTACT_EPISODE_GAP_S."""
    groups: list[list] = []
    touching: set[str] = set()
    clear_since = None
    for e in events:
        if e.kind == "contact":
            if not groups or (not touching and e.t_s - clear_since > CONTACT_EPISODE_GAP_S):
                groups.append([])
            groups[-1].append(e)
            touching.add(e.geom)
        elif e.kind == "contact_end":
            touching.discard(e.geom)
            clear_since = e.t_s
    return groups


def test_wall_chatter_is_a_few_contact_episodes(corner):
    contacts = [e for e in corner.events if e.kind == "contact"]
    assert len(contacts) > 200  # chatter: hundreds of contact events
    warnings = run_warnings(corner)
    episodes = [w for w in warnings if w["kind"] == "contact"]
    groups = _episodes_by_hand(corner.events)
    assert len(episodes) == len(groups) == 5
    assert sum(w["count"] for w in episodes) == len(contacts)
    for w, group in zip(episodes, groups, strict=True):
        assert w["count"] == len(group)
        assert w["t_s"] == group[0].t_s
        assert w["position_m"] == list(group[0].position)
        assert w["max_approach_speed_mps"] == pytest.approx(
            max(e.approach_speed_mps for e in group), abs=1e-9
        )
        assert w["message"].startswith(f"contact: {len(group)} contact")
    # The last episode: pressed into the corner, touching both walls until the end.
    last = episodes[-1]
    assert set(last["geoms"]) == {"basin_wall_north", "basin_wall_east"}
    assert last["in_contact_at_end"] is True
    assert last["end_s"] == pytest.approx(25.0)
    assert last["count"] > 200
    assert "until the end of the run" in last["message"]


def test_broken_margins_are_warnings(corner):
    margins = [w for w in run_warnings(corner) if w["kind"] == "margin"]
    violated = [c for c in corner.clearance.clearances if not c.ok]
    assert [w["geom"] for w in margins] == [c.geom for c in violated]
    assert {w["geom"] for w in margins} == {"basin_wall_north", "basin_wall_east"}
    for w, c in zip(margins, violated, strict=True):
        assert w["margin_m"] == 1.0
        assert w["min_m"] == pytest.approx(c.min_m, abs=1e-9)
        assert w["shortfall_m"] == pytest.approx(1.0 - c.min_m, abs=1e-9)
        assert w["t_s"] == pytest.approx(c.first_below_s, abs=1e-9)
        assert w["position_m"] == c.hull_point


def test_saturation_time_per_thruster_and_all_four(corner):
    [w] = [w for w in run_warnings(corner) if w["kind"] == "saturation"]
    mask = saturation_mask(corner)[:-1]  # the last sample holds for no time
    np.testing.assert_allclose(w["saturated_s"], mask.sum(axis=0) * 0.1, atol=1e-9)
    np.testing.assert_allclose(w["saturated_frac"], mask.sum(axis=0) * 0.1 / 25.0, atol=1e-9)
    assert w["all_four_s"] == pytest.approx(mask.all(axis=1).sum() * 0.1, abs=1e-9)
    assert w["all_four_s"] > 0 and w["run_s"] == 25.0


def _short_run(path, **changes):
    return run_scenario(scenario_with(path, **changes))


def test_propellers_held_at_n_max_are_saturated_the_whole_run():
    result = _short_run(
        SCENARIOS / "open_loop_cruise.toml",
        open_loop={"steps": [{"t_s": 0.0, "n_rps": [5.2, 5.2, 5.2, 5.2]}]},
        run={"duration_s": 5.0},
    )
    [w] = run_warnings(result)
    assert w["kind"] == "saturation"
    np.testing.assert_allclose(w["saturated_s"], [5.0] * 4, atol=1e-9)
    np.testing.assert_allclose(w["saturated_frac"], [1.0] * 4, atol=1e-9)
    assert w["all_four_s"] == pytest.approx(5.0) and w["all_four_longest_s"] == pytest.approx(5.0)
    assert "all four together 5.0 s (100%)" in w["message"]


def _with_thrusters(result, extra):
    """`result` with more thrusters (their columns n5.. after n4, their places in the
    geometry beside the four's): what a run of a vehicle of that many logs."""
    at = result.columns.index("n4") + 1
    K = result.thrusters + extra.shape[1]
    g = result.geometry
    more = np.repeat(g.thruster_positions[:1], extra.shape[1], axis=0)
    geometry = dataclasses.replace(
        g,
        thruster_positions=np.vstack([g.thruster_positions, more]),
        thruster_axes=np.vstack([g.thruster_axes, np.repeat(g.thruster_axes[:1], len(more), 0)]),
    )
    return dataclasses.replace(
        result,
        geometry=geometry,
        columns=(*result.columns[:at], *(f"n{k}" for k in range(5, K + 1)), *result.columns[at:]),
        table=np.column_stack([result.table[:, :at], extra, result.table[:, at:]]),
    )


def test_saturation_is_over_the_vehicles_thrusters_however_many():
    """Six thrusters: each one's time at a limit, and all six together (`all_six_s`): none
    while n6 turns freely, the whole run once it sits at n_min."""
    four = _short_run(
        SCENARIOS / "open_loop_cruise.toml",
        open_loop={"steps": [{"t_s": 0.0, "n_rps": [5.2, 5.2, 5.2, 5.2]}]},
        run={"duration_s": 5.0},
    )
    rows = four.table.shape[0]
    free = _with_thrusters(four, np.column_stack([np.full(rows, 5.2), np.full(rows, 2.0)]))
    assert free.thrusters == 6 and saturation_mask(free).shape == (rows, 6)
    [w] = run_warnings(free)
    np.testing.assert_allclose(w["saturated_s"], [5.0] * 5 + [0.0], atol=1e-9)
    assert w["all_six_s"] == 0.0 and "all_four_s" not in w
    assert "n6 0.0 s (0%); all six together 0.0 s (0%)" in w["message"]
    held = _with_thrusters(four, np.column_stack([np.full(rows, 5.2), np.full(rows, -2.6)]))
    [w] = run_warnings(held)
    assert w["all_six_s"] == pytest.approx(5.0) and w["all_six_longest_s"] == pytest.approx(5.0)
    assert "all six together 5.0 s (100%)" in w["message"]


def test_waypoints_not_reached_and_a_margin_broken_without_contact():
    """20 s of the 55 s waypoint run: waypoint 0 is reached (at 14.4 s), 1 and 2 are not; a
    1.6 m floor margin is broken from the start (the hull is 1.5 m off the floor) without any
    contact."""
    result = _short_run(
        SCENARIOS / "tank_waypoints.toml", run={"duration_s": 20.0}, checks={"floor_m": 1.6}
    )
    warnings = run_warnings(result)
    assert "contact" not in {w["kind"] for w in warnings}
    missed = [w for w in warnings if w["kind"] == "waypoint"]
    assert [w["index"] for w in missed] == [1, 2]
    x, y, t = result.column("x"), result.column("y"), result.column("t")
    for w, (wx, wy) in zip(missed, [(16.0, 28.0), (18.0, 40.0)], strict=True):
        dist = np.hypot(x - wx, y - wy)
        assert w["closest_m"] == pytest.approx(dist.min(), abs=1e-9)
        assert w["closest_t_s"] == pytest.approx(t[np.argmin(dist)], abs=1e-9)
        assert w["position_m"][:2] == [wx, wy]
        assert w["acceptance_radius_m"] == 2.0
    [floor] = [w for w in warnings if w["kind"] == "margin"]
    assert floor["geom"] == "basin_floor" and floor["margin_m"] == 1.6
    assert floor["t_s"] == 0.0
    assert floor["shortfall_m"] == pytest.approx(1.6 - floor["min_m"], abs=1e-9)


def test_auvsim_run_prints_the_warnings_and_exits_0(tmp_path, capsys):
    out = tmp_path / "run"
    assert main(["run", str(CORNER), "--out", str(out), "--no-rrd"]) == 0
    lines = capsys.readouterr().out.strip().splitlines()
    summary = json.loads((out / "summary.json").read_text())
    warnings = summary["warnings"]
    assert [w["kind"] for w in warnings] == ["contact"] * 5 + ["margin"] * 2 + ["saturation"]
    printed = [line.strip() for line in lines if line.strip().startswith("warning: ")]
    assert printed == [f"warning: {w['message']}" for w in warnings]
    assert lines[-1] == "completed with 8 warnings"
    # summary.json holds what run_warnings gives, as JSON.
    result = run_scenario(load_scenario(CORNER))
    assert warnings == json.loads(json.dumps(run_warnings(result)))


def test_a_clean_run_completes_with_0_warnings(tmp_path, capsys):
    assert (
        main(
            [
                "run",
                str(SCENARIOS / "open_loop_cruise.toml"),
                "--out",
                str(tmp_path / "r"),
                "--no-rrd",
            ]
        )
        == 0
    )
    assert capsys.readouterr().out.strip().splitlines()[-1] == "completed with 0 warnings"
    assert json.loads((tmp_path / "r" / "summary.json").read_text())["warnings"] == []


def test_a_diverged_run_says_so_and_stops_early(tmp_path, capsys):
    # As in tests/cli/test_run.py: without the low-speed guard, eq. (10)'s 1/u explodes at once.
    text = (
        (SCENARIOS / "open_loop_cruise.toml")
        .read_text()
        .replace("[initial]\n", "[vehicle.overrides.thrust]\nu_low = 1e-9\n\n[initial]\n")
        .replace("n_rps = [2.6, 2.6, 2.6, 2.6]", "n_rps = [5.2, 5.2, 5.2, 5.2]")
    )
    path = tmp_path / "diverging.toml"
    path.write_text(text)
    out = tmp_path / "run"
    assert main(["run", str(path), "--out", str(out), "--no-rrd"]) == 3
    lines = capsys.readouterr().out.strip().splitlines()
    warnings = json.loads((out / "summary.json").read_text())["warnings"]
    assert warnings[-1]["kind"] == "diverged"
    assert warnings[-1]["message"].startswith("diverged: the run stopped after t = ")
    assert lines[-1] == f"stopped early with {len(warnings)} warning" + (
        "" if len(warnings) == 1 else "s"
    )


def test_an_episode_goes_on_while_any_geom_is_touched_and_ends_after_a_clear_gap():
    """Contacts by hand: the east wall touched from 1 s to 5 s while the north wall is
    touched, left for 2 s and touched again (one episode: the hull never cleared the
    basin), the floor 0.5 s after (still that episode); then clear for 1.5 s (a new
    episode), and clear for exactly CONTACT_EPISODE_GAP_S (not more: the same one)."""
    assert CONTACT_EPISODE_GAP_S == 1.0

    def hit(t, geom):
        return Contact(t_s=t, what="hit", geom=geom, position=(t, 0.0, 0.0), approach_speed_mps=t)

    def leave(t, geom):
        return ContactEnd(t_s=t, what="leave", geom=geom, max_penetration_m=0.001 * t)

    east, north, floor = "basin_wall_east", "basin_wall_north", "basin_floor"
    events = [
        hit(1.0, east),
        hit(1.5, north),
        leave(2.0, north),
        hit(4.0, north),  # 2 s after the north wall was left, the east one still touched
        leave(4.5, north),
        leave(5.0, east),
        hit(5.5, floor),
        leave(6.0, floor),
        hit(7.5, east),  # 1.5 s clear of everything: a new episode
        leave(7.75, east),
        hit(8.75, east),  # 1 s clear: not more than the gap
        leave(9.0, east),
    ]
    result = SimpleNamespace(events=events, column=lambda name: np.array([0.0, 10.0]))
    episodes = contact_episodes(result)
    assert [(w["t_s"], w["count"], w["end_s"]) for w in episodes] == [(1.0, 4, 6.0), (7.5, 2, 9.0)]
    assert episodes[0]["geoms"] == [east, north, floor]
    assert episodes[0]["max_approach_speed_mps"] == 5.5
    assert episodes[1]["geoms"] == [east] and episodes[1]["in_contact_at_end"] is False


def test_a_rudder_commanded_beyond_its_limit_is_a_fin_at_its_limit(tmp_path):
    """The REMUS 100's rudder told 20 deg from 1 s (tests/outputs/remus_runs.py): its servo
    (0.1 s) reaches the 15 deg limit 0.1 ln 3 s after the step, 20 - 15 e^(-t/0.1) = 15, so
    the samples from 1.2 s to the end sit there, 2.8 s of the 4 s run; the stern planes and the
    propeller (20 of 25.42 rev/s) never do."""
    result = remus_run(tmp_path)
    vehicle = result.vehicle
    rudder = vehicle.fins[0]
    reached = RUDDER_STEP_S + rudder.time_constant_s * math.log(3.0)
    assert reached == pytest.approx(1.1099, abs=1e-4)
    first = math.ceil(reached / CONTROL_DT_S) * CONTROL_DT_S  # the first sample after
    held_s = DURATION_S - first  # the last sample holds for no time
    assert held_s == pytest.approx(2.8)
    [w] = run_warnings(result)
    assert w["kind"] == "saturation"
    assert w["message"].startswith(
        "saturation: fins/propeller at their limits over the 4 s run: "
        "delta_rudder at ±15 deg (±0.2618 rad) 2.8 s (70%), "
        "delta_stern_planes at ±15 deg (±0.2618 rad) 0.0 s (0%), "
        "n_propeller at ±25.42 rev/s 0.0 s (0%); "
    )
    assert w["t_s"] == pytest.approx(first)
    np.testing.assert_allclose(w["saturated_s"], [held_s, 0.0, 0.0], atol=1e-9)
    np.testing.assert_allclose(w["saturated_frac"], [held_s / DURATION_S, 0.0, 0.0], atol=1e-9)
    assert w["saturated_frac"][0] == pytest.approx(0.7)
    assert [a["column"] for a in w["actuators"]] == [
        "delta_rudder",
        "delta_stern_planes",
        "n_propeller",
    ]
    assert [a["unit"] for a in w["actuators"]] == ["rad", "rad", "rev/s"]
    assert w["actuators"][0]["max"] == rudder.limit_rad == pytest.approx(math.radians(15.0))
    assert w["actuators"][2]["max"] == pytest.approx(1525.0 / 60.0)
    assert w["actuators"][0]["saturated_frac"] == pytest.approx(0.7)
    # A fin is saturated where its logged angle is at its angle limit.
    mask = saturation_mask(result)
    t = result.column("t")
    np.testing.assert_array_equal(mask[:, 0], t >= first - 1e-9)
    assert not mask[:, 1:].any()


def test_a_named_actuators_limits_in_words():
    assert actuator_range_text(-0.2617993877991494, 0.2617993877991494, "rad") == (
        "±15 deg (±0.2618 rad)"
    )
    assert actuator_range_text(-0.1, 0.2, "rad") == "-5.73 .. 11.46 deg (-0.1 .. 0.2 rad)"
    assert actuator_range_text(-25.416666666666668, 25.416666666666668, "rev/s") == ("±25.42 rev/s")
    assert actuator_range_text(0.0, 30.0, "rev/s") == "0 .. 30 rev/s"
    assert actuator_value_text(math.radians(-15.0), "rad") == "-15 deg (-0.2618 rad)"
    assert actuator_value_text(51.4, "N") == "51.4 N"


def test_a_hand_edited_vehicle_warns_in_its_runs(tmp_path):
    """Issue 28: a vehicle whose volume misses m / rho by more than the tolerance warns in
    every run of it (kind vehicle_*), naming the file and the key; a shipped one does not."""
    folder = heavy_with_wrong_volume(tmp_path)
    raw = {
        "schema": "auvsim.scenario/1",
        "name": "edited",
        "vehicle": {"model": str(folder)},
        "initial": {"x_m": 5.0, "y_m": 5.0, "z_m": 1.0},
        "open_loop": {"steps": [{"t_s": 0.0, "n_rps": [0.0] * 8}]},
        "run": {"duration_s": 0.2, "physics": "python"},
    }
    result = run_scenario(parse_scenario(raw, tmp_path / "edited.toml"))
    found = [w for w in run_warnings(result) if w["kind"].startswith("vehicle_")]
    assert len(found) == 1 and found[0]["key"] == "rigid_body.volume"
    assert "vehicle.toml" in found[0]["message"]
    shipped = run_scenario(parse_scenario({**raw, "vehicle": {"model": "bluerov2_heavy"}},
                                          tmp_path / "shipped.toml"))  # fmt: skip
    assert vehicle_sanity(shipped) == []
