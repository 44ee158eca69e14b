"""The paper-style figures (sim/outputs/plots.py): each curve is its run's column in the
paper's units, the basin, the limits and the waypoints are drawn, the formats and sizes, a
figure directory replaced whole, and bad run data refused."""

from __future__ import annotations

import json
import shutil

import mujoco
import numpy as np
import pytest
from matplotlib.colors import to_rgb
from matplotlib.image import imread
from mpl_toolkits.mplot3d.art3d import Line3DCollection, Poly3DCollection

from sim.cli import main
from sim.errors import InputError
from sim.outputs.files import read_trajectory, trajectory_csv
from sim.outputs.plots import (
    FIGURE_NAMES,
    FIGURE_STEMS,
    figures,
    heading_deg,
    heading_line,
    load_runs,
    panel_grid,
)
from sim.world.tank import make_tank
from sim.world.vehicle_model import load_spec, spec_vehicle_body
from tests.conftest import SCENARIOS, VEHICLE_XML


def _pixels_near(img: np.ndarray, color: str, tol: float = 0.08) -> int:
    return int((np.abs(img[..., :3] - np.array(to_rgb(color))).max(axis=-1) < tol).sum())


def _of(ax, label: str):
    """The one line of `ax` that draws the run labelled `label`."""
    (line,) = [ln for ln in ax.lines if ln.get_label() == label]
    return line


def test_every_figure_plots_the_runs_columns(runs):
    """Each curve of each figure is its run's trajectory column, in the paper's units, against
    the run's time: a figure that drew another column, another run, or radians fails."""
    loaded = load_runs(runs)
    figs = figures(loaded)
    units = {
        "m": lambda x: x,
        "deg": np.degrees,
        "unwrapped deg": lambda x: np.degrees(np.unwrap(x)),
        "heading": heading_deg,
    }
    series = {
        "control_outputs.png": [("u", "m"), ("z", "m"), ("psi", "heading")],
        "angular_velocities.png": [("p", "deg"), ("q", "deg"), ("r", "deg")],
        "attitude.png": [("phi", "unwrapped deg"), ("theta", "deg"), ("psi", "heading")],
    }
    for name, columns in series.items():
        for ax, (column, unit) in zip(figs[name].axes, columns, strict=True):
            for run in loaded:
                line, d = _of(ax, run.label), run.data
                where = f"{name} {column} {run.label}"
                np.testing.assert_allclose(line.get_xdata(), d["t"], err_msg=where)
                np.testing.assert_allclose(line.get_ydata(), units[unit](d[column]), err_msg=where)
    for i, ax in enumerate(figs["propeller_speeds.png"].axes):
        for run in loaded:
            np.testing.assert_array_equal(_of(ax, run.label).get_ydata(), run.data[f"n{i + 1}"])
    ax3d, plan = figs["trajectory_3d.png"].axes
    for run in loaded:
        east, north, depth = _of(ax3d, run.label).get_data_3d()
        np.testing.assert_allclose(east, run.data["y"])
        np.testing.assert_allclose(north, run.data["x"])
        np.testing.assert_allclose(depth, run.data["z"])
        np.testing.assert_allclose(_of(plan, run.label).get_xdata(), run.data["y"])
        np.testing.assert_allclose(_of(plan, run.label).get_ydata(), run.data["x"])


@pytest.mark.parametrize("name", FIGURE_NAMES)
def test_each_png_has_both_runs_drawn(written, name):
    img = imread(written / name)
    # Not blank: a white page with axes has little variance; curves and labels add it.
    assert img[..., :3].std() > 0.05, name
    # Both runs are on the figure, in the first two colours of the cycle (C0, C1).
    assert _pixels_near(img, "C0") > 500, name
    assert _pixels_near(img, "C1") > 500, name


