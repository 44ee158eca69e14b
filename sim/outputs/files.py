"""A run's files: `trajectory.csv`, `summary.json` and the Rerun recording, written atomically
(through `sim.outputs.atomic`, the project's one atomic writer), and read back.

Units in summary.json (README, "Units"): every number names its unit in its key's suffix
(`t_s`, `min_m`, `u_mps`, `phi_rad`, `n1_rps`, `saturated_frac`); an object whose values
share one unit that depends on the entry (a paper check) says it in its `unit` key, which
applies to its unsuffixed numbers (`measured`, `limit`, `range`, `target`). Coefficients
keep their files' names, with their units in `parameters.units` (and `surface_effects.units`)
under the same dotted names as their provenance. Counts (`steps`, `rows`, `count`, `index`)
and dimensionless values (`uT1`, `kT1`, `B_frac`) have no suffix.

A vehicle of named actuators (fins and propellers: the REMUS 100) has its actuators' columns
in `final_state` with their units from the vehicle (`delta_rudder_rad`, `n_propeller_rps`), and
an `actuators` list: each one's name, kind, column, site, place and axis, and its limits in its
`unit`.

A run of a scenario with overrides (`auvsim run --set KEY=VALUE`, `--duration S`, the API's
`overrides=`) records them under `overrides`: the merged table as given (`{"run":
{"duration_s": 5}}`); a run without has no such key.
"""

from __future__ import annotations

import io
import json
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from sim.dynamics.fossen_data import FAMILY as FOSSEN
from sim.dynamics.fossen_data import FossenVehicle
from sim.errors import InputError
from sim.outputs.atomic import atomic_target, check_target
from sim.outputs.kinds import (  # a run directory's names (re-exported for the CLI, tests)
    RRD_NAME,
    SUMMARY_NAME,
    TRAJECTORY_NAME,
    is_run_directory,
)
from sim.outputs.recording import is_recording_file, write_recording
from sim.run.records import Record
from sim.run.result import UNIT_SUFFIXES, RunResult, key_with_unit
from sim.run.scenario import Scenario
from sim.run.vehicle_files import vehicle_files
from sim.run.warnings import run_warnings
from sim.tomlfile import read_toml
from sim.world.vehicle_description import JSON_SCHEMA as VEHICLE_JSON_SCHEMA
from sim.world.vehicle_description import fossen_description

# Enough digits that the CSV reproduces the simulation to well below the test tolerances.
CSV_FLOAT_FORMAT = "%.12g"
# Where `auvsim run` writes by default: out/<scenario name>.
DEFAULT_OUT = Path("out")


# summary.json's key of the overrides a run was given.
OVERRIDES_KEY = "overrides"


@dataclass(frozen=True)
class OverridesRecord(Record):
    """The overrides a run's scenario was given (a table as a variant file holds it)."""

    table: dict[str, Any]

    def as_json(self) -> dict[str, Any]:
        return self.table


def with_overrides_recorded(result: RunResult, overrides: dict[str, Any]) -> RunResult:
    """`result` with `overrides` among its records, so that summary.json says what the run's
    scenario was given beyond its file; nothing changes without overrides."""
    if overrides:
        result.records = {**result.records, OVERRIDES_KEY: OverridesRecord(dict(overrides))}
    return result


def check_run_targets(out_dir: str | Path, rrd: str | Path | None = None) -> None:
    """Before a run: `InputError` naming `--out` (or `--rrd`) if the run directory (or the
    recording) cannot be written or something else is in its way (sim.outputs.atomic)."""
    check_target(
        out_dir, directory=True, option="--out", replaceable=is_run_directory, what="run directory"
    )
    if rrd is not None:
        check_recording_target(rrd)


# The first line of an MJCF `auvsim export-mjcf` wrote: what an export may replace.
EXPORT_ORIGIN = "Written by `auvsim export-mjcf`: a scenario's scene for plain MuJoCo."


def is_exported_mjcf(path: Path) -> bool:
    """A file that `auvsim export-mjcf` wrote (its header's first line)."""
    try:
        with Path(path).open("rb") as f:
            head = f.read(200)
    except OSError:
        return False
    return head.startswith(b"<!--\n  " + EXPORT_ORIGIN.encode())


