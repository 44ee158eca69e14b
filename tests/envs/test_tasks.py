"""The learning tasks (scenarios/tasks/: depth_hold, heading_hold, waypoints) and the
environment's margin defaults (sim/envs/episodes.py): each task passes its own `auvsim check`,
static and full, and is in docs/scenarios.md's table; it starts submerged, clear of every
margin; a random policy's episode runs to truncation, and the scenario's LQ servo earns more
than it (the reward means the task). The tank test, which starts at the surface, runs to
truncation under a random policy too, its surface margin a penalty of 10 a sample from 10 s
on, not the end of the episode."""

from __future__ import annotations

import gymnasium
import numpy as np
import pytest

import sim.envs  # noqa: F401  (registers the env)
from sim.cli import main
from sim.envs import ENV_ID, scenario_policy
from sim.envs.episodes import inside_margins
from sim.errors import InputError
from tests.conftest import SCENARIOS, short_tank_test

TASKS = SCENARIOS / "tasks"
NAMES = ("depth_hold", "heading_hold", "waypoints")
# Each task's episode length (s) and its LQ servo's return, the random policy's (seed 0).
EPISODES = {
    "depth_hold": (30.0, 139.5, -236.9),
    "heading_hold": (30.0, 224.2, 168.2),
    "waypoints": (55.0, 325.2, 40.2),
}


def test_the_tasks_are_the_three_files_and_in_the_docs_table():
    assert sorted(p.stem for p in TASKS.glob("*.toml")) == sorted(NAMES)
    text = (SCENARIOS.parent / "docs" / "scenarios.md").read_text(encoding="utf-8")
    rows = [line for line in text.splitlines() if line.startswith("| `")]
    named = {n.strip() for line in rows for n in line.split("|")[1].replace("`", "").split(", ")}
    assert {f"tasks/{n}.toml" for n in NAMES} <= named


@pytest.mark.parametrize("name", NAMES)
def test_each_task_passes_its_check_static_and_full(name, capsys):
    path = str(TASKS / f"{name}.toml")
    assert main(["check", "--static", path]) == 0
    assert capsys.readouterr().out.strip().splitlines()[-1] == "PASS"
    assert main(["check", path]) == 0
    assert capsys.readouterr().out.strip().splitlines()[-1] == "PASS"


def _episode(env, policy=None, seed=0):
    """The rewards of one episode, whether it was terminated or truncated, and its last info
    (a random policy, seeded, unless one is given)."""
    env.action_space.seed(seed)
    obs, info = env.reset(seed=seed)
    rewards = []
    while True:
        a = env.action_space.sample() if policy is None else policy(obs, info)
        obs, r, terminated, truncated, info = env.step(a)
        rewards.append(r)
        if terminated or truncated:
            return np.array(rewards), terminated, truncated, info


@pytest.mark.parametrize("name", NAMES)
def test_a_task_starts_submerged_and_a_random_episode_runs_to_its_end(name):
    duration, lq_return, random_return = EPISODES[name]
    env = gymnasium.make(ENV_ID, scenario=TASKS / f"{name}.toml")
    inner = env.unwrapped
    obs, info = env.reset(seed=0)
    assert obs.dtype == np.float32 and obs in env.observation_space
    qpos, _ = inner.loop.plant.joint_state()
    tracker = inner.loop.part("clearance").tracker
    assert not inside_margins(tracker, np.zeros(1), qpos).any()
    # The hull's top (radius 0.3 m) at least 0.9 m under the free surface (0.7 m above z = 0).
    assert info["state"]["z"] - 0.3 + 0.7 >= 0.9 - 1e-12
    rewards, terminated, truncated, last = _episode(env)
    assert truncated and not terminated and "termination" not in last
    assert len(rewards) == round(duration / 0.1)
    assert rewards.sum() == pytest.approx(random_return, abs=0.1)
    lq, terminated, truncated, _ = _episode(env, scenario_policy(env))
    assert truncated and not terminated
    assert lq.sum() == pytest.approx(lq_return, abs=0.1)
    assert lq.sum() > random_return + 50.0


def test_the_tank_tests_surface_margin_is_a_penalty_not_the_end():
    """Issue 28: a random policy's tank-test episode used to end at 10.0 s with termination
    "margin" (the run starts at the surface; its margin counts from 10 s). Now it runs to
    its 15 s, each sample from 10 s on paying the margin's 10; `terminate_on_margin=True`
    keeps the old end."""
    sc = short_tank_test(15.0)
    rewards, terminated, truncated, _ = _episode(gymnasium.make(ENV_ID, scenario=sc))
    assert truncated and not terminated and len(rewards) == 150
    free, *_ = _episode(gymnasium.make(ENV_ID, scenario=sc, reward={"margin": 0.0}))
    penalty = free - rewards
    inside = np.flatnonzero(penalty > 0.0)
    assert inside[0] == 99 and inside.size == 51  # the samples of 10.0-15.0 s
    np.testing.assert_allclose(penalty[inside], 10.0, rtol=0, atol=1e-9)
    env = gymnasium.make(ENV_ID, scenario=sc, terminate_on_margin=True)
    old, terminated, truncated, last = _episode(env)
    assert terminated and not truncated and last["termination"] == "margin"
    assert len(old) == 100 and last["state"]["t"] == pytest.approx(10.0)


def test_terminate_on_margin_is_a_bool_keyword():
    with pytest.raises(InputError) as err:
        gymnasium.make(ENV_ID, scenario=short_tank_test(1.0), terminate_on_margin=1)
    assert err.value.key == "terminate_on_margin" and "true or false" in err.value.detail