def test_figures_hold_the_data_in_the_papers_units(runs):
    loaded = load_runs(runs)
    figs = figures(loaded)
    tank = loaded[0].data
    ax_u, ax_z, ax_h = figs["control_outputs.png"].axes
    assert "(m/s)" in ax_u.get_ylabel() and "(m)" in ax_z.get_ylabel()
    assert "deg" in ax_h.get_ylabel()
    np.testing.assert_allclose(ax_u.lines[0].get_ydata(), tank["u"])
    np.testing.assert_allclose(ax_u.lines[1].get_ydata(), tank["u_cmd"])
    np.testing.assert_allclose(ax_z.lines[0].get_ydata(), tank["z"])
    lo, hi = ax_z.get_ylim()
    assert lo > hi  # depth grows downwards
    surface_z = make_tank({}, source="default").surface_z_m
    # The axis spans the runs' depths and commands (5% margin); the surface (z = -0.7 m)
    # lies above them, so it is neither drawn nor in the legend (the old figure listed
    # "water surface (z = -0.7 m, above the plot)", a line never drawn).
    assert not [ln for ln in ax_z.lines if ln.get_label().startswith("water surface")]
    assert not [t for t in ax_z.get_legend().get_texts() if "surface" in t.get_text()]
    cruise = loaded[1].data
    depths = np.concatenate([tank["z"], tank["z_cmd"], cruise["z"]])
    span = depths.max() - depths.min()
    assert (lo, hi) == pytest.approx((depths.max() + 0.05 * span, depths.min() - 0.05 * span))
    assert hi > surface_z
    np.testing.assert_allclose(ax_h.lines[0].get_ydata(), np.degrees(tank["psi"]), atol=1e-9)
    # The heading command after the step at 20 s is 80 deg (scenarios/tank_test.toml).
    assert ax_h.lines[1].get_ydata()[-1] == pytest.approx(80.0)
    ax_p = figs["angular_velocities.png"].axes[0]
    np.testing.assert_allclose(ax_p.lines[0].get_ydata(), np.degrees(tank["p"]))
    ax_phi = figs["attitude.png"].axes[0]
    assert ax_phi.get_ylabel() == "roll φ (deg)"
    # Fig. 11's 8.4 deg roll bias, in degrees on the plot.
    assert np.mean(ax_phi.lines[0].get_ydata()[-100:]) == pytest.approx(8.4, abs=0.5)


def test_propeller_figure_has_the_saturation_limits(runs):
    figs = figures(load_runs(runs))
    axes = figs["propeller_speeds.png"].axes
    assert [ax.get_title() for ax in axes] == [
        "n1, upper port",
        "n2, upper starboard",
        "n3, lower port",
        "n4, lower starboard",
    ]
    for ax in axes:
        levels = sorted(
            {line.get_ydata()[0] for line in ax.lines if len(set(line.get_ydata())) == 1}
        )
        assert -2.6 in levels and 5.2 in levels  # n_min, n_max of models/dusauv/dusauv.toml
        assert ax.get_ylim()[0] < -2.6 and ax.get_ylim()[1] > 5.2


def test_trajectory_figure_draws_the_basin(runs):
    figs = figures(load_runs(runs))
    ax3d, plan = figs["trajectory_3d.png"].axes
    grey = [line for line in ax3d.lines if line.get_color() == "0.55"]
    assert len(grey) == 8  # the basin's edges but the surface's, which are its frame
    zlo, zhi = ax3d.get_zlim()
    assert zlo > zhi  # depth down
    [basin] = plan.patches
    assert (basin.get_x(), basin.get_y()) == (-3.0, -3.0)  # east, north of the SW corner
    assert (basin.get_width(), basin.get_height()) == (50.0, 30.0)
    tank = load_runs(runs)[0].data
    np.testing.assert_allclose(plan.lines[0].get_xdata(), tank["y"])  # east on x
    np.testing.assert_allclose(plan.lines[0].get_ydata(), tank["x"])  # north on y


def test_heading_is_wrapped_to_0_360_with_a_gap_through_north():
    t = np.arange(6) * 0.1
    psi = np.radians([350.0, 355.0, 359.0, 1.0, 5.0, -10.0])  # through north, twice
    np.testing.assert_allclose(heading_deg(psi), [350.0, 355.0, 359.0, 1.0, 5.0, 350.0])
    tl, hl = heading_line(t, psi)
    gaps = np.flatnonzero(np.isnan(hl))
    assert gaps.tolist() == [3, 6]  # a NaN where the line would cross the plot
    assert np.isnan(tl[gaps]).all()
    np.testing.assert_allclose(hl[~np.isnan(hl)], heading_deg(psi))
    np.testing.assert_allclose(tl[~np.isnan(tl)], t)
    assert heading_deg(np.radians([-1e-15]))[0] == 0.0