def check_export_target(path: str | Path) -> Path:
    """`path` if an exported MJCF may be written there (a `.xml` file that does not exist
    or is a previous export), else `InputError` naming `--out`."""
    path = Path(path)
    if path.suffix != ".xml":
        raise InputError(path, "--out", "must end in .xml")
    return check_target(path, option="--out", replaceable=is_exported_mjcf, what="exported MJCF")


def is_vehicle_json(path: Path) -> bool:
    """A file that `auvsim vehicle describe --json` wrote (its schema key first)."""
    try:
        with Path(path).open("rb") as f:
            head = f.read(200)
    except OSError:
        return False
    return head.startswith(b'{\n  "schema": "' + VEHICLE_JSON_SCHEMA.encode() + b'"')


def check_vehicle_json_target(path: str | Path) -> Path:
    """`path` if a vehicle description may be written there (a `.json` file that does not
    exist or is a previous one), else `InputError` naming `--json`."""
    path = Path(path)
    if path.suffix != ".json":
        raise InputError(path, "--json", "must end in .json")
    return check_target(
        path, option="--json", replaceable=is_vehicle_json, what="vehicle description"
    )


def write_vehicle_json(content: dict[str, Any], path: str | Path) -> Path:
    """Write a vehicle's description (`VehicleDescription.as_json()`) atomically to `path`."""
    path = check_vehicle_json_target(path)
    text = json.dumps(content, indent=2, allow_nan=False) + "\n"
    with atomic_target(
        path, option="--json", replaceable=is_vehicle_json, what="vehicle description"
    ) as tmp:
        tmp.write_text(text, encoding="utf-8")
    return path


def check_recording_target(path: str | Path) -> Path:
    path = Path(path)
    if path.suffix != ".rrd":
        raise InputError(path, "--rrd", "must end in .rrd (the viewer tells files by extension)")
    return check_target(path, option="--rrd", replaceable=is_recording_file, what="Rerun recording")


def default_out_dir(name: str, source: str | Path | None, *, key: str = "name") -> Path:
    """`out/<name>`, which must lie inside `out/`: a name such as `..` or `.` would place the
    outputs elsewhere (`out/..` is the current directory), so it is bad input naming the
    file's `key` (the scenario's or the sweep's `name`)."""
    candidate = DEFAULT_OUT / name
    inside = candidate.resolve().parent == DEFAULT_OUT.resolve()
    if name in (".", "..") or not inside or candidate.name != name:
        raise InputError(
            source,
            key,
            f"{name!r} would place the outputs outside out/; name it with letters, digits, "
            "'_', '-' or '.' (not '.' or '..'), or give --out",
        )
    return candidate


def default_run_dir(scenario: Scenario) -> Path:
    """`out/<scenario name>` (`default_out_dir`)."""
    return default_out_dir(scenario.name, scenario.path)


def write_atomically(
    out_dir: Path,
    writers: dict[str, Callable[[Path], None]],
    *,
    option: str | None = "--out",
    replaceable: Callable[[Path], bool] = is_run_directory,
    what: str = "run directory",
) -> Path:
    """Call each `writers[name](path)` inside a temporary sibling directory, then put it at
    `out_dir` (created if needed), replacing a previous output there whole. On any error
    nothing is left behind."""
    with atomic_target(
        out_dir, directory=True, option=option, replaceable=replaceable, what=what
    ) as tmp:
        for name, write in writers.items():
            write(tmp / name)
    return Path(out_dir)


def trajectory_csv(columns: tuple[str, ...], table: np.ndarray) -> str:
    """The trajectory as CSV text: a header row, then one row per control sample."""
    buf = io.StringIO()
    buf.write(",".join(columns) + "\n")
    if table.size:
        np.savetxt(buf, table, delimiter=",", fmt=CSV_FLOAT_FORMAT)
    return buf.getvalue()


