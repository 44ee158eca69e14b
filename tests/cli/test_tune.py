"""`auvsim tune` (sim/cli/tune.py): bad input exits 2 naming the key, before any
simulation."""

from __future__ import annotations

from pathlib import Path

import pytest

from sim.cli import main
from tests.conftest import SCENARIOS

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


def test_a_pid_scenario_is_tuned_over_its_gains_and_names_them(tmp_path, capsys):
    """A PID scenario: --weights names its gains; an LQ weight is an unknown gain (exit 2,
    before any simulation)."""
    path = tmp_path / "pid.toml"
    path.write_text(
        _scenario(tmp_path).read_text().replace("[controller.R]\nuT = 100.0\n", "")
        + '\n[controller]\ntype = "pid"\n'
    )
    out = tmp_path / "o"
    args = ["tune", str(path), "--workers", "1", "--out", str(out), "--weights", "R.uT"]
    assert main(args) == 2
    err = capsys.readouterr().err
    assert "--weights: unknown gain 'R.uT' (known: speed.kp, speed.ki, depth.kp" in err
    assert not out.exists()
