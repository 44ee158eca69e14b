"""The coefficient file loads into validated values, and bad files fail naming the key."""

from __future__ import annotations

import math
import re
from pathlib import Path

import numpy as np
import pytest

from sim.dynamics.matrices import added_mass_matrix, mass_matrix
from sim.dynamics.vehicle import load_vehicle, roll_trim_y_G
from sim.errors import InputError

from .conftest import VEHICLE_TOML

APPENDIX_B = {
    ("rigid_body", "m"): 652.8,
    ("rigid_body", "I_x"): 29.16,
    ("rigid_body", "I_y"): 360.05,
    ("rigid_body", "z_B"): -0.02,
    ("added_mass", "X_udot"): -0.0024,
    ("added_mass", "Z_qdot"): -0.00477980,
    ("added_mass", "M_wdot"): -0.00632000,
    ("damping", "N_rar"): -0.034163,
    ("damping", "Y_v"): -0.14264210,
    ("thrust", "b_X"): 0.1802,
    ("thrust", "d_N"): 0.000084,
    ("thrust", "n0"): 5.2,
}


def test_appendix_b_values_and_provenance(vehicle):
    p = vehicle.params
    for (section, key), value in APPENDIX_B.items():
        assert getattr(getattr(p, section), key) == value
    # Every value has a non-empty source, and paper values cite the paper.
    assert len(vehicle.provenance) >= 90
    for key, source in vehicle.provenance.items():
        assert source.strip(), key
        assert re.match(r"^(Appendix [AB]|Table 1|decision:)", source), (key, source)


def test_mass_matrix_layout(vehicle):
    p = vehicle.params
    h, l = 0.5 * p.constants.rho, p.constants.l
    M = mass_matrix(p)
    # Diagonal and couplings as READING.md's Appendix A rows.
    assert M[0, 0] == pytest.approx(652.8 - h * l**3 * -0.0024, rel=1e-14)
    assert M[2, 4] == pytest.approx(-h * l**4 * -0.00477980, rel=1e-14)  # Z_qdot
    assert M[4, 2] == pytest.approx(-h * l**4 * -0.00632000, rel=1e-14)  # M_wdot
    assert M[1, 5] == pytest.approx(-h * l**4 * 0.00750169, rel=1e-14)  # Y_rdot
    assert M[5, 1] == pytest.approx(-h * l**4 * 0.00523318, rel=1e-14)  # N_vdot
    assert M[3, 1] == pytest.approx(-h * l**4 * 0.00154146, rel=1e-14)  # K_vdot
    assert M[3, 3] == pytest.approx(29.16 - h * l**5 * -0.01, rel=1e-14)
    # Measured (PMM) added mass is not symmetric, but M is well conditioned.
    A = added_mass_matrix(p)
    assert abs(A[1, 5] - A[5, 1]) > 10.0
    assert np.linalg.cond(M) < 100.0


def test_roll_trim_gives_section5_y_G(vehicle):
    assert roll_trim_y_G(vehicle.params, 8.4) == pytest.approx(0.02 * math.tan(math.radians(8.4)))
    assert roll_trim_y_G(vehicle.params, 8.4) == pytest.approx(2.953e-3, abs=1e-6)


def _write(tmp_path: Path, text: str) -> Path:
    p = tmp_path / "v.toml"
    p.write_text(text)
    return p


BASE = VEHICLE_TOML.read_text()


@pytest.mark.parametrize(
    ("edit", "key", "phrase"),
    [
        (
            lambda s: s.replace(
                "[rigid_body]\n",
                '[rigid_body]\nbogus = { value = 1.0, unit = "1", source = "x" }\n',
            ),
            "rigid_body.bogus",
            "unknown key",
        ),
        (lambda s: re.sub(r"^I_z = .*\n", "", s, flags=re.M), "rigid_body.I_z", "missing key"),
        (lambda s: s.replace("value = 652.8", "value = nan"), "rigid_body.m", "finite"),
        (
            lambda s: s.replace("value = 652.8", "value = -652.8"),
            "rigid_body.m",
            "must be within [0.001, 1e+08] kg",
        ),
        (
            lambda s: s.replace("I_x = { value = 29.16", "I_x = { value = 0.0"),
            "rigid_body.I_x",
            "must be within [1e-09, 1e+14] kg m^2",
        ),
        (lambda s: s.replace("value = 652.8", "value = true"), "rigid_body.m", "valid number"),
        (lambda s: s.replace("value = 652.8", 'value = "652.8"'), "rigid_body.m", "valid number"),
        (lambda s: s.replace("value = 652.8", "value = 1e-300"), "rigid_body.m", "0.001"),
        (lambda s: s.replace("value = 2.5, unit", "value = 1e300, unit"), "constants.l", "1000"),
        (
            lambda s: s.replace("sign_M = { value = [-1,", "sign_M = { value = [true,"),
            "thrust.sign_M[0]",
            "valid integer",
        ),
        (
            lambda s: s.replace("sign_M = { value = [-1,", "sign_M = { value = [0,"),
            "thrust.sign_M[0]",
            "must be -1 or 1",
        ),
        (
            lambda s: s.replace(
                "added_mass_coriolis = { value = false", "added_mass_coriolis = { value = 0"
            ),
            "options.added_mass_coriolis",
            "valid boolean",
        ),
        (
            lambda s: s.replace("I_x = { value = 29.16", "I_x = { value = 800.0"),
            "rigid_body",
            "triangle inequality A + B >= C",
        ),
        (
            lambda s: s.replace("x_G = { value = 0.0", "x_G = { value = 1.0"),
            "rigid_body",
            "centre of gravity is too far from the origin",
        ),
        (lambda s: s.replace("value = 1000.0", "value = inf"), "constants.rho", "finite"),
        (
            lambda s: s.replace(
                'm = { value = 652.8, unit = "kg", source = "Appendix B, m" }', "m = 652.8"
            ),
            "rigid_body.m",
            "value, unit, source",
        ),
        (lambda s: s.replace("n_min = { value = -2.6", "n_min = { value = 6.0"), "thrust", "n_min"),
    ],
)
def test_bad_coefficient_file_names_the_key(tmp_path, edit, key, phrase):
    path = _write(tmp_path, edit(BASE))
    with pytest.raises(InputError) as info:
        load_vehicle(path)
    msg = str(info.value)
    assert str(path) in msg
    assert key in msg
    assert phrase in msg
    assert "\n" not in msg


