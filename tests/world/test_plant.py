"""The plant (sim/world/plant.py): N vehicles advanced a control sample at a time, on the
native plugin under `mujoco.batch.Batch` (`PluginPlant`) or on the Python force law
(`PythonPlant`). Each test holds it to an independent reference: the other path, separate
single runs, the plant's own inputs and records. The current's comparison prints what it
measured:

    python -m pytest tests/world/test_plant.py -q -s | grep measured
"""

from __future__ import annotations

import copy
import os

import mujoco
import numpy as np
import pytest

from sim.dynamics.kinematics import wrap_angle
from sim.run.loop import build_plant
from sim.run.result import CURRENT_COLUMNS, STATE_COLUMNS
from sim.run.runner import run_batch, run_scenario
from sim.run.scenario import parse_scenario
from sim.run.setup import setup
from sim.tomlfile import read_toml
from sim.world.plant import (
    BATCH_THREADS_ENV,
    PluginPlant,
    PythonPlant,
    batch_threads,
    body_inertia_fields,
)
from sim.world.vehicle_model import apply_vehicle_params
from tests.conftest import (
    SCENARIOS,
    VARYING_CURRENT,
    VEHICLE_XML,
    open_water_tank_test,
    scenario_with,
)

TANK_TEST = SCENARIOS / "tank_test.toml"


# The table's nodes lie inside the depths the manoeuvre below crosses (0.9 to 2.1 m).
TABLE = {"kind": "table", "depths_m": [0.0, 1.0, 2.0, 3.0], "factors": [1.2, 1.0, 0.6, 0.3]}


def test_plugin_equals_python_through_the_runner_in_a_varying_current():
    """The closed-loop tank test in open water in a current that varies in time (Gauss-Markov
    speed and direction) and with depth (a table crossed at its nodes): the plugin and the
    Python path agree to 1e-10 in every column of every sample over 60 s."""
    current = {**VARYING_CURRENT, "profile": TABLE}
    fast = run_scenario(open_water_tank_test(current=current, run={"physics": "plugin"}))
    slow = run_scenario(open_water_tank_test(current=current, run={"physics": "python"}))
    assert fast.columns == slow.columns and fast.columns[-3:] == CURRENT_COLUMNS
    err = np.abs(fast.table - slow.table).max()
    print(f"measured plugin vs Python in a varying current, 60 s closed loop: max {err:.3g}")
    assert err < 1e-10
    depth = fast.column("z")
    assert depth.min() < 0.0 < depth.max()  # it dives through the table's node at 0 m
    assert np.ptp(fast.column("u") - fast.column("u_r")) > 0.05  # the current varied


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


# --- the plants themselves --------------------------------------------------------------------
def _plants(n: int = 2):
    """The same vehicles on both paths, placed at the open-loop manoeuvre's start (the second
    2 m further east and turned 20 deg)."""
    path = SCENARIOS / "open_loop_manoeuvre.toml"
    scenarios = [
        scenario_with(path, run={"duration_s": 2.0}),
        scenario_with(path, run={"duration_s": 2.0}, initial={"y_m": 2.0, "psi_deg": 20.0}),
    ][:n]
    setups = [setup(sc) for sc in scenarios]
    fast, _ = build_plant("plugin", setups)
    slow, _ = build_plant("python", setups)
    return fast, slow


def _advance(plant, n_cmd, steps=20, active=None, **inputs):
    plant.set_commands(n_cmd)
    if inputs:
        plant.set_inputs(**inputs)
    return plant.advance(steps, np.ones(plant.nsim, dtype=bool) if active is None else active)


