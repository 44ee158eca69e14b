"""The environment for a vehicle with fins and a propeller (the REMUS 100): its actions are the
rudder's and stern planes' angles (rad) and the propeller's speed (rev/s), in the vehicle's
order and ranges, raw or normalised; the run it drives is the loop's."""

from __future__ import annotations

import numpy as np
import pytest
from gymnasium.utils.env_checker import check_env

from sim.dynamics.fossen_data import load_fossen_vehicle
from sim.envs.scenario_env import ScenarioEnv
from sim.paths import REPO_ROOT

SCENARIO = REPO_ROOT / "scenarios" / "remus100_autopilot.toml"


@pytest.fixture(scope="module")
def limits() -> np.ndarray:
    return load_fossen_vehicle(REPO_ROOT / "models" / "remus100").actuator_limits


def test_actions_are_the_fins_and_the_propeller_in_their_ranges(limits):
    env = ScenarioEnv(SCENARIO)
    assert env.action_space.shape == (3,)
    # float32 spaces: each limit to float32's rounding (the env maps that bound onto it).
    assert env.action_space.dtype == np.float32
    np.testing.assert_array_equal(env.action_space.low, limits[:, 0].astype(np.float32))
    np.testing.assert_array_equal(env.action_space.high, limits[:, 1].astype(np.float32))
    assert limits[0, 1] == pytest.approx(np.radians(15.0))
    assert limits[2, 1] == pytest.approx(1525.0 / 60.0)
    check_env(env, skip_render_check=True)


def test_a_rudder_held_to_port_turns_the_vehicle_to_starboard(limits):
    """A positive rudder angle gives a negative sway force at the stern (PVS's sign): the
    stern goes to port, the nose to starboard, the heading grows."""
    env = ScenarioEnv(SCENARIO, normalized_actions=True)
    env.reset(seed=0)
    action = np.array([1.0, 0.0, 1.0])  # full rudder, stern planes centred, full speed
    for _ in range(1000):  # 20 s
        _, _, terminated, truncated, _ = env.step(action)
        if terminated or truncated:
            break
    state = env.loop.state()[0]
    psi, r, u = state[5], state[11], state[6]
    assert u > 1.0  # the propeller drives it ahead
    assert r > 0.0 and psi > np.radians(10.0)
