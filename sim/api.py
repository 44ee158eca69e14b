"""The public Python API: everything `auvsim` does, one call away (the CLI is a thin layer
over these functions).

    from sim import load_scenario, run_scenario, write_outputs
    result = run_scenario(load_scenario("scenarios/tank_test.toml"))
    result.column("z"), result.as_dict(), result.paper_checks
    write_outputs(result, "out/tank")
    run_scenario(scenario, overrides={"run": {"duration_s": 5.0}})  # a variant, re-validated
    check_scenario(scenario, overrides=...), sweep(..., overrides=...)  # the same, over the base
    table = sweep("scenarios/tank_montecarlo.toml", out="out/mc")  # pyarrow.Table, one row a run
"""

from __future__ import annotations

from collections.abc import Callable, Mapping, Sequence
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np

from controllers.protocol import Command, Controller, ControllerSpec, Measurement
from sim.errors import InputError, shown_path
from sim.lazy import lazy_import
from sim.outputs.atomic import atomic_target
from sim.outputs.files import (
    EXPORT_ORIGIN,
    check_export_target,
    check_run_targets,
    check_vehicle_json_target,
    default_run_dir,
    is_exported_mjcf,
    read_trajectory,
    summary,
    with_overrides_recorded,
    write_outputs,
    write_vehicle_json,
)
from sim.outputs.recording import read_recording, record_run
from sim.run import checks as _checks
from sim.run.families import family_of, scene_for_export
from sim.run.families import setup as family_setup
from sim.run.loop import Loop
from sim.run.result import RunResult
from sim.run.runner import run_batch
from sim.run.scenario import (
    Scenario,
    parse_scenario,
    with_overrides,
)
from sim.run.scenario import load_scenario as _load_scenario_file
from sim.run.warnings import run_warnings
from sim.world.clearance import ClearanceReport
from sim.world.scene import scene_xml
from sim.world.vehicle_description import VehicleDescription, describe

if TYPE_CHECKING:
    from sim.study.executors import DaskTLS
    from sim.study.sweep.plan import SweepPlan
    from sim.study.tune import TuneResult

# Many runs' machinery (and pyarrow, scipy.stats, scipy.optimize under it), loaded when a
# sweep or a tune first needs it: `auvsim run` and a notebook's single runs start without.
pa = lazy_import("pyarrow")
_executors = lazy_import("sim.study.executors")
_drive = lazy_import("sim.study.sweep.drive")
_plan = lazy_import("sim.study.sweep.plan")
_spec = lazy_import("sim.study.sweep.spec")
_stats = lazy_import("sim.study.sweep.stats")
_tuning = lazy_import("sim.study.tune")
_sweep_files = lazy_import("sim.outputs.sweep_files")
_tune_files = lazy_import("sim.outputs.tune_files")

__all__ = [
    "Command",
    "ControllerSpec",
    "Measurement",
    "RunResult",
    "Scenario",
    "check_run_targets",
    "check_scenario",
    "default_run_dir",
    "describe_vehicle",
    "export_mjcf",
    "load_scenario",
    "parse_scenario",
    "plot_runs",
    "read_recording",
    "read_trajectory",
    "record_run",
    "run_batch",
    "run_file",
    "run_scenario",
    "run_warnings",
    "static_check",
    "summary",
    "sweep",
    "sweep_plan",
    "tune",
    "with_overrides",
    "write_outputs",
    "write_vehicle_description",
]


def load_scenario(path: str | Path) -> Scenario:
    """Read and validate a scenario file by its real path (symbolic links and `..` resolved),
    so that what a run records (summary.json, the recording) is the same whichever path
    string, or working directory, reached the file. Errors name the path as given."""
    given = Path(path)
    try:
        real = given.resolve()
    except (OSError, RuntimeError):
        real = given
    try:
        return _load_scenario_file(real)
    except InputError as exc:
        if exc.file == shown_path(real):
            raise InputError(given, exc.key, exc.detail) from None
        raise


