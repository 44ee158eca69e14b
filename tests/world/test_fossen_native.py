"""The native C form of Fossen's matrix model (sim/dynamics/native/fossen.c, through
sim/world/fossen_native.py) against its readable Python form (sim/dynamics/fossen.py): the
derived matrices, every term and the accelerations agree to 1e-12 over random attitudes,
velocities, thrusts and currents, with each term switched off in turn, for a synthetic vehicle
with every coupling the model has (defined here) and for the BlueROV2 Heavy's data; the REMUS
100's terms (the hull's, the formulation's, the fins' and the propeller's:
sim/dynamics/fossen_hull.py, fossen_actuators.py) agree to 1e-14 of each term and of nu_dot,
and the C law meets PVS's own fixture. The C form refuses what it cannot factor. Each REMUS
comparison prints what it measured:

    python -m pytest tests/world/test_fossen_native.py -q -s | grep measured
"""

from __future__ import annotations

from dataclasses import replace

import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from sim.dynamics import fossen
from sim.dynamics import fossen_actuators as fa
from sim.dynamics import fossen_hull as fh
from sim.dynamics.fossen import ALL_TERMS, FossenModel, FossenTerms
from sim.dynamics.fossen_data import load_fossen_vehicle
from sim.dynamics.hydro import Water
from sim.dynamics.kinematics import rotation_ned
from sim.world import fossen_native
from sim.world.fossen_native import NativeFossen
from sim.world.fossen_physics import servo_positions_mixed
from tests.conftest import MODELS, ROOT

# The two forms differ by rounding only: numpy sums its products in its own order, and the C
# solves M nu_dot = F by Cholesky where Python multiplies by M^-1 (cond(M) ~ 1e2 here).
RTOL = 1e-12
ATOL = 1e-12  # N, N m, m/s^2, rad/s^2: for entries that are ~0 (a cancellation, a 0 of M)
STATES = 200  # random states per vehicle and check
G = 9.81  # m/s^2, the synthetic vehicle's weight per kg


def close(c: np.ndarray, p: np.ndarray) -> None:
    np.testing.assert_allclose(c, p, rtol=RTOL, atol=ATOL)


def _unit(v: list[float]) -> list[float]:
    return list(np.asarray(v) / np.linalg.norm(v))


def synthetic_vehicle() -> FossenModel:
    """A 14 kg vehicle with every coupling: products of inertia, an off-centre CG in all three
    axes, a dense symmetric added mass, dense (and non-symmetric) linear and quadratic damping,
    W != B with r_B off the CG, five thrusters with oblique axes. Numbers chosen for this test
    only."""
    mass = 14.0
    M_A = np.array(
        [
            [7.0, 0.3, 0.5, 0.02, 0.1, -0.04],
            [0.3, 10.0, -0.2, 0.06, -0.03, 0.2],
            [0.5, -0.2, 12.0, 0.01, -0.3, 0.05],
            [0.02, 0.06, 0.01, 0.12, 0.004, 0.006],
            [0.1, -0.03, -0.3, 0.004, 0.18, -0.008],
            [-0.04, 0.2, 0.05, 0.006, -0.008, 0.15],
        ]
    )
    D_linear = np.array(
        [
            [5.0, 0.2, -0.1, 0.0, 0.3, 0.05],
            [0.1, 7.0, 0.2, -0.2, 0.0, 0.4],
            [-0.2, 0.1, 6.0, 0.05, -0.3, 0.0],
            [0.0, -0.1, 0.02, 0.4, 0.01, 0.02],
            [0.2, 0.0, -0.2, 0.01, 0.5, -0.03],
            [0.03, 0.3, 0.0, 0.02, -0.01, 0.3],
        ]
    )
    D_quadratic = np.array(
        [
            [20.0, 1.0, 0.5, 0.0, 0.2, 0.1],
            [0.5, 28.0, -0.4, 0.3, 0.0, 0.6],
            [0.2, -0.3, 33.0, 0.0, 0.4, 0.0],
            [0.0, 0.1, 0.0, 0.06, 0.002, 0.003],
            [0.1, 0.0, 0.3, 0.001, 0.07, 0.004],
            [0.05, 0.4, 0.0, 0.002, 0.003, 0.05],
        ]
    )
    return FossenModel(
        mass_kg=mass,
        inertia_kg_m2=np.array([[0.25, -0.012, 0.02], [-0.012, 0.33, 0.017], [0.02, 0.017, 0.4]]),
        r_G_m=np.array([0.012, -0.007, 0.025]),
        r_B_m=np.array([-0.003, 0.004, -0.015]),
        weight_N=mass * G,
        buoyancy_N=mass * G * 1.015,
        M_A=M_A,
        D_linear=D_linear,
        D_quadratic=D_quadratic,
        thruster_positions_m=np.array(
            [
                [0.2, 0.12, 0.03],
                [0.2, -0.12, 0.03],
                [-0.18, 0.1, -0.02],
                [-0.18, -0.1, -0.02],
                [0.02, 0.0, -0.08],
            ]
        ),
        thruster_axes=np.array(
            [
                _unit([1.0, -1.0, 0.1]),
                _unit([1.0, 1.0, -0.1]),
                _unit([1.0, 1.0, 0.2]),
                _unit([1.0, -1.0, -0.2]),
                _unit([0.1, 0.05, 1.0]),
            ]
        ),
    )


