"""`[[faults]]` (sim/run/sections/faults.py): each kind's keys, times on the grid and within the
run (the detection too), one fault per thruster. Through a whole run, exit 2:
tests/run/parts/test_faults.py."""

from __future__ import annotations

import pytest

from sim.errors import InputError
from sim.run.sections.faults import FaultEntry
from tests.conftest import SCENARIOS, scenario_with

TANK = SCENARIOS / "tank_test.toml"  # 45 s, control_dt_s = 0.1


def _lost(**keys):
    return {"thruster": 2, "kind": "lost", "t_s": 15.0, **keys}


def test_a_fault_parses_to_its_entry():
    sc = scenario_with(TANK, faults=[_lost(detection_delay_s=0.5)])
    assert sc.faults == [FaultEntry(thruster=2, kind="lost", t_s=15.0, detection_delay_s=0.5)]


@pytest.mark.parametrize(
    ("faults", "key", "detail"),
    [
        (
            [_lost(t_s=44.0, detection_delay_s=2.0)],
            "faults[0].detection_delay_s",
            "the fault would be detected at 46 s, after the run ends at 45 s",
        ),
        (
            [_lost(detection_delay_s=0.05)],
            "faults[0].detection_delay_s",
            "15.05 is not a whole multiple of run.control_dt_s (detection at t_s + "
            "detection_delay_s) = 0.1",
        ),
        ([_lost(t_s=45.5)], "faults[0].t_s", "is after the run ends"),
        ([_lost(), _lost(t_s=20.0)], "faults[1].thruster", "thruster 2 already has faults[0]"),
        ([_lost(n_rps=1.0)], "faults[0]", "'n_rps' does not apply to kind 'lost'"),
    ],
)
def test_bad_faults_name_their_key(faults, key, detail):
    with pytest.raises(InputError) as err:
        scenario_with(TANK, faults=faults)
    assert (err.value.key, err.value.detail) == (key, detail)
