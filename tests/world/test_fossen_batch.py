"""The fossen family's batch plant (sim/world/fossen_batch.py): N BlueROV2 Heavies, each with
its own coefficients, on one plugin model under `mujoco.batch.Batch`. Each test holds it to an
independent reference: `FossenPlant` (sim/world/fossen_plant.py), whose vehicles are
`FossenPhysics` each with its own Python-path injection of Fossen's model, and the vehicles'
own data (M_RB, thrust ranges, lags). The plugin and the Python path solve M nu_dot = F
differently (a Cholesky factor against M^-1), so they agree to rounding, not bit for bit. The
comparison prints what it measured:

    python -m pytest tests/world/test_fossen_batch.py -q -s | grep measured
"""

from __future__ import annotations

from dataclasses import replace
from functools import cache

import mujoco
import numpy as np
import pytest

from sim.dynamics.current import sample_inputs
from sim.dynamics.fossen import ALL_TERMS, FossenTerms
from sim.dynamics.fossen_data import FossenVehicle, load_fossen_vehicle
from sim.world import fossen_plugin as fp
from sim.world import frames
from sim.world.fossen_batch import FossenBatchPlant, batch_model, model_terms
from sim.world.fossen_physics import FossenPhysics
from sim.world.fossen_plant import FossenPlant
from tests.conftest import ROOT

HEAVY = ROOT / "models" / "bluerov2_heavy"
SOURCES = (None, "wu2018", "bluerov2_ignition")  # the chosen source and two of its spread
K = 8  # the Heavy's thrusters
DT_S = 0.01  # the Heavy's MJCF time step
SUBSTEPS = 10  # physics steps per control sample
SAMPLES = 20  # 2 s
TOLERANCE = 1e-12  # m, quaternion, m/s, rad/s, N: rounding, not a model difference
STARTS = [
    (np.array([0.0, 0.0, 1.0, 0.0, 0.0, 0.0]), np.zeros(6)),
    (np.array([1.0, -0.5, 2.0, 0.1, -0.05, 0.8]), np.array([0.2, 0.05, -0.02, 0.03, 0.0, 0.1])),
    (np.array([-2.0, 1.0, 0.5, -0.08, 0.1, -2.0]), np.array([-0.1, 0.1, 0.05, 0.0, 0.05, -0.1])),
]
CURRENTS = np.array([[0.2, -0.1, 0.05], [0.0, 0.3, 0.0], [-0.15, 0.05, 0.02]])  # NED, m/s
WRENCHES = np.array(
    [
        [5.0, -3.0, 2.0, 0.5, -0.4, 0.3],
        [-2.0, 4.0, -1.0, -0.2, 0.3, -0.5],
        [0.0, 0.0, 6.0, 0.0, 0.6, 0.0],
    ]
)  # N, N m


@cache
def _vehicle(source: str | None) -> FossenVehicle:
    return load_fossen_vehicle(HEAVY, spread=source)


def _vehicles() -> list[FossenVehicle]:
    return [_vehicle(s) for s in SOURCES]


@cache
def _model() -> mujoco.MjModel:
    return batch_model(_vehicle(None))


def _joint_starts() -> tuple[np.ndarray, np.ndarray]:
    qpos = np.array([frames.qpos_from_eta(eta) for eta, _ in STARTS])
    R_mj = frames.rotation_mj_from_quat(qpos[:, 3:])
    qvel = np.array([frames.qvel_from_nu(nu, R) for (_, nu), R in zip(STARTS, R_mj, strict=True)])
    return qpos, qvel


def _batch(vehicles: list[FossenVehicle] | None = None) -> FossenBatchPlant:
    plant = FossenBatchPlant(_model(), vehicles or _vehicles())
    plant.set_joint_state(*_joint_starts())
    return plant


def _python(vehicles: list[FossenVehicle] | None = None) -> FossenPlant:
    plant = FossenPlant([FossenPhysics.from_vehicle(v) for v in vehicles or _vehicles()])
    plant.set_joint_state(*_joint_starts())
    return plant


def _current_blocks(currents: np.ndarray) -> np.ndarray:
    """Constant currents as the plants' per-sample blocks (a zero rate)."""
    return np.array([sample_inputs(c, c, 0.0, SUBSTEPS * DT_S) for c in currents])


