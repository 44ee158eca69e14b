"""Every file in scenarios/ passes its own `auvsim check`, static and full; a margin met
exactly passes. (Scenarios built to fail, such as the wall strike, live in tests/scenarios/.)"""

from __future__ import annotations

import pytest

from sim.cli import main
from sim.tomlfile import read_toml
from tests.conftest import SCENARIOS

# The scenarios (a sweep file, `schema = "auvsim.sweep/1"`, is checked through its runs).
SHIPPED = sorted(
    p for p in SCENARIOS.glob("*.toml") if read_toml(p).get("schema") != "auvsim.sweep/1"
)


def test_there_are_shipped_scenarios():
    assert len(SHIPPED) >= 5


def test_every_file_of_scenarios_is_in_the_docs_table():
    """docs/scenarios.md's table names every shipped file, scenario or sweep."""
    text = (SCENARIOS.parent / "docs" / "scenarios.md").read_text(encoding="utf-8")
    rows = [line for line in text.splitlines() if line.startswith("| `")]
    named = {name for line in rows for name in line.split("|")[1].replace("`", "").split(", ")}
    files = {p.name for p in SCENARIOS.glob("*.toml")}
    assert files <= {n.strip() for n in named}, sorted(files - {n.strip() for n in named})


@pytest.mark.parametrize("path", SHIPPED, ids=[p.stem for p in SHIPPED])
def test_static_check_passes(path, capsys):
    assert main(["check", "--static", str(path)]) == 0
    assert capsys.readouterr().out.strip().splitlines()[-1] == "PASS"


@pytest.mark.parametrize("path", SHIPPED, ids=[p.stem for p in SHIPPED])
def test_full_check_passes(path, capsys):
    assert main(["check", str(path)]) == 0
    assert capsys.readouterr().out.strip().splitlines()[-1] == "PASS"


def test_the_turn_limits_the_docs_state():
    """docs/tutorial.md: at 1 m/s a 10 deg heading step saturates all four propellers
    (2.3 s) and drops the speed to 0.53 m/s, the yaw rate peaking at 2.9 deg/s; a ramp of
    1 deg/s keeps the speed within 0.002 m/s of 1 m/s (scenarios/heading_step.toml)."""
    import numpy as np

    from sim.api import load_scenario, run_scenario
    from sim.run.paper_checks import longest_run, saturation_mask

    result = run_scenario(load_scenario(SCENARIOS / "heading_step.toml"))
    assert all(c["pass"] for c in result.paper_checks)
    t, u = result.column("t"), result.column("u")
    r_deg = np.degrees(result.column("r"))
    step = (t >= 5.0) & (t < 20.0)
    ramp = t >= 20.0
    assert u[step].min() == pytest.approx(0.53, abs=0.005)
    assert r_deg[step].max() == pytest.approx(2.9, abs=0.05)
    all_four, start = longest_run(t[step], saturation_mask(result).all(axis=1)[step])
    assert (all_four, start) == pytest.approx((2.3, 5.0), abs=1e-9)
    assert np.abs(u[ramp] - 1.0).max() < 0.002
    assert r_deg[ramp].max() == pytest.approx(1.2, abs=0.05)
    assert not saturation_mask(result)[ramp].all(axis=1).any()
