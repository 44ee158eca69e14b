"""`auvsim/Scenario-v0` (sim/envs/scenario_env.py): registered on `import sim.envs`, exact
spaces, Gymnasium's own checker, seeds that give the same bytes, an episode truncated at the
scenario's duration and terminated at the wall at the right step, the reward of each step
against an independent computation, bad input as `InputError`s naming the key, and the
episode as a run and as a Rerun recording."""

from __future__ import annotations

import math
import warnings

import gymnasium
import numpy as np
import pytest
from gymnasium.error import ResetNeeded
from gymnasium.utils.env_checker import check_env

import sim.envs
from controllers.protocol import COMMANDED, MEASURED
from sim.envs import ENV_ID, OBSERVATION_NAMES, STATE_NAMES, ScenarioEnv, scenario_policy
from sim.errors import InputError
from sim.events import Contact
from sim.outputs.recording import read_recording
from sim.run.result import base_columns
from sim.run.runner import run_scenario
from sim.run.scenario import load_scenario, with_overrides
from sim.run.setup import load_vehicle_for
from tests.conftest import (
    SCENARIOS,
    TEST_SCENARIOS,
    VARYING_CURRENT,
    scenario_with,
    short_tank_test,
)

NOISY = SCENARIOS / "tank_test_noisy.toml"
WAYPOINTS = SCENARIOS / "tank_waypoints.toml"
WALL_STRIKE = TEST_SCENARIOS / "wall_strike.toml"


def _short(path=NOISY, duration_s: float = 5.0, **more):
    return with_overrides(load_scenario(path), {"run": {"duration_s": duration_s}, **more})


def _episode(env, actions=None, seed=None):
    """Observations, rewards and infos of one episode (the scenario's own controller, or the
    actions given, one a step, until they run out)."""
    obs, info = env.reset(seed=seed)
    policy = scenario_policy(env)
    seen, rewards, infos = [obs], [], [info]
    for k in range(10**6):
        a = policy(obs, info) if actions is None else actions[k]
        obs, r, terminated, truncated, info = env.step(a)
        seen.append(obs)
        rewards.append(r)
        infos.append(info)
        if terminated or truncated or (actions is not None and k + 1 == len(actions)):
            return np.array(seen), np.array(rewards), infos, terminated, truncated
    raise AssertionError("no end")


def test_import_registers_the_env_and_its_spaces_are_exact():
    assert sim.envs.ENV_ID == ENV_ID == "auvsim/Scenario-v0" and ENV_ID in gymnasium.registry
    sc = short_tank_test(3.0)
    env = gymnasium.make(ENV_ID, scenario=sc)
    inner = env.unwrapped
    assert isinstance(inner, ScenarioEnv)
    assert inner.observation_names == OBSERVATION_NAMES == (*MEASURED, *COMMANDED)
    assert len(OBSERVATION_NAMES) == 22 and OBSERVATION_NAMES[:4] == ("t", "x", "y", "z")
    assert OBSERVATION_NAMES[-3:] == ("u_cmd", "z_cmd", "psi_cmd")
    assert (
        inner.state_names
        == STATE_NAMES
        == ("t", "x", "y", "z", "phi", "theta", "psi", "u", "v", "w", "p", "q", "r")
    )
    space = env.observation_space
    # float32, as learning libraries expect (stable-baselines3 warns on float64).
    assert space.shape == (22,) and space.dtype == np.float32
    bounded = {"t": (0.0, np.inf), "u_cmd": (0.0, np.inf), "psi_cmd": (-np.pi, np.pi)}
    for j, name in enumerate(OBSERVATION_NAMES):
        low, high = bounded.get(name, (-np.inf, np.inf))
        assert (space.low[j], space.high[j]) == (np.float32(low), np.float32(high)), name
    thrust = load_vehicle_for(sc).params.thrust
    assert (thrust.n_min, thrust.n_max) == (-2.6, 5.2)
    assert env.action_space == gymnasium.spaces.Box(-2.6, 5.2, shape=(4,), dtype=np.float32)
    unit = gymnasium.make(ENV_ID, scenario=sc, normalized_actions=True)
    assert unit.action_space == gymnasium.spaces.Box(-1.0, 1.0, shape=(4,), dtype=np.float32)
    assert inner.metadata["render_fps"] == 10 and inner.metadata["render_modes"] == ["rgb_array"]
    # The float32 bounds (5.1999998, -2.5999999) are the limits themselves, bit for bit.
    env.reset(seed=0)
    for bound, limit in ((env.action_space.high, 5.2), (env.action_space.low, -2.6)):
        assert float(bound[0]) != limit
        env.step(bound)
        assert inner.episodes.n_held.tolist() == [[limit] * 4]
    assert inner.observation_units["az"] == "m/s^2" and inner.observation_units["psi"] == "rad"