def _commands(samples: int, seed: int) -> np.ndarray:
    """(samples, 3, K) thrust commands (N), within and beyond the T200's range."""
    return np.random.default_rng(seed).uniform(-45.0, 55.0, size=(samples, 3, K))


def _factors(seed: int) -> np.ndarray:
    """(3, K) factors in [0, 1], one thruster whole, one dead (0) and the rest degraded."""
    f = np.random.default_rng(seed).uniform(0.3, 0.95, size=(3, K))
    f[:, 0], f[:, 1] = 1.0, 0.0
    return f


def _everyone() -> np.ndarray:
    return np.ones(3, dtype=bool)


def test_three_sources_on_one_batch_equal_their_python_plants():
    """The chosen source, Wu 2018 and bluerov2_ignition's coefficients on one batch, over 2 s
    of random thrust commands (saturating) with a wrench, a constant current, thrust factors
    (one changed mid-way) and the lag from a thrust acting at the start: every recorded step,
    the thrusts and the sensors equal FossenPlant's to rounding; and the sources matter (the
    same commands on three chosen-source vehicles end centimetres away)."""
    batch, python = _batch(), _python()
    f0 = np.linspace(-20.0, 30.0, K) * np.array([[1.0], [0.5], [-0.7]])
    inputs = {"wrench": WRENCHES, "current": _current_blocks(CURRENTS)}
    for plant in (batch, python):
        plant.set_inputs(**inputs, thrust_factor=_factors(1))
        plant.set_thrusts(f0, _everyone())
    commands = _commands(SAMPLES, seed=4)
    worst = {"qpos": 0.0, "qvel": 0.0, "thrust": 0.0, "t": 0.0}
    for s, f in enumerate(commands):
        if s == SAMPLES // 2:
            for plant in (batch, python):
                plant.set_inputs(thrust_factor=_factors(2))
        batch.set_commands(f)
        python.set_commands(f)
        got, want = batch.advance(SUBSTEPS, _everyone()), python.advance(SUBSTEPS, _everyone())
        assert got.done.tolist() == [SUBSTEPS] * 3 and got.failure == ["", "", ""]
        worst["qpos"] = max(worst["qpos"], np.abs(got.qpos - want.qpos).max())
        worst["qvel"] = max(worst["qvel"], np.abs(got.qvel - want.qvel).max())
        worst["thrust"] = max(worst["thrust"], np.abs(batch.thrusts() - python.thrusts()).max())
        worst["t"] = max(worst["t"], np.abs(got.t - want.t).max())
    sensors = np.abs(batch.sensordata() - python.sensordata()).max()
    print(
        f"measured FossenBatchPlant vs FossenPlant, 3 sources, 2 s: {worst}, sensors {sensors:.3g}"
    )
    assert max(worst.values()) < TOLERANCE
    assert sensors < 1e3 * TOLERANCE  # the accelerometer, ~10 m/s^2, to a few ulps of it
    np.testing.assert_array_equal(batch.propeller_speeds(), batch.thrusts())
    # The saturation was exercised, and the vehicles went somewhere.
    lo, hi = batch.thrust_limits[..., 0], batch.thrust_limits[..., 1]
    assert (commands > hi).any() and (commands < lo).any()
    qpos, _ = batch.joint_state()
    assert np.linalg.norm(qpos[:, :3] - _joint_starts()[0][:, :3], axis=1).min() > 0.05
    # Each source's coefficients acted: the chosen source's vehicle under the same inputs ends
    # elsewhere than Wu's and ignition's.
    chosen = _batch([_vehicle(None)] * 3)
    chosen.set_inputs(**inputs, thrust_factor=_factors(1))
    chosen.set_thrusts(f0, _everyone())
    for s, f in enumerate(commands):
        if s == SAMPLES // 2:
            chosen.set_inputs(thrust_factor=_factors(2))
        chosen.set_commands(f)
        chosen.advance(SUBSTEPS, _everyone())
    other, _ = chosen.joint_state()
    np.testing.assert_array_equal(other[0], qpos[0])  # the same vehicle: the same bits
    for i in (1, 2):
        assert np.abs(other[i, :3] - qpos[i, :3]).max() > 1e-2


