"""The figures of a run of named actuators (sim/outputs/plots.py, `auvsim plot`): the REMUS
100's propeller_speeds.png is one panel per actuator, as many as the vehicle has, each fin's
angle in degrees and the propeller's speed in rev/s against their limits from summary.json's
`actuators`. The run is tests/outputs/remus_runs.py's."""

from __future__ import annotations

import json
import math
import shutil

import numpy as np
import pytest

from sim.cli import main
from sim.dynamics.fossen_data import load_fossen_vehicle
from sim.errors import InputError
from sim.outputs.files import write_outputs
from sim.outputs.plots import FIGURE_NAMES, figures, load_runs
from tests.outputs.remus_runs import REMUS, remus_run


@pytest.fixture(scope="module")
def remus_dir(tmp_path_factory):
    folder = tmp_path_factory.mktemp("remus")
    out = folder / "run"
    write_outputs(remus_run(folder), out, recording=False)
    return out


@pytest.fixture(scope="module")
def actuators_figure(remus_dir):
    return figures(load_runs([remus_dir]))["propeller_speeds.png"]


def test_auvsim_plot_writes_the_five_figures_of_a_run_of_fins(remus_dir, tmp_path):
    out = tmp_path / "figs"
    assert main(["plot", str(remus_dir), "--out", str(out)]) == 0
    assert sorted(p.name for p in out.iterdir()) == sorted(FIGURE_NAMES)
    for name in FIGURE_NAMES:
        assert (out / name).read_bytes()[:8] == b"\x89PNG\r\n\x1a\n", name


def _limit_lines(ax) -> dict[str, float]:
    return {line.get_gid(): float(line.get_ydata()[0]) for line in ax.lines if line.get_gid()}


def test_one_panel_per_actuator_with_its_limits_in_the_unit_it_shows(actuators_figure):
    vehicle = load_fossen_vehicle(REMUS)
    limits = vehicle.actuator_limits
    axes = actuators_figure.axes
    assert len(axes) == len(vehicle.actuator_names) == len(limits) == 3
    # Fins in degrees (as the attitude), the propeller in rev/s (PVS's 1525 rpm).
    shown = np.array([np.degrees(limits[0]), np.degrees(limits[1]), limits[2]])
    np.testing.assert_allclose(shown, [[-15.0, 15.0], [-15.0, 15.0], [-1525 / 60, 1525 / 60]])
    for ax, (lo, hi) in zip(axes, shown, strict=True):
        lines = _limit_lines(ax)
        assert lines["min"] == pytest.approx(lo, rel=1e-12)
        assert lines["max"] == pytest.approx(hi, rel=1e-12)
        low, high = ax.get_ylim()
        assert low < lo and high > hi
    assert [ax.get_ylabel() for ax in axes] == [
        "rudder δ (deg)",
        "stern_planes δ (deg)",
        "propeller n (rev/s)",
    ]
    assert [ax.get_title() for ax in axes] == [
        "delta_rudder (fin rudder)",
        "delta_stern_planes (fin stern_planes)",
        "n_propeller (propeller propeller)",
    ]
    assert "fin angles (deg)" in actuators_figure.texts[0].get_text()


def test_the_panels_draw_the_logged_values_in_the_unit_they_show(remus_dir, actuators_figure):
    data = load_runs([remus_dir])[0].data
    rudder, _, propeller = actuators_figure.axes
    [line] = [ln for ln in rudder.lines if not ln.get_gid()]
    np.testing.assert_allclose(line.get_ydata(), np.degrees(data["delta_rudder"]))
    # Held at its 15 deg limit once its servo gets there.
    assert float(np.max(line.get_ydata())) == pytest.approx(15.0, abs=1e-9)
    [line] = [ln for ln in propeller.lines if not ln.get_gid()]
    np.testing.assert_allclose(line.get_ydata(), data["n_propeller"])
    assert math.isclose(float(np.median(line.get_ydata())), 20.0, rel_tol=1e-9)


def test_bad_actuators_in_summary_json_name_the_key(remus_dir, tmp_path):
    bad = tmp_path / "bad"
    shutil.copytree(remus_dir, bad)
    summary = json.loads((bad / "summary.json").read_text(encoding="utf-8"))
    summary["actuators"][1]["min"] = "low"
    (bad / "summary.json").write_text(json.dumps(summary), encoding="utf-8")
    with pytest.raises(InputError, match=r"actuators\[1\]\.min: must be a limit in rad"):
        figures(load_runs([bad]))
    # Without its actuators the run's columns are no thrusters the figures know.
    del summary["actuators"]
    (bad / "summary.json").write_text(json.dumps(summary), encoding="utf-8")
    with pytest.raises(InputError, match="n1: missing column"):
        load_runs([bad])
