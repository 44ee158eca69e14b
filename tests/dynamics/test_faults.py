"""Thruster faults as data (sim/dynamics/faults.py): what a lost, stuck, degraded or limited
thruster does with its command, over a batch of vehicles; what the controller knows and when;
the fault events; and the schedule's own checks."""

from __future__ import annotations

import numpy as np
import pytest

from sim.dynamics.faults import (
    Fault,
    apply_faults,
    failed_mask,
    fault_events,
    known_health,
    no_faults,
    schedule_from_faults,
)
from sim.dynamics.hydro import ForceLaw, thruster_loads

N_MIN, N_MAX = -2.6, 5.2


def _schedule():
    """Three vehicles: v0 healthy; v1 thruster 2 lost at 1 s (detected at 1.5 s) and
    thruster 3 degraded to 0.4 at 2 s; v2 thruster 1 stuck at 4 rev/s, thruster 4 limited
    to [0, 3] rev/s, both at 0.5 s and detected at once."""
    return schedule_from_faults(
        [
            [],
            [
                Fault(thruster=2, kind="lost", t_s=1.0, detection_delay_s=0.5),
                Fault(thruster=3, kind="degraded", t_s=2.0, thrust_factor=0.4),
            ],
            [
                Fault(thruster=1, kind="stuck", t_s=0.5, n_rps=4.0),
                Fault(thruster=4, kind="limited", t_s=0.5, n_min_rps=0.0, n_max_rps=3.0),
            ],
        ],
        n_min=N_MIN,
        n_max=N_MAX,
    )


def test_apply_faults_over_a_batch_of_vehicles():
    s = _schedule()
    cmd = np.array([[5.0, -1.0, 4.5, 3.5]] * 3)
    n, f = apply_faults(s, 0.4, cmd)  # before any onset: commands pass through
    np.testing.assert_array_equal(n, cmd)
    np.testing.assert_array_equal(f, np.ones((3, 4)))
    n, f = apply_faults(s, 2.0, cmd)
    np.testing.assert_array_equal(n[0], cmd[0])
    np.testing.assert_array_equal(n[1], [5.0, 0.0, 4.5, 3.5])  # thruster 2 stopped
    np.testing.assert_array_equal(f[1], [1.0, 1.0, 0.4, 1.0])  # thruster 3 degraded from 2 s
    np.testing.assert_array_equal(n[2], [4.0, -1.0, 4.5, 3.0])  # stuck at 4; clipped to 3
    np.testing.assert_array_equal(f[2], np.ones(4))
    n1, _ = apply_faults(s, 1.99, cmd)
    assert n1[1, 1] == 0.0 and n1[1, 2] == 4.5  # 1.99 s: lost yes, degraded not yet


def test_a_limited_thruster_is_clipped_at_both_ends_of_its_range():
    """Thruster 3 limited to [-1, 3] rev/s from 0.5 s: a command below -1 turns at -1, one
    above 3 at 3, one inside as commanded; before the onset, and on the other thrusters,
    every command passes; the controller knows both ends once it is detected."""
    fault = Fault(
        thruster=3, kind="limited", t_s=0.5, detection_delay_s=0.5, n_min_rps=-1.0, n_max_rps=3.0
    )
    s = schedule_from_faults([[fault]], n_min=N_MIN, n_max=N_MAX)
    for given, applied in [(-2.6, -1.0), (-1.0, -1.0), (-0.4, -0.4), (2.9, 2.9), (5.2, 3.0)]:
        cmd = np.array([[given, given, given, given]])
        n, f = apply_faults(s, 0.5, cmd)
        np.testing.assert_array_equal(n, [[given, given, applied, given]])
        np.testing.assert_array_equal(f, np.ones((1, 4)))  # a limit is no thrust factor
        np.testing.assert_array_equal(apply_faults(s, 0.4, cmd)[0], cmd)  # not yet
    assert known_health(s, 0.9).n_lo[0, 2] == N_MIN  # not detected yet
    h = known_health(s, 1.0)
    np.testing.assert_array_equal(h.n_lo[0], [N_MIN, N_MIN, -1.0, N_MIN])
    np.testing.assert_array_equal(h.n_hi[0], [N_MAX, N_MAX, 3.0, N_MAX])
    assert not h.pinned.any() and (h.scale == 1.0).all()
    assert dict(fault_events(s, 0)[0].values) == {"n_min_rps": -1.0, "n_max_rps": 3.0}


@pytest.mark.parametrize(
    ("lo", "hi"),
    [(-2.7, 3.0), (0.0, 5.3), (2.0, 2.0), (-3.0, -2.8)],
    ids=["below-n_min", "above-n_max", "empty", "both-below"],
)
def test_a_limited_range_must_lie_in_the_vehicles_and_not_be_empty(lo, hi):
    fault = Fault(thruster=2, kind="limited", t_s=0.0, n_min_rps=lo, n_max_rps=hi)
    with pytest.raises(ValueError, match=r"`n_min_rps` < `n_max_rps` must lie in \[-2.6, 5.2\]"):
        schedule_from_faults([[fault]], n_min=N_MIN, n_max=N_MAX)
    # The vehicle's own range is a range a thruster can be limited to.
    whole = Fault(thruster=2, kind="limited", t_s=0.0, n_min_rps=N_MIN, n_max_rps=N_MAX)
    s = schedule_from_faults([[whole]], n_min=N_MIN, n_max=N_MAX)
    assert (s.n_lo[0, 1], s.n_hi[0, 1]) == (N_MIN, N_MAX)