def test_each_simulation_has_its_vehicles_inertia_ranges_lags_and_gravity():
    """Simulation i's model (Batch.get_model) holds vehicle i's data: M_RB rebuilt from the
    body's mass, centre of mass, principal inertia and axes as MuJoCo holds them equals the
    vehicle's M_RB (fossen.rigid_body_mass_matrix) to 1e-12; the thrusters' control ranges
    are its curves' thrust range, the lags its time constants, gravity its weight over its
    mass, the law's block its own; the law's switches are those the model was compiled with."""
    plant = _batch()
    body = plant.model.body("bluerov2_heavy").id
    for i, v in enumerate(_vehicles()):
        m = plant.batch.get_model(i)
        mass = float(m.body_mass[body])
        R = np.empty(9)
        mujoco.mju_quat2Mat(R, m.body_iquat[body])
        R = R.reshape(3, 3)
        I_G_mj = R @ np.diag(m.body_inertia[body]) @ R.T
        T = np.diag(frames.FLIP)  # MuJoCo's FLU to FRD
        r_G, I_G = T @ m.body_ipos[body], T @ I_G_mj @ T
        S = np.array([[0.0, -r_G[2], r_G[1]], [r_G[2], 0.0, -r_G[0]], [-r_G[1], r_G[0], 0.0]])
        M_RB = np.block([[mass * np.eye(3), -mass * S], [mass * S, I_G - mass * S @ S]])
        np.testing.assert_allclose(M_RB, v.M_RB, rtol=0, atol=1e-12)
        ids = fp.layout(m).actuators
        limits = [(t.curve.min_thrust_N, t.curve.max_thrust_N) for t in v.thrusters]
        np.testing.assert_array_equal(m.actuator_ctrlrange[ids], limits)
        np.testing.assert_array_equal(plant.thrust_limits[i], limits)
        tau = [t.time_constant_s for t in v.thrusters]
        np.testing.assert_array_equal(m.numeric(fp.TIME_CONSTANTS).data, tau)
        assert m.opt.gravity[2] == pytest.approx(-v.model.weight_N / v.model.mass_kg, abs=1e-14)
        assert m.numeric(fp.BLOCK).data[1] == v.model.mass_kg
    # The law's switches are the model's: those it was compiled with.
    assert model_terms(plant.model) == ALL_TERMS
    undamped = FossenTerms(damping=False, restoring=False)
    assert model_terms(batch_model(_vehicle(None), terms=undamped)) == undamped
    # The sources differ where the test needs them to: mass, centre of gravity, damping.
    masses = {v.model.mass_kg for v in _vehicles()}
    assert len(masses) == 3
    assert len({float(v.model.r_G_m[2]) for v in _vehicles()}) == 3


def test_a_thrust_factor_scales_the_command_before_the_lag():
    """Factor 0.5 on every thruster of vehicle 1: after 1 s held (50 time constants of the
    T200's lag) its thrust is half the saturated command to 1e-9 N, and on the way it follows
    the lag's closed form towards that half from the thrust before, to 1e-12."""
    plant = _batch()
    factor = np.ones((3, K))
    factor[1] = 0.5
    plant.set_inputs(thrust_factor=factor)
    f = _commands(1, seed=9)[0]
    target = np.minimum(np.maximum(f, plant.thrust_limits[..., 0]), plant.thrust_limits[..., 1])
    tau = np.array([t.time_constant_s for t in _vehicle(None).thrusters])
    before = plant.thrusts()
    plant.set_commands(f)
    plant.advance(SUBSTEPS, _everyone())
    lagged = factor * target + (before - factor * target) * np.exp(-SUBSTEPS * DT_S / tau)
    np.testing.assert_allclose(plant.thrusts(), lagged, rtol=0, atol=1e-12)
    assert np.abs(plant.thrusts() - factor * target).max() > 1e-2  # not there yet
    for _ in range(9):
        plant.advance(SUBSTEPS, _everyone())
    np.testing.assert_allclose(plant.thrusts()[1], 0.5 * target[1], rtol=0, atol=1e-9)
    np.testing.assert_allclose(plant.thrusts()[[0, 2]], target[[0, 2]], rtol=0, atol=1e-9)
    # Given after the commands, a factor scales the commands held.
    plant.set_inputs(thrust_factor=np.full((3, K), 0.25))
    plant.set_thrusts(f, _everyone())
    np.testing.assert_allclose(plant.thrusts(), 0.25 * target, rtol=0, atol=1e-12)