def test_a_turn_through_north_is_drawn_in_0_360(tmp_path):
    """A run whose heading passes north: the plotted heading equals the run's psi wrapped to
    [0, 360), with a gap at the wrap, on a 0-360 axis."""
    run = tmp_path / "north"
    run.mkdir()
    t = np.arange(0.0, 10.05, 0.1)
    psi = np.radians(340.0 + 4.0 * t)  # 340 -> 380 deg
    cols = {c: np.zeros_like(t) for c in ("x", "y", "z", "phi", "theta", "u", "p", "q", "r")}
    cols.update(t=t, psi=psi, n1=t * 0 + 1, n2=t * 0 + 1, n3=t * 0 + 1, n4=t * 0 + 1)
    names = list(cols)
    data = np.column_stack([cols[n] for n in names])
    (run / "trajectory.csv").write_text(
        ",".join(names) + "\n" + "\n".join(",".join(f"{v:.12g}" for v in row) for row in data)
    )
    figs = figures(load_runs([run]))
    for name, index in (("control_outputs.png", 2), ("attitude.png", 2)):
        ax = figs[name].axes[index]
        y = ax.lines[0].get_ydata()
        np.testing.assert_allclose(y[~np.isnan(y)], np.mod(np.degrees(psi), 360.0), atol=1e-9)
        assert np.isnan(y).sum() == 1
        assert ax.get_ylim() == (0.0, 360.0)


def test_n_max_and_n_min_look_different(runs):
    ax = figures(load_runs(runs))["propeller_speeds.png"].axes[0]
    lines = {ln.get_label().split(" =")[0]: ln for ln in ax.lines if "n_m" in ln.get_label()}
    n_max, n_min = lines["n_max"], lines["n_min"]
    assert set(n_max.get_ydata()) == {5.2} and set(n_min.get_ydata()) == {-2.6}
    assert n_max.get_color() != n_min.get_color()
    assert n_max.get_linestyle() != n_min.get_linestyle()
    legend = [t.get_text() for t in ax.get_legend().get_texts()]
    assert "n_max = 5.2 rev/s" in legend and "n_min = -2.6 rev/s" in legend


def _six_thruster_model(path):
    """DUSAUV's MJCF with two more thrusters amidships, pushing to port and starboard: an MJCF
    of K = 6 actuators at sites (the paper's law has four; the figures take any K)."""
    spec = load_spec(VEHICLE_XML)
    body = spec_vehicle_body(spec)
    half = 0.5**0.5
    for k, y in ((5, 0.3), (6, -0.3)):  # MJCF y is port
        name = f"thruster_{k}"
        body.add_site(
            name=name, pos=[0.0, y, 0.0], size=[0.08, 0.04, 0.0], quat=[half, -half, 0, 0]
        )
        spec.add_actuator(name=name, target=name, trntype=mujoco.mjtTrn.mjTRN_SITE)
    path.write_text(spec.to_xml(), encoding="utf-8")
    return path


