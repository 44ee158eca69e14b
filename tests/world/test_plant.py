"""The runner's fast path: the native plugin under `mujoco.batch.Batch`, one call per control
sample, clearances and contacts from the recorded steps. Each test holds it to an
independent reference: the Python force-law path, MuJoCo's own per-step distance queries,
plain `mj_step` on the exported MJCF, and separate single runs."""

from __future__ import annotations

import copy
import os

import mujoco
import numpy as np
import pytest

from sim.api import export_mjcf
from sim.dynamics.kinematics import wrap_angle
from sim.run.result import STATE_COLUMNS
from sim.run.runner import run_batch, run_scenario
from sim.run.scenario import parse_scenario
from sim.run.setup import prepare
from sim.tomlfile import read_toml
from sim.world import frames
from sim.world.plant import BATCH_THREADS_ENV, batch_threads

from .conftest import SCENARIOS, TEST_SCENARIOS, scenario_with
from .reference_monitor import monitored_run

WALL_STRIKE = TEST_SCENARIOS / "wall_strike.toml"


def _states(result) -> np.ndarray:
    return np.column_stack([result.column(c) for c in STATE_COLUMNS])


def _state_error(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    err = a - b
    err[:, 3:6] = wrap_angle(err[:, 3:6])
    return np.abs(err)


@pytest.mark.parametrize("name", ["tank_test", "tank_test_surface", "open_loop_manoeuvre"])
def test_the_two_physics_paths_agree_through_the_runner(name):
    """The same scenario on the plugin and on the Python path: every state of every sample
    to 1e-10 (the closed loop included, surface effects included)."""
    path = SCENARIOS / f"{name}.toml"
    fast = run_scenario(scenario_with(path, run={"physics": "plugin"}))
    slow = run_scenario(scenario_with(path, run={"physics": "python"}))
    assert (fast.physics, slow.physics) == ("plugin", "python")
    assert fast.table.shape == slow.table.shape
    err = _state_error(_states(fast), _states(slow))
    assert err.max() < 1e-10, err.max(axis=0)
    np.testing.assert_allclose(fast.table, slow.table, rtol=0, atol=1e-9)


def test_clearances_and_contacts_equal_the_per_step_monitor():
    """wall_strike.toml: the runner's clearance minima (from the recorded poses) equal MuJoCo's
    own per-step `mj_geomDistance` to 1 mm, and its contacts are the same events at the same
    times to one physics step (the commands of the run replayed on the Python path)."""
    scenario = scenario_with(WALL_STRIKE)
    result = run_scenario(scenario)
    prep = prepare(scenario_with(WALL_STRIKE, run={"physics": "python"}))
    n = np.column_stack([result.column(f"n{i}") for i in range(1, 5)])
    run = scenario.run
    reference = monitored_run(
        prep.physics, lambda k: n[k], substeps=run.substeps, samples=run.samples
    )
    minima = reference.minima()
    report = result.clearance
    assert {c.geom for c in report.clearances} == set(minima)
    for c in report.clearances:
        low, t_low = minima[c.geom]
        assert c.min_m == pytest.approx(low, abs=1e-3), c.geom
        if low < 1.0:  # a clear minimum has a well-defined time
            assert c.t_s == pytest.approx(t_low, abs=run.dt_s + 1e-9), c.geom
    ours = [(e.kind, e.geom) for e in result.events if e.kind.startswith("contact")]
    theirs = [(e["kind"], e["geom"]) for e in reference.events]
    assert ours == theirs and ours  # the hull hits the east wall
    times = [e.t_s for e in result.events if e.kind.startswith("contact")]
    for t, ref in zip(times, reference.events, strict=True):
        assert t == pytest.approx(ref["t_s"], abs=run.dt_s)


def test_exported_mjcf_in_plain_mujoco_equals_the_run(tmp_path):
    """`auvsim export-mjcf`: the scene file, loaded and stepped by plain `mujoco.mj_step` from
    its keyframe `initial` under the scenario's open-loop schedule, equals auvsim's run to
    1e-10 in every state."""
    path = SCENARIOS / "open_loop_manoeuvre.toml"
    scenario = scenario_with(path)
    result = run_scenario(scenario)
    xml = export_mjcf(scenario, tmp_path / "scene.xml")
    model = mujoco.MjModel.from_xml_path(str(xml))
    data = mujoco.MjData(model)
    mujoco.mj_resetDataKeyframe(model, data, model.key("initial").id)
    steps = scenario.open_loop.steps
    run = scenario.run
    rows = []
    for k in range(run.samples + 1):
        t = k * run.control_dt_s
        rows.append(frames.eta_from_qpos(data.qpos[:7]).tolist())
        rows[-1] += frames.nu_from_qvel(data.qvel[:6], _R(data)).tolist()
        if k == run.samples:
            break
        current = [s for s in steps if s.t_s <= t + 1e-9][-1]
        data.ctrl[:] = current.n_rps
        for _ in range(run.substeps):
            mujoco.mj_step(model, data)
    err = _state_error(np.array(rows), _states(result))
    assert err.max() < 1e-10, err.max(axis=0)
    assert np.ptp(result.column("psi")) > 0.2  # a manoeuvre, not a straight line


def _R(data: mujoco.MjData) -> np.ndarray:
    R = np.empty(9)
    mujoco.mju_quat2Mat(R, data.qpos[3:7] / np.linalg.norm(data.qpos[3:7]))
    return R.reshape(3, 3)


def _variants() -> list:
    """Eight tank tests, shortened to 25 s, that differ in coefficients, start and weights."""
    path = SCENARIOS / "tank_test.toml"
    out = []
    for i in range(8):
        data = copy.deepcopy(read_toml(path))
        data["name"] = f"variant_{i}"
        data["run"]["duration_s"] = 25.0
        data["paper_checks"] = []
        data.setdefault("vehicle", {}).setdefault("overrides", {})["damping"] = {
            "Z_w": -0.0899944 * (1.0 + 0.03 * (i - 4)),
            "N_r": -0.02304781 * (1.0 - 0.02 * i),
        }
        data["initial"]["psi_deg"] = 75.4 + 2.0 * i
        data["initial"]["u_mps"] = 0.055 + 0.01 * i
        data.setdefault("controller", {})["Q"] = {"psi": 3000.0 * (1.0 + 0.1 * i)}
        out.append(parse_scenario(data, path))
    return out


def test_a_batch_equals_its_single_runs_bit_for_bit():
    """Eight vehicles with different coefficients, starts and weights, run as one batch of
    eight on two threads, equal the eight runs alone, bit for bit."""
    scenarios = _variants()
    together = run_batch(scenarios)
    for scenario, batched in zip(scenarios, together, strict=True):
        alone = run_scenario(scenario)
        assert batched.status == alone.status == "ok"
        np.testing.assert_array_equal(batched.table, alone.table)
        assert batched.clearance.as_dict() == alone.clearance.as_dict()
    # They really differ from each other.
    assert np.abs(together[0].table - together[7].table).max() > 0.1


def test_a_batch_of_vehicles_with_different_inertial_frames():
    """The first vehicle's centre of gravity at the origin with its principal axes along the
    body's (what MuJoCo compiles as a `simple` body), the others' not: a moved centre of
    gravity, reordered principal moments (I_x above I_y and I_z). They run as one batch,
    each equal to its own run alone, bit for bit, and the inertia really differs."""
    path = SCENARIOS / "open_loop_manoeuvre.toml"
    rigid = [{}, {"x_G": 0.02, "z_G": 0.01}, {"I_x": 500.0}]
    scenarios = [
        scenario_with(
            path,
            name=f"inertia_{i}",
            run={"duration_s": 5.0},
            vehicle={"overrides": {"rigid_body": overrides}},
        )
        for i, overrides in enumerate(rigid)
    ]
    together = run_batch(scenarios)
    for scenario, batched in zip(scenarios, together, strict=True):
        alone = run_scenario(scenario)
        assert batched.status == alone.status == "ok"
        np.testing.assert_array_equal(batched.table, alone.table)
    p = [r.column("p") for r in together]
    assert np.abs(p[0] - p[1]).max() > 1e-3 and np.abs(p[0] - p[2]).max() > 1e-3


def test_the_batch_threads_change_nothing(monkeypatch):
    """One thread per batch (what a worker process of a local sweep gets) gives the same bytes
    as a thread per core."""
    scenarios = _variants()[:4]
    monkeypatch.setenv(BATCH_THREADS_ENV, "1")
    assert batch_threads(4) == 1
    one = run_batch(scenarios)
    monkeypatch.delenv(BATCH_THREADS_ENV)
    assert batch_threads(4) == min(4, os.cpu_count() or 1)
    for a, b in zip(one, run_batch(scenarios), strict=True):
        np.testing.assert_array_equal(a.table, b.table)


@pytest.mark.parametrize("physics", ["plugin", "python"])
def test_divergence_is_dated_by_the_step_that_blew_up(physics):
    """With the low-speed guard almost gone, eq. (10)'s 1/u explodes the moment thrust is
    commanded at rest: at 1.0 s here. The run stops there, says when, and keeps its log."""
    data = copy.deepcopy(read_toml(SCENARIOS / "open_loop_cruise.toml"))
    data["vehicle"] = {"overrides": {"thrust": {"u_low": 1e-9}}}
    data["initial"] = {"z_m": 1.0}
    data["open_loop"] = {
        "steps": [{"t_s": 0.0, "n_rps": [0.0] * 4}, {"t_s": 1.0, "n_rps": [5.2] * 4}]
    }
    data["run"] = {"duration_s": 3.0, "dt_s": 0.01, "physics": physics}
    result = run_scenario(parse_scenario(data, SCENARIOS / "open_loop_cruise.toml"))
    assert result.status == "diverged"
    when = float(result.message.split("t = ")[1].split(" s")[0])
    assert 1.0 < when <= 1.0 + 0.011, result.message
    assert result.column("t")[-1] == pytest.approx(1.0)
    assert np.all(np.isfinite(result.table))