def test_an_inactive_vehicle_is_held_still_and_its_lag_with_it():
    """Vehicle 1 left out of a sample: it does not move, its records repeat where it is, its
    thrust stays, its clock takes the others'; then it goes on as FossenPlant's vehicle left
    out the same way, to rounding."""
    batch, python = _batch(), _python()
    f = _commands(3, seed=6)
    for plant in (batch, python):
        plant.set_inputs(current=_current_blocks(CURRENTS))
        plant.set_commands(f[0])
        plant.advance(SUBSTEPS, _everyone())
    before_q, before_v = batch.joint_state()
    thrust = batch.thrusts()
    held = np.array([True, False, True])
    for plant in (batch, python):
        plant.set_commands(f[1])
    steps = batch.advance(SUBSTEPS, held)
    python.advance(SUBSTEPS, held)
    assert steps.done.tolist() == [SUBSTEPS, 0, SUBSTEPS]
    assert not steps.valid[1].any() and steps.valid[[0, 2]].all()
    after_q, after_v = batch.joint_state()
    np.testing.assert_array_equal(after_q[1], before_q[1])
    np.testing.assert_array_equal(after_v[1], before_v[1])
    np.testing.assert_array_equal(steps.qpos[1], np.repeat(before_q[1][None], SUBSTEPS, axis=0))
    np.testing.assert_array_equal(steps.qvel[1], np.repeat(before_v[1][None], SUBSTEPS, axis=0))
    assert np.abs(after_q[[0, 2], :3] - before_q[[0, 2], :3]).max() > 1e-3
    np.testing.assert_allclose(batch.thrusts()[1], thrust[1], rtol=0, atol=1e-12)
    assert np.abs(batch.thrusts()[0] - thrust[0]).max() > 1.0
    np.testing.assert_allclose(batch.batch.bind("time"), 0.2, rtol=0, atol=1e-12)
    for plant in (batch, python):
        plant.set_commands(f[2])
    again = batch.advance(SUBSTEPS, _everyone())
    want = python.advance(SUBSTEPS, _everyone())
    np.testing.assert_allclose(again.t, want.t, rtol=0, atol=1e-12)
    np.testing.assert_allclose(again.qpos, want.qpos, rtol=0, atol=TOLERANCE)
    np.testing.assert_allclose(again.qvel, want.qvel, rtol=0, atol=TOLERANCE)
    np.testing.assert_allclose(batch.thrusts(), python.thrusts(), rtol=0, atol=TOLERANCE)


def test_rewind_keeps_the_thrust_acting_and_dates_the_steps_afresh():
    plant = _batch()
    plant.set_commands(np.full((3, K), 30.0))
    plant.advance(SUBSTEPS, _everyone())
    thrust = plant.thrusts()
    plant.rewind()
    np.testing.assert_array_equal(plant.thrusts(), thrust)
    steps = plant.advance(SUBSTEPS, _everyone())
    np.testing.assert_allclose(steps.t, DT_S * np.arange(1, SUBSTEPS + 1), rtol=0, atol=1e-12)


def test_a_vehicle_that_blows_up_stops_at_the_step_the_python_plant_stops_it():
    """A 1e4 N m yaw moment on vehicle 0 (the chosen source: its rate passes 100 rad/s within
    the sample): both plants stop it at the same step, at the same time, with the reason;
    vehicles 1 and 2 take every step."""
    push = np.zeros((3, 6))
    push[0, 5] = 1e4
    results = []
    for plant in (_batch(), _python()):
        plant.set_inputs(wrench=push)
        plant.set_commands(_commands(1, seed=7)[0])
        results.append(plant.advance(30, _everyone()))
    got, want = results
    k = int(got.done[0])
    assert 0 < k < 30 and got.done.tolist() == want.done.tolist() == [k, 30, 30]
    assert got.failure_t[0] == want.failure_t[0]
    assert got.failure[0].startswith(f"t = {got.t[k]:.3f} s: diverged: speed ")
    assert got.failure[1] == got.failure[2] == ""
    np.testing.assert_allclose(got.qvel[0, :k], want.qvel[0, :k], rtol=1e-12, atol=TOLERANCE)


