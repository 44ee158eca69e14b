"""A sweep's statistics (sim/study/sweep/stats.py): the Wilson interval, the related inputs,
and the summary of the checks and clearances."""

from __future__ import annotations

import math
from pathlib import Path
from types import SimpleNamespace

import numpy as np
import pytest

from sim.api import sweep_plan
from sim.study.sweep.stats import (
    CheckColumns,
    _distribution,
    check_columns,
    columns,
    histogram,
    quantiles,
    related_inputs,
    summarize,
    wilson_interval,
    worst_run,
)


# --- small pieces ---------------------------------------------------------------------------
@pytest.mark.parametrize(
    ("passed", "runs", "lo", "hi"),
    [
        (8, 10, 0.4902, 0.9433),
        (0, 10, 0.0, 0.2775),
        (10, 10, 0.7225, 1.0),
        (50, 100, 0.4038, 0.5962),
    ],
)
def test_wilson_interval_against_known_values(passed, runs, lo, hi):
    # Wilson (1927): (p + z^2/2n +- z sqrt(p(1-p)/n + z^2/4n^2)) / (1 + z^2/n), z = 1.95996.
    got = wilson_interval(passed, runs)
    assert got == pytest.approx((lo, hi), abs=1e-4)
    z = 1.959963984540054
    p = passed / runs
    centre = (p + z * z / (2 * runs)) / (1 + z * z / runs)
    half = z * math.sqrt(p * (1 - p) / runs + z * z / (4 * runs * runs)) / (1 + z * z / runs)
    assert got == pytest.approx((centre - half, centre + half), abs=1e-12)


def test_related_inputs_rank_the_driving_input_first():
    rng = np.random.default_rng(0)
    a, b, c = rng.random(50), rng.random(50), np.full(50, 0.3)
    value = np.exp(3 * b) + 0.01 * a  # monotone in b: rho near 1
    ranked = related_inputs({"input.a": a, "input.b": b, "input.c": c}, value)
    assert ranked[0]["input"] == "input.b" and ranked[0]["spearman_rho"] > 0.99
    assert "input.c" not in [r["input"] for r in ranked]  # a constant input has no rank


def test_a_negatively_correlated_driver_ranks_first_with_its_sign():
    """The value falls as b rises (rho near -1) and rises weakly with a: b is listed first,
    its rho negative; the list is in decreasing |rho| whatever the signs, each rho scipy's
    over the rows where both are finite (a run without a value is left out)."""
    from scipy.stats import spearmanr

    rng = np.random.default_rng(4)
    a, b, c = rng.random(40), rng.random(40), rng.random(40)
    value = np.exp(-3 * b) + 0.02 * a + 0.02 * c
    value[[3, 17]] = np.nan  # two runs without a value
    ranked = related_inputs({"input.a": a, "input.b": b, "input.c": c}, value)
    assert ranked[0]["input"] == "input.b"
    assert ranked[0]["spearman_rho"] < -0.95
    rhos = [abs(r["spearman_rho"]) for r in ranked]
    assert rhos == sorted(rhos, reverse=True)
    keep = np.isfinite(value)
    for r in ranked:
        x = {"input.a": a, "input.b": b, "input.c": c}[r["input"]]
        want = spearmanr(x[keep], value[keep])
        assert r["spearman_rho"] == pytest.approx(float(want.statistic), abs=1e-12)
        assert r["p_value"] == pytest.approx(float(want.pvalue), rel=1e-9)
    # Equal |rho| of opposite signs: by name, the sign kept.
    x = np.arange(6.0)
    tie = related_inputs({"input.up": x, "input.down": -x}, x**3)
    assert [(r["input"], r["spearman_rho"]) for r in tie] == [
        ("input.down", pytest.approx(-1.0)),
        ("input.up", pytest.approx(1.0)),
    ]


def test_three_finite_rows_are_enough_and_two_are_not():
    x = np.array([1.0, 2.0, 3.0, 4.0])
    three = related_inputs({"input.a": x}, np.array([3.0, np.nan, 2.0, 1.0]))
    assert [r["input"] for r in three] == ["input.a"]
    assert three[0]["spearman_rho"] == pytest.approx(-1.0)
    assert related_inputs({"input.a": x}, np.array([3.0, np.nan, np.nan, 1.0])) == []


