"""`[[commands]]` (sim/run/sections/commands.py): a controller's schedule starts at 0 with all
three commands, its times increase on the control grid, its depths are in the water."""

from __future__ import annotations

import pytest

from sim.errors import InputError
from tests.conftest import SCENARIOS, scenario_with

TANK = SCENARIOS / "tank_test.toml"
FIRST = {"t_s": 0.0, "speed_mps": 1.0, "depth_m": 0.5, "heading_deg": 60.0}


@pytest.mark.parametrize(
    ("commands", "key", "detail"),
    [
        ([], "commands", "missing: a [controller] needs [[commands]]"),
        ([{**FIRST, "t_s": 0.1}], "commands[0].t_s", "the first command must start at 0"),
        (
            [{k: v for k, v in FIRST.items() if k != "depth_m"}],
            "commands[0].depth_m",
            "missing: the first command sets all three",
        ),
        (
            [FIRST, {"t_s": 20.05, "heading_deg": 80.0}],
            "commands[1].t_s",
            "20.05 is not a whole multiple of run.control_dt_s = 0.1",
        ),
    ],
)
def test_bad_commands_name_their_key(commands, key, detail):
    assert len(scenario_with(TANK, commands=[FIRST]).commands) == 1
    with pytest.raises(InputError) as err:
        scenario_with(TANK, commands=commands)
    assert (err.value.key, err.value.detail) == (key, detail)
