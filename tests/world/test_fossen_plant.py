"""The `fossen` plant (sim/world/fossen_plant.py): N BlueROV2 Heavies advanced a control sample
at a time. Each test holds it to an independent reference: each `FossenPhysics` stepped alone
(bit for bit), the plant's own records and inputs, MuJoCo's sensors against the accelerations
of Fossen's model (sim/dynamics/fossen.py) at the thrust the lag says, and the semantics
tests/world/test_plant.py holds DUSAUV's plants to (records, clock, rewind, inactive and
diverging vehicles)."""

from __future__ import annotations

from functools import cache

import mujoco
import numpy as np
import pytest

from sim.dynamics.current import sample_inputs
from sim.dynamics.fossen import accelerations
from sim.dynamics.fossen_data import FossenVehicle, load_fossen_vehicle
from sim.world import frames
from sim.world.fossen_physics import FossenPhysics
from sim.world.fossen_plant import FossenPlant
from sim.world.vehicle_model import MAX_RATE_RADPS, MAX_SPEED_MPS
from tests.conftest import ROOT

HEAVY = ROOT / "models" / "bluerov2_heavy"
K = 8  # the Heavy's thrusters
DT_S = 0.01  # the Heavy's MJCF time step
SUBSTEPS = 10  # physics steps per control sample
# Three starts: at rest 1 m deep, and two moving, rolled, pitched and turned.
STARTS = [
    (np.array([0.0, 0.0, 1.0, 0.0, 0.0, 0.0]), np.zeros(6)),
    (np.array([1.0, -0.5, 2.0, 0.1, -0.05, 0.8]), np.array([0.2, 0.05, -0.02, 0.03, 0.0, 0.1])),
    (np.array([-2.0, 1.0, 0.5, -0.08, 0.1, -2.0]), np.array([-0.1, 0.1, 0.05, 0.0, 0.05, -0.1])),
]
CURRENT_NED = np.array([0.2, -0.1, 0.05])  # vehicle 1's water (m/s)
WRENCH = np.array([5.0, -3.0, 2.0, 0.5, -0.4, 0.3])  # vehicle 2's push (N, N m)


@cache
def _vehicle() -> FossenVehicle:
    return load_fossen_vehicle(HEAVY)


def _heavies(currents=(None, None, None)) -> list[FossenPhysics]:
    """One Heavy per start, each at its start with no thrust."""
    out = []
    for (eta, nu), current in zip(STARTS, currents, strict=True):
        ph = FossenPhysics.from_vehicle(_vehicle(), current_ned=current)
        ph.set_state(eta, nu, thrust_N=np.zeros(K))
        out.append(ph)
    return out


def _joint(ph: FossenPhysics) -> tuple[np.ndarray, np.ndarray]:
    return (
        ph.data.qpos[ph.qpos_adr : ph.qpos_adr + 7].copy(),
        ph.data.qvel[ph.dof_adr : ph.dof_adr + 6].copy(),
    )


def _current_blocks(currents) -> np.ndarray:
    """The plant's per-sample current inputs of constant currents (b the same at the sample's
    start and end: a zero rate); None is still water."""
    b = [np.zeros(3) if c is None else c for c in currents]
    return np.array([sample_inputs(c, c, 0.0, SUBSTEPS * DT_S) for c in b])


def _commands(samples: int, seed: int = 3) -> np.ndarray:
    """(samples, 3, K) thrust commands (N), within and beyond the T200's range."""
    return np.random.default_rng(seed).uniform(-45.0, 55.0, size=(samples, 3, K))


def _everyone(n: int = 3) -> np.ndarray:
    return np.ones(n, dtype=bool)