def test_singular_mass_matrix_is_rejected(tmp_path):
    # X_udot such that m - rho/2 l^3 X_udot = 0: surge has no inertia at all.
    x_udot = 652.8 / (500.0 * 2.5**3)
    text = BASE.replace("X_udot = { value = -0.0024", f"X_udot = {{ value = {x_udot!r}")
    with pytest.raises(InputError, match=r"added_mass: .*not invertible"):
        load_vehicle(_write(tmp_path, text))


def test_malformed_and_missing_files(tmp_path):
    with pytest.raises(InputError, match="malformed TOML"):
        load_vehicle(_write(tmp_path, "schema = \n"))
    with pytest.raises(InputError, match="not found"):
        load_vehicle(tmp_path / "nope.toml")


def test_overrides_apply_and_name_the_scenario(tmp_path, vehicle):
    v = load_vehicle(
        VEHICLE_TOML, overrides={"rigid_body": {"y_G": 0.003}}, overrides_source="s.toml"
    )
    assert v.params.rigid_body.y_G == 0.003
    assert v.provenance["rigid_body.y_G"] == "override: s.toml"
    with pytest.raises(InputError, match=r"s.toml: vehicle.overrides.rigid_body.nope: unknown key"):
        load_vehicle(
            VEHICLE_TOML, overrides={"rigid_body": {"nope": 1.0}}, overrides_source="s.toml"
        )
    with pytest.raises(
        InputError, match=r"s.toml: vehicle.overrides.rigid_body.m: must be within \[0.001, "
    ):
        load_vehicle(VEHICLE_TOML, overrides={"rigid_body": {"m": -1.0}}, overrides_source="s.toml")


@pytest.mark.parametrize(
    ("overrides", "key", "phrase"),
    [
        ({"rigid_body": {"m": True}}, "vehicle.overrides.rigid_body.m", "valid number, got True"),
        ({"rigid_body": {"m": "652.8"}}, "vehicle.overrides.rigid_body.m", "valid number"),
        ({"rigid_body": {"m": [652.8]}}, "vehicle.overrides.rigid_body.m", "valid number"),
        ({"options": {"added_mass_coriolis": 1}}, "vehicle.overrides.options", "valid boolean"),
        # A mass MuJoCo's compiler would reject (it blamed the MJCF): the scenario's key.
        ({"rigid_body": {"m": 1e-300}}, "vehicle.overrides.rigid_body.m", "physically sensible"),
        # A section-level check that only the override breaks: the scenario, not the file.
        ({"rigid_body": {"I_x": 800.0}}, "vehicle.overrides.rigid_body", "triangle inequality"),
        (
            {"added_mass": {"X_udot": 652.8 / (500.0 * 2.5**3)}},
            "vehicle.overrides",
            "not invertible",
        ),
    ],
)
def test_bad_overrides_name_the_scenario_and_its_key(overrides, key, phrase):
    with pytest.raises(InputError) as info:
        load_vehicle(VEHICLE_TOML, overrides=overrides, overrides_source="s.toml")
    assert info.value.file == "s.toml"
    assert info.value.key.startswith(key)
    assert phrase in info.value.detail


def test_an_integer_is_a_valid_number(vehicle):
    v = load_vehicle(VEHICLE_TOML, overrides={"rigid_body": {"m": 652}}, overrides_source="s")
    assert v.params.rigid_body.m == 652.0 and isinstance(v.params.rigid_body.m, float)


def test_the_top_speed_is_n_max_u0_over_n0(vehicle):
    t = vehicle.params.thrust
    assert t.top_speed_mps == pytest.approx(5.2 * 2.0 / 5.2)
    v = load_vehicle(VEHICLE_TOML, overrides={"thrust": {"n_max": 3.9}}, overrides_source="s")
    assert v.params.thrust.top_speed_mps == pytest.approx(3.9 * 2.0 / 5.2)