def bluerov2_heavy() -> FossenModel:
    return load_fossen_vehicle(MODELS / "bluerov2_heavy").model


VEHICLES = {"synthetic": synthetic_vehicle, "bluerov2_heavy": bluerov2_heavy}
# All terms, each term off in turn, all off (the inertia alone, the water's rate on it).
SWITCHES = {
    "all": ALL_TERMS,
    **{f"no_{name}": replace(ALL_TERMS, **{name: False}) for name in fossen_native.TERM_ORDER},
    "none": FossenTerms(**dict.fromkeys(fossen_native.TERM_ORDER, False)),
}


def random_states(model: FossenModel, seed: int) -> list[dict[str, np.ndarray]]:
    """STATES states: a uniform random attitude, velocities up to 2 m/s and 3 rad/s, thrusts
    up to 60 N, a current up to 1 m/s; every tenth state has an exact 0 of each kind."""
    rng = np.random.default_rng(seed)
    R = Rotation.random(STATES, random_state=rng).as_matrix()
    out = []
    for i in range(STATES):
        nu = np.concatenate([rng.uniform(-2.0, 2.0, 3), rng.uniform(-3.0, 3.0, 3)])
        f = rng.uniform(-60.0, 60.0, model.thrusters)
        v_c = rng.uniform(-1.0, 1.0, 3)
        if i % 10 == 0:
            nu[rng.integers(6)] = 0.0
            f[rng.integers(model.thrusters)] = 0.0
            v_c[rng.integers(3)] = 0.0
        out.append({"R": R[i], "nu": nu, "f": f, "v_c": v_c})
    return out


@pytest.fixture(scope="module", params=list(VEHICLES))
def vehicle(request) -> tuple[FossenModel, list[dict[str, np.ndarray]]]:
    model = VEHICLES[request.param]()
    return model, random_states(model, seed=list(VEHICLES).index(request.param))


def test_the_block_has_the_c_layout_and_the_derived_matrices_agree(vehicle):
    model, _ = vehicle
    native = NativeFossen(model)
    assert native.block.size == fossen_native.library().auvsim_fossen_block_size(model.thrusters)
    assert native.block.size == fossen_native.block_size(model.thrusters)
    m = native.matrices()
    close(m["M_RB"], fossen.rigid_body_mass_matrix(model))
    close(m["M"], fossen.mass_matrix(model))
    close(m["T"], fossen.model_thrust_configuration(model))
    L = m["M_cholesky"]
    assert np.all(np.triu(L, 1) == 0.0) and np.all(np.diag(L) > 0.0)
    close(L @ L.T, fossen.mass_matrix(model))
    # scipy's factor is the same unique one (positive diagonal).
    close(L, np.linalg.cholesky(fossen.mass_matrix(model)))


def test_each_term_agrees_over_random_states(vehicle):
    model, states = vehicle
    native = NativeFossen(model)
    for s in states:
        R, nu, f, v_c = s["R"], s["nu"], s["f"], s["v_c"]
        water = fossen.constant_current(R, nu, v_c)
        c_water = fossen_native.constant_current(R, nu, v_c)
        close(c_water.velocity, water.velocity)
        close(c_water.acceleration, water.acceleration)
        nu_r = nu - np.concatenate([water.velocity, np.zeros(3)])
        close(
            fossen_native.coriolis_term(model.rigid_body, nu),
            fossen.coriolis_term(model.rigid_body, nu),
        )
        close(fossen_native.coriolis_term(model.M_A, nu_r), fossen.coriolis_term(model.M_A, nu_r))
        close(native.damping_force(nu_r), fossen.damping_force(model, nu_r))
        close(native.restoring_force(R), fossen.restoring_force(model, R))
        close(native.thrust_force(f), fossen.thrust_force(model, f))


