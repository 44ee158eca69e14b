"""The tank test with a thruster lost: scenarios/tank_fault.toml (reconfigured) and
tank_fault_nominal.toml (not), the measured comparison of docs/faults.md, the bumpless
switch, the dead thruster, and the fault events in summary.json and the recording."""

from __future__ import annotations

import json

import numpy as np
import pytest

from sim.api import write_outputs
from sim.dynamics.kinematics import wrap_angle
from sim.outputs.recording import RRD_NAME, read_recording
from sim.run.runner import run_scenario
from sim.run.scenario import load_scenario, parse_scenario
from sim.study.fault_study import format_measured, measured_table
from sim.tomlfile import read_toml
from tests.conftest import ROOT, SCENARIOS

TANK_FAULT = SCENARIOS / "tank_fault.toml"


NOMINAL = SCENARIOS / "tank_fault_nominal.toml"


FAULT_S, DETECT_S = 15.0, 15.5


@pytest.fixture(scope="module")
def reconfigured():
    return run_scenario(load_scenario(TANK_FAULT))


@pytest.fixture(scope="module")
def nominal():
    return run_scenario(load_scenario(NOMINAL))


def _k(result, t: float) -> int:
    return int(np.flatnonzero(np.isclose(result.column("t"), t))[0])


def _ncmd(result) -> np.ndarray:
    return np.stack([result.column(f"ncmd{i}") for i in range(1, 5)], axis=1)


def test_tracking_holds_over_the_last_10_s(reconfigured):
    assert reconfigured.status == "ok"
    t = reconfigured.column("t")
    last = t >= t[-1] - 10.0 - 1e-9
    dz = np.abs(reconfigured.column("z") - reconfigured.column("z_cmd"))[last]
    dpsi = np.degrees(
        np.abs(wrap_angle(reconfigured.column("psi") - reconfigured.column("psi_cmd")))
    )[last]
    assert dz.max() < 0.05
    assert dpsi.max() < 2.0
    checks = {c["id"]: c for c in reconfigured.paper_checks}
    assert checks["depth_hold_after_fault"]["pass"] and checks["heading_hold_after_fault"]["pass"]


def test_the_switch_is_bumpless(reconfigured, nominal):
    """At the switch (detection, 15.5 s) the integrators carry over and no live thruster's
    command jumps by more than the largest jump the nominal controller makes in this run
    (before the switch). Up to the switch both runs are the same run, and at it the live
    commands are exactly the nominal controller's."""
    r, k = reconfigured, _k(reconfigured, DETECT_S)
    design = r.column("design")
    assert np.all(design[:k] == 0) and np.all(design[k:] == 1)
    ints = np.stack([r.column(c) for c in ("int_u", "int_Z", "int_psi")], axis=1)
    ints_nom = np.stack([nominal.column(c) for c in ("int_u", "int_Z", "int_psi")], axis=1)
    np.testing.assert_array_equal(ints[: k + 1], ints_nom[: k + 1])
    err = np.stack(
        [
            r.column("u") - r.column("u_cmd"),
            r.column("z") - r.column("z_cmd"),
            wrap_angle(r.column("psi") - r.column("psi_cmd")),
        ],
        axis=1,
    )
    step = np.abs(ints[k] - ints[k - 1])
    assert np.all(step <= 0.1 * np.abs(err[k]) + 1e-12)  # one sample's integration at most
    n = _ncmd(r)
    live = [0, 2, 3]
    jumps = np.abs(np.diff(n[:, live], axis=0))
    largest_nominal = jumps[: k - 1].max()
    at_switch = jumps[k - 1]
    print(f"\nlive command jump at the switch {at_switch.max():.4f} rev/s; ", end="")
    print(f"largest nominal jump before it {largest_nominal:.4f} rev/s")
    assert at_switch.max() <= largest_nominal
    np.testing.assert_allclose(n[k, live], _ncmd(nominal)[k, live], rtol=0, atol=1e-9)
    # The samples after the switch move no more than the nominal controller's jumps either.
    assert jumps[k : k + 20].max() <= largest_nominal


def test_the_dead_thruster_is_not_commanded(reconfigured, nominal):
    """After detection the lost thruster's command is the fault's value (0), never the
    controller's; between onset and detection the controller does not know yet. Without
    reconfiguration the nominal LQ keeps commanding it."""
    t = reconfigured.column("t")
    n2, ncmd2 = reconfigured.column("n2"), reconfigured.column("ncmd2")
    after = t >= DETECT_S - 1e-9
    assert np.all(ncmd2[after] == 0.0) and np.all(n2[t >= FAULT_S - 1e-9] == 0.0)
    between = (t >= FAULT_S - 1e-9) & ~after
    assert between.sum() == 5 and np.all(ncmd2[between] != 0.0)
    nominal_cmd = nominal.column("ncmd2")[nominal.column("t") >= DETECT_S - 1e-9]
    assert np.abs(nominal_cmd).min() > 0.0 and nominal_cmd.std() > 0.1
    assert np.all(nominal.column("n2")[nominal.column("t") >= FAULT_S - 1e-9] == 0.0)


