"""Sanity checks of a vehicle's files that are not errors (`auvsim vehicle describe`,
docs/vehicles.md "Describe a vehicle"): what a hand edit may get wrong while every key still
loads. Each finding is a `SanityFinding` naming the file and the key (or MJCF element) with the
measured numbers; a `warning` is something likely wrong, a `note` something a reader of the
numbers must know. None of them stops a run.

- `buoyancy` (warning): the displaced volume the force law uses (B = rho g V) against m / rho,
  beyond `VOLUME_RTOL`: the vehicle is that much heavy or light in the water.
- `hull_volume` (warning): the MJCF's displacement hull against that displaced volume, beyond
  `VOLUME_RTOL`. The displacement hull is the paper's family's `hull` capsule (its visual and
  collision geometry at once), or a `fossen` vehicle's ellipsoids (a slender hull is drawn as
  the spheroid its mass and added mass are of). A `fossen` vehicle with no ellipsoid is an
  open frame (the BlueROV2 Heavy: panels, a tube, foam, and a collision capsule that encloses
  the frame): its geoms bound the vehicle, they do not displace its water, so only the stated
  volume is compared (the `buoyancy` check: the Heavy's 0.98 N).
- `unused_site` (warning): a site of the vehicle body that an MJCF actuator acts at, or that is
  named like an actuator (`ACTUATOR_WORDS`), which the force law does not use: a `fossen`
  vehicle's law uses the sites its thrusters, fins and propellers name; the paper's law its
  four thrusters' sites. An added or renamed thruster site is otherwise silently ignored.
- `lever_arms` (note, the paper's law only): eq. (10) gives each thruster's pitch and yaw
  moments from its coefficients, so the thruster sites' positions place the thrust but are not
  lever arms (sim/dynamics/hydro.py::thruster_site_wrenches adds the couple that makes the
  moment the paper's).
"""

from __future__ import annotations

import math
import re
from collections.abc import Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import mujoco

from sim.world import frames
from sim.world.vehicle_model import HULL_GEOM, vehicle_body

# Volumes agree within this fraction of m / rho (decision: 1 %. The shipped vehicles sit inside
# it for stated reasons: DUSAUV's capsule is 0.38 % under m / rho (a capsule approximating the
# hull), the Heavy's stated volume 0.74 % under (von Benzon's V: 0.98 N heavy, an ROV trimmed
# near neutral), the REMUS's spheroid is m / rho exactly; an edit of one hull dimension by 1 %
# moves a capsule's or spheroid's volume by 1-2 %, and a 1 % error in B is a force of 1 % of
# the weight that a depth controller must hold for the whole run.)
VOLUME_RTOL = 0.01
# A site named with one of these words is an actuator's (decision: the words the shipped
# MJCFs and Fossen's vehicles name actuators with); matched case-insensitively as a word part.
ACTUATOR_WORDS = ("thruster", "propeller", "prop", "fin", "rudder", "plane", "elevator", "motor")
_ACTUATOR_NAME = re.compile("|".join(ACTUATOR_WORDS), re.IGNORECASE)
WARNING = "warning"
NOTE = "note"


@dataclass(frozen=True)
class SanityFinding:
    """One finding: its `kind`, `severity` (`warning` or `note`), the `file` and `key` (a
    vehicle-file key such as `rigid_body.volume`, or an MJCF element such as `site
    thruster_9`) it is about, a one-line `message` with every number's unit, and `values`
    (each key with its unit's suffix)."""

    kind: str
    severity: str
    file: Path
    key: str
    message: str
    values: dict[str, Any] = field(default_factory=dict)

    def line(self) -> str:
        """`warning: FILE: KEY: message`, as describe prints it."""
        return f"{self.severity}: {self.file}: {self.key}: {self.message}"

    def as_dict(self) -> dict[str, Any]:
        return {
            "kind": self.kind,
            "severity": self.severity,
            "file": str(self.file),
            "key": self.key,
            "message": self.message,
            **self.values,
        }

    def as_run_warning(self) -> dict[str, Any]:
        """The finding in the form of a run's warnings (sim/run/records.py::warning: `kind`,
        `message`, `t_s`, `position_m`, then its values): kind `vehicle_<kind>`, at no time and
        no place."""
        return {
            "kind": f"vehicle_{self.kind}",
            "message": f"{self.file}: {self.key}: {self.message}",
            "t_s": None,
            "position_m": None,
            "file": str(self.file),
            "key": self.key,
            **self.values,
        }


