"""Which vehicles of a batch share a key (sim/run/grouping.py)."""

from __future__ import annotations

import numpy as np

from sim.run.grouping import groups


def test_groups_are_the_vehicles_sharing_a_key_in_first_seen_order():
    assert [g.tolist() for g in groups(["b", "a", "b", "c", "a"])] == [[0, 2], [1, 4], [3]]
    assert groups([]) == []


def test_every_vehicle_is_in_exactly_one_group_as_an_index_array():
    keys = ["x", "y", "x", "x", "z", "y"]
    found = groups(keys)
    assert all(g.dtype.kind == "i" for g in found)
    assert sorted(np.concatenate(found).tolist()) == list(range(len(keys)))
    assert all(len({keys[i] for i in g}) == 1 for g in found)