def test_the_propeller_figure_has_one_panel_per_thruster_for_any_count(runs, tmp_path):
    """A run of six thrusters (n1..n6 and a six-thruster model in its summary.json): six
    panels on 2 x 3, each its own column, named by where its thruster sits; not "seen from the
    stern", which the six do not stand as. Four stay DUSAUV's 2 x 2 seen from the stern."""
    run = tmp_path / "six"
    shutil.copytree(runs[0], run)
    data = read_trajectory(run / "trajectory.csv")
    names = list(data)
    at = names.index("n4") + 1
    data["n5"], data["n6"] = 0.5 * data["n1"], np.full_like(data["n1"], -1.0)
    columns = (*names[:at], "n5", "n6", *names[at:])
    table = np.column_stack([data[c] for c in columns])
    (run / "trajectory.csv").write_text(trajectory_csv(columns, table), encoding="utf-8")
    written = read_trajectory(run / "trajectory.csv")  # as the CSV's decimals have it
    np.testing.assert_allclose(written["n5"], 0.5 * data["n1"], rtol=1e-6)
    summary = json.loads((run / "summary.json").read_text(encoding="utf-8"))
    summary["parameters"]["model_file"] = str(_six_thruster_model(tmp_path / "six.xml"))
    (run / "summary.json").write_text(json.dumps(summary), encoding="utf-8")

    fig = figures(load_runs([run]))["propeller_speeds.png"]
    axes = fig.axes
    assert [ax.get_title() for ax in axes] == [
        "n1, upper aft port",
        "n2, upper aft starboard",
        "n3, lower aft port",
        "n4, lower aft starboard",
        "n5, fore port",
        "n6, fore starboard",
    ]
    assert [ax.get_subplotspec().get_geometry()[:2] for ax in axes] == [(2, 3)] * 6
    for k, ax in enumerate(axes, start=1):
        np.testing.assert_array_equal(_of(ax, "six").get_ydata(), written[f"n{k}"])
    assert fig.get_suptitle() == "Propeller speeds"
    four = figures(load_runs([runs[0]]))["propeller_speeds.png"]
    assert four.get_suptitle() == "Propeller speeds (seen from the stern)"
    assert [ax.get_subplotspec().get_geometry()[:2] for ax in four.axes] == [(2, 2)] * 4
    # Runs of different thruster counts are not overlaid.
    with pytest.raises(InputError, match="has 4 propellers; six has 6"):
        figures(load_runs([run, runs[0]]))


@pytest.mark.parametrize(
    ("count", "grid"),
    [(1, (1, 1)), (2, (1, 2)), (3, (2, 2)), (4, (2, 2)), (6, (2, 3)), (8, (2, 4)), (12, (3, 4))],
)
def test_the_panels_fill_the_figure_row_by_row(count, grid):
    rows, columns = panel_grid(count)
    assert (rows, columns) == grid
    assert (rows - 1) * columns < count <= rows * columns  # no row left empty


def test_waypoints_are_drawn(tmp_path):
    run = tmp_path / "tank_waypoints"
    assert main(["run", str(SCENARIOS / "tank_waypoints.toml"), "--out", str(run), "--no-rrd"]) == 0
    ax3d, plan = figures(load_runs([run]))["trajectory_3d.png"].axes
    [marks] = [c for c in plan.collections if c.get_label() == "waypoints"]
    # East on x, north on y: the scenario's waypoints (x_m, y_m).
    np.testing.assert_allclose(marks.get_offsets(), [[14.0, 6.0], [28.0, 16.0], [40.0, 18.0]])
    assert [t.get_text() for t in plan.texts] == ["0", "1", "2"]
    assert "waypoints" in [t.get_text() for t in plan.get_legend().get_texts()]
    assert len(ax3d.collections) >= 3  # waypoints, and each run's start and end markers


@pytest.mark.parametrize(("fmt", "magic"), [("pdf", b"%PDF"), ("svg", b"<?xml")])
def test_plot_writes_pdf_and_svg(runs, tmp_path, fmt, magic):
    out = tmp_path / fmt
    assert main(["plot", str(runs[0]), "--out", str(out), "--format", fmt]) == 0
    assert sorted(p.name for p in out.iterdir()) == sorted(f"{s}.{fmt}" for s in FIGURE_STEMS)
    for p in out.iterdir():
        assert p.read_bytes()[:5].startswith(magic), p
    if fmt == "svg":
        assert b"<svg" in (out / "control_outputs.svg").read_bytes()[:2000]


def test_plot_dpi_sets_the_png_size(runs, tmp_path):
    out = tmp_path / "small"
    assert main(["plot", str(runs[1]), "--out", str(out), "--dpi", "50"]) == 0
    img = imread(out / "attitude.png")
    assert img.shape[:2] == (450, 600)


def test_a_figure_directory_is_replaced_whole(runs, tmp_path, capsys):
    out = tmp_path / "figs"
    assert main(["plot", str(runs[1]), "--out", str(out), "--format", "svg"]) == 0
    assert main(["plot", str(runs[1]), "--out", str(out)]) == 0
    assert sorted(p.name for p in out.iterdir()) == sorted(FIGURE_NAMES)  # no svg left
    (out / "notes.txt").write_text("mine")
    assert _run_plot(str(runs[1]), "--out", str(out)) == 2
    assert "--out: exists and is not a previous figure directory" in capsys.readouterr().err
    assert (out / "notes.txt").read_text() == "mine"


