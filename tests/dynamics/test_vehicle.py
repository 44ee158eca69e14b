"""Loading a vehicle (sim/dynamics/vehicle.py): malformed and missing files, a singular M,
the scenario's overrides and the errors they make, and the roll trim."""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest

from sim.dynamics.hydro import ForceLaw, Terms, generalized_force
from sim.dynamics.kinematics import rotation_ned
from sim.dynamics.vehicle import load_vehicle, roll_trim_y_G
from sim.errors import InputError
from tests.conftest import VEHICLE_TOML


def test_roll_trim_gives_section5_y_G(vehicle):
    assert roll_trim_y_G(vehicle.params, 8.4) == pytest.approx(0.02 * math.tan(math.radians(8.4)))
    assert roll_trim_y_G(vehicle.params, 8.4) == pytest.approx(2.953e-3, abs=1e-6)


def _write(tmp_path: Path, text: str) -> Path:
    p = tmp_path / "v.toml"
    p.write_text(text)
    return p


BASE = VEHICLE_TOML.read_text()


def test_singular_mass_matrix_is_rejected(tmp_path):
    # X_udot such that m - rho/2 l^3 X_udot = 0: surge has no inertia at all.
    x_udot = 652.8 / (500.0 * 2.5**3)
    text = BASE.replace("X_udot = { value = -0.0024", f"X_udot = {{ value = {x_udot!r}")
    with pytest.raises(
        InputError, match=r"added_mass: the inertia matrix M = M_RB \+ M_A is not positive definite"
    ):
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
            "is not positive definite",
        ),
    ],
)
def test_bad_overrides_name_the_scenario_and_its_key(overrides, key, phrase):
    with pytest.raises(InputError) as info:
        load_vehicle(VEHICLE_TOML, overrides=overrides, overrides_source="s.toml")
    assert info.value.file == "s.toml"
    assert info.value.key.startswith(key)
    assert phrase in info.value.detail


def test_a_vehicle_keeps_its_file_and_the_source_of_every_value(vehicle):
    assert vehicle.path == VEHICLE_TOML
    fields = {
        f"{section}.{key}"
        for section in ("constants", "rigid_body", "added_mass", "damping", "thrust")
        for key in type(getattr(vehicle.params, section)).model_fields
    }
    assert fields <= set(vehicle.provenance)
    assert vehicle.provenance["damping.Z_w"].startswith("Appendix B")


@pytest.mark.parametrize("B_over_W", [1.0, 1.02])
@pytest.mark.parametrize("roll_deg", [8.4, -3.0, 20.0])
def test_the_roll_trim_zeroes_the_restoring_roll_moment_at_the_roll(vehicle, roll_deg, B_over_W):
    """K_rest of the force law (restoring term alone) vanishes at the trim roll, and rights
    the hull on either side of it."""
    p = vehicle.params.replace("rigid_body", B_over_W=B_over_W)
    y_G = roll_trim_y_G(p, roll_deg)
    law = ForceLaw.from_params(
        p.replace("rigid_body", y_G=y_G),
        terms=Terms(coriolis=False, damping=False, restoring=True, thrust=False),
    )

    def K(phi_deg: float) -> float:
        R = rotation_ned(math.radians(phi_deg), 0.0, 0.0)
        return float(generalized_force(law, np.zeros(6), R, np.zeros(4))[3])

    assert abs(K(roll_deg)) < 1e-9 * law.W
    assert K(roll_deg - 1.0) > 0.0 > K(roll_deg + 1.0)
