"""The coefficient file's schema (sim/dynamics/params.py): Appendix B's values with their
provenance, bad values naming the key, the top speed, and `VehicleParams.replace`."""

from __future__ import annotations

import re
from pathlib import Path

import numpy as np
import pytest

from sim.dynamics.vehicle import load_vehicle
from sim.errors import InputError
from tests.conftest import VEHICLE_TOML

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


def test_an_integer_is_a_valid_number(vehicle):
    v = load_vehicle(VEHICLE_TOML, overrides={"rigid_body": {"m": 652}}, overrides_source="s")
    assert v.params.rigid_body.m == 652.0 and isinstance(v.params.rigid_body.m, float)


def test_the_top_speed_is_n_max_u0_over_n0(vehicle):
    t = vehicle.params.thrust
    assert t.top_speed_mps == pytest.approx(5.2 * 2.0 / 5.2)
    v = load_vehicle(VEHICLE_TOML, overrides={"thrust": {"n_max": 3.9}}, overrides_source="s")
    assert v.params.thrust.top_speed_mps == pytest.approx(3.9 * 2.0 / 5.2)


def test_replace_validates_again_and_names_the_first_bad_key(vehicle):
    p = vehicle.params
    q = p.replace("damping", Z_w=-0.2)
    assert q.damping.Z_w == -0.2 and p.damping.Z_w == -0.0899944  # a copy: p is unchanged
    assert q.damping.model_dump(exclude={"Z_w"}) == p.damping.model_dump(exclude={"Z_w"})
    with pytest.raises(ValueError, match=r"^rigid_body\.m: must be within \[0\.001, 1e\+08\] kg"):
        p.replace("rigid_body", m=-1.0)
    with pytest.raises(ValueError, match=r"^thrust: n_min \(6\.0\) must be below n_max \(5\.2\)"):
        p.replace("thrust", n_min=6.0)
    with pytest.raises(ValueError, match=r"^thrust: u_low \(3\.0\) must not exceed u0 \(2\.0\)"):
        p.replace("thrust", u_low=3.0)


def test_the_inertia_about_the_centre_of_gravity_is_the_parallel_axis_theorem(vehicle):
    rb = vehicle.params.replace("rigid_body", x_G=0.05, y_G=0.01, z_G=-0.02, I_xz=2.0).rigid_body
    r = np.array([rb.x_G, rb.y_G, rb.z_G])
    # Independently: I_o = I_G + m (|r|^2 1 - r r^T), entry by entry.
    I_G = rb.inertia_about_cg()
    for i in range(3):
        for j in range(3):
            shift = rb.m * ((r @ r) * (i == j) - r[i] * r[j])
            expected = I_G[i, j] + shift
            assert rb.inertia_tensor()[i, j] == pytest.approx(expected, rel=1e-12, abs=1e-12)
    np.testing.assert_allclose(I_G, I_G.T, atol=0)


def test_an_inertia_that_is_not_positive_definite_is_refused(vehicle):
    with pytest.raises(ValueError, match=r"rigid_body: the inertia tensor .* not positive"):
        vehicle.params.replace("rigid_body", I_xz=400.0)