def test_labels_name_the_runs(runs, tmp_path):
    loaded = load_runs(runs, labels=["tank", "sim"])
    ax_u = figures(loaded)["control_outputs.png"].axes[0]
    assert [t.get_text() for t in ax_u.get_legend().get_texts()] == [
        "tank",
        "tank command",
        "sim",
    ]


def test_a_run_without_summary_uses_the_default_limits_and_basin(runs, tmp_path):
    bare = tmp_path / "bare"
    bare.mkdir()
    (bare / "trajectory.csv").write_bytes((runs[1] / "trajectory.csv").read_bytes())
    figs = figures(load_runs([bare]))
    assert len(figs["trajectory_3d.png"].axes[1].patches) == 1
    levels = {ln.get_ydata()[0] for ln in figs["propeller_speeds.png"].axes[0].lines[1:]}
    assert levels == {-2.6, 5.2}


def _run_plot(*args: str) -> int:
    try:
        return main(["plot", *args])
    except SystemExit as exc:  # argparse's own usage errors
        return int(exc.code)


@pytest.mark.parametrize(
    ("make", "needle"),
    [
        (lambda d: d / "missing", "missing: run directory not found"),
        (lambda d: (d / "empty").mkdir() or d / "empty", "trajectory.csv: missing"),
        (
            lambda d: (
                ((d / "t").mkdir(), (d / "t" / "trajectory.csv").write_text("t,x\n0,1\n"))
                and d / "t"
            ),
            "trajectory.csv: y: missing column",
        ),
        (lambda d: (d / "file.txt").write_text("x") and d / "file.txt", "not a run directory"),
    ],
    ids=["missing", "no-trajectory", "missing-column", "a-file"],
)
def test_bad_run_dir_exits_2_with_one_line_and_writes_nothing(tmp_path, capsys, make, needle):
    src = tmp_path / "src"
    src.mkdir()
    run_dir = make(src)
    out = tmp_path / "figs"
    assert _run_plot(str(run_dir), "--out", str(out)) == 2
    err = capsys.readouterr().err.strip()
    assert needle in err and len(err.splitlines()) == 1
    assert not out.exists()


def _edited_run(runs, tmp_path, csv=None, summary=None):
    """A copy of the open-loop run directory with its trajectory or summary edited."""
    run = tmp_path / "run"
    run.mkdir()
    lines = (runs[1] / "trajectory.csv").read_text().splitlines()
    if csv is not None:
        header = lines[0].split(",")
        column, row, value = csv
        cells = lines[1 + row].split(",")
        cells[header.index(column)] = value
        lines[1 + row] = ",".join(cells)
    (run / "trajectory.csv").write_text("\n".join(lines) + "\n")
    data = json.loads((runs[1] / "summary.json").read_text())
    if summary is not None:
        summary(data)
    (run / "summary.json").write_text(json.dumps(data))
    return run


def _set_width(value):
    def edit(s):
        s["tank"]["width_m"] = value

    return edit


def _set_n_max(value):
    def edit(s):
        s["parameters"]["values"]["thrust"]["n_max"] = value

    return edit


@pytest.mark.parametrize(
    ("csv", "summary", "needle"),
    [
        (("x", 4, "nan"), None, "trajectory.csv: x: line 6: nan is not a finite number"),
        (("u", 0, "inf"), None, "trajectory.csv: u: line 2: inf is not a finite number"),
        (("y", 9, "1e300"), None, "trajectory.csv: y: line 11: 1e+300 m is farther than 1e+09 m"),
        (None, _set_width(1e300), "summary.json: tank.width_m: must be within [0, 1000] m"),
        (None, _set_width("30"), "summary.json: tank.width_m: Input should be a valid number"),
        (None, _set_n_max(float("nan")), "summary.json: parameters.values.thrust.n_max: must be"),
        (None, _set_n_max(True), "summary.json: parameters.values.thrust.n_max: must be"),
    ],
    ids=["nan", "inf", "far", "huge-basin", "string-basin", "nan-limit", "bool-limit"],
)
def test_bad_run_data_exits_2_and_writes_nothing(runs, tmp_path, capsys, csv, summary, needle):
    run = _edited_run(runs, tmp_path, csv, summary)
    out = tmp_path / "figs"
    assert _run_plot(str(run), "--out", str(out)) == 2
    err = capsys.readouterr().err.strip()
    assert needle in err and len(err.splitlines()) == 1, err
    assert not out.exists()


