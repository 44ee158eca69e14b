"""The vehicle steers on what it knows (docs/navigation.md), end to end: the shipped navigation
scenarios run, the truth lies within 2 sigma of the estimate, dead reckoning drifts, the
Monte Carlo gives the margin-breaking probabilities with and without the fixes, and bad
[navigation] input is exit 2 naming the key."""

from __future__ import annotations

import json
import re

import numpy as np

from sim.cli import main
from sim.run.runner import run_batch
from sim.run.scenario import load_scenario, with_overrides
from sim.tomlfile import read_toml
from tests.conftest import SCENARIOS


def _within_2sd(result) -> np.ndarray:
    """(rows, 2) whether the true x and y lie within 2 sigma of the estimate."""
    e = np.column_stack(
        [result.column("x") - result.column("x_hat"), result.column("y") - result.column("y_hat")]
    )
    sd = np.column_stack([result.column("x_hat_sd"), result.column("y_hat_sd")])
    return np.abs(e) <= 2.0 * sd


def test_tank_nav_runs_and_the_truth_lies_within_2_sigma(tmp_path, capsys):
    """tank_nav runs (its summary has the navigation record); over seeds 0-7 the true x and y
    each lie within 2 sigma of the estimate in at least 90% of the samples (a consistent
    filter: 95%), and in every run the error stays under 0.3 m."""
    out = tmp_path / "nav"
    assert main(["run", str(SCENARIOS / "tank_nav.toml"), "--out", str(out), "--no-rrd"]) == 0
    summary = json.loads((out / "summary.json").read_text())
    nav = summary["navigation"]
    assert nav["fixes"] == "lbl" and nav["error"]["max_m"] < 0.3
    assert nav["fixes_count"]["used"] > 150 and nav["fixes_count"]["outliers_used"] == 0
    base = load_scenario(SCENARIOS / "tank_nav.toml")
    results = run_batch([with_overrides(base, {"run": {"seed": s}}) for s in range(8)])
    inside = np.concatenate([_within_2sd(r) for r in results])
    assert inside.mean(axis=0).min() >= 0.9, inside.mean(axis=0)
    assert max(r.navigation.max_error_m for r in results) < 0.3


def test_tank_nav_dr_drifts_measurably():
    """On dead reckoning alone the error grows to tens of cm, several times the fixed run's,
    and the filter's own sigma grows with it (the truth within its 2 sigma)."""
    dr, lbl = run_batch(
        [load_scenario(SCENARIOS / f) for f in ("tank_nav_dr.toml", "tank_nav.toml")]
    )
    assert dr.navigation.final_error_m > 0.2 > 5 * lbl.navigation.final_error_m
    sd = np.hypot(dr.column("x_hat_sd"), dr.column("y_hat_sd"))
    assert sd[-1] > 5 * sd[0] and np.all(np.diff(sd[10:]) > -1e-12)
    assert _within_2sd(dr).mean(axis=0).min() >= 0.9


def test_the_monte_carlo_gives_the_margin_breaking_probabilities(tmp_path, capsys):
    """The shipped Monte Carlo, cut to 8 runs: its summary gives, for the fixes and without
    them, the probability of breaking a basin margin with its Wilson interval, and the sweep
    prints both."""
    data = read_toml(SCENARIOS / "tank_nav_montecarlo.toml")
    data["sampling"]["n"] = 8
    data["base"] = str(SCENARIOS / data["base"])
    text = "\n".join(
        [
            'schema = "auvsim.sweep/1"',
            'name = "nav_mc_short"',
            f'base = "{data["base"]}"',
            '[sampling]\nmethod = "lhs"\nn = 8\nseed = 1\nrun_seed = "per_run"',
            '[navigation.fixes]\nvalues = ["lbl", "none"]',
            '[sensors.dvl.scale_error]\ndist = "uniform"\nlow = -0.03\nhigh = 0.03\nmode = "set"',
        ]
    )
    sweep = tmp_path / "mc.toml"
    sweep.write_text(text, encoding="utf-8")
    out = tmp_path / "mc"
    code = main(["sweep", str(sweep), "--out", str(out), "--workers", "1"])
    assert code in (0, 1)
    printed = capsys.readouterr().out
    for value in ("lbl", "none"):
        assert re.search(
            rf"input\.navigation\.fixes = {value}: a basin margin broken in \d+/4", printed
        )
    summary = json.loads((out / "summary.json").read_text())
    groups = summary["by_input"]["input.navigation.fixes"]
    for g in groups.values():
        b = g["margin_broken"]
        assert b["runs"] == 4 and 0.0 <= b["wilson95"][0] <= b["rate"] <= b["wilson95"][1] <= 1.0
    lbl, none = groups["lbl"], groups["none"]
    assert lbl["navigation_max_error_m"]["max"] < none["navigation_max_error_m"]["p50"]
    assert lbl["margin_broken"]["count"] == 0
    # The file itself: 128 runs, half with the fixes, half without.
    assert read_toml(SCENARIOS / "tank_nav_montecarlo.toml")["sampling"]["n"] == 128


def test_bad_navigation_is_exit_2_naming_the_key(tmp_path, capsys):
    bad = tmp_path / "bad.toml"
    bad.write_text(
        f'extends = "{SCENARIOS / "tank_nav.toml"}"\nname = "bad"\n'
        "[navigation.lbl]\nbeacons = [{ x_m = 40.0, y_m = 0.0, z_m = 1.0 }]\n",
        encoding="utf-8",
    )
    assert main(["run", str(bad), "--out", str(tmp_path / "out")]) == 2
    err = capsys.readouterr().err
    assert "navigation.lbl.beacons[0].x_m" in err and "outside the basin" in err
    assert not (tmp_path / "out").exists()
    negative = tmp_path / "negative.toml"
    negative.write_text(
        f'extends = "{SCENARIOS / "tank_nav.toml"}"\nname = "negative"\n'
        "[navigation.lbl]\nrange_noise_std = -0.05\n",
        encoding="utf-8",
    )
    assert main(["check", "--static", str(negative)]) == 2
    assert "navigation.lbl.range_noise_std" in capsys.readouterr().err
    nothing = tmp_path / "nothing.toml"
    nothing.write_text(
        f'extends = "{SCENARIOS / "tank_nav.toml"}"\nname = "nothing"\n'
        '[navigation]\nfixes = "none"\ndead_reckoning = false\n',
        encoding="utf-8",
    )
    assert main(["run", str(nothing), "--out", str(tmp_path / "out2")]) == 2
    assert "navigation.fixes: no instrument to navigate with" in capsys.readouterr().err
