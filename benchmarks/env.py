"""Throughput of the Gymnasium environments (sim/envs) against `run_batch` doing the same work:
N vehicles, one episode of the tank test's first `--duration` seconds each.

    python benchmarks/env.py [--sizes 1,16,64,1024] [--duration 10] [--repeat 5]

Rows, for each N in `--sizes` (the scenarios of benchmarks/batch.py's physics rows: N tank
tests, LQ servo, each started 0.01 deg of heading from the next):

- `run_batch N=...`: the baseline, one `run_batch` of the N scenarios (set-up included).
- `vector env, scenario policy`: `gymnasium.make_vec(..., vectorization_mode=
  "vector_entry_point")` of the same N scenarios, `reset()`, then one episode of steps under
  `sim.envs.scenario_policy` (the same LQ on the same loop): the same physics, controller and
  trajectories as the baseline, plus what an environment adds (observations, true states,
  rewards, termination, infos). Set-up included. Its ratio to the baseline is issue 20's figure
  (the goal: >= 0.8x).
- `vector env, fixed action`: the same, every propeller held at 2.6 rev/s by the caller (no
  controller): the environment's own cost without the LQ's.
- `env (gymnasium.make), scenario policy` (N = 1 only): the one-vehicle env, wrapped as
  `gymnasium.make` wraps it (order enforcing, the passive checker).

Three rates, each from the wall time, each of a different step:

- `env steps/s`: environment transitions, one per vehicle and control sample (0.1 s): N per
  `step` call, what a learning library counts as its timesteps (stable-baselines3's
  `total_timesteps`, its fps). The figure to compare with an RL training's.
- `step calls/s`: `step` calls of the whole batch (each advances all N vehicles one sample).
- `vehicle-steps/s`: physics steps (dt = 0.01 s, ten per sample) of one vehicle, as
  benchmarks/batch.py and the README's physics tables count them.
 `x run_batch` is the row's throughput over the baseline's, from the wall time and, beside
it, from the process's CPU time (all its threads), which a machine busy with other work moves
less. Each figure is the best of `--repeat` runs (one for N > 64), the rows of one N run in
turn. Prints a table; asserts nothing (not a test).
"""

from __future__ import annotations

import argparse
import time
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path

import gymnasium
import numpy as np

import sim.envs
from sim.envs import scenario_policy
from sim.run.runner import run_batch
from sim.run.scenario import Scenario, parse_scenario

ROOT = Path(__file__).resolve().parent.parent
TANK_TEST = ROOT / "scenarios" / "tank_test.toml"


def _scenario(duration_s: float, i: int) -> Scenario:
    """benchmarks/batch.py's: the tank test's first seconds, its first command only; its
    surface margin off, so that no episode ends at the awash start (a run does not stop at a
    broken margin, an episode does: the two would not do the same work)."""
    data = {
        "extends": str(TANK_TEST),
        "name": f"bench_{i}",
        "commands": [{"t_s": 0.0, "speed_mps": 1.0, "depth_m": 0.5, "heading_deg": 60.0}],
        "paper_checks": [],
        "checks": {"surface_from_s": 0.0, "surface_m": -1.0},
        "initial": {"psi_deg": 70.0 + 0.01 * i},
        "run": {"duration_s": duration_s},
    }
    return parse_scenario(data, TANK_TEST.parent / f"bench_{i}.toml")


@dataclass
class Row:
    name: str
    n: int
    samples: int
    substeps: int
    wall_s: float
    cpu_s: float
    baseline: tuple[float, float] | None = None  # the baseline's wall and CPU time

    def line(self) -> str:
        vehicle_steps = self.n * self.samples * self.substeps / self.wall_s
        env_steps = self.n * self.samples / self.wall_s
        calls = self.samples / self.wall_s
        ratio = ""
        if self.baseline is not None:
            wall, cpu = self.baseline
            ratio = f"{wall / self.wall_s:.2f}x (CPU {cpu / self.cpu_s:.2f}x)"
        return (
            f"{self.name:<42} {self.n:>5} {env_steps:>12,.0f} {calls:>13,.1f} "
            f"{vehicle_steps:>16,.0f} {self.wall_s:>9.3f} {self.cpu_s:>8.3f}  {ratio}"
        )