@pytest.fixture(scope="module")
def fault_run(tmp_path_factory):
    """scenarios/tank_fault.toml run: thruster 2 lost at 15 s, detected 0.5 s later."""
    out = tmp_path_factory.mktemp("fault") / "fault"
    assert main(["run", str(SCENARIOS / "tank_fault.toml"), "--out", str(out), "--no-rrd"]) == 0
    return out


TIME_FIGURES = (
    "control_outputs.png",
    "angular_velocities.png",
    "attitude.png",
    "propeller_speeds.png",
)


def _legend_texts(fig) -> list[str]:
    return [t.get_text() for ax in fig.axes if ax.get_legend() for t in ax.get_legend().get_texts()]


def test_a_faults_onset_and_detection_are_marked_on_every_time_axis(fault_run, runs):
    """Every plot against time has a vertical line at the fault's onset and one at its
    detection, at the times of summary.json's events, each named once in the figure's
    legends; a run without the fault adds none."""
    events = json.loads((fault_run / "summary.json").read_text())["events"]
    [onset] = [e["t_s"] for e in events if e["kind"] == "fault"]
    [detected] = [e["t_s"] for e in events if e["kind"] == "fault_detected"]
    assert (onset, detected) == (15.0, 15.5)
    figs = figures(load_runs([fault_run, runs[0]]))
    for name in TIME_FIGURES:
        for ax in figs[name].axes:
            for gid, t_s in (("fault", onset), ("fault_detected", detected)):
                [line] = [ln for ln in ax.lines if ln.get_gid() == gid]
                assert list(line.get_xdata()) == [t_s, t_s], (name, gid)
        texts = _legend_texts(figs[name])
        # Only the fault run has it: its label names the run.
        assert texts.count("thruster 2 lost, t = 15 s (fault)") == 1, (name, texts)
        assert texts.count("thruster 2 lost detected, t = 15.5 s (fault)") == 1, (name, texts)
    plain = figures(load_runs(runs))
    for name in TIME_FIGURES:
        assert not [ln for ax in plain[name].axes for ln in ax.lines if ln.get_gid()], name


def _series(ax) -> set[tuple[bytes, bytes]]:
    """The distinct series drawn on `ax` with a legend label: lines that lie on top of each
    other (the same points) are one series to a reader, whatever their colours."""
    out = set()
    for ln in ax.lines:
        if not ln.get_label().startswith("_"):
            x = np.asarray(ln.get_xdata(), dtype=float)
            y = np.asarray(ln.get_ydata(), dtype=float)
            out.add((x.tobytes(), y.tobytes()))
    return out


def test_legend_entries_are_unique_one_per_drawn_series(fault_run, runs):
    """The fault run and the tank test share their commands: one dashed command line names
    both runs, and every legend lists each distinct series once."""
    figs = figures(load_runs([fault_run, runs[0]]))
    for name, fig in figs.items():
        for ax in fig.axes:
            if ax.get_legend() is None:
                continue
            texts = [t.get_text() for t in ax.get_legend().get_texts()]
            assert len(texts) == len(set(texts)), (name, texts)
            if name != "trajectory_3d.png":
                assert len(texts) == len(_series(ax)), (name, texts)
    ax_u, _, ax_h = figs["control_outputs.png"].axes
    texts = [t.get_text() for t in ax_u.get_legend().get_texts()]
    assert texts[:3] == ["fault", "command (fault, tank_test)", "tank_test"]
    assert [ln.get_label() for ln in ax_h.lines if ln.get_linestyle() == "--"] == [
        "command (fault, tank_test)"
    ]


# --- navigation shown, and the 3-D panel (issue 28) --------------------------------------------
@pytest.fixture(scope="module")
def nav_run(tmp_path_factory):
    """scenarios/tank_nav.toml's run: the waypoints on dead reckoning plus LBL fixes."""
    out = tmp_path_factory.mktemp("nav") / "tank_nav"
    assert main(["run", str(SCENARIOS / "tank_nav.toml"), "--out", str(out), "--no-rrd"]) == 0
    return out