def test_fault_events_in_summary_and_recording(reconfigured, nominal, tmp_path):
    write_outputs(reconfigured, tmp_path / "rec", recording=True)
    summary = json.loads((tmp_path / "rec" / "summary.json").read_text())
    ev = [
        (e["t_s"], e["kind"])
        for e in summary["events"]
        if "fault" in e["kind"] or "reconf" in e["kind"]
    ]
    assert ev == [(FAULT_S, "fault"), (DETECT_S, "fault_detected"), (DETECT_S, "reconfigured")]
    fault = next(e for e in summary["events"] if e["kind"] == "fault")
    assert fault["thruster"] == 2 and fault["fault"] == "lost" and fault["n_rps"] == 0.0
    assert summary["faults"]["reconfigure"] is True
    assert summary["faults"]["designs"] == ["nominal", "thruster 2 removed"]
    rec = read_recording(tmp_path / "rec" / RRD_NAME)
    log = rec.entities["/events"]
    texts = [row[0] for row in log.rows("TextLog:text")]
    assert any(t.startswith("fault: thruster 2 lost") for t in texts)
    assert any(t.startswith("reconfigured: LQ design 1") for t in texts)
    assert "/world/events/fault" in rec.entities
    kinds = [e.kind for e in nominal.events]
    assert "fault" in kinds and "fault_detected" in kinds and "reconfigured" not in kinds
    # The lost thruster's arrow turns grey at the fault, and only it; it carries no thrust.
    arrows = rec["/world/vehicle/thrusters"]
    grey = (128 << 24) | (128 << 16) | (128 << 8) | 255
    for t_s, dead in ((FAULT_S - 1.0, False), (FAULT_S, True), (40.0, True)):
        j = int(np.flatnonzero(np.isclose(arrows.times, t_s))[0])
        colors = np.array(arrows.rows("Arrows3D:colors")[j])
        assert (colors == grey).tolist() == [False, dead, False, False], t_s


def test_the_measured_table_in_the_docs_is_what_the_scenario_produces(reconfigured):
    """The comparison table of docs/faults.md, rerun: every printed number must be the one
    the scenario gives (it does not assert which way they go)."""
    runs = {}
    table = format_measured(measured_table(runs=runs))
    print("\n" + table)
    assert table in (ROOT / "docs" / "faults.md").read_text()
    # The table's thruster-2 reconfigured run is tank_fault.toml itself.
    np.testing.assert_array_equal(runs[("thruster 2 lost", True)].table, reconfigured.table)
    # The stuck thruster is not commanded after detection either: it is held at 4 rev/s.
    stuck = runs[("thruster 1 stuck at 4 rev/s", True)]
    after = stuck.column("t") >= DETECT_S - 1e-9
    assert np.all(stuck.column("ncmd1")[after] == 4.0)
    assert np.all(stuck.column("n1")[stuck.column("t") >= FAULT_S - 1e-9] == 4.0)


def test_degraded_and_limited_thrusters_reconfigured():
    """Thruster 3 at half thrust and thruster 4 limited to [0, 4] rev/s from 15 s, detected
    at 15.5 s: one redesign with thruster 3's column scaled; after detection the controller
    keeps thruster 4 inside its new range (before, the fault clips it), the run holds depth
    over the last 10 s and has turned onto the new heading by the end (within 0.5 deg over
    the last 2 s; without reverse on thruster 4 the turn takes until then)."""
    import copy

    data = copy.deepcopy(read_toml(TANK_FAULT))
    fault = {"t_s": FAULT_S, "detection_delay_s": 0.5}
    data["faults"] = [
        {**fault, "thruster": 3, "kind": "degraded", "thrust_factor": 0.5},
        {**fault, "thruster": 4, "kind": "limited", "n_min_rps": 0.0, "n_max_rps": 4.0},
    ]
    r = run_scenario(parse_scenario(data, TANK_FAULT))
    assert r.status == "ok"
    assert r.faults.designs == ("nominal", "thruster 3 scaled 0.5")
    t = r.column("t")
    after = t >= DETECT_S - 1e-9
    ncmd4, n4 = r.column("ncmd4"), r.column("n4")
    assert np.all((ncmd4[after] >= 0.0) & (ncmd4[after] <= 4.0))
    assert np.all((n4[t >= FAULT_S - 1e-9] >= 0.0) & (n4[t >= FAULT_S - 1e-9] <= 4.0))
    assert ncmd4[after].max() == 4.0  # it is used up to its new limit
    last = t >= t[-1] - 10.0 - 1e-9
    assert np.abs(r.column("z") - r.column("z_cmd"))[last].max() < 0.05
    end = t >= t[-1] - 2.0 - 1e-9
    assert np.degrees(np.abs(wrap_angle(r.column("psi") - r.column("psi_cmd"))))[end].max() < 0.5