@dataclass(frozen=True)
class SanityReport:
    """The volumes compared (m^3) and the findings, warnings before notes."""

    m_over_rho_m3: float
    displaced_m3: float
    hull_geoms: tuple[str, ...]
    hull_m3: float | None
    findings: tuple[SanityFinding, ...]

    @property
    def warnings(self) -> tuple[SanityFinding, ...]:
        return tuple(f for f in self.findings if f.severity == WARNING)

    def volumes_json(self) -> dict[str, Any]:
        return {
            "m_over_rho_m3": self.m_over_rho_m3,
            "displaced_m3": self.displaced_m3,
            "hull_geoms": list(self.hull_geoms),
            "hull_m3": self.hull_m3,
            "rtol": VOLUME_RTOL,
        }


def geom_volume(model: mujoco.MjModel, g: int) -> float:
    """The volume (m^3) of a compiled model's geom `g` from its type and sizes; NaN for a
    type without one (a plane, a mesh)."""
    s = model.geom_size[g]
    t = int(model.geom_type[g])
    G = mujoco.mjtGeom
    if t == int(G.mjGEOM_SPHERE):
        return 4.0 / 3.0 * math.pi * s[0] ** 3
    if t == int(G.mjGEOM_CAPSULE):  # a cylinder of half-length s[1] and two half spheres
        return math.pi * s[0] ** 2 * 2.0 * s[1] + 4.0 / 3.0 * math.pi * s[0] ** 3
    if t == int(G.mjGEOM_ELLIPSOID):
        return 4.0 / 3.0 * math.pi * s[0] * s[1] * s[2]
    if t == int(G.mjGEOM_CYLINDER):
        return math.pi * s[0] ** 2 * 2.0 * s[1]
    if t == int(G.mjGEOM_BOX):
        return 8.0 * s[0] * s[1] * s[2]
    return math.nan


def _displacement_geoms(model: mujoco.MjModel, body: int, paper: bool) -> list[int]:
    """The geoms whose volume is the hull's (see the module's docstring)."""
    ids = [g for g in range(model.ngeom) if int(model.geom_bodyid[g]) == body]
    if paper:
        return [g for g in ids if model.geom(g).name == HULL_GEOM]
    return [g for g in ids if int(model.geom_type[g]) == int(mujoco.mjtGeom.mjGEOM_ELLIPSOID)]


def _percent(a: float, b: float) -> float:
    return 100.0 * (a - b) / b


