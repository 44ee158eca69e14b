"""`[[disturbances]]` (sim/run/sections/disturbances.py): the keys' defaults, and bad input
through the CLI as exit 2 with one line naming the key: a non-finite or out-of-bound
number, an unknown frame or shape, a window that is empty or past the run's end, or off the
control grid."""

from __future__ import annotations

import pytest

from sim.run.sections.disturbances import MAX_FORCE_N, MAX_MOMENT_NM, DisturbanceEntry
from tests.conftest import SCENARIOS, run_refused

BASE = (
    f'extends = "{SCENARIOS / "open_loop_cruise.toml"}"\n'
    'name = "pushed"\n[run]\nduration_s = 3.0\n\n[[disturbances]]\n'
)


def test_a_disturbance_is_a_body_frame_step_unless_told():
    d = DisturbanceEntry(t_s=1.0, duration_s=2.0, force_N=(0.0, 20.0, 0.0))
    assert (d.frame, d.shape, d.moment_Nm) == ("body", "step", (0.0, 0.0, 0.0))


@pytest.mark.parametrize(
    ("entry", "key", "words"),
    [
        ("t_s = 1.0\nduration_s = 1.0\nforce_N = [nan, 0.0, 0.0]", "force_N", "finite"),
        ('t_s = 1.0\nduration_s = 1.0\nframe = "world"', "frame", "body"),
        ('t_s = 1.0\nduration_s = 1.0\nshape = "sine"', "shape", "ramp"),
        ("t_s = 1.0\nduration_s = 1.0\nforce_N = [0.0, 1.0e7, 0.0]", "force_N", "1e+06"),
        ("t_s = 1.0\nduration_s = 1.0\nforce_N = [-1000001.0, 0.0, 0.0]", "force_N", "MAX_FORCE"),
        ("t_s = 1.0\nduration_s = 1.0\nmoment_Nm = [0.0, 0.0, 3.0e6]", "moment_Nm", "MAX_MOMENT"),
        ("t_s = 1.0\nduration_s = 0.0", "duration_s", "greater than 0"),
        ("t_s = -1.0\nduration_s = 1.0", "t_s", "greater than or equal"),
        ("t_s = 1.0\nduration_s = 1.0\npush = 3.0", "push", "unknown key"),
        ("t_s = 1.0\nduration_s = 1.0\nforce_N = [true, 0.0, 0.0]", "force_N[0]", "valid number"),
        ("t_s = 3.0\nduration_s = 1.0", "disturbances[0].t_s", "run's end"),
        ("t_s = 2.0\nduration_s = 1.5", "disturbances[0].duration_s", "after the run ends"),
        ("t_s = 1.05\nduration_s = 1.0", "disturbances[0].t_s", "control_dt_s"),
        ("t_s = 1.0\nduration_s = 0.25", "disturbances[0].duration_s", "control_dt_s"),
    ],
)
def test_bad_input_is_exit_2_naming_the_key(tmp_path, capsys, entry, key, words):
    code, err = run_refused(tmp_path, BASE + entry + "\n", capsys, "--no-rrd")
    assert code == 2
    assert "disturbances" in err and key in err and words in err, err


def test_the_bounds_are_the_documented_ones():
    """The force bound of issue 25 and the moment bound it gives at the reference length."""
    assert MAX_FORCE_N == 1e6
    assert MAX_MOMENT_NM == 2.5e6