def test_gymnasiums_checker_passes():
    env = gymnasium.make(ENV_ID, scenario=_short(duration_s=3.0))
    with warnings.catch_warnings():
        # An unbounded observation and a [n_min, n_max] action are what they are.
        warnings.filterwarnings("ignore", message=".*infinity.*")
        warnings.filterwarnings("ignore", message=".*symmetric and normalized space.*")
        check_env(env.unwrapped, skip_render_check=True)
    unit = gymnasium.make(ENV_ID, scenario=_short(duration_s=3.0), normalized_actions=True)
    with warnings.catch_warnings():
        warnings.filterwarnings("ignore", message=".*infinity.*")
        check_env(unit.unwrapped, skip_render_check=True)


@pytest.mark.parametrize("physics", ["plugin", "python"])
def test_gymnasiums_checker_passes_in_a_varying_current(physics):
    """check_env's determinism check: two episodes from reset(seed=123), one step each, the
    second after the first. With [current.variation] the water's process and the clock its
    interpolation within a sample reads start again with the episode: the same bytes."""
    sc = _short(
        duration_s=3.0, current=VARYING_CURRENT, run={"duration_s": 3.0, "physics": physics}
    )
    env = gymnasium.make(ENV_ID, scenario=sc)
    with warnings.catch_warnings():
        warnings.filterwarnings("ignore", message=".*infinity.*")
        warnings.filterwarnings("ignore", message=".*symmetric and normalized space.*")
        warnings.filterwarnings("error", message=".*not equal although similar.*")
        check_env(env.unwrapped, skip_render_check=True)


def test_the_observation_is_the_instruments_and_the_commands_and_info_the_truth():
    env = ScenarioEnv(_short(duration_s=2.0))
    loop = env.loop
    obs, info = env.reset(seed=3)
    for k in range(5):
        # float32 observations of the float64 readings and commands, rounded once.
        assert obs.dtype == np.float32
        np.testing.assert_array_equal(
            obs[: len(MEASURED)], loop.meas.values[:, 0].astype(np.float32)
        )
        np.testing.assert_array_equal(
            obs[len(MEASURED) :], loop.cmd.values[:, 0].astype(np.float32)
        )
        assert list(info["state"]) == list(STATE_NAMES)
        assert info["state"]["t"] == k * 0.1 and obs[0] == np.float32(k * 0.1)
        np.testing.assert_array_equal(list(info["state"].values())[1:], loop.state()[0])
        # Noisy instruments: the depth reading is not the true depth.
        assert obs[OBSERVATION_NAMES.index("z")] != info["state"]["z"]
        obs, _, _, _, info = env.step(np.full(4, 2.6))


def test_the_same_seed_gives_the_same_bytes_and_another_seed_other_readings():
    rng = np.random.default_rng(0)
    actions = rng.uniform(-2.6, 5.2, size=(25, 4))
    runs = []
    for _ in range(2):
        env = gymnasium.make(ENV_ID, scenario=_short(duration_s=2.0))
        first = _episode(env, actions, seed=11)
        again = _episode(env, actions)  # unseeded: its seed drawn from the env's generator
        runs.append((first, again, env.unwrapped.seed_of_episode))
    (a1, a2, seed_a), (b1, b2, seed_b) = runs
    for x, y in ((a1, b1), (a2, b2)):
        assert x[0].tobytes() == y[0].tobytes() and x[1].tobytes() == y[1].tobytes()
    assert seed_a == seed_b != 11
    other = _episode(gymnasium.make(ENV_ID, scenario=_short(duration_s=2.0)), actions, seed=12)
    assert other[0].tobytes() != a1[0].tobytes()
    # The true state does not depend on the noise until the readings are acted on: at reset.
    assert other[2][0]["state"] == a1[2][0]["state"]