def test_a_batch_equals_each_vehicle_alone_bit_for_bit():
    """Three Heavies with different starts, thrusts, a current on one and a push on another,
    over six samples: the plant's every recorded step equals each FossenPhysics stepped alone
    one step at a time, its state and thrusts after each sample equal each stepped a sample
    at a time, bit for bit; and the inputs acted."""
    currents = (None, CURRENT_NED, None)
    plant = FossenPlant(_heavies())
    wrench = np.zeros((3, 6))
    wrench[2] = WRENCH
    plant.set_inputs(wrench=wrench, current=_current_blocks(currents))
    by_sample, by_step = _heavies(currents), _heavies(currents)
    for ph in (by_sample[2], by_step[2]):
        ph.external_wrench = WRENCH.copy()
    commands = _commands(6)
    tau = np.array([t.time_constant_s for t in _vehicle().thrusters])
    lo, hi = plant.thrust_limits[..., 0], plant.thrust_limits[..., 1]
    for s, f in enumerate(commands):
        before = plant.thrusts()
        plant.set_commands(f)
        steps = plant.advance(SUBSTEPS, _everyone())
        # The lag's closed form over the sample, from the thrust before it to the saturated
        # command.
        target = np.minimum(np.maximum(f, lo), hi)
        lagged = target + (before - target) * np.exp(-SUBSTEPS * DT_S / tau)
        np.testing.assert_allclose(plant.thrusts(), lagged, rtol=0, atol=1e-12)
        assert np.abs(plant.thrusts() - target).max() > 1e-2  # not there yet
        np.testing.assert_allclose(
            steps.t, DT_S * (s * SUBSTEPS + np.arange(1, SUBSTEPS + 1)), rtol=0, atol=1e-12
        )
        assert steps.done.tolist() == [SUBSTEPS] * 3 and steps.failure == ["", "", ""]
        assert np.isnan(steps.failure_t).all() and steps.valid.all()
        for i in range(3):
            by_sample[i].set_thrust(f[i])
            by_sample[i].step(SUBSTEPS)
            by_step[i].set_thrust(f[i])
            for k in range(SUBSTEPS):
                by_step[i].step(1)
                q, v = _joint(by_step[i])
                np.testing.assert_array_equal(steps.qpos[i, k], q)
                np.testing.assert_array_equal(steps.qvel[i, k], v)
        qpos, qvel = plant.joint_state()
        np.testing.assert_array_equal(qpos, [_joint(ph)[0] for ph in by_sample])
        np.testing.assert_array_equal(qvel, [_joint(ph)[1] for ph in by_sample])
        np.testing.assert_array_equal(plant.thrusts(), [ph.thrust() for ph in by_sample])
    # Some commands lay beyond the T200's range (the saturation was exercised).
    lo, hi = plant.thrust_limits[..., 0], plant.thrust_limits[..., 1]
    assert (commands > hi).any() and (commands < lo).any()
    # The current and the push acted: without them vehicles 1 and 2 end elsewhere.
    plain = _heavies()
    for f in commands:
        for ph, fi in zip(plain, f, strict=True):
            ph.set_thrust(fi)
            ph.step(SUBSTEPS)
    qpos, _ = plant.joint_state()
    np.testing.assert_array_equal(qpos[0], _joint(plain[0])[0])
    for i in (1, 2):
        assert np.abs(qpos[i, :3] - _joint(plain[i])[0][:3]).max() > 1e-3


def test_commands_saturate_at_each_thrusters_limits():
    """The plant's limits are the T200 curve's (N), and a command beyond them acts as the
    limit once it is the lag's state (`set_thrusts`)."""
    plant = FossenPlant(_heavies())
    curve = [t.curve for t in _vehicle().thrusters]
    expected = [[(c.min_thrust_N, c.max_thrust_N) for c in curve]] * 3
    np.testing.assert_array_equal(plant.thrust_limits, expected)
    f = np.tile(np.array([1e3, -1e3, 10.0, -10.0, 0.0, 60.0, -60.0, 51.0]), (3, 1))
    plant.set_thrusts(f, _everyone())
    lo, hi = plant.thrust_limits[..., 0], plant.thrust_limits[..., 1]
    np.testing.assert_array_equal(plant.thrusts(), np.minimum(np.maximum(f, lo), hi))
    assert plant.thrusts()[0, 0] == pytest.approx(51.436271516)  # the curve's largest thrust