def test_summary_figures_and_worst_cases(sweep_reference):
    import json

    out, table = sweep_reference
    summary = json.loads((out / "summary.json").read_text())
    by_id = {c["id"]: c for c in summary["checks"]}
    # The start heading decides the heading check: two of four runs fail it, and the
    # heading error rises with the start heading (rank correlation 1; with 4 runs and 39
    # inputs others reach |rho| = 1 by chance too, so it need not be listed first).
    heading = by_id["heading_hold"]
    assert heading["passed"] == 2
    rhos = [abs(r["spearman_rho"]) for r in heading["related_inputs"]]
    assert rhos == sorted(rhos, reverse=True) and rhos[0] == pytest.approx(1.0)
    psi = np.array(table.column("input.initial.psi_deg").to_pylist())
    err = np.array(table.column("check.heading_hold.measured").to_pylist())
    assert np.array_equal(np.argsort(psi), np.argsort(err))
    assert (out / "figures" / "scatter_heading_hold.png").is_file()
    # The surface margin (-0.2 m: at most 0.2 m of hull out of the water from 2 s) and the
    # paper checks, each with its pass rate and Wilson interval.
    assert set(by_id) >= {"speed_at_4s", "heading_hold", "clearance.water_surface"}
    for c in summary["checks"]:
        passed = c["passed"]
        assert c["wilson95"] == pytest.approx(list(wilson_interval(passed, 4)))
        assert c["pass_rate"] == passed / 4
    assert summary["clearance"]["basin_floor"]["runs"] == 4
    assert summary["clearance"]["basin_floor"]["min"] == pytest.approx(
        min(table.column("clearance.basin_floor.min_m").to_pylist())
    )
    assert (out / "figures" / "clearance_histograms.png").stat().st_size > 1000
    assert summary["worst"] and all(Path(w["scenario_file"]).is_file() for w in summary["worst"])


def test_no_runs_no_interval_and_the_edges():
    lo, hi = wilson_interval(0, 0)
    assert math.isnan(lo) and math.isnan(hi)
    assert wilson_interval(0, 1)[0] == 0.0 and wilson_interval(1, 1)[1] == 1.0


def test_related_inputs_need_three_finite_rows_and_rank_by_absolute_rho():
    x = np.array([1.0, 2.0, 3.0, 4.0, 5.0])
    value = np.array([5.0, 4.0, 3.0, 2.0, 1.0])  # rho -1: the strongest, whatever its sign
    weak = np.array([2.0, 1.0, 4.0, 3.0, 5.0])
    ranked = related_inputs({"input.a": weak, "input.b": x}, value)
    assert [r["input"] for r in ranked] == ["input.b", "input.a"]
    assert ranked[0]["spearman_rho"] == pytest.approx(-1.0)
    assert ranked[1]["spearman_rho"] == pytest.approx(1 - 6 * 36 / (5 * 24))  # sum d^2 = 36
    assert related_inputs({"input.a": x}, np.array([1.0, np.nan, np.nan, np.nan, 2.0])) == []
    assert len(related_inputs({f"input.{i}": x * (i + 1) for i in range(8)}, value)) == 5


def test_the_worst_run_has_the_smallest_margin_and_a_stopped_run_is_worse():
    def check(margin):
        m = np.asarray(margin, dtype=float)
        return CheckColumns("c", "paper", "c", m, m >= 0, m)

    status = np.array(["ok", "ok", "ok"])
    assert worst_run(check([0.5, -0.2, 0.1]), status) == 1
    assert worst_run(check([0.5, -0.2, np.nan]), np.array(["ok", "ok", "diverged"])) == 2
    assert worst_run(check([0.5, -0.2, 0.1]), np.array(["ok", "invalid", "ok"])) == 2
    assert worst_run(check([np.nan, np.nan]), np.array(["invalid", "invalid"])) is None


def test_the_summary_counts_the_runs_and_the_clearance_checks(sweep_dir, sweep_reference):
    _, table = sweep_reference
    plan = sweep_plan(sweep_dir / "mc.toml")
    summary = summarize(plan, table)
    assert summary["runs"] == {"total": 4, "ok": 4, "diverged": 0, "failed": 0, "invalid": 0}
    cols = columns(table)
    checks = {c["id"]: c for c in summary["checks"]}
    # A clearance check per boundary with a margin: it passes when the minimum meets it.
    for geom, margin in plan.margins().items():
        c = checks.get(f"clearance.{geom}")
        if margin is None:
            assert c is None
            continue
        assert c["passed"] == int((cols[f"clearance.{geom}.min_m"] >= margin).sum())
        assert summary["clearance"][geom]["below_margin"] == 4 - c["passed"]
    floor = summary["clearance"]["basin_floor"]
    values = cols["clearance.basin_floor.min_m"]
    assert (floor["min"], floor["max"]) == (values.min(), values.max())
    assert floor["p50"] == pytest.approx(np.quantile(values, 0.5))
    assert sum(floor["histogram"]["counts"]) == 4
    assert summary["contacts"] == {"runs_with_contact": int((cols["contacts"] > 0).sum())}