def test_a_waypoint_episode_after_a_reset_is_a_fresh_envs_first():
    """tank_waypoints.toml's guidance, restarted by the env: an episode cut short after
    waypoint 0, then one from reset with the actions of a fresh env's first episode (its
    own controller's): the same commands at every step, the same waypoint events at the
    same times in the run, and the same guidance report."""
    sc = _short(WAYPOINTS, duration_s=40.0)
    fresh = ScenarioEnv(sc)
    obs, info = fresh.reset()
    policy = scenario_policy(fresh)
    actions, seen, events = [], [obs], []
    while True:
        actions.append(policy(obs, info))
        obs, _, terminated, truncated, info = fresh.step(actions[-1])
        seen.append(obs)
        events += info["events"]
        if terminated or truncated:
            break
    assert truncated and [e.index for e in events] == [0, 1]
    commanded = slice(len(MEASURED), len(OBSERVATION_NAMES))
    env = ScenarioEnv(sc)
    _, _, infos, _, _ = _episode(env, actions[:150])
    assert [e.index for i in infos for e in i["events"]] == [0]  # left on its way to 1
    again, _, infos, _, _ = _episode(env, actions)
    np.testing.assert_array_equal(again[:, commanded], np.array(seen)[:, commanded])
    assert [e.as_json() for i in infos for e in i["events"]] == [e.as_json() for e in events]
    assert env.episode_result().guidance == fresh.episode_result().guidance
    assert np.ptp(again[:, OBSERVATION_NAMES.index("psi_cmd")]) > 0.5  # it steered


def test_stepping_before_reset_says_reset():
    env = ScenarioEnv(short_tank_test(2.0))
    with pytest.raises(ResetNeeded, match=r"reset\(\)"):
        env.step(np.zeros(4))
    env.reset()
    env.step(np.zeros(4))


@pytest.mark.parametrize(
    "action",
    [
        np.array([True, False, True, True]),
        np.full(4, 1.0 + 0.5j),
        np.array(["1.0", "1.0", "1.0", "1.0"]),
        [1.0, 1.0, None, 1.0],
        "1111",
    ],
    ids=["bool", "complex", "str", "object", "a-string"],
)
def test_an_action_is_real_numbers(action):
    env = ScenarioEnv(short_tank_test(2.0))
    env.reset()
    with pytest.raises(TypeError, match="real numbers") as info:
        env.step(action)
    assert "\n" not in str(info.value)
    _, _, _, _, info = env.step(np.array([2, 2, 3, 3]))  # integers are numbers
    assert info["state"]["t"] == pytest.approx(0.1)


def test_the_episode_is_truncated_at_the_duration():
    env = gymnasium.make(ENV_ID, scenario=_short(SCENARIOS / "tank_test.toml", duration_s=2.0))
    obs, rewards, infos, terminated, truncated = _episode(env, [np.full(4, 2.6)] * 40)
    assert truncated and not terminated
    assert len(rewards) == 20  # 2 s of 0.1 s samples
    assert obs[-1][0] == infos[-1]["state"]["t"] == pytest.approx(2.0, abs=1e-12)
    assert all("termination" not in i for i in infos)


def test_the_wall_strike_ends_at_the_step_that_breaks_the_margin_when_told_to():
    """The wall strike with its 1 m wall margin and `terminate_on_margin=True` (the
    behaviour before issue 28): terminated at the sample whose physics first brings the hull
    within 1 m of the east wall (`auvsim check`'s date)."""
    sc = scenario_with(WALL_STRIKE)
    east = run_scenario(sc).clearance.clearance("basin_wall_east")
    assert east.first_below_s == pytest.approx(14.75, abs=0.011)
    env = gymnasium.make(ENV_ID, scenario=sc, terminate_on_margin=True)
    _, rewards, infos, terminated, truncated = _episode(env)
    steps = len(rewards)
    assert terminated and not truncated and infos[-1]["termination"] == "margin"
    assert (steps - 1) * 0.1 < east.first_below_s <= steps * 0.1 + 1e-9
    assert rewards[-1] < -9.0  # the margin's 10