def test_set_thrusts_sets_the_lag_state_of_the_vehicles_chosen():
    """`set_thrusts` on vehicles 0 and 2 makes the thrust acting now theirs (vehicle 1's stays
    0): advanced with the same commands, each equals a FossenPhysics placed at its start with
    that thrust acting (`set_state(..., thrust_N=)`), bit for bit, and the held thrusts do not
    move under the lag."""
    plant = FossenPlant(_heavies())
    f = _commands(1, seed=5)[0] * 0.5
    which = np.array([True, False, True])
    plant.set_thrusts(f, which)
    np.testing.assert_array_equal(plant.thrusts()[which], f[which])
    np.testing.assert_array_equal(plant.thrusts()[1], np.zeros(K))
    alone = _heavies()
    for ph, (eta, nu), fi, w in zip(alone, STARTS, f, which, strict=True):
        if w:
            ph.set_state(eta, nu, thrust_N=fi)
    commanded = np.where(which[:, None], f, 0.0)
    plant.set_commands(commanded)
    plant.advance(SUBSTEPS, _everyone())
    for ph, fi in zip(alone, commanded, strict=True):
        ph.set_thrust(fi)
        ph.step(SUBSTEPS)
    qpos, qvel = plant.joint_state()
    np.testing.assert_array_equal(qpos, [_joint(ph)[0] for ph in alone])
    np.testing.assert_array_equal(qvel, [_joint(ph)[1] for ph in alone])
    np.testing.assert_allclose(plant.thrusts(), commanded, rtol=0, atol=1e-13)


def test_a_vehicle_that_blows_up_is_stopped_at_its_step_and_the_others_go_on():
    """A 1e4 N m yaw moment on vehicle 1: its rate passes 100 rad/s within the sample. The
    step that took it there ends its record, with the reason and the time; vehicles 0 and 2
    go on, that sample and the next, equal to their runs alone bit for bit."""
    nstep = 30
    plant = FossenPlant(_heavies())
    push = np.zeros((3, 6))
    push[1, 5] = 1e4
    f = _commands(2, seed=7)
    plant.set_commands(f[0])
    plant.set_inputs(wrench=push)
    steps = plant.advance(nstep, _everyone())
    k = int(steps.done[1])
    assert 0 < k < nstep and steps.done[[0, 2]].tolist() == [nstep, nstep]
    assert steps.failure[1].startswith(f"t = {steps.t[k]:.3f} s: diverged: speed ")
    assert "rate" in steps.failure[1]
    assert steps.failure_t[1] == pytest.approx(steps.t[k])
    assert steps.failure[0] == steps.failure[2] == ""
    assert np.isnan(steps.failure_t[[0, 2]]).all()
    assert steps.valid[1].sum() == k and steps.valid[[0, 2]].all()
    # The steps not taken repeat the last one taken, which was within the limits.
    np.testing.assert_array_equal(
        steps.qpos[1, k:], np.broadcast_to(steps.qpos[1, k - 1], (nstep - k, 7))
    )
    np.testing.assert_array_equal(
        steps.qvel[1, k:], np.broadcast_to(steps.qvel[1, k - 1], (nstep - k, 6))
    )
    last = steps.qvel[1, k - 1]
    assert np.linalg.norm(last[:3]) < MAX_SPEED_MPS and np.linalg.norm(last[3:]) < MAX_RATE_RADPS
    # The others go on, stopped vehicle left out as the loop leaves it.
    plant.set_commands(f[1])
    later = plant.advance(nstep, np.array([True, False, True]))
    assert later.done.tolist() == [nstep, 0, nstep]
    alone = _heavies()
    for i in (0, 2):
        for fi in f:
            alone[i].set_thrust(fi[i])
            alone[i].step(nstep)
        q, v = _joint(alone[i])
        np.testing.assert_array_equal(later.qpos[i, -1], q)
        np.testing.assert_array_equal(later.qvel[i, -1], v)


def test_a_mujoco_warning_stops_a_vehicle_and_a_held_one_takes_a_good_clock():
    """Vehicle 1 pushed by a NaN wrench: MuJoCo warns (and resets its state, clock too); the
    plant stops it at its first step with the warning named, gives it MuJoCo's message, and
    the others' not. Vehicle 0, held still in that sample, takes vehicle 2's clock, not the
    reset one: stepped again with 2, their steps are dated from 2 samples on."""
    plant = FossenPlant(_heavies())
    zero = np.zeros((3, K))
    plant.set_commands(zero)
    plant.advance(SUBSTEPS, _everyone())
    pushed = np.zeros((3, 6))
    pushed[1, 0] = np.nan
    plant.set_inputs(wrench=pushed)
    stopped = plant.advance(SUBSTEPS, np.array([False, True, True]))
    assert stopped.done.tolist() == [0, 0, SUBSTEPS]
    assert stopped.failure[1].startswith("t = 0.110 s: diverged (MuJoCo warning mjWARN_BADQACC")
    assert stopped.failure_t[1] == pytest.approx(0.11)
    assert len(stopped.mujoco_warnings[1]) == 1 and "QACC" in stopped.mujoco_warnings[1][0]
    assert stopped.mujoco_warnings[0] == stopped.mujoco_warnings[2] == []
    plant.set_inputs(wrench=np.zeros((3, 6)))
    again = plant.advance(SUBSTEPS, np.array([True, False, True]))
    np.testing.assert_allclose(
        again.t, DT_S * (2 * SUBSTEPS + np.arange(1, SUBSTEPS + 1)), rtol=0, atol=1e-12
    )
    assert again.done.tolist() == [SUBSTEPS, 0, SUBSTEPS]
    assert plant.physics[0].time == pytest.approx(plant.physics[2].time, abs=1e-12)


