"""`auvsim/Scenario-v0` as a vector environment: N vehicles on one `mujoco.batch.Batch`.

    envs = gymnasium.make_vec(
        "auvsim/Scenario-v0", num_envs=64, vectorization_mode="vector_entry_point",
        scenario="scenarios/tank_test.toml",
    )

One `sim.run.loop.Loop` of N scenarios (sim/envs/episodes.py): every step advances all N
vehicles by one control sample in one `Batch.rollout`. The vehicles may differ where
`run_batch` lets a batch differ (starts, coefficients, weights, sensors, seeds, commands):
`scenario` is one scenario for all or a list of N, `overrides` one table of overrides for all
or a list of N (`sim.run.scenario.with_overrides`). Observations and actions are float32, a
`[checks]` margin a penalty unless `terminate_on_margin=True` (sim/envs/scenario_env.py).

Autoreset is Gymnasium's next-step mode (`AutoresetMode.NEXT_STEP`): a vehicle whose episode
ended at a step is started again at its next step, whose action for it is ignored; that step
returns its first observation, reward 0 and neither terminated nor truncated (`Loop.restart`:
the vehicle does not move during that sample, the others do). Seeds: `reset(seed=s)` runs
vehicle i with `[run] seed = s + i` (a list gives each its own); the first `reset()`
without a seed runs each with its scenario's own; every later start (an unseeded reset, an
autoreset) draws its seed from the env's generator, itself seeded by `reset(seed=...)`.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Any, ClassVar

import numpy as np
from gymnasium import spaces
from gymnasium.vector import AutoresetMode, VectorEnv

from sim.envs.episodes import (
    STATE_NAMES,
    Episodes,
    actions_of,
    check_keywords,
    check_seed,
    observation_units,
    scenario_of,
)
from sim.envs.scenario_env import DTYPE, SEED_RANGE, check_options, observation_space
from sim.envs.scenario_env import KEYWORDS as ENV_KEYWORDS
from sim.errors import InputError
from sim.run.scenario import Scenario

# The single environment's keywords and how many of it.
KEYWORDS = ("num_envs", *ENV_KEYWORDS)


def scenarios_for(num_envs: int, scenario: Any, overrides: Any) -> list[Scenario]:
    """The N scenarios of a vector env: `scenario` one (for all) or a list of N, each with
    `overrides` (one mapping for all, or a list of N, None for none)."""
    if isinstance(num_envs, bool) or not isinstance(num_envs, int) or num_envs < 1:
        raise InputError(None, "num_envs", f"must be an int >= 1, got {num_envs!r}")
    if isinstance(scenario, list | tuple):
        if len(scenario) != num_envs:
            raise InputError(
                None, "scenario", f"a list of {len(scenario)} scenarios for num_envs = {num_envs}"
            )
        given = list(scenario)
    else:
        given = [scenario] * num_envs
    if isinstance(overrides, list | tuple):
        if len(overrides) != num_envs:
            raise InputError(
                None, "overrides", f"a list of {len(overrides)} tables for num_envs = {num_envs}"
            )
        per = list(overrides)
    else:
        per = [overrides] * num_envs
    made: dict[int, Scenario] = {}  # the same scenario with the same overrides is parsed once
    out = []
    for sc, ov in zip(given, per, strict=True):
        key = (id(sc), id(ov))
        if key not in made:
            made[key] = scenario_of(sc, ov)
        out.append(made[key])
    return out


class ScenarioVectorEnv(VectorEnv):
    """N vehicles of scenarios side by side on one batch, with next-step autoreset."""

    metadata: ClassVar[dict[str, Any]] = {
        "autoreset_mode": AutoresetMode.NEXT_STEP,
        "render_modes": [],
    }

    def __init__(
        self,
        num_envs: int = 1,
        scenario: str | Path | Scenario | Sequence[str | Path | Scenario] | None = None,
        *,
        overrides: Mapping[str, Any] | Sequence[Mapping[str, Any] | None] | None = None,
        reward: Mapping[str, Any] | None = None,
        normalized_actions: bool = False,
        render_mode: str | None = None,
        terminate_on_margin: bool = False,
        **unknown: Any,
    ) -> None:
        check_keywords(unknown, KEYWORDS)
        if render_mode is not None:
            raise InputError(
                None,
                "render_mode",
                "the vector environment does not render: make one vehicle's environment "
                "(gymnasium.make) for pictures",
            )
        scenarios = scenarios_for(num_envs, scenario, overrides)
        self.episodes = ep = Episodes(
            scenarios,
            reward=reward,
            normalized=normalized_actions,
            terminate_on_margin=terminate_on_margin,
        )
        self.loop = ep.loop
        self.scenarios = scenarios
        self.num_envs = N = ep.n
        self.observation_names = ep.observation_names
        self.observation_units = observation_units(ep.observation_names)
        self.state_names = STATE_NAMES
        self.render_mode = None
        self.single_observation_space = observation_space(
            scenarios[0].run.duration_s, ep.observation_names
        )
        self.observation_space = spaces.Box(
            np.tile(self.single_observation_space.low, (N, 1)),
            np.tile(self.single_observation_space.high, (N, 1)),
            dtype=DTYPE,
        )
        K = ep.thrusters  # one action per thruster of the vehicles' model
        if normalized_actions:
            self.single_action_space = spaces.Box(-1.0, 1.0, shape=(K,), dtype=DTYPE)
            self.action_space = spaces.Box(-1.0, 1.0, shape=(N, K), dtype=DTYPE)
        else:
            # One vehicle's range is the envelope of the batch's; each row its vehicle's own.
            self.single_action_space = spaces.Box(
                ep._lo.min(axis=0).astype(DTYPE), ep._hi.max(axis=0).astype(DTYPE), dtype=DTYPE
            )
            self.action_space = spaces.Box(ep._lo.astype(DTYPE), ep._hi.astype(DTYPE), dtype=DTYPE)
        self.metadata = {
            **self.metadata,
            "render_fps": round(1.0 / scenarios[0].run.control_dt_s),
        }
        self._resets = 0
        self._autoreset = np.zeros(N, dtype=bool)
        self._zeros = np.zeros(N)
        self._no = np.zeros(N, dtype=bool)
        self._all = np.ones(N, dtype=bool)

    def reset(
        self,
        *,
        seed: int | Sequence[int] | None = None,
        options: dict[str, Any] | None = None,
    ) -> tuple[np.ndarray, dict[str, Any]]:
        """Start every vehicle again (no options); seeds as the module says."""
        check_options(options)
        N = self.num_envs
        if seed is None:
            seeds = (
                np.array([sc.run.seed for sc in self.loop.scenarios], dtype=np.int64)
                if self._resets == 0
                else self._draw_seeds(N)
            )
        elif isinstance(seed, list | tuple | np.ndarray):
            if len(seed) != N:
                raise InputError(None, "seed", f"a list of {len(seed)} seeds for {N} vehicles")
            seeds = np.array([check_seed(s) for s in seed], dtype=np.int64)
            super().reset(seed=int(seeds[0]))
        else:
            first = check_seed(seed)
            check_seed(first + N - 1)
            super().reset(seed=first)
            seeds = first + np.arange(N, dtype=np.int64)
        self._resets += 1
        self.episodes.restart(np.arange(N), seeds)
        self._autoreset[:] = False
        return self.episodes.obs.astype(DTYPE), self._info(None, None, None)

    def _draw_seeds(self, n: int) -> np.ndarray:
        return self.np_random.integers(SEED_RANGE, size=n).astype(np.int64)

    def step(
        self, actions: np.ndarray
    ) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray, dict[str, Any]]:
        N = self.num_envs
        ep = self.episodes
        K = ep.thrusters
        a = actions_of(
            actions,
            (N, K),
            f"actions are (num_envs, {K}) = ({N}, {K}) {ep.action_what}",
            ep.action_unit,
        )
        again = self._autoreset
        if again.any():
            seeds = self._draw_seeds(int(again.sum()))
            out = self.episodes.step(a, again, seeds)
            reward = np.where(again, 0.0, out.reward)
            terminated = out.terminated & ~again
            truncated = out.truncated & ~again
        else:
            out = self.episodes.step(a)
            reward, terminated, truncated = out.reward, out.terminated, out.truncated
        self._autoreset = terminated | truncated
        info = self._info(out.events, out.cause, terminated, again if again.any() else None)
        return self.episodes.obs.astype(DTYPE), reward, terminated, truncated, info

    def _info(
        self,
        events: list[list] | None,
        cause: list[str] | None,
        terminated: np.ndarray | None,
        again: np.ndarray | None = None,
    ) -> dict[str, Any]:
        state = self.episodes.state.copy()
        info: dict[str, Any] = {
            "state": dict(zip(STATE_NAMES, state.T, strict=True)),
            "_state": self._all.copy(),
        }
        if events is not None:
            lists = np.empty(self.num_envs, dtype=object)
            lists[:] = [[] if again is not None and again[i] else e for i, e in enumerate(events)]
            mask = np.array([bool(e) for e in lists])
            if mask.any():
                info["events"], info["_events"] = lists, mask
        if cause is not None and terminated is not None and terminated.any():
            why = np.array(
                [c if t else "" for c, t in zip(cause, terminated, strict=True)], dtype=object
            )
            info["termination"], info["_termination"] = why, terminated.copy()
        return info
