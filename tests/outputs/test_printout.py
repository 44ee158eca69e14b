"""The run's printout lines (sim/outputs/printout.py): the navigation line gives the run's
largest navigation error with its time, the RMS error and the fixes used and rejected, as
the run's record has them; a run without [navigation] prints none."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest

from sim.api import load_scenario, run_scenario
from sim.outputs.printout import navigation_summary_line
from tests.conftest import SCENARIOS


@pytest.fixture(scope="module")
def nav_run():
    return run_scenario(load_scenario(SCENARIOS / "tank_nav.toml"))


def test_the_navigation_line_gives_the_largest_error_its_time_the_rms_and_the_fixes(nav_run):
    nav = nav_run.navigation
    # The line's numbers are the trajectory's: |p - p_hat| largest at its time, and its RMS.
    err = np.hypot(
        nav_run.column("x") - nav_run.column("x_hat"), nav_run.column("y") - nav_run.column("y_hat")
    )
    k = int(np.argmax(err))
    assert err[k] == pytest.approx(0.0614, abs=5e-4)
    assert nav_run.column("t")[k] == pytest.approx(2.9)
    assert float(np.sqrt(np.mean(err**2))) == pytest.approx(0.0307, abs=5e-4)
    assert int(nav_run.column("fixes_used").sum()) == nav.counts["used"] == 198
    assert nav.counts["rejected"] == 6
    assert navigation_summary_line(nav_run) == (
        "navigation (ekf, lbl fixes): largest error 0.061 m at t = 2.9 s, RMS 0.031 m; "
        "fixes used 198, rejected 6 (of 204 received)"
    )


def test_dead_reckoning_says_no_fixes_and_a_run_without_navigation_prints_nothing(nav_run):
    dr = dataclasses.replace(
        nav_run.navigation, fixes="none", max_error_m=1.23456, max_error_t_s=40.5, rms_error_m=0.5
    )
    line = navigation_summary_line(dataclasses.replace(nav_run, navigation=dr))
    assert line == (
        "navigation (ekf, dead reckoning): largest error 1.235 m at t = 40.5 s, RMS 0.500 m; "
        "no fixes"
    )
    assert navigation_summary_line(dataclasses.replace(nav_run, navigation=None)) is None