def test_bad_inputs_are_refused_and_change_nothing():
    """Misshaped commands and inputs, factors outside [0, 1] or not finite, a current that is
    not finite, a bad vehicle mask: ValueError, the plant unchanged. No vehicle, or one whose
    centre of gravity needs a non-`simple` body on a model compiled without it, is refused
    when the plant is made."""
    plant = _batch()
    plant.set_commands(np.full((3, K), 10.0))
    ctrl = plant.batch.bind("ctrl").copy()
    userdata = plant.batch.bind("userdata").copy()
    bad_factors = [np.full((3, K - 1), 0.5), np.full((3, K), 1.5), np.full((3, K), -0.1)]
    bad_factors.append(np.where(np.eye(3, K, dtype=bool), np.nan, 1.0))
    for factor in bad_factors:
        with pytest.raises(ValueError, match=r"thrust_factor|thrust factor"):
            plant.set_inputs(thrust_factor=factor, wrench=np.ones((3, 6)))
    with pytest.raises(ValueError, match=r"`f_cmd` must have shape \(3, 8\)"):
        plant.set_commands(np.zeros((3, 4)))
    with pytest.raises(ValueError, match=r"`thrust_N` must have shape \(3, 8\)"):
        plant.set_thrusts(np.zeros((2, K)), _everyone())
    with pytest.raises(ValueError, match="wrench"):
        plant.set_inputs(wrench=np.zeros((3, 3)))
    with pytest.raises(ValueError, match="current"):
        plant.set_inputs(current=np.zeros((3, 3)))
    block = _current_blocks(CURRENTS)
    block[2, 4] = np.nan  # a rate that is no number
    with pytest.raises(ValueError, match="must be finite"):
        plant.set_inputs(current=block)
    with pytest.raises(ValueError, match="vehicle mask"):
        plant.advance(SUBSTEPS, np.array([1, 0, 1]))
    np.testing.assert_array_equal(plant.batch.bind("ctrl"), ctrl)
    np.testing.assert_array_equal(plant.batch.bind("userdata"), userdata)
    with pytest.raises(ValueError, match="at least one vehicle"):
        FossenBatchPlant(_model(), [])
    simple = fp.build_fossen_model(_vehicle(None))  # the body compiled `simple`
    FossenBatchPlant(simple, [_vehicle(None)])  # its own inertia fits
    with pytest.raises(ValueError, match="vehicle 1's centre of gravity"):
        FossenBatchPlant(simple, _vehicles())


# --- the REMUS 100: fins and a propeller, commanded in their units, in a changing current ---
REMUS = ROOT / "models" / "remus100"
REMUS_DT_S = 0.02  # the REMUS MJCF's time step
REMUS_SAMPLES = 30  # of SUBSTEPS steps: 300 steps, 6 s
REMUS_STARTS = [
    (np.array([0.0, 0.0, 5.0, 0.0, 0.0, 0.0]), np.array([1.5, 0.0, 0.0, 0.0, 0.0, 0.0])),
    (np.array([3.0, -2.0, 8.0, 0.05, -0.1, 1.0]), np.array([1.0, 0.1, -0.05, 0.02, 0.01, 0.1])),
    (np.array([-5.0, 4.0, 2.0, -0.03, 0.08, -2.5]), np.array([0.3, -0.1, 0.1, 0.0, -0.05, 0.0])),
]
# b (NED, m/s) at t = 0 and its rate (m/s^2): PVS's case-9 current, one turning and
# strengthening, one slowing from the north-east.
REMUS_B = np.array([[-0.49240388, 0.08682409, 0.0], [0.2, -0.3, 0.0], [0.6, 0.6, 0.1]])
REMUS_RATES = np.array([[0.0, 0.0, 0.0], [0.01, 0.02, 0.0], [-0.02, -0.01, 0.0]])


