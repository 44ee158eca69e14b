"""What a run needs before its loop (sim/run/setup.py): the vehicle with the scenario's
overrides and roll bias, the initial state, the checks of the initial pose, the physics
switches, the current's field (built once a run), and `prepare`."""

from __future__ import annotations

import copy
import math

import numpy as np
import pytest

from sim.dynamics.current import Profile
from sim.dynamics.vehicle import load_vehicle, roll_trim_y_G
from sim.errors import InputError
from sim.run import setup as run_setup
from sim.run.loop import Loop
from sim.run.scenario import parse_scenario
from sim.run.setup import (
    build_plugin_model,
    current_field,
    initial_state,
    load_vehicle_for,
    margins_of,
    prepare,
    profile_of,
    setup,
    terms_for,
)
from sim.tomlfile import read_toml
from sim.world.plugin import has_hydrodynamics
from sim.world.vehicle_model import hull_capsule
from tests.conftest import (
    SCENARIOS,
    VARYING_CURRENT,
    VEHICLE_TOML,
    scenario_with,
    short_tank_test,
)

CRUISE = read_toml(SCENARIOS / "open_loop_cruise.toml")
MANOEUVRE_PATH = SCENARIOS / "open_loop_manoeuvre.toml"
LINEAR = {"kind": "linear", "shear_per_m": -0.3, "z_ref_m": 1.5}


def scenario(**sections):
    data = copy.deepcopy(CRUISE)
    for key, value in sections.items():
        data[key] = value
    return parse_scenario(data, SCENARIOS / "open_loop_cruise.toml")


def test_initial_pose_through_a_wall_is_bad_input(vehicle):
    # Heading east 0.5 m from the east wall: the bow (1.25 m ahead) is 0.75 m into it.
    sc = scenario(initial={"x_m": 5.0, "y_m": 46.5, "z_m": 1.0, "psi_deg": 90.0})
    with pytest.raises(InputError, match=r"initial.y_m: the hull intersects the east wall"):
        prepare(sc)
    sc = scenario(initial={"x_m": 40.0, "z_m": 1.0})
    with pytest.raises(InputError, match=r"initial.x_m: the initial position .* outside"):
        prepare(sc)
    sc = scenario(initial={"z_m": -2.0})
    with pytest.raises(InputError, match=r"initial.z_m: the hull is entirely above the water"):
        prepare(sc)
    sc = scenario(initial={"z_m": 2.75})  # 0.15 m from the floor: the hull's radius is 0.3
    with pytest.raises(InputError, match=r"initial.z_m: the hull intersects the floor"):
        prepare(sc)


# The basin's surface (Z, m) and the hull capsule's radius and cylinder half-length (m).
SURFACE_Z_M, HULL_RADIUS_M, HULL_HALF_LENGTH_M = -0.7, 0.3, 0.95
# How far past the refusal's edge a start lies, either side (m).
EDGE_M = 0.01


@pytest.mark.parametrize("theta_deg", [0.0, 30.0, -30.0])
def test_a_start_partly_awash_is_accepted_and_one_clear_of_the_water_refused(theta_deg):
    """The rule: refused only when the hull's lowest point is at or above the surface. Its
    lowest point lies sin|theta| x half-length + radius below the centre, so the edge is at
    Z = surface - that reach: a start 1 cm deeper (1 cm of hull in the water) is accepted,
    and so is the centre at the surface (the hull half out); 1 cm higher is refused."""
    reach = abs(math.sin(math.radians(theta_deg))) * HULL_HALF_LENGTH_M + HULL_RADIUS_M
    edge = SURFACE_Z_M - reach
    for z in (edge + EDGE_M, SURFACE_Z_M, SURFACE_Z_M + HULL_RADIUS_M - EDGE_M):
        prepared = prepare(scenario(initial={"z_m": z, "theta_deg": theta_deg}))
        assert prepared.eta0[2] == z and prepared.eta0[4] == math.radians(theta_deg)
    with pytest.raises(InputError, match=r"initial.z_m: the hull is entirely above the water"):
        prepare(scenario(initial={"z_m": edge - EDGE_M, "theta_deg": theta_deg}))