def test_one_vehicle_alone_is_its_row_of_the_batch():
    faults = [
        [Fault(thruster=2, kind="lost", t_s=1.0)],
        [Fault(thruster=4, kind="limited", t_s=0.5, n_min_rps=0.0, n_max_rps=3.0)],
    ]
    batch = schedule_from_faults(faults, n_min=N_MIN, n_max=N_MAX)
    rng = np.random.default_rng(1)
    cmd = rng.uniform(N_MIN, N_MAX, (2, 4))
    for t in (0.0, 0.7, 1.2):
        n, f = apply_faults(batch, t, cmd)
        for v in range(2):
            one = schedule_from_faults([faults[v]], n_min=N_MIN, n_max=N_MAX)
            n1, f1 = apply_faults(one, t, cmd[v : v + 1])
            np.testing.assert_array_equal(n[v], n1[0])
            np.testing.assert_array_equal(f[v], f1[0])


def test_the_controller_learns_a_fault_only_at_detection():
    s = _schedule()
    h = known_health(s, 1.2)  # thruster 2 of v1 is lost but not yet detected
    assert not h.pinned[1].any()
    h = known_health(s, 1.5)
    np.testing.assert_array_equal(h.pinned[1], [False, True, False, False])
    assert h.pinned_rps[1, 1] == 0.0 and np.isnan(h.pinned_rps[1, 0])
    assert h.scale[1, 2] == 1.0  # degraded only from 2 s
    h = known_health(s, 2.0)
    assert h.scale[1, 2] == 0.4
    np.testing.assert_array_equal(h.pinned[2], [True, False, False, False])
    assert h.pinned_rps[2, 0] == 4.0
    np.testing.assert_array_equal(h.n_lo[2], [N_MIN, N_MIN, N_MIN, 0.0])
    np.testing.assert_array_equal(h.n_hi[2], [N_MAX, N_MAX, N_MAX, 3.0])
    assert not known_health(s, 100.0).pinned[0].any()
    mask = failed_mask(s, np.array([0.0, 0.5, 1.0]))
    assert mask.shape == (3, 3, 4)
    assert mask[1, 2, 0] and not mask[1, 2, 3]  # stuck is failed, limited is not
    assert mask[2, 1, 1] and not mask[1, 1, 1]


def test_a_lost_propeller_still_gives_the_eq10_resistance(vehicle):
    """n = 0 is not zero force: X_Ti = rho/2 l^2 u^2 P_X(-1), about -560 N at 1 m/s."""
    law = ForceLaw.from_params(vehicle.params)
    s = schedule_from_faults([[Fault(thruster=2, kind="lost", t_s=0.0)]], n_min=N_MIN, n_max=N_MAX)
    n, _ = apply_faults(s, 0.0, np.full((1, 4), 2.6))
    X = thruster_loads(law, 1.0, n[0])[0]
    t = vehicle.params.thrust
    P_X = t.a_X - t.b_X + t.c_X - t.d_X
    expected = 0.5 * vehicle.params.constants.rho * vehicle.params.constants.l**2 * P_X
    assert X[1] == pytest.approx(expected, rel=1e-12)
    assert -600 < X[1] < -500
    assert X[0] == pytest.approx(0.0, abs=1e-9)  # the others at eta = 1: no net force


def test_fault_events_and_schedule_checks():
    s = _schedule()
    ev = fault_events(s, 1)
    kinds = [(e.kind, e.thruster, e.t_s) for e in ev]
    assert kinds == [
        ("fault", 2, 1.0),
        ("fault_detected", 2, 1.5),
        ("fault", 3, 2.0),
        ("fault_detected", 3, 2.0),
    ]
    assert ev[1].delay_s == 0.5 and dict(ev[2].values)["thrust_factor"] == 0.4
    assert fault_events(s, 0) == [] and not no_faults(2, n_min=N_MIN, n_max=N_MAX).any
    bad = [
        (Fault(thruster=5, kind="lost", t_s=0.0), "`thruster` must be 1..4"),
        (Fault(thruster=1, kind="stuck", t_s=0.0, n_rps=6.0), "`n_rps` must be in"),
        (Fault(thruster=1, kind="degraded", t_s=0.0, thrust_factor=1.5), "`thrust_factor`"),
        (Fault(thruster=1, kind="limited", t_s=0.0, n_min_rps=3, n_max_rps=2), "`n_min_rps`"),
        (Fault(thruster=1, kind="lost", t_s=-1.0), "`t_s`"),
        (Fault(thruster=1, kind="bent", t_s=0.0), "`kind`"),
    ]
    for fault, needle in bad:
        with pytest.raises(ValueError, match=needle):
            schedule_from_faults([[fault]], n_min=N_MIN, n_max=N_MAX)
    with pytest.raises(ValueError, match="second fault"):
        schedule_from_faults(
            [[Fault(thruster=1, kind="lost", t_s=0.0), Fault(thruster=1, kind="lost", t_s=1.0)]],
            n_min=N_MIN,
            n_max=N_MAX,
        )