@cache
def _remus(version: int = 0) -> FossenVehicle:
    """The REMUS as loaded (0) and with other coefficients (1, 2): its hull's drag, its fins'
    lift slopes, its propeller's thrust coefficient, its low-speed damping, its mass."""
    v = load_fossen_vehicle(REMUS)
    if version == 0:
        return v
    m = v.model
    h = m.hull
    if version == 1:
        model = replace(
            m,
            hull=replace(h, lift_drag=replace(h.lift_drag, CD_0=1.3 * h.lift_drag.CD_0)),
            fins=tuple(replace(f, lift_slope=0.8 * f.lift_slope) for f in m.fins),
        )
    else:
        low = h.low_speed_damping
        model = replace(
            m,
            mass_kg=1.05 * m.mass_kg,
            weight_N=1.05 * m.weight_N,
            hull=replace(h, low_speed_damping=replace(low, diagonal=1.5 * low.diagonal)),
            propellers=tuple(replace(p, KT_0=0.9 * p.KT_0) for p in m.propellers),
        )
    return replace(v, model=model)


def _remus_joint_starts() -> tuple[np.ndarray, np.ndarray]:
    qpos = np.array([frames.qpos_from_eta(eta) for eta, _ in REMUS_STARTS])
    R_mj = frames.rotation_mj_from_quat(qpos[:, 3:])
    qvel = np.array(
        [frames.qvel_from_nu(nu, R) for (_, nu), R in zip(REMUS_STARTS, R_mj, strict=True)]
    )
    return qpos, qvel


def _remus_commands(samples: int, seed: int) -> np.ndarray:
    """(samples, 3, 3) commands: the fins' angles up to twice their limits either way (rad),
    the propeller's speed from 0.3 to 1.5 times its limit (rev/s)."""
    rng = np.random.default_rng(seed)
    limits = _remus().actuator_limits[:, 1]
    out = rng.uniform(-2.0, 2.0, size=(samples, 3, 3)) * limits
    out[..., 2] = rng.uniform(0.3, 1.5, size=(samples, 3)) * limits[2]
    return out


def test_three_remus_on_one_batch_equal_three_fossen_physics():
    """Three REMUS (their own coefficients) in three currents changing in time, under random
    commands beyond the fins' and the propeller's limits, for 300 steps at the MJCF's 0.02 s:
    every step's free-joint state and the servos' positions equal those of three
    FossenPhysics (the Python path) given the same per-sample current blocks and commands."""
    vehicles = [_remus(i) for i in range(3)]
    model = batch_model(vehicles[0])
    assert model.opt.timestep == REMUS_DT_S
    batch = FossenBatchPlant(model, vehicles)
    batch.set_joint_state(*_remus_joint_starts())
    physics = [FossenPhysics.from_vehicle(v) for v in vehicles]
    f0 = np.array([[0.1, -0.05, 15.0], [0.3, 0.0, 20.0], [-0.2, 0.2, 0.0]])
    for ph, (eta, nu), f in zip(physics, REMUS_STARTS, f0, strict=True):
        ph.set_state(eta, nu, thrust_N=f)
    batch.set_thrusts(f0, _everyone())
    commands = _remus_commands(REMUS_SAMPLES, seed=3)
    qpos, qvel = np.empty((SUBSTEPS, 7)), np.empty((SUBSTEPS, 6))
    worst = {"qpos": 0.0, "qvel": 0.0, "servo": 0.0}
    limits = _remus().actuator_limits
    at_limit = 0
    for s, cmd in enumerate(commands):
        t_s = s * SUBSTEPS * REMUS_DT_S
        b = REMUS_B + REMUS_RATES * t_s
        blocks = np.column_stack([b, REMUS_RATES, np.full(3, t_s)])
        batch.set_inputs(current=blocks)
        batch.set_commands(cmd)
        np.testing.assert_array_equal(batch.batch.bind("ctrl")[:, fp.layout(model).actuators], cmd)
        got = batch.advance(SUBSTEPS, _everyone())
        assert got.done.tolist() == [SUBSTEPS] * 3
        servos = batch.thrusts()
        for i, ph in enumerate(physics):
            ph.current_ned, ph.current_rate_ned, ph.current_t0 = b[i], REMUS_RATES[i], t_s
            ph.set_thrust(cmd[i])
            ph.step(SUBSTEPS, qpos=qpos, qvel=qvel)
            worst["qpos"] = max(worst["qpos"], np.abs(got.qpos[i] - qpos).max())
            worst["qvel"] = max(worst["qvel"], np.abs(got.qvel[i] - qvel).max())
            worst["servo"] = max(worst["servo"], np.abs(servos[i] - ph.thrust()).max())
        np.testing.assert_allclose(got.t, physics[0].time - REMUS_DT_S * np.arange(SUBSTEPS)[::-1])
        at_limit += int(np.sum(np.abs(servos) == limits[:, 1]))
    print(f"measured FossenBatchPlant vs FossenPhysics, 3 REMUS, 300 steps: {worst}")
    assert max(worst.values()) < TOLERANCE
    assert at_limit > 10  # the servos saturated, and their positions are the limits exactly
    np.testing.assert_array_equal(batch.propeller_speeds(), batch.thrusts())
    end, _ = batch.joint_state()
    assert np.linalg.norm(end[:, :3] - _remus_joint_starts()[0][:, :3], axis=1).min() > 2.0
    # The coefficients and currents acted: vehicle 0's commands on all three differ.
    assert np.abs(end[1, :3] - end[0, :3]).max() > 0.1


