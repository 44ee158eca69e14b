"""`auvsim vehicle describe` (sim/cli/vehicle.py): the description printed and written; a
vehicle that is not there or whose data is bad is exit 2 with one line naming the key, and
nothing written; a sanity warning is printed and written, exit 0."""

from __future__ import annotations

import json
import shutil

import pytest

from sim.cli import main
from tests.conftest import ROOT

HEAVY = ROOT / "models" / "bluerov2_heavy"


def _heavy_copy(tmp_path, old: str, new: str):
    folder = tmp_path / "heavy"
    shutil.copytree(HEAVY, folder)
    toml = folder / "vehicle.toml"
    text = toml.read_text(encoding="utf-8")
    assert old in text
    toml.write_text(text.replace(old, new, 1), encoding="utf-8")
    return folder


@pytest.mark.parametrize(
    ("key", "edit"),
    [
        ("MODEL", None),
        ("thrusters[0].site", ('site = "thruster_1"', 'site = "thruster_9"')),
        ("thrusters[0].axis", ("axis = { value = [0.7071067811865476", "axis = { value = [0.8")),
    ],
    ids=["unknown", "missing-site", "not-unit-axis"],
)
def test_bad_vehicle_data_is_exit_2_naming_the_key_nothing_written(tmp_path, capsys, key, edit):
    model = str(tmp_path / "nowhere") if edit is None else str(_heavy_copy(tmp_path, *edit))
    out = tmp_path / "out.json"
    assert main(["vehicle", "describe", model, "--json", str(out)]) == 2
    err = capsys.readouterr().err
    assert f": {key}" in err and len(err.strip().splitlines()) == 1, err
    assert not out.exists()


def test_the_description_is_printed_and_written(tmp_path, capsys):
    out = tmp_path / "heavy.json"
    assert main(["vehicle", "describe", "bluerov2_heavy", "--json", str(out)]) == 0
    text = capsys.readouterr().out
    assert "rank 6" in text and "BlueROV2 Heavy" in text
    data = json.loads(out.read_text(encoding="utf-8"))
    assert len(data["thrusters"]) == 8
    assert main(["vehicle", "describe", "dusauv", "--json", str(tmp_path / "v.txt")]) == 2
    assert "--json: must end in .json" in capsys.readouterr().err


def test_a_sanity_warning_is_printed_and_written_exit_0(tmp_path, capsys):
    """The Heavy's volume edited to 0.0145 m^3: 7.41 % over m / rho = 0.0135 m^3, W - B =
    -9.82 N (light), one warning line naming vehicle.toml and rigid_body.volume."""
    folder = _heavy_copy(tmp_path, "value = 0.0134,", "value = 0.0145,")
    out = tmp_path / "heavy.json"
    assert main(["vehicle", "describe", str(folder), "--json", str(out)]) == 0
    lines = [x for x in capsys.readouterr().out.splitlines() if "warning:" in x]
    assert len(lines) == 1
    assert f"warning: {folder / 'vehicle.toml'}: rigid_body.volume: " in lines[0]
    assert "+7.41 %" in lines[0] and "-9.82 N" in lines[0]
    (w,) = json.loads(out.read_text(encoding="utf-8"))["warnings"]
    assert w["kind"] == "buoyancy" and w["file"] == str(folder / "vehicle.toml")
    assert w["net_weight_N"] == pytest.approx(-1000.0 * 9.82 * 0.001, rel=1e-9)