def test_coriolis_of_a_non_symmetric_matrix_uses_its_symmetric_part():
    """Python's C(nu) takes sym(M): the C form must too (a tank-test M_A need not be
    symmetric)."""
    rng = np.random.default_rng(7)
    for _ in range(STATES):
        M = rng.normal(size=(6, 6))
        nu = rng.normal(size=6)
        close(fossen_native.coriolis_term(M, nu), fossen.coriolis_term(M, nu))
        # and C(nu) nu does no work, as its skew-symmetric matrix says
        assert abs(nu @ fossen_native.coriolis_term(M, nu)) <= ATOL


@pytest.mark.parametrize("switches", list(SWITCHES.values()), ids=list(SWITCHES))
def test_force_and_accelerations_agree_with_each_term_off_in_turn(vehicle, switches):
    model, states = vehicle
    native = NativeFossen(model, switches)
    for s in states:
        R, nu, f, v_c = s["R"], s["nu"], s["f"], s["v_c"]
        for current in (v_c, None):
            py_F = fossen.generalized_force(model, R, nu, f, v_c_ned=current, terms=switches)
            close(native.generalized_force(R, nu, f, v_c_ned=current), py_F)
            py_a = fossen.accelerations(model, R, nu, f, v_c_ned=current, terms=switches)
            close(native.accelerations(R, nu, f, v_c_ned=current), py_a)
        # No thrusts given (Python's f=None) is no thrust, whatever the switch.
        close(
            native.accelerations(R, nu, None),
            fossen.accelerations(model, R, nu, None, terms=switches),
        )


def test_a_water_field_and_a_wrench_enter_as_in_python(vehicle):
    """A water whose rate is not the constant current's (a sheared or changing current, as
    sim/dynamics/current.py gives it) and an extra body wrench."""
    model, states = vehicle
    native = NativeFossen(model)
    rng = np.random.default_rng(11)
    for s in states:
        water = Water(
            velocity=tuple(rng.uniform(-1, 1, 3)), acceleration=tuple(rng.normal(0, 1, 3))
        )
        wrench = rng.normal(0.0, 20.0, 6)
        args = (s["R"], s["nu"], s["f"])
        close(
            native.accelerations(*args, water=water, wrench=wrench),
            fossen.accelerations(model, *args, water=water, wrench=wrench),
        )
        close(
            native.generalized_force(*args, water=water, wrench=wrench),
            fossen.generalized_force(model, *args, water=water, wrench=wrench),
        )


def test_the_block_entry_point_is_the_law_built_once(vehicle):
    """auvsim_fossen_block_accelerations builds the law per call: the same numbers, bit for
    bit, as the law built once."""
    model, states = vehicle
    native = NativeFossen(model)
    for s in states[:50]:
        args = (s["R"], s["nu"], s["f"])
        once = native.accelerations(*args, v_c_ned=s["v_c"])
        per_call = fossen_native.block_accelerations(native.block, *args, s["v_c"])
        assert np.array_equal(per_call, once)
        close(per_call, fossen.accelerations(model, *args, v_c_ned=s["v_c"]))
        assert np.array_equal(
            fossen_native.block_accelerations(native.block, *args),
            native.accelerations(*args),
        )


def test_any_thruster_count_including_none():
    """K comes from the block: one thruster, and none (T is 6 x 0)."""
    model = synthetic_vehicle()
    states = random_states(model, seed=3)[:20]
    for K in (0, 1, 8):
        positions = np.resize(model.thruster_positions_m, (K, 3))
        axes = np.resize(model.thruster_axes, (K, 3))
        m = replace(model, thruster_positions_m=positions, thruster_axes=axes)
        native = NativeFossen(m)
        assert native.matrices()["T"].shape == (6, K)
        for s in states:
            f = np.resize(s["f"], K)
            close(
                native.accelerations(s["R"], s["nu"], f, v_c_ned=s["v_c"]),
                fossen.accelerations(m, s["R"], s["nu"], f, v_c_ned=s["v_c"]),
            )


