"""`auvsim tune` (sim/cli/tune.py): bad input exits 2 naming the key, before any
simulation."""

from __future__ import annotations

import pytest

from sim.cli import main
from tests.conftest import tune_scenario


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
    path = tune_scenario(tmp_path, checks=checks)
    assert main(["tune", str(path), "--workers", "1", "--out", str(tmp_path / "o"), *extra]) == 2
    assert needle in capsys.readouterr().err
    assert not (tmp_path / "o").exists()


def test_a_pid_scenario_is_tuned_over_its_gains_and_names_them(tmp_path, capsys):
    """A PID scenario: --weights names its gains; an LQ weight is an unknown gain (exit 2,
    before any simulation)."""
    path = tmp_path / "pid.toml"
    path.write_text(
        tune_scenario(tmp_path).read_text().replace("[controller.R]\nuT = 100.0\n", "")
        + '\n[controller]\ntype = "pid"\n'
    )
    out = tmp_path / "o"
    args = ["tune", str(path), "--workers", "1", "--out", str(out), "--weights", "R.uT"]
    assert main(args) == 2
    err = capsys.readouterr().err
    assert "--weights: unknown gain 'R.uT' (known: speed.kp, speed.ki, depth.kp" in err
    assert not out.exists()


def test_a_pid_whose_gains_are_all_zero_exits_2_with_nothing_to_search(tmp_path, capsys):
    """Every gain 0 (the gains file's, through [controller.<table>]): exit 2, one line naming
    the scenario and controller.gains, nothing written."""
    path = tmp_path / "zero.toml"
    text = tune_scenario(tmp_path).read_text().replace("[controller.R]\nuT = 100.0\n", "")
    text += '\n[controller]\ntype = "pid"\n'
    for table, keys in (("speed", "kp ki"), ("depth", "kp ki"), ("pitch", "kp kd")):
        text += f"[controller.{table}]\n" + "".join(f"{k} = 0.0\n" for k in keys.split())
    text += "[controller.heading]\nkp = 0.0\nki = 0.0\nkd = 0.0\n"
    path.write_text(text)
    out = tmp_path / "o"
    assert main(["tune", str(path), "--workers", "1", "--out", str(out)]) == 2
    err = capsys.readouterr().err
    assert f"{path}: controller.gains: nothing to search: every gain" in err
    assert len(err.strip().splitlines()) == 1
    assert not out.exists()