def test_an_inactive_vehicle_does_not_move_and_is_recorded_where_it_is():
    plant = FossenPlant(_heavies())
    plant.set_commands(np.full((3, K), 20.0))
    before, before_v = plant.joint_state()
    thrust_before = plant.thrusts()
    steps = plant.advance(SUBSTEPS, np.array([True, False, True]))
    assert steps.done.tolist() == [SUBSTEPS, 0, SUBSTEPS]
    assert not steps.valid[1].any() and steps.valid[[0, 2]].all()
    after, after_v = plant.joint_state()
    np.testing.assert_array_equal(after[1], before[1])
    np.testing.assert_array_equal(after_v[1], before_v[1])
    assert np.abs(after[[0, 2]] - before[[0, 2]]).max() > 1e-4
    np.testing.assert_array_equal(steps.qpos[1], np.repeat(before[1][None], SUBSTEPS, axis=0))
    np.testing.assert_array_equal(steps.qvel[1], np.repeat(before_v[1][None], SUBSTEPS, axis=0))
    # Its lag did not run either: its thrust is the one before the sample.
    np.testing.assert_array_equal(plant.thrusts()[1], thrust_before[1])
    assert np.abs(plant.thrusts()[0] - thrust_before[0]).min() > 1.0


def test_the_plant_keeps_one_clock_and_rewinds_it_and_the_lag_holds_through_both():
    """A vehicle held still for a sample takes the clock of those that stepped, `rewind` sets
    every clock to 0 s (the next steps are dated as a fresh plant's), and neither moves the
    thrust acting now: the lag is dated by the clock, and goes with it."""
    plant = FossenPlant(_heavies())
    f = np.full((3, K), 30.0)
    plant.set_commands(f)
    plant.advance(SUBSTEPS, _everyone())
    thrust = plant.thrusts()
    held = plant.advance(SUBSTEPS, np.array([False, True, True]))  # vehicle 0's clock stops
    np.testing.assert_allclose(held.t, 0.1 + DT_S * np.arange(1, SUBSTEPS + 1), atol=1e-12)
    np.testing.assert_array_equal(plant.thrusts()[0], thrust[0])  # its clock moved 0.1 s
    later = plant.advance(SUBSTEPS, _everyone())
    np.testing.assert_allclose(later.t, 0.2 + DT_S * np.arange(1, SUBSTEPS + 1), atol=1e-12)
    assert later.done.tolist() == [SUBSTEPS] * 3
    thrust = plant.thrusts()
    sensors = plant.sensordata()
    plant.rewind()
    assert [ph.time for ph in plant.physics] == [0.0, 0.0, 0.0]
    np.testing.assert_array_equal(plant.thrusts(), thrust)
    np.testing.assert_array_equal(plant.sensordata(), sensors)
    again = plant.advance(SUBSTEPS, np.array([False, True, True]))
    np.testing.assert_allclose(again.t, DT_S * np.arange(1, SUBSTEPS + 1), atol=1e-12)


def _random_joint_states(n: int, seed: int) -> tuple[np.ndarray, np.ndarray]:
    rng = np.random.default_rng(seed)
    quat = rng.normal(size=(n, 4))
    quat /= np.linalg.norm(quat, axis=1, keepdims=True)
    qpos = np.concatenate([rng.uniform(-3.0, 3.0, size=(n, 3)), quat], axis=1)
    return qpos, rng.uniform(-0.5, 0.5, size=(n, 6))


