"""The controllers compared (sim/study/controller_comparison.py, docs/controllers.md): the
table in the docs is the one the runs give, each figure is what its definition says, each row
changes its case as it says, and the numbers the page quotes beside the table are measured."""

from __future__ import annotations

import numpy as np
import pytest

from sim.api import load_scenario, run_scenario
from sim.run.paper_checks import saturation_mask
from sim.study import controller_comparison as cmp
from tests.conftest import ROOT, SCENARIOS

DOC = ROOT / "docs" / "controllers.md"


@pytest.fixture(scope="module")
def table():
    return cmp.compare()


def test_the_table_in_the_docs_is_the_measured_one(table):
    assert cmp.format_table(table) in DOC.read_text(encoding="utf-8")


def test_what_the_page_says_of_the_table(table):
    paper, tuned = table["LQ, the paper's weights"], table["LQ, tuned for the surface"]
    pid = table["PID"]
    assert paper["surface effects"].passed == 7 and tuned["surface effects"].passed == 8
    assert all(row["tank test"].passed == 8 for row in table.values())
    assert pid["thruster 2 lost"].passed == 1 and pid["thruster 2 lost"].depth_error_m > 0.05
    assert pid["tank test"].heading_error_deg > 5 * paper["tank test"].heading_error_deg
    assert tuned["surface effects"].saturated_s > paper["surface effects"].saturated_s


def test_the_rows_change_their_case_as_they_say():
    fault = SCENARIOS / "tank_fault.toml"
    lq = cmp.case_scenario("thruster 2 lost", "LQ, the paper's weights")
    assert lq.controller == load_scenario(fault).controller
    pid = cmp.case_scenario("thruster 2 lost", "PID")
    assert pid.controller.type == "pid" and not pid.controller.reconfigure
    assert pid.faults == lq.faults  # the fault stays, only the controller changes
    lqg = cmp.case_scenario("tank test", "LQG, paper-grade instruments")
    assert lqg.controller.estimator == "kalman" and lqg.sensors.grade == "paper"
    tuned = cmp.case_scenario("cross current", "LQ, tuned for the surface")
    assert str(tuned.controller.weights).endswith("dusauv_lq_surface.toml")
    assert tuned.controller.speed_reference == "water"  # the case's own key kept


def test_each_figure_is_its_definition():
    """On the tank test, against a computation from the trajectory's columns."""
    result = run_scenario(load_scenario(SCENARIOS / "tank_test.toml"))
    got = cmp.cell(result)
    t, z, z_cmd = result.column("t"), result.column("z"), result.column("z_cmd")
    psi = np.degrees(result.column("psi"))
    # Depth: its command never changes, so every sample from 15 s on counts.
    assert got.depth_error_m == np.abs(z - z_cmd)[t >= 15.0].max()
    # Heading: the step at 20 s leaves out 20-30 s; 15-20 s and 30 s on count.
    keep = (t >= 15.0) & ((t < 20.0) | (t >= 30.0))
    cmd = np.where(t < 20.0, 60.0, 80.0)
    assert got.heading_error_deg == pytest.approx(np.abs(psi - cmd)[keep].max(), abs=1e-9)
    n = np.stack([result.column(f"n{i}") for i in range(1, 5)], axis=1)
    assert got.effort_rps == pytest.approx(np.abs(n).mean(), rel=1e-12)
    held = saturation_mask(result)[:-1].any(axis=1)
    assert got.saturated_s == pytest.approx(0.1 * held.sum(), abs=1e-9)
    assert (got.passed, got.statements) == (8, 8)


def test_settled_leaves_out_the_settling_after_each_change():
    t = np.arange(0.0, 50.0, 0.1)
    command = np.where(t < 20.0, 1.0, 2.0)
    kept = cmp._settled(t, command)
    assert kept[(t >= 15.0) & (t < 19.95)].all() and not kept[t < 14.95].any()
    assert not kept[(t >= 20.0) & (t < 29.95)].any() and kept[t >= 30.0].all()


def test_the_surface_weights_quoted_on_the_page():
    """The page's numbers beside the table: the tuned surface run's depth hold and the time
    all four propellers sat at a limit together, against the paper's weights."""
    text = DOC.read_text(encoding="utf-8")
    tuned = run_scenario(load_scenario(SCENARIOS / "tank_test_surface_tuned.toml"))
    paper = run_scenario(load_scenario(SCENARIOS / "tank_test_surface.toml"))
    hold = next(c for c in tuned.paper_checks if c["id"] == "depth_hold")
    assert f"{hold['measured']:.2g} m" == "0.0066 m" and "0.0066 m" in text
    together = [0.1 * saturation_mask(r)[:-1].all(axis=1).sum() for r in (tuned, paper)]
    quoted = f"all four together {together[0]:.1f} s against {together[1]:.1f} s"
    assert quoted == "all four together 13.6 s against 9.2 s" and quoted in text
