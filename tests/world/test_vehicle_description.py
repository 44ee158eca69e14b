"""`auvsim vehicle describe` (sim/world/vehicle_description.py): the thrust configuration and
its rank, the largest force per degree of freedom against the thrust limits in closed form,
a JSON from which an independent reader re-derives the `fossen` dynamics, the sanity checks in
the text and the JSON (not in a run's files), and bad input refused naming the key, nothing
written."""

from __future__ import annotations

import json

import numpy as np
import pytest

from sim.api import describe_vehicle, write_vehicle_description
from sim.dynamics.fossen import accelerations
from sim.dynamics.fossen_data import load_fossen_vehicle
from sim.dynamics.kinematics import rotation_ned
from sim.errors import InputError
from sim.world.vehicle_description import fossen_description
from tests.conftest import ROOT

HEAVY = ROOT / "models" / "bluerov2_heavy"


def test_the_heavy_reaches_every_degree_of_freedom_with_its_limits():
    """Rank 6; surge: T1, T2 (axis x +cos 45) at their forward limit, T3, T4 (-cos 45) at
    their reverse one; heave up: the four vertical thrusters at their forward limit."""
    d = describe_vehicle("bluerov2_heavy")
    assert d.family == "fossen" and len(d.thrusters) == 8
    assert d.rank == 6
    lo = min(t.min_N for t in d.thrusters)
    hi = max(t.max_N for t in d.thrusters)
    low, high = d.extremes()
    c = np.cos(np.radians(45.0))
    assert high[0] == pytest.approx(c * (2 * hi - 2 * lo), rel=1e-9)
    assert low[2] == pytest.approx(-4 * hi, rel=1e-9)  # up is -Z: the pushes up
    assert high[2] == pytest.approx(-4 * lo, rel=1e-9)
    assert np.all(np.linalg.eigvalsh(d.M) > 0.0)


def test_dusauvs_four_stern_thrusters_reach_surge_pitch_and_yaw_only():
    """The paper's layout: four thrusters along x at (-1.2, +-0.2, +-0.2) m give X, M and N
    (rank 3); X's most is four bollard pulls at n_max."""
    d = describe_vehicle("dusauv")
    assert d.family == "jun2005" and d.rank == 3
    low, high = d.extremes()
    assert np.all(np.abs(low[[1, 2, 3]]) == 0.0) and np.all(np.abs(high[[1, 2, 3]]) == 0.0)
    assert high[0] == pytest.approx(sum(t.max_N for t in d.thrusters), rel=1e-12)
    lever = 0.2
    assert high[5] == pytest.approx(lever * sum(t.max_N - t.min_N for t in d.thrusters) / 2)


def _coriolis(M: np.ndarray, nu: np.ndarray) -> np.ndarray:
    """C(nu) of a symmetric M in Fossen's form (2021, eq. 3.46), written here from the
    textbook, not from sim/dynamics/fossen.py."""

    def S(a):
        return np.array([[0, -a[2], a[1]], [a[2], 0, -a[0]], [-a[1], a[0], 0]])

    a1 = M[:3, :3] @ nu[:3] + M[:3, 3:] @ nu[3:]
    a2 = M[3:, :3] @ nu[:3] + M[3:, 3:] @ nu[3:]
    return np.block([[np.zeros((3, 3)), -S(a1)], [-S(a1), -S(a2)]])


def test_a_reader_re_derives_the_dynamics_from_the_json_alone(tmp_path):
    """nu_dot from the JSON's matrices, Fossen's equation written out here (C_RB and C_A,
    the damping, the restoring of W at r_G and B at r_B, T f), equals the simulator's, at a
    state with every term active."""
    out = write_vehicle_description("bluerov2_heavy", tmp_path / "heavy.json")
    data = json.loads(out.read_text(encoding="utf-8"))
    M_RB, M_A = np.array(data["M_RB"]), np.array(data["M_A"])
    D_l, D_q = np.array(data["D_linear"]), np.array(data["D_quadratic"])
    W, B = data["weight_N"], data["buoyancy_N"]
    r_G, r_B = np.array(data["r_G_m"]), np.array(data["r_B_m"])
    pos = np.array([t["position_m"] for t in data["thrusters"]])
    axes = np.array([t["axis"] for t in data["thrusters"]])
    T = np.vstack([axes.T, np.cross(pos, axes).T])
    np.testing.assert_allclose(T, np.array(data["thrust_configuration"]), atol=1e-12)
    nu = np.array([0.3, -0.2, 0.1, 0.4, -0.3, 0.5])
    R = rotation_ned(0.2, -0.3, 1.1)
    f = np.linspace(-20.0, 30.0, len(pos))
    f_W = R.T @ np.array([0.0, 0.0, W])  # the weight, down in NED, in the body frame
    f_B = R.T @ np.array([0.0, 0.0, -B])
    g = -np.concatenate([f_W + f_B, np.cross(r_G, f_W) + np.cross(r_B, f_B)])
    rhs = T @ f - _coriolis(M_RB, nu) @ nu - _coriolis(M_A, nu) @ nu
    rhs -= D_l @ nu + D_q @ (np.abs(nu) * nu) + g
    expected = np.linalg.solve(M_RB + M_A, rhs)
    model = load_fossen_vehicle(HEAVY).model
    np.testing.assert_allclose(accelerations(model, R, nu, f), expected, rtol=1e-12, atol=1e-12)
    assert data["rank"] == 6 and data["family"] == "fossen"


def test_a_previous_description_is_replaced_anything_else_is_not(tmp_path):
    out = tmp_path / "v.json"
    write_vehicle_description("dusauv", out)
    first = out.read_text(encoding="utf-8")
    assert json.loads(first)["D_linear"] is None  # the paper's damping is not Fossen's form
    write_vehicle_description("bluerov2_heavy", out)
    assert json.loads(out.read_text(encoding="utf-8"))["family"] == "fossen"
    mine = tmp_path / "mine.json"
    mine.write_text('{"mine": 1}\n', encoding="utf-8")
    with pytest.raises(InputError, match="--json"):
        write_vehicle_description("dusauv", mine)
    assert mine.read_text(encoding="utf-8") == '{"mine": 1}\n'


def test_describe_carries_the_sanity_checks_a_runs_files_do_not(tmp_path):
    """describe's JSON: `volumes` (the REMUS's spheroid 0.0302431 m^3 = m / rho) and
    `warnings` (DUSAUV's one lever-arm note, the REMUS's none); the text states the
    tolerance. The description a run's files hold (`fossen_description`) is as before."""
    remus = write_vehicle_description("remus100", tmp_path / "remus.json")
    data = json.loads(remus.read_text(encoding="utf-8"))
    assert data["warnings"] == [] and data["volumes"]["hull_geoms"] == ["spheroid"]
    assert data["volumes"]["hull_m3"] == pytest.approx(data["volumes"]["m_over_rho_m3"], rel=1e-12)
    assert data["volumes"]["rtol"] == 0.01
    dusauv = describe_vehicle("dusauv")
    (note,) = dusauv.as_json()["warnings"]
    assert note["kind"] == "lever_arms" and note["severity"] == "note"
    assert note["key"] == "sites thruster_1, thruster_2, thruster_3, thruster_4"
    assert "tolerance 1 % of m / rho" in dusauv.text() and "not lever arms" in dusauv.text()
    run_files = fossen_description(load_fossen_vehicle(HEAVY)).as_json()
    assert "warnings" not in run_files and "volumes" not in run_files
