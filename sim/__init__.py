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

import importlib.util
import sys
from typing import Any

from sim import opengl

# Before anything imports MuJoCo: a MUJOCO_GL it would not import with must not stop what
# draws nothing (sim/opengl.py).
opengl.set_aside_invalid()


def __getattr__(name: str) -> Any:
    # Lazy, so that `import sim.dynamics.hydro` does not pull in MuJoCo, Rerun and the
    # controller: the API is imported on first use, and its names are sim/api.py's `__all__`
    # (the one list of them). A private name is not the API's, nor is a module of the package
    # that is not imported yet: `from sim import opengl` asks for it before importing it.
    if (name.startswith("_") and name != "__all__") or not name.isidentifier():
        raise AttributeError(f"module 'sim' has no attribute {name!r}")
    if f"{__name__}.api" not in sys.modules:
        if importlib.util.find_spec(f"{__name__}.{name}") is not None:
            raise AttributeError(f"module 'sim' has no attribute {name!r}")
    from sim import api

    if name == "__all__":
        return api.__all__
    if name in api.__all__:
        return getattr(api, name)
    raise AttributeError(f"module 'sim' has no attribute {name!r}")