def run_scenario(
    scenario: Scenario,
    *,
    overrides: Mapping[str, Any] | None = None,
    controller: Controller | None = None,
    progress: Callable[[float, float], None] | None = None,
) -> RunResult:
    """Run a scenario to its end (or until it diverges) and return its trajectory.

    `controller` drives the vehicle instead of the scenario's own: any object called as
    `controller(measurement, command)` that returns the propeller-speed commands, shape
    (1, K) in rev/s, K the vehicle's thrusters (controllers/protocol.py, docs/controllers.md).

    `overrides` makes a variant without writing a file, for notebook loops:
    `run_scenario(sc, overrides={"run": {"duration_s": 5.0}, "controller": {"R": {"uT": 2.0}},
    "vehicle": {"perturbations": {"damping": {"Z_w": -0.1}}}})`. Bad overrides are an
    `InputError` naming the key. `[vehicle.perturbations]` change the simulated vehicle only
    (sim/run/perturbed.py). The result's summary.json records them (`overrides`).
    `progress(t, duration)` is called after every control sample."""
    if overrides:
        scenario = with_overrides(scenario, overrides)
    result = run_batch([scenario], controller=controller, progress=progress)[0]
    return with_overrides_recorded(result, dict(overrides or {}))


def check_scenario(
    scenario: Scenario, *, overrides: Mapping[str, Any] | None = None
) -> ClearanceReport:
    """Run `scenario` (with `overrides`, as `run_scenario` takes them) and report its minimum
    clearances against `[checks]`, with every event of the run: what `auvsim check` does."""
    if overrides:
        scenario = with_overrides(scenario, overrides)
    report = _checks.check_scenario(scenario)
    report.overrides = dict(overrides or {})
    return report


def static_check(
    scenario: Scenario, *, overrides: Mapping[str, Any] | None = None
) -> ClearanceReport:
    """The initial pose, every commanded depth and every waypoint of `scenario` (with
    `overrides`) against the basin's margins, without running (sim.run.checks.static_check):
    what `auvsim check --static` does."""
    if overrides:
        scenario = with_overrides(scenario, overrides)
    report = _checks.static_check(scenario)
    report.overrides = dict(overrides or {})
    return report


def run_file(
    path: str | Path,
    out_dir: str | Path | None = None,
    *,
    recording: bool = True,
    overrides: Mapping[str, Any] | None = None,
) -> RunResult:
    """Load, run (with `overrides`, as `run_scenario` takes them) and (if `out_dir` is given)
    write a scenario: what `auvsim run` does. The output directory is checked before the run
    (`check_run_targets`)."""
    scenario = load_scenario(path)
    if out_dir is not None:  # fixed before user code runs: it may change the directory
        out_dir = Path(out_dir).absolute()
        check_run_targets(out_dir)
    result = run_scenario(scenario, overrides=overrides)
    if out_dir is not None:
        write_outputs(result, out_dir, recording=recording)
    return result


def export_mjcf(scenario: Scenario | str | Path, out: str | Path) -> Path:
    """Write the scenario's complete scene (basin, vehicle, the plugin's configuration, its
    initial state as the keyframe `initial`) as one MJCF file that plain MuJoCo runs once the
    plugin library is loaded (`sim.world.plugin.load_library()`): what `auvsim export-mjcf`
    does."""
    out = check_export_target(out)  # before any work
    if not isinstance(scenario, Scenario):
        scenario = load_scenario(scenario)
    Loop([scenario])  # what a run refuses before it starts, refused here (not stepped)
    plugin = family_of(scenario).plugin
    what = (
        f"Scenario {scenario.name!r} ({scenario.path}); its initial state is the\n  keyframe "
        f"'initial'. The force law is the native plugin {plugin},\n  configured "
        "here: load its library first (`sim.world.plugin.load_library()`)."
    )
    # A fossen vehicle file names its vehicle; the paper's coefficient file is DUSAUV's.
    vehicle = getattr(family_setup(scenario).vehicle, "name", "DUSAUV")
    text = scene_xml(scene_for_export(scenario), what=what, origin=EXPORT_ORIGIN, vehicle=vehicle)
    with atomic_target(
        out, option="--out", replaceable=is_exported_mjcf, what="exported MJCF"
    ) as tmp:
        tmp.write_text(text, encoding="utf-8")
    return out


def describe_vehicle(model: str | Path) -> VehicleDescription:
    """A vehicle's data checked and described (`auvsim vehicle describe MODEL`): `model` as a
    scenario's `[vehicle] model` names it (a folder of models/ by name, a vehicle folder or
    file by path, "dusauv" for the paper's vehicle)."""
    return describe(model)


def write_vehicle_description(model: str | Path, out: str | Path) -> Path:
    """Write `describe_vehicle(model).as_json()` to `out` (a `.json` file: new, or one this
    wrote before), atomically: what `auvsim vehicle describe MODEL --json FILE` writes."""
    out = check_vehicle_json_target(out)  # before any work
    return write_vehicle_json(describe(model).as_json(), out)


