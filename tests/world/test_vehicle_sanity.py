"""Vehicle sanity checks (sim/world/vehicle_sanity.py): the shipped vehicles' volumes against
m / rho (no warning), and hand-edited copies (a volume changed, a hull resized, a thruster
site added or moved) warned of with the file, the key and the measured numbers."""

from __future__ import annotations

import math
import shutil
from pathlib import Path

import mujoco
import pytest

from sim.api import describe_vehicle
from sim.world.vehicle_description import vehicle_warnings
from sim.world.vehicle_sanity import VOLUME_RTOL, geom_volume
from tests.conftest import ROOT

MODELS = ROOT / "models"


def _copy(tmp_path: Path, name: str, file: str, old: str, new: str) -> Path:
    """A copy of models/<name>/ with the first `old` in `file` replaced by `new`."""
    folder = tmp_path / name
    shutil.copytree(MODELS / name, folder)
    target = folder / file
    text = target.read_text(encoding="utf-8")
    assert old in text
    target.write_text(text.replace(old, new, 1), encoding="utf-8")
    return folder


def _only(findings, kind):
    found = [f for f in findings if f.kind == kind]
    assert len(found) == 1, [f.line() for f in findings]
    return found[0]


def test_the_shipped_vehicles_volumes_against_m_over_rho():
    """REMUS: the spheroid 4/3 pi a b^2 (a = 0.8, b = 0.095 m) is m / rho to 1e-12; DUSAUV:
    the 2.5 m x 0.6 m capsule is 0.38 % under m / rho = 0.6528 m^3; the Heavy: an open frame,
    its stated 0.0134 m^3 is 0.74 % under m / rho = 0.0135 m^3 (W - B = 0.982 N). None warns."""
    remus = describe_vehicle("remus100").sanity
    assert remus.hull_geoms == ("spheroid",)
    assert remus.hull_m3 == pytest.approx(4.0 / 3.0 * math.pi * 0.8 * 0.095**2, rel=1e-12)
    assert remus.hull_m3 == pytest.approx(remus.m_over_rho_m3, rel=1e-12)
    dusauv = describe_vehicle("dusauv").sanity
    assert dusauv.hull_geoms == ("hull",)
    capsule = math.pi * 0.3**2 * 1.9 + 4.0 / 3.0 * math.pi * 0.3**3
    assert dusauv.hull_m3 == pytest.approx(capsule, rel=1e-12)
    assert dusauv.m_over_rho_m3 == pytest.approx(652.8 / 1000.0, rel=1e-12)
    assert (dusauv.hull_m3 / dusauv.m_over_rho_m3 - 1.0) == pytest.approx(-0.003815, abs=1e-6)
    heavy = describe_vehicle("bluerov2_heavy").sanity
    assert heavy.hull_m3 is None and heavy.hull_geoms == ()
    assert heavy.displaced_m3 == pytest.approx(0.0134, rel=1e-12)
    assert heavy.displaced_m3 / heavy.m_over_rho_m3 - 1.0 == pytest.approx(-0.0074074, abs=1e-6)
    for name in ("remus100", "dusauv", "bluerov2_heavy"):
        assert describe_vehicle(name).sanity.warnings == ()
        assert vehicle_warnings(name) == []


def test_a_changed_volume_warns_naming_the_file_and_key(tmp_path):
    """The Heavy's volume 0.0134 -> 0.0120 m^3: 11.1 % under m / rho, W - B = rho g 0.0015 m^3
    = 14.73 N, in describe and in the run's form of a warning."""
    folder = _copy(tmp_path, "bluerov2_heavy", "vehicle.toml", "value = 0.0134,", "value = 0.0120,")
    w = _only(describe_vehicle(folder).sanity.findings, "buoyancy")
    assert w.severity == "warning" and w.file == folder / "vehicle.toml"
    assert w.key == "rigid_body.volume"
    assert w.values["off_frac"] == pytest.approx(0.0120 / 0.0135 - 1.0, rel=1e-12)
    assert w.values["net_weight_N"] == pytest.approx(1000.0 * 9.82 * 0.0015, rel=1e-9)
    assert "-11.1 %" in w.message and "+14.73 N" in w.message
    (run,) = vehicle_warnings(folder)
    assert run["kind"] == "vehicle_buoyancy" and run["t_s"] is None
    assert run["message"].startswith(f"{folder / 'vehicle.toml'}: rigid_body.volume: ")


