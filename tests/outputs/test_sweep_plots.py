"""A sweep's figures (sim/outputs/sweep_plots.py): the clearance histograms one panel per
boundary, a check's scatter and a tuner's convergence, each a PNG of its stated size written
atomically, with what it draws in it."""

from __future__ import annotations

import numpy as np
import pytest
from matplotlib.colors import to_rgb
from matplotlib.image import imread

from sim.outputs.sweep_plots import (
    axis_label,
    categorical_inputs,
    check_label,
    check_scatter,
    check_scatter_figure,
    clearance_histograms,
    clearance_histograms_figure,
    colouring_input,
    convergence,
    convergence_figure,
    failure_rates,
    plot_unit,
    scatter_driver,
)
from sim.run.sections.paper_checks import PaperCheck
from tests.conftest import SCENARIOS


def _red_pixels(img: np.ndarray) -> int:
    rgb = img[..., :3]
    return int(((rgb[..., 0] > 0.7) & (rgb[..., 1] < 0.35) & (rgb[..., 2] < 0.35)).sum())


@pytest.mark.parametrize(("panels", "shape"), [(1, (300, 400)), (3, (300, 1200)), (4, (600, 1200))])
def test_one_histogram_panel_per_boundary(tmp_path, panels, shape):
    rng = np.random.default_rng(0)
    values = {f"geom_{i}": rng.normal(1.0, 0.2, 40) for i in range(panels)}
    path = clearance_histograms(values, {}, tmp_path / "h.png")
    assert path == tmp_path / "h.png"
    assert imread(path).shape[:2] == shape  # 3 panels a row, 4 x 3 inches each at 100 dpi
    assert [p.name for p in tmp_path.iterdir()] == ["h.png"]  # no temporary left


def test_the_margin_is_drawn_in_red_and_nan_runs_are_left_out(tmp_path):
    values = {"basin_floor": np.array([0.8, 1.2, np.nan, 1.5, 2.0, 0.9])}
    with_margin = imread(clearance_histograms(values, {"basin_floor": 1.0}, tmp_path / "m.png"))
    without = imread(clearance_histograms(values, {"basin_floor": None}, tmp_path / "n.png"))
    assert _red_pixels(with_margin) > _red_pixels(without) + 100
    empty = clearance_histograms({"basin_floor": np.array([np.nan])}, {}, tmp_path / "e.png")
    assert imread(empty).shape[:2] == (300, 400)


def test_a_scatter_marks_failing_runs_red(tmp_path):
    x = np.linspace(0.0, 1.0, 30)
    y = x**2
    all_pass = imread(
        check_scatter(
            x,
            y,
            np.ones(30, bool),
            xlabel="x",
            ylabel="y",
            title="t",
            bounds=[0.5],
            path=tmp_path / "a.png",
        )
    )
    some_fail = imread(
        check_scatter(
            x, y, y < 0.5, xlabel="x", ylabel="y", title="t", bounds=[0.5], path=tmp_path / "b.png"
        )
    )
    assert all_pass.shape[:2] == some_fail.shape[:2] == (450, 600)
    assert _red_pixels(some_fail) > _red_pixels(all_pass) + 20


def test_convergence_draws_the_best_and_the_median_with_the_pass_line(tmp_path):
    path = convergence(
        [6, 12, 18], [-0.3, 0.1, 0.2], [-0.8, -0.2, 0.0], title="tune", path=tmp_path / "c.png"
    )
    img = imread(path)
    assert img.shape[:2] == (400, 600)
    assert _red_pixels(img) > 50  # the pass line at 0
    assert img[..., :3].std() > 0.05


DEPTH_HOLD = PaperCheck(
    id="depth_hold",
    statement="Over 15-20 s depth stays within 0.05 m of 0.5 m",
    kind="max_error",
    signal="depth",
    window_s=(15.0, 19.9),
    limit=0.05,
)


def test_the_scatters_axes_are_named_with_their_units():
    """The sweep hands the scatter its column names (`input.initial.psi_deg`) and the check's
    id: the axes read as quantities with units, the value's as its check measures it."""
    x = np.linspace(-5.0, 5.0, 20)
    y = 0.04 + 0.003 * x
    fig = check_scatter_figure(
        x,
        y,
        y < 0.05,
        xlabel="input.initial.psi_deg",
        ylabel="depth_hold (measured)",
        title=DEPTH_HOLD.statement,
        bounds=[0.05],
        check=DEPTH_HOLD,
    )
    [ax] = fig.axes
    assert ax.get_xlabel() == "initial heading ψ (deg)"
    assert ax.get_ylabel() == "largest |depth error|, 15–19.9 s (m)"
    # A basin margin's check, as the sweep names it: its clearance in metres.
    fig = check_scatter_figure(
        x,
        y,
        y < 0.05,
        xlabel="input.rigid_body.y_G",
        ylabel="clearance.basin_floor (measured)",
        title="t",
        bounds=[1.0],
    )
    assert fig.axes[0].get_xlabel() == "rigid body y_G (m)"
    assert fig.axes[0].get_ylabel() == "minimum clearance to the basin floor (m)"


