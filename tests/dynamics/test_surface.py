"""Surface effects (sim/dynamics/surface.py): the emergence law, the hull cut by the surface,
floating and sinking, and the parameter file."""

from __future__ import annotations

import copy
import math

import numpy as np
import pytest

from sim.dynamics.hydro import generalized_force
from sim.dynamics.surface import (
    Capsule,
    HullQuadrature,
    disc_submerged_fraction,
    emergence_factor,
    hull_immersion,
    load_surface_params,
    ventilation_factor,
    waterline_depth_level,
)
from sim.errors import InputError
from sim.run.runner import run_scenario
from sim.run.scenario import parse_scenario
from sim.run.setup import prepare
from sim.tomlfile import read_toml
from sim.world import frames
from sim.world.tank import make_tank
from tests.conftest import SCENARIOS

PARAMS = load_surface_params().params


HULL = Capsule(np.zeros(3), np.array([1.0, 0.0, 0.0]), 0.95, 0.3)  # dusauv.xml's hull


SURFACE_Z = make_tank({}, source="default").surface_z_m  # models/kordi_basin.toml


PROPELLER_R, THRUSTER_Z = 0.08, 0.2  # thruster site radius and height above the axis


# --- the emergence law ------------------------------------------------------------------------
def test_disc_law_zero_one_radius_up_full_one_radius_down():
    assert disc_submerged_fraction(-1.0) == 0.0
    assert disc_submerged_fraction(-3.0) == 0.0
    assert disc_submerged_fraction(0.0) == pytest.approx(0.5, abs=1e-15)
    assert disc_submerged_fraction(1.0) == pytest.approx(1.0, abs=1e-15)
    assert disc_submerged_fraction(5.0) == 1.0
    # Centre R/2 under: the segment above the waterline has half-angle 60 deg.
    assert disc_submerged_fraction(0.5) == pytest.approx(2 / 3 + math.sqrt(3) / (4 * math.pi))


def test_disc_law_is_continuous_monotone_and_c1():
    x = np.linspace(-1.5, 1.5, 30001)
    f = np.array([disc_submerged_fraction(v) for v in x])
    assert np.all(np.diff(f) >= 0.0)
    assert np.abs(np.diff(f)).max() < 1e-3  # no jump on a 1e-4 grid
    slope = np.gradient(f, x)
    inside = np.abs(x) < 1.0
    np.testing.assert_allclose(
        slope[inside][5:-5], (2 / np.pi) * np.sqrt(1 - x[inside][5:-5] ** 2), atol=2e-3
    )
    # The slope vanishes at +-R, so it is continuous where the law meets 0 and 1.
    for edge in (-1.0, 1.0):
        k = int(np.argmin(np.abs(x - edge)))
        assert abs(slope[k]) < 0.02


def one_sided_slopes(f, x0: float, eps: float = 1e-7) -> tuple[float, float]:
    return (f(x0) - f(x0 - eps)) / eps, (f(x0 + eps) - f(x0)) / eps


def test_ventilation_factor_is_a_c1_monotone_step():
    v = PARAMS.ventilation
    assert ventilation_factor(v.onset_h_over_R, v) == 1.0
    assert ventilation_factor(v.onset_h_over_R + 1.0, v) == 1.0
    assert ventilation_factor(v.full_h_over_R, v) == pytest.approx(v.ventilated_thrust_ratio)
    x = np.linspace(-1.0, 2.0, 3001)
    f = np.array([emergence_factor(h, v) for h in x])
    assert np.all(np.diff(f) >= 0.0)
    assert f[0] == 0.0 and f[-1] == 1.0
    # C1 at every joint of the pieces: the slopes from both sides agree.
    law = lambda h: emergence_factor(h, v)  # noqa: E731
    for x0 in (-1.0, v.full_h_over_R, v.onset_h_over_R):
        left, right = one_sided_slopes(law, x0)
        assert left == pytest.approx(right, abs=2e-3), x0


