"""What the recording tests share: strict Rerun logging, and the tank test run once through
the CLI with its default recording (and once from Python)."""

from __future__ import annotations

import pytest

from sim.cli import main
from sim.outputs.files import read_trajectory
from sim.outputs.kinds import RRD_NAME
from sim.outputs.recording import read_recording
from sim.run.runner import run_scenario
from sim.run.scenario import load_scenario
from tests.conftest import SCENARIOS


@pytest.fixture(autouse=True)
def _strict_rerun(strict_rerun):
    """Logging mistakes raise instead of warning (tests/conftest.py::strict_rerun)."""


@pytest.fixture(scope="session")
def tank_run(tmp_path_factory):
    """The tank test run through the CLI, with its default recording."""
    out = tmp_path_factory.mktemp("tank") / "run"
    assert main(["run", str(SCENARIOS / "tank_test.toml"), "--out", str(out)]) == 0
    return out, read_trajectory(out / "trajectory.csv"), read_recording(out / RRD_NAME)


@pytest.fixture(scope="session")
def tank_result():
    return run_scenario(load_scenario(SCENARIOS / "tank_test.toml"))