@pytest.mark.parametrize("sweep", ["tank_montecarlo.toml", "tank_nav_montecarlo.toml"])
def test_every_input_and_check_of_the_shipped_sweeps_has_a_unit(sweep):
    """Every numeric input column a shipped sweep makes, and every check of its base, is
    labelled with a unit in parentheses and without the column's raw spelling."""
    from sim.study.sweep.plan import plan_sweep
    from sim.study.sweep.spec import load_sweep

    plan = plan_sweep(load_sweep(SCENARIOS / sweep))
    numeric = [c for c, v in plan.inputs.items() if not isinstance(v[0], str)]
    labels = {c: axis_label(c) for c in numeric}
    labels |= {c.id: check_label(c.id, c) for c in plan.checks}
    labels |= {g: axis_label(f"clearance.{g} (measured)") for g in plan.geoms}
    for name, label in labels.items():
        assert label.endswith(")") and "(" in label, (name, label)
        assert "input." not in label and "_deg" not in label and "_m " not in label, label
    assert len(set(labels.values())) == len(labels)  # no two inputs read alike


def _inside(fig, text) -> bool:
    fig.canvas.draw()
    box, frame = text.get_window_extent(), fig.bbox
    return frame.x0 <= box.x0 and box.x1 <= frame.x1 and frame.y0 <= box.y0 and box.y1 <= frame.y1


def test_a_long_title_is_wrapped_inside_the_figure():
    """A tune of every LQ weight names ten of them: drawn on one line, the title runs past
    the figure's edges; wrapped, its rendered box lies inside, every word kept."""
    names = "Q.u, Q.q, Q.r, Q.Z, Q.theta, Q.psi, Q.int_u, Q.int_Z, Q.int_psi, R.uT"
    title = f"auvsim tune tank_test: {names}"
    fig = convergence_figure([6, 12], [-0.3, 0.1], [-0.8, -0.2], title=title)
    [ax] = fig.axes
    assert _inside(fig, ax.title)
    assert ax.title.get_text().split() == title.split()
    assert "\n" in ax.title.get_text()
    # The same title unwrapped does not fit: the test would catch a title left as it is.
    ax.set_title(title, fontsize=9)
    assert not _inside(fig, ax.title)
    # A short one stays on one line.
    short = convergence_figure([6], [0.1], [0.0], title="auvsim tune tank_test: Q.Z")
    assert short.axes[0].title.get_text() == "auvsim tune tank_test: Q.Z"


_TOP = np.finfo(float).max
_EXTREMES = {
    "ulps": np.array(
        [2.7458261441252514, 2.745826144125252, 2.7458261441252514, 2.745826144125252]
    ),
    "subnormal": np.array([0.0, 5e-324, 1e-323, 0.0]),
    "beyond the largest float": np.array([-1.5e308, 1.5e308, 0.0, 1.0]),
    "both ends": np.array([-_TOP, _TOP, 0.0, 1.0]),
}


@pytest.mark.parametrize("values", list(_EXTREMES.values()), ids=list(_EXTREMES))
def test_any_finite_values_draw(tmp_path, values):
    """matplotlib's hist asks numpy for 5 bins over four clearances a few ulps apart, which
    numpy refuses ("Too many bins for data range"), and its transforms overflow near the
    largest float: both figures draw whatever finite values a sweep gives, at their size."""
    hist = clearance_histograms({"basin_floor": values}, {"basin_floor": 1.0}, tmp_path / "h.png")
    assert imread(hist).shape[:2] == (300, 400)
    passed = np.array([True, False, True, False])
    scatter = check_scatter(
        values,
        values,
        passed,
        xlabel="x",
        ylabel="y",
        title="t",
        bounds=[1.0],
        path=tmp_path / "s.png",
    )
    assert imread(scatter).shape[:2] == (450, 600)
    assert sorted(p.name for p in tmp_path.iterdir()) == ["h.png", "s.png"]


def test_values_beyond_what_matplotlib_draws_are_drawn_in_a_named_unit():
    assert plot_unit(np.array([0.5, -0.9e300, np.nan])) == 1.0
    assert plot_unit(np.array([1.0, -1.5e308, np.inf])) == 1e308
    assert plot_unit(np.array([np.nan]), np.array([])) == 1.0
    v = _EXTREMES["beyond the largest float"]
    fig = check_scatter_figure(
        v,
        np.arange(4.0),
        np.ones(4, bool),
        xlabel="input.initial.psi_deg",
        ylabel="y",
        title="t",
        bounds=[],
    )
    ax = fig.axes[0]
    assert ax.get_xlabel() == "initial heading ψ (deg), in units of 1e+308"
    assert ax.get_ylabel() == "y"
    lo, hi = ax.get_xlim()
    assert lo < -1.5 and 1.5 < hi < 2.0


