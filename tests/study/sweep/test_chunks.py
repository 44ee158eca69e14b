"""One chunk of a sweep as one batch (sim/study/sweep/chunks.py): a diverging run is a row
and the sweep goes on."""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest

from sim.api import sweep, sweep_plan
from sim.run.paper_checks import saturation_mask
from sim.run.runner import run_scenario
from sim.study.sweep.chunks import Chunk, run_chunk, run_outputs, run_scenario_of
from tests.study.sweep.conftest import sampling, write


def test_a_diverging_run_is_a_row_and_the_sweep_goes_on(sweep_dir):
    # M_q > 0 is pitch anti-damping: the second run's pitch rate blows up within 2 s.
    text = sampling("grid", None, "[coefficients.damping.M_q]\nvalues = [-0.0159773, 1.0]")
    cols = sweep(write(sweep_dir, "diverge.toml", text), workers=1, as_numpy=True)
    assert list(cols["status"]) == ["ok", "diverged"]
    assert "diverged" in cols["message"][1]
    assert cols["t_end_s"][1] < 2.0 and cols["t_end_s"][0] == 4.0
    # The diverged run never reached the 4 s statements: no value, failed.
    assert np.isnan(cols["check.speed_at_4s.measured"][1]) and not cols["check.speed_at_4s.pass"][1]
    assert cols["check.speed_at_4s.pass"][0]


def test_a_runs_scenario_is_the_base_with_its_overrides(sweep_dir):
    plan = sweep_plan(sweep_dir / "mc.toml")
    sc = run_scenario_of(plan.content, plan.folder, "run_7", {"initial": {"psi_deg": 70.0}})
    assert sc.name == "run_7" and sc.path == str(Path(plan.folder) / "run_7.toml")
    assert sc.initial.psi_deg == 70.0 and sc.run.duration_s == 4.0
    assert plan.scenario(2).name == plan.run_name(2)


def test_a_chunk_is_one_batch_and_a_run_that_cannot_be_built_is_a_row(sweep_dir, sweep_reference):
    _, table = sweep_reference
    plan = sweep_plan(sweep_dir / "mc.toml")
    [first] = plan.chunks(1)[:1]
    ((i, _, over),) = first.runs
    # A start 0.1 m from the east wall: the hull (0.3 m radius) is through it.
    wall = (9, "into_the_wall", {**over, "initial": {**over.get("initial", {}), "y_m": 46.9}})
    rows = run_chunk(Chunk(first.content, first.folder, (first.runs[0], wall)))
    expected = {
        k: v for k, v in table.to_pylist()[i].items() if k != "run" and not k.startswith("input.")
    }
    assert rows[0] == expected  # the same outputs as in the sweep's own chunk
    bad = rows[1]
    assert bad["status"] == "invalid" and "initial.y_m" in bad["message"]
    assert bad["steps"] == 0 and math.isnan(bad["t_end_s"]) and bad["contacts"] == 0
    assert all(
        math.isnan(v) for k, v in bad.items() if k.endswith((".measured", ".margin", ".min_m"))
    )
    assert (
        not any(v for k, v in bad.items() if k.endswith(".pass"))
        and bad["clearance.passed"] is False
    )
    assert set(bad) == set(rows[0])  # every column of a row, as a run that ran has


def test_a_runs_outputs_are_its_checks_clearances_and_saturation(sweep_dir):
    plan = sweep_plan(sweep_dir / "mc.toml")
    result = run_scenario(plan.scenario(0))
    row = run_outputs(result)
    checks = {c["id"]: c for c in result.paper_checks}
    for c in plan.checks:
        assert row[f"check.{c.id}.measured"] == checks[c.id]["measured"]
        assert row[f"check.{c.id}.pass"] is checks[c.id]["pass"]
    for g in plan.geoms:
        assert row[f"clearance.{g}.min_m"] == result.clearance.clearance(g).min_m
    sat = saturation_mask(result)[:-1]
    assert row["saturated_s"] == pytest.approx(sat.any(axis=1).sum() * 0.1)
    assert row["all_saturated_s"] == pytest.approx(sat.all(axis=1).sum() * 0.1)
    assert (row["status"], row["steps"], row["t_end_s"]) == ("ok", 400, 4.0)
    names = [f.name for f in plan.schema()]
    assert [k for k in names if k in row] == [
        k for k in names if k != "run" and not k.startswith("input.")
    ]
