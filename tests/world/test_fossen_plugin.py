"""The native plugin `auvsim.fossen` (sim/world/fossen_plugin.py, sim/world/native/fossen_plugin.c)
against the Python path it mirrors, sim/world/fossen_physics.py::FossenPhysics.

Every comparison steps the BlueROV2 Heavy's MJCF (RK4, its own dt = 0.01 s) from the same
state under the same commands, current, wrench and lag state: the plugin's model by plain
`mujoco.mj_step` with no Python callback, FossenPhysics by its control-callback injection.
The two are not expected to agree bit for bit: the C law solves M nu_dot = F by M's Cholesky
factor where the Python multiplies by M^-1 (sim/dynamics/native/fossen.c), so the
accelerations differ by rounding. Each test prints what it measured:

    python -m pytest tests/world/test_fossen_plugin.py -q -s | grep measured
"""

from __future__ import annotations

import copy
import dataclasses
import re

import mujoco
import numpy as np
import pytest

from sim.dynamics.fossen import ALL_TERMS, FossenTerms, generalized_force
from sim.dynamics.fossen_data import load_fossen_vehicle
from sim.dynamics.kinematics import rotation_ned
from sim.errors import InputError
from sim.world import fossen_plugin as fp
from sim.world.fossen_native import BLOCK_FIELDS, block_size
from sim.world.fossen_physics import FossenPhysics, thrust_actuators
from sim.world.plant import mujoco_messages
from sim.world.vehicle_model import load_spec
from tests.conftest import ROOT

HEAVY = ROOT / "models" / "bluerov2_heavy"
CURRENT_NED = np.array([0.2, -0.1, 0.05])  # m/s, every component non-zero
WRENCH = np.array([3.0, -2.0, 1.5, 0.3, -0.2, 0.4])  # N, N m: every component non-zero
ETA0 = np.array([0.3, -0.2, 1.0, 0.1, -0.05, 0.4])
NU0 = np.array([0.2, 0.05, -0.03, 0.02, -0.04, 0.1])
HEAVY_K = load_fossen_vehicle(HEAVY).model.thrusters
TOLERANCE = 1e-12  # m, rad (quaternion), m/s, rad/s, N: rounding, not a model difference


@pytest.fixture(scope="module")
def heavy():
    return load_fossen_vehicle(HEAVY)


def _pair(vehicle, terms=ALL_TERMS, current=CURRENT_NED, wrench=WRENCH):
    """FossenPhysics and the plugin's model and data, in the same state with the same inputs
    (the lag's state: a thrust acting on every thruster)."""
    ph = FossenPhysics.from_vehicle(vehicle, terms=terms, current_ned=current)
    ph.external_wrench = wrench
    K = vehicle.model.thrusters
    f0 = np.linspace(-10.0, 15.0, K)
    ph.set_state(ETA0, NU0, thrust_N=f0)
    m = fp.build_fossen_model(vehicle, terms=terms)
    d = mujoco.MjData(m)
    d.qpos[:], d.qvel[:] = ph.data.qpos, ph.data.qvel
    if current is not None:
        fp.set_current(m, d, current)
    if wrench is not None:
        fp.set_wrench(m, d, wrench)
    fp.set_thrust_state(m, d, f0)
    mujoco.mj_forward(m, d)
    return ph, m, d


def test_every_term_acts_at_the_start(heavy):
    """The premise of the comparisons: at the start state each term of Fossen's model, the
    current and the wrench change the generalized force by more than 0.01 N (N m)."""
    R, f = rotation_ned(*ETA0[3:]), np.linspace(-10.0, 15.0, heavy.model.thrusters)
    full = generalized_force(heavy.model, R, NU0, f, v_c_ned=CURRENT_NED, wrench=WRENCH)
    for name in (f.name for f in dataclasses.fields(FossenTerms)):
        off = FossenTerms(**{name: False})
        less = generalized_force(
            heavy.model, R, NU0, f, v_c_ned=CURRENT_NED, wrench=WRENCH, terms=off
        )
        assert np.abs(full - less).max() > 1e-2, name
    still = generalized_force(heavy.model, R, NU0, f, wrench=WRENCH)
    assert np.abs(full - still).max() > 1e-2
    assert np.abs(full - generalized_force(heavy.model, R, NU0, f, v_c_ned=CURRENT_NED)).max() > 1


