"""N vehicles' episodes on one loop (sim/envs/episodes.py): the scenarios they accept, the
propeller commands of an action, a step that starts some vehicles again while the others go
on, the events of each step at their times in the run, and the reward's speed through the
water in a current."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from sim.envs.episodes import (
    CAUSES,
    OBSERVATION_NAMES,
    OBSERVATION_UNITS,
    Episodes,
    check_seed,
    scenario_of,
)
from sim.errors import InputError
from sim.run.runner import run_scenario
from sim.run.scenario import load_scenario, with_overrides
from tests.conftest import (
    SCENARIOS,
    TEST_SCENARIOS,
    VARYING_CURRENT,
    scenario_with,
    short_tank_test,
)

TANK_TEST = SCENARIOS / "tank_test.toml"


def _short(path, duration_s, **more):
    return with_overrides(load_scenario(path), {"run": {"duration_s": duration_s}, **more})


def test_the_observation_names_have_units():
    assert set(OBSERVATION_UNITS) == set(OBSERVATION_NAMES)
    assert OBSERVATION_UNITS["u_r"] == "m/s" and OBSERVATION_UNITS["z_cmd"] == "m"
    assert CAUSES == ("diverged", "contact", "margin")


def test_a_scenario_is_a_path_or_a_scenario_with_overrides():
    a = scenario_of(str(TANK_TEST))
    b = scenario_of(Path(TANK_TEST), {"run": {"duration_s": 5.0}})
    assert a.name == b.name == "tank_test" and b.run.duration_s == 5.0
    assert scenario_of(b) is b
    with pytest.raises(InputError) as info:
        scenario_of(3)
    assert info.value.key == "scenario" and "got int" in str(info.value)
    with pytest.raises(InputError) as info:
        scenario_of(b, [("run", {})])
    assert info.value.key == "overrides"
    with pytest.raises(InputError) as info:
        scenario_of(SCENARIOS / "open_loop_cruise.toml")
    assert info.value.key == "open_loop" and "[controller]" in str(info.value)


def test_run_seeds_are_ints_in_range():
    assert check_seed(np.int64(3)) == 3
    for bad in (-1, 2**63, 1.0, True, "1"):
        with pytest.raises(InputError) as info:
            check_seed(bad)
        assert info.value.key == "seed"


def test_actions_are_clipped_or_mapped_and_must_be_finite():
    ep = Episodes([short_tank_test(2.0)])
    n = ep.propeller_commands(np.array([[-9.0, 0.5, 9.0, 5.2]]))
    np.testing.assert_array_equal(n, [[-2.6, 0.5, 5.2, 5.2]])
    unit = Episodes([short_tank_test(2.0)], normalized=True)
    n = unit.propeller_commands(np.array([[-1.0, 0.0, 1.0, 3.0]]))
    np.testing.assert_allclose(n, [[-2.6, 1.3, 5.2, 5.2]], rtol=0, atol=1e-15)
    with pytest.raises(ValueError, match="finite"):
        ep.propeller_commands(np.array([[np.inf, 0.0, 0.0, 0.0]]))


def test_a_batch_that_cannot_share_a_loop_is_an_input_error():
    with pytest.raises(InputError) as info:
        Episodes([short_tank_test(2.0), short_tank_test(3.0)])
    assert info.value.key == "scenario" and "must share" in str(info.value)


def test_a_step_starts_some_vehicles_again_and_moves_the_others():
    sc = _short(TANK_TEST, 3.0)
    ep = Episodes([sc, sc])
    ep.restart(np.arange(2), np.array([0, 0]))
    start = ep.state.copy()
    action = np.full((2, 4), 3.0)
    for _ in range(5):
        ep.step(action)
    moved = ep.state.copy()
    out = ep.step(action, np.array([True, False]), np.array([7]))
    assert ep.steps.tolist() == [0, 6] and ep.seeds.tolist() == [7, 0]
    np.testing.assert_array_equal(ep.state[0], start[0])  # back at its start, not moved
    assert ep.state[1, 0] == pytest.approx(0.6) and ep.state[1, 1] > moved[1, 1]
    assert out.truncated.tolist() == [False, False]
    # The vehicle started again runs as a fresh one: its next 5 states are the first 5.
    fresh = Episodes([sc])
    fresh.restart(np.arange(1), np.array([0]))
    for _ in range(5):
        ep.step(action)
        fresh.step(action[:1])
        np.testing.assert_array_equal(ep.state[0], fresh.state[0])


def test_a_vehicle_started_alone_in_a_varying_current_gets_its_water_again():
    """Two vehicles in Gauss-Markov currents of their own seeds; vehicle 0 started again at
    step 6: its next 20 states are a fresh vehicle's, its current's process started again
    (to rounding: its run is on the loop's later clock), while vehicle 1's water and states
    go on exactly as if nothing had happened."""
    other = {**VARYING_CURRENT, "variation": {**VARYING_CURRENT["variation"], "seed": 4}}
    a = _short(TANK_TEST, 3.0, current=VARYING_CURRENT)
    b = _short(TANK_TEST, 3.0, current=other)
    ep, alone, fresh = Episodes([a, b]), Episodes([a, b]), Episodes([a])
    ep.restart(np.arange(2), np.array([0, 0]))
    alone.restart(np.arange(2), np.array([0, 0]))
    fresh.restart(np.arange(1), np.array([0]))
    action = np.full((2, 4), 3.0)
    for _ in range(5):
        ep.step(action)
        alone.step(action)
    ep.step(action, np.array([True, False]), np.array([0]))
    alone.step(action)
    worst = 0.0
    for _ in range(20):
        ep.step(action)
        alone.step(action)
        fresh.step(action[:1])
        worst = max(worst, float(np.abs(ep.state[0] - fresh.state[0]).max()))
        np.testing.assert_array_equal(ep.state[1], alone.state[1])
    print(f"measured: a vehicle started alone in a varying current, {worst:.2g} off a fresh one")
    assert worst < 1e-12


def test_a_vehicle_started_again_leaves_the_others_clock_as_it_was():
    """The wall strike twice side by side, vehicle 0 started again at step 6 (it sits that
    sample out): vehicle 1's contact is still dated at its run's 15.75 s, not a sample
    early (the batch's one clock, which the steps' times are read from, stays vehicle 1's)."""
    sc = scenario_with(TEST_SCENARIOS / "wall_strike.toml", checks={"wall_m": 0.0, "floor_m": 0.0})
    [contact] = [e for e in run_scenario(sc).events if e.kind == "contact"]
    ep = Episodes([sc, sc])
    ep.restart(np.arange(2), np.array([0, 0]))
    control = ep.loop.control.controller
    seen = []
    for k in range(170):
        n = control(ep.loop.meas, ep.loop.cmd)
        out = ep.step(n, np.array([True, False]), np.array([0])) if k == 5 else ep.step(n)
        seen += [] if out.events is None else [e for e in out.events[1] if e.kind == "contact"]
    assert contact.t_s == pytest.approx(15.75) and [e.t_s for e in seen] == [contact.t_s]


def _episode_events(path, duration_s):
    """Each event of an episode under the scenario's controller, with the times of the
    step that reported it."""
    sc = _short(path, duration_s)
    ep = Episodes([sc])
    ep.restart(np.arange(1), np.array([sc.run.seed]))
    control = ep.loop.control.controller
    seen = []
    for _ in range(sc.run.samples):
        before = ep.state[0, 0]
        out = ep.step(control(ep.loop.meas, ep.loop.cmd))
        for e in [] if out.events is None else out.events[0]:
            seen.append((before, ep.state[0, 0], e))
    return sc, seen


@pytest.mark.parametrize(
    ("name", "duration_s", "kinds"),
    [
        ("tank_waypoints", 40.0, {"waypoint_reached"}),
        ("tank_fault", 18.0, {"fault", "fault_detected", "reconfigured"}),
    ],
)
def test_each_event_comes_with_its_step_at_its_time_in_the_run(name, duration_s, kinds):
    sc, seen = _episode_events(SCENARIOS / f"{name}.toml", duration_s)
    reference = run_scenario(sc).events
    assert {e.kind for _, _, e in seen} == kinds
    assert sorted(e.as_json().items().__repr__() for _, _, e in seen) == sorted(
        e.as_json().items().__repr__() for e in reference
    )
    for before, after, e in seen:
        assert before - 1e-9 <= e.t_s <= after + 1e-9, (e, before, after)


def test_the_speed_error_in_a_current_is_through_the_water():
    """The cross current turned to follow the hull (0.3 m/s east, the vehicle heading east):
    with ideal instruments the water-track reading is the surge through the water, and the
    reward of speed alone minus its squared error."""
    sc = _short(SCENARIOS / "cross_current.toml", 3.0, current={"direction_deg": 90.0})
    weights = {"alive": 0.0, "depth": 0.0, "heading": 0.0, "effort": 0.0}
    ep = Episodes([sc], reward=weights)
    ep.restart(np.arange(1), np.array([0]))
    control = ep.loop.control.controller
    u_r, u_cmd, u = (OBSERVATION_NAMES.index(n) for n in ("u_r", "u_cmd", "u"))
    for _ in range(30):
        out = ep.step(control(ep.loop.meas, ep.loop.cmd))
        expected = -((ep.obs[0, u_r] - ep.obs[0, u_cmd]) ** 2)
        assert out.reward[0] == pytest.approx(expected, abs=1e-9)
    # Over the ground the surge is the current's 0.3 m/s faster.
    assert ep.obs[0, u] - ep.obs[0, u_r] == pytest.approx(0.3, abs=0.01)
