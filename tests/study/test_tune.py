"""`auvsim tune`: from weights that fail the tank test (R x 100), differential evolution over
log10 R and log10 Q_Z finds weights that pass every check within 12 simulations (two
generations of six), and writes them as a weights file that a scenario can use.

The tank test is shortened to 27 s with the statements that end by then (depth and heading
hold over 15-20 s, speed at 20 s, all four saturated within 20-27 s, the speed dip over
20-27 s instead of 20-30 s): R x 100 fails the depth hold (0.37 m against 0.05 m) and the
speed at 20 s (0.36 m/s against 0.05 m/s)."""

from __future__ import annotations

import json
from pathlib import Path

import pytest

from controllers.config import load_lq_config
from sim.cli import main

from .conftest import SCENARIOS

CHECKS = [
    ("depth_hold", "max_error", "depth", "window_s = [15.0, 19.9]\nlimit = 0.05"),
    ("heading_hold", "max_error", "heading", "window_s = [15.0, 19.9]\nlimit = 2.0"),
    ("speed_at_20s", "error_at", "speed", "t_s = 20.0\nlimit = 0.05"),
    ("all_four_saturated", "all_saturated", None, "window_s = [20.0, 27.0]\nmin_duration_s = 1.0"),
    ("speed_dip", "min_in_window", "speed", "window_s = [20.0, 27.0]\nrange = [0.35, 0.65]"),
]


def _scenario(folder: Path, *, checks: bool = True) -> Path:
    text = f'extends = "{SCENARIOS / "tank_test.toml"}"\nname = "tank_tune_27s"\n'
    if not checks:
        text += "paper_checks = []\n"
    text += "[controller.R]\nuT = 100.0\n[run]\nduration_s = 27.0\n"
    for cid, kind, signal, rest in CHECKS if checks else []:
        text += f'\n[[paper_checks]]\nid = "{cid}"\nstatement = "{cid}"\nkind = "{kind}"\n'
        text += (f'signal = "{signal}"\n' if signal else "") + rest + "\n"
    path = folder / ("tune.toml" if checks else "no_checks.toml")
    path.write_text(text, encoding="utf-8")
    return path


def test_tune_finds_passing_weights_from_failing_ones(tmp_path, capsys):
    out = tmp_path / "tuned"
    args = ["tune", str(_scenario(tmp_path)), "--budget", "12", "--population", "6"]
    args += ["--weights", "R.uT,Q.Z", "--decades", "3", "--workers", "1", "--out", str(out)]
    assert main(args) == 0, capsys.readouterr()
    report = json.loads((out / "tune.json").read_text())
    assert report["start_margin"] < 0  # R x 100 fails
    assert report["start"] == {"R.uT": 100.0, "Q.Z": 2000.0}
    assert report["evaluations"] <= 12
    assert report["passed"] and report["best_margin"] >= 0
    # The checks were measured on a run that read the written file; all pass.
    assert {c["id"] for c in report["checks"]} == {c[0] for c in CHECKS}
    assert all(c["pass"] for c in report["checks"])
    assert min(c["margin"] for c in report["checks"]) == pytest.approx(report["best_margin"])
    # The file is a weights file ready to use, holding the weights found.
    loaded = load_lq_config(out / "weights.toml").config
    assert loaded.R.uT == report["best"]["R.uT"] and loaded.Q.Z == report["best"]["Q.Z"]
    assert loaded.Q.psi == 3000.0  # not searched: as the scenario had it
    assert 1e-1 <= loaded.R.uT <= 1e5  # within 3 decades of 100
    assert (out / "convergence.png").stat().st_size > 1000
    assert len(report["history"]) == 2
    assert report["history"][-1]["best"] == report["best_margin"]


@pytest.mark.parametrize(
    ("extra", "checks", "needle"),
    [
        ([], False, "paper_checks: tune maximises"),
        (["--weights", "Q.heave"], True, "--weights: unknown weight 'Q.heave'"),
        (
            ["--weights", "R.uT", "--budget", "3"],
            True,
            "--budget: must be at least the population (6)",
        ),
        (["--population", "4"], True, "--population: must be at least 5"),
    ],
)
def test_bad_tune_input_exits_2_naming_the_key(tmp_path, capsys, extra, checks, needle):
    path = _scenario(tmp_path, checks=checks)
    assert main(["tune", str(path), "--workers", "1", "--out", str(tmp_path / "o"), *extra]) == 2
    assert needle in capsys.readouterr().err
    assert not (tmp_path / "o").exists()
