"""The section-5 tank test, reproduced: every statement of the paper, asserted on one run."""

from __future__ import annotations

import copy
import json

import numpy as np
import pytest

from sim.cli import main
from sim.outputs.files import read_trajectory
from sim.run.paper_checks import saturation_mask
from sim.run.runner import run_scenario
from sim.run.scenario import load_scenario, parse_scenario
from sim.tomlfile import read_toml
from tests.conftest import SCENARIOS

TANK = SCENARIOS / "tank_test.toml"


@pytest.fixture(scope="module")
def result():
    return run_scenario(load_scenario(TANK))


@pytest.fixture(scope="module")
def checks(result):
    return {c["id"]: c for c in result.paper_checks}


def test_the_run_completes_with_the_controller_columns(result):
    assert result.status == "ok"
    for col in ("u_cmd", "z_cmd", "psi_cmd", "uT1", "uT2", "uT3", "uT4"):
        assert col in result.columns
    assert result.table.shape[0] == 451
    # The heading command steps at 20 s (60 -> 80 deg), the others hold.
    t, psi_cmd = result.column("t"), np.degrees(result.column("psi_cmd"))
    assert psi_cmd[t < 19.95] == pytest.approx(60.0)
    assert psi_cmd[t >= 20.0] == pytest.approx(80.0)
    assert result.column("u_cmd") == pytest.approx(1.0)
    assert result.column("z_cmd") == pytest.approx(0.5)


def test_depth_held_over_15_to_20_s(checks, result):
    t, z = result.column("t"), result.column("z")
    w = (t >= 15) & (t < 20)
    assert np.abs(z[w] - 0.5).max() < 0.05
    assert checks["depth_hold"]["pass"] and checks["depth_hold"]["measured"] < 0.05


def test_heading_held_over_15_to_20_s(checks, result):
    t, psi = result.column("t"), np.degrees(result.column("psi"))
    w = (t >= 15) & (t < 20)
    assert np.abs(psi[w] - 60.0).max() < 2.0
    assert checks["heading_hold"]["pass"]


def test_speed_at_20_s(checks, result):
    t, u = result.column("t"), result.column("u")
    assert abs(u[np.argmin(np.abs(t - 20.0))] - 1.0) < 0.05
    assert checks["speed_at_20s"]["pass"]


def test_all_four_saturated_after_the_heading_change(checks, result):
    t = result.column("t")
    together = saturation_mask(result).all(axis=1) & (t >= 20) & (t <= 27)
    # Rows are 0.1 s apart: at least 10 consecutive rows with all four at a limit.
    runs = np.diff(np.flatnonzero(np.diff(np.r_[0, together.astype(int), 0])))[::2]
    assert runs.max() * 0.1 >= 1.0
    assert checks["all_four_saturated"]["pass"]
    # Section 5: from 20 s to about 25 s.
    assert checks["all_four_saturated"]["start_s"] == pytest.approx(20.0, abs=0.2)
    assert checks["all_four_saturated"]["measured"] == pytest.approx(5.0, abs=1.0)


def test_speed_dips_to_about_half(checks, result):
    t, u = result.column("t"), result.column("u")
    low = u[(t >= 20) & (t <= 30)].min()
    assert 0.35 <= low <= 0.65
    assert checks["speed_dip"]["pass"]


def test_recovers_speed_and_new_heading(checks, result):
    t, u, psi = result.column("t"), result.column("u"), np.degrees(result.column("psi"))
    last = t >= 43.0
    assert np.abs(u[last] - 1.0).max() < 0.05
    assert np.abs(psi[last] - 80.0).max() < 2.0
    assert checks["speed_recovered"]["pass"] and checks["heading_recovered"]["pass"]


def test_roll_bias(checks, result):
    t, phi = result.column("t"), np.degrees(result.column("phi"))
    assert abs(phi[t >= 35.0].mean() - 8.4) < 0.5
    assert checks["roll_bias"]["pass"]


def test_every_paper_check_passes(checks):
    assert len(checks) == 8
    assert all(c["pass"] for c in checks.values()), {k: c["measured"] for k, c in checks.items()}


def test_gain_scheduling_beats_the_fixed_design_gains(result):
    """Gains at the commanded 1 m/s hold depth better than the paper's u0 = 2 m/s design."""
    data = copy.deepcopy(read_toml(TANK))
    data["controller"]["design"] = {"schedule": "fixed"}
    fixed = run_scenario(parse_scenario(data, TANK))
    err = {}
    for name, r in (("scheduled", result), ("fixed", fixed)):
        c = {x["id"]: x for x in r.paper_checks}
        err[name] = c["depth_hold"]["measured"]
    assert err["scheduled"] < 0.05 < err["fixed"]


def test_cli_writes_paper_checks_and_controller_columns(tmp_path):
    assert main(["run", str(TANK), "--out", str(tmp_path / "tt")]) == 0
    summary = json.loads((tmp_path / "tt" / "summary.json").read_text())
    assert {c["id"] for c in summary["paper_checks"]} >= {"depth_hold", "speed_dip", "roll_bias"}
    assert all(c["pass"] for c in summary["paper_checks"])
    traj = read_trajectory(tmp_path / "tt" / "trajectory.csv")
    assert list(traj)[17:] == ["u_cmd", "z_cmd", "psi_cmd", "uT1", "uT2", "uT3", "uT4"]
