"""The REMUS 100's depth-and-heading autopilot (controllers/depth_heading.py): held to PVS's
`remus100.depthHeadingAutopilot` call for call (tests/fixtures/pvs/
remus100_autopilot_calls.npz), its reference model to scipy's discrete and continuous
systems, its first commands to the equations by hand, and its gains file's errors."""

from __future__ import annotations

import dataclasses
import math
from pathlib import Path

import numpy as np
import pytest
from scipy import signal

from controllers.depth_heading import (
    STATE_NAMES,
    DepthHeadingGains,
    DepthHeadingState,
    depth_heading_step,
    load_depth_heading_gains,
)
from sim.errors import InputError
from tests.conftest import MODELS, ROOT

REMUS = MODELS / "remus100"
FIXTURE = ROOT / "tests" / "fixtures" / "pvs" / "remus100_autopilot_calls.npz"
RTOL = 1e-12  # the brief: PVS's outputs and states to 1e-12 relative
ATOL_AT_ZERO = 1e-12  # and absolute where PVS's value is 0
RPM_PER_RPS = 60.0  # PVS's propeller unit is rpm


@pytest.fixture(scope="module")
def gains() -> DepthHeadingGains:
    return load_depth_heading_gains(REMUS)


@pytest.fixture(scope="module")
def calls() -> dict[str, np.ndarray]:
    with np.load(FIXTURE) as f:
        return {k: f[k] for k in f.files}


def run_calls(
    gains: DepthHeadingGains,
    eta: np.ndarray,
    nu: np.ndarray,
    z_ref: np.ndarray,
    psi_ref: np.ndarray,
    dt: float,
) -> tuple[np.ndarray, np.ndarray]:
    """Our law over K calls for N vehicles: eta, nu (N, K, 6), setpoints (N, K). Returns the
    commands (N, K, 2) and the states after each call (N, K, 7)."""
    n, k = eta.shape[:2]
    state = DepthHeadingState.zeros(n)
    commands, states = np.empty((n, k, 2)), np.empty((n, k, 7))
    for i in range(k):
        e, v = eta[:, i], nu[:, i]
        commands[:, i] = np.column_stack(
            depth_heading_step(
                gains, state, dt, e[:, 2], e[:, 4], e[:, 5], v[:, 2], v[:, 4], v[:, 5],
                z_ref[:, i], psi_ref[:, i],
            )
        )  # fmt: skip
        states[:, i] = state.as_array()
    return commands, states


def assert_matches_pvs(ours: np.ndarray, pvs: np.ndarray) -> float:
    """To RTOL relative, or ATOL_AT_ZERO where PVS's value is 0; the largest relative
    difference over the non-zero values."""
    zero = pvs == 0.0
    assert np.all(np.abs(ours[zero]) <= ATOL_AT_ZERO)
    rel = np.abs(ours[~zero] - pvs[~zero]) / np.abs(pvs[~zero])
    assert rel.max() <= RTOL, f"largest relative difference {rel.max():.3e}"
    return float(rel.max())


# --- PVS, call for call ----------------------------------------------------------------------
def test_the_fixture_is_pvs_at_its_commit_and_main_py_case_9(calls):
    assert str(calls["pvs_commit"]) == "c717e073d7a839dcb5956cf20c595132f1fa249a"
    assert str(calls["constructor"]) == "('depthHeadingAutopilot', 30, 50, 1525, 0.5, 170)"
    assert float(calls["step_s"]) == 0.02
    assert calls["eta"].shape == (3000, 6) and calls["other_eta"].shape == (3, 500, 6)
    assert tuple(calls["state_names"]) == STATE_NAMES


def test_pvs_starts_where_our_state_starts(calls):
    np.testing.assert_array_equal(DepthHeadingState.zeros(1).as_array()[0], calls["initial_states"])


def test_the_sequence_matches_pvs_call_for_call(gains, calls):
    """3000 calls at h = 0.02 s, with setpoint changes at calls 600 and 1800: the rudder and
    stern-plane commands (PVS's -delta_s) and all seven states after every call."""
    commands, states = run_calls(
        gains,
        calls["eta"][None],
        calls["nu"][None],
        calls["z_ref"][None],
        calls["psi_ref"][None],
        float(calls["step_s"]),
    )
    assert_matches_pvs(commands[0], calls["u_control"][:, :2])
    for j in range(len(STATE_NAMES)):
        assert_matches_pvs(states[0, :, j], calls["states"][:, j])