def read_trajectory(path: str | Path) -> dict[str, np.ndarray]:
    """Read a trajectory.csv back as {column: values}."""
    path = Path(path)
    with path.open(encoding="utf-8") as f:
        header = f.readline().strip().split(",")
    data = np.loadtxt(path, delimiter=",", skiprows=1, ndmin=2)
    return {name: data[:, i] for i, name in enumerate(header)}


# Keys of the clearance report and the events that hold NED positions (m): summary.json
# writes them with the unit's suffix, like every other value.
_POSITION_KEYS = ("position", "vehicle_position", "hull_point", "geom_point")


def with_units(value: Any) -> Any:
    """`value` (dicts and lists, as JSON) with the position keys suffixed `_m`."""
    if isinstance(value, dict):
        return {(f"{k}_m" if k in _POSITION_KEYS else k): with_units(v) for k, v in value.items()}
    if isinstance(value, list):
        return [with_units(v) for v in value]
    return value


def entry_units(path: str | Path) -> dict[str, str]:
    """`{"section.key": unit}` of a `{value, unit, source}` data file (the coefficients, the
    surface-effects parameters), named as their provenance is; {} if the file has none."""
    units: dict[str, str] = {}

    def walk(table: Any, where: str) -> None:
        if not isinstance(table, dict):
            return
        if {"value", "unit", "source"} <= set(table) and isinstance(table["unit"], str):
            units[where] = table["unit"]
            return
        for key, sub in table.items():
            walk(sub, f"{where}.{key}" if where else str(key))

    try:
        walk(read_toml(path), "")
    except InputError:
        return {}
    return units


def _parameters(result: RunResult) -> dict[str, Any]:
    """The vehicle's files, its values with their provenance and units, and the run's
    settings. A `fossen` vehicle's values are the dynamics its description re-derives
    (`auvsim vehicle describe --json`: M_RB, M_A, the damping, W, B, r_G, r_B, the thrusters)
    with the coefficient set it was loaded with."""
    v = result.vehicle
    if isinstance(v, FossenVehicle):
        return {
            "vehicle_file": str(v.path),
            "model_file": str(v.mjcf_path),
            "family": FOSSEN,
            "coefficient_set": v.spread_used,
            "values": fossen_description(v).as_json(),
            "provenance": v.provenance,
            "units": entry_units(v.path),
            "run": result.scenario.run.model_dump(mode="json"),
        }
    return {
        "vehicle_file": str(v.path),
        "model_file": str(vehicle_files(result.scenario).mjcf),
        "values": v.params.model_dump(mode="json", by_alias=True),
        "provenance": v.provenance,
        "units": entry_units(v.path),
        "run": result.scenario.run.model_dump(mode="json"),
    }


def final_state_key(result: RunResult, column: str) -> str:
    """A trajectory column's key in summary.json's `final_state`: `key_with_unit`, but a named
    actuator's column (fins and propellers) takes its unit from the vehicle."""
    if result.named_actuators and column in result.actuator_columns:
        unit = result.actuator_units[result.actuator_columns.index(column)]
        return column + UNIT_SUFFIXES[unit]
    return key_with_unit(column, result.thrusters)


def actuators_json(result: RunResult) -> list[dict[str, Any]]:
    """A vehicle of named actuators' `actuators` in summary.json, in the model's order: each
    one's name, kind (thruster, fin or propeller), trajectory column, MJCF site, position and
    axis (body FRD; a fin's rotation axis, a propeller's or thruster's push), and its limits
    (`min`, `max`) in its `unit` (N, rad, rev/s)."""
    v = result.vehicle
    kinds = [
        *(("thruster", a) for a in v.thrusters),
        *(("fin", a) for a in v.fins),
        *(("propeller", a) for a in v.propellers),
    ]
    lo, hi = result.thruster_limits()
    return [
        {
            "name": a.name,
            "kind": kind,
            "column": column,
            "site": a.site,
            "position_m": [float(x) for x in a.position_m],
            "axis": [float(x) for x in a.axis],
            "unit": unit,
            "min": float(lo[i]),
            "max": float(hi[i]),
        }
        for i, ((kind, a), column, unit) in enumerate(
            zip(kinds, result.actuator_columns, result.actuator_units, strict=True)
        )
    ]


