"""`[sensors]` (sim/run/sections/sensors.py): the white-noise keys gone with their pointer to
the instruments, dropout windows after t = 0, and the overrides of the instruments given."""

from __future__ import annotations

import pytest

from sim.errors import InputError
from sim.run.sections.sensors import SensorsSection
from tests.conftest import SCENARIOS, scenario_with

TANK = SCENARIOS / "tank_test.toml"


def test_an_old_white_noise_key_says_what_replaced_it():
    with pytest.raises(InputError) as err:
        scenario_with(TANK, sensors={"grade": "paper", "gyro_radps": 0.01})
    assert err.value.key == "sensors"
    assert err.value.detail.startswith("'gyro_radps' is gone: the white-noise keys were replaced")


@pytest.mark.parametrize("window", [[0.0, 1.0], [2.0, 2.0], [3.0, 1.0]])
def test_a_dropout_window_starts_after_0_and_ends_after_it_starts(window):
    sc = scenario_with(TANK, sensors={"dvl_dropouts_s": [[1.0, 2.5]]})
    assert sc.sensors.dvl_dropouts_s == [(1.0, 2.5)]
    with pytest.raises(InputError) as err:
        scenario_with(TANK, sensors={"dvl_dropouts_s": [[1.0, 2.5], window]})
    assert err.value.key == "sensors.dvl_dropouts_s"
    assert err.value.detail.startswith("window 1 must be [start, end] with 0 < start < end")


def test_the_overrides_are_the_instruments_given():
    assert SensorsSection().overrides == {}
    s = SensorsSection(grade="paper", dvl={"noise_std": 0.01}, compass={"bias_deg": 1.0})
    assert s.overrides == {"dvl": {"noise_std": 0.01}, "compass": {"bias_deg": 1.0}}
