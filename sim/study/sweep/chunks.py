"""One chunk of a sweep's runs, evaluated as one batch: what a worker process runs.

A `Chunk` carries the base scenario's content and its runs' overrides, so a worker needs only
the package, not the sweep's files. `run_chunk` returns each run's outputs: every paper
check's value, pass and normalised margin, the minimum clearance to each wall, the floor and
the surface, the contact count, the saturation times and the status. This module imports
only what running needs (no sampling), so that workers start quickly.
"""

from __future__ import annotations

import math
import threading
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from sim.errors import InputError
from sim.events import Contact
from sim.run.paper_checks import normalised_margin, saturation_mask
from sim.run.result import RunResult
from sim.run.runner import run_batch
from sim.run.scenario import Scenario, deep_merge, parse_scenario
from sim.world.tank import SURFACE, WORLD_GEOMS

# Runs of a MuJoCo process share its control callback: one batch at a time per process.
_RUN_LOCK = threading.Lock()
# A navigating run's columns (`navigation.<name>`, m): where it thought it was against where it
# was (sim/run/records.py::NavigationRecord).
NAVIGATION_OUTPUTS = ("max_error_m", "final_error_m")


@dataclass(frozen=True)
class Chunk:
    """Runs evaluated as one batch: the base's content and each run's (index, name,
    overrides). Self-contained, so a worker needs only the package."""

    content: dict[str, Any]
    folder: str
    runs: tuple[tuple[int, str, dict[str, Any]], ...]


def run_scenario_of(
    content: dict[str, Any], folder: str, name: str, over: dict[str, Any]
) -> Scenario:
    """A run's scenario: the base's content merged with its overrides, parsed as the
    scenario file that `extends` the base with them would be."""
    return parse_scenario(
        deep_merge(content, {**over, "name": name}), Path(folder) / f"{name}.toml"
    )


def run_chunk(chunk: Chunk) -> list[dict[str, Any]]:
    """Run a chunk as one batch; each run's outputs, in the chunk's order. A run that cannot
    be built (its perturbed start through a wall, say) is a row with status `invalid`; the
    others are run one by one then."""
    with _RUN_LOCK:
        scenarios = [run_scenario_of(chunk.content, chunk.folder, n, o) for _, n, o in chunk.runs]
        try:
            return [run_outputs(r) for r in run_batch(scenarios)]
        except InputError:
            pass
        out = []
        for sc in scenarios:
            try:
                out.append(run_outputs(run_batch([sc])[0]))
            except InputError as exc:
                out.append(invalid_outputs(sc, str(exc)))
        return out


def run_outputs(result: RunResult) -> dict[str, Any]:
    """One run's output columns (see `SweepPlan.schema`)."""
    sc = result.scenario
    t = result.column("t")
    row: dict[str, Any] = {
        "status": result.status,
        "message": result.message,
        "steps": int(result.steps),
        "t_end_s": float(t[-1]),
    }
    measured = {c["id"]: c for c in result.paper_checks or []}
    for chk in sc.paper_checks:
        c = measured[chk.id]
        value = c["measured"]
        row[f"check.{chk.id}.measured"] = math.nan if value is None else float(value)
        row[f"check.{chk.id}.pass"] = bool(c["pass"])
        row[f"check.{chk.id}.margin"] = normalised_margin(chk, value)
    report = result.clearance
    for g in list(WORLD_GEOMS) if sc.basin.is_basin else [SURFACE]:
        try:
            row[f"clearance.{g}.min_m"] = float(report.clearance(g).min_m)
        except KeyError:  # a window that began after the run stopped
            row[f"clearance.{g}.min_m"] = math.nan
    row["clearance.passed"] = bool(report.passed)
    row["contacts"] = sum(1 for e in result.events if isinstance(e, Contact))
    # A row's propeller speeds hold until the next row: each saturated row but the last is
    # one control sample long.
    sat = saturation_mask(result)[:-1]
    dt = sc.run.control_dt_s
    row["saturated_s"] = float(sat.any(axis=1).sum() * dt)
    row["all_saturated_s"] = float(sat.all(axis=1).sum() * dt)
    nav = result.navigation
    if nav is not None:
        row["navigation.max_error_m"] = nav.max_error_m
        row["navigation.final_error_m"] = nav.final_error_m
    return row


def invalid_outputs(sc: Scenario, message: str) -> dict[str, Any]:
    """The outputs of a run that could not be built."""
    row: dict[str, Any] = {"status": "invalid", "message": message, "steps": 0}
    row["t_end_s"] = math.nan
    for chk in sc.paper_checks:
        row[f"check.{chk.id}.measured"] = math.nan
        row[f"check.{chk.id}.pass"] = False
        row[f"check.{chk.id}.margin"] = math.nan
    for g in list(WORLD_GEOMS) if sc.basin.is_basin else [SURFACE]:
        row[f"clearance.{g}.min_m"] = math.nan
    row.update({"clearance.passed": False, "contacts": 0})
    row.update({"saturated_s": math.nan, "all_saturated_s": math.nan})
    if sc.navigation is not None:
        row.update({f"navigation.{k}": math.nan for k in NAVIGATION_OUTPUTS})
    return row
