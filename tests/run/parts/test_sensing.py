"""The instruments and the estimator in the runner: `[sensors]` and `[controller] estimator`,
seeded and deterministic, their trajectory columns and summary, and bad input."""

from __future__ import annotations

import copy
import json

import numpy as np
import pytest

from controllers.protocol import COMMANDED
from controllers.servo import HAT_COLUMNS, UT_COLUMNS
from sim.cli import main
from sim.errors import InputError
from sim.run.parts.sensing import MEAS_COLUMNS
from sim.run.result import BASE_COLUMNS
from sim.run.runner import run_scenario
from sim.run.scenario import parse_scenario
from sim.tomlfile import read_toml

from .conftest import SCENARIOS

LQ_COLUMNS = (*COMMANDED, *UT_COLUMNS)
TANK = SCENARIOS / "tank_test.toml"


def _tank(seed=0, duration=10.0, **sections):
    data = copy.deepcopy(read_toml(TANK))
    data["run"]["seed"] = seed
    data["run"]["duration_s"] = duration
    data["paper_checks"] = []
    data["commands"] = data["commands"][:1]
    for name, table in sections.items():
        data.setdefault(name, {}).update(table)
    return run_scenario(parse_scenario(data, TANK))


def test_noisy_runs_are_deterministic_by_seed_and_the_noise_reaches_the_loop():
    a = _tank(1, sensors={"grade": "paper"})
    b = _tank(1, sensors={"grade": "paper"})
    c = _tank(2, sensors={"grade": "paper"})
    ideal = _tank(1)
    np.testing.assert_array_equal(a.table, b.table)
    assert np.abs(a.table - c.table).max() > 1e-4
    assert np.abs(a.column("z") - ideal.column("z")).max() > 1e-4
    # The trajectory keeps the truth and adds what the LQ read.
    assert a.columns == (*BASE_COLUMNS, *LQ_COLUMNS, *MEAS_COLUMNS)
    assert ideal.columns == (*BASE_COLUMNS, *LQ_COLUMNS)
    z_meas = a.column("z_meas")
    assert (z_meas - a.column("z")).std() == pytest.approx(0.005, rel=0.2)


def test_the_kalman_estimator_adds_estimates_and_their_deviation():
    r = _tank(0, sensors={"grade": "paper"}, controller={"estimator": "kalman"})
    assert r.columns == (*BASE_COLUMNS, *LQ_COLUMNS, *HAT_COLUMNS, *MEAS_COLUMNS)
    t = r.column("t")
    late = t >= 5
    rms = {}
    for c in ("z", "theta", "psi"):
        est = r.column(f"{c}_hat")[late] - r.column(c)[late]
        raw = r.column(f"{c}_meas")[late] - r.column(c)[late]
        rms[c] = np.sqrt(np.mean(est**2)) / np.sqrt(np.mean(raw**2))
    # During the dive (5-10 s) the estimate beats the raw depth and pitch readings; not yet
    # the heading, which the initial turn at 8.4 deg roll leaves behind (docs/estimation.md).
    assert rms["z"] < 0.9 and rms["theta"] < 0.8, rms
    assert np.all(r.column("z_hat_sd") > 0) and np.all(r.column("u_hat_sd") > 0)
    s = r.sensors
    assert s.grade == "paper" and s.estimator == "kalman"
    assert s.kalman.designed_for_grade == "paper"
    assert "HG1700" in s.provenance["gyro.noise_density"]
    # With ideal sensors and a filter designed for them: rejected, the filter needs noise.
    with pytest.raises(InputError, match="needs noisy readings"):
        _tank(0, controller={"estimator": "kalman"})


def test_summary_and_csv_carry_the_sensors(tmp_path):
    path = tmp_path / "noisy.toml"
    path.write_text(
        f'extends = "{(SCENARIOS / "tank_test_noisy.toml").as_posix()}"\nname = "short"\n'
        "[run]\nduration_s = 2.0\n[checks]\nsurface_from_s = 0.0\n"
        "[[commands]]\nt_s = 0.0\nspeed_mps = 1.0\ndepth_m = 0.5\nheading_deg = 60.0\n"
        "[[paper_checks]]\nid = 'roll'\nstatement = 'x'\nkind = 'mean_in_window'\n"
        "signal = 'roll'\nwindow_s = [0.0, 2.0]\ntarget = 8.4\nlimit = 5.0\n"
    )
    assert main(["run", str(path), "--out", str(tmp_path / "o"), "--no-rrd"]) == 0
    summary = json.loads((tmp_path / "o" / "summary.json").read_text())
    assert summary["sensors"]["values"]["dvl"]["rate_hz"] == 5.0
    header = (tmp_path / "o" / "trajectory.csv").read_text().splitlines()[0].split(",")
    assert header[-18:] == [*HAT_COLUMNS, *MEAS_COLUMNS]


@pytest.mark.parametrize(
    ("table", "key"),
    [
        ('grade = "paper"\n[sensors.gyro]\nnoise_density = -1.0\n', "sensors.gyro.noise_density"),
        ('grade = "paper"\n[sensors.dvl]\nrate_hz = 0\n', "sensors.dvl.rate_hz"),
        ('grade = "consumer"\n', "sensors.grade"),
        ("gyro_radps = 0.01\n", "sensors"),
        ("dvl_dropouts_s = [[0.0, 1.0]]\n", "sensors.dvl_dropouts_s"),
    ],
)
def test_cli_exits_2_naming_the_key(tmp_path, capsys, table, key):
    path = tmp_path / "bad.toml"
    base = (SCENARIOS / "tank_test.toml").as_posix()
    path.write_text(f'extends = "{base}"\nname = "bad"\n[sensors]\n{table}')
    assert main(["run", str(path), "--out", str(tmp_path / "out"), "--no-rrd"]) == 2
    err = capsys.readouterr().err.strip()
    assert "\n" not in err and str(path) in err and f"{key}:" in err, err
    assert not (tmp_path / "out").exists()


@pytest.mark.parametrize(
    ("base", "change", "key"),
    [
        ("open_loop_cruise", {"sensors": {"grade": "paper"}}, "sensors"),
        ("tank_test", {"controller": {"estimator_grade": "paper"}}, "controller.estimator_grade"),
        ("tank_test", {"controller": {"kalman": {"Z": 0.01}}}, "controller.kalman"),
        ("tank_test", {"controller": {"estimator": "extended"}}, "controller.estimator"),
    ],
)
def test_sensor_and_estimator_keys_that_do_not_fit_are_bad_input(base, change, key):
    path = SCENARIOS / f"{base}.toml"
    data = copy.deepcopy(read_toml(path))
    for table, values in change.items():
        data.setdefault(table, {}).update(values)
    with pytest.raises(InputError) as err:
        parse_scenario(data, path)
    assert err.value.key == key