def _run_batch(scenarios: list[Scenario]) -> None:
    run_batch(scenarios)


def _vector(scenarios: list[Scenario], *, policy: bool) -> None:
    envs = gymnasium.make_vec(
        sim.envs.ENV_ID,
        num_envs=len(scenarios),
        vectorization_mode="vector_entry_point",
        scenario=scenarios,
    )
    steps = scenarios[0].run.samples
    obs, info = envs.reset()
    act = scenario_policy(envs) if policy else None
    fixed = np.full((len(scenarios), 4), 2.6, dtype=np.float32)
    for k in range(steps):
        obs, _, terminated, truncated, info = envs.step(
            act(obs, info) if act is not None else fixed
        )
        if terminated.any() or (truncated.any() and k < steps - 1):
            raise RuntimeError("an episode ended early: not the baseline's work")
    envs.close()


def _single(scenarios: list[Scenario]) -> None:
    env = gymnasium.make(sim.envs.ENV_ID, scenario=scenarios[0])
    act = scenario_policy(env)
    obs, info = env.reset()
    for _ in range(scenarios[0].run.samples):
        obs, _, terminated, _, info = env.step(act(obs, info))
        if terminated:
            raise RuntimeError("the episode ended early: not the baseline's work")
    env.close()


def _timed(fn: Callable[[], None]) -> tuple[float, float]:
    """(wall, CPU) seconds of one call."""
    wall, cpu = time.perf_counter(), time.process_time()
    fn()
    return time.perf_counter() - wall, time.process_time() - cpu


def rows_for(n: int, duration_s: float, repeat: int) -> list[Row]:
    scenarios = [_scenario(duration_s, i) for i in range(n)]
    samples, substeps = scenarios[0].run.samples, scenarios[0].run.substeps
    cases: list[tuple[str, Callable[[], None]]] = [
        (f"run_batch N={n} (baseline)", lambda: _run_batch(scenarios)),
        ("  vector env, scenario policy", lambda: _vector(scenarios, policy=True)),
        ("  vector env, fixed action", lambda: _vector(scenarios, policy=False)),
    ]
    if n == 1:
        cases.append(("  env (gymnasium.make), scenario policy", lambda: _single(scenarios)))
    _vector(scenarios[:1], policy=True)  # warm: the design cache, imports
    best = {name: (float("inf"), float("inf")) for name, _ in cases}
    for _ in range(repeat):  # in turn, so that a busy moment costs every row alike
        for name, fn in cases:
            wall, cpu = _timed(fn)
            best[name] = (min(best[name][0], wall), min(best[name][1], cpu))
    baseline = best[cases[0][0]]
    return [
        Row(name, n, samples, substeps, wall, cpu, None if k == 0 else baseline)
        for k, (name, (wall, cpu)) in enumerate(best.items())
    ]


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--sizes", default="1,16,64,1024", help="batch sizes N")
    ap.add_argument("--duration", type=float, default=10.0, help="simulated seconds per episode")
    ap.add_argument("--repeat", type=int, default=5, help="runs per figure (1 for N > 64)")
    args = ap.parse_args()
    sizes = [int(s) for s in args.sizes.split(",") if s]
    print(f"tank test, {args.duration:g} s episodes, dt = 0.01 s, control 0.1 s")
    print(
        f"{'row':<42} {'N':>5} {'env steps/s':>12} {'step calls/s':>13} "
        f"{'vehicle-steps/s':>16} {'wall (s)':>9} {'CPU (s)':>8}  x run_batch"
    )
    for n in sizes:
        for row in rows_for(n, args.duration, args.repeat if n <= 64 else 1):
            print(row.line(), flush=True)


if __name__ == "__main__":
    main()