def test_the_plugin_steps_as_fossen_physics(heavy):
    """Four seconds of varied thrust (a new random thrust on each thruster every 0.5 s,
    within +-30 N) with every term on, a current, a wrench and the lag from a thrust acting at
    the start: position, attitude, velocities and the lag's state agree at every step."""
    ph, m, d = _pair(heavy)
    K = heavy.model.thrusters
    rng = np.random.default_rng(2)
    worst = {"qpos": 0.0, "qvel": 0.0, "lag": 0.0}
    for _ in range(8):
        f = rng.uniform(-30.0, 30.0, K)
        ph.set_thrust(f)
        fp.set_thrust(m, d, f)
        for _ in range(50):
            ph.step()
            mujoco.mj_step(m, d)
            f0, t0 = fp.lag_state(m, d)
            assert t0 == d.time == ph.time  # the lag's state is dated at the step's end
            worst["qpos"] = max(worst["qpos"], np.abs(ph.data.qpos - d.qpos).max())
            worst["qvel"] = max(worst["qvel"], np.abs(ph.data.qvel - d.qvel).max())
            worst["lag"] = max(worst["lag"], np.abs(f0 - ph.thrust()).max())
    print(f"measured plugin vs FossenPhysics over 4 s (400 steps): {worst}")
    assert max(worst.values()) < TOLERANCE
    moved = ph.state()
    assert np.abs(moved[:3] - ETA0[:3]).max() > 0.3  # it went somewhere
    assert np.abs(moved[3:6] - ETA0[3:]).max() > 0.5  # and turned


@pytest.mark.parametrize(
    "terms",
    [ALL_TERMS]
    + [FossenTerms(**{f.name: False}) for f in dataclasses.fields(FossenTerms)]
    + [FossenTerms(False, False, False, False, False)],
    ids=lambda t: "-".join(k for k, v in dataclasses.asdict(t).items() if not v) or "all",
)
def test_accelerations_agree_at_random_states_with_the_block_switches(heavy, terms):
    """At 10 random states, thrusts, currents and wrenches, the plugin's qacc is
    FossenPhysics' for each setting of the block's term switches."""
    ph, m, d = _pair(heavy, terms=terms)
    rng = np.random.default_rng(5)
    K = heavy.model.thrusters
    worst = 0.0
    for _ in range(10):
        eta = np.concatenate([rng.normal(0.0, 2.0, 3), rng.normal(0.0, [0.5, 0.4, 2.0])])
        nu = rng.normal(0.0, [0.5, 0.5, 0.5, 0.3, 0.3, 0.3])
        f = rng.uniform(-40.0, 40.0, K)
        current, wrench = rng.normal(0.0, 0.3, 3), rng.normal(0.0, 5.0, 6)
        ph.current_ned, ph.external_wrench = current, wrench
        ph.set_state(eta, nu, thrust_N=f)
        fp.set_current(m, d, current)
        fp.set_wrench(m, d, wrench)
        fp.set_thrust_state(m, d, f)
        d.qpos[:], d.qvel[:] = ph.data.qpos, ph.data.qvel
        mujoco.mj_forward(m, d)
        scale = np.abs(ph.data.qacc).max()
        assert scale > 0.1
        worst = max(worst, float(np.abs(d.qacc - ph.data.qacc).max() / scale))
    print(f"measured plugin vs FossenPhysics qacc, 10 states: max rel {worst:.3g}")
    assert worst < TOLERANCE


