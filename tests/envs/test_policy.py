"""`scenario_policy` (sim/envs/policy.py): an episode under the scenario's own controller is
`auvsim run`'s trajectory (sim.run.runner.run_scenario) on the LQ, the LQG with noisy
instruments and the reconfiguring LQ with a lost thruster; in its first episode and after a
reset; through the normalised actions; and N vehicles of a vector env are `run_batch`."""

from __future__ import annotations

import gymnasium
import numpy as np
import pytest

import sim.envs  # noqa: F401  (registers the env)
from sim.dynamics.kinematics import rotations_ned
from sim.envs import ENV_ID, STATE_NAMES, scenario_policy
from sim.run.runner import run_batch, run_scenario
from sim.run.scenario import load_scenario, with_overrides
from tests.conftest import SCENARIOS, VARYING_CURRENT


def _states(env, seed=None, observations=None) -> np.ndarray:
    """The true states of an episode under the scenario's policy (its observations appended
    to `observations`)."""
    policy = scenario_policy(env)
    obs, info = env.reset(seed=seed)
    rows, seen = [list(info["state"].values())], [obs]
    while True:
        obs, _, terminated, truncated, info = env.step(policy(obs, info))
        rows.append(list(info["state"].values()))
        seen.append(obs)
        if terminated or truncated:
            assert truncated and not terminated
            if observations is not None:
                observations.append(np.array(seen))
            return np.array(rows)


@pytest.mark.parametrize("name", ["tank_test", "tank_test_noisy", "tank_fault"])
def test_an_episode_under_the_scenario_policy_is_auvsim_runs_trajectory(name):
    sc = load_scenario(SCENARIOS / f"{name}.toml")
    reference = run_scenario(sc)
    expected = reference.table[:, : len(STATE_NAMES)]
    assert reference.columns[: len(STATE_NAMES)] == STATE_NAMES
    env = gymnasium.make(ENV_ID, scenario=sc)
    seen: list[np.ndarray] = []
    first = _states(env, observations=seen)
    assert first.shape == expected.shape == (451, 13)
    np.testing.assert_allclose(first, expected, rtol=0, atol=1e-9)
    # Started again after an episode, with the scenario's seed given: the same run, the same
    # readings (the accelerometers too, which see the propellers and the faults).
    again = _states(env, seed=sc.run.seed, observations=seen)
    np.testing.assert_allclose(again, expected, rtol=0, atol=1e-9)
    assert seen[1][0].tobytes() == seen[0][0].tobytes()
    np.testing.assert_allclose(seen[1], seen[0], rtol=0, atol=1e-9)


def test_a_seed_is_the_runs_seed():
    sc = with_overrides(
        load_scenario(SCENARIOS / "tank_test_noisy.toml"), {"run": {"duration_s": 8.0}}
    )
    seeded = run_scenario(with_overrides(sc, {"run": {"seed": 42}}))
    env = gymnasium.make(ENV_ID, scenario=sc)
    np.testing.assert_allclose(_states(env, seed=42), seeded.table[:, :13], rtol=0, atol=1e-9)
    assert np.abs(seeded.table[:, 3] - run_scenario(sc).table[:, 3]).max() > 1e-4


def test_in_a_varying_current_an_episode_is_the_fresh_run_of_its_seed_bit_for_bit():
    """The noisy LQG in a Gauss-Markov current: after a first episode cut short, reset(seed=5)
    is run_scenario with [run] seed = 5, state by state and bit for bit: the instruments'
    noise from the run seed, the water's from its own [current.variation] seed (3), both
    started again with the episode, on a clock started again."""
    sc = with_overrides(
        load_scenario(SCENARIOS / "tank_test_noisy.toml"),
        {"run": {"duration_s": 6.0}, "current": VARYING_CURRENT},
    )
    seeded = run_scenario(with_overrides(sc, {"run": {"seed": 5}}))
    env = gymnasium.make(ENV_ID, scenario=sc)
    env.reset(seed=1)
    for _ in range(17):
        env.step(np.full(4, 3.0))
    np.testing.assert_array_equal(_states(env, seed=5), seeded.table[:, :13])
    # Not a steady current: the water the run saw (NED) changed by centimetres a second.
    body = np.column_stack([seeded.column(a) - seeded.column(f"{a}_r") for a in "uvw"])
    R = rotations_ned(*(seeded.column(a) for a in ("phi", "theta", "psi")))
    water = np.einsum("nij,nj->ni", R, body)
    assert np.abs(water - water[0]).max() > 0.01


def test_the_normalised_policy_is_the_same_run():
    sc = with_overrides(load_scenario(SCENARIOS / "tank_test.toml"), {"run": {"duration_s": 10.0}})
    env = gymnasium.make(ENV_ID, scenario=sc, normalized_actions=True)
    policy = scenario_policy(env)
    obs, info = env.reset()
    a = policy(obs, info)
    assert a.shape == (4,) and np.all(np.abs(a) <= 1.0)
    np.testing.assert_allclose(_states(env), run_scenario(sc).table[:, :13], rtol=0, atol=1e-9)


def test_a_vector_env_under_the_policy_is_run_batch():
    base = with_overrides(load_scenario(SCENARIOS / "tank_test.toml"), {"run": {"duration_s": 6.0}})
    overrides = [
        None,
        {"initial": {"psi_deg": 70.0}, "run": {"seed": 3}},
        {"vehicle": {"overrides": {"damping": {"Z_w": -0.1}}}},
    ]
    scenarios = [base if o is None else with_overrides(base, o) for o in overrides]
    reference = run_batch(scenarios)
    envs = gymnasium.make_vec(
        ENV_ID, num_envs=3, vectorization_mode="vector_entry_point", scenario=base,
        overrides=overrides,
    )  # fmt: skip
    policy = scenario_policy(envs)
    obs, info = envs.reset()
    rows = [np.column_stack([info["state"][n] for n in STATE_NAMES])]
    for _ in range(60):
        obs, _, terminated, truncated, info = envs.step(policy(obs, info))
        rows.append(np.column_stack([info["state"][n] for n in STATE_NAMES]))
    assert truncated.all() and not terminated.any()
    states = np.stack(rows, axis=1)  # (3, 61, 13)
    for i, r in enumerate(reference):
        np.testing.assert_allclose(states[i], r.table[:, :13], rtol=0, atol=1e-9)
    assert np.abs(states[0, :, 6] - states[1, :, 6]).max() > 0.05


def test_the_policy_is_only_for_this_env():
    with pytest.raises(TypeError, match="not an auvsim/Scenario-v0"):
        scenario_policy(gymnasium.make("CartPole-v1"))
