"""A sweep's plan (sim/study/sweep/plan.py): the sampling of the unit cube (Latin hypercube,
Sobol, grid, random) and the table, one row per run with its inputs and outputs."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pyarrow.parquet as pq
import pytest

from tests.study.sweep.conftest import plan_of, sampling, write

# --- sampling and where the inputs land ---------------------------------------------------
_THREE = """
[initial.x_m]
dist = "uniform"
spread = 0.5
mode = "absolute"
[initial.y_m]
dist = "uniform"
low = -0.2
high = 0.3
mode = "absolute"
[controller.R.uT]
dist = "loguniform"
low = 0.1
high = 10.0
mode = "scale"
"""


def test_latin_hypercube_puts_one_run_in_each_stratum_of_each_axis(sweep_dir):
    plan = plan_of(sweep_dir, sampling("lhs", 16, _THREE))
    assert plan.unit.shape == (16, 3)
    for j in range(3):
        strata = np.floor(plan.unit[:, j] * 16).astype(int)
        assert sorted(strata) == list(range(16))
    # The axes map the strata onto their supports: x_m in [-0.5, 0.5] m about the base's 0,
    # y_m in [-0.2, 0.3] m, R = 1 x [0.1, 10] log-uniform (one run per decade-fraction).
    x = np.array(plan.inputs["input.initial.x_m"])
    assert x.min() >= -0.5 and x.max() <= 0.5 and x.max() - x.min() > 0.8
    r = np.log10(plan.inputs["input.controller.R.uT"])
    assert sorted(np.floor((r + 1) / 2 * 16).astype(int)) == list(range(16))


def test_sobol_points_fill_every_elementary_square(sweep_dir):
    plan = plan_of(sweep_dir, sampling("sobol", 16, _THREE))
    u = plan.unit[:, :2]
    assert np.all((u >= 0) & (u < 1))
    # A base-2 (0, m, 2)-net: each of the 4 x 4 squares and 16 strips holds exactly one point.
    cells = np.floor(u * 4).astype(int)
    assert sorted(map(tuple, cells)) == [(i, j) for i in range(4) for j in range(4)]
    assert sorted(np.floor(u[:, 0] * 16).astype(int)) == list(range(16))


def test_a_grid_takes_every_level_of_every_axis(sweep_dir):
    axes = """
[initial.x_m]
dist = "uniform"
spread = 0.5
mode = "absolute"
[surface.emergence]
values = [false, true]
[coefficients.damping.Z_w]
dist = "normal"
sd = 0.1
mode = "relative"
levels = 2
"""
    plan = plan_of(sweep_dir, sampling("grid", None, axes, "levels = 3"))
    assert plan.n == 3 * 2 * 2
    assert sorted(set(plan.inputs["input.initial.x_m"])) == [-0.5, 0.0, 0.5]
    assert sorted(set(plan.inputs["input.surface.emergence"])) == [False, True]
    # A normal axis's ends are its truncation, 3 sd: Z_w (1 +- 0.3).
    z_w = -0.0899944
    got = sorted(set(plan.inputs["input.damping.Z_w"]))
    assert got == pytest.approx([z_w * 1.3, z_w * 0.7])
    combos = set(zip(*(plan.inputs[k] for k in plan.inputs), strict=True))
    assert len(combos) == plan.n


def test_random_sampling_is_seeded_and_normal_draws_are_truncated(sweep_dir):
    axes = '[initial.psi_deg]\ndist = "normal"\nsd = 2.0\nmode = "absolute"\n'
    a = plan_of(sweep_dir, sampling("random", 200, axes))
    b = plan_of(sweep_dir, sampling("random", 200, axes))
    psi = np.array(a.inputs["input.initial.psi_deg"])
    assert np.array_equal(psi, b.inputs["input.initial.psi_deg"])
    assert np.all(np.abs(psi - 75.4) <= 6.0 + 1e-9)  # Table 1's 75.4 deg +- 3 sd
    assert np.std(psi) == pytest.approx(2.0, rel=0.2)


# --- running --------------------------------------------------------------------------------
def test_the_table_has_a_row_per_run_with_its_inputs_and_outputs(sweep_reference):
    out, table = sweep_reference
    assert table.column("run").to_pylist() == [0, 1, 2, 3]
    names = table.column_names
    assert "input.damping.Z_w" in names and "input.rigid_body.y_G" in names
    for col in (
        "check.speed_at_4s.measured",
        "check.speed_at_4s.pass",
        "check.heading_hold.margin",
        "clearance.basin_floor.min_m",
        "clearance.basin_wall_west.min_m",
        "clearance.water_surface.min_m",
        "contacts",
        "saturated_s",
        "status",
    ):
        assert col in names
    assert table.column("status").to_pylist() == ["ok"] * 4
    assert "wall_time_s" not in names  # the table holds no wall times: it is reproducible
    assert pq.read_table(out / "results.parquet").equals(table)


def test_a_base_a_run_would_refuse_is_refused_before_any_run(tmp_path):
    """The base's unknown LQ weight is found only when a run loads its controller: the plan
    refuses it at once, naming the base's file and the key, instead of N invalid runs."""
    from sim.errors import InputError
    from tests.conftest import SCENARIOS

    write(
        tmp_path,
        "base.toml",
        f'extends = "{(SCENARIOS / "tank_test.toml").as_posix()}"\nname = "b"\n'
        "[controller.R]\nuT = 1.0\nzz_0 = false\n",
    )
    text = 'schema = "auvsim.sweep/1"\nbase = "base.toml"\n[sampling]\nmethod = "random"\nn = 2\n'
    with pytest.raises(InputError) as info:
        plan_of(
            tmp_path, text + '[initial.x_m]\ndist = "uniform"\nspread = 0.5\nmode = "absolute"\n'
        )
    assert (Path(info.value.file).name, info.value.key) == ("base.toml", "controller.R.zz_0")
