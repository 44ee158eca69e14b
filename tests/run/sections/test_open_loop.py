"""`[open_loop]` (sim/run/sections/open_loop.py): steps from 0 with increasing times on the
control grid, and nothing that only a controller follows or reads."""

from __future__ import annotations

import copy

import pytest

from sim.errors import InputError
from sim.run.scenario import parse_scenario
from sim.tomlfile import read_toml
from tests.conftest import SCENARIOS, scenario_with

CRUISE = SCENARIOS / "open_loop_cruise.toml"
STEP = {"t_s": 0.0, "n_rps": [2.6, 2.6, 2.6, 2.6]}


@pytest.mark.parametrize(
    ("steps", "key", "detail"),
    [
        ([{**STEP, "t_s": 0.1}], "open_loop.steps", "the first step must start at t_s = 0"),
        ([STEP, STEP], "open_loop.steps", "step times must increase (t_s 0.0 after 0.0)"),
        (
            [STEP, {**STEP, "t_s": 1.05}],
            "open_loop.steps[1].t_s",
            "1.05 is not a whole multiple of run.control_dt_s = 0.1",
        ),
    ],
)
def test_bad_steps_name_their_key(steps, key, detail):
    good = scenario_with(CRUISE, open_loop={"steps": [STEP, {**STEP, "t_s": 1.0}]})
    assert [s.t_s for s in good.open_loop.steps] == [0.0, 1.0]
    with pytest.raises(InputError) as err:
        scenario_with(CRUISE, open_loop={"steps": steps})
    assert err.value.key == key and err.value.detail.startswith(detail)


def test_commands_and_instruments_need_the_controller():
    with pytest.raises(InputError, match=r"commands: only a \[controller\] follows commands"):
        scenario_with(CRUISE, commands=[{"t_s": 0.0, "speed_mps": 1.0}])
    with pytest.raises(InputError, match=r"sensors: only a \[controller\] reads the instruments"):
        scenario_with(CRUISE, sensors={"grade": "paper"})


def test_guidance_needs_the_controller():
    data = copy.deepcopy(read_toml(SCENARIOS / "open_loop_cruise.toml"))
    data["guidance"] = {"waypoints": [{"x_m": 5.0, "y_m": 5.0}]}
    with pytest.raises(InputError, match=r"guidance: only a \[controller\] follows waypoints"):
        parse_scenario(data, SCENARIOS / "open_loop_cruise.toml")
