"""`[checks]`: the clearance margins that `auvsim check` holds a run to (sim/run/checks.py)."""

from __future__ import annotations

from pathlib import Path
from typing import Any, Protocol

from sim.errors import InputError
from sim.run.sections.base import TIME_SLACK_S, Finite, NonNegative, Section, Table
from sim.run.sections.run import RunSection
from sim.world.tank import Tank


class ChecksSection(Table):
    """Clearance margins for `auvsim check` (m), from the hull geometry to each basin geom:
    it fails when a clearance falls below its margin. The surface clearance is positive when
    the hull is fully below the surface; `surface_m` unset means the surface is not checked,
    and it applies from `surface_from_s` on (a run that starts awash, as Table 1's does)."""

    wall_m: NonNegative = 0.0
    floor_m: NonNegative = 0.0
    surface_m: Finite | None = None
    surface_from_s: NonNegative = 0.0


class Reads(Protocol):
    """What `check` reads of the scenario (sim/run/scenario.py::Scenario, which composes the
    sections and so is not imported here)."""

    checks: ChecksSection
    run: RunSection


def check(sc: Reads, path: Path, tank: Tank) -> None:
    """The surface margin applies from a time within the run."""
    if sc.checks.surface_from_s > sc.run.duration_s + TIME_SLACK_S:
        raise InputError(path, "checks.surface_from_s", "is after the run ends")


def past_end(
    own: Any, merged: Any, duration_s: float, where: str, name: str = "checks"
) -> tuple[Any, list[str]]:
    """An inherited surface margin (the variant's own file does not set `surface_from_s`)
    that would apply only after a shortened run's end is left out, and said."""
    own = own if isinstance(own, dict) else {}
    start = merged.get("surface_from_s") if isinstance(merged, dict) else None
    if not (isinstance(start, int | float) and start > duration_s + TIME_SLACK_S):
        return merged, []
    if "surface_from_s" in own:
        return merged, []
    kept = {k: v for k, v in merged.items() if k not in ("surface_m", "surface_from_s")}
    return kept, [
        f"checks.surface_m (from {where}): it applies from {start:g} s, after the run's end"
    ]


SECTION = Section("checks", ChecksSection, ChecksSection(), check=check, past_end=past_end)
