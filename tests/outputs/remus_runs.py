"""A short REMUS 100 run that the outputs' tests share (tests/outputs/test_recording_remus.py,
test_plots_remus.py, test_files.py, tests/run/test_warnings.py): four seconds in open water,
the propeller at 20 rev/s, the rudder stepped from 5 deg to 20 deg at 1 s (beyond its 15 deg
limit, so its servo stops there) and the stern planes from -5 deg to 0 at 2 s, commanded by a
controller of the protocol (the open-loop schedule refuses a command beyond a limit).

Not a test module: its helpers are imported by them."""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np

from sim.paths import MODELS_DIR
from sim.run.result import RunResult
from sim.run.runner import run_scenario
from sim.run.scenario import load_scenario

REMUS = MODELS_DIR / "remus100"
RUDDER_STEP_S = 1.0
STERN_STEP_S = 2.0
RUDDER_BEFORE_RAD = math.radians(5.0)
RUDDER_AFTER_RAD = math.radians(20.0)  # beyond the rudder's 15 deg
STERN_BEFORE_RAD = math.radians(-5.0)
PROPELLER_RPS = 20.0  # below its 1525 rpm = 25.42 rev/s
DURATION_S = 4.0
CONTROL_DT_S = 0.1
# The open-loop schedule holds the first command from the start (the servos start there).
SCENARIO = f"""
name = "remus_fins"
[vehicle]
model = "remus100"
[tank]
kind = "open_water"
[initial]
z_m = 5.0
[open_loop]
steps = [{{ t_s = 0.0, n_rps = [{RUDDER_BEFORE_RAD!r}, {STERN_BEFORE_RAD!r}, {PROPELLER_RPS!r}] }}]
[run]
duration_s = {DURATION_S!r}
dt_s = 0.02
control_dt_s = {CONTROL_DT_S!r}
physics = "python"
"""


def fin_steps(measurement, command) -> np.ndarray:
    """The actuators' commands (1, 3): rudder (rad), stern planes (rad), propeller (rev/s)."""
    t = float(measurement.t[0])
    # Half a control period early: a sample at the step's time takes the new command.
    rudder = RUDDER_AFTER_RAD if t >= RUDDER_STEP_S - 0.5 * CONTROL_DT_S else RUDDER_BEFORE_RAD
    stern = 0.0 if t >= STERN_STEP_S - 0.5 * CONTROL_DT_S else STERN_BEFORE_RAD
    return np.array([[rudder, stern, PROPELLER_RPS]])


def remus_scenario_file(folder: Path) -> Path:
    path = Path(folder) / "remus_fins.toml"
    path.write_text(SCENARIO, encoding="utf-8")
    return path


def remus_run(folder: Path) -> RunResult:
    """The run (its scenario file written into `folder`)."""
    return run_scenario(load_scenario(remus_scenario_file(folder)), controller=fin_steps)
