"""`[checks]` (sim/run/sections/checks.py): margins that are not negative, and a surface
margin from a time within the run (to the grid's slack)."""

from __future__ import annotations

import pytest

from sim.errors import InputError
from sim.run.sections.base import TIME_SLACK_S
from sim.run.sections.checks import ChecksSection
from tests.conftest import SCENARIOS, scenario_with

TANK = SCENARIOS / "tank_test.toml"  # 45 s


def test_the_surface_margin_applies_from_a_time_within_the_run():
    assert ChecksSection() == ChecksSection(wall_m=0.0, floor_m=0.0, surface_from_s=0.0)
    end = 45.0 + 0.5 * TIME_SLACK_S
    assert scenario_with(TANK, checks={"surface_from_s": end}).checks.surface_from_s == end
    with pytest.raises(InputError) as err:
        scenario_with(TANK, checks={"surface_from_s": 45.0 + 2 * TIME_SLACK_S})
    assert (err.value.key, err.value.detail) == ("checks.surface_from_s", "is after the run ends")


@pytest.mark.parametrize("key", ["wall_m", "floor_m", "surface_from_s"])
def test_a_negative_margin_or_time_names_its_key(key):
    with pytest.raises(InputError) as err:
        scenario_with(TANK, checks={key: -0.1})
    assert err.value.key == f"checks.{key}"