# --- issue 28: -0.000, and the scatter coloured by a list input ---------------------------------
@pytest.mark.parametrize(
    ("least", "shown"),
    [(-1e-4, "0.000"), (-0.0, "0.000"), (-4.9e-4, "0.000"), (-6e-4, "-0.001"), (0.25, "0.250")],
)
def test_a_histogram_title_never_reads_minus_zero(least, shown):
    """The old title of a run touching its boundary read "min -0.000 m"."""
    fig = clearance_histograms_figure({"basin_floor": np.array([least, 0.5, 1.0])}, {})
    assert fig.axes[0].get_title() == f"basin_floor (min {shown} m)"


def _nav_sweep(n: int = 40):
    """A navigation sweep's columns: half the runs on LBL fixes, half on dead reckoning, a DVL
    scale error in +-3%; the dead-reckoning runs fail where the scale error is large."""
    rng = np.random.default_rng(3)
    fixes = np.array(["lbl", "none"] * (n // 2), dtype=object)
    scale = rng.uniform(-0.03, 0.03, n)
    clearance = np.where(fixes == "none", 1.2 - 20.0 * np.abs(scale), 1.5 + scale)
    passed = clearance >= 1.0
    cols = {
        "input.navigation.fixes": fixes,
        "input.sensors.dvl.scale_error": scale,
        "input.surface.waves": np.array([True, True, False, False] * (n // 4)),
        "input.run.label": np.array(["same"] * n, dtype=object),
        "status": np.array(["ok"] * n, dtype=object),
    }
    return cols, clearance, passed


def test_the_list_input_that_tells_the_failures_apart_colours_the_scatter():
    cols, clearance, passed = _nav_sweep()
    categories = categorical_inputs(cols)
    # Names and switches, not numbers, and not a constant list input.
    assert sorted(categories) == ["input.navigation.fixes", "input.surface.waves"]
    rates = failure_rates(cols["input.navigation.fixes"], passed)
    assert list(rates) == ["lbl", "none"]
    assert rates["lbl"] == 0.0
    assert rates["none"] == pytest.approx(float(np.mean(~passed[1::2])))
    assert rates["none"] > 0.3
    waves = failure_rates(cols["input.surface.waves"], passed)
    assert list(waves) == ["false", "true"]
    assert max(waves.values()) - min(waves.values()) < rates["none"]
    name, values = colouring_input(categories, passed)
    assert name == "input.navigation.fixes" and values is cols["input.navigation.fixes"]
    assert colouring_input(categories, np.ones_like(passed)) is None  # nothing to tell apart
    fig = check_scatter_figure(
        cols["input.sensors.dvl.scale_error"],
        clearance,
        passed,
        xlabel="input.sensors.dvl.scale_error",
        ylabel="clearance.basin_wall (measured)",
        title="t",
        bounds=[1.0],
        colour_by=(name, values),
    )
    ax = fig.axes[0]
    drawn = {c.get_label(): c for c in ax.collections}
    n_fail = int((~passed).sum())
    assert sorted(drawn) == sorted(
        ["lbl: pass (20)", "lbl: fail (0)", f"none: pass ({20 - n_fail})", f"none: fail ({n_fail})"]
    )
    # Each value its colour (LBL blue, dead reckoning orange), whether it passes or fails.
    for label, colour in (("lbl: pass", "tab:blue"), ("none: fail", "tab:orange")):
        [c] = [c for k, c in drawn.items() if k.startswith(label)]
        np.testing.assert_allclose(c.get_facecolor()[0][:3], to_rgb(colour))
    [fails] = [c for k, c in drawn.items() if k.startswith("none: fail")]
    np.testing.assert_allclose(
        np.sort(fails.get_offsets()[:, 0]), np.sort(cols["input.sensors.dvl.scale_error"][~passed])
    )
    assert ax.get_legend().get_title().get_text() == "navigation fixes"
    assert ax.get_xlabel() == "dvl scale error (dimensionless)"


def test_the_scatter_is_drawn_against_the_first_ranked_cause_not_the_run_seed():
    """In a 24-run navigation sweep the run seed ranked first (rho +0.22) and the scatter was
    drawn against it; a seed only names a run's draws."""
    seed = {"input": "input.run.seed", "spearman_rho": 0.22, "p_value": 0.3}
    dvl = {"input": "input.sensors.dvl.scale_error", "spearman_rho": -0.18, "p_value": 0.4}
    assert scatter_driver([seed, dvl]) is dvl
    assert scatter_driver([dvl, seed]) is dvl
    assert scatter_driver([seed]) is seed  # nothing else ranked: the seed, as before
    assert scatter_driver([]) is None
