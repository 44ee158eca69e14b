"""A sweep's axes against its base (sim/study/sweep/axes.py): every PMM coefficient an axis,
where each input lands, and bad axes naming their key."""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest

from sim.api import load_scenario, sweep_plan
from sim.cli import main
from sim.errors import InputError
from sim.run.control import load_controller_config
from sim.run.perturbed import design_vehicle, plant_scenario
from sim.run.setup import initial_state, load_vehicle_for
from sim.study.sweep.axes import PMM_SECTIONS, AxisPlan
from sim.study.sweep.spec import Axis
from tests.study.sweep.conftest import plan_of, sampling, write


# --- sampling and where the inputs land ---------------------------------------------------
def test_every_pmm_coefficient_is_an_axis_and_thrust_is_not(sweep_dir):
    plan = plan_of(
        sweep_dir,
        sampling("random", 2, '[pmm]\ndist = "uniform"\nspread = 0.1\nmode = "relative"'),
    )
    vehicle = load_vehicle_for(load_scenario(sweep_dir / "short.toml")).params
    expected = {
        f"{s}.{k}" for s in PMM_SECTIONS for k, v in getattr(vehicle, s).model_dump().items() if v
    }
    assert {a.name for a in plan.axes} == expected  # the zero ones (Y_pdot, N_pdot, K_p) stay 0
    assert len(expected) == 12 + 25


def test_a_perturbation_by_name_lands_in_the_simulated_vehicle_only(sweep_dir):
    axes = """
[coefficients.damping.Z_w]
values = [-0.2]
[coefficients.rigid_body.y_G]
values = [0.004]
[initial.psi_deg]
values = [70.0]
[controller.R.uT]
values = [2.5]
"""
    sc = plan_of(sweep_dir, sampling("grid", None, axes)).scenario(0)
    plant_vehicle = load_vehicle_for(plant_scenario(sc))
    plant = plant_vehicle.params
    assert plant.damping.Z_w == -0.2 and plant.rigid_body.y_G == 0.004
    # The controller keeps the nominal design: Z_w of the file, y_G of the roll bias.
    nominal = design_vehicle(sc).params
    assert nominal.damping.Z_w == -0.0899944
    assert nominal.rigid_body.y_G == pytest.approx(0.02 * math.tan(math.radians(8.4)))
    assert load_controller_config(sc).config.R.uT == 2.5
    assert math.degrees(initial_state(sc, plant_vehicle)[0][5]) == pytest.approx(70.0)
    # controller_model = "perturbed": the controller is designed for the perturbed vehicle.
    text = sampling("grid", None, axes).replace(
        "[sampling]", 'controller_model = "perturbed"\n[sampling]'
    )
    assert design_vehicle(plan_of(sweep_dir, text).scenario(0)) is None


# --- bad input ------------------------------------------------------------------------------
_BAD = [
    (
        "[coefficients.damping.Z_ww]\nvalues = [1.0]",
        "coefficients.damping.Z_ww",
        "unknown coefficient",
    ),
    ("[coefficients.wings.X]\nvalues = [1.0]", "coefficients.wings", "unknown coefficient section"),
    (
        '[coefficients.rigid_body.m]\ndist = "uniform"\nspread = 1.0\nmode = "relative"',
        "coefficients.rigid_body.m",
        "non-positive",
    ),
    (
        '[coefficients.rigid_body.I_x]\ndist = "normal"\nsd = 0.4\nmode = "relative"',
        "coefficients.rigid_body.I_x",
        "non-positive",
    ),
    (
        '[coefficients.added_mass.X_udot]\ndist = "uniform"\nlow = 0.0\nhigh = 0.1\nmode = "set"',
        "coefficients.added_mass.X_udot",
        "effective mass",
    ),
    ("[initial.psi_deg]\nvalues = []", "initial.psi_deg", "empty axis"),
    (
        '[initial.psi_deg]\ndist = "uniform"\nlow = 1.0\nhigh = 1.0\nmode = "absolute"',
        "initial.psi_deg",
        "empty axis",
    ),
    ('[initial.psi_deg]\ndist = "uniform"\nspread = 1.0', "initial.psi_deg", "mode"),
    ('[initial.psi_deg]\nspread = 1.0\nmode = "absolute"', "initial.psi_deg", "dist"),
    (
        '[initial.x_m]\ndist = "uniform"\nspread = 1.0\nmode = "relative"',
        "initial.x_m.mode",
        "base value is 0",
    ),
    (
        '[controller.R.uT]\ndist = "normal"\nsd = 2.0\nmode = "absolute"',
        "controller.R.uT",
        "non-positive",
    ),
    ("[surface.emergence]\nvalues = [1.0]", "surface", "switch"),
    ("[initial.heave]\nvalues = [1.0]", "initial.heave", "unknown key"),
]


@pytest.mark.parametrize(("axes", "key", "needle"), _BAD, ids=[b[1] for b in _BAD])
def test_bad_axes_exit_2_naming_the_key(sweep_dir, capsys, axes, key, needle):
    path = write(sweep_dir, "bad.toml", sampling("random", 4, axes))
    out = sweep_dir / "bad_out"
    assert main(["sweep", str(path), "--out", str(out), "--workers", "1"]) == 2
    err = capsys.readouterr().err.strip()
    assert f"bad.toml: {key}" in err and needle in err, err
    assert len(err.splitlines()) == 1
    assert not out.exists()