def test_by_default_the_wall_strikes_margin_is_a_penalty_until_the_contact():
    """The same run by default: the margin does not end the episode; every sample whose
    hull is within 1 m of the east wall costs the margin's 10 (the sample of 14.8 s on),
    and the episode ends at the contact (15.75 s: 158 steps), not at the margin."""
    sc = scenario_with(WALL_STRIKE)
    env = gymnasium.make(ENV_ID, scenario=sc)
    _, rewards, infos, terminated, truncated = _episode(env)
    assert terminated and not truncated and infos[-1]["termination"] == "contact"
    assert len(rewards) == 158
    free = gymnasium.make(ENV_ID, scenario=sc, reward={"margin": 0.0})
    _, unpenalised, _, _, _ = _episode(free)
    assert len(unpenalised) == 158
    penalty = np.array(unpenalised) - np.array(rewards)
    inside = np.flatnonzero(penalty > 0.0)
    # From the first sample past 14.75 s to the last before the contact's: 10 each.
    assert inside[0] == 147 and (inside[0] + 1) * 0.1 == pytest.approx(14.8)
    np.testing.assert_allclose(penalty[inside[0] : -1], 10.0, rtol=0, atol=1e-9)
    np.testing.assert_array_equal(penalty[: inside[0]], 0.0)


def test_the_wall_strike_without_margins_ends_at_the_contact_with_its_event():
    sc = scenario_with(WALL_STRIKE, checks={"wall_m": 0.0, "floor_m": 0.0})
    [contact] = [e for e in run_scenario(sc).events if e.kind == "contact"]
    assert contact.t_s == pytest.approx(15.75, abs=0.011)
    env = gymnasium.make(ENV_ID, scenario=sc, reward={"contact": 50.0, "margin": 0.0})
    _, rewards, infos, terminated, _ = _episode(env)
    assert terminated and infos[-1]["termination"] == "contact"
    assert len(rewards) == math.ceil(contact.t_s / 0.1) == 158
    [event] = infos[-1]["events"]
    assert isinstance(event, Contact) and event.as_json() == contact.as_json()
    assert not any(i["events"] for i in infos[:-1])
    # The last step is paid for: the contact's 50 on top of the step's reward.
    assert rewards[-1] < -49.0 and rewards[-2] > -1.0
    # A second episode after a reset hits at the same time in its own run.
    _, again, infos, terminated, _ = _episode(env)
    assert terminated and len(again) == 158
    assert infos[-1]["events"][0].as_json() == contact.as_json()


def _reward(w, state, obs, n):
    """The tank reward written out again, in plain floats."""
    o = dict(zip(OBSERVATION_NAMES, obs, strict=True))
    e_psi = (state["psi"] - o["psi_cmd"] + math.pi) % (2 * math.pi) - math.pi
    effort = sum((ni / 5.2) ** 2 for ni in n) / 4
    return (
        w["alive"]
        - w["speed"] * (state["u"] - o["u_cmd"]) ** 2
        - w["depth"] * (state["z"] - o["z_cmd"]) ** 2
        - w["heading"] * e_psi**2
        - w["effort"] * effort
    )


def test_each_reward_is_the_tank_reward_of_its_step():
    weights = {"alive": 0.5, "speed": 2.0, "depth": 3.0, "heading": 0.7, "effort": 0.2}
    env = gymnasium.make(ENV_ID, scenario=_short(duration_s=3.0), reward=weights)
    assert env.unwrapped.weights == {**weights, "position": 1.0, "contact": 100.0, "margin": 10.0}
    rng = np.random.default_rng(4)
    actions = rng.uniform(-4.0, 7.0, size=(30, 4))  # some outside [-2.6, 5.2]: clipped
    obs, rewards, infos, _, truncated = _episode(env, actions, seed=1)
    assert truncated and len(rewards) == 30
    w = env.unwrapped.weights
    for k, r in enumerate(rewards):
        n = np.clip(actions[k], -2.6, 5.2)
        # The commands read back from the float32 observation: to its rounding (~1e-7).
        assert r == pytest.approx(_reward(w, infos[k + 1]["state"], obs[k + 1], n), abs=1e-6)
    assert np.ptp(rewards) > 0.01


def test_the_scenarios_reward_table_is_the_default_and_keywords_replace_it():
    sc = short_tank_test(2.0, reward={"depth": 5.0, "alive": 0.0})
    env = ScenarioEnv(sc, reward={"alive": 2.0})
    assert env.weights == {
        "alive": 2.0, "speed": 1.0, "position": 1.0, "depth": 5.0, "heading": 1.0,
        "effort": 0.1, "contact": 100.0, "margin": 10.0,
    }  # fmt: skip


