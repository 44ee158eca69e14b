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


# --- every run checked before any runs: each distinct set of overrides once -------------------
def _counting(monkeypatch) -> list[str]:
    """Count the runs' scenarios the plan parses to check them."""
    import sim.study.sweep.plan as plan_module

    parsed: list[str] = []
    real = plan_module.run_scenario_of

    def counted(content, folder, name, over):
        parsed.append(name)
        return real(content, folder, name, over)

    monkeypatch.setattr(plan_module, "run_scenario_of", counted)
    return parsed


def test_each_distinct_set_of_overrides_is_checked_once(sweep_dir, monkeypatch):
    """50 random runs of two switches have at most 4 distinct sets of overrides: 4 parses,
    not 50 (a continuous axis makes every run distinct: one parse each)."""
    parsed = _counting(monkeypatch)
    switches = (
        "[surface.emergence]\nvalues = [true, false]\n[surface.buoyancy]\nvalues = [true, false]\n"
    )
    plan = plan_of(sweep_dir, sampling("random", 50, switches))
    sets = {
        (plan.inputs["input.surface.emergence"][i], plan.inputs["input.surface.buoyancy"][i])
        for i in range(50)
    }
    assert len(parsed) == len(sets) == 4
    parsed.clear()
    plan_of(
        sweep_dir,
        sampling(
            "random", 5, '[initial.psi_deg]\ndist = "uniform"\nspread = 5.0\nmode = "absolute"\n'
        ),
    )
    assert len(parsed) == 5


def test_a_repeated_invalid_run_is_refused_naming_its_first_run(sweep_dir, monkeypatch):
    from sim.errors import InputError

    parsed = _counting(monkeypatch)
    with pytest.raises(InputError, match="run 2 is not a valid scenario") as info:
        plan_of(
            sweep_dir,
            sampling("grid", None, "[initial.psi_deg]\nvalues = [60.0, 60.0, 400.0, 400.0]\n"),
        )
    assert info.value.key == "initial.psi_deg"
    assert parsed == ["plan_00000", "plan_00002"]  # run 1 repeats run 0; run 3 is never reached


def test_a_perturbed_vehicle_is_checked_per_run_naming_its_first_bad_run(sweep_dir):
    """A grid's ends reach +-3 sd: Y_v = -0.1426 +- 3e9 leaves the coefficient schema's range
    in run 0 (its lower end), named with the coefficient."""
    from sim.errors import InputError

    axis = '[coefficients.damping.Y_v]\ndist = "normal"\nsd = 1e9\nmode = "absolute"\n'
    with pytest.raises(InputError) as info:
        plan_of(sweep_dir, sampling("grid", None, axis, "levels = 3"))
    assert info.value.key == "coefficients"
    assert info.value.detail.startswith("run 0: damping.Y_v: must be within [-1e+09, 1e+09]")


def test_the_check_of_every_run_reports_its_progress(sweep_dir, monkeypatch):
    import sim.study.sweep.plan as plan_module

    monkeypatch.setattr(plan_module, "CHECK_REPORT_EVERY", 2)
    seen: list[tuple[int, int]] = []
    spec_text = sampling(
        "random", 5, '[initial.psi_deg]\ndist = "uniform"\nspread = 5.0\nmode = "absolute"\n'
    )
    from sim.api import sweep_plan

    sweep_plan(
        write(sweep_dir, "progress.toml", spec_text), checking=lambda d, n: seen.append((d, n))
    )
    assert seen == [(2, 5), (4, 5), (5, 5)]