def test_both_plants_record_every_step_alike():
    fast, slow = _plants()
    assert isinstance(fast, PluginPlant) and isinstance(slow, PythonPlant)
    n = np.array([[5.2, 4.0, 5.2, 4.0], [3.0, 3.0, 3.0, 3.0]])
    a, b = _advance(fast, n), _advance(slow, n)
    assert a.qpos.shape == (2, 20, 7) and a.qvel.shape == (2, 20, 6)
    np.testing.assert_allclose(a.t, 0.01 * np.arange(1, 21), atol=1e-12)
    np.testing.assert_array_equal(a.t, b.t)
    assert a.done.tolist() == b.done.tolist() == [20, 20] and a.failure == ["", ""]
    assert a.valid.all()
    np.testing.assert_allclose(a.qpos, b.qpos, rtol=0, atol=1e-12)
    np.testing.assert_allclose(a.qvel, b.qvel, rtol=0, atol=1e-11)
    # The last record is the state each plant holds now.
    qpos, qvel = fast.joint_state()
    np.testing.assert_array_equal(qpos, a.qpos[:, -1])
    np.testing.assert_array_equal(qvel, a.qvel[:, -1])
    np.testing.assert_array_equal(fast.propeller_speeds(), n)
    np.testing.assert_array_equal(slow.propeller_speeds(), n)
    # The sensors read the state they are at, alike on both.
    np.testing.assert_allclose(fast.sensordata(), slow.sensordata(), rtol=0, atol=1e-10)


def test_commands_saturate_at_each_vehicles_limits():
    fast, slow = _plants()
    n = np.array([[9.0, -9.0, 1.0, 5.2], [-2.7, 5.3, 0.0, 0.0]])
    for plant in (fast, slow):
        plant.set_commands(n)
        np.testing.assert_array_equal(
            plant.propeller_speeds(), [[5.2, -2.6, 1.0, 5.2], [-2.6, 5.2, 0.0, 0.0]]
        )
    np.testing.assert_array_equal(fast.limits, [[-2.6, 5.2], [-2.6, 5.2]])


def test_a_wrench_and_thrust_factors_act_alike_on_both_and_hold_until_changed():
    fast, slow = _plants()
    n = np.full((2, 4), 4.0)
    wrench = np.array([[50.0, -20.0, 10.0, 3.0, -4.0, 2.0], [0.0] * 6])
    factor = np.array([[1.0, 0.0, 1.0, 0.5], [1.0] * 4])
    a = _advance(fast, n, wrench=wrench, thrust_factor=factor)
    b = _advance(slow, n, wrench=wrench, thrust_factor=factor)
    np.testing.assert_allclose(a.qvel, b.qvel, rtol=0, atol=1e-11)
    # Held over the next sample too (None leaves an input as it is).
    a2, b2 = _advance(fast, n), _advance(slow, n)
    np.testing.assert_allclose(a2.qvel, b2.qvel, rtol=0, atol=1e-11)
    # And they acted: vehicle 0 moved otherwise than without them; vehicle 1 was untouched.
    fresh, _ = _plants()
    plain = _advance(fresh, n)
    assert np.abs(plain.qvel[0] - a.qvel[0]).max() > 1e-3
    np.testing.assert_array_equal(plain.qvel[1], a.qvel[1])


def test_an_inactive_vehicle_does_not_move():
    fast, slow = _plants()
    n = np.full((2, 4), 5.2)
    for plant in (fast, slow):
        before, _ = plant.joint_state()
        steps = _advance(plant, n, active=np.array([True, False]))
        assert steps.done.tolist() == [20, 0]
        assert not steps.valid[1].any() and steps.valid[0].all()
        after, _ = plant.joint_state()
        np.testing.assert_array_equal(after[1], before[1])
        assert np.abs(after[0] - before[0]).max() > 1e-3
        # Both plants record the held vehicle where it is at every step, not a zero pose.
        np.testing.assert_array_equal(steps.qpos[1], np.repeat(before[1][None], 20, axis=0))


def test_the_plants_keep_one_clock_and_rewind_it():
    """A vehicle held still for a sample takes the clock of those that stepped (it starts
    again on that clock: an environment's autoreset), and `rewind` sets every clock back to
    0 s: the next steps are dated as a fresh plant's."""
    n = np.full((2, 4), 5.2)
    for plant in _plants():
        _advance(plant, n)
        held = _advance(plant, n, active=np.array([False, True]))  # vehicle 0's clock stops
        np.testing.assert_allclose(held.t, 0.2 + 0.01 * np.arange(1, 21), atol=1e-12)
        later = _advance(plant, n)  # both step again, on one clock
        np.testing.assert_allclose(later.t, 0.4 + 0.01 * np.arange(1, 21), atol=1e-12)
        assert later.done.tolist() == [20, 20]
        plant.rewind()
        again = _advance(plant, n, active=np.array([False, True]))
        np.testing.assert_allclose(again.t, 0.01 * np.arange(1, 21), atol=1e-12)


