"""`[surface]` (sim/run/sections/surface.py): the effects off by default, ventilation only on
the emergence law, and `any` for the effects that change the force."""

from __future__ import annotations

import pytest

from sim.errors import InputError
from sim.run.sections.surface import SurfaceSection
from tests.conftest import SCENARIOS, scenario_with


def test_any_effect_on():
    assert not SurfaceSection().any
    assert SurfaceSection(buoyancy=True).any and SurfaceSection(damping=True).any
    assert SurfaceSection(emergence=True, ventilation=True).any


def test_ventilation_needs_emergence():
    with pytest.raises(InputError) as err:
        scenario_with(SCENARIOS / "tank_test.toml", surface={"ventilation": True})
    assert err.value.key == "surface"
    assert err.value.detail == (
        "ventilation is a factor on the emergence law: set emergence = true"
    )