def test_a_batch_of_vehicles_matches_pvs_one_at_a_time(gains, calls):
    """Four vehicles in one batch: the sequence's first 500 calls and the three runs at other
    setpoints, each its own walk; PVS ran them one vehicle object each."""
    k = calls["other_eta"].shape[1]
    eta = np.concatenate([calls["eta"][None, :k], calls["other_eta"]])
    nu = np.concatenate([calls["nu"][None, :k], calls["other_nu"]])
    z_ref = np.vstack([calls["z_ref"][None, :k], np.repeat(calls["other_z_ref"][:, None], k, 1)])
    psi_ref = np.vstack(
        [calls["psi_ref"][None, :k], np.repeat(calls["other_psi_ref"][:, None], k, 1)]
    )
    commands, states = run_calls(gains, eta, nu, z_ref, psi_ref, float(calls["step_s"]))
    pvs_commands = np.concatenate([calls["u_control"][None, :k], calls["other_u_control"]])
    pvs_states = np.concatenate([calls["states"][None, :k], calls["other_states"]])
    assert_matches_pvs(commands, pvs_commands[..., :2])
    assert_matches_pvs(states, pvs_states)


def test_the_propeller_command_is_pvs_s_rpm_as_rev_per_s(gains, calls):
    assert gains.propeller_rps == 1525 / 60
    assert np.all(calls["u_control"][:, 2] == gains.propeller_rps * RPM_PER_RPS)
    assert np.all(calls["other_u_control"][..., 2] == gains.propeller_rps * RPM_PER_RPS)


def test_the_sequence_reaches_every_branch_of_the_law(gains, calls):
    """The calls compared above reach the reference model's rate limit on both sides, both
    sides of the boundary layer, and errors that ssa wraps (heading and pitch), so that the
    match covers each."""
    before = np.vstack([calls["initial_states"], calls["states"][:-1]])
    eta, nu = calls["eta"], calls["nu"]
    r_d_after = calls["states"][:, 1]
    assert np.sum(r_d_after == gains.r_max) > 100
    assert np.sum(r_d_after == -gains.r_max) > 100
    e_psi = eta[:, 5] - before[:, 0]
    wrapped = np.mod(e_psi + math.pi, 2 * math.pi) - math.pi
    sigma = nu[:, 5] - before[:, 1] + 2 * gains.lam * wrapped + gains.lam**2 * before[:, 4]
    inside = np.abs(sigma) <= gains.phi_b
    assert 100 < np.sum(inside) < len(sigma) - 100
    assert np.sum(np.abs(e_psi) > math.pi) > 100
    theta_d = gains.Kp_z * ((eta[:, 2] - calls["states"][:, 3]) + before[:, 5] / gains.T_z)
    assert np.sum(np.abs(eta[:, 4] - theta_d) > math.pi) > 100
    # the heading measured across +-pi: jumps of 2 pi between calls
    assert np.sum(np.abs(np.diff(eta[:, 5])) > math.pi) >= 4


# --- the equations by hand -------------------------------------------------------------------
def one_call(gains: DepthHeadingGains, **measured: float) -> tuple[float, float]:
    values = {"z": 0.0, "theta": 0.0, "psi": 0.0, "w": 0.0, "q": 0.0, "r": 0.0}
    values |= measured
    z_ref, psi_ref = values.pop("z_ref", 0.0), values.pop("psi_ref", 0.0)
    state = DepthHeadingState.zeros(1)
    args = {k: np.array([v]) for k, v in values.items()}
    dr, ds = depth_heading_step(
        gains, state, 0.02, z_ref=np.array([z_ref]), psi_ref=np.array([psi_ref]), **args
    )
    return float(dr[0]), float(ds[0])


@pytest.mark.parametrize(
    ("psi", "expected"),
    [
        # sigma = 2 lam psi = 0.02, inside the layer: (T (-lam^2 psi) - 2 lam psi
        # - K_d sigma - K_sigma sigma / phi_b) / K = (-0.001 - 0.02 - 0.01 - 0.01) / 0.25
        (0.1, -0.164),
        # sigma = 0.2, outside: sat = 1; (-0.01 - 0.2 - 0.1 - 0.05) / 0.25
        (1.0, -1.44),
        # psi measured 2 pi further round: the same command
        (1.0 + 2 * math.pi, -1.44),
    ],
)
def test_the_first_rudder_command_by_hand(gains, psi, expected):
    """From rest, the command uses the reference and integral before their update (all 0)."""
    assert one_call(gains, psi=psi)[0] == pytest.approx(expected, rel=1e-12)


