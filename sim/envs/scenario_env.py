"""`auvsim/Scenario-v0`: one vehicle of a scenario as a Gymnasium environment, one step per
control sample (docs/controllers.md, "The environment").

    import gymnasium
    import sim.envs

    env = gymnasium.make("auvsim/Scenario-v0", scenario="scenarios/tank_test.toml")
    obs, info = env.reset(seed=0)
    obs, reward, terminated, truncated, info = env.step(env.action_space.sample())

The physics is the runner's: a `sim.run.loop.Loop` of the scenario (sim/envs/episodes.py), its
currents, faults, surface effects and instruments, the plugin (or the Python) path as the scenario
says. The action is the K propeller-speed commands (rev/s), one per thruster of the vehicle's model
(for a `fossen` vehicle such as the BlueROV2 Heavy: K thrusts in N, each in its thruster's
range), the observation what the instruments report and the commands (x_cmd, y_cmd, z_cmd,
psi_cmd for a vehicle told a position), the reward the tank task's (sim/envs/reward.py; the
horizontal distance from the station for a vehicle told a position). The spaces are float32,
as learning libraries expect (observations are cast at the end; the dynamics, the state in
`info` and the reward stay float64). An episode is the scenario's run: it is truncated at
`[run] duration_s` and terminated at a contact or divergence only; a `[checks]` margin costs
the reward's `margin` weight at every sample the hull is inside it, unless
`terminate_on_margin=True`, where a broken margin ends the episode (`info["termination"] ==
"margin"`). `reset(seed=s)` runs the scenario with `[run] seed = s`; the
first `reset()` without a seed runs it with its own seed, so that an episode under
`sim.envs.scenario_policy` is `auvsim run`'s trajectory.
"""

from __future__ import annotations

import time
from collections.abc import Mapping
from dataclasses import replace
from pathlib import Path
from typing import Any, ClassVar

import gymnasium
import numpy as np
from gymnasium import spaces

from sim.envs.episodes import (
    OBSERVATION_NAMES,
    STATE_NAMES,
    Episodes,
    actions_of,
    check_keywords,
    check_seed,
    observation_units,
    scenario_of,
)
from sim.envs.render import VehicleCamera
from sim.errors import InputError
from sim.events import sorted_events
from sim.outputs.recording import record_run
from sim.run.result import RunResult
from sim.run.scenario import Scenario
from sim.world.clearance import ClearanceReport, rounded

KEYWORDS = (
    "scenario",
    "overrides",
    "reward",
    "normalized_actions",
    "render_mode",
    "terminate_on_margin",
)
# The spaces' dtype: what learning libraries expect (stable-baselines3 warns on float64).
DTYPE = np.float32
RENDER_MODES = ("rgb_array",)
# Unseeded resets after the first draw their run seed below this from the env's generator.
SEED_RANGE = 2**32


def observation_space(duration_s: float, names: tuple[str, ...] = OBSERVATION_NAMES) -> spaces.Box:
    """The observation's Box, (len(names),) float32 (`OBSERVATION_NAMES`, or a vehicle's told
    positions: `POSITION_OBSERVATION_NAMES`): unbounded, except the time (>= 0), the speed
    command (>= 0) and the heading command (wrapped to [-pi, pi])."""
    low = np.full(len(names), -np.inf)
    high = np.full(len(names), np.inf)
    j = names.index
    low[j("t")] = 0.0
    if "u_cmd" in names:
        low[j("u_cmd")] = 0.0
    low[j("psi_cmd")], high[j("psi_cmd")] = -np.pi, np.pi
    return spaces.Box(low.astype(DTYPE), high.astype(DTYPE), dtype=DTYPE)