def _with_M_A(model: FossenModel, M_A: np.ndarray) -> FossenModel:
    return replace(model, M_A=M_A)


def test_the_c_form_refuses_what_it_cannot_factor():
    model = synthetic_vehicle()
    skewed = model.M_A.copy()
    skewed[0, 5] += 1e-13  # within the loader's tolerance, but no Cholesky factor of M
    with pytest.raises(ValueError, match="not exactly symmetric"):
        NativeFossen(_with_M_A(model, skewed))
    negative = model.M_A.copy()
    negative[3, 3] = -1.0  # more than the roll inertia: M has a negative eigenvalue
    assert np.linalg.eigvalsh(fossen.mass_matrix(_with_M_A(model, negative))).min() < 0
    with pytest.raises(ValueError, match="not positive definite"):
        NativeFossen(_with_M_A(model, negative))
    nan = model.D_linear.copy()
    nan[2, 2] = np.nan
    with pytest.raises(ValueError, match="not finite"):
        NativeFossen(replace(model, D_linear=nan))

    block = fossen_native.pack(model)
    R, nu = np.eye(3), np.zeros(6)
    bad_switch = block.copy()
    bad_switch[fossen_native.BLOCK_FIXED - 1] = 0.5
    with pytest.raises(ValueError, match="neither 0 nor 1"):
        fossen_native.block_accelerations(bad_switch, R, nu)
    for bad_size in (block[:-1], np.concatenate([[model.thrusters + 0.5], block[1:]]), block[:3]):
        with pytest.raises(ValueError, match="size does not match"):
            fossen_native.block_accelerations(bad_size, R, nu)


# --- the REMUS 100's terms: the hull, the formulation, fins and propellers -------------------
# Each term of the C form against its Python function over random states, currents and
# actuator positions (beyond the limits too). Where both forms do the same arithmetic in the
# same order they agree to the bit; numpy's own summation orders (einsum, matmul, sum) are
# followed where they are known, and the accelerations differ by the two solves' rounding.
TERM_RTOL = 1e-14  # of the term's largest component
NU_DOT_RTOL = 1e-14  # of nu_dot's largest component (Cholesky against M^-1, cond(M) ~ 1e2)
REMUS_STATES = 1000  # for the REMUS as loaded; VARIANT_STATES for each variant of it
VARIANT_STATES = 500
PVS_FIXTURE = ROOT / "tests" / "fixtures" / "pvs" / "remus100_dynamics.npz"
RPM_PER_RPS = 60.0  # the fixture's propeller speeds are PVS's rpm


def remus100() -> FossenModel:
    return load_fossen_vehicle(MODELS / "remus100").model


def relative_error(c: np.ndarray, p: np.ndarray) -> float:
    """max |c - p| over p's largest component (an exact 0 term must be 0 in C too)."""
    scale = float(np.abs(p).max())
    err = float(np.abs(np.asarray(c) - p).max())
    return err / scale if scale > 0.0 else (0.0 if err == 0.0 else np.inf)


def remus_states(model: FossenModel, seed: int, n: int = REMUS_STATES) -> list[dict]:
    """Random attitudes, velocities up to 2.5 m/s and 1.5 rad/s, currents up to 1 m/s with a
    rate up to 0.1 m/s^2, fins up to twice their limits and propellers up to 1.5 times their
    speed limits either way (saturation); every tenth state has exact zeros (at rest in
    still water, a zero propeller speed, a zero current)."""
    rng = np.random.default_rng(seed)
    R = Rotation.random(n, random_state=rng).as_matrix()
    lim = np.array(
        [f.limit_rad for f in model.fins] + [p.speed_limits_rps[1] for p in model.propellers]
    )
    out = []
    for i in range(n):
        nu = np.concatenate([rng.uniform(-2.5, 2.5, 3), rng.uniform(-1.5, 1.5, 3)])
        servo = rng.uniform(-1.5, 1.5, lim.size) * lim
        servo[: len(model.fins)] *= 4.0 / 3.0
        f = np.concatenate([rng.uniform(-60.0, 60.0, model.thrusters), servo])
        c = np.concatenate([rng.uniform(-1.0, 1.0, 2), [rng.uniform(-0.3, 0.3)]])
        rate = rng.normal(0.0, 0.05, 3)
        if i % 10 == 0:
            nu[rng.integers(6)] = 0.0
            f[-1] = 0.0
            c[:] = 0.0
        if i % 50 == 0:
            nu[:] = 0.0
        out.append({"R": R[i], "nu": nu, "f": f, "c": c, "rate": rate})
    return out