def summary(result: RunResult) -> dict[str, Any]:
    """The content of summary.json: the same scenario gives the same bytes."""
    # A column with no value at the last sample (NaN: an ALOS leg without a vertical law) is
    # null: JSON has no NaN.
    final = {
        final_state_key(result, c): float(x) if np.isfinite(x) else None
        for c, x in zip(result.columns, result.table[-1], strict=True)
    }
    out: dict[str, Any] = {
        "scenario": {
            "name": result.scenario.name,
            "file": result.scenario.path,
            "content": result.scenario.raw,
            **({"left_out": list(result.scenario.dropped)} if result.scenario.dropped else {}),
        },
        "status": result.status,
        "partial": result.partial,
        "physics": result.physics,
        "message": result.message,
        "parameters": _parameters(result),
        **({"actuators": actuators_json(result)} if result.named_actuators else {}),
        "final_state": final,
        "steps": result.steps,
        "rows": int(result.table.shape[0]),
        "warnings": run_warnings(result),
        "events": with_units([e.as_json() for e in result.events]),
    }
    if result.paper_checks is not None:
        out[result.scenario.given_as.get("paper_checks", "paper_checks")] = result.paper_checks
    out["clearance"] = with_units(result.clearance.as_dict())
    out["tank"] = result.tank.model_dump(mode="json")
    if result.surface_effects is not None:
        effects = result.surface_effects.as_json()
        effects["units"] = entry_units(effects["parameters_file"])
        out["surface_effects"] = effects
    if result.guidance is not None:
        out["guidance"] = result.guidance.as_json()
    if result.faults is not None:
        out["faults"] = result.faults.as_json()
    if result.sensors is not None:
        sensors = result.sensors.as_json()
        units = entry_units(sensors["parameters_file"])
        sensors["units"] = {k: u for k, u in units.items() if k not in result.sensors.hidden}
        out["sensors"] = sensors
    if result.navigation is not None:
        out["navigation"] = with_units(result.navigation.as_json())
    for key, record in result.records.items():
        out[key] = record.as_json()
    if result.designs:
        # Each design's digest: the same whether it was computed or read from the cache
        # (`auvsim run` prints which), so the bytes do not depend on it.
        out["designs"] = [p.as_json() for p in result.designs]
    # No wall time: it would change the bytes of every run (`auvsim run` prints it).
    return out


def write_outputs(
    result: RunResult,
    out_dir: str | Path,
    *,
    recording: bool = True,
    rrd: str | Path | None = None,
) -> Path:
    """Write trajectory.csv, summary.json and (with `recording`) the recording into `out_dir`,
    or the recording to `rrd` if given, atomically: all of them appear, or none, and a
    previous run directory there is replaced whole (sim.outputs.atomic's rules)."""
    csv_text = trajectory_csv(result.columns, result.table)
    summary_text = json.dumps(summary(result), indent=2, allow_nan=False) + "\n"
    writers: dict[str, Callable[[Path], None]] = {
        TRAJECTORY_NAME: lambda p: p.write_text(csv_text, encoding="utf-8"),
        SUMMARY_NAME: lambda p: p.write_text(summary_text, encoding="utf-8"),
    }
    check_run_targets(out_dir, rrd if recording else None)
    if recording and rrd is None:
        writers[RRD_NAME] = lambda p: write_recording(result, p)
        return write_atomically(Path(out_dir), writers)
    if not recording:
        return write_atomically(Path(out_dir), writers)
    # The recording elsewhere, in the same all-or-nothing: both are written to their
    # temporary siblings first; the run directory is published, then the recording.
    rrd_path = check_recording_target(rrd)
    with atomic_target(
        rrd_path, option="--rrd", replaceable=is_recording_file, what="Rerun recording"
    ) as tmp:
        try:
            write_recording(result, tmp)
        except OSError as exc:  # the recording's place, not the run directory's: name --rrd
            raise InputError(
                rrd_path, "--rrd", f"cannot be written: {exc.strerror or exc}"
            ) from None
        write_atomically(Path(out_dir), writers)
    return Path(out_dir)
