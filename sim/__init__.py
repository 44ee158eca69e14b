"""auvsim: the DUSAUV of Jun et al. (2005) in MuJoCo.

The notebook entry points, one call each (`sim.api`, re-exported here):

    from sim import load_scenario, run_scenario, write_outputs
    result = run_scenario(load_scenario("scenarios/tank_test.toml"))
    result.column("z"), result.as_dict(), result.paper_checks

The layers, each importing only those below it (docs/architecture.md): `sim.dynamics` (the
coefficients, the force law, the scipy reference), `sim.world` (the MuJoCo hull, the basin,
the native plugin, clearances), `sim.run` (one run: scenarios, the loop and its parts, the
runner, checks), `sim.study` (many runs: sweeps, tuning), `sim.outputs` (files, Rerun
recordings, figures, the viewer), `sim.cli`; `controllers` holds the controller protocol and
the built-in controllers.
"""

from __future__ import annotations

from typing import Any

from sim import opengl

# Before anything imports MuJoCo: a MUJOCO_GL it would not import with must not stop what
# draws nothing (sim/opengl.py).
opengl.set_aside_invalid()

__all__ = [
    "Command",
    "ControllerSpec",
    "Measurement",
    "RunResult",
    "Scenario",
    "check_run_targets",
    "check_scenario",
    "default_run_dir",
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
]


def __getattr__(name: str) -> Any:
    # Lazy, so that `import sim.dynamics.hydro` does not pull in MuJoCo, Rerun and the
    # controller: the API is imported on first use.
    if name in __all__:
        from sim import api

        return getattr(api, name)
    raise AttributeError(f"module 'sim' has no attribute {name!r}")