@pytest.fixture(scope="module")
def nav_figs(nav_run):
    return figures(load_runs([nav_run]))


def test_a_navigating_run_gets_the_navigation_figure_and_its_plan_shows_the_estimate(
    nav_run, nav_figs, tmp_path
):
    d = read_trajectory(nav_run / "trajectory.csv")
    assert sorted(nav_figs) == sorted((*FIGURE_NAMES, "navigation.png"))
    ax_x, ax_y, ax_h = nav_figs["navigation.png"].axes
    np.testing.assert_allclose(_of(ax_x, "tank_nav").get_ydata(), d["x"] - d["x_hat"])
    np.testing.assert_allclose(_of(ax_y, "tank_nav").get_ydata(), d["y"] - d["y_hat"])
    err = np.hypot(d["x"] - d["x_hat"], d["y"] - d["y_hat"])
    np.testing.assert_allclose(_of(ax_h, "tank_nav |p − p̂|").get_ydata(), err)
    # The largest error (summary.json's navigation.error.max_m): 0.061 m at t = 2.9 s.
    assert err.max() == pytest.approx(0.0614, abs=5e-4)
    # 2 sigma along the covariance's largest axis, as the recording's navigation plot has it.
    sx, sy, rho = d["x_hat_sd"], d["y_hat_sd"], d["xy_hat_corr"]
    P = np.stack([np.stack([sx**2, rho * sx * sy], -1), np.stack([rho * sx * sy, sy**2], -1)], -2)
    two_sigma = 2.0 * np.sqrt(np.linalg.eigvalsh(P)[:, -1])
    np.testing.assert_allclose(
        _of(ax_h, "tank_nav 2σ, largest axis").get_ydata(), two_sigma, rtol=1e-9
    )
    # The bands' fractions inside 2 sigma: summary.json's within_2sd_x_frac 0.967, _y 0.842.
    summary = json.loads((nav_run / "summary.json").read_text())["navigation"]["error"]
    assert summary["within_2sd_x_frac"] == pytest.approx(0.967, abs=1e-3)
    assert summary["within_2sd_y_frac"] == pytest.approx(0.842, abs=1e-3)
    texts = [t.get_text() for t in ax_x.get_legend().get_texts()]
    assert "tank_nav ±2σ (97% inside)" in texts
    assert "tank_nav ±2σ (84% inside)" in [t.get_text() for t in ax_y.get_legend().get_texts()]
    # The fixes rejected (summary.json's fixes_count.rejected: 6), marked at their samples.
    [rejected] = [c for c in ax_h.collections if c.get_label() == "tank_nav fix rejected"]
    np.testing.assert_allclose(rejected.get_offsets()[:, 0], d["t"][d["fixes_rejected"] > 0])
    assert d["fixes_rejected"].sum() == 6
    # The plan view: the estimated trail beside the true one.
    _, plan = nav_figs["trajectory_3d.png"].axes
    estimate = _of(plan, "tank_nav estimate")
    np.testing.assert_allclose(estimate.get_xdata(), d["y_hat"])
    np.testing.assert_allclose(estimate.get_ydata(), d["x_hat"])
    assert "tank_nav estimate" in [t.get_text() for t in plan.get_legend().get_texts()]
    # `auvsim plot` writes it, and may replace its own directory.
    out = tmp_path / "figs"
    for _ in range(2):
        assert main(["plot", str(nav_run), "--out", str(out)]) == 0
    assert sorted(p.name for p in out.iterdir()) == sorted((*FIGURE_NAMES, "navigation.png"))


def test_runs_that_do_not_navigate_get_no_navigation_figure(runs):
    assert "navigation.png" not in figures(load_runs(runs))