def test_the_lag_is_exact_clamped_and_moves_with_the_clock(heavy):
    """From no thrust, a held command: after k steps each thruster's thrust is
    f (1 - exp(-k dt / tau)) to rounding, dated at the clock; a command beyond the range acts
    as the range's end (the same bits as the end itself); `set_time` keeps the thrust acting;
    mj_resetData starts the lag again from nothing at t = 0."""
    m = fp.build_fossen_model(heavy)
    d = mujoco.MjData(m)
    K, dt = heavy.model.thrusters, float(m.opt.timestep)
    tau = np.array([t.time_constant_s for t in heavy.thrusters])
    assert np.all(tau > 0.0)
    lo, hi = m.actuator_ctrlrange[fp.layout(m).actuators].T
    f = np.linspace(-30.0, 40.0, K)
    assert np.all((lo < f) & (f < hi))
    fp.set_thrust(m, d, f)
    for k in range(1, 6):
        mujoco.mj_step(m, d)
        f0, t0 = fp.lag_state(m, d)
        np.testing.assert_allclose(f0, f * -np.expm1(-k * dt / tau), rtol=1e-12, atol=1e-12)
        assert t0 == d.time
        # f_cmd + (f0 - f_cmd) exp(0): f0 to rounding, as FossenPhysics.thrust() has it.
        np.testing.assert_allclose(fp.thrust(m, d), f0, rtol=1e-15, atol=1e-14)
    # Beyond the range: MuJoCo's clamp of a limited control, in the plugin as in set_thrust.
    over = copy.copy(d)
    clamped = copy.copy(d)
    over.ctrl[fp.layout(m).actuators] = np.where(f > 0.0, 1e6, -1e6)
    clamped.ctrl[fp.layout(m).actuators] = np.where(f > 0.0, hi, lo)
    for _ in range(3):
        mujoco.mj_step(m, over)
        mujoco.mj_step(m, clamped)
    np.testing.assert_array_equal(over.qpos, clamped.qpos)
    np.testing.assert_array_equal(fp.lag_state(m, over)[0], fp.lag_state(m, clamped)[0])
    # The clock moved between steps: the thrust acting stays.
    before = fp.thrust(m, d)
    fp.set_time(m, d, 12.5)
    np.testing.assert_array_equal(fp.thrust(m, d), before)
    assert fp.lag_state(m, d)[1] == 12.5
    mujoco.mj_resetData(m, d)
    np.testing.assert_array_equal(d.plugin_state, np.zeros(K + 1))


def test_the_lag_is_part_of_mujocos_state(heavy):
    """mj_getState / mj_setState with mjSTATE_FULLPHYSICS carry the lag (what a rollout or a
    rewind needs): a run restored from mid-way continues to the same bits."""
    m = fp.build_fossen_model(heavy)
    d = mujoco.MjData(m)
    fp.set_current(m, d, CURRENT_NED)
    fp.set_thrust(m, d, np.linspace(-20.0, 20.0, heavy.model.thrusters))
    for _ in range(20):
        mujoco.mj_step(m, d)
    spec = mujoco.mjtState.mjSTATE_FULLPHYSICS
    saved = np.empty(mujoco.mj_stateSize(m, spec))
    mujoco.mj_getState(m, d, saved, spec)
    for _ in range(20):
        mujoco.mj_step(m, d)
    again = mujoco.MjData(m)
    again.userdata[:], again.ctrl[:] = d.userdata, d.ctrl
    mujoco.mj_setState(m, again, saved, spec)
    assert again.plugin_state[-1] == pytest.approx(0.2)
    for _ in range(20):
        mujoco.mj_step(m, again)
    np.testing.assert_array_equal(again.qpos, d.qpos)
    np.testing.assert_array_equal(again.plugin_state, d.plugin_state)