def test_set_joint_state_round_trips_and_place_moves_only_those_named():
    plant = FossenPlant(_heavies())
    qpos, qvel = _random_joint_states(3, seed=11)
    plant.set_joint_state(qpos, qvel)
    got_q, got_v = plant.joint_state()
    np.testing.assert_array_equal(got_q, qpos)
    np.testing.assert_array_equal(got_v, qvel)
    new_q, new_v = _random_joint_states(2, seed=12)
    plant.place(np.array([2, 0]), new_q, new_v)
    got_q, got_v = plant.joint_state()
    np.testing.assert_array_equal(got_q, [new_q[1], qpos[1], new_q[0]])
    np.testing.assert_array_equal(got_v, [new_v[1], qvel[1], new_v[0]])
    # Placed, a vehicle's sensors are those of the state it was put at (a forward pass).
    alone = FossenPhysics.from_vehicle(_vehicle())
    alone.data.qpos[alone.qpos_adr : alone.qpos_adr + 7] = new_q[0]
    alone.data.qvel[alone.dof_adr : alone.dof_adr + 6] = new_v[0]
    alone.forward()
    np.testing.assert_array_equal(plant.physics[2].data.sensordata, alone.data.sensordata)


def test_sensordata_is_a_forward_pass_at_the_state_and_the_thrust_acting():
    """After a sample with the lag acting, a current and a push: each vehicle's sensors equal
    a FossenPhysics forward pass of the same vehicle alone, bit for bit; the gyro reads the
    free joint's rate, the depth the NED z, and the accelerometer Fossen's model's
    acceleration at the thrust the lag gives now (computed here, not by the physics) less
    gravity, to 1e-9 m/s^2."""
    currents = (None, CURRENT_NED, None)
    plant = FossenPlant(_heavies())
    wrench = np.zeros((3, 6))
    wrench[2] = WRENCH
    plant.set_inputs(wrench=wrench, current=_current_blocks(currents))
    f = _commands(1, seed=13)[0]
    plant.set_commands(f)
    plant.advance(SUBSTEPS, _everyone())
    got = plant.sensordata()
    alone = _heavies(currents)
    alone[2].external_wrench = WRENCH.copy()
    for ph, fi in zip(alone, f, strict=True):
        ph.set_thrust(fi)
        ph.step(SUBSTEPS)
        ph.forward()
    np.testing.assert_array_equal(got, [ph.data.sensordata for ph in alone])
    model = plant.physics[0].model
    adr = {name: int(model.sensor(name).adr[0]) for name in ("imu_gyro", "imu_accel")}
    depth_adr = int(model.sensor("depth_pressure").adr[0])
    g = -model.opt.gravity  # MuJoCo world (NWU): the accelerometer reads a - g
    qpos, qvel = plant.joint_state()
    for i, ph in enumerate(plant.physics):
        np.testing.assert_allclose(got[i, adr["imu_gyro"] : adr["imu_gyro"] + 3], qvel[i, 3:])
        assert got[i, depth_adr + 2] == pytest.approx(-ph.eta()[2], abs=1e-12)
        R_mj = np.empty(9)
        mujoco.mju_quat2Mat(R_mj, qpos[i, 3:])
        R_mj = R_mj.reshape(3, 3)
        nu = frames.nu_from_qvel(qvel[i], R_mj)
        nu_dot = accelerations(
            ph.vehicle.model,
            frames.rotation_ned_from_mj(R_mj),
            nu,
            plant.thrusts()[i],
            v_c_ned=currents[i],
            wrench=None if i != 2 else WRENCH,
        )
        a_frd = nu_dot[:3] + np.cross(nu[3:], nu[:3])
        expected = frames.FLIP * a_frd + R_mj.T @ g
        np.testing.assert_allclose(
            got[i, adr["imu_accel"] : adr["imu_accel"] + 3], expected, rtol=0, atol=1e-9
        )
    # The thrust matters to what they read: vehicle 0 with no thrust reads otherwise.
    still = _heavies()[0]
    still.set_thrust(np.zeros(K))
    still.step(SUBSTEPS)
    still.forward()
    assert np.abs(still.data.sensordata - got[0]).max() > 1e-2


