"""The REMUS 100 against Fossen's PythonVehicleSimulator (PVS) on the same vehicle and the same
manoeuvre, side by side in one process: wall time per simulated second at matched accuracy
(issue 27, "Speed on the same vehicle and manoeuvre").

    PVS_PATH=/tmp/pvs python benchmarks/pvs_compare.py [--manoeuvre autopilot|steps] [--repeats 3]

Where PVS is not present (PVS_PATH unset, or no `python_vehicle_simulator` under it) the script
says how to get it and exits 0; it never installs or copies PVS.

- The manoeuvre: main.py's case 9 (`autopilot`: depth 30 m, heading 50 deg, 1525 rpm, a
  0.5 m/s current towards 170 deg; scenarios/remus100_autopilot.toml) or PVS's `stepInput`
  (`steps`: scenarios/remus100_steps.toml), 200 s from rest.
- The reference both are measured against: PVS's runs at 0.001 s and 0.0005 s
  (tests/fixtures/pvs/remus100_steps.npz and remus100_autopilot.npz, made by tests/fixtures/pvs/
  generate_remus100.py) extrapolated to h -> 0 (2 PVS(0.0005) - PVS(0.001), Richardson; the
  finest run alone is up to 9 mm off it), on their 0.1 s grid. The accuracy of a run is its
  largest position error over the run, max_t |p - p_ref| (m, the NED position of the body
  origin).
- PVS: its own calls in mainLoop.simulate's order (the control law, `dynamics`, then
  `gnc.attitudeEuler`) at each step h of `--pvs-steps`, without simulate's table, which
  grows by np.vstack every step (quadratic in the steps: at 0.02 s its 10 000 samples cost
  more than the dynamics). This is the fastest PVS can run the manoeuvre; simulate() itself
  is timed once beside it.
- Ours: `run_scenario` of the scenario at each of `--our-steps` (the physics step; for the
  autopilot its sample time too, for the open loop its control sample where it is 0.1 s or
  more), on the plugin path, its set-up included; and `run_batch` of
  64 of them (one `mujoco.batch` model, 2 threads), per vehicle.
- Matched accuracy: for each PVS step, the cheapest of our runs whose error is at most PVS's
  at that step; the speed-up is PVS's wall per simulated second over ours. Medians of
  `--repeats` interleaved repeats.

Prints a table; asserts nothing (not a test).
"""

from __future__ import annotations

import argparse
import os
import statistics
import sys
import time
from pathlib import Path
from types import ModuleType
from typing import Any

import numpy as np

from sim.api import run_scenario
from sim.run.runner import run_batch
from sim.run.scenario import Scenario, load_scenario, with_overrides

# PVS found and imported as its fixtures' generator does (a script beside the fixtures, not a
# package): one copy of both.
sys.path.insert(0, str(Path(__file__).resolve().parent.parent / "tests" / "fixtures" / "pvs"))
from generate_remus100 import find_pvs, import_pvs

ROOT = Path(__file__).resolve().parent.parent
FIXTURES = ROOT / "tests" / "fixtures" / "pvs"
SCENARIOS = {"autopilot": "remus100_autopilot.toml", "steps": "remus100_steps.toml"}
GET_PVS = (
    "PVS is not present: git clone https://github.com/cybergalactic/PythonVehicleSimulator "
    "/tmp/pvs, then PVS_PATH=/tmp/pvs python benchmarks/pvs_compare.py"
)
# main.py's case 9 and stepInput (PVS main.py line 68; remus100.py lines 402-424).
AUTOPILOT_ARGS = ("depthHeadingAutopilot", 30, 50, 1525, 0.5, 170)
DURATION_S = 200.0
GRID_S = 0.1
BATCH = 64
# scenarios/remus100_steps.toml's control sample (s): its steps fall on it.
OPEN_LOOP_SAMPLE_S = 0.1
# Our steps tried by default (s): the autopilot's sample is its step; the open loop's step
# divides its 0.1 s sample or is a whole multiple of it.
OUR_STEPS = {"autopilot": "0.05,0.04,0.025,0.02", "steps": "0.2,0.1,0.05,0.02"}


def reference(manoeuvre: str) -> tuple[np.ndarray, np.ndarray]:
    """PVS's converged solution: (grid times, NED positions (T, 3)), the Richardson
    extrapolation 2 PVS(0.0005) - PVS(0.001) of its two finest runs (first order: this
    cancels their error's leading term, which for the finest run alone is up to 9 mm)."""
    with np.load(FIXTURES / f"remus100_{manoeuvre}.npz") as f:
        return f["time"], 2.0 * f["eta"][1][:, :3] - f["eta"][0][:, :3]


def pvs_run(pvs: dict[str, ModuleType], manoeuvre: str, h: float) -> tuple[float, np.ndarray]:
    """(wall s, positions on the grid) of PVS at step h, its calls in simulate()'s order."""
    cls = pvs["remus100"].remus100
    vehicle = cls(*AUTOPILOT_ARGS) if manoeuvre == "autopilot" else cls()
    attitude = pvs["gnc"].attitudeEuler
    auto = manoeuvre == "autopilot"
    samples, every = round(DURATION_S / h), round(GRID_S / h)
    eta = np.zeros(6)
    nu, u_actual = vehicle.nu, vehicle.u_actual
    kept = []
    started = time.perf_counter()
    for i in range(samples + 1):
        t = i * h
        u = vehicle.depthHeadingAutopilot(eta, nu, h) if auto else vehicle.stepInput(t)
        if i % every == 0:
            kept.append(eta[:3].copy())
        nu, u_actual = vehicle.dynamics(eta, nu, u_actual, u, h)
        eta = attitude(eta, nu, h)
    return time.perf_counter() - started, np.array(kept)