def test_the_awash_rule_reads_the_basins_surface_and_the_hull():
    sc = scenario()
    assert sc.basin.surface_z_m == SURFACE_Z_M
    capsule = hull_capsule(prepare(sc).physics.model)
    assert capsule.radius == HULL_RADIUS_M and capsule.half_length == HULL_HALF_LENGTH_M


TANK = SCENARIOS / "tank_test.toml"


def test_the_vehicle_takes_the_overrides_and_the_roll_bias():
    sc = scenario_with(
        TANK, vehicle={"roll_bias_deg": 8.4, "overrides": {"damping": {"Z_w": -0.1}}}
    )
    v = load_vehicle_for(sc)
    file = load_vehicle(VEHICLE_TOML)
    assert v.params.damping.Z_w == -0.1 and file.params.damping.Z_w != -0.1
    assert v.params.rigid_body.y_G == pytest.approx(roll_trim_y_G(file.params, 8.4), rel=1e-15)
    assert v.provenance["damping.Z_w"] == f"override: {sc.path}"
    assert v.provenance["rigid_body.y_G"].startswith(
        "derived: static roll equilibrium at roll_bias_deg = 8.4"
    )
    plain = load_vehicle_for(scenario_with(TANK, vehicle={"roll_bias_deg": None}))
    assert plain.params == file.params
    with pytest.raises(
        InputError, match=r"vehicle\.roll_bias_deg: conflicts with overrides\.rigid_body\.y_G"
    ):
        load_vehicle_for(
            scenario_with(
                TANK, vehicle={"roll_bias_deg": 8.4, "overrides": {"rigid_body": {"y_G": 0.01}}}
            )
        )


def test_the_initial_state_is_the_preset_with_the_keys_given(vehicle):
    """Table 1 in SI units and radians, with a heading and a surge of the scenario's own."""
    sc = scenario_with(TANK, initial={"preset": "table1", "psi_deg": 30.0, "u_mps": 0.5})
    eta, nu = initial_state(sc, vehicle)
    t1 = vehicle.params.initial_states["table1"]
    np.testing.assert_array_equal(
        eta, [t1.x, t1.y, t1.z, math.radians(t1.phi), math.radians(t1.theta), math.radians(30.0)]
    )
    np.testing.assert_array_equal(nu, [0.5, t1.v, t1.w, t1.p, t1.q, t1.r])
    # Without a preset, the keys given on a vehicle at rest, level, at the origin.
    bare = scenario(initial={"z_m": 1.5, "theta_deg": 2.0})
    eta, nu = initial_state(bare, vehicle)
    np.testing.assert_array_equal(eta, [0.0, 0.0, 1.5, 0.0, math.radians(2.0), 0.0])
    np.testing.assert_array_equal(nu, np.zeros(6))


def test_an_unknown_preset_names_the_key_and_the_known_ones(vehicle):
    sc = scenario_with(TANK, initial={"preset": "table9"})
    with pytest.raises(InputError, match=r"initial\.preset: unknown preset \(known: table1\)"):
        initial_state(sc, vehicle)


def test_a_preset_that_starts_outside_the_basin_blames_the_preset():
    # Table 1's start moved 40 m north by the basin, not by a key: the preset is at fault.
    sc = scenario_with(TANK, tank={"north_min_m": 40.0})
    with pytest.raises(InputError, match=r"initial\.preset: the initial position \(x = 0 m\)"):
        prepare(sc)


def test_the_physics_switches_come_from_the_file_and_the_surface_table(vehicle):
    terms = terms_for(scenario_with(SCENARIOS / "tank_test_surface.toml"), vehicle)
    assert (terms.emergence, terms.buoyancy, terms.surface_damping, terms.ventilation) == (
        True,
        True,
        True,
        False,
    )
    assert terms.coriolis and terms.damping and terms.restoring and terms.thrust
    assert terms.added_mass_coriolis == vehicle.params.options.added_mass_coriolis
    assert not terms_for(scenario_with(TANK), vehicle).surface_effects


def test_the_margins_are_the_checks_table():
    m = margins_of(
        scenario_with(TANK, checks={"wall_m": 2.0, "surface_m": 0.3, "surface_from_s": 5.0})
    )
    assert (m.wall_m, m.floor_m, m.surface_m, m.surface_from_s) == (2.0, 1.0, 0.3, 5.0)


