"""PPO (stable-baselines3) learns the BlueROV2 Heavy's station keeping on the vector
environment, and is compared with the DP PID and the LQ with integral action on the same
episodes (docs/controllers.md, "The BlueROV2 Heavy's environment and a PPO example").

    pip install -e '.[rl]'
    python docs/examples/ppo_station_keeping.py            # about 6 minutes on 2 cores
    python docs/examples/ppo_station_keeping.py --timesteps 20000 --out /tmp/ppo

The task is scenarios/bluerov2_station_keeping_rl.toml: hold (5, 5) m at 1 m depth, heading
north, for 20 s in a 0.2 m/s current. Each of the NUM_ENVS vehicles of one vector environment
(`gymnasium.make_vec(..., vectorization_mode="vector_entry_point")`, one MuJoCo batch) starts
at its own offset from the station, drawn from SEED. The environment's actions are the eight
thrusts normalised to [-1, 1] on each thruster's range, its reward station keeping's
(sim/envs/reward.py). PPO sees features computed from the observation only (what the
instruments report and the commands): the position error in the body frame, the depth and
heading errors, the attitude, the velocities over the ground and through the water, the rates.

Training is deterministic given SEED (one torch thread, the CPU, seeded environments). The
evaluation runs EVAL_EPISODES episodes from their own offsets (drawn from EVAL_SEED), the same
for the trained policy, the DP PID and the LQ-I (the scenario's own controller as a policy:
`sim.envs.scenario_policy`, the controller type switched by `with_overrides`), and writes the
mean return and the position RMS of each as a table, `ppo_station_keeping.json` and
`ppo_station_keeping.png` (the learning curve and the position error over the episodes).
"""

from __future__ import annotations

import argparse
import json
import time
from pathlib import Path
from typing import Any

import gymnasium
import numpy as np

import sim.envs  # noqa: F401  (registers auvsim/Scenario-v0)
from sim.dynamics.kinematics import wrap_angle
from sim.envs import ENV_ID, scenario_policy
from sim.run.scenario import Scenario, load_scenario, with_overrides

ROOT = Path(__file__).resolve().parents[2]
SCENARIO = ROOT / "scenarios" / "bluerov2_station_keeping_rl.toml"
FIGURES = ROOT / "docs" / "figures"
# Decision: 8 vehicles in one batch: the environment's batch step is cheap per vehicle, and
# 8 x 256 = 2048 samples a rollout is PPO's usual batch.
NUM_ENVS = 8
SEED = 0
EVAL_SEED = 1
EVAL_EPISODES = 8
# Decision: start within 1 m of the station (north and east each uniform in [-1, 1] m): the
# DP controllers' settling is a few seconds of the 20 s episode, the walls 7 m away.
OFFSET_M = 1.0
# Decision: timesteps that keep the training within 10 minutes of wall time on this
# machine's two (shared) cores: measured 1320 steps/s in all (40960 steps in 31 s; the
# environment alone about 3000/s, PPO's updates the rest); 500k steps then trained in 355 s
# and 360 s (two runs, the same numbers), the whole example 6 min 8 s of wall time.
TIMESTEPS = 500_000
# Decision: PPO's usual settings for continuous control (stable-baselines3's defaults but
# n_steps and the initial spread): 256 steps per vehicle a rollout, exploring with a standard
# deviation of exp(-1) = 0.37 of each thruster's half range, not 1 (full-range noise on eight
# thrusters tumbles the vehicle before it learns anything).
PPO_SETTINGS: dict[str, Any] = {
    "n_steps": 256,
    "batch_size": 256,
    "n_epochs": 10,
    "learning_rate": 3e-4,
    "gamma": 0.99,
    "gae_lambda": 0.95,
    "policy_kwargs": {"log_std_init": -1.0, "net_arch": [64, 64]},
}
# The last part of an episode whose position RMS is the "held" column (s): after settling.
LATE_FROM_S = 10.0
CONTROLLERS = ("ppo", "dp_pid", "fossen_lq")


def offsets(seed: int, n: int) -> np.ndarray:
    """(n, 2) the vehicles' initial offsets (north, east) from the station (m)."""
    return np.random.default_rng(seed).uniform(-OFFSET_M, OFFSET_M, size=(n, 2))