def test_a_resized_hull_warns_with_its_volume(tmp_path):
    """DUSAUV's capsule radius 0.3 -> 0.31 m: pi r^2 1.9 + 4/3 pi r^3 = 0.69837 m^3, 7.0 %
    over; the REMUS's spheroid 0.095 -> 0.1 m across: (0.1 / 0.095)^2 - 1 = 10.8 % over."""
    dusauv = _copy(tmp_path, "dusauv", "dusauv.xml", 'size="0.3"', 'size="0.31"')
    w = _only(describe_vehicle(dusauv).sanity.findings, "hull_volume")
    assert w.file == dusauv / "dusauv.xml" and w.key == "geom hull"
    expected = math.pi * 0.31**2 * 1.9 + 4.0 / 3.0 * math.pi * 0.31**3
    assert w.values["hull_m3"] == pytest.approx(expected, rel=1e-12)
    assert w.values["off_frac"] == pytest.approx(expected / 0.6528 - 1.0, rel=1e-9)
    remus = _copy(
        tmp_path, "remus100", "remus100.xml", 'size="0.8 0.095 0.095"', 'size="0.8 0.1 0.1"'
    )
    w = _only(describe_vehicle(remus).sanity.findings, "hull_volume")
    assert w.key == "geom spheroid"
    assert w.values["off_frac"] == pytest.approx((0.1 / 0.095) ** 2 - 1.0, rel=1e-9)


def test_the_tolerance_is_the_boundary(tmp_path):
    """The Heavy's volume at 0.5 % and at 1.5 % of m / rho under: only the second warns."""
    inside = 0.0135 * (1.0 - 0.5 * VOLUME_RTOL)
    outside = 0.0135 * (1.0 - 1.5 * VOLUME_RTOL)
    for value, warns in ((inside, False), (outside, True)):
        folder = _copy(
            tmp_path / str(warns),
            "bluerov2_heavy",
            "vehicle.toml",
            "value = 0.0134,",
            f"value = {value!r},",
        )
        assert (len(vehicle_warnings(folder)) == 1) is warns


def test_an_added_thruster_site_warns_the_law_ignores_it(tmp_path):
    """A ninth thruster site with an actuator in the Heavy's MJCF, at FLU (0.1, 0.05, -0.02):
    warned of at FRD (0.1, -0.05, 0.02) m; a site named like no actuator ("light") is not."""
    site = (
        '<site name="thruster_9" class="thruster" pos="0.1 0.05 -0.02" zaxis="1 0 0"/>\n'
        '      <site name="light" pos="0.2 0 0" size="0.01"/>\n'
        '      <site name="thruster_1"'
    )
    folder = _copy(
        tmp_path, "bluerov2_heavy", "bluerov2_heavy.xml", '<site name="thruster_1"', site
    )
    xml = folder / "bluerov2_heavy.xml"
    text = xml.read_text(encoding="utf-8").replace(
        "  </actuator>",
        '    <general name="thruster_9" site="thruster_9" gainprm="0" ctrlrange="-1 1"/>\n'
        "  </actuator>",
    )
    xml.write_text(text, encoding="utf-8")
    w = _only(describe_vehicle(folder).sanity.findings, "unused_site")
    assert w.file == xml and w.key == "site thruster_9" and w.values["actuator"] == "thruster_9"
    assert w.values["position_m"] == pytest.approx([0.1, -0.05, 0.02], abs=1e-15)
    assert "thruster_8" in w.message


def test_dusauvs_sites_a_fifth_warned_of_a_moved_one_noted(tmp_path):
    """The paper's law: a fifth site named thruster_5 (no actuator) is warned of; thruster_1
    moved to FLU (-1.0, 0.3, 0.2) is in the lever-arm note at FRD (-1.0, -0.3, -0.2) m."""
    folder = _copy(
        tmp_path,
        "dusauv",
        "dusauv.xml",
        '<site name="thruster_1" class="thruster" pos="-1.2 0.2 0.2"/>',
        '<site name="thruster_1" class="thruster" pos="-1.0 0.3 0.2"/>\n'
        '      <site name="thruster_5" class="thruster" pos="-1.2 0 0"/>',
    )
    findings = describe_vehicle(folder).sanity.findings
    w = _only(findings, "unused_site")
    assert w.key == "site thruster_5" and w.values["actuator"] is None
    assert w.values["position_m"] == pytest.approx([-1.2, 0.0, 0.0], abs=1e-15)
    note = _only(findings, "lever_arms")
    assert note.severity == "note" and findings[-1] is note  # warnings first
    assert note.values["positions_m"][0] == pytest.approx([-1.0, -0.3, -0.2], abs=1e-15)
    assert note.values["positions_m"][3] == pytest.approx([-1.2, 0.2, 0.2], abs=1e-15)


def test_geom_volumes_in_closed_form():
    """Each solid's volume from its MuJoCo sizes (half sizes, a capsule's half-length)."""
    xml = """<mujoco><worldbody><body><freejoint/>
      <geom type="sphere" size="0.5"/><geom type="capsule" size="0.2 0.3"/>
      <geom type="ellipsoid" size="0.1 0.2 0.3"/><geom type="cylinder" size="0.2 0.4"/>
      <geom type="box" size="0.1 0.2 0.3"/></body></worldbody></mujoco>"""
    model = mujoco.MjModel.from_xml_string(xml)
    got = [geom_volume(model, g) for g in range(model.ngeom)]
    pi = math.pi
    expected = [
        4 / 3 * pi * 0.125,
        pi * 0.04 * 0.6 + 4 / 3 * pi * 0.008,
        4 / 3 * pi * 0.006,
        pi * 0.04 * 0.8,
        8 * 0.006,
    ]
    assert got == pytest.approx(expected, rel=1e-12)