def test_the_3d_path_is_shaded_by_depth_with_its_shadow_and_the_surface_a_frame(nav_run, nav_figs):
    """The old panel: a thin line in a box under a shaded surface plane (a wall seen edge on).
    Now the path is thick and darker deeper, its shadow lies on the floor, and the surface is
    four dotted edges."""
    d = read_trajectory(nav_run / "trajectory.csv")
    tank = make_tank({}, source="default")
    ax3d, _ = nav_figs["trajectory_3d.png"].axes
    assert not [c for c in ax3d.collections if isinstance(c, Poly3DCollection)]
    surface = [ln for ln in ax3d.lines if ln.get_gid() == "surface"]
    assert len(surface) == 4
    for line in surface:
        assert set(line.get_data_3d()[2]) == {tank.surface_z_m}  # -0.7 m
    [shaded] = [c for c in ax3d.collections if c.get_gid() == "depth_shaded"]
    assert isinstance(shaded, Line3DCollection)
    mid = 0.5 * (d["z"][:-1] + d["z"][1:])
    frac = (mid - d["z"].min()) / (d["z"].max() - d["z"].min())  # the run's own depths
    expected = np.array(to_rgb("C0"))[None, :] * (1.0 - 0.65 * frac)[:, None]
    np.testing.assert_allclose(shaded.get_colors()[:, :3], expected, atol=1e-12)
    # The run dives from 1.0 m to 1.4 m (waypoint 1's depth): its shade changes along it.
    assert mid.max() - mid.min() == pytest.approx(0.4, abs=0.05)
    deep, shallow = shaded.get_colors()[np.argmax(mid)], shaded.get_colors()[np.argmin(mid)]
    assert deep[:3].sum() / shallow[:3].sum() == pytest.approx(1.0 - 0.65, abs=0.03)
    [shadow] = [ln for ln in ax3d.lines if ln.get_gid() == "shadow"]
    east, north, z = shadow.get_data_3d()
    np.testing.assert_allclose(east, d["y"])
    np.testing.assert_allclose(north, d["x"])
    assert set(z) == {tank.floor_z_m}
    assert len([ln for ln in ax3d.lines if ln.get_gid() == "drop"]) >= 12


def test_no_start_or_end_marker_covers_a_waypoints_number(nav_run, nav_figs):
    """Waypoint 2's number stood where the run ends: its end marker hid it. The numbers now
    stand away from the nearest marker: none overlaps a marker's square."""
    fig = nav_figs["trajectory_3d.png"]
    _, plan = fig.axes
    fig.canvas.draw()
    d = read_trajectory(nav_run / "trajectory.csv")
    end = plan.transData.transform([d["y"][-1], d["x"][-1]])
    start = plan.transData.transform([d["y"][0], d["x"][0]])
    half = 6.0 / 72.0 * fig.dpi / 2.0 + 1.0  # the markers' half size (6 pt), px, and a pixel

    def covers(box, at) -> bool:
        return box.x0 - half < at[0] < box.x1 + half and box.y0 - half < at[1] < box.y1 + half

    renderer = fig.canvas.get_renderer()
    labels = {t.get_text(): t for t in plan.texts}
    assert sorted(labels) == ["0", "1", "2"]
    for text in labels.values():
        box = text.get_window_extent(renderer)
        assert not covers(box, end) and not covers(box, start), text.get_text()
    # Where the old figure put waypoint 2's number (5 points up and right of it), the end
    # marker covers it: this test fails on the old figure.
    old = plan.annotate("2", labels["2"].xy, textcoords="offset points", xytext=(5, 5))
    fig.canvas.draw()
    assert covers(old.get_window_extent(renderer), end)
    old.remove()


def test_the_water_surface_is_in_the_legend_only_where_it_is_drawn(runs, tmp_path):
    """A run that breaks the surface (one sample at z = -1 m, above the surface at -0.7 m):
    the depth axis reaches it, the dotted line is drawn there and named in the legend."""
    run = _edited_run(runs, tmp_path, csv=("z", 10, "-1.0"))
    _, ax_z, _ = figures(load_runs([run]))["control_outputs.png"].axes
    [surface] = [ln for ln in ax_z.lines if ln.get_label().startswith("water surface")]
    assert surface.get_label() == "water surface (z = -0.7 m)"
    assert set(surface.get_ydata()) == {-0.7}
    lo, hi = ax_z.get_ylim()
    assert hi < -0.7 < lo  # within the axis (depth down: the top is the least z)
    assert "water surface (z = -0.7 m)" in [t.get_text() for t in ax_z.get_legend().get_texts()]