# --- the instruments' values and the navigation's keys ----------------------------------------
_NAV_BASE = Path(__file__).resolve().parents[3] / "scenarios" / "tank_nav_wall.toml"


def _nav_sweep(folder: Path, axes: str, base: Path = _NAV_BASE) -> Path:
    return write(
        folder,
        "nav.toml",
        f'schema = "auvsim.sweep/1"\nbase = "{base}"\n'
        f'[sampling]\nmethod = "lhs"\nn = 4\nseed = 1\nrun_seed = "per_run"\n{axes}',
    )


_NAV_AXES = (
    '[navigation.fixes]\nvalues = ["lbl", "none"]\n'
    '[sensors.dvl.scale_error]\ndist = "uniform"\nlow = -0.03\nhigh = 0.03\nmode = "set"\n'
)


def test_navigation_and_instrument_axes_land_in_the_runs(tmp_path):
    plan = sweep_plan(_nav_sweep(tmp_path, _NAV_AXES))
    assert [a.name for a in plan.axes] == ["sensors.dvl.scale_error", "navigation.fixes"]
    assert sorted(plan.inputs["input.navigation.fixes"]) == ["lbl", "lbl", "none", "none"]
    for i in range(plan.n):
        over = plan.overrides(i)
        sc = plan.scenario(i)
        assert sc.navigation.fixes == over["navigation"]["fixes"]
        assert sc.sensors.dvl["scale_error"] == over["sensors"]["dvl"]["scale_error"]
        assert -0.03 <= over["sensors"]["dvl"]["scale_error"] <= 0.03
    nominal = {a.name: a.nominal for a in plan.axes}
    assert nominal == {"sensors.dvl.scale_error": 0.0, "navigation.fixes": "lbl"}


@pytest.mark.parametrize(
    ("axes", "key", "needle"),
    [
        ("[sensors.sonar.noise]\nvalues = [1.0]\n", "sensors.sonar", "unknown instrument"),
        ("[sensors.dvl.noise]\nvalues = [1.0]\n", "sensors.dvl.noise", "unknown key"),
        (
            '[sensors.dvl.scale_error]\ndist = "uniform"\nlow = -0.6\nhigh = 0.0\nmode = "set"\n',
            "sensors.dvl.scale_error",
            "can reach -0.6",
        ),
        (
            '[sensors.dvl.noise_std]\ndist = "uniform"\nspread = 0.01\nmode = "absolute"\n',
            "sensors.dvl.noise_std",
            "can reach -0.002",
        ),
        ('[navigation.fixes]\nvalues = ["gps"]\n', "navigation.fixes", "fixes is a choice"),
        ("[navigation.dead_reckoning]\nvalues = [1, 0]\n", "navigation.dead_reckoning", "switch"),
        (
            '[navigation.gate_probability]\ndist = "uniform"\nspread = 0.01\nmode = "absolute"\n',
            "navigation.gate_probability",
            "can leave its range",
        ),
    ],
)
def test_bad_navigation_and_instrument_axes_name_their_key(tmp_path, axes, key, needle):
    with pytest.raises(InputError) as err:
        sweep_plan(_nav_sweep(tmp_path, axes))
    assert err.value.key == key, str(err.value)
    assert needle in str(err.value)


def test_a_navigation_axis_needs_a_navigating_base(tmp_path):
    waypoints = _NAV_BASE.parent / "tank_waypoints.toml"
    with pytest.raises(InputError) as err:
        sweep_plan(_nav_sweep(tmp_path, '[navigation.fixes]\nvalues = ["none"]\n', waypoints))
    assert err.value.key == "navigation"


def test_the_digest_of_a_sweep_without_the_new_tables_is_as_it_was(sweep_dir):
    """A sweep that names no instrument or navigation axis keeps the digest it had before
    those tables were added to the schema (its `--resume` still matches)."""
    import hashlib
    import json

    plan = plan_of(
        sweep_dir,
        sampling("random", 2, '[pmm]\ndist = "uniform"\nspread = 0.1\nmode = "relative"'),
    )
    old = plan.spec.model_dump(mode="json", exclude={"path", "sensors", "navigation"})
    digest = hashlib.sha256(json.dumps([old, plan.content], sort_keys=True).encode()).hexdigest()
    assert plan.spec_hash() == digest[:24]


def test_a_list_splits_the_unit_interval_into_equal_parts_one_per_value():
    """A list of K values takes value j for u in [j/K, (j+1)/K): a random or Latin
    hypercube sample gives each value its share; u = 1 (a grid's end) the last."""
    plan = AxisPlan("x", "x", ("x",), Axis(values=["a", "b", "c", "d"]))
    u = np.array([0.0, 0.2499, 0.25, 0.4999, 0.5, 0.7499, 0.75, 0.9999, 1.0])
    assert plan.values(u) == ["a", "a", "b", "b", "c", "c", "d", "d", "d"]
    counts = {v: plan.values(np.random.default_rng(1).random(4000)).count(v) for v in "abcd"}
    assert all(abs(c - 1000) < 100 for c in counts.values()), counts
    numbers = AxisPlan("n", "n", ("n",), Axis(values=[1, 2.5]))
    assert numbers.values(np.array([0.0, 0.49, 0.5, 1.0])) == [1.0, 1.0, 2.5, 2.5]
    assert numbers.support() == (1.0, 2.5)
