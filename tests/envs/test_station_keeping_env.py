"""The BlueROV2 Heavy's environment (sim/envs/ over a `fossen` vehicle told a position): eight
thrusts as its action, each on its own thruster's range (raw, clipped, or normalised); the
readings and x_cmd, y_cmd, z_cmd, psi_cmd as its observation; Gymnasium's checker; the station
keeping reward against its formula worked from the true state and the commands; the DP PID
and the LQ-I through `scenario_policy` as `run_scenario` and `run_batch` run them; and a
smoke test of the PPO example (docs/examples/ppo_station_keeping.py) where stable-baselines3
is installed."""

from __future__ import annotations

import importlib.util
import math
import warnings

import gymnasium
import numpy as np
import pytest
from gymnasium.utils.env_checker import check_env

import sim.envs  # noqa: F401  (registers the env)
from controllers.protocol import MEASURED
from sim.envs import ENV_ID, POSITION_OBSERVATION_NAMES, STATE_NAMES, ScenarioEnv, scenario_policy
from sim.run.runner import run_batch, run_scenario
from sim.run.scenario import load_scenario, with_overrides
from tests.conftest import ROOT, SCENARIOS

HEAVY = SCENARIOS / "bluerov2_station_keeping_rl.toml"
EXAMPLE = ROOT / "docs" / "examples" / "ppo_station_keeping.py"
# The station the scenario commands (m, m, m, rad).
STATION = (5.0, 5.0, 1.0, 0.0)


def _heavy(duration_s: float = 3.0, **tables):
    """The RL scenario cut to `duration_s`, started off its station (a number that moves)."""
    tables.setdefault("initial", {"x_m": 4.4, "y_m": 5.7, "psi_deg": 12.0})
    return with_overrides(load_scenario(HEAVY), {"run": {"duration_s": duration_s}, **tables})


def _limits(env) -> np.ndarray:
    """(8, 2) each thruster's thrust limits (N), from the vehicle's own data."""
    vehicle = env.unwrapped.loop.setups[0].vehicle
    return np.array([t.thrust_limits_N for t in vehicle.thrusters])


def test_the_heavys_action_is_eight_thrusts_and_it_observes_its_station():
    env = ScenarioEnv(_heavy())
    lim = _limits(env)
    assert env.action_space.shape == (8,) and env.action_space.dtype == np.float32
    np.testing.assert_array_equal(env.action_space.low, lim[:, 0].astype(np.float32))
    np.testing.assert_array_equal(env.action_space.high, lim[:, 1].astype(np.float32))
    assert (lim[:, 0] < 0.0).all() and (lim[:, 1] > 0.0).all()
    names = env.observation_names
    assert names == POSITION_OBSERVATION_NAMES == (*MEASURED, "x_cmd", "y_cmd", "z_cmd", "psi_cmd")
    assert env.observation_space.shape == (len(MEASURED) + 4,)
    assert env.observation_units["x_cmd"] == env.observation_units["y_cmd"] == "m"
    assert set(env.observation_units) == set(names)
    obs, info = env.reset(seed=0)
    assert obs in env.observation_space
    np.testing.assert_array_equal(obs[-4:], STATION)
    # Ideal instruments: the fix is the true position, the compass the true heading.
    assert obs[names.index("x")] == np.float32(info["state"]["x"]) and info["state"]["x"] == 4.4
    assert obs[names.index("psi")] == pytest.approx(math.radians(12.0), abs=1e-12)
    with pytest.raises(ValueError, match="T3 is nan"):
        env.step(np.array([0.0, 0.0, np.nan, 0.0, 0.0, 0.0, 0.0, 0.0]))
    with pytest.raises(ValueError, match=r"8 thrusts, got shape \(4,\)"):
        env.step(np.zeros(4))
    with pytest.raises(TypeError, match="real numbers, N"):
        env.step(np.zeros(8, dtype=bool))


def test_normalised_actions_map_onto_each_thrusters_own_range():
    env = ScenarioEnv(_heavy(), normalized_actions=True)
    lim = _limits(env)
    assert env.action_space == gymnasium.spaces.Box(-1.0, 1.0, (8,), np.float32)
    env.reset(seed=0)
    a = np.array([-1.0, 1.0, 0.0, 0.5, -0.25, 3.0, -7.0, 0.1])
    env.step(a)
    held = env.unwrapped.episodes.n_held[0]
    c = np.clip(a, -1.0, 1.0)
    expected = lim[:, 0] + (c + 1.0) / 2.0 * (lim[:, 1] - lim[:, 0])
    np.testing.assert_allclose(held, expected, rtol=0, atol=1e-12)
    assert held[0] == lim[0, 0] and held[1] == lim[1, 1]  # the ends exactly


def test_gymnasiums_checker_passes_on_the_heavys_env():
    env = gymnasium.make(ENV_ID, scenario=_heavy())
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")  # its advice on unbounded boxes and unscaled actions
        check_env(env.unwrapped, skip_render_check=True)
    envs = gymnasium.make_vec(
        ENV_ID, num_envs=3, vectorization_mode="vector_entry_point", scenario=_heavy()
    )
    assert envs.action_space.shape == (3, 8) and envs.single_action_space == env.action_space
    assert envs.observation_space.shape == (3, len(POSITION_OBSERVATION_NAMES))