def test_a_thrust_factor_scales_what_a_thruster_is_told_before_the_lag():
    """Factor 0.5 on vehicle 1's thrusters, 0.8 and 0 on two of vehicle 2's: each steps bit for
    bit as a FossenPhysics told that fraction of its saturated command (the factor before the
    lag); held 1 s (50 time constants of the T200's lag), a factor 0.5 gives half the steady
    thrust to 1e-9 N, and on the way the thrust follows the lag's closed form towards it."""
    factor = np.ones((3, K))
    factor[1] = 0.5
    factor[2, 3], factor[2, 6] = 0.8, 0.0
    plant = FossenPlant(_heavies())
    plant.set_inputs(thrust_factor=factor)
    alone = _heavies()
    f = _commands(1, seed=17)[0]
    lo, hi = plant.thrust_limits[..., 0], plant.thrust_limits[..., 1]
    target = np.minimum(np.maximum(f, lo), hi)
    tau = np.array([t.time_constant_s for t in _vehicle().thrusters])
    plant.set_commands(f)
    plant.advance(SUBSTEPS, _everyone())
    lagged = factor * target * -np.expm1(-SUBSTEPS * DT_S / tau)  # from no thrust
    np.testing.assert_allclose(plant.thrusts(), lagged, rtol=0, atol=1e-12)
    assert np.abs(plant.thrusts() - factor * target).max() > 1e-2  # not there yet
    for _ in range(9):
        plant.advance(SUBSTEPS, _everyone())
    for ph, told in zip(alone, factor * target, strict=True):
        ph.set_thrust(told)
        ph.step(10 * SUBSTEPS)
    qpos, qvel = plant.joint_state()
    np.testing.assert_array_equal(qpos, [_joint(ph)[0] for ph in alone])
    np.testing.assert_array_equal(qvel, [_joint(ph)[1] for ph in alone])
    np.testing.assert_allclose(plant.thrusts()[1], 0.5 * target[1], rtol=0, atol=1e-9)
    np.testing.assert_allclose(plant.thrusts()[0], target[0], rtol=0, atol=1e-9)
    assert plant.thrusts()[2, 6] == 0.0 and np.abs(target[2, 6]) > 1.0
    # The factor matters: whole thrusters take vehicle 1 elsewhere.
    whole = _heavies()[1]
    whole.set_thrust(target[1])
    whole.step(10 * SUBSTEPS)
    assert np.abs(_joint(whole)[0][:3] - qpos[1, :3]).max() > 1e-2
    # A factor given after the commands scales those held; set_thrusts makes the scaled
    # thrust the one acting (it holds).
    plant.set_inputs(thrust_factor=np.full((3, K), 0.25))
    plant.set_thrusts(f, _everyone())
    np.testing.assert_array_equal(plant.thrusts(), 0.25 * target)
    held = plant.thrusts()
    plant.advance(SUBSTEPS, _everyone())
    np.testing.assert_allclose(plant.thrusts(), held, rtol=0, atol=1e-12)


def test_what_it_does_not_take_yet_is_refused():
    """A current that is not finite, a thrust factor outside [0, 1] or not finite and
    misshaped inputs raise, naming what, and change nothing; a model shared by two vehicles
    (one control callback each) is refused."""
    plant = FossenPlant(_heavies())
    block = _current_blocks((None, CURRENT_NED, None))
    block[1, 3] = np.nan
    with pytest.raises(ValueError, match="must be finite"):
        plant.set_inputs(current=block)
    plant.set_commands(np.full((3, K), 10.0))
    for bad in (1.5, -0.1, np.nan, np.inf):
        factor = np.ones((3, K))
        factor[2, 5] = bad
        with pytest.raises(ValueError, match=r"finite and in \[0, 1\]"):
            plant.set_inputs(thrust_factor=factor, wrench=np.ones((3, 6)))
    with pytest.raises(ValueError, match=r"`thrust_factor` must have shape \(3, 8\)"):
        plant.set_inputs(thrust_factor=np.ones((3, 4)))
    np.testing.assert_array_equal([ph.data.ctrl for ph in plant.physics], np.full((3, K), 10.0))
    plant.set_inputs(thrust_factor=np.ones((3, K)))  # no fault: accepted, nothing changed
    np.testing.assert_array_equal([ph.data.ctrl for ph in plant.physics], np.full((3, K), 10.0))
    with pytest.raises(ValueError, match=r"`f_cmd` must have shape \(3, 8\)"):
        plant.set_commands(np.zeros((3, 4)))
    with pytest.raises(ValueError, match="wrench"):
        plant.set_inputs(wrench=np.zeros((3, 3)))
    # Refused inputs change nothing.
    assert all(ph.current_ned is None and ph.external_wrench is None for ph in plant.physics)
    ph = _heavies()[0]
    twin = FossenPhysics(ph.model, _vehicle())
    with pytest.raises(ValueError, match="its own MjModel"):
        FossenPlant([ph, twin])