def test_prepare_places_the_vehicle_at_its_initial_state():
    sc = scenario_with(TANK, initial={"preset": "table1", "n_rps": [1.0, 2.0, 3.0, 4.0]})
    prep = prepare(sc)
    np.testing.assert_allclose(prep.physics.eta(), prep.eta0, atol=1e-12)
    np.testing.assert_allclose(prep.physics.nu(), prep.nu0, atol=1e-12)
    np.testing.assert_array_equal(prep.physics.propeller_speed(), [1.0, 2.0, 3.0, 4.0])
    assert prep.physics.model.opt.timestep == sc.run.dt_s
    assert prep.tank == sc.basin and prep.surface is None  # no surface effects in the tank test
    # The physics of the scenario's scene: the basin's walls are in it.
    assert prep.physics.model.geom("basin_wall_east").id >= 0


def test_setup_checks_the_commands_against_the_vehicle():
    sc = scenario_with(
        TANK,
        vehicle={"roll_bias_deg": 8.4, "overrides": {"thrust": {"n_max": 3.9}}},
        commands=[{"t_s": 0.0, "speed_mps": 1.6, "depth_m": 0.5, "heading_deg": 60.0}],
    )
    with pytest.raises(InputError, match=r"commands\[0\]\.speed_mps: 1\.6 m/s is above"):
        setup(sc)
    s = setup(scenario_with(TANK))
    assert s.current == Profile() and s.free_surface.surface_z_m == s.tank.surface_z_m


def test_the_plugin_model_of_a_batch_has_the_force_law_and_any_inertia(vehicle):
    sc = scenario_with(TANK)
    s = setup(sc)
    model = build_plugin_model(sc, s.vehicle, s.surface_params)
    assert has_hydrodynamics(model)
    assert model.opt.timestep == sc.run.dt_s
    body = model.body("dusauv").id
    assert model.body_simple[body] == 0  # each simulation of a batch may have its own inertia


# --- the current's field ------------------------------------------------------------------------
def test_the_field_of_a_section_in_either_form():
    polar = current_field(
        scenario_with(
            MANOEUVRE_PATH, current={"speed_mps": 0.3, "direction_deg": 90.0, "down_mps": 0.01}
        )
    )
    np.testing.assert_allclose(polar.velocity_ned, (0.0, 0.3, 0.01), atol=1e-15)
    assert polar.profile == Profile() and polar.variation is None
    parts = current_field(
        scenario_with(
            MANOEUVRE_PATH, current={"north_mps": 0.1, "east_mps": -0.2, "profile": LINEAR}
        )
    )
    assert parts.velocity_ned == (0.1, -0.2, 0.0)
    assert parts.profile == Profile("linear", shear_per_m=-0.3, z_ref_m=1.5)
    varying = current_field(scenario_with(MANOEUVRE_PATH, current=VARYING_CURRENT))
    v = varying.variation
    assert (v.speed_std_mps, v.speed_tau_s, v.direction_tau_s, v.seed) == (0.05, 20.0, 30.0, 3)
    assert v.direction_std_rad == pytest.approx(math.radians(15.0))
    assert current_field(scenario_with(MANOEUVRE_PATH)) is None
    assert profile_of(None) == Profile() and profile_of(parts) is parts.profile


@pytest.mark.parametrize("physics", ["plugin", "python"])
def test_a_run_builds_each_vehicles_current_field_once(monkeypatch, physics):
    """A batch of two vehicles, one in a sheared current: the field of each `[current]` is
    made once (in `setup`), and the physics' profile and the water part's field are that
    one field's, not fields made again from the scenario."""
    made = []

    def counted(section):
        made.append(section)
        return field_of(section)

    field_of = run_setup.field_of
    monkeypatch.setattr(run_setup, "field_of", counted)
    current = {"north_mps": 0.2, "profile": LINEAR}
    run = {"physics": physics}
    loop = Loop([short_tank_test(1.0, current=current, run=run), short_tank_test(1.0, run=run)])
    assert len(made) == 1
    built = loop.setups[0].field
    assert built is not None and built.profile == Profile("linear", shear_per_m=-0.3, z_ref_m=1.5)
    water = loop.part("water")
    assert water is not None and water.fields == [built, None]
    assert loop.setups[0].current is built.profile and loop.setups[1].current == Profile()