def test_the_first_stern_plane_command_by_hand(gains):
    """From rest at z = 2 m, z_ref = 30 m: z_d is filtered first (1), then theta_d =
    Kp_z (z - z_d) (2), delta_s = Kp_theta theta_d - K_w w (3), commanded as -delta_s."""
    z_d = (1.0 - math.exp(-0.02 * gains.wn_d_z)) * 30.0
    theta_d = gains.Kp_z * (2.0 - z_d)
    expected = -(gains.Kp_theta * theta_d - gains.K_w * 0.1)
    assert one_call(gains, z=2.0, z_ref=30.0, w=0.1)[1] == pytest.approx(expected, rel=1e-12)
    assert expected == pytest.approx(-0.5 * (2.0 - z_d) + 0.5, rel=1e-12)


def test_the_depth_filter_is_the_exact_exponential(gains):
    """(1) holds z_ref over each sample: after k calls z_d = z_ref (1 - exp(-wn_z k h))."""
    state, h, k = DepthHeadingState.zeros(2), 0.05, 2000
    z_ref = np.array([30.0, 80.0])
    zero = np.zeros(2)
    for _ in range(k):
        depth_heading_step(gains, state, h, zero, zero, zero, zero, zero, zero, z_ref, zero)
    expected = z_ref * (1.0 - math.exp(-gains.wn_d_z * k * h))
    np.testing.assert_allclose(state.z_d, expected, rtol=1e-12)
    assert state.z_d[0] == pytest.approx(30.0 * (1.0 - math.exp(-2.0)), rel=1e-12)


def test_a_measured_angle_2_pi_further_round_changes_nothing(gains):
    """ssa: heading and pitch measured 2 pi apart give the same commands and states."""
    rng = np.random.default_rng(5)
    n = 64
    z, theta, psi, w, q, r = (rng.uniform(-1, 1, n) for _ in range(6))
    z = 50.0 * (z + 1.0)
    a, b = DepthHeadingState.zeros(n), DepthHeadingState.zeros(n)
    z_ref, psi_ref = np.full(n, 20.0), np.full(n, 1.0)
    for _ in range(50):
        ours = depth_heading_step(gains, a, 0.02, z, theta, psi, w, q, r, z_ref, psi_ref)
        turned = depth_heading_step(
            gains, b, 0.02, z, theta + 2 * math.pi, psi - 2 * math.pi, w, q, r, z_ref, psi_ref
        )
        np.testing.assert_allclose(turned, ours, rtol=0, atol=1e-12)
    np.testing.assert_allclose(b.as_array(), a.as_array(), rtol=0, atol=1e-12)


# --- the reference model ---------------------------------------------------------------------
def reference_run(gains: DepthHeadingGains, psi_ref: float, h: float, k: int) -> np.ndarray:
    """(k, 3): psi_d, r_d, a_d after each of k calls from rest, heading held at psi_d."""
    state = DepthHeadingState.zeros(1)
    zero = np.zeros(1)
    out = np.empty((k, 3))
    for i in range(k):
        depth_heading_step(
            gains, state, h, zero, zero, state.psi_d.copy(), zero, zero, zero, zero,
            np.array([psi_ref]),
        )  # fmt: skip
        out[i] = state.psi_d[0], state.r_d[0], state.a_d[0]
    return out


def companion(gains: DepthHeadingGains) -> tuple[np.ndarray, np.ndarray]:
    """(10) as x' = A x + B psi_ref, x = (psi_d, r_d, a_d)."""
    wn, c = gains.wn_d, 2 * gains.zeta_d + 1
    A = np.array([[0, 1, 0], [0, 0, 1], [-(wn**3), -c * wn**2, -c * wn]])
    return A, np.array([[0.0], [0.0], [wn**3]])