def variants() -> dict[str, FossenModel]:
    """The REMUS as loaded, in the standard formulation (absolute, body frame, nothing
    zeroed), with its propeller advancing through the water, and a mixed vehicle: the
    synthetic one's five thrusters, dense matrices and products of inertia with the REMUS's
    hull terms, formulation, fins and propeller (thrusters before servos in one block)."""
    remus = remus100()
    mixed = replace(
        synthetic_vehicle(),
        hull=remus.hull,
        fins=remus.fins,
        propellers=remus.propellers,
        formulation=remus.formulation,
        rho=remus.rho,
    )
    return {
        "remus100": remus,
        "standard": replace(remus, formulation=fossen.Formulation()),
        "water_advance": replace(
            remus, propellers=tuple(replace(p, advance_speed="water") for p in remus.propellers)
        ),
        "mixed": mixed,
    }


@pytest.fixture(scope="module")
def remus_variants() -> dict[str, FossenModel]:
    return variants()


def test_the_remus_block_has_the_c_layout(remus_variants):
    """The block carries the formulation, the hull terms, the fins and the propeller: its
    counts, size and the fields where the C form reads them; the Heavy's block has zeros
    there (no hull term, the standard formulation, no fins or propellers)."""
    lib = fossen_native.library()
    remus = remus_variants["remus100"]
    block = fossen_native.pack(remus)
    assert fossen_native.BLOCK_FIXED == 199
    assert fossen_native.block_counts(block) == (0, 2, 1, 21)
    assert block.size == fossen_native.block_size(0, 2, 1, 21) == 199 + 2 * 10 + 17 + 21
    assert block.size == lib.auvsim_fossen_block_size_of(0, 2, 1, 21)
    at = fossen_native.offset
    np.testing.assert_array_equal(block[at("formulation") : at("formulation") + 2], [1.0, 1.0])
    np.testing.assert_array_equal(block[at("hull") : at("hull") + 3], [1.0, 1.0, 1.0])
    zeroed = block[at("zeroed_added_mass_coriolis") :][:36].reshape(6, 6)
    assert {tuple(ij) for ij in np.argwhere(zeroed)} == set(
        remus.formulation.zeroed_added_mass_coriolis
    )
    np.testing.assert_array_equal(block[-21:], remus.hull.cross_flow.stations_m)
    positions, axes = fossen_native.actuator_geometry(block)
    np.testing.assert_array_equal(
        positions, [a.position_m for a in (*remus.fins, *remus.propellers)]
    )
    np.testing.assert_array_equal(axes, [a.axis for a in (*remus.fins, *remus.propellers)])
    limits = fossen_native.actuator_limits(block)
    np.testing.assert_array_equal(limits, load_fossen_vehicle(MODELS / "remus100").actuator_limits)
    heavy = fossen_native.pack(bluerov2_heavy())
    assert not heavy[at("fins") : at("rho")].any()  # no fins, propellers, stations
    assert not heavy[at("lift_drag") : fossen_native.BLOCK_FIXED].any()