def action_space(episodes: Episodes, i: int = 0) -> spaces.Box:
    """Vehicle i's action Box, (K,) float32 for the K thrusters of its model: each
    thruster's range ([n_min, n_max] rev/s, or its thrust limits in N; an action at a bound
    rounded to float32 is the limit itself), or [-1, 1] normalised."""
    K = episodes.thrusters
    if episodes.normalized:
        return spaces.Box(-1.0, 1.0, shape=(K,), dtype=DTYPE)
    return spaces.Box(episodes._lo[i].astype(DTYPE), episodes._hi[i].astype(DTYPE), dtype=DTYPE)


def check_options(options: Mapping[str, Any] | None, known: tuple[str, ...] = ()) -> dict:
    if options is None:
        return {}
    if not isinstance(options, Mapping):
        raise InputError(None, "options", f"must be a mapping, got {type(options).__name__}")
    for key in options:
        if key not in known:
            raise InputError(None, f"options.{key}", "unknown option")
    return dict(options)


class ScenarioEnv(gymnasium.Env):
    """One vehicle of a scenario, one step per control sample.

    `scenario`: a scenario file's path or a `Scenario` (with `[controller]` and
    `[[commands]]`); `overrides`: tables merged into it (`sim.run.scenario.with_overrides`);
    `reward`: weights replacing the scenario's `[reward]`; `normalized_actions`: actions in
    [-1, 1] mapped onto each thruster's range; `render_mode`: None or "rgb_array" (a chase
    camera, sim/envs/render.py); `terminate_on_margin`: a broken `[checks]` margin ends the
    episode (default False: it is a penalty at every sample inside it)."""

    metadata: ClassVar[dict[str, Any]] = {"render_modes": list(RENDER_MODES), "render_fps": 10}

    def __init__(
        self,
        scenario: str | Path | Scenario | None = None,
        *,
        overrides: Mapping[str, Any] | None = None,
        reward: Mapping[str, Any] | None = None,
        normalized_actions: bool = False,
        render_mode: str | None = None,
        terminate_on_margin: bool = False,
        **unknown: Any,
    ) -> None:
        check_keywords(unknown, KEYWORDS)
        if render_mode is not None and render_mode not in RENDER_MODES:
            raise InputError(
                None, "render_mode", f"must be None or 'rgb_array', got {render_mode!r}"
            )
        sc = scenario_of(scenario, overrides)
        self.episodes = Episodes(
            [sc],
            reward=reward,
            normalized=normalized_actions,
            keep_rows=True,
            terminate_on_margin=terminate_on_margin,
        )
        self.scenario = sc
        self.loop = self.episodes.loop
        self.observation_names = self.episodes.observation_names
        self.observation_units = observation_units(self.observation_names)
        self.state_names = STATE_NAMES
        self.observation_space = observation_space(sc.run.duration_s, self.observation_names)
        self.action_space = action_space(self.episodes)
        self.metadata = {**self.metadata, "render_fps": round(1.0 / sc.run.control_dt_s)}
        self.render_mode = render_mode
        self.camera = VehicleCamera(self.loop.plant) if render_mode == "rgb_array" else None
        self._resets = 0
        self._wall0 = time.perf_counter()
        self._status = "ok"
        self._message = ""

    @property
    def weights(self) -> dict[str, float]:
        """The reward's weights by term (sim/envs/reward.py)."""
        return self.episodes.weights.of(0)

    @property
    def seed_of_episode(self) -> int:
        """The `[run] seed` the episode runs with."""
        return int(self.episodes.seeds[0])

    def reset(
        self, *, seed: int | None = None, options: dict[str, Any] | None = None
    ) -> tuple[np.ndarray, dict[str, Any]]:
        """Start the scenario again: with `[run] seed = seed`, or (no seed) the scenario's
        own at the first reset, then a seed drawn from the env's generator. No options."""
        check_options(options)
        if seed is not None:
            seed = check_seed(seed)
        super().reset(seed=seed)
        if seed is None:
            seed = self.scenario.run.seed if self._resets == 0 else self._draw_seed()
        self._resets += 1
        self.episodes.restart(np.zeros(1, dtype=np.int64), np.array([seed]))
        self._wall0 = time.perf_counter()
        self._status, self._message = "ok", ""
        return self.episodes.obs[0].astype(DTYPE), self._info(None)

    def _draw_seed(self) -> int:
        return int(self.np_random.integers(SEED_RANGE))

    def step(self, action: np.ndarray) -> tuple[np.ndarray, float, bool, bool, dict[str, Any]]:
        ep = self.episodes
        K = ep.thrusters
        a = actions_of(action, (K,), f"an action is {K} {ep.action_what}", ep.action_unit)
        out = self.episodes.step(a[None, :])
        info = self._info(out.events)
        terminated = bool(out.terminated[0])
        if terminated:
            assert out.cause is not None
            info["termination"] = out.cause[0]
            self._status = "diverged" if out.cause[0] == "diverged" else "ok"
            self._message = self.loop.message[0]
        return (
            self.episodes.obs[0].astype(DTYPE),
            float(out.reward[0]),
            terminated,
            bool(out.truncated[0]),
            info,
        )

    def _info(self, events: list[list] | None) -> dict[str, Any]:
        return {
            "state": dict(zip(STATE_NAMES, self.episodes.state[0].tolist(), strict=True)),
            "events": [] if events is None else list(events[0]),
        }

    def render(self) -> np.ndarray | None:
        if self.camera is None:
            return None
        return self.camera.frame(0)

    def close(self) -> None:
        if self.camera is not None:
            self.camera.close()
            self.camera = None
        super().close()

    # --- the episode as a run ------------------------------------------------------------
    def episode_result(self) -> RunResult:
        """The episode so far as a `RunResult`: one row per sample (t, the true state, the
        propeller speeds, the commands, the controller's and instruments' columns, as
        trajectory.csv has them; the last sample's propellers and commands held from the one
        before), its events, clearance report and records, times in the episode."""
        ep = self.episodes
        loop = self.loop
        if not ep.rows and self._resets == 0:
            raise ValueError("no episode yet: reset() first")
        last = ep.rows[-1][len(STATE_NAMES) :] if ep.rows else loop.last_logged()[0]
        table = np.array([*ep.rows, np.concatenate([ep.state[0], last])])
        s = loop.setups[0]
        start = float(loop.clock.start[0])
        loop.part("clearance").flush()
        report = loop.part("clearance").tracker.report(
            0,
            scenario=s.scenario.name,
            path=s.scenario.path,
            tank=s.tank,
            dt_s=s.scenario.run.dt_s,
            status=self._status,
            message=self._message,
        )
        result = loop.result_of(
            0,
            table,
            steps=int(ep.steps[0]) * loop.grid.substeps,
            wall_time_s=time.perf_counter() - self._wall0,
            clearance=_shifted(report, start),
            status=self._status,
            message=self._message,
        )
        # Its own clearance report (above), events (the episode's) and no controller's record:
        # the records of the parts that can give them of an episode (`Part.in_episode`).
        for part in loop.finishing:
            if part.in_episode:
                result = part.finish(0, result)
        result.events = sorted_events(list(ep.events))
        result.scenario = loop.given[0]
        return result

    def record_episode(self, path: str | Path) -> Path:
        """Write the episode so far as a Rerun recording (`.rrd`, sim/outputs/recording/)."""
        return record_run(self.episode_result(), path)


def _shifted(report: ClearanceReport, start: float) -> ClearanceReport:
    """The report with its times on the episode's clock, which began at `start` on the
    loop's."""
    if start == 0.0:
        return report
    rows = [
        replace(
            c,
            t_s=rounded(c.t_s - start),
            window_s=(rounded(c.window_s[0] - start), rounded(c.window_s[1] - start)),
            first_below_s=None if c.first_below_s is None else rounded(c.first_below_s - start),
        )
        for c in report.clearances
    ]
    events = [replace(e, t_s=rounded(e.t_s - start)) for e in report.events]
    return replace(report, clearances=rows, events=events)
