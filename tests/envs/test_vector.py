"""The vector environment (sim/envs/vector.py): N vehicles on one batch, registered as the
`vector_entry_point` of `auvsim/Scenario-v0`; Gymnasium's next-step autoreset (the step after
an episode's end returns its first observation, reward 0, and ignores its action) through
`Loop.restart`, the other vehicles going on undisturbed; deterministic by seed, each vehicle
the single env with its seed; bad input as `InputError`s."""

from __future__ import annotations

import gymnasium
import numpy as np
import pytest
from gymnasium.error import ResetNeeded
from gymnasium.vector import AutoresetMode

import sim.envs  # noqa: F401  (registers the env)
from sim.envs import (
    ENV_ID,
    OBSERVATION_NAMES,
    STATE_NAMES,
    ScenarioEnv,
    ScenarioVectorEnv,
    scenario_policy,
)
from sim.errors import InputError
from sim.run.runner import run_scenario
from sim.run.scenario import load_scenario, with_overrides
from tests.conftest import SCENARIOS, TEST_SCENARIOS, VARYING_CURRENT, scenario_with

TANK_TEST = SCENARIOS / "tank_test.toml"
NOISY = SCENARIOS / "tank_test_noisy.toml"


def _short(path, duration_s):
    return with_overrides(load_scenario(path), {"run": {"duration_s": duration_s}})


def _make(n, **kwargs):
    return gymnasium.make_vec(ENV_ID, num_envs=n, vectorization_mode="vector_entry_point", **kwargs)


def _states(info):
    return np.column_stack([info["state"][name] for name in STATE_NAMES])


def test_make_vec_builds_one_batch_with_batched_spaces():
    envs = _make(4, scenario=_short(TANK_TEST, 1.0))
    inner = envs.unwrapped
    assert isinstance(inner, ScenarioVectorEnv) and envs.num_envs == 4
    assert inner.loop.plant.nsim == 4  # one mujoco.batch.Batch of four
    assert envs.metadata["autoreset_mode"] == AutoresetMode.NEXT_STEP
    assert envs.observation_space.shape == (4, 22) and envs.action_space.shape == (4, 4)
    assert envs.single_observation_space == ScenarioEnv(_short(TANK_TEST, 1.0)).observation_space
    assert envs.single_action_space == gymnasium.spaces.Box(-2.6, 5.2, (4,), np.float32)
    assert inner.observation_names == OBSERVATION_NAMES
    unit = _make(2, scenario=_short(TANK_TEST, 1.0), normalized_actions=True)
    assert unit.action_space == gymnasium.spaces.Box(-1.0, 1.0, (2, 4), np.float32)
    obs, info = envs.reset(seed=0)
    assert obs.shape == (4, 22) and obs.dtype == np.float32 and obs in envs.observation_space
    assert info["_state"].all() and _states(info).shape == (4, 13)


def test_autoreset_is_the_next_step_mode():
    """Ideal instruments: the first observation of an episode is the same whatever its seed."""
    envs = _make(2, scenario=_short(TANK_TEST, 1.0))
    obs0, info0 = envs.reset(seed=5)
    actions = np.random.default_rng(1).uniform(-2.6, 5.2, size=(10, 2, 4))
    first = []
    for k in range(10):
        obs, reward, terminated, truncated, info = envs.step(actions[k])
        first.append(_states(info))
        assert truncated.all() == (k == 9) and not terminated.any()
    assert np.all(obs[:, 0] == pytest.approx(1.0))
    # The step after the end: the first observation again, whatever the action.
    obs, reward, terminated, truncated, info = envs.step(np.full((2, 4), 5.2))
    assert obs.tobytes() == obs0.tobytes() and _states(info).tobytes() == _states(info0).tobytes()
    assert reward.tolist() == [0.0, 0.0] and not terminated.any() and not truncated.any()
    # The new episodes run as the first did for the same actions.
    for k in range(10):
        obs, reward, terminated, truncated, info = envs.step(actions[k])
        np.testing.assert_array_equal(_states(info), first[k])
    assert truncated.all()


