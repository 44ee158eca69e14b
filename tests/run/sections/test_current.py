"""`[current]` (sim/run/sections/current.py): one form of the horizontal current, the keys of
the profile's kind, an increasing table, and a time constant for each variation."""

from __future__ import annotations

import pytest

from sim.errors import InputError
from tests.conftest import SCENARIOS, scenario_with

MANOEUVRE = SCENARIOS / "open_loop_manoeuvre.toml"


@pytest.mark.parametrize(
    ("current", "key"),
    [
        ({"speed_mps": -0.1, "direction_deg": 0.0}, "current.speed_mps"),
        ({"speed_mps": 0.1}, "current.direction_deg"),
        ({"speed_mps": 0.1, "direction_deg": 0.0, "north_mps": 0.1}, "current.north_mps"),
        ({}, "current"),
        ({"north_mps": 0.1, "profile": {"kind": "log"}}, "current.profile.kind"),
        (
            {"north_mps": 0.1, "profile": {"kind": "linear", "z_ref_m": 0.0}},
            "current.profile.shear_per_m",
        ),
        (
            {"north_mps": 0.1, "profile": {"kind": "uniform", "factors": [1.0]}},
            "current.profile.factors",
        ),
        (
            {
                "north_mps": 0.1,
                "profile": {"kind": "table", "depths_m": [0.0, 2.0, 1.0], "factors": [1, 1, 1.0]},
            },
            "current.profile.depths_m[2]",
        ),
        (
            {
                "north_mps": 0.1,
                "profile": {"kind": "table", "depths_m": [0.0, 1.0, 1.0], "factors": [1, 1, 1.0]},
            },
            "current.profile.depths_m[2]",
        ),
        (
            {
                "north_mps": 0.1,
                "profile": {"kind": "table", "depths_m": [0.0, 2.0], "factors": [1.0]},
            },
            "current.profile.factors",
        ),
        (
            {"north_mps": 0.1, "variation": {"speed_std_mps": 0.1, "speed_tau_s": 0.0}},
            "current.variation.speed_tau_s",
        ),
        (
            {"north_mps": 0.1, "variation": {"direction_std_deg": 5.0}},
            "current.variation.direction_tau_s",
        ),
        ({"north_mps": 0.1, "variation": {"seed": -1}}, "current.variation.seed"),
        ({"north_mps": "fast"}, "current.north_mps"),
        ({"north_mps": 0.1, "swirl": 1.0}, "current.swirl"),
    ],
    ids=[
        "negative-speed",
        "speed-without-direction",
        "both-forms",
        "empty",
        "unknown-profile",
        "linear-without-shear",
        "key-of-another-kind",
        "depths-not-increasing",
        "depths-repeated",
        "factors-short",
        "zero-time-constant",
        "std-without-time-constant",
        "negative-seed",
        "string",
        "unknown-key",
    ],
)
def test_bad_current_input_names_the_key(current, key):
    with pytest.raises(InputError) as info:
        scenario_with(MANOEUVRE, current=current)
    assert info.value.key == key, str(info.value)
