"""Cost of one physics step and of the whole tank test, side by side.

    python benchmarks/step_cost.py [--steps 2000] [--repeats 7]

Per step: a raw `mj_step` of the vehicle's MJCF with no force law (the plugin removed), the
native plugin (plain `mj_step`, the law at every RK4 stage in C), and the Python path
(`AUVPhysics`, the law injected by the control callback). All three step from the same state
under the same commands, in a Python loop of `mj_step` calls, so the loop's own overhead is in
every column. Then the section-5 tank test in-process (`run_scenario`, plugin path, its LQ
designs already cached), against the cost of its 4500 raw steps, and `auvsim run
scenarios/tank_test.toml --no-rrd` as a process beside `python -c "import mujoco"`. Medians
over interleaved repeats. Not a test: nothing is asserted.
"""

from __future__ import annotations

import argparse
import compileall
import os
import resource
import statistics
import subprocess
import sys
import tempfile
import time
from collections.abc import Callable
from pathlib import Path

import mujoco
import numpy as np

from sim.api import load_scenario, run_scenario
from sim.dynamics.vehicle import load_vehicle
from sim.world import frames, plugin
from sim.world.python_physics import AUVPhysics

ROOT = Path(__file__).resolve().parent.parent
_ETA0 = np.array([0.0, 0.0, 1.0, 0.1, 0.05, 1.0])
_NU0 = np.array([1.0, 0.05, 0.02, 0.01, 0.02, 0.03])
_N0 = np.array([5.2, 4.0, 3.0, 2.0])


def _time_steps(step: Callable[[int], None], n: int) -> float:
    t0 = time.perf_counter()
    step(n)
    return (time.perf_counter() - t0) / n * 1e6


def _reset_native(m: mujoco.MjModel, d: mujoco.MjData) -> None:
    """The state `AUVPhysics.set_state(_ETA0, _NU0, n=_N0)` sets, on a plain model."""
    mujoco.mj_resetData(m, d)
    d.qpos[:7] = frames.qpos_from_eta(_ETA0)
    R = np.empty(9)
    mujoco.mju_quat2Mat(R, d.qpos[3:7])
    d.qvel[:6] = frames.qvel_from_nu(_NU0, R.reshape(3, 3))
    d.ctrl[:] = _N0
    mujoco.mj_forward(m, d)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--steps", type=int, default=2000)
    ap.add_argument("--repeats", type=int, default=7)
    args = ap.parse_args()

    xml = ROOT / "models" / "dusauv.xml"
    vehicle = load_vehicle(ROOT / "models" / "dusauv.toml")
    python = AUVPhysics.from_files(xml, vehicle)
    raw_m = plugin.build_model(xml, vehicle.params, plugin=False)
    native_m = plugin.build_model(xml, vehicle.params)
    raw_d, native_d = mujoco.MjData(raw_m), mujoco.MjData(native_m)

    def stepper(m: mujoco.MjModel, d: mujoco.MjData) -> Callable[[int], None]:
        def steps(n: int) -> None:
            for _ in range(n):
                mujoco.mj_step(m, d)

        return steps

    runs = {
        "raw mj_step (no force law)": (
            lambda: _reset_native(raw_m, raw_d),
            stepper(raw_m, raw_d),
        ),
        "native plugin (mj_step)": (
            lambda: _reset_native(native_m, native_d),
            stepper(native_m, native_d),
        ),
        "Python path (AUVPhysics)": (
            lambda: python.set_state(_ETA0, _NU0, n=_N0),
            python.step,
        ),
    }
    times: dict[str, list[float]] = {name: [] for name in runs}
    for _ in range(args.repeats):
        for name, (reset, step) in runs.items():
            reset()
            times[name].append(_time_steps(step, args.steps))
    med = {name: statistics.median(t) for name, t in times.items()}
    raw = med["raw mj_step (no force law)"]
    rss_mib = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024
    print(
        f"integrator RK4, dt = {native_m.opt.timestep} s, {args.steps} steps x "
        f"{args.repeats} interleaved repeats (medians)"
    )
    print(f"{'':30s} {'us/step':>9s} {'x raw':>7s} {'real time':>10s}")
    for name, us in med.items():
        rtf = native_m.opt.timestep * 1e6 / us
        print(f"{name:30s} {us:9.1f} {us / raw:7.2f} {rtf:9.0f}x")
    print(f"peak RSS {rss_mib:.1f} MiB")
    _whole_runs(raw, args.repeats)


def median_times(jobs: dict[str, Callable[[], object]], repeats: int) -> dict[str, float]:
    """Each job's median wall time over `repeats` rounds, the jobs interleaved in each round
    so that a machine's drift touches them alike."""
    times: dict[str, list[float]] = {name: [] for name in jobs}
    for _ in range(repeats):
        for name, job in jobs.items():
            t0 = time.perf_counter()
            job()
            times[name].append(time.perf_counter() - t0)
    return {name: statistics.median(t) for name, t in times.items()}


def write_bytecode() -> None:
    """The package's bytecode written, as any Python writes it on a first import: where
    PYTHONDONTWRITEBYTECODE is set (this project's sandbox sets it) every process would
    otherwise compile the package's sources again, 0.2 s of each start-up that a user's
    second run does not pay."""
    for folder in ("sim", "controllers"):
        compileall.compile_dir(ROOT / folder, quiet=1)
    if os.environ.get("PYTHONDONTWRITEBYTECODE"):
        print("PYTHONDONTWRITEBYTECODE is set: the package's bytecode written once beforehand")


def _whole_runs(raw_us: float, repeats: int) -> None:
    """The in-process tank test and the CLI process, medians of interleaved repeats."""
    write_bytecode()
    scenario = load_scenario(ROOT / "scenarios" / "tank_test.toml")
    run_scenario(scenario)  # designs cached, library loaded: the steady state of a session
    steps = scenario.run.samples * scenario.run.substeps
    cli = [sys.executable, "-m", "sim.cli", "run", str(ROOT / "scenarios" / "tank_test.toml")]
    with tempfile.TemporaryDirectory() as tmp:
        cli += ["--no-rrd", "--out", str(Path(tmp) / "run")]
        jobs = {
            "tank test in-process": lambda: run_scenario(scenario),
            "auvsim run tank_test --no-rrd": lambda: subprocess.run(
                cli, check=True, capture_output=True
            ),
            'python -c "import mujoco"': lambda: subprocess.run(
                [sys.executable, "-c", "import mujoco"], check=True
            ),
        }
        med = median_times(jobs, repeats)
    raw_s = raw_us * 1e-6 * steps
    tank = med["tank test in-process"]
    duration = scenario.run.duration_s
    print(f"\nthe tank test ({duration:g} s, {steps} steps), {repeats} interleaved repeats:")
    print(f"{'':34s} {'s':>8s}")
    print(f"{'its raw steps (' + str(steps) + ' x raw mj_step)':34s} {raw_s:8.3f}")
    print(
        f"{'tank test in-process':34s} {tank:8.3f}  {tank / raw_s:5.2f}x raw, "
        f"{duration / tank:5.0f}x real time"
    )
    for name in ("auvsim run tank_test --no-rrd", 'python -c "import mujoco"'):
        print(f"{name:34s} {med[name]:8.3f}")


if __name__ == "__main__":
    main()