@pytest.mark.parametrize(
    ("kwargs", "key", "message"),
    [
        ({"scenaro": "x.toml"}, "scenaro", "unknown keyword"),
        ({"reward": {"depht": 1.0}}, "reward.depht", "unknown key"),
        ({"reward": {"depth": -1.0}}, "reward.depth", "greater than or equal to 0"),
        ({"reward": {"speed": float("nan")}}, "reward.speed", "finite number"),
        ({"reward": {"speed": True}}, "reward.speed", "valid number"),
        ({"reward": [1.0]}, "reward", "mapping"),
        ({"normalized_actions": 1}, "normalized_actions", "true or false"),
        ({"overrides": {"run": {"duration_s": -1.0}}}, "run.duration_s", "greater than 0"),
    ],
)
def test_bad_input_is_an_input_error_naming_the_key(kwargs, key, message):
    kwargs = {"scenario": short_tank_test(2.0), **kwargs}
    with pytest.raises(InputError) as info:
        gymnasium.make(ENV_ID, **kwargs)
    assert info.value.key == key and message in str(info.value) and "\n" not in str(info.value)


def test_a_missing_or_open_loop_scenario_is_an_input_error(tmp_path):
    with pytest.raises(InputError) as info:
        gymnasium.make(ENV_ID, scenario=tmp_path / "nowhere.toml")
    assert info.value.key == "scenario" and "not found" in str(info.value)
    with pytest.raises(InputError) as info:
        gymnasium.make(ENV_ID)
    assert info.value.key == "scenario"
    with pytest.raises(InputError) as info:
        gymnasium.make(ENV_ID, scenario=SCENARIOS / "open_loop_cruise.toml")
    assert info.value.key == "open_loop"
    with pytest.raises(InputError) as info:
        ScenarioEnv(short_tank_test(2.0), render_mode="human")
    assert info.value.key == "render_mode" and "'rgb_array'" in str(info.value)
    env = ScenarioEnv(short_tank_test(2.0))
    env.reset()
    with pytest.raises(ValueError, match="finite") as bad:
        env.step(np.array([1.0, np.nan, 1.0, 1.0]))
    assert str(bad.value) == "actions must be finite numbers: n2 is nan"
    with pytest.raises(ValueError, match="shape"):
        env.step(np.ones(3))
    with pytest.raises(InputError) as info:
        env.reset(seed=-1)
    assert info.value.key == "seed"
    with pytest.raises(InputError) as info:
        env.reset(options={"speed": 1})
    assert info.value.key == "options.speed"


def test_normalised_actions_span_each_propellers_range():
    env = ScenarioEnv(short_tank_test(2.0), normalized_actions=True)
    env.reset()
    for a in ([-1.0, -1.0, 1.0, 1.0], [0.0] * 4, [-3.0, 0.5, 2.0, -0.5]):
        env.step(np.array(a))
    table = env.episode_result().table
    base = base_columns(env.episodes.thrusters)
    assert env.episodes.thrusters == env.action_space.shape[0] == 4  # DUSAUV's model
    n = table[:3, base.index("n1") : len(base)]
    np.testing.assert_allclose(n[0], [-2.6, -2.6, 5.2, 5.2], atol=1e-12)
    np.testing.assert_allclose(n[1], [1.3] * 4, atol=1e-12)
    np.testing.assert_allclose(n[2], [-2.6, 3.25, 5.2, -0.65], atol=1e-12)


def test_the_episode_is_its_run_and_its_recording(tmp_path):
    sc = _short(SCENARIOS / "tank_fault.toml", duration_s=18.0)
    reference = run_scenario(sc)
    env = ScenarioEnv(sc)
    for _ in range(2):  # the second episode after a reset: the same run
        _episode(env)
        result = env.episode_result()
        assert result.columns == reference.columns
        np.testing.assert_allclose(result.table[:-1], reference.table[:-1], rtol=0, atol=1e-9)
        np.testing.assert_array_equal(result.table[-1, :13], reference.table[-1, :13])
        assert [e.as_json() for e in result.events] == [e.as_json() for e in reference.events]
        assert result.faults is not None and result.faults.entries == reference.faults.entries
        assert (
            result.clearance.as_dict()["clearances"] == reference.clearance.as_dict()["clearances"]
        )
    path = env.unwrapped.record_episode(tmp_path / "episode.rrd")
    rec = read_recording(path)
    depth = rec["/series/depth/z"]
    np.testing.assert_allclose(depth.scalars(), -result.column("z"), rtol=1e-11, atol=1e-12)
    np.testing.assert_allclose(depth.times, result.column("t"), atol=1e-9)