def test_a_changed_block_is_the_law_of_the_next_call(heavy):
    """The plugin reads the block at every call: doubling the linear damping in the compiled
    model gives the accelerations of a model built with it, and restoring it the first ones
    again, bit for bit. A block that breaks the law between calls is MuJoCo's fatal error,
    naming the reason."""
    _, m, d = _pair(heavy)
    first = d.qacc.copy()
    block = m.numeric(fp.BLOCK).data
    original = block.copy()
    heavier = dataclasses.replace(heavy.model, D_linear=2.0 * heavy.model.D_linear)
    other = fp.build_fossen_model(dataclasses.replace(heavy, model=heavier))
    block[:] = other.numeric(fp.BLOCK).data
    mujoco.mj_forward(m, d)
    changed = d.qacc.copy()
    od = mujoco.MjData(other)
    od.qpos[:], od.qvel[:], od.userdata[:] = d.qpos, d.qvel, d.userdata
    od.ctrl[:], od.plugin_state[:] = d.ctrl, d.plugin_state
    mujoco.mj_forward(other, od)
    np.testing.assert_array_equal(changed, od.qacc)
    assert np.abs(changed - first).max() > 1e-3
    block[:] = original
    mujoco.mj_forward(m, d)
    np.testing.assert_array_equal(d.qacc, first)
    block[_offset("mass_kg")] *= -1.0  # a negative mass: M is not positive definite
    with pytest.raises(mujoco.FatalError, match="not positive definite"):
        mujoco.mj_forward(m, d)


def test_changed_time_constants_are_the_lag_of_the_next_call(heavy):
    """The time constants are read at every call too (the plugin keeps the last decay factors
    it evaluated, by t, t0 and tau): halving them between two evaluations at the same time
    gives the accelerations of a fresh evaluation with the halved ones, and over a step the
    lag of the halved ones; 0 is no lag."""
    m = fp.build_fossen_model(heavy)
    d = mujoco.MjData(m)
    f = np.linspace(-30.0, 40.0, heavy.model.thrusters)
    fp.set_thrust(m, d, f)
    mujoco.mj_step(m, d)
    d.time += 0.05  # the clock moved, not the lag's date: the lag acts over the gap
    mujoco.mj_forward(m, d)
    before = d.qacc.copy()
    tau = m.numeric(fp.TIME_CONSTANTS).data
    tau *= 0.5
    mujoco.mj_forward(m, d)
    fresh = mujoco.MjData(m)
    fresh.qpos[:], fresh.qvel[:], fresh.ctrl[:] = d.qpos, d.qvel, d.ctrl
    fresh.plugin_state[:], fresh.time = d.plugin_state, d.time
    mujoco.mj_forward(m, fresh)
    np.testing.assert_array_equal(d.qacc, fresh.qacc)
    assert np.abs(d.qacc - before).max() > 1e-3
    f0, t0 = fp.lag_state(m, d)
    mujoco.mj_step(m, d)
    expected = f + (f0 - f) * np.exp(-(d.time - t0) / tau)
    np.testing.assert_allclose(fp.lag_state(m, d)[0], expected, rtol=1e-14, atol=1e-13)
    tau[:] = 0.0
    mujoco.mj_step(m, d)
    np.testing.assert_array_equal(fp.lag_state(m, d)[0], f)


# --- a bad configuration ----------------------------------------------------------------------
def _configured(vehicle) -> mujoco.MjSpec:
    spec = load_spec(vehicle.mjcf_path)
    thrust_actuators(spec, vehicle)
    fp.add_fossen(spec, vehicle)
    return spec


def _offset(field: str) -> int:
    """Where a field of the block starts (sim/world/fossen_native.py::BLOCK_FIELDS)."""
    names = [name for name, _ in BLOCK_FIELDS]
    return sum(size for _, size in BLOCK_FIELDS[: names.index(field)])


def _set_numeric(name, index, value):
    def edit(spec):
        data = list(spec.numeric(name).data)
        data[index] = value
        spec.numeric(name).data = data

    return edit


def _set_numeric_size(name, size):
    def edit(spec):
        spec.numeric(name).data = list(spec.numeric(name).data)[:size]

    return edit


def _config(key, value):
    def edit(spec):
        instance = next(p for p in spec.plugins if p.plugin_name == fp.PLUGIN)
        instance.config = {**dict(instance.config), key: value}

    return edit