def scenarios(base: Scenario, offs: np.ndarray, controller: str | None = None) -> list[Scenario]:
    """The base scenario once per offset, started there (and with that controller type)."""
    x0, y0 = base.initial.x_m, base.initial.y_m
    out = []
    for dx, dy in offs:
        tables: dict[str, Any] = {"initial": {"x_m": x0 + float(dx), "y_m": y0 + float(dy)}}
        if controller is not None:
            tables["controller"] = {"type": controller}
        out.append(with_overrides(base, tables))
    return out


def make_envs(scs: list[Scenario]) -> gymnasium.vector.VectorEnv:
    return gymnasium.make_vec(
        ENV_ID,
        num_envs=len(scs),
        vectorization_mode="vector_entry_point",
        scenario=scs,
        normalized_actions=True,
    )


class Features:
    """What PPO sees of an observation (N, M) of the environment: (N, len(NAMES)) floats."""

    NAMES = ("e_x", "e_y", "e_z", "e_psi", "phi", "theta", "u", "v", "w", "u_r", "v_r", "w_r")
    NAMES += ("p", "q", "r")

    def __init__(self, names: tuple[str, ...]) -> None:
        self.j = {name: i for i, name in enumerate(names)}

    def __call__(self, obs: np.ndarray) -> np.ndarray:
        c = {name: obs[:, i] for name, i in self.j.items()}
        psi = c["psi"]
        e_n, e_e = c["x"] - c["x_cmd"], c["y"] - c["y_cmd"]
        # The position error in the body frame: what the thrusters act along.
        e_x = np.cos(psi) * e_n + np.sin(psi) * e_e
        e_y = -np.sin(psi) * e_n + np.cos(psi) * e_e
        cols = [
            e_x,
            e_y,
            c["z"] - c["z_cmd"],
            wrap_angle(psi - c["psi_cmd"]),
            c["phi"],
            c["theta"],
            *(c[n] for n in ("u", "v", "w", "u_r", "v_r", "w_r", "p", "q", "r")),
        ]
        return np.column_stack(cols).astype(np.float32)


def sb3_vec_env(envs: gymnasium.vector.VectorEnv) -> Any:
    """The vector environment as a stable-baselines3 VecEnv. stable-baselines3 resets a
    vehicle in the step that ends its episode (handing the last observation over in
    `terminal_observation`); the environment does so at the next step. All episodes here last
    the same 20 s and start together, so they end together, and a `reset()` then is exact;
    where one ends early (a contact, a divergence), the others are cut there too, as
    truncated (PPO bootstraps their values), and all start again."""
    from gymnasium import spaces
    from stable_baselines3.common.vec_env import VecEnv

    inner = envs.unwrapped
    features = Features(inner.observation_names)
    n = envs.num_envs

    class Adapter(VecEnv):
        def __init__(self) -> None:
            self.render_mode = None
            box = spaces.Box(-np.inf, np.inf, (len(Features.NAMES),), np.float32)
            super().__init__(n, box, envs.single_action_space)
            self.episode_returns: list[tuple[int, float]] = []  # (timesteps, return)
            self.steps = 0
            self._ret = np.zeros(n)
            self._actions = np.zeros((n, envs.single_action_space.shape[0]))

        def reset(self) -> np.ndarray:
            seeds = [s for s in self._seeds if s is not None]
            obs, _ = envs.reset(seed=seeds if len(seeds) == n else None)
            self._reset_seeds()
            self._ret[:] = 0.0
            return features(obs)

        def step_async(self, actions: np.ndarray) -> None:
            self._actions = np.asarray(actions, dtype=np.float64)

        def step_wait(self) -> tuple[np.ndarray, np.ndarray, np.ndarray, list[dict]]:
            obs, reward, terminated, truncated, _ = envs.step(self._actions)
            self.steps += n
            self._ret += reward
            ended = terminated | truncated
            infos: list[dict] = [{} for _ in range(n)]
            if not ended.any():
                return features(obs), reward.astype(np.float32), ended, infos
            last = features(obs)
            for i in range(n):
                infos[i]["terminal_observation"] = last[i]
                infos[i]["TimeLimit.truncated"] = not bool(terminated[i])
                if ended[i]:
                    self.episode_returns.append((self.steps, float(self._ret[i])))
            first, _ = envs.reset()
            self._ret[:] = 0.0
            return features(first), reward.astype(np.float32), np.ones(n, dtype=bool), infos

        def close(self) -> None:
            envs.close()

        def get_attr(self, attr_name: str, indices: Any = None) -> list[Any]:
            return [getattr(self, attr_name, None)] * n

        def set_attr(self, attr_name: str, value: Any, indices: Any = None) -> None:
            setattr(self, attr_name, value)

        def env_method(self, method_name: str, *args: Any, indices: Any = None, **kw: Any):
            raise NotImplementedError(method_name)

        def env_is_wrapped(self, wrapper_class: type, indices: Any = None) -> list[bool]:
            return [False] * n

    return Adapter()