def test_a_vehicle_that_ends_starts_again_and_the_others_go_on():
    wall = scenario_with(TEST_SCENARIOS / "wall_strike.toml")
    clear = scenario_with(TEST_SCENARIOS / "wall_strike.toml", initial={"y_m": 10.0})
    envs = _make(2, scenario=[wall, clear], terminate_on_margin=True)
    policy = scenario_policy(envs)
    obs, info = envs.reset()
    rows = [_states(info)]
    for k in range(200):
        obs, reward, terminated, truncated, info = envs.step(policy(obs, info))
        rows.append(_states(info))
        if terminated[0]:
            assert info["termination"][0] == "margin" and info["_termination"].tolist() == [
                True,
                False,
            ]
            ended = k + 1
            break
    assert 145 < ended < 150
    obs, reward, terminated, truncated, info = envs.step(policy(obs, info))
    rows.append(_states(info))
    assert obs[0, 0] == 0.0 and obs[1, 0] == pytest.approx((ended + 1) * 0.1)
    assert reward[0] == 0.0 and reward[1] != 0.0
    for _ in range(200 - ended - 1):
        obs, reward, terminated, truncated, info = envs.step(policy(obs, info))
        rows.append(_states(info))
    assert truncated[1] and not terminated[1]
    states = np.stack(rows, axis=1)
    # The vehicle clear of the wall ran its run, undisturbed by the other's restart.
    np.testing.assert_allclose(states[1], run_scenario(clear).table[:, :13], rtol=0, atol=1e-9)
    # The other started again from its beginning: its second episode is its first.
    again = states[0, ended + 1 :]
    np.testing.assert_allclose(again, states[0, : len(again)], rtol=0, atol=1e-9)


def test_the_same_seed_gives_the_same_bytes_and_each_vehicle_is_the_single_env():
    sc = _short(NOISY, 1.0)
    actions = np.random.default_rng(2).uniform(-2.6, 5.2, size=(25, 3, 4))

    def run():
        envs = _make(3, scenario=sc)
        out = [envs.reset(seed=9)[0]]
        for a in actions:  # two episodes and a half: two autoresets with drawn seeds
            obs, reward, terminated, truncated, _ = envs.step(a)
            out += [obs, reward, terminated, truncated]
        return out

    a, b = run(), run()
    assert all(x.tobytes() == y.tobytes() for x, y in zip(a, b, strict=True))
    # Vehicle i's first episode is the single env's with seed 9 + i.
    for i in range(3):
        env = ScenarioEnv(sc)
        seen = [env.reset(seed=9 + i)[0]]
        for k in range(10):
            seen.append(env.step(actions[k, i])[0])
        vector = [a[0][i]] + [a[1 + 4 * k][i] for k in range(10)]
        assert np.array(seen).tobytes() == np.array(vector).tobytes()
    other = _make(3, scenario=sc)
    assert other.reset(seed=10)[0].tobytes() != a[0].tobytes()


def test_in_varying_currents_a_seeded_reset_gives_the_same_bytes_again():
    """Three vehicles in Gauss-Markov currents, the noisy LQG's instruments: reset(seed=3)
    after 12 steps of another episode repeats the first reset(seed=3)'s 12 steps, the
    observations and the true states to the bit."""
    sc = with_overrides(
        load_scenario(NOISY), {"run": {"duration_s": 2.0}, "current": VARYING_CURRENT}
    )
    envs = _make(3, scenario=sc)
    actions = np.random.default_rng(2).uniform(-2.6, 5.2, size=(12, 3, 4))

    def episode(seed):
        obs, info = envs.reset(seed=seed)
        seen = [(obs, _states(info))]
        for a in actions:
            obs, _, _, _, info = envs.step(a)
            seen.append((obs, _states(info)))
        return np.array([o for o, _ in seen]), np.array([x for _, x in seen])

    first = episode(3)
    episode(8)
    again = episode(3)
    assert first[0].tobytes() == again[0].tobytes() and first[1].tobytes() == again[1].tobytes()