def _drop_last_actuator(spec):
    _config("actuators", " ".join(f"thruster_{i}" for i in range(1, HEAVY_K)))(spec)


def _asymmetric_added_mass(spec):
    _set_numeric(fp.BLOCK, _offset("M_A") + 1, 0.5)(spec)  # M_A[0, 1], not M_A[1, 0]


def _lag_filter(spec):
    spec.actuators[0].dyntype = mujoco.mjtDyn.mjDYN_FILTEREXACT
    spec.actuators[0].dynprm = [0.1] + [0.0] * 9


def _moved_site(spec):
    spec.site("thruster_3").pos = [0.1, 0.2, 0.3]


def _short_block(spec):
    spec.numeric(fp.BLOCK).data = list(spec.numeric(fp.BLOCK).data)[:-1]


def _short_lags(spec):
    spec.numeric(fp.TIME_CONSTANTS).data = [0.1] * (HEAVY_K - 1)


BAD = {
    "short block": (_short_block, f"'{fp.BLOCK}' has size {block_size(HEAVY_K) - 1}, expected "),
    "one actuator less": (
        _drop_last_actuator,
        f"'{fp.BLOCK}' has size {block_size(HEAVY_K)}, expected {block_size(HEAVY_K - 1)}",
    ),
    "K of the block": (
        _set_numeric(fp.BLOCK, 0, HEAVY_K - 1.0),
        f"block of {HEAVY_K - 1} thrusters; attribute 'actuators' names {HEAVY_K}",
    ),
    "not finite": (
        _set_numeric(fp.BLOCK, _offset("D_linear"), float("nan")),
        "value of the block is not finite",
    ),
    "switch": (_set_numeric(fp.BLOCK, _offset("terms") + 2, 0.5), "neither 0 nor 1"),
    "negative mass": (_set_numeric(fp.BLOCK, _offset("mass_kg"), -13.5), "not positive definite"),
    "asymmetric M_A": (_asymmetric_added_mass, "not exactly symmetric"),
    "negative lag": (_set_numeric(fp.TIME_CONSTANTS, 2, -0.1), "element 2 is -0.1, must be"),
    "short lags": (
        _short_lags,
        f"'{fp.TIME_CONSTANTS}' has size {HEAVY_K - 1}, expected {HEAVY_K}",
    ),
    "unknown actuator": (_config("actuators", "thruster_1 nope"), "no actuator named 'nope'"),
    "actuator with a lag": (_lag_filter, "actuator 'thruster_1' must have no dynamics"),
    "moved site": (_moved_site, "thruster 2's position or axis is not that of site 'thruster_3'"),
    "unknown body": (_config("body", "nope"), "no body named 'nope'"),
    "userdata": (_config("userdata", "40"), "must fit in nuserdata = 13"),
}


@pytest.mark.parametrize(("edit", "words"), BAD.values(), ids=BAD)
def test_a_bad_configuration_is_refused_at_load_naming_it(heavy, edit, words):
    spec = _configured(heavy)
    spec.compile()  # the good configuration loads
    edit(spec)
    with mujoco_messages(), pytest.raises(ValueError, match=re.escape(words)):
        spec.compile()


def test_build_and_the_helpers_refuse_bad_input(heavy):
    """build_fossen_model names the MJCF and the plugin's reason; a second configuration and
    inputs of the wrong shape are refused."""

    def filtered(spec):
        spec.actuators[4].dyntype = mujoco.mjtDyn.mjDYN_FILTER
        spec.actuators[4].dynprm = [0.2] + [0.0] * 9

    with mujoco_messages(), pytest.raises(InputError) as error:
        fp.build_fossen_model(heavy, edit=filtered)
    assert heavy.mjcf_path.name in str(error.value)
    assert "actuator 'thruster_5' must have no dynamics" in str(error.value)
    spec = _configured(heavy)
    with pytest.raises(InputError, match="already has the plugin's configuration"):
        fp.add_fossen(spec, heavy)
    m = spec.compile()
    d = mujoco.MjData(m)
    with pytest.raises(ValueError, match=rf"`thrust_N` must have shape \({HEAVY_K},\)"):
        fp.set_thrust(m, d, np.zeros(HEAVY_K - 1))
    with pytest.raises(ValueError, match="`v_c_ned` must be finite"):
        fp.set_current(m, d, [0.0, np.nan, 0.0])
    with pytest.raises(InputError, match="no fossen plugin instance"):
        fp.layout(fp.build_fossen_model(heavy, plugin=False))