def plot_runs(
    run_dirs: Sequence[str | Path],
    out_dir: str | Path,
    *,
    labels: Sequence[str] | None = None,
    fmt: str = "png",
    dpi: float = 100.0,
) -> list[Path]:
    """The paper-style figures of run directories (sim.outputs.plots.plot_runs)."""
    # matplotlib is heavy to import; only plotting needs it.
    from sim.outputs.plots import plot_runs as _plot_runs

    return _plot_runs(run_dirs, out_dir, labels=labels, fmt=fmt, dpi=dpi)


def sweep_plan(
    sweep_file: str | Path,
    *,
    checking: Callable[[int, int], None] | None = None,
    overrides: Mapping[str, Any] | None = None,
) -> SweepPlan:
    """A sweep file resolved against its base: its axes, each run's inputs, overrides and
    scenario (`plan.scenario(i)`), without running anything. `checking(done, total)` as
    every run is checked to be a valid scenario. `overrides` change the base scenario (as
    `run_scenario` takes them) before the runs' own: bad ones are an `InputError` naming the
    base's file and the key."""
    return _plan.plan_sweep(
        _spec.load_sweep(sweep_file), checking=checking, overrides=dict(overrides or {})
    )


def sweep(
    sweep_file: str | Path,
    *,
    out: str | Path | None = None,
    workers: int | None = None,
    dask: str | None = None,
    dask_timeout_s: float = 10.0,
    dask_tls: DaskTLS | None = None,
    chunk_size: int | None = None,
    resume: bool = False,
    as_numpy: bool = False,
    progress: Callable[[int, int], None] | None = None,
    checking: Callable[[int, int], None] | None = None,
    overrides: Mapping[str, Any] | None = None,
) -> pa.Table | dict[str, np.ndarray]:
    """Run a sweep (docs/sweeps.md) and return its table, one row per run sorted by run
    index: a `pyarrow.Table`, or with `as_numpy` a dict of numpy arrays.

    With `out`, also writes results.parquet, summary.json, the figures and the worst cases
    there, keeping each finished chunk so that `resume=True` finishes an interrupted sweep.
    `workers` local processes (default: every core; 1 runs in this process), or `dask` the
    address of a `distributed` scheduler (`dask_tls`: the certificates for a `tls://` one; the
    cluster must be trusted: rows come back through Dask's serialization). `progress(done,
    total)` after each chunk; `checking(done, total)` before, as the runs are checked.
    `overrides` change the base scenario before the runs' own (`sweep_plan`); summary.json's
    `sweep.overrides` records them."""
    if resume and out is None:
        raise InputError(None, "--resume", "needs the output directory (--out) to resume")
    store = None if out is None else _sweep_files.SweepDir(out)
    if store is not None:
        store.check()  # before any work: a bad --out costs nothing
    plan = sweep_plan(sweep_file, checking=checking, overrides=overrides)
    _executors.check_chunk_size(chunk_size)
    executor = _executors.make_executor(
        workers=workers, dask=dask, dask_timeout_s=dask_timeout_s, dask_tls=dask_tls
    )
    try:
        table, _ = _drive.run_sweep(
            plan,
            executor,
            store=store,
            resume=resume,
            chunk_size=chunk_size,
            progress=progress,
        )
    finally:
        executor.close()
    return _stats.columns(table) if as_numpy else table


def tune(
    scenario: Scenario,
    *,
    budget: int = 200,
    weights: Sequence[str] | None = None,
    decades: float = 2.0,
    population: int | None = None,
    seed: int = 0,
    workers: int | None = None,
    target_margin: float | None = None,
    out: str | Path | None = None,
    progress: Callable[[dict[str, Any]], None] | None = None,
) -> TuneResult:
    """Search Q and R (the PID's gains, for a scenario of `type = "pid"`; the autopilot's,
    `depth_heading.<key>`, for `type = "depth_heading"`; log space, differential evolution)
    for the largest smallest margin over the scenario's `[[paper_checks]]` or `[[statements]]`
    (sim/study/tune.py); with `out`, write the weights (gains, tuning) file, the checks
    measured with it and the convergence plot there (sim/outputs/tune_files.py)."""
    if out is not None:
        _tune_files.check_tune_target(out)  # before the search: a bad --out costs no simulation
    executor = _executors.make_executor(workers=workers)
    try:
        result = _tuning.tune(
            scenario,
            executor=executor,
            budget=budget,
            weights=weights,
            decades=decades,
            population=population,
            seed=seed,
            target_margin=target_margin,
            progress=progress,
        )
    finally:
        executor.close()
    if out is not None:
        result.summary = _tune_files.write_tune(result, out)
    return result