def train(timesteps: int, seed: int = SEED, num_envs: int = NUM_ENVS) -> tuple[Any, Any]:
    """PPO trained for `timesteps` on `num_envs` vehicles: (the model, its VecEnv)."""
    import torch
    from stable_baselines3 import PPO

    torch.set_num_threads(1)  # one thread: deterministic, and the machine's cores are shared
    base = load_scenario(SCENARIO)
    venv = sb3_vec_env(make_envs(scenarios(base, offsets(seed, num_envs))))
    settings = dict(PPO_SETTINGS)
    settings["n_steps"] = min(settings["n_steps"], max(timesteps // num_envs, 8))
    settings["batch_size"] = min(settings["batch_size"], settings["n_steps"] * num_envs)
    model = PPO("MlpPolicy", venv, seed=seed, device="cpu", verbose=0, **settings)
    model.learn(total_timesteps=timesteps)
    return model, venv


def evaluate(policy_name: str, model: Any = None) -> dict[str, Any]:
    """One episode from each evaluation offset under a controller: the returns, the position
    errors (EVAL_EPISODES, samples + 1) of every sample (m), the depth and heading errors'
    RMS, and what it asks of the thrusters: the effort term's mean (f / f_scale)^2 and the
    mean change of a thrust from one sample to the next (N)."""
    base = load_scenario(SCENARIO)
    controller = None if policy_name == "ppo" else policy_name
    envs = make_envs(scenarios(base, offsets(EVAL_SEED, EVAL_EPISODES), controller))
    inner = envs.unwrapped
    features = Features(inner.observation_names)
    act = scenario_policy(envs) if model is None else None
    obs, info = envs.reset(seed=EVAL_SEED)
    j = inner.observation_names.index
    station = obs[:, [j("x_cmd"), j("y_cmd")]].copy()
    z_cmd, psi_cmd = obs[:, j("z_cmd")].copy(), obs[:, j("psi_cmd")].copy()
    scale = inner.episodes.n_scale  # (N, K) each thruster's larger |limit| (N)

    def error(info: dict) -> np.ndarray:
        xy = np.column_stack([info["state"]["x"], info["state"]["y"]])
        return np.hypot(*(xy - station).T)

    t = [np.array(info["state"]["t"])]
    errors = [error(info)]
    depth, heading, thrusts = [], [], []
    returns = np.zeros(EVAL_EPISODES)
    alive = np.ones(EVAL_EPISODES, dtype=bool)  # the episode has not ended
    while alive.any():
        if model is not None:
            action, _ = model.predict(features(obs), deterministic=True)
        else:
            action = act(obs, info)
        obs, reward, terminated, truncated, info = envs.step(action)
        returns += np.where(alive, reward, 0.0)
        errors.append(np.where(alive, error(info), np.nan))
        depth.append(np.where(alive, info["state"]["z"] - z_cmd, np.nan))
        heading.append(np.where(alive, wrap_angle(info["state"]["psi"] - psi_cmd), np.nan))
        held = inner.episodes.n_held  # the thrusts the step held (N), clipped to range
        thrusts.append(np.where(alive[:, None], held, np.nan))
        t.append(np.array(info["state"]["t"]))
        alive &= ~(terminated | truncated)
    envs.close()
    e = np.array(errors).T  # (episodes, samples + 1)
    times = np.array(t)[:, 0]
    late = times >= LATE_FROM_S
    f = np.array(thrusts)  # (samples, episodes, K)
    return {
        "depth_rms_m": float(np.sqrt(np.nanmean(np.array(depth) ** 2))),
        "heading_rms_deg": float(np.degrees(np.sqrt(np.nanmean(np.array(heading) ** 2)))),
        "effort": float(np.nanmean((f / scale) ** 2)),
        "thrust_change_N": float(np.nanmean(np.abs(np.diff(f, axis=0)))),
        "returns": returns,
        "errors": e,
        "t": times,
        "mean_return": float(returns.mean()),
        "position_rms_m": float(np.sqrt(np.nanmean(e**2))),
        "position_rms_late_m": float(np.sqrt(np.nanmean(e[:, late] ** 2))),
        "ended_early": int(np.isnan(e[:, -1]).sum()),
    }


def learning_curve(venv: Any, num_envs: int = NUM_ENVS) -> np.ndarray:
    """(rollouts, 2) timesteps and the mean return of the episodes that ended in each span of
    one rollout's steps."""
    if not venv.episode_returns:
        return np.zeros((0, 2))
    done = np.array(venv.episode_returns)
    span = PPO_SETTINGS["n_steps"] * num_envs
    bins = np.ceil(done[:, 0] / span).astype(int)
    return np.array([[b * span, done[bins == b, 1].mean()] for b in np.unique(bins)])


def figure(curve: np.ndarray, results: dict[str, dict], path: Path) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, (a, b) = plt.subplots(1, 2, figsize=(11, 4), layout="constrained")
    a.plot(curve[:, 0], curve[:, 1], color="C0")
    a.set_xlabel("training timesteps")
    a.set_ylabel("mean episode return")
    a.set_title("PPO learning curve (20 s episodes)")
    a.grid(alpha=0.3)
    labels = {"ppo": "PPO", "dp_pid": "DP PID", "fossen_lq": "LQ-I"}
    for i, name in enumerate(CONTROLLERS):
        r = results[name]
        b.plot(r["t"], np.nanmean(r["errors"], axis=0), color=f"C{i}", label=labels[name])
        b.fill_between(
            r["t"], np.nanmin(r["errors"], axis=0), np.nanmax(r["errors"], axis=0),
            color=f"C{i}", alpha=0.15,
        )  # fmt: skip
    b.set_xlabel("time in the episode (s)")
    b.set_ylabel("distance from the station (m)")
    b.set_title(f"evaluation: mean and range over {EVAL_EPISODES} episodes")
    b.grid(alpha=0.3)
    b.legend()
    fig.savefig(path, dpi=110)
    plt.close(fig)


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--timesteps", type=int, default=TIMESTEPS)
    parser.add_argument("--out", type=Path, default=FIGURES)
    args = parser.parse_args(argv)
    t0 = time.perf_counter()
    model, venv = train(args.timesteps)
    train_s = time.perf_counter() - t0
    curve = learning_curve(venv)
    results = {name: evaluate(name, model if name == "ppo" else None) for name in CONTROLLERS}
    print(f"PPO: {args.timesteps} timesteps in {train_s:.0f} s of wall time")
    head = ("mean return", "position RMS m", "10-20 s m", "depth RMS m", "heading RMS deg")
    head += ("effort", "|dT| N")
    print(f"{'controller':<11}" + "".join(f"{h:>16}" for h in head))
    for name in CONTROLLERS:
        r = results[name]
        cols = (r["mean_return"], r["position_rms_m"], r["position_rms_late_m"])
        cols += (r["depth_rms_m"], r["heading_rms_deg"], r["effort"], r["thrust_change_N"])
        print(f"{name:<11}" + "".join(f"{c:>16.4f}" for c in cols))
    args.out.mkdir(parents=True, exist_ok=True)
    summary = {
        "scenario": SCENARIO.relative_to(ROOT).as_posix(),
        "timesteps": args.timesteps,
        "train_wall_time_s": round(train_s, 1),
        "seed": SEED,
        "num_envs": NUM_ENVS,
        "ppo_settings": PPO_SETTINGS,
        "eval_seed": EVAL_SEED,
        "eval_offsets_m": offsets(EVAL_SEED, EVAL_EPISODES).round(6).tolist(),
        "controllers": {
            name: {
                "mean_return": round(r["mean_return"], 4),
                "returns": r["returns"].round(4).tolist(),
                "position_rms_m": round(r["position_rms_m"], 6),
                "position_rms_10_20_s_m": round(r["position_rms_late_m"], 6),
                "depth_rms_m": round(r["depth_rms_m"], 6),
                "heading_rms_deg": round(r["heading_rms_deg"], 6),
                "effort_mean_f_over_f_scale_squared": round(r["effort"], 6),
                "thrust_change_per_sample_N": round(r["thrust_change_N"], 6),
                "episodes_ended_early": r["ended_early"],
            }
            for name, r in results.items()
        },
        "learning_curve": curve.round(4).tolist(),
    }
    (args.out / "ppo_station_keeping.json").write_text(json.dumps(summary, indent=2) + "\n")
    figure(curve, results, args.out / "ppo_station_keeping.png")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
