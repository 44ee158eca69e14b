"""`[tank]` (sim/run/sections/tank.py): every key defaults to the basin file, a key given
replaces its value in the scenario's basin."""

from __future__ import annotations

import pytest

from sim.errors import InputError
from sim.run.sections.tank import TankSection
from tests.conftest import SCENARIOS, scenario_with

TANK = SCENARIOS / "tank_test.toml"


def test_the_keys_given_replace_the_basin_files():
    assert TankSection().model_dump(exclude_none=True) == {}
    default = scenario_with(TANK).basin
    wider = scenario_with(TANK, tank={"width_m": 40.0}).basin
    assert (default.width_m, wider.width_m) == (30.0, 40.0)
    assert wider.length_m == default.length_m == 50.0


@pytest.mark.parametrize(
    ("key", "value"), [("kind", "pond"), ("width_m", "wide"), ("depth_m", 3.0)]
)
def test_a_bad_tank_key_names_itself(key, value):
    with pytest.raises(InputError) as err:
        scenario_with(TANK, tank={key: value})
    assert err.value.key == f"tank.{key}"