def test_the_reference_model_is_forward_euler_of_the_third_order_system(gains):
    """Unsaturated (a 0.5 rad step: peak rate 0.27 wn 0.5 = 0.014 rad/s, r_max 0.087), the
    reference model is x[k+1] = (I + h A) x[k] + h B psi_ref: scipy.signal.dlsim of that
    discrete system gives the same states."""
    h, k, step = 0.02, 3000, 0.5
    A, B = companion(gains)
    system = signal.StateSpace(np.eye(3) + h * A, h * B, np.eye(3), np.zeros((3, 1)), dt=h)
    _, y, _ = signal.dlsim(system, np.full(k + 1, step))
    ours = reference_run(gains, step, h, k)
    scale = np.abs(y).max(axis=0)  # per state: psi_d, r_d, a_d
    assert np.all(np.abs(ours - y[1:]).max(axis=0) <= 1e-12 * scale)
    assert np.abs(ours[:, 1]).max() < gains.r_max / 5


def test_the_reference_model_converges_to_the_continuous_step_at_first_order(gains):
    """As h -> 0 the recursion tends to the step response of wn^3 / (s + wn)^3 (zeta = 1):
    the largest error over 60 s halves with h (forward Euler is first order)."""
    step, duration = 0.5, 60.0
    A, B = companion(gains)
    errors = []
    for h in (0.04, 0.02, 0.01):
        k = round(duration / h)
        t = h * np.arange(1, k + 1)
        _, y_cont = signal.step(signal.StateSpace(A, B, np.eye(3)[:1], 0.0), T=t)
        errors.append(np.abs(reference_run(gains, step, h, k)[:, 0] - step * y_cont).max())
    assert errors[0] / errors[1] == pytest.approx(2.0, rel=0.02)
    assert errors[1] / errors[2] == pytest.approx(2.0, rel=0.02)
    assert errors[1] < 1e-3 * step


def test_the_reference_rate_saturates_at_r_max(gains):
    """A 4 rad step: unsaturated the rate would peak at 2 e^-2 wn 4 = 0.108 rad/s (the
    triple pole's t^2 e^-t / 2 at t = 2/wn); with r_max = 5 deg/s it stops at r_max, and
    psi_d then ramps at exactly r_max per second."""
    h, k, step = 0.02, 4000, 4.0
    free = reference_run(dataclasses.replace(gains, r_max=1e9), step, h, k)
    assert free[:, 1].max() == pytest.approx(2 * math.exp(-2) * gains.wn_d * step, rel=0.01)
    held = reference_run(gains, step, h, k)
    assert held[:, 1].max() == gains.r_max
    at_limit = held[:, 1] == gains.r_max
    assert at_limit.sum() > 500
    ramp = np.diff(held[:, 0])[at_limit[:-1]]
    np.testing.assert_allclose(ramp, h * gains.r_max, rtol=1e-9)
    # and the other way
    assert reference_run(gains, -step, h, k)[:, 1].min() == -gains.r_max


def test_a_non_positive_sample_time_is_refused(gains):
    zero = np.zeros(1)
    with pytest.raises(ValueError, match="dt"):
        depth_heading_step(gains, DepthHeadingState.zeros(1), 0.0, *([zero] * 8))


# --- the gains file --------------------------------------------------------------------------
def test_the_shipped_gains_are_pvs_s_with_their_sources(gains):
    expected = {
        "wn_d": 0.1, "zeta_d": 1.0, "r_max": 5.0 * math.pi / 180, "lam": 0.1, "phi_b": 0.1,
        "K_d": 0.5, "K_sigma": 0.05, "K_nomoto": 5.0 / 20.0, "T_nomoto": 1.0, "wn_d_z": 0.02,
        "Kp_z": 0.1, "T_z": 100.0, "Kp_theta": 5.0, "Kd_theta": 2.0, "Ki_theta": 0.3,
        "K_w": 5.0, "propeller_rps": 1525 / 60,
    }  # fmt: skip
    assert {k: getattr(gains, k) for k in expected} == expected
    assert (gains.actuators.rudder, gains.actuators.stern_planes, gains.actuators.propeller) == (
        "rudder",
        "stern_planes",
        "propeller",
    )
    lines = {"wn_d": 218, "zeta_d": 219, "r_max": 220, "lam": 226, "K_sigma": 229, "K_w": 240}
    for key, line in lines.items():
        source = gains.provenance[f"depth_heading.{key}"]
        assert f"remus100.py line {line} " in source and "@c717e073" in source
    assert len(gains.provenance) == len(expected)