def thruster_physics(depth_of_axis: float):
    """The tank test's physics with only propeller emergence on, level at `depth_of_axis`."""
    data = copy.deepcopy(read_toml(SCENARIOS / "tank_test.toml"))
    data["surface"] = {"emergence": True}
    data["vehicle"] = {}
    prep = prepare(parse_scenario(data, SCENARIOS / "tank_test.toml"))
    eta = np.array([0.0, 0.0, depth_of_axis, 0.0, 0.0, 1.0])
    nu = np.array([0.8, 0.0, 0.0, 0.0, 0.0, 0.0])
    prep.physics.set_state(eta, nu, n=np.array([5.2, 4.0, 3.0, 2.0]))
    return prep


def test_propeller_one_radius_above_the_surface_gives_no_thrust():
    # Upper propellers (1, 2) with their centres one radius above the surface.
    z = SURFACE_Z - PROPELLER_R + THRUSTER_Z
    prep = thruster_physics(z)
    sm, ph = prep.surface, prep.physics
    pos, R = frames.FLIP * ph.data.xpos[ph.body_id], ph.rotation_ned()
    scale, _, _ = sm(pos, R, tuple(ph.nu()))
    np.testing.assert_allclose(scale, [0.0, 0.0, 1.0, 1.0], atol=1e-12)  # lower: 4 R deep
    # MuJoCo's acceleration is the force law's with thrusters 1 and 2 removed.
    n = ph.propeller_speed()
    F = generalized_force(ph.law, ph.nu(), R, n, thrust_scale=np.array([0.0, 0.0, 1.0, 1.0]))
    np.testing.assert_allclose(ph.body_acceleration(), ph.law.M_inv @ F, rtol=1e-9, atol=1e-12)
    full = generalized_force(ph.law, ph.nu(), R, n)
    assert abs(full[0] - F[0]) > 100.0  # thrusters 1 and 2 had ~hundreds of newtons


def test_deep_propellers_have_full_thrust_and_the_hook_is_idle():
    prep = thruster_physics(1.0)
    sm, ph = prep.surface, prep.physics
    pos, R = frames.FLIP * ph.data.xpos[ph.body_id], ph.rotation_ned()
    assert sm(pos, R, tuple(ph.nu())) == (None, None, None)
    F = generalized_force(ph.law, ph.nu(), R, ph.propeller_speed())
    np.testing.assert_allclose(ph.body_acceleration(), ph.law.M_inv @ F, rtol=1e-9, atol=1e-12)


# --- the hull cut by the surface ----------------------------------------------------------------
def reference_volume(theta: float, centre_depth: float, n: int = 40000) -> float:
    """Brute force: the exact section areas on a fine midpoint grid along the axis."""
    L, r = HULL.half_length, HULL.radius
    s = np.linspace(-L - r, L + r, n + 1)
    s = 0.5 * (s[1:] + s[:-1])
    rho = np.where(np.abs(s) <= L, r, np.sqrt(np.maximum(r * r - (np.abs(s) - L) ** 2, 0.0)))
    h = centre_depth - math.sin(theta) * s
    t = np.clip(h / (math.cos(theta) * np.maximum(rho, 1e-300)), -1, 1)
    area = rho**2 * (np.arccos(-t) + t * np.sqrt(1 - t * t))
    return float(area.sum() * (s[1] - s[0]))


def quadrature() -> HullQuadrature:
    h = PARAMS.hull
    return HullQuadrature.build(HULL, cylinder_nodes=h.cylinder_nodes, cap_nodes=h.cap_nodes)


def test_full_hull_volume_is_exact():
    assert quadrature().volume == pytest.approx(HULL.volume, rel=1e-14)
    assert HULL.volume == pytest.approx(0.6503, abs=1e-4)


@pytest.mark.parametrize(
    ("pitch_deg", "tol"), [(0.0, 1e-4), (5.0, 1e-4), (14.0, 1e-4), (30.0, 2e-4)]
)
def test_submerged_volume_matches_the_exact_sections(pitch_deg, tol):
    q, theta = quadrature(), math.radians(pitch_deg)
    down = np.array([-math.sin(theta), 0.0, math.cos(theta)])
    for centre_depth in np.linspace(-0.6, 0.6, 25):
        got = hull_immersion(q, down, centre_depth).volume
        assert got == pytest.approx(reference_volume(theta, centre_depth), abs=tol * HULL.volume)


