"""Gymnasium environments over a scenario (docs/controllers.md, "The environment").

Importing the package registers `auvsim/Scenario-v0` (`ENV_ID`):

    import gymnasium
    import sim.envs

    env = gymnasium.make("auvsim/Scenario-v0", scenario="scenarios/tank_test.toml")
    envs = gymnasium.make_vec(
        "auvsim/Scenario-v0", num_envs=64, vectorization_mode="vector_entry_point",
        scenario="scenarios/tank_test.toml",
    )

`ScenarioEnv` (sim/envs/scenario_env.py) is one vehicle, `ScenarioVectorEnv`
(sim/envs/vector.py) N on one batch; both run on the runner's loop (sim/envs/episodes.py),
reward the tank task (sim/envs/reward.py; station keeping for a vehicle told a position, as the
BlueROV2 Heavy's scenarios: observations `POSITION_OBSERVATION_NAMES`, actions its eight
thrusts in N) and can be driven by the scenario's own controller (`scenario_policy`,
sim/envs/policy.py). Spaces are float32; an episode ends at a contact or divergence, a
`[checks]` margin is a penalty unless `terminate_on_margin=True`. scenarios/tasks/ holds the
learning tasks (depth hold, heading hold, waypoints: docs/controllers.md, "Task scenarios").
"""

from __future__ import annotations

import gymnasium

from sim.envs.episodes import (
    OBSERVATION_NAMES,
    OBSERVATION_UNITS,
    POSITION_OBSERVATION_NAMES,
    STATE_NAMES,
)
from sim.envs.policy import scenario_policy
from sim.envs.reward import TERMS, RewardWeights, tank_reward
from sim.envs.scenario_env import ScenarioEnv
from sim.envs.vector import ScenarioVectorEnv

ENV_ID = "auvsim/Scenario-v0"

if ENV_ID not in gymnasium.registry:
    gymnasium.register(
        id=ENV_ID,
        entry_point=ScenarioEnv,
        vector_entry_point=ScenarioVectorEnv,
    )

__all__ = [
    "ENV_ID",
    "OBSERVATION_NAMES",
    "OBSERVATION_UNITS",
    "POSITION_OBSERVATION_NAMES",
    "STATE_NAMES",
    "TERMS",
    "RewardWeights",
    "ScenarioEnv",
    "ScenarioVectorEnv",
    "scenario_policy",
    "tank_reward",
]