def test_by_choice_gives_each_value_its_margin_breaking_probability(tmp_path):
    """A list axis (`navigation.fixes`) splits the runs: each value's probability of breaking a
    basin margin with its Wilson interval, its checks' pass rates, its clearances and its
    navigation errors; a run that could not be built counts in neither."""
    from sim.study.sweep.stats import by_choice, json_key

    base = Path(__file__).resolve().parents[3] / "scenarios" / "tank_nav_wall.toml"
    sweep = tmp_path / "nav.toml"
    sweep.write_text(
        f'schema = "auvsim.sweep/1"\nbase = "{base}"\n[sampling]\nmethod = "grid"\n'
        '[navigation.fixes]\nvalues = ["lbl", "none", "none", "lbl", "none", "lbl"]\n',
        encoding="utf-8",
    )
    plan = sweep_plan(sweep)
    n = plan.n
    fixes = np.array(plan.inputs["input.navigation.fixes"], dtype=object)
    held = np.array([True, False, True, True, False, True])
    cols = {
        "status": np.array(["ok", "ok", "ok", "ok", "ok", "invalid"], dtype=object),
        "input.navigation.fixes": fixes,
        "clearance.passed": held,
        "navigation.max_error_m": np.where(fixes == "lbl", 0.1, 1.5),
    }
    for g in plan.geoms:
        cols[f"clearance.{g}.min_m"] = np.where(held, 2.0, 0.5)
    out = by_choice(plan, cols)["input.navigation.fixes"]
    assert set(out) == {"lbl", "none"}
    lbl, none = out["lbl"], out["none"]
    # lbl: runs 0, 3 (run 5 could not be built); none: runs 1, 2, 4, two broke a margin.
    assert lbl["margin_broken"]["runs"] == 2 and lbl["margin_broken"]["count"] == 0
    assert none["margin_broken"]["count"] == 2 and none["margin_broken"]["runs"] == 3
    assert none["margin_broken"]["wilson95"] == list(wilson_interval(2, 3))
    assert none["navigation_max_error_m"]["p50"] == 1.5
    assert lbl["checks"]["clearance.basin_floor"]["count"] == 2
    assert n == 6 and json_key(True) == "true" and json_key("lbl") == "lbl"


def test_a_clearance_at_its_margin_keeps_it_and_one_that_stopped_does_not():
    """Four runs against a floor margin of 0.5 m, a surface margin of -0.25 m (a quarter of
    a metre of hull out of the water allowed) and a wall margin of 0: a minimum exactly at
    the margin passes and is not counted below it; one below fails; a run that diverged
    fails whatever its minimum. The normalised margin is 0 at the margin, positive inside,
    negative outside."""
    import pyarrow as pa

    margins = {
        "basin_floor": 0.5,
        "water_surface": -0.25,
        "basin_wall_west": 0.0,
        "basin_wall_east": None,
    }
    plan = SimpleNamespace(
        checks=[], axes=[], geoms=list(margins), margins=lambda: margins, describe=lambda: {}
    )
    table = pa.table(
        {
            "status": ["ok", "ok", "ok", "diverged"],
            "clearance.basin_floor.min_m": [0.5, 0.75, 0.25, 1.0],
            "clearance.water_surface.min_m": [-0.25, 0.5, -0.5, 0.0],
            "clearance.basin_wall_west.min_m": [0.0, 0.5, -0.125, 2.0],
            "clearance.basin_wall_east.min_m": [0.1, 0.2, 0.3, 0.4],
            "contacts": [0, 0, 1, 0],
            "clearance.passed": [True, True, False, False],
        }
    )
    checks = {c.id: c for c in check_columns(plan, columns(table))}
    assert set(checks) == {f"clearance.{g}" for g in margins if margins[g] is not None}
    floor, surface = checks["clearance.basin_floor"], checks["clearance.water_surface"]
    west = checks["clearance.basin_wall_west"]
    for c in (floor, surface, west):
        assert c.passed.tolist() == [True, True, False, False], c.id
    np.testing.assert_array_equal(floor.margin, [0.0, 0.5, -0.5, 1.0])  # (min - m) / m
    # A margin of 0 or below has no scale: min - margin in metres (dividing by a negative
    # margin would turn inside into outside).
    np.testing.assert_array_equal(surface.margin, [0.0, 0.75, -0.25, 0.25])
    np.testing.assert_array_equal(west.margin, [0.0, 0.5, -0.125, 2.0])
    out = summarize(plan, table)
    by_id = {c["id"]: c for c in out["checks"]}
    assert by_id["clearance.basin_floor"]["passed"] == 2
    assert by_id["clearance.water_surface"]["passed"] == 2
    assert out["clearance"]["basin_floor"]["below_margin"] == 1  # 0.5 is not below 0.5
    assert out["clearance"]["water_surface"]["below_margin"] == 1
    assert out["clearance"]["basin_wall_west"]["below_margin"] == 1
    assert "below_margin" not in out["clearance"]["basin_wall_east"]
    assert by_id["clearance.basin_floor"]["worst_run"] == 2
    assert out["runs"] == {"total": 4, "ok": 3, "diverged": 1, "failed": 0, "invalid": 0}