def test_the_remus_servos_are_set_and_reported_in_their_units():
    """set_thrusts makes commands and servo states: a state beyond a limit is reported at
    the limit, the command stays as told (its range, thrust_limits, is unbounded, as
    FossenPlant's); after a held command the servos follow it exactly, clamped."""
    vehicles = [_remus(0)] * 3
    plant = FossenBatchPlant(batch_model(vehicles[0]), vehicles)
    plant.set_joint_state(*_remus_joint_starts())
    limits = _remus().actuator_limits
    assert np.all(plant.thrust_limits == [-np.inf, np.inf])
    told = np.array([[0.5, -0.1, 30.0], [0.0, 0.0, 0.0], [-1.0, 0.2618, -40.0]])
    plant.set_thrusts(told, np.array([True, False, True]))
    # At the limit, to rounding: the servo's response at no time elapsed, c + (p0 - c) 1.
    held = np.clip(told * [[1], [0], [1]], limits[:, 0], limits[:, 1])
    np.testing.assert_allclose(plant.thrusts(), held, rtol=1e-15, atol=0)
    assert np.all(np.abs(plant.thrusts()) <= limits[:, 1])
    ctrl = plant.batch.bind("ctrl")[:, fp.layout(plant.model).actuators]
    np.testing.assert_array_equal(ctrl[[0, 2]], told[[0, 2]])
    cmd = np.tile([0.1, -0.1, 10.0], (3, 1))
    plant.set_commands(cmd)
    plant.advance(SUBSTEPS, _everyone())
    tau = _remus().actuator_time_constants
    p0 = np.clip(told * [[1], [0], [1]], limits[:, 0], limits[:, 1])
    expected = np.clip(cmd + (p0 - cmd) * np.exp(-SUBSTEPS * REMUS_DT_S / tau), *limits.T)
    np.testing.assert_allclose(plant.thrusts(), expected, rtol=1e-12, atol=1e-14)


def test_a_vehicle_of_another_structure_is_refused_on_a_remus_model():
    """The actuators, the counts of fins, propellers and cross-flow stations, the actuators'
    geometry are the model's: ValueError when the plant is made."""
    model = batch_model(_remus())
    with pytest.raises(ValueError, match="vehicle 1 has 8 actuators; the model has 3"):
        FossenBatchPlant(model, [_remus(), _vehicle(None)])
    v = _remus()
    cf = v.model.hull.cross_flow
    fewer = replace(cf, stations_m=cf.stations_m[:-1])
    other = replace(v, model=replace(v.model, hull=replace(v.model.hull, cross_flow=fewer)))
    with pytest.raises(ValueError, match=r"vehicle 1 has \(0, 2, 1, 20\) thrusters, fins"):
        FossenBatchPlant(model, [v, other])
    fin = replace(v.model.fins[0], position_m=np.array([-0.7, 0.0, 0.0]))
    moved = replace(v, model=replace(v.model, fins=(fin, v.model.fins[1])))
    with pytest.raises(ValueError, match="vehicle 0's actuator positions or axes"):
        FossenBatchPlant(model, [moved])