def test_the_folder_and_the_file_load_alike():
    assert load_depth_heading_gains(REMUS) == load_depth_heading_gains(REMUS / "controllers.toml")


def write_with(tmp_path: Path, old: str, new: str) -> Path:
    text = (REMUS / "controllers.toml").read_text(encoding="utf-8")
    assert old in text
    path = tmp_path / "controllers.toml"
    path.write_text(text.replace(old, new, 1), encoding="utf-8")
    return path


GOOD_T_Z = 'T_z = { value = 100.0, unit = "s"'


@pytest.mark.parametrize(
    ("old", "new", "key", "message"),
    [
        (GOOD_T_Z, 'T_z = { value = 0.0, unit = "s"', "depth_heading.T_z", "greater than 0"),
        (GOOD_T_Z, 'T_z = { value = nan, unit = "s"', "depth_heading.T_z", "finite number"),
        (GOOD_T_Z, 'T_z = { value = "100", unit = "s"', "depth_heading.T_z", "valid number"),
        (GOOD_T_Z, 'T_zz = { value = 100.0, unit = "s"', "depth_heading.T_zz", "unknown key"),
        ("wn_d = { value = 0.1,", "wn_d = { value = -0.1,", "depth_heading.wn_d", "than 0"),
        ("wn_d_z = { value = 0.02,", "wn_d_z = { value = 0,", "depth_heading.wn_d_z", "than 0"),
        ("T_nomoto = { value = 1.0,", "T_nomoto = { value = 0.0,", "depth_heading.T_nomoto",
         "than 0"),
        ("K_w = { value = 5.0,", "K_w = { value = -5.0,", "depth_heading.K_w", "equal to 0"),
        ("K_w = { value = 5.0,", "K_w = { value = true,", "depth_heading.K_w", "valid number"),
        ("lam = { value = 0.1,", "lam = { value = inf,", "depth_heading.lam", "finite number"),
        ('propeller = "propeller"', 'propeller = ""', "depth_heading.actuators.propeller",
         "non-empty"),
        ('rudder = "rudder"', 'fin = "rudder"', "depth_heading.actuators.fin", "unknown key"),
        ('stern_planes = "stern_planes"', "", "depth_heading.actuators.stern_planes",
         "missing key"),
        ("[depth_heading.actuators]", "[other]", "depth_heading.actuators", "missing key"),
    ],
)  # fmt: skip
def test_bad_gains_are_input_errors_naming_the_key(tmp_path, old, new, key, message):
    path = write_with(tmp_path, old, new)
    with pytest.raises(InputError) as caught:
        load_depth_heading_gains(path)
    assert caught.value.key == key
    assert message in caught.value.detail
    assert str(caught.value).startswith(f"{caught.value.file}: {key}: ")
    assert Path(caught.value.file).name == "controllers.toml" and "\n" not in str(caught.value)


def test_a_missing_gain_and_a_missing_source_are_named(tmp_path):
    line = next(
        x for x in (REMUS / "controllers.toml").read_text().splitlines() if x.startswith("Kd_")
    )
    with pytest.raises(InputError) as caught:
        load_depth_heading_gains(write_with(tmp_path, line, ""))
    assert (caught.value.key, caught.value.detail) == ("depth_heading.Kd_theta", "missing key")
    cut = line[: line.index(", source")] + " }"
    with pytest.raises(InputError) as caught:
        load_depth_heading_gains(write_with(tmp_path, line, cut))
    assert caught.value.key == "depth_heading.Kd_theta.source"


@pytest.mark.parametrize(
    ("text", "message"), [("[lq]\nx = 1\n", "missing key"), ("depth_heading = 3\n", "a table")]
)
def test_a_file_without_the_table_is_named(tmp_path, text, message):
    path = tmp_path / "controllers.toml"
    path.write_text(text, encoding="utf-8")
    with pytest.raises(InputError) as caught:
        load_depth_heading_gains(path)
    assert caught.value.key == "depth_heading" and message in caught.value.detail


def test_a_missing_file_is_named(tmp_path):
    with pytest.raises(InputError) as caught:
        load_depth_heading_gains(tmp_path)
    assert "controllers.toml" in str(caught.value) and "not found" in str(caught.value)