# --- any finite data: a spread of a few ulps, one beyond the largest float --------------------
_TOP = np.finfo(float).max
_EXTREMES = {
    "ulps": np.array([1.0, 1.0 + 2.0**-52, 1.0 + 2.0**-51, 1.0]),
    "subnormal": np.array([0.0, 5e-324, 1e-323, 0.0]),
    "beyond the largest float": np.array([-1.5e308, 1.5e308, 0.0, 1.0]),
    "both ends": np.array([-_TOP, _TOP]),
}


@pytest.mark.parametrize("values", list(_EXTREMES.values()), ids=list(_EXTREMES))
def test_the_distribution_of_any_finite_values(values):
    """np.histogram refuses 20 bins over a spread of a few ulps ("Too many bins for data
    range") and overflows over a spread beyond 1.8e308; the summary takes both: one bin from
    the least to the largest, or the bins and quantiles taken in a power-of-two unit, each
    value counted once and every edge and quantile finite and ordered."""
    out = _distribution(np.append(values, np.nan))
    assert out["runs"] == values.size
    assert (out["min"], out["max"]) == (values.min(), values.max())
    edges, counts = out["histogram"]["edges"], out["histogram"]["counts"]
    assert sum(counts) == values.size and len(edges) == len(counts) + 1
    assert np.all(np.isfinite(edges)) and np.all(np.diff(edges) > 0)
    assert (edges[0], edges[-1]) == (values.min(), values.max())
    qs = [out[k] for k in ("p01", "p05", "p25", "p50", "p75", "p95")]
    assert np.all(np.isfinite(qs)) and qs == sorted(qs)
    assert values.min() <= qs[0] and qs[-1] <= values.max()


def test_bins_and_quantiles_beyond_the_largest_float_are_the_values_own():
    """Taken in a power-of-two unit (exact), the bins are numpy's of the scaled values scaled
    back, and the median of -1.5e308, 0, 1, 1.5e308 is 0.5 (numpy's own quantile overflows to
    inf or NaN)."""
    v = _EXTREMES["beyond the largest float"]
    counts, edges = histogram(v, 4)
    assert counts.tolist() == [1, 0, 2, 1]
    assert edges.tolist() == [-1.5e308, -0.75e308, 0.0, 0.75e308, 1.5e308]
    assert quantiles(v, [0.5]) == [0.5]
    # Ordinary values are numpy's own, bit for bit (the summaries of existing sweeps).
    w = np.array([0.3, 1.7, 2.9, 0.1, 5.5])
    assert quantiles(w, [0.05, 0.5]) == [float(np.quantile(w, 0.05)), float(np.quantile(w, 0.5))]
    c, e = histogram(w, 20)
    assert np.array_equal(c, np.histogram(w, 20)[0]) and np.array_equal(e, np.histogram(w, 20)[1])
    assert histogram(np.array([2.0, 2.0]), 20)[1][[0, -1]].tolist() == [1.5, 2.5]  # numpy's


def test_every_status_is_counted_and_the_counts_sum_to_the_total(sweep_dir, sweep_reference):
    import pyarrow as pa

    _, table = sweep_reference
    plan = sweep_plan(sweep_dir / "mc.toml")
    status = pa.array(["failed", "ok", "failed", "stopped"])
    table = table.set_column(table.schema.get_field_index("status"), "status", status)
    runs = summarize(plan, table)["runs"]
    assert runs == {
        "total": 4,
        "ok": 1,
        "diverged": 0,
        "failed": 2,
        "invalid": 0,
        "stopped": 1,
    }
    assert sum(v for k, v in runs.items() if k != "total") == runs["total"]