def test_the_c_header_is_the_python_userdata_table():
    """sim/world/native/fossen_userdata.h is generated from `USERDATA_SLOTS` (`python -m
    sim.world.fossen_plugin`) and current."""
    assert fp.USERDATA_HEADER.read_text(encoding="utf-8") == fp.userdata_header()
    assert fp.USERDATA == {"wrench": slice(0, 6), "current": slice(6, 13)}
    assert fp.USERDATA_SIZE == 13


# --- the REMUS 100: fins and a propeller as servos, the hull terms, a changing current -----
REMUS = ROOT / "models" / "remus100"
REMUS_DT_S = 0.02  # the REMUS MJCF's time step
# PVS main.py's case 9 current, 0.5 m/s from 170 deg (NED), strengthening and turning.
REMUS_CURRENT = 0.5 * np.array([np.cos(np.radians(170.0)), np.sin(np.radians(170.0)), 0.0])
REMUS_RATE = np.array([0.004, -0.006, 0.0])  # m/s^2
REMUS_ETA0 = np.array([0.0, 0.0, 5.0, 0.05, -0.03, 0.3])
REMUS_NU0 = np.array([1.5, 0.05, -0.02, 0.01, 0.02, 0.03])
REMUS_F0 = np.array([0.1, -0.05, 15.0])  # rudder, stern planes (rad), propeller (rev/s)


@pytest.fixture(scope="module")
def remus():
    return load_fossen_vehicle(REMUS)


def _remus_pair(vehicle, rate=REMUS_RATE):
    """FossenPhysics and the plugin's model and data of the REMUS, in the same state with the
    same current (b, its rate from t0 = 0) and servo states."""
    ph = FossenPhysics.from_vehicle(vehicle, current_ned=REMUS_CURRENT)
    ph.current_rate_ned, ph.current_t0 = rate, 0.0
    ph.set_state(REMUS_ETA0, REMUS_NU0, thrust_N=REMUS_F0)
    m = fp.build_fossen_model(vehicle)
    d = mujoco.MjData(m)
    d.qpos[:], d.qvel[:] = ph.data.qpos, ph.data.qvel
    fp.set_current(m, d, REMUS_CURRENT, rate, 0.0)
    fp.set_thrust_state(m, d, REMUS_F0)
    mujoco.mj_forward(m, d)
    return ph, m, d


