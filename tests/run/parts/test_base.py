"""A part of the loop (sim/run/parts/base.py): every stage is optional and does nothing by
default; a part implementing only `actuate` plugs into a loop and changes what the propellers
do, and no more."""

from __future__ import annotations

import numpy as np
import pytest

from controllers.protocol import Command, Measurement
from sim.run.loop import Loop
from sim.run.parts.base import Clock, Part
from sim.run.registry import PARTS, PartSpec
from sim.run.runner import run_scenario
from tests.conftest import SCENARIOS, scenario_with

CRUISE = SCENARIOS / "open_loop_cruise.toml"


def test_the_default_stages_change_nothing():
    p = Part()
    meas, cmd = Measurement.empty(2), Command.empty(2)
    before = meas.values.copy(), cmd.values.copy()
    p.begin(0, 0.0)
    p.sense(0, 0.0, meas)
    p.command(0, 0.0, meas, cmd)
    np.testing.assert_array_equal(meas.values, before[0])
    np.testing.assert_array_equal(cmd.values, before[1], strict=True)
    n = np.ones((2, 4))
    assert p.actuate(0, 0.0, n) is n
    marker = object()
    assert p.finish(0, marker) is marker
    assert p.columns == ()
    with pytest.raises(NotImplementedError):
        p.log()


class Halve(Part):
    """A part with one stage: the propellers turn at half the commanded speed."""

    def __init__(self) -> None:
        self.calls: list[int] = []

    def actuate(self, k, t, n_cmd):
        self.calls.append(k)
        return 0.5 * n_cmd


def _drive(loop: Loop):
    while not loop.done:
        loop.act(loop.control.controller(*loop.observe()))
    return loop.finish()[0]


def test_a_part_with_one_stage_plugs_into_the_loop():
    """Registered after the others (sim/run/registry.py), it acts on what they made of the
    commands; the loop calls its one stage and no other."""
    sc = scenario_with(CRUISE, run={"duration_s": 3.0})
    part = Halve()
    loop = Loop([sc], parts=(*PARTS, PartSpec("halve", lambda context: part)))
    assert loop.part("halve") is part
    assert part in loop._stages["actuate"] and part not in loop._stages["sense"]
    halved = _drive(loop)
    assert part.calls == list(range(31))  # every sample, the last one's too
    np.testing.assert_array_equal(halved.table[:, 13:17], 1.3)  # 2.6 rev/s halved
    # What it did is what a scenario at 1.3 rev/s does.
    slow = scenario_with(
        CRUISE, run={"duration_s": 3.0}, open_loop={"steps": [{"t_s": 0.0, "n_rps": [1.3] * 4}]}
    )
    np.testing.assert_array_equal(halved.table, run_scenario(slow).table)


def test_the_clock_gives_each_restarted_vehicle_its_time_on_the_grid():
    clock = Clock(3)
    assert clock.synchronous and clock.run_time_at(7, 0.1) == 7 * 0.1
    clock.restart(np.array([1]), 3, 0.1)
    assert not clock.synchronous and clock.start.tolist() == [0.0, 3 * 0.1, 0.0]
    # (k - k0) periods, as a run started at k0 has it: not k periods minus k0 periods.
    assert clock.run_time_at(10, 0.1).tolist() == [10 * 0.1, 7 * 0.1, 10 * 0.1]
    assert 7 * 0.1 != 10 * 0.1 - 3 * 0.1
