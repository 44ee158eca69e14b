"""The tank test with and without surface effects (scenarios/tank_test.toml,
tank_test_surface.toml): the pair differs only by them, and the start-up numbers README
quotes."""

from __future__ import annotations

import numpy as np
import pytest

from sim.run.runner import run_scenario
from sim.run.scenario import load_scenario
from tests.conftest import SCENARIOS


# --- the tank-test pair ----------------------------------------------------------------------
@pytest.fixture(scope="module")
def tank_pair():
    return {
        name: run_scenario(load_scenario(SCENARIOS / f"{name}.toml"))
        for name in ("tank_test", "tank_test_surface")
    }


def first_time(result, column: str, level: float) -> float:
    x = result.column(column)
    return float(result.column("t")[np.argmax(x >= level)])


def test_the_pair_differs_only_by_the_surface_effects(tank_pair):
    off, on = tank_pair["tank_test"].scenario, tank_pair["tank_test_surface"].scenario
    assert not off.surface.any
    assert on.surface.emergence and on.surface.buoyancy and on.surface.damping
    a = {k: v for k, v in off.raw.items() if k not in ("name", "description", "surface")}
    b = {k: v for k, v in on.raw.items() if k not in ("name", "description", "surface", "extends")}
    assert _paths_resolved(a) == _paths_resolved(b)


def _paths_resolved(d):
    return {k: v for k, v in d.items() if k not in ("vehicle", "controller")}


def test_start_up_with_surface_effects(tank_pair):
    """The numbers README quotes. At Table 1's pose (W = B, surface 0.7 m above the datum) the
    hull is just submerged but for its raised bow (0.6% of its volume out); pitching nose down
    to dive lifts the stern, the upper propellers break the surface and lose thrust, and the
    speed's start-up is delayed: the lag section 5 saw in the tank and not in simulation."""
    off, on = tank_pair["tank_test"], tank_pair["tank_test_surface"]
    assert first_time(off, "u", 0.5) == pytest.approx(2.0, abs=0.05)
    assert first_time(on, "u", 0.5) == pytest.approx(4.5, abs=0.05)
    assert first_time(off, "u", 0.9) == pytest.approx(10.3, abs=0.05)
    assert first_time(on, "u", 0.9) == pytest.approx(8.2, abs=0.05)
    assert on.column("B_frac")[0] == pytest.approx(0.994, abs=0.001)
    # Only the upper propellers (1 port, 2 starboard) emerge; the lower ones stay deep.
    assert on.column("kT1").min() == pytest.approx(0.50, abs=0.01)
    assert on.column("kT2").min() == pytest.approx(0.89, abs=0.01)
    assert min(on.column(f"kT{i}").min() for i in (3, 4)) == 1.0
    # It still does the tank test: all section-5 checks but the 15-20 s depth hold pass.
    failed = [c["id"] for c in on.paper_checks if not c["pass"]]
    assert failed == ["depth_hold"]
    assert all(c["pass"] for c in off.paper_checks)