def test_a_held_vehicle_takes_the_clock_of_one_that_mujoco_did_not_reset():
    """Three vehicles: 0 held still (an autoreset), 1 pushed by a NaN wrench (MuJoCo resets
    its state, clock too, and it is stopped), 2 stepping as usual. Vehicle 0 takes vehicle
    2's clock, not the reset one's: stepped again with 2, its steps are dated from 0.4 s."""
    path = SCENARIOS / "open_loop_manoeuvre.toml"
    setups = [
        setup(scenario_with(path, run={"duration_s": 2.0}, initial={"y_m": 2.0 * i}))
        for i in range(3)
    ]
    n = np.full((3, 4), 5.2)
    pushed = np.zeros((3, 6))
    pushed[1, 0] = np.nan
    for physics in ("plugin", "python"):
        plant, _ = build_plant(physics, setups)
        _advance(plant, n)
        stopped = _advance(plant, n, active=np.array([False, True, True]), wrench=pushed)
        assert stopped.done.tolist()[::2] == [0, 20] and stopped.failure[1], physics
        again = _advance(plant, n, active=np.array([True, False, True]), wrench=np.zeros((3, 6)))
        np.testing.assert_allclose(again.t, 0.4 + 0.01 * np.arange(1, 21), atol=1e-12)
        assert again.done.tolist() == [20, 0, 20], physics


def test_a_vehicle_that_blows_up_is_stopped_at_its_step_with_the_reason():
    """A 1e7 N push in surge: the speed passes 100 m/s within the sample. The step that took
    it there ends the vehicle's record; the other vehicle goes on."""
    fast, slow = _plants()
    n = np.full((2, 4), 2.6)
    wrench = np.array([[1e7, 0, 0, 0, 0, 0], [0.0] * 6])
    for plant in (fast, slow):
        steps = _advance(plant, n, steps=50, wrench=wrench)
        k = int(steps.done[0])
        assert 0 < k < 50 and steps.done[1] == 50
        assert steps.failure[0].startswith(f"t = {steps.t[k]:.3f} s: diverged: speed ")
        assert steps.failure_t[0] == pytest.approx(steps.t[k])
        assert steps.failure[1] == "" and np.isnan(steps.failure_t[1])
        # The steps not taken repeat the last one taken.
        np.testing.assert_array_equal(
            steps.qpos[0, k:], np.broadcast_to(steps.qpos[0, k - 1], (50 - k, 7))
        )
        speed = np.linalg.norm(steps.qvel[0, k - 1, :3])
        assert speed < 100.0


def test_the_inertia_fields_are_what_mujocos_compiler_makes(vehicle):
    """An off-centre centre of gravity and products of inertia: `body_inertia_fields` gives
    the mass, centre and principal inertia MuJoCo compiles from `fullinertia`."""
    params = vehicle.params.replace("rigid_body", x_G=0.03, y_G=-0.01, z_G=0.02, I_xz=2.0, I_xy=0.5)
    spec = mujoco.MjSpec.from_file(str(VEHICLE_XML))
    apply_vehicle_params(spec, params)
    model = spec.compile()
    body = model.body("dusauv").id
    mass, ipos, iquat, inertia = body_inertia_fields(params)
    assert mass == model.body_mass[body]
    np.testing.assert_allclose(ipos, model.body_ipos[body], atol=1e-15)
    np.testing.assert_allclose(np.sort(inertia), np.sort(model.body_inertia[body]), rtol=1e-9)

    # The same inertia tensor, whatever order MuJoCo gave the principal axes.
    def tensor(q, d):
        R = np.empty(9)
        mujoco.mju_quat2Mat(R, q)
        R = R.reshape(3, 3)
        return R @ np.diag(d) @ R.T

    np.testing.assert_allclose(
        tensor(iquat, inertia), tensor(model.body_iquat[body], model.body_inertia[body]), atol=1e-9
    )


def test_batch_threads_follow_the_environment(monkeypatch):
    monkeypatch.setenv(BATCH_THREADS_ENV, "3")
    assert batch_threads(8) == 3 and batch_threads(2) == 2  # never more than the simulations
    for junk in ("", "0", "-2", "many"):
        monkeypatch.setenv(BATCH_THREADS_ENV, junk)
        assert batch_threads(64) == min(64, os.cpu_count() or 1)
    assert batch_threads(1) == 1