def test_the_station_keeping_reward_is_its_formula():
    """Every step's reward against alive - position * d^2 - depth * dz^2 - heading * dpsi^2 -
    effort * mean((f / f_scale)^2), worked here from info["state"], the observed commands and
    the thrusts given (clipped here to each thruster's range). The speed weight (7) must not
    count: the vehicle is told no speed (u_cmd is NaN, which would make the reward NaN)."""
    weights = {"alive": 1.5, "speed": 7.0, "position": 3.0, "depth": 2.0, "heading": 0.7}
    weights |= {"effort": 0.4}
    env = ScenarioEnv(_heavy(), reward=weights)
    assert env.weights["position"] == 3.0
    lim = _limits(env)
    scale = np.abs(lim).max(axis=1)
    rng = np.random.default_rng(4)
    obs, info = env.reset(seed=0)
    names = env.observation_names
    seen = []
    for _ in range(25):
        f = rng.uniform(-60.0, 60.0, size=8)  # past either limit now and then
        obs, reward, terminated, _, info = env.step(f)
        assert not terminated
        s = info["state"]
        x_cmd, y_cmd, z_cmd, psi_cmd = (obs[names.index(n)] for n in names[-4:])
        e_psi = (s["psi"] - psi_cmd + math.pi) % (2 * math.pi) - math.pi
        held = np.clip(f, lim[:, 0], lim[:, 1])
        expected = (
            1.5
            - 3.0 * ((s["x"] - x_cmd) ** 2 + (s["y"] - y_cmd) ** 2)
            - 2.0 * (s["z"] - z_cmd) ** 2
            - 0.7 * e_psi**2
            - 0.4 * np.mean((held / scale) ** 2)
        )
        # The commands read back from the float32 observation: to its rounding (~1e-6 here).
        assert reward == pytest.approx(expected, abs=1e-5)
        seen.append((s["x"] - x_cmd) ** 2 + (s["y"] - y_cmd) ** 2)
    assert min(seen) > 0.1  # the position term is not vanishing: 0.6 m and 0.7 m off


@pytest.mark.parametrize("controller", ["dp_pid", "fossen_lq"])
def test_the_scenarios_controller_as_a_policy_is_run_scenarios_trajectory(controller):
    sc = _heavy(controller={"type": controller})
    reference = run_scenario(sc).table[:, : len(STATE_NAMES)]
    env = gymnasium.make(ENV_ID, scenario=sc)
    policy = scenario_policy(env)
    obs, info = env.reset()
    rows = [list(info["state"].values())]
    while True:
        obs, _, terminated, truncated, info = env.step(policy(obs, info))
        rows.append(list(info["state"].values()))
        if terminated or truncated:
            break
    assert truncated and not terminated
    states = np.array(rows)
    assert states.shape == reference.shape == (31, 13)
    np.testing.assert_allclose(states, reference, rtol=0, atol=1e-9)
    # It moves toward the station: the distance falls from 0.92 m.
    d = np.hypot(states[:, 1] - 5.0, states[:, 2] - 5.0)
    assert d[0] == pytest.approx(math.hypot(0.6, 0.7)) and d[-1] < 0.6 * d[0]


def test_the_vector_env_under_the_lq_is_run_batch_through_normalised_actions():
    scs = [
        _heavy(2.0, initial=start, controller={"type": "fossen_lq"})
        for start in ({"x_m": 4.4, "y_m": 5.7}, {"x_m": 5.8, "y_m": 4.5, "psi_deg": -20.0})
    ]
    reference = [r.table[:, 1:3] for r in run_batch(scs)]
    envs = gymnasium.make_vec(
        ENV_ID, num_envs=2, vectorization_mode="vector_entry_point", scenario=scs,
        normalized_actions=True,
    )  # fmt: skip
    policy = scenario_policy(envs)
    obs, info = envs.reset()
    xy = [np.column_stack([info["state"]["x"], info["state"]["y"]])]
    for _ in range(20):
        obs, _, terminated, truncated, info = envs.step(policy(obs, info))
        xy.append(np.column_stack([info["state"]["x"], info["state"]["y"]]))
    assert truncated.all() and not terminated.any()
    got = np.array(xy)  # (samples + 1, 2 vehicles, 2)
    for i in range(2):
        # Normalised and back: the thrusts to rounding, so the positions to far below 1e-9.
        np.testing.assert_allclose(got[:, i], reference[i], rtol=0, atol=1e-9)


def _example():
    spec = importlib.util.spec_from_file_location("ppo_station_keeping", EXAMPLE)
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


def test_ppo_smoke_a_few_hundred_steps_deterministic_by_seed():
    pytest.importorskip("stable_baselines3")
    ex = _example()
    model, venv = ex.train(256, num_envs=2)
    again, _ = ex.train(256, num_envs=2)
    assert venv.steps >= 256 and model.num_timesteps >= 256
    first = model.policy.state_dict()
    second = again.policy.state_dict()
    assert first.keys() == second.keys()
    for key in first:
        assert (first[key] == second[key]).all(), key
    obs = venv.reset()
    assert obs.shape == (2, len(ex.Features.NAMES))
    action, _ = model.predict(obs, deterministic=True)
    assert action.shape == (2, 8) and np.abs(action).max() <= 1.0
    # The features start with the position error in the body frame: at the start, heading
    # north, the training scenarios' offsets from the station (drawn from the seed).
    off = ex.offsets(ex.SEED, 2)
    np.testing.assert_allclose(obs[:, :2], off.astype(np.float32), rtol=0, atol=1e-6)