def test_level_waterline_of_the_quadrature_is_the_closed_form():
    q, down = quadrature(), np.array([0.0, 0.0, 1.0])
    for fraction in (0.1, 0.5, 1 / 1.02, 0.999):
        h = waterline_depth_level(HULL, fraction)
        assert hull_immersion(q, down, h).volume / q.volume == pytest.approx(fraction, abs=2e-5)


def test_buoyancy_is_c1_its_slope_is_the_waterplane_area():
    """dV/dh = A_wp: for a level capsule 2L * 2 sqrt(r^2 - h^2) + pi (r^2 - h^2)."""
    q, down, r, L = quadrature(), np.array([0.0, 0.0, 1.0]), HULL.radius, HULL.half_length
    dh = 1e-6
    for h in (-0.25, -0.1, 0.0, 0.1, 0.2, 0.29):
        slope = (
            hull_immersion(q, down, h + dh).volume - hull_immersion(q, down, h - dh).volume
        ) / (2 * dh)
        area = 2 * L * 2 * math.sqrt(r * r - h * h) + math.pi * (r * r - h * h)
        assert slope == pytest.approx(area, rel=0.02)


def test_centroid_of_a_half_submerged_level_hull():
    """Half under (h = 0): the centroid of a half capsule, 4r/(3 pi) below the axis for the
    cylinder and 3r/8 for the sphere, volume-weighted."""
    imm = hull_immersion(quadrature(), np.array([0.0, 0.0, 1.0]), 0.0)
    r, L = HULL.radius, HULL.half_length
    v_cyl, v_sph = math.pi * r * r * 2 * L / 2, 2 / 3 * math.pi * r**3
    expected = (v_cyl * 4 * r / (3 * math.pi) + v_sph * 3 * r / 8) / (v_cyl + v_sph)
    assert imm.volume == pytest.approx(HULL.volume / 2, rel=1e-12)
    np.testing.assert_allclose(imm.centroid, [0.0, 0.0, expected], atol=1e-5)


# --- floating and sinking -------------------------------------------------------------------------
def float_scenario(*, damping: bool, B_over_W: float = 1.02, z0: float = -0.25, T: float = 40.0):
    """At rest, level, no thrust, from `z0` (the hull's top 5 cm under the surface)."""
    data = {
        "schema": "auvsim.scenario/1",
        "name": "float",
        "vehicle": {"overrides": {"rigid_body": {"B_over_W": B_over_W}}},
        "initial": {"z_m": z0},
        "open_loop": {"steps": [{"t_s": 0.0, "n_rps": [0.0, 0.0, 0.0, 0.0]}]},
        "surface": {"buoyancy": True, "damping": damping},
        "run": {"duration_s": T},
    }
    return parse_scenario(data, SCENARIOS / "float.toml")


def test_a_positively_buoyant_hull_floats_at_the_geometric_waterline():
    """B = 1.02 W: it rises, and free-surface damping brings it to rest with V_sub/V = W/B,
    its axis within 1 cm (measured: 6 um) of the closed-form waterline of the capsule."""
    result = run_scenario(float_scenario(damping=True))
    z, w, theta = result.column("z"), result.column("w"), result.column("theta")
    assert z.min() < -0.33 - 0.005  # it rose past its waterline first
    assert np.abs(w[-50:]).max() < 1e-4 and np.abs(theta[-50:]).max() < 1e-4  # at rest
    assert result.column("B_frac")[-1] == pytest.approx(1 / 1.02, abs=1e-5)  # V_sub/V = W/B
    waterline = SURFACE_Z + waterline_depth_level(HULL, 1 / 1.02)
    assert z[-1] == pytest.approx(waterline, abs=0.01)
    assert z[-1] == pytest.approx(waterline, abs=5e-5)


def test_without_free_surface_damping_it_keeps_bobbing():
    """Honesty check: the paper's deep-water damping alone (Z_w|w| w|w|, M_q|q| q|q|) barely
    damps a floating hull. After 40 s it still bobs over 5 cm (its top in and out of the
    water, so its mean depth is not the static waterline), while over whole periods its
    mean buoyancy is its weight, as it must be for a bounded motion."""
    result = run_scenario(float_scenario(damping=False))
    t, z = result.column("t"), result.column("z")
    late = t >= 20.0
    assert np.ptp(z[late]) > 0.05
    peaks = np.nonzero((z[1:-1] > z[:-2]) & (z[1:-1] >= z[2:]) & late[1:-1])[0] + 1
    a, b = peaks[0], peaks[-1]
    frac = result.column("B_frac")
    mean = np.trapezoid(frac[a : b + 1], t[a : b + 1]) / (t[b] - t[a])
    assert mean == pytest.approx(1 / 1.02, abs=5e-4)


