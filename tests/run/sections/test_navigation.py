"""`[navigation]` (sim/run/sections/navigation.py): bad keys named, the tables its fixes need,
beacons and transceivers inside the basin, and a controller to steer on the estimate."""

from __future__ import annotations

import pytest

from sim.errors import InputError
from sim.run.scenario import load_scenario
from tests.conftest import SCENARIOS, scenario_with

MANOEUVRE = SCENARIOS / "open_loop_manoeuvre.toml"


_BEACON = {"x_m": -2.5, "y_m": -2.5, "z_m": 2.5}


@pytest.mark.parametrize(
    ("navigation", "key", "needle"),
    [
        (
            {"fixes": "lbl", "lbl": {"beacons": [{**_BEACON, "x_m": 30.0}]}},
            "navigation.lbl.beacons[0].x_m",
            "outside the basin",
        ),
        (
            {"fixes": "lbl", "lbl": {"beacons": [{**_BEACON, "z_m": 3.0}]}},
            "navigation.lbl.beacons[0].z_m",
            "outside the basin",
        ),
        (
            {"fixes": "usbl", "usbl": {**_BEACON, "y_m": -4.0}},
            "navigation.usbl.y_m",
            "outside the basin",
        ),
        (
            {"fixes": "lbl", "lbl": {"beacons": [_BEACON], "range_noise_std": -0.1}},
            "navigation.lbl.range_noise_std",
            "greater than or equal",
        ),
        (
            {"fixes": "usbl", "usbl": {**_BEACON, "bearing_noise_std": -1.0}},
            "navigation.usbl.bearing_noise_std",
            "greater than or equal",
        ),
        (
            {"fixes": "lbl", "lbl": {"beacons": [_BEACON], "outlier_probability": 1.5}},
            "navigation.lbl.outlier_probability",
            "less than or equal",
        ),
        ({"fixes": "lbl", "lbl": {"beacons": []}}, "navigation.lbl.beacons", "at least 1"),
        ({"dead_reckoning": False}, "navigation.fixes", "no instrument to navigate with"),
        ({"fixes": "lbl"}, "navigation.lbl", "needs its beacons"),
        ({"fixes": "usbl"}, "navigation.usbl", "needs its transceiver"),
        ({"type": "ideal", "fixes": "none"}, "navigation.fixes", 'type = "ekf" only'),
        ({"initial_sd_m": -1.0}, "navigation.initial_sd_m", "greater than or equal"),
        ({"gate_probability": 1.0}, "navigation.gate_probability", "less than"),
        ({"gate_probability": "0.5"}, "navigation.gate_probability", "valid number"),
        ({"fixes": "gps"}, "navigation.fixes", "'none', 'lbl' or 'usbl'"),
        ({"kalman": True}, "navigation.kalman", "unknown key"),
    ],
)
def test_bad_navigation_names_the_key(navigation, key, needle):
    with pytest.raises(InputError) as err:
        scenario_with(SCENARIOS / "tank_waypoints.toml", navigation=navigation)
    assert err.value.key == key, str(err.value)
    assert needle in str(err.value)


def test_navigation_needs_a_controller_and_keeps_its_tables():
    with pytest.raises(InputError) as err:
        scenario_with(MANOEUVRE, navigation={})
    assert err.value.key == "navigation"
    # A table of the other kind may stay, unused (a sweep switches `fixes` by one key).
    sc = scenario_with(SCENARIOS / "tank_nav.toml", navigation={"fixes": "none"})
    assert sc.navigation.fixes == "none" and sc.navigation.lbl is not None
    assert load_scenario(SCENARIOS / "tank_nav.toml").navigation.fixes == "lbl"