@pytest.mark.parametrize("name", ["remus100", "standard", "water_advance", "mixed"])
def test_each_remus_term_agrees_over_random_states(remus_variants, name):
    """1000 states of the REMUS, 500 of each variant (the standard formulation's current in
    the body frame, the others' by the heading; a changing current): the water, each hull
    term, the fins, the propeller, all the actuators, C_A with its zeroed entries, the
    generalized force and nu_dot."""
    model = remus_variants[name]
    native = NativeFossen(model)
    K_T, F = model.thrusters, len(model.fins)
    n = REMUS_STATES if name == "remus100" else VARIANT_STATES
    states = remus_states(model, seed=len(name), n=n)
    R, nu, f = (np.array([s[k] for s in states]) for k in ("R", "nu", "f"))
    # The water per state (one current a call), the Python terms over all states at once.
    waters = [fossen.water_of(model, s["R"], s["nu"], s["c"], s["rate"]) for s in states]
    constant = [fossen.water_of(model, s["R"], s["nu"], s["c"]) for s in states]

    def stacked(ws: list[Water]) -> Water:
        return Water(
            velocity=np.array([w.velocity for w in ws]),
            acceleration=np.array([w.acceleration for w in ws]),
        )

    water, still = stacked(waters), stacked(constant)
    nu_r = nu - np.concatenate([water.velocity, np.zeros((n, 3))], axis=1)
    h = model.hull
    python = {
        "water velocity": water.velocity,
        "water acceleration": water.acceleration,
        "lift_drag": fh.lift_drag_force(h.lift_drag, nu_r),
        "cross_flow": fh.cross_flow_force(h.cross_flow, nu_r),
        "low_speed_damping": fh.low_speed_damping_force(h.low_speed_damping, nu_r),
        "hull": fh.hull_force(h, nu_r),
        "fins": fa.fin_force(model.fins, f[:, K_T : K_T + F], nu_r, model.rho),
        "propellers": fa.propeller_force(model.propellers, f[:, K_T + F :], nu, nu_r, model.rho),
        "actuators": fossen.actuator_force(model, f, nu, nu_r),
        "added_mass_coriolis": fossen._added_mass_coriolis(model, nu_r),
        "F": fossen.generalized_force(model, R, nu, f, water=water),
        "nu_dot": fossen.accelerations(model, R, nu, f, water=water),
        "nu_dot constant": fossen.accelerations(model, R, nu, f, water=still),
    }
    worst = dict.fromkeys(python, 0.0)
    for i, s in enumerate(states):
        w = native.water_of(R[i], nu[i], s["c"], s["rate"])
        c = {
            "water velocity": w.velocity,
            "water acceleration": w.acceleration,
            "lift_drag": native.lift_drag_force(nu_r[i]),
            "cross_flow": native.cross_flow_force(nu_r[i]),
            "low_speed_damping": native.low_speed_damping_force(nu_r[i]),
            "hull": native.hull_force(nu_r[i]),
            "fins": native.fin_force(f[i, K_T : K_T + F], nu_r[i]),
            "propellers": native.propeller_force(f[i, K_T + F :], nu[i], nu_r[i]),
            "actuators": native.actuator_force(f[i], nu[i], nu_r[i]),
            "added_mass_coriolis": native.added_mass_coriolis(nu_r[i]),
            "F": native.generalized_force(R[i], nu[i], f[i], water=waters[i]),
            "nu_dot": native.accelerations(R[i], nu[i], f[i], water=waters[i]),
            "nu_dot constant": native.accelerations(R[i], nu[i], f[i], v_c_ned=s["c"]),
        }
        for key, value in c.items():
            worst[key] = max(worst[key], relative_error(value, python[key][i]))
    print(f"measured C vs Python, {name}: " + ", ".join(f"{k} {v:.2g}" for k, v in worst.items()))
    assert max(v for k, v in worst.items() if not k.startswith("nu_dot")) <= TERM_RTOL
    assert max(worst["nu_dot"], worst["nu_dot constant"]) <= NU_DOT_RTOL


@pytest.mark.parametrize("switches", list(SWITCHES.values()), ids=list(SWITCHES))
def test_the_remus_accelerations_agree_with_each_term_off_in_turn(remus_variants, switches):
    """The switches gate the new terms as Python's do (the hull with the damping, the fins
    and propeller with the thrust), with a wrench."""
    model = remus_variants["remus100"]
    native = NativeFossen(model, switches)
    rng = np.random.default_rng(17)
    worst = 0.0
    for s in remus_states(model, seed=5, n=100):
        wrench = rng.normal(0.0, 5.0, 6)
        water = fossen.water_of(model, s["R"], s["nu"], s["c"], s["rate"])
        args = (s["R"], s["nu"], s["f"])
        cv = native.accelerations(*args, water=water, wrench=wrench)
        pv = fossen.accelerations(model, *args, water=water, terms=switches, wrench=wrench)
        worst = max(worst, relative_error(cv, pv))
        assert (
            relative_error(
                native.generalized_force(*args, water=water, wrench=wrench),
                fossen.generalized_force(model, *args, water=water, terms=switches, wrench=wrench),
            )
            <= TERM_RTOL
        )
    assert worst <= NU_DOT_RTOL