@pytest.mark.parametrize(
    ("kwargs", "key"),
    [
        ({"num_envs": 2, "scenaro": "x"}, "scenaro"),
        ({"num_envs": 0}, "num_envs"),
        ({"num_envs": 2, "scenario": [TANK_TEST]}, "scenario"),
        ({"num_envs": 2, "overrides": [{}, {}, {}]}, "overrides"),
        ({"num_envs": 2, "overrides": [None, {"run": {"dt_s": 0.02}}]}, "scenario"),
        ({"num_envs": 2, "render_mode": "rgb_array"}, "render_mode"),
        ({"num_envs": 2, "reward": {"margin": -2.0}}, "reward.margin"),
    ],
)
def test_bad_input_is_an_input_error_naming_the_key(kwargs, key):
    kwargs = {"scenario": _short(TANK_TEST, 1.0), **kwargs}
    n = kwargs.pop("num_envs")
    with pytest.raises(InputError) as info:
        ScenarioVectorEnv(n, **kwargs)
    assert info.value.key == key and "\n" not in str(info.value)
    envs = _make(2, scenario=_short(TANK_TEST, 1.0))
    with pytest.raises(InputError) as info:
        envs.reset(seed=[1, 2, 3])
    assert info.value.key == "seed"
    with pytest.raises(ValueError, match=r"\(2, 4\)"):
        envs.step(np.zeros(4))


def test_one_bad_action_among_256_vehicles_is_named_with_its_value():
    envs = ScenarioVectorEnv(256, _short(TANK_TEST, 1.0))
    with pytest.raises(ResetNeeded, match=r"reset\(\)"):
        envs.step(np.zeros((256, 4)))
    envs.reset(seed=0)
    actions = np.zeros((256, 4))
    actions[137, 2] = np.nan
    with pytest.raises(ValueError) as info:
        envs.step(actions)
    assert str(info.value) == "actions must be finite numbers: vehicle 137's n3 is nan"
    actions[200, 0] = -np.inf
    with pytest.raises(ValueError, match=r"vehicle 137's n3 is nan \(1 more not finite\)$"):
        envs.step(actions)
    for bad in (actions.astype(bool), actions.astype(complex), np.full((256, 4), "1")):
        with pytest.raises(TypeError, match=f"real numbers.*dtype {bad.dtype}$"):
            envs.step(bad)
    _, reward, _, _, _ = envs.step(np.zeros((256, 4), dtype=np.int64))
    assert reward.shape == (256,) and np.isfinite(reward).all()


def test_by_default_a_margin_is_a_penalty_for_each_vehicle_not_the_end():
    """Two tank tests of 12 s under a fixed action: the surface margin (counting from 10 s)
    ends neither episode; each vehicle pays the margin's 10 at the samples it is inside it,
    and with `terminate_on_margin=True` both end at 10.0 s with termination "margin"."""
    scenario = _short(TANK_TEST, 12.0)
    action = np.full((2, 4), 2.6, dtype=np.float32)
    paid = {}
    for margin in (10.0, 0.0):
        envs = _make(2, scenario=scenario, reward={"margin": margin})
        envs.reset(seed=0)
        rewards = []
        for _ in range(120):
            _, reward, terminated, truncated, info = envs.step(action)
            assert not terminated.any() and "termination" not in info
            rewards.append(reward)
        assert truncated.all()
        paid[margin] = np.array(rewards)
    penalty = paid[0.0] - paid[10.0]  # (120, 2)
    assert set(np.round(penalty, 9).ravel()) <= {0.0, 10.0}
    assert (penalty[:99] == 0.0).all() and (penalty[99:] == 10.0).all()
    envs = _make(2, scenario=scenario, terminate_on_margin=True)
    envs.reset(seed=0)
    steps = 0
    while steps < 120:
        _, _, terminated, _, info = envs.step(action)
        steps += 1
        if terminated.any():
            break
    assert steps == 100 and terminated.all() and info["termination"].tolist() == ["margin"] * 2