def pvs_simulate(pvs: dict[str, ModuleType], manoeuvre: str, h: float) -> float:
    """Wall s of PVS's own mainLoop.simulate (its growing table included)."""
    cls = pvs["remus100"].remus100
    vehicle = cls(*AUTOPILOT_ARGS) if manoeuvre == "autopilot" else cls()
    started = time.perf_counter()
    pvs["mainLoop"].simulate(round(DURATION_S / h), h, vehicle)
    return time.perf_counter() - started


def our_scenario(manoeuvre: str, h: float) -> Scenario:
    sc = load_scenario(ROOT / "scenarios" / SCENARIOS[manoeuvre])
    run: dict[str, Any] = {"dt_s": h, "physics": "plugin"}
    # The autopilot runs at its sample time h; the open loop's steps (at 0, 50 and 100 s) hold
    # over control samples of h, or of its 0.1 s when h is finer.
    if manoeuvre == "autopilot" or h >= OPEN_LOOP_SAMPLE_S:
        run["control_dt_s"] = h
    return with_overrides(sc, {"run": run})


def positions(result: Any, grid: np.ndarray) -> np.ndarray:
    t = result.column("t")
    idx = np.searchsorted(t, grid - 1e-9)
    return np.column_stack([result.column(c)[idx] for c in ("x", "y", "z")])


def error_m(p: np.ndarray, ref: np.ndarray) -> float:
    return float(np.linalg.norm(p - ref, axis=1).max())


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--manoeuvre", choices=sorted(SCENARIOS), default="autopilot")
    parser.add_argument("--pvs-steps", default="0.02,0.01,0.005")
    parser.add_argument(
        "--our-steps",
        default=None,
        help="our physics steps (s), comma-separated; default: "
        + "; ".join(f"{m}: {v}" for m, v in OUR_STEPS.items()),
    )
    parser.add_argument("--repeats", type=int, default=3)
    parser.add_argument("--no-batch", action="store_true")
    args = parser.parse_args()
    src = find_pvs(os.environ.get("PVS_PATH"))
    if src is None:
        print(GET_PVS)
        return 0
    pvs = import_pvs(src)
    grid, ref = reference(args.manoeuvre)
    pvs_steps = [float(x) for x in args.pvs_steps.split(",")]
    our_steps = [float(x) for x in (args.our_steps or OUR_STEPS[args.manoeuvre]).split(",")]
    walls: dict[tuple[str, float], list[float]] = {}
    errors: dict[tuple[str, float], float] = {}
    for _ in range(args.repeats):
        for h in pvs_steps:
            wall, p = pvs_run(pvs, args.manoeuvre, h)
            walls.setdefault(("pvs", h), []).append(wall)
            errors["pvs", h] = error_m(p, ref)
        for h in our_steps:
            sc = our_scenario(args.manoeuvre, h)
            started = time.perf_counter()
            result = run_scenario(sc)
            walls.setdefault(("ours", h), []).append(time.perf_counter() - started)
            errors["ours", h] = error_m(positions(result, grid), ref)
            if not args.no_batch:
                batch = [sc] * BATCH
                started = time.perf_counter()
                results = run_batch(batch)
                walls.setdefault(("batch", h), []).append((time.perf_counter() - started) / BATCH)
                errors["batch", h] = max(error_m(positions(r, grid), ref) for r in results)
    per_s = {k: statistics.median(v) / DURATION_S for k, v in walls.items()}
    print(f"manoeuvre: {args.manoeuvre}, {DURATION_S:g} s; PVS {src}")
    print(
        f"reference: PVS at 0.001 and 0.0005 s extrapolated ({FIXTURES.relative_to(ROOT)}); "
        "error = max |p - p_ref|"
    )
    print("| run | step (s) | error (m) | wall per simulated s (ms) |")
    print("|---|---|---|---|")
    for (who, h), s in sorted(per_s.items()):
        print(f"| {who} | {h:g} | {errors[who, h]:.3g} | {1000 * s:.3g} |")
    sim_wall = pvs_simulate(pvs, args.manoeuvre, pvs_steps[0])
    print(
        f"PVS's own mainLoop.simulate at {pvs_steps[0]:g} s: "
        f"{1000 * sim_wall / DURATION_S:.3g} ms per simulated s (its table grows by vstack)"
    )
    print("\nat matched accuracy (ours: the cheapest run as accurate as PVS at that step):")
    print("| PVS step (s) | PVS error (m) | ours: step, error | single run | batch of 64 |")
    print("|---|---|---|---|---|")
    for h in pvs_steps:
        target = errors["pvs", h]
        row = [f"{h:g}", f"{target:.3g}"]
        for who in ("ours", "batch"):
            able = [s for s in our_steps if (who, s) in per_s and errors[who, s] <= target]
            if not able:
                row += ["none as accurate", "-"] if who == "ours" else ["-"]
                continue
            best = min(able, key=lambda s: per_s[who, s])
            speed = per_s["pvs", h] / per_s[who, best]
            if who == "ours":
                row.append(f"{best:g} s, {errors[who, best]:.3g} m")
            row.append(f"{speed:.1f}x")
        print("| " + " | ".join(row) + " |")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
