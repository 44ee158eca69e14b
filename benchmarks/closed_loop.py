"""What the closed loop costs against what its physics costs: every figure of the README's
performance table, as ratios measured side by side in one run.

    python benchmarks/closed_loop.py [--repeats 5] [--sizes 64,1024] [--batch-duration 10]

Figures (medians of interleaved repeats; the goal of each beside it):

1. the tank test in-process (`run_scenario`, designs cached) / its raw MuJoCo steps (the same
   number of `mj_step` calls on the scene without the force law), goal <= 2;
2. the LQG tank test (paper-grade instruments, Kalman filter) / the plain one, in-process,
   goal <= 1.3;
3. `auvsim run scenarios/tank_fault.toml` / `auvsim run scenarios/tank_test.toml`, both
   `--no-rrd`, as processes (the design cache warm, as on a second run), goal <= 1.3;
4. closed-loop `run_batch` throughput / the plugin's open-loop `Batch.rollout` of the same
   scene, for each N of --sizes (the goal, >= 0.9, is the issue's for N = 64 and 1024);
5. the Gymnasium vector environment under the scenario's own policy / `run_batch` doing the
   same work (benchmarks/env.py), same N, goal >= 0.8;
6. `auvsim run scenarios/tank_test.toml --no-rrd` / `python -c "import mujoco, numpy"`, as
   processes, goal <= 3.

Not a test: nothing is asserted; the README quotes what it prints.
"""

from __future__ import annotations

import argparse
import subprocess
import sys
import tempfile
import time
from collections.abc import Callable
from pathlib import Path

import mujoco

from sim.api import load_scenario, run_scenario
from sim.run.runner import run_batch
from sim.run.setup import load_surface_for, load_vehicle_for, scene_with_plugin

ROOT = Path(__file__).resolve().parent.parent
SCENARIOS = ROOT / "scenarios"
sys.path.insert(0, str(Path(__file__).resolve().parent))
from batch import _open_loop, _scenario  # noqa: E402  (sibling scripts, not a package)
from env import rows_for as env_rows  # noqa: E402
from step_cost import median_times, write_bytecode  # noqa: E402

GOALS = {
    "tank test in-process / its raw steps": ("<=", 2.0),
    "LQG tank test / plain tank test, in-process": ("<=", 1.3),
    "tank_fault / tank_test, as processes": ("<=", 1.3),
    "auvsim run --no-rrd / import mujoco, numpy": ("<=", 3.0),
}


def _raw_steps(scenario_path: Path) -> tuple[Callable[[], None], int]:
    """The scenario's scene without the force law, stepped as many times as the run steps."""
    scenario = load_scenario(scenario_path)
    vehicle = load_vehicle_for(scenario)
    spec = scene_with_plugin(scenario, vehicle, load_surface_for(scenario))
    for p in list(spec.plugins):
        spec.delete(p)
    model = spec.compile()
    model.opt.gravity[:] = 0.0  # weightless: no buoyancy holds it up without the law
    data = mujoco.MjData(model)
    steps = scenario.run.samples * scenario.run.substeps

    def job() -> None:
        mujoco.mj_resetData(model, data)
        data.qvel[0] = 1.0
        for _ in range(steps):
            mujoco.mj_step(model, data)

    return job, steps


def _cli(scenario: str, out: Path) -> list[str]:
    return [sys.executable, "-m", "sim.cli", "run", str(SCENARIOS / scenario), "--no-rrd",
            "--out", str(out)]  # fmt: skip


def single_run_figures(repeats: int) -> dict[str, float]:
    write_bytecode()
    plain = load_scenario(SCENARIOS / "tank_test.toml")
    lqg = load_scenario(SCENARIOS / "tank_test_noisy.toml")
    run_scenario(plain), run_scenario(lqg)  # designs cached, library loaded: a session's state
    raw, _ = _raw_steps(SCENARIOS / "tank_test.toml")
    with tempfile.TemporaryDirectory() as tmp:
        work = Path(tmp)
        for name in ("tank_test.toml", "tank_fault.toml"):  # warm the design cache
            subprocess.run(_cli(name, work / "warm"), check=True, capture_output=True)
        med = median_times(
            {
                "raw": raw,
                "plain": lambda: run_scenario(plain),
                "lqg": lambda: run_scenario(lqg),
                "cli plain": lambda: subprocess.run(
                    _cli("tank_test.toml", work / "a"), check=True, capture_output=True
                ),
                "cli fault": lambda: subprocess.run(
                    _cli("tank_fault.toml", work / "b"), check=True, capture_output=True
                ),
                "import": lambda: subprocess.run(
                    [sys.executable, "-c", "import mujoco, numpy"], check=True
                ),
            },
            repeats,
        )
    print("single runs (s, medians):", ", ".join(f"{k} {v:.3f}" for k, v in med.items()))
    return {
        "tank test in-process / its raw steps": med["plain"] / med["raw"],
        "LQG tank test / plain tank test, in-process": med["lqg"] / med["plain"],
        "tank_fault / tank_test, as processes": med["cli fault"] / med["cli plain"],
        "auvsim run --no-rrd / import mujoco, numpy": med["cli plain"] / med["import"],
    }


def _env_ratio(n: int, duration_s: float) -> float:
    """The vector environment under the scenario's own policy against `run_batch` doing the
    same work (benchmarks/env.py's rows): throughput ratio, wall clock."""
    rows = env_rows(n, duration_s, 1)
    base = next(r for r in rows if r.baseline is None)
    env = next(r for r in rows if r.name.strip() == "vector env, scenario policy")
    return base.wall_s / env.wall_s


def batch_figures(sizes: list[int], duration_s: float) -> dict[str, float]:
    out = {}
    for n in sizes:
        scenarios = [_scenario(duration_s, i) for i in range(n)]
        steps = round(duration_s / scenarios[0].run.dt_s)
        t0 = time.perf_counter()
        run_batch(scenarios)
        closed = n * steps / (time.perf_counter() - t0)
        row = _open_loop(scenarios[0], n, steps, with_plugin=True)
        open_loop = row.vehicle_steps / row.wall_s
        out[f"run_batch / open-loop rollout, N = {n}"] = closed / open_loop
        GOALS[f"run_batch / open-loop rollout, N = {n}"] = (">=", 0.9)
        out[f"vector env / run_batch, N = {n}"] = _env_ratio(n, duration_s)
        GOALS[f"vector env / run_batch, N = {n}"] = (">=", 0.8)
    return out


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--repeats", type=int, default=5)
    ap.add_argument("--sizes", default="1,64,1024")
    ap.add_argument("--batch-duration", type=float, default=10.0)
    args = ap.parse_args()
    figures = single_run_figures(args.repeats)
    figures.update(batch_figures([int(s) for s in args.sizes.split(",")], args.batch_duration))
    print(f"\n{'figure':<48} {'ratio':>7} {'goal':>8}  met")
    for name, ratio in figures.items():
        op, goal = GOALS[name]
        met = ratio <= goal if op == "<=" else ratio >= goal
        print(
            f"{name:<48} {ratio:7.2f} {op + ' ' + format(goal, 'g'):>8}  {'yes' if met else 'NO'}"
        )


if __name__ == "__main__":
    main()