def test_the_remus_steps_as_fossen_physics_with_its_servos_saturating(remus):
    """Ten seconds at the MJCF's 0.02 s in PVS's case-9 current, changing: a new command every
    0.5 s, the fins' up to twice their limits and the propeller's up to 1.5 times its speed
    limit. The commands reach the actuators unclipped, the servos clamp where they act, and
    position, attitude, velocities and the servos' states agree with FossenPhysics at every
    step."""
    ph, m, d = _remus_pair(remus)
    assert m.opt.timestep == REMUS_DT_S
    ids = fp.layout(m).actuators
    limits = remus.actuator_limits
    rng = np.random.default_rng(8)
    worst = {"qpos": 0.0, "qvel": 0.0, "servo": 0.0}
    at_limit = 0
    for _ in range(20):
        cmd = rng.uniform(-2.0, 2.0, 3) * limits[:, 1]
        cmd[2] = rng.uniform(0.3, 1.5) * limits[2, 1]
        ph.set_thrust(cmd)
        fp.set_thrust(m, d, cmd)
        np.testing.assert_array_equal(d.ctrl[ids], cmd)  # not clipped
        for _ in range(25):
            ph.step()
            mujoco.mj_step(m, d)
            state, t0 = fp.lag_state(m, d)
            assert t0 == d.time == ph.time
            worst["qpos"] = max(worst["qpos"], np.abs(ph.data.qpos - d.qpos).max())
            worst["qvel"] = max(worst["qvel"], np.abs(ph.data.qvel - d.qvel).max())
            worst["servo"] = max(worst["servo"], np.abs(state - ph.thrust()).max())
            assert np.all(np.abs(state) <= limits[:, 1])
            at_limit += int(np.sum(np.abs(state) == limits[:, 1]))
        np.testing.assert_array_equal(fp.thrust(m, d), ph.thrust())
    print(f"measured REMUS plugin vs FossenPhysics over 10 s (500 steps): {worst}")
    assert max(worst.values()) < TOLERANCE
    assert at_limit > 50  # the servos sat at their limits, exactly
    moved = ph.state()
    assert np.linalg.norm(moved[:2] - REMUS_ETA0[:2]) > 5.0  # it went somewhere
    assert np.abs(moved[3:6] - REMUS_ETA0[3:]).max() > 0.3  # and turned


def test_the_remus_accelerations_agree_at_random_states_within_a_step(remus):
    """At 20 random states, servo states and commands (beyond the limits too), currents and
    wrenches, part-way into a step (the servos' exact response to the held commands), the
    plugin's qacc is FossenPhysics'."""
    ph, m, d = _remus_pair(remus)
    rng = np.random.default_rng(12)
    limits = remus.actuator_limits[:, 1]
    worst = 0.0
    for _ in range(20):
        eta = np.concatenate([rng.normal(0.0, 5.0, 3), rng.normal(0.0, [0.2, 0.3, 2.0])])
        nu = rng.normal(0.0, [1.0, 0.2, 0.2, 0.1, 0.2, 0.2])
        f0, cmd = rng.uniform(-1.5, 1.5, (2, 3)) * limits
        b, rate = rng.normal(0.0, 0.4, 3), rng.normal(0.0, 0.01, 3)
        wrench = rng.normal(0.0, 5.0, 6)
        t0, t = rng.uniform(0.0, 100.0), rng.uniform(0.0, 0.05)
        ph.current_ned, ph.current_rate_ned, ph.current_t0 = b, rate, t0
        ph.external_wrench = wrench
        ph.set_time(t0)
        ph.set_state(eta, nu, thrust_N=f0)
        ph.set_thrust(cmd)
        ph.data.time = t0 + t
        ph.forward()
        d.time = t0
        fp.set_thrust_state(m, d, f0)
        fp.set_thrust(m, d, cmd)
        fp.set_current(m, d, b, rate, t0)
        fp.set_wrench(m, d, wrench)
        d.qpos[:], d.qvel[:] = ph.data.qpos, ph.data.qvel
        d.time = t0 + t
        mujoco.mj_forward(m, d)
        np.testing.assert_array_equal(fp.thrust(m, d), ph.thrust())
        scale = np.abs(ph.data.qacc).max()
        assert scale > 0.1
        worst = max(worst, float(np.abs(d.qacc - ph.data.qacc).max() / scale))
    print(f"measured REMUS plugin vs FossenPhysics qacc, 20 states: max rel {worst:.3g}")
    assert worst < TOLERANCE


