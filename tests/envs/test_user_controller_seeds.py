"""A user's controller in the environment (sim/run/user_controller.py through
sim/envs/policy.py): `env.reset(seed=s)` reaches its random numbers through
`restart(which, seeds)` (controllers/protocol.py::RestartingController), so that an episode
under `scenario_policy` is the run with `[run] seed = s`."""

from __future__ import annotations

import textwrap

import gymnasium
import numpy as np

import sim.envs  # noqa: F401  (registers the env)
from sim.envs import ENV_ID, STATE_NAMES, scenario_policy
from sim.run.runner import run_scenario
from sim.run.scenario import load_scenario, with_overrides
from tests.conftest import SCENARIOS

# Propeller speeds with noise drawn from each vehicle's run seed, and seeded again by it on a
# restart; `restart(which)` alone (RESTART_WHICH) cannot know the episode's seed.
JITTER = """
import numpy as np

class Jitter:
    def __init__(self, spec):
        self.rng = [np.random.default_rng(int(s)) for s in spec.seeds]

    def __call__(self, m, cmd):
        n = 2.6 * cmd.u_cmd[:, None] + np.array([r.normal(0.0, 0.4, 4) for r in self.rng])
        return np.clip(n, -2.6, 5.2)

    def restart(self, which, seeds):
        for i, s in zip(which, seeds):
            self.rng[i] = np.random.default_rng(int(s))

def make(spec):
    return Jitter(spec)
"""
RESTART_WHICH = JITTER.replace("def restart(self, which, seeds):", "def restart(self, which):")
RESTART_WHICH = RESTART_WHICH.replace("zip(which, seeds)", "zip(which, [0] * len(which))")


def _scenario(folder, body: str):
    (folder / "jitter.py").write_text(body, encoding="utf-8")
    path = folder / "jitter.toml"
    path.write_text(
        textwrap.dedent(
            f"""
            extends = "{SCENARIOS / "tank_test.toml"}"
            name = "jitter"
            paper_checks = []

            [controller]
            type = "python"
            entry = "jitter.py:make"

            [run]
            duration_s = 3.0
            """
        ),
        encoding="utf-8",
    )
    return load_scenario(path)


def _episode(scenario, seed: int) -> np.ndarray:
    env = gymnasium.make(ENV_ID, scenario=scenario)
    policy = scenario_policy(env)
    obs, info = env.reset(seed=seed)
    rows = [list(info["state"].values())]
    while True:
        obs, _, terminated, truncated, info = env.step(policy(obs, info))
        rows.append(list(info["state"].values()))
        if terminated or truncated:
            env.close()
            return np.array(rows)


def test_an_episode_after_a_seeded_reset_is_the_run_with_that_seed(tmp_path):
    """reset(seed=5) of a scenario whose own seed is 0: the controller's noise is seed 5's,
    bit for bit the run with [run] seed = 5 (and not the run with seed 0)."""
    sc = _scenario(tmp_path, JITTER)
    assert sc.run.seed == 0
    episode = _episode(sc, 5)
    five = run_scenario(with_overrides(sc, {"run": {"seed": 5}}))
    np.testing.assert_array_equal(episode, five.table[:, : len(STATE_NAMES)])
    zero = run_scenario(sc)
    assert np.abs(episode[:, 6] - zero.column("psi")).max() > 1e-4  # the seed shows


def test_a_restart_without_seeds_keeps_its_own_random_numbers(tmp_path):
    """The one-argument restart(which) still runs, given no seeds: its episode after
    reset(seed=5) is the run with the scenario's seed 0 here, as its code says."""
    sc = _scenario(tmp_path, RESTART_WHICH)
    episode = _episode(sc, 5)
    np.testing.assert_array_equal(episode, run_scenario(sc).table[:, : len(STATE_NAMES)])