def test_the_c_law_matches_pvs_itself():
    """The 1008 rows of PVS's remus100.dynamics (tests/fixtures/pvs, as
    tests/dynamics/test_fossen_pvs.py holds the Python law to them): the C law's nu_dot, built
    once from the block, to the issue's 1e-9 relative (and as close as the Python law)."""
    model = remus100()
    native = NativeFossen(model)
    with np.load(PVS_FIXTURE) as fx:
        eta, nu, pos, theirs = fx["eta"], fx["nu"], fx["actuator_position"], fx["nu_dot"]
        speed, direction = fx["current_speed"], fx["current_direction"]
    f = pos / np.array([1.0, 1.0, RPM_PER_RPS])
    c = np.column_stack([speed * np.cos(direction), speed * np.sin(direction), 0.0 * speed])
    worst_pvs = worst_python = 0.0
    for i in range(len(nu)):
        R = rotation_ned(*eta[i, 3:])
        ours = native.accelerations(R, nu[i], f[i], v_c_ned=c[i])
        scale = np.abs(theirs[i]).max()
        if scale == 0.0:
            assert np.abs(ours).max() < 1e-12
            continue
        worst_pvs = max(worst_pvs, np.abs(ours - theirs[i]).max() / scale)
        python = fossen.accelerations(model, R, nu[i], f[i], v_c_ned=c[i])
        worst_python = max(worst_python, relative_error(ours, python))
    print(f"measured C vs PVS nu_dot {worst_pvs:.3g}, C vs Python {worst_python:.3g}")
    assert len(nu) >= 1000
    assert worst_pvs < 1e-9
    assert worst_python <= NU_DOT_RTOL


def test_the_servos_are_fossen_physics_ones(remus_variants):
    """auvsim_fossen_servo_positions_mixed, what the plugin evaluates at each stage, against
    sim/world/fossen_physics.py::servo_positions_mixed: thrusters lag their command, fins and
    propellers follow theirs clamped, from starts beyond the limits too, tau 0 included."""
    model = remus_variants["mixed"]
    native = NativeFossen(model)
    rng = np.random.default_rng(23)
    K = native.actuators
    limits = np.array(
        [(-np.inf, np.inf)] * model.thrusters
        + [f_.limits for f_ in model.fins]
        + [p.limits for p in model.propellers]
    )
    servo = np.arange(K) >= model.thrusters
    finite = np.where(np.isfinite(limits), limits, 100.0)
    for _ in range(500):
        start = rng.uniform(-2.0, 2.0, K) * finite[:, 1]
        command = rng.uniform(-2.0, 2.0, K) * finite[:, 1]
        tau = rng.choice([0.0, 0.1, 1.0], size=K)
        elapsed = float(rng.uniform(0.0, 0.5))
        c = native.servo_positions_mixed(start, command, tau, elapsed)
        p = servo_positions_mixed(start, command, limits, tau, elapsed, servo)
        np.testing.assert_array_equal(c, p)
        assert np.all(np.abs(c[servo]) <= limits[servo, 1])


def test_the_c_form_refuses_a_bad_remus_block():
    """A switch of the new part that is not 0 or 1, a count that is no whole number or does
    not match the size, more fins than the law holds."""
    block = fossen_native.pack(remus100())
    R, nu = np.eye(3), np.zeros(6)
    at = fossen_native.offset
    for field, index in (
        ("formulation", 0),
        ("hull", 2),
        ("zeroed_added_mass_coriolis", 7),
        ("low_speed_faded", 0),
    ):
        bad = block.copy()
        bad[at(field) + index] = 0.5
        with pytest.raises(ValueError, match="neither 0 nor 1"):
            fossen_native.block_accelerations(bad, R, nu)
    advance = block.copy()
    advance[fossen_native.BLOCK_FIXED + 2 * fossen_native.FIN_SIZE + 14] = 2.0
    with pytest.raises(ValueError, match="neither 0 nor 1"):
        fossen_native.block_accelerations(advance, R, nu)
    for field, value in (("fins", 1.5), ("fins", 3.0), ("stations", 20.0), ("propellers", -1)):
        bad = block.copy()
        bad[at(field)] = value
        with pytest.raises(ValueError, match="size does not match"):
            fossen_native.block_accelerations(bad, R, nu)
    many = replace(remus100(), fins=remus100().fins * 9)  # 18 fins, the law holds 16
    with pytest.raises(ValueError, match="more fins, propellers or cross-flow stations"):
        NativeFossen(many)