def test_the_servos_are_exact_first_order_and_clamp_at_their_limits(remus):
    """From rest, held commands: the stern planes' 0.1 rad and the propeller's 20 rev/s are
    reached as c (1 - exp(-k dt / tau)) to rounding; the rudder told 1 rad (four times its
    limit) follows the same curve until it meets its 15 deg limit, then holds it exactly."""
    m = fp.build_fossen_model(remus)
    d = mujoco.MjData(m)
    tau, limit = remus.actuator_time_constants, remus.actuator_limits[:, 1]
    cmd = np.array([1.0, 0.1, 20.0])
    fp.set_thrust(m, d, cmd)
    reached = None
    for k in range(1, 40):
        mujoco.mj_step(m, d)
        state, _ = fp.lag_state(m, d)
        free = cmd * -np.expm1(-k * REMUS_DT_S / tau)
        np.testing.assert_allclose(state[1:], free[1:], rtol=1e-12, atol=1e-14)
        if free[0] < limit[0]:
            np.testing.assert_allclose(state[0], free[0], rtol=1e-12)
        else:
            assert state[0] == limit[0]
            reached = reached or k
    # The free response reaches the limit where c (1 - exp(-t / tau)) = limit.
    expected = np.ceil(-tau[0] * np.log(1.0 - limit[0] / cmd[0]) / REMUS_DT_S)
    assert reached == expected


def test_the_current_changes_in_time_and_is_turned_by_the_heading(remus):
    """The current block b + rate (t - t0): given at another t0 with b moved along its rate it
    is the same current (same accelerations to rounding); its rate acts (the water's
    acceleration); its vertical part is dropped in the REMUS's heading frame (the same bits)."""
    _, m, d = _remus_pair(remus)
    d.time = 3.0
    mujoco.mj_forward(m, d)
    first = d.qacc.copy()
    fp.set_current(m, d, REMUS_CURRENT + REMUS_RATE * 2.0, REMUS_RATE, 2.0)
    mujoco.mj_forward(m, d)
    np.testing.assert_allclose(d.qacc, first, rtol=0, atol=1e-14)
    fp.set_current(m, d, REMUS_CURRENT + REMUS_RATE * 3.0)  # that current, held
    mujoco.mj_forward(m, d)
    assert np.abs(d.qacc - first).max() > 1e-3
    held = d.qacc.copy()
    fp.set_current(m, d, REMUS_CURRENT + REMUS_RATE * 3.0 + np.array([0.0, 0.0, 0.3]))
    mujoco.mj_forward(m, d)
    np.testing.assert_array_equal(d.qacc, held)


def _remus_configured(vehicle) -> mujoco.MjSpec:
    spec = load_spec(vehicle.mjcf_path)
    thrust_actuators(spec, vehicle)
    fp.add_fossen(spec, vehicle)
    return spec


def _moved_fin_site(spec):
    spec.site("stern_planes").pos = [-0.7, 0.0, 0.0]


REMUS_BAD = {
    "moved fin site": (
        _moved_fin_site,
        "fin 1's position or axis is not that of site 'stern_planes'",
    ),
    "fin count": (
        _set_numeric(fp.BLOCK, _offset("fins"), 3.0),
        "is the block of 3 fins and 1 propellers; attribute 'actuators' names 3 actuators",
    ),
    "station count": (
        _set_numeric(fp.BLOCK, _offset("stations"), 20.0),
        "expected 256 (the block of 0 thrusters, 2 fins, 1 propellers and 20 stations",
    ),
    "a count that is no whole number": (
        _set_numeric(fp.BLOCK, _offset("propellers"), 0.5),
        "must be a whole number >= 0",
    ),
    "formulation switch": (
        _set_numeric(fp.BLOCK, _offset("formulation") + 1, 2.0),
        "a switch is neither 0 nor 1",
    ),
    "short servo constants": (
        _set_numeric_size(fp.TIME_CONSTANTS, 2),
        f"'{fp.TIME_CONSTANTS}' has size 2, expected 3 (one per actuator)",
    ),
}


@pytest.mark.parametrize(("edit", "words"), REMUS_BAD.values(), ids=REMUS_BAD)
def test_a_bad_remus_configuration_is_refused_at_load_naming_it(remus, edit, words):
    spec = _remus_configured(remus)
    spec.compile()  # the good configuration loads
    edit(spec)
    with mujoco_messages(), pytest.raises(ValueError, match=re.escape(words)):
        spec.compile()