def check_vehicle(
    *,
    paper: bool,
    path: Path,
    mjcf_path: Path,
    mass_kg: float,
    rho: float,
    g: float,
    displaced_m3: float,
    volume_key: str,
    used_sites: Sequence[str],
) -> SanityReport:
    """The checks of one vehicle: `paper` for the paper's law (else the `fossen` family),
    its vehicle file `path` and MJCF, m (kg), the water's rho (kg/m^3), g (m/s^2), the
    displaced volume its law uses (m^3, B / (rho g)) and the vehicle-file key that sets it,
    and the MJCF sites its force law uses."""
    model = mujoco.MjModel.from_xml_path(str(mjcf_path))
    body = vehicle_body(model)
    findings: list[SanityFinding] = []
    m_over_rho = mass_kg / rho

    # Buoyancy: W - B = rho g (m / rho - V).
    off = _percent(displaced_m3, m_over_rho)
    if abs(displaced_m3 - m_over_rho) > VOLUME_RTOL * m_over_rho:
        net = rho * g * (m_over_rho - displaced_m3)
        findings.append(
            SanityFinding(
                "buoyancy",
                WARNING,
                path,
                volume_key,
                f"the displaced volume {displaced_m3:.6g} m^3 is {off:+.3g} % off m / rho = "
                f"{mass_kg:.6g} kg / {rho:.6g} kg/m^3 = {m_over_rho:.6g} m^3 (W - B = "
                f"{net:+.4g} N), beyond {100 * VOLUME_RTOL:g} %",
                {
                    "displaced_m3": displaced_m3,
                    "m_over_rho_m3": m_over_rho,
                    "off_frac": off / 100.0,
                    "net_weight_N": net,
                },
            )
        )

    hull = _displacement_geoms(model, body, paper)
    hull_names = tuple(model.geom(h).name or f"geom {h}" for h in hull)
    hull_m3 = float(sum(geom_volume(model, h) for h in hull)) if hull else None
    if hull_m3 is not None:
        off = _percent(hull_m3, displaced_m3)
        if abs(hull_m3 - displaced_m3) > VOLUME_RTOL * m_over_rho:
            findings.append(
                SanityFinding(
                    "hull_volume",
                    WARNING,
                    mjcf_path,
                    "geom " + " + ".join(hull_names),
                    f"the hull's volume {hull_m3:.6g} m^3 is {off:+.3g} % off the displaced "
                    f"volume {displaced_m3:.6g} m^3 ({path.name} {volume_key}), beyond "
                    f"{100 * VOLUME_RTOL:g} % of m / rho",
                    {"hull_m3": hull_m3, "displaced_m3": displaced_m3, "off_frac": off / 100.0},
                )
            )

    used = set(used_sites)
    acting = {
        int(model.actuator_trnid[i, 0]): model.actuator(i).name
        for i in range(model.nu)
        if int(model.actuator_trntype[i]) == int(mujoco.mjtTrn.mjTRN_SITE)
    }
    for s in range(model.nsite):
        name = model.site(s).name
        if int(model.site_bodyid[s]) != body or name in used:
            continue
        if s not in acting and not _ACTUATOR_NAME.search(name):
            continue
        pos = frames.FLIP * model.site_pos[s]
        why = f"actuator {acting[s]!r} acts at it" if s in acting else "named as an actuator"
        findings.append(
            SanityFinding(
                "unused_site",
                WARNING,
                mjcf_path,
                f"site {name}",
                f"at ({pos[0]:.4g}, {pos[1]:.4g}, {pos[2]:.4g}) m (body FRD), {why}, is not "
                f"one of the force law's sites ({', '.join(used_sites)}): the law ignores it",
                {"site": name, "position_m": (pos + 0.0).tolist(), "actuator": acting.get(s)},
            )
        )

    if paper:
        ids = [model.site(n).id for n in used_sites]
        findings.append(
            SanityFinding(
                "lever_arms",
                NOTE,
                mjcf_path,
                "sites " + ", ".join(used_sites),
                "the paper's law takes each thruster's pitch and yaw moments from its "
                "coefficients (eq. 10), not from these positions: the sites place the thrust, "
                "they are not lever arms (moving one changes no moment; T's moment rows below "
                "are the layout's)",
                {"positions_m": (frames.FLIP * model.site_pos[ids] + 0.0).tolist()},
            )
        )
    return SanityReport(
        m_over_rho_m3=m_over_rho,
        displaced_m3=displaced_m3,
        hull_geoms=hull_names,
        hull_m3=hull_m3,
        findings=tuple(sorted(findings, key=lambda f: f.severity != WARNING)),
    )


def report_text(report: SanityReport) -> list[str]:
    """The lines describe prints: the volumes compared, then each finding."""
    hull = (
        f"hull ({' + '.join(report.hull_geoms)}) {report.hull_m3:.6g} m^3"
        if report.hull_m3 is not None
        else "no displacement hull in the MJCF (an open frame: its stated volume is compared)"
    )
    lines = [
        f"  volume: m / rho {report.m_over_rho_m3:.6g} m^3, displaced (B / rho g) "
        f"{report.displaced_m3:.6g} m^3, {hull}; tolerance {100 * VOLUME_RTOL:g} % of m / rho",
    ]
    if not report.warnings:
        lines.append("  sanity: no warnings")
    lines += [f"  {f.line()}" for f in report.findings]
    return lines
