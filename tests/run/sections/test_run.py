"""`[run]` (sim/run/sections/run.py): the step limit, the physics step inside the control
sample, whole multiples, and the samples and substeps they give."""

from __future__ import annotations

import tomllib

import pytest

from sim.errors import InputError
from sim.run.scenario import parse_scenario
from sim.run.sections.run import MAX_PHYSICS_STEPS
from tests.conftest import SCENARIOS, scenario_with

GOOD = (SCENARIOS / "open_loop_cruise.toml").read_text()


def test_the_step_limit_itself_is_accepted():
    data = tomllib.loads(
        GOOD.replace("duration_s = 30.0", f"duration_s = {MAX_PHYSICS_STEPS * 0.01}")
    )
    assert parse_scenario(data, "s.toml").run.samples * 10 == MAX_PHYSICS_STEPS


def test_the_grid_gives_the_samples_and_substeps():
    run = scenario_with(SCENARIOS / "tank_test.toml").run
    assert (run.duration_s, run.dt_s, run.control_dt_s) == (45.0, 0.01, 0.1)
    assert (run.substeps, run.samples) == (10, 450)


@pytest.mark.parametrize(
    ("change", "needle"),
    [
        ({"dt_s": 0.2}, "dt_s (0.2) must not exceed control_dt_s"),
        ({"dt_s": 0.03}, "control_dt_s (0.1) must be a whole multiple of dt_s (0.03)"),
        ({"duration_s": 30.05}, "duration_s (30.05) must be a whole multiple of control_dt_s"),
        ({"dt_s": 0.001, "duration_s": 1001.0}, "physics steps is over the limit of 1,000,000"),
    ],
)
def test_a_grid_that_does_not_fit_is_an_error_naming_run(change, needle):
    with pytest.raises(InputError) as err:
        scenario_with(SCENARIOS / "open_loop_cruise.toml", run=change)
    assert err.value.key == "run" and needle in err.value.detail