def test_a_neutral_hull_started_awash_sinks_until_submerged():
    """W = B, the top 15 cm out of the water: it sinks, and keeps sinking once under (neutral:
    nothing brings it back). With the paper's constant buoyancy it would not move."""
    sc = float_scenario(damping=True, B_over_W=1.0, z0=SURFACE_Z + 0.3 - 0.15, T=10.0)
    result = run_scenario(sc)
    z = result.column("z")
    assert np.all(np.diff(z) > 0.0)
    frac = result.column("B_frac")
    assert frac[0] == pytest.approx(0.80, abs=0.02)
    assert frac[-1] == 1.0
    _, top = result.clearance.series("water_surface")
    assert top[0] == pytest.approx(-0.15, abs=1e-9)
    assert top[-1] > 0.1  # fully submerged, 10 cm and more under
    data = copy.deepcopy(sc.raw)
    data["surface"] = {}
    still = run_scenario(parse_scenario(data, SCENARIOS / "float.toml"))
    assert np.abs(still.column("z") - z[0]).max() < 1e-12


def test_rk4_stays_accurate_with_the_surface_laws():
    """The laws are C1 (not C2: section areas have square-root curvature at tangency), so the
    injection stays smooth: at the default dt = 0.01 s a 4 s awash manoeuvre agrees with a
    dt = 0.00125 s run to 1e-6 (m, rad, m/s), and the error falls as dt does."""
    data = copy.deepcopy(read_toml(SCENARIOS / "tank_test.toml"))
    data["surface"] = {"emergence": True, "buoyancy": True, "damping": True}
    del data["controller"], data["commands"], data["paper_checks"], data["checks"]
    data["open_loop"] = {"steps": [{"t_s": 0.0, "n_rps": [5.2, 5.2, -2.6, -2.6]}]}

    def final(dt):
        d = copy.deepcopy(data)
        d["run"] = {"duration_s": 4.0, "dt_s": dt}
        prep = prepare(parse_scenario(d, SCENARIOS / "tank_test.toml"))
        prep.physics.step(round(4.0 / dt))
        return prep.physics.state(), prep.surface

    ref, sm = final(0.00125)
    assert sm.calls > 4 * 3200 * 0.9  # the hook ran at (nearly) every stage
    errors = [np.abs(final(dt)[0] - ref).max() for dt in (0.02, 0.01, 0.005)]
    assert errors[1] < 1e-6
    assert errors[2] < errors[0] / 4


# --- the parameter file ------------------------------------------------------------------------
def test_surface_parameters_have_sources_and_overrides_are_checked():
    loaded = load_surface_params()
    assert set(loaded.provenance) >= {
        "ventilation.onset_h_over_R",
        "damping.time_constant_s",
        "hull.cylinder_nodes",
    }
    assert all(src.startswith("decision:") for src in loaded.provenance.values())
    data = copy.deepcopy(read_toml(SCENARIOS / "tank_test_surface.toml"))
    data["surface"]["overrides"] = {"damping": {"time_constant_s": 0.5}}
    prep = prepare(parse_scenario(data, SCENARIOS / "tank_test_surface.toml"))
    assert prep.surface.params.damping.time_constant_s == 0.5
    assert prep.surface_params.provenance["damping.time_constant_s"].startswith("override: ")
    for overrides, key in (
        ({"damping": {"tau": 0.5}}, "surface.overrides.damping.tau"),
        ({"spray": {}}, "surface.overrides.spray"),
        ({"damping": {"time_constant_s": -1.0}}, "surface.overrides.damping.time_constant_s"),
        ({"ventilation": {"full_h_over_R": 2.0}}, "ventilation.full_h_over_R"),
    ):
        data["surface"]["overrides"] = overrides
        with pytest.raises(InputError) as err:
            prepare(parse_scenario(data, SCENARIOS / "tank_test_surface.toml"))
        assert err.value.key == key
        assert err.value.file.endswith("tank_test_surface.toml")
