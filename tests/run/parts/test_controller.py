"""The controller's part (sim/run/parts/controller.py): its columns and logged values, its
events and designs in each vehicle's result, and its restart with the vehicles' seeds."""

from __future__ import annotations

from types import SimpleNamespace

import numpy as np

from sim.events import Event
from sim.run.parts.controller import ControllerPart


def _control(restarted: list, *, provenance=None):
    return SimpleNamespace(
        columns=("a", "b"),
        logged=lambda: np.array([[1.0, 2.0], [3.0, 4.0]]),
        events=lambda i: [Event(t_s=1.5 * (i + 1), what=f"design of {i}")],
        provenance=provenance if provenance is not None else [],
        restart=lambda which, seeds: restarted.append((which.tolist(), seeds.tolist())),
    )


def test_it_logs_the_controllers_columns_and_restarts_it_with_the_seeds():
    restarted: list = []
    part = ControllerPart(_control(restarted))
    assert part.columns == ("a", "b")
    np.testing.assert_array_equal(part.log(), [[1.0, 2.0], [3.0, 4.0]])
    part.restart(np.array([1]), np.array([42]))
    assert restarted == [([1], [42])]


def test_its_events_follow_the_results_and_its_designs_are_the_vehicles_own():
    part = ControllerPart(_control([], provenance=[["p0"], ["p1", "q1"]]))
    earlier = Event(t_s=0.5, what="contact")
    result = SimpleNamespace(events=[earlier], designs=[])
    out = part.finish(1, result)
    assert [e.what for e in out.events] == ["contact", "design of 1"]
    assert out.designs == ["p1", "q1"]
    plain = ControllerPart(_control([])).finish(0, SimpleNamespace(events=[], designs=[]))
    assert plain.designs == []


def test_a_controller_that_keeps_nothing_is_not_restarted():
    control = _control([])
    control.restart = None
    ControllerPart(control).restart(np.array([0]), np.array([1]))  # nothing to call
