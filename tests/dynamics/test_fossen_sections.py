"""The slender vehicle's sections of a vehicle file (sim/dynamics/fossen_sections.py): the
REMUS 100's derived numbers recomputed from what they are made of (models/remus100/
vehicle.toml writes them with their formulas), and the bad input each section refuses, one
line naming the key."""

from __future__ import annotations

import math
from pathlib import Path

import pytest

from sim.dynamics.fossen_data import load_fossen_vehicle
from sim.errors import InputError
from sim.paths import MODELS_DIR
from sim.tomlfile import read_toml

FOLDER = MODELS_DIR / "remus100"


@pytest.fixture(scope="module")
def raw() -> dict:
    return read_toml(FOLDER / "vehicle.toml")


def _v(table: dict, key: str) -> float:
    return table[key]["value"]


def test_rigid_body_is_a_neutral_spheroid_of_the_hull(raw):
    rho, a, b = 1026.0, 1.6 / 2, 0.19 / 2
    m = 4 / 3 * math.pi * rho * a * b * b
    body = raw["rigid_body"]
    assert _v(body, "m") == pytest.approx(m, rel=1e-15)
    assert _v(body, "volume") * rho == pytest.approx(m, rel=1e-15)
    assert _v(body, "I_x") == pytest.approx(2 / 5 * m * b * b, rel=1e-15)
    assert _v(body, "I_y") == pytest.approx(1 / 5 * m * (a * a + b * b), rel=1e-15)


def test_added_mass_is_lambs_k_factors(raw):
    rho, a, b = 1026.0, 0.8, 0.095
    m = 4 / 3 * math.pi * rho * a * b * b
    e = math.sqrt(1 - (b / a) ** 2)
    log = math.log((1 + e) / (1 - e))
    alpha0 = 2 * (1 - e * e) / e**3 * (0.5 * log - e)
    beta0 = 1 / e**2 - (1 - e * e) / (2 * e**3) * log
    k1, k2 = alpha0 / (2 - alpha0), beta0 / (2 - beta0)
    kp = e**4 * (beta0 - alpha0) / ((2 - e * e) * (2 * e * e - (2 - e * e) * (beta0 - alpha0)))
    Iy = m * (a * a + b * b) / 5
    added = raw["added_mass"]
    assert _v(added, "X_udot") == pytest.approx(-m * k1, rel=1e-14)
    assert _v(added, "Y_vdot") == pytest.approx(-m * k2, rel=1e-14)
    assert _v(added, "M_qdot") == pytest.approx(-kp * Iy, rel=1e-14)
    assert _v(added, "K_pdot") == pytest.approx(-0.3 * 2 / 5 * m * b * b, rel=1e-14)
    # a slender spheroid: little added mass along its axis, nearly its mass across it
    assert 0.0 < k1 < 0.05 and 0.9 < k2 < 1.0


def test_hull_and_propeller_numbers_from_their_formulas(raw):
    L, D = 1.6, 0.19
    S = 0.7 * L * D
    ld = raw["hull"]["lift_drag"]
    assert _v(ld, "area") == pytest.approx(S, rel=1e-15)
    assert _v(ld, "CD_0") == pytest.approx(0.42 * math.pi * (D / 2) ** 2 / S, rel=1e-15)
    (prop,) = raw["propellers"]
    J_max = 0.6632
    assert _v(prop, "KT_J") == pytest.approx((0.1798 - 0.4566) / J_max, rel=1e-15)
    assert _v(prop, "KQ_J") == pytest.approx((0.0312 - 0.0700) / J_max, rel=1e-15)
    assert 1 - _v(prop, "wake_fraction") == pytest.approx(0.944, rel=1e-15)
    assert _v(prop, "speed_max") * 60 == pytest.approx(1525.0, rel=1e-15)
    # PVS's J_max is the advance ratio at 2.5 m/s and 1525 rpm
    assert 0.944 * 2.5 / (0.14 * 1525 / 60) == pytest.approx(J_max, abs=5e-5)


def test_loaded_damping_has_the_time_constants_and_ratios():
    v = load_fossen_vehicle(FOLDER)
    M = v.M
    d = v.model.hull.low_speed_damping.diagonal
    assert M[0, 0] / d[0] == pytest.approx(20.0) and M[5, 5] / d[5] == pytest.approx(1.0)
    w_roll = math.sqrt(v.model.weight_N * 0.02 / M[3, 3])
    assert d[3] == pytest.approx(2 * 0.3 * w_roll * M[3, 3], rel=1e-14)
    assert v.model.formulation.rigid_body_velocity == "relative"
    assert len(v.model.formulation.zeroed_added_mass_coriolis) == 8


def _write(tmp_path: Path, text: str) -> Path:
    (tmp_path / "vehicle.toml").write_text(text)
    (tmp_path / "remus100.xml").write_text((FOLDER / "remus100.xml").read_text())
    return tmp_path


@pytest.mark.parametrize(
    ("old", "new", "key"),
    [
        ("[hull.cross_flow]", "[hull.crossflow]", "hull.crossflow"),
        ('current_frame = "heading"', 'current_frame = "earth"', "formulation.current_frame"),
        ("[[4, 0], [0, 4]", "[[6, 0], [0, 4]", "formulation.zeroed_added_mass_coriolis[0]"),
        ("strips = 20", "strips = 0", "hull.cross_flow.strips"),
        (
            'faded = ["surge", "sway"]',
            'faded = ["surge", "swa"]',
            "hull.low_speed_damping.faded[1]",
        ),
        ('advance_speed = "ground"', 'advance_speed = "air"', "propellers[0].advance_speed"),
        ('site = "rudder"', 'site = "nowhere"', "fins[0].site"),
        ('name = "stern_planes"', 'name = "rudder"', "fins"),
        (
            "speed_min = { value = -25.416666666666668",
            "speed_min = { value = 30.0",
            "propellers[0].speed_max",
        ),
        (
            "time_constant = { value = 0.1,",
            "time_constant = { value = -0.1,",
            "fins[0].time_constant",
        ),
    ],
)
def test_bad_sections_name_their_key(tmp_path, old, new, key):
    text = (FOLDER / "vehicle.toml").read_text()
    assert old in text
    folder = _write(tmp_path, text.replace(old, new, 1))
    with pytest.raises(InputError) as err:
        load_fossen_vehicle(folder)
    assert err.value.key == key, str(err.value)
    assert "\n" not in str(err.value)


def test_a_vehicle_without_any_actuator_is_refused(tmp_path):
    text = (FOLDER / "vehicle.toml").read_text()
    cut = text[: text.index("# The tail rudder and the stern planes")]
    with pytest.raises(InputError) as err:
        load_fossen_vehicle(_write(tmp_path, cut))
    assert err.value.key == "thruster_models"
