"""Paper-style figures from run directories: `plot_runs([dirs], out_dir)`.

Five figures (PNG, PDF or SVG), each overlaying every run given (the way Fig. 9-12 overlay the
tank test and the simulation), in the units the paper plots in: degrees, metres, m/s, rev/s,
heading from north in [0, 360).

| file | content | paper |
|---|---|---|
| control_outputs.png | speed, depth and heading, each with its command | Fig. 4, 9 |
| angular_velocities.png | p, q, r | Fig. 5, 10 |
| attitude.png | roll, pitch, heading | Fig. 11 |
| trajectory_3d.png | the path in the basin (3-D and plan view) | Fig. 6 |
| propeller_speeds.png | n1..nK with the saturation limits, one panel per thruster | Fig. 7, 12 |
| navigation.png | with [navigation] only: the error against its 2σ | (none) |

With [navigation] (x_hat, y_hat and their sigmas in the trajectory), the plan view also draws
the estimated trail beside the true one.

A run of thrusters told a thrust (the `fossen` family: the BlueROV2 Heavy) logs T1..TK (N)
in place of n1..nK: propeller_speeds.png then shows each thruster's thrust with its own limits
(summary.json's `parameters.values.thrusters`), and a run that holds a position (x_cmd, y_cmd)
shows north and east against their setpoints in place of the speed in control_outputs.png.
A run of named actuators (fins and propellers: the REMUS 100, columns delta_<fin> in rad and
n_<propeller> in rev/s) shows in propeller_speeds.png one panel per actuator, as many as its
summary.json's `actuators` lists: a fin's angle in degrees (as the attitude; the data stay in
radians), a propeller's speed in rev/s, each against its own limits.

A run directory needs `trajectory.csv` (its thrusters are its columns n1..nK or T1..TK); its
`summary.json` (written by `auvsim run`) gives the thrusters' limits, the basin, the waypoints,
the vehicle's model (where its thrusters sit, which names their panels) and the thruster
faults' onsets and detections (its `events`), drawn as vertical lines on every plot against
time. Runs with the same command
share one command line. Figures are written atomically, all or none, into a directory
that is replaced whole (sim.outputs.atomic).
"""

from __future__ import annotations

import json
import math
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
from matplotlib.axes import Axes
from matplotlib.backends.backend_agg import FigureCanvasAgg
from matplotlib.colors import to_rgb
from matplotlib.figure import Figure
from matplotlib.patches import Rectangle
from mpl_toolkits.mplot3d.art3d import Line3DCollection
from pydantic import ValidationError

from sim.dynamics.fossen_data import FAMILY as FOSSEN
from sim.dynamics.params import RANGES
from sim.dynamics.state import ANGULAR_VELOCITY, ATTITUDE, POSITION
from sim.dynamics.vehicle import load_vehicle
from sim.errors import InputError
from sim.outputs.angles import heading_deg as wrapped_heading_deg
from sim.outputs.atomic import check_target
from sim.outputs.files import read_trajectory, write_atomically
from sim.outputs.kinds import (  # a figure directory's names (re-exported)
    FIGURE_FORMATS,
    FIGURE_STEMS,
    NAVIGATION_FIGURE_STEM,
    is_figure_directory,
)
from sim.outputs.recording.layout import ACTUATOR_SYMBOLS, SHOWN_UNITS, shown_values
from sim.outputs.thruster_places import thruster_places
from sim.paths import MODELS_DIR
from sim.tomlfile import input_error_from
from sim.world.tank import Tank, is_basin, make_tank
from sim.world.vehicle_model import load_spec, thruster_sites

FORMATS = FIGURE_FORMATS
FIGURE_NAMES = tuple(f"{stem}.png" for stem in FIGURE_STEMS)
# Every figure has this size in pixels (width, height) at this resolution (`--dpi` scales it).
FIGURE_SIZE_PX = (1200, 900)
DPI = 100
# The farthest a plotted position may lie from the origin (m): a run reaches at most the
# runner's divergence speed (100 m/s) over the longest run (1e6 s), 1e8 m; matplotlib's 3-D
# projection fails on coordinates near 1e20.
MAX_COORDINATE_M = 1e9
# The columns the figures draw: the state's position, attitude, speed and angular velocities
# (sim/dynamics/state.py; v and w are not drawn), and what the first thruster did
# (`ACTUATOR_FAMILIES`: n1 or T1; the others are up to K, as many as the run's vehicle has:
# `propeller_columns`).
REQUIRED_COLUMNS = ("t", *POSITION, *ATTITUDE, "u", *ANGULAR_VELOCITY)
# What the thrusters did, by the trajectory's columns (sim/run/result.py): the propeller speeds
# n1..nK (rev/s) of the paper's family, or the thrusts T1..TK (N) of thrusters told a thrust.
ACTUATOR_FAMILIES = ("n", "T")
# The family of a run whose actuators are named (summary.json's `actuators`: fins and
# propellers, each in its own unit).
NAMED = "named"
# The vehicle the figures of runs without a summary.json are drawn for (its limits, and the
# places of its thrusters).
DEFAULT_VEHICLE = MODELS_DIR / "dusauv" / "dusauv.toml"
DEFAULT_MODEL = MODELS_DIR / "dusauv" / "dusauv.xml"
# The two propeller limits look different: n_max dashed red, n_min dash-dotted purple.
# A thrust's limits (T_max, T_min) look as the propeller speeds' do.
_N_MAX_STYLE: dict[str, Any] = {"color": "#c0392b", "linestyle": "--", "linewidth": 1.2}
_N_MIN_STYLE: dict[str, Any] = {"color": "#7d3c98", "linestyle": "-.", "linewidth": 1.2}
_WAYPOINT_STYLE: dict[str, Any] = {"color": "black", "marker": "x", "s": 60, "linewidths": 1.5}
_COMMAND_STYLE: dict[str, Any] = {"linestyle": "--", "linewidth": 1.2}
# A command several runs share is one line, in none of their colours.
_SHARED_COMMAND_COLOR = "0.25"
# A fault's onset and its detection (summary.json's `fault` and `fault_detected` events): dark
# vertical lines, solid and dotted, distinct from every run's colour and from the commands.
FAULT_EVENT_KINDS = ("fault", "fault_detected")
_FAULT_STYLE: dict[str, dict[str, Any]] = {
    "fault": {"color": "0.15", "linestyle": "-", "linewidth": 1.0},
    "fault_detected": {"color": "0.15", "linestyle": ":", "linewidth": 1.4},
}
_SURFACE_STYLE: dict[str, Any] = {"color": "#3a75c4", "linestyle": ":", "linewidth": 1.0}
# The 3-D view exaggerates depth until the water column is at least this fraction of the
# longest horizontal side, or a 3.5 m deep, 50 m long basin would be a flat plate.
_MIN_VERTICAL_FRACTION = 0.25
# mplot3d leaves a wide margin around a flat box; this fills the panel with it.
_ZOOM_3D = 1.35
# The 3-D path: thick, its run's colour darkened by up to this fraction at the basin's floor,
# its shadow on the floor and this many drop lines down to it (decision: enough to read the
# depth along a three-waypoint run, few enough not to hide the path).
_PATH_WIDTH = 2.5
_DEPTH_DARKENING = 0.65
_DROP_LINES = 12
_SHADOW_STYLE: dict[str, Any] = {"color": "0.7", "linewidth": 1.0}
_DROP_STYLE: dict[str, Any] = {"color": "0.75", "linewidth": 0.6, "linestyle": "-"}
# Seen from higher than mplot3d's default, the depth of the path reads against its shadow.
_ELEVATION_DEG = 30.0
_AZIMUTH_DEG = -120.0
# The estimated trail of a navigating run, beside its true one (the recording's colours differ;
# on the figure it keeps its run's colour, dashed).
_ESTIMATE_STYLE: dict[str, Any] = {"linestyle": "--", "linewidth": 1.2, "alpha": 0.9}
# A waypoint's number stands this far (points) from its mark, away from the nearest start or
# end marker, each direction at least this fraction of it.
_LABEL_OFFSET_PT = 9.0
_LABEL_MIN_COMPONENT = 0.5
# A marker nearer a waypoint than this fraction of the plan's longer side could cover its
# number (decision: 5%, 2.5 m of the 50 m basin, a number's size at the figure's scale).
_LABEL_NEAR_FRACTION = 0.05
# What a figure's two-decimal number shows as 0.00 is written as zero, never "-0.00".
_ZERO_BELOW = 5e-3
# Runs at one depth are shaded over at least this span (m), all in the shallowest shade.
_MIN_SHADED_SPAN_M = 1e-6


@dataclass(frozen=True)
class RunData:
    """One run directory: its trajectory columns and (if present) its summary."""

    path: Path
    label: str
    data: dict[str, np.ndarray]
    summary: dict[str, Any] | None


@dataclass(frozen=True)
class NamedActuator:
    """One named actuator of a run (summary.json's `actuators`): its name, kind (thruster,
    fin or propeller), trajectory column, unit and limits in that unit."""

    name: str
    kind: str
    column: str
    unit: str
    lo: float
    hi: float

    @property
    def shown_unit(self) -> str:
        """The unit its panel shows (a fin's angle in degrees: `SHOWN_UNITS`)."""
        return SHOWN_UNITS.get(self.unit, self.unit)


@dataclass(frozen=True)
class Context:
    """What the figures share: the thrusters' limits and the basin, and where they came from.

    `n_min` and `n_max` are the least and the greatest command of all the thrusters in the
    unit of `actuators`' columns: propeller speeds (rev/s, "n"), or thrusts (N, "T");
    `limits` (K, 2) each thruster's own (lo, hi) where they may differ (thrusters told a
    thrust), None where all share n_min and n_max."""

    n_min: float
    n_max: float
    tank: Any  # sim.world.tank.Tank or None
    source: str
    # Where each thruster sits (K, 3), body FRD, from the vehicle's model; None where the
    # model cannot be read (the panels are then named by number only).
    positions: np.ndarray | None = None
    actuators: str = "n"
    limits: np.ndarray | None = None
    # A run of named actuators (`actuators` NAMED): each of them, in the model's order.
    named: tuple[NamedActuator, ...] = ()


def actuator_family(data: dict[str, np.ndarray]) -> str:
    """ "n" (propeller speeds) or "T" (thrusts): the family of a trajectory's thruster columns
    (`ACTUATOR_FAMILIES`, the first whose column 1 it has; "n" if none)."""
    return next((f for f in ACTUATOR_FAMILIES if f"{f}1" in data), "n")


def propeller_columns(data: dict[str, np.ndarray]) -> tuple[str, ...]:
    """n1..nK (or T1..TK, `actuator_family`) of a trajectory: what its thrusters did, one
    column per thruster."""
    family = actuator_family(data)
    k = 1
    while f"{family}{k + 1}" in data:
        k += 1
    return tuple(f"{family}{i}" for i in range(1, k + 1))


def model_positions(model_file: Any) -> np.ndarray | None:
    """The thrusters' positions (K, 3) of the MJCF `model_file`, body FRD; None where it is no
    readable model (a run directory moved to another machine): a figure is not refused for
    its panels' names."""
    if not isinstance(model_file, str | Path) or not Path(model_file).is_file():
        return None
    try:
        return thruster_sites(load_spec(model_file).compile()).positions
    except (InputError, ValueError):
        return None


def seen_from_the_stern(positions: np.ndarray, columns: int) -> bool:
    """Whether K panels row by row, `columns` to a row, stand as the thrusters are seen from
    the stern: every panel right of another is a thruster further to starboard (y), every
    panel below another one lower down (z)."""
    rows = [positions[i : i + columns] for i in range(0, len(positions), columns)]
    across = all(np.all(np.diff(r[:, 1]) > 0.0) for r in rows)
    down = all(positions[i + columns, 2] > positions[i, 2] for i in range(len(positions) - columns))
    return across and down


def load_run(run_dir: str | Path, label: str | None = None) -> RunData:
    """Read a run directory; bad input is an `InputError` naming the file."""
    run_dir = Path(run_dir)
    if not run_dir.exists():
        raise InputError(run_dir, None, "run directory not found")
    if not run_dir.is_dir():
        raise InputError(run_dir, None, "not a run directory (give the directory of a run)")
    csv = run_dir / "trajectory.csv"
    if not csv.is_file():
        raise InputError(csv, None, "missing: not an auvsim run directory")
    try:
        data = read_trajectory(csv)
    except (ValueError, IndexError, UnicodeDecodeError) as exc:
        raise InputError(csv, None, f"malformed CSV: {' '.join(str(exc).split())}") from None
    except OSError as exc:
        raise InputError(csv, None, f"cannot read: {exc.strerror or exc}") from None
    for column in REQUIRED_COLUMNS:
        if column not in data:
            raise InputError(csv, column, "missing column")
    if not any(f"{family}1" in data for family in ACTUATOR_FAMILIES) and not _lists_its_actuators(
        run_dir, data
    ):
        raise InputError(csv, "n1", "missing column (or T1, of thrusters told a thrust)")
    for column, values in data.items():
        bad = np.flatnonzero(~np.isfinite(values))
        if bad.size:
            line = int(bad[0]) + 2  # the header is line 1
            raise InputError(csv, column, f"line {line}: {values[bad[0]]} is not a finite number")
    for column in ("x", "y", "z"):
        far = np.flatnonzero(np.abs(data[column]) > MAX_COORDINATE_M)
        if far.size:
            raise InputError(
                csv,
                column,
                f"line {int(far[0]) + 2}: {data[column][far[0]]:g} m is farther than "
                f"{MAX_COORDINATE_M:g} m from the origin (MAX_COORDINATE_M), beyond any run",
            )
    if data["t"].size < 2:
        raise InputError(csv, "t", "needs at least two rows to plot")
    summary = None
    summary_path = run_dir / "summary.json"
    if summary_path.is_file():
        try:
            summary = json.loads(summary_path.read_text(encoding="utf-8"))
        except (json.JSONDecodeError, UnicodeDecodeError, RecursionError) as exc:
            raise InputError(summary_path, None, f"malformed JSON: {exc}") from None
        except OSError as exc:
            raise InputError(summary_path, None, f"cannot read: {exc.strerror or exc}") from None
    return RunData(path=run_dir, label=label or run_dir.resolve().name, data=data, summary=summary)


def _lists_its_actuators(run_dir: Path, data: dict[str, np.ndarray]) -> bool:
    """Whether the run's summary.json lists named actuators (`actuators`) whose columns the
    trajectory has: a run of fins and propellers, which has no n1 or T1. An unreadable
    summary lists none (the missing column is then the error; the summary's own is found
    when it is read)."""
    try:
        s = json.loads((run_dir / "summary.json").read_text(encoding="utf-8"))
    except (OSError, ValueError, RecursionError):
        return False
    listed = s.get("actuators") if isinstance(s, dict) else None
    if not isinstance(listed, list) or not listed:
        return False
    return all(isinstance(a, dict) and a.get("column") in data for a in listed)


def named_actuators(summary: dict[str, Any], summary_path: Path) -> tuple[NamedActuator, ...]:
    """The run's named actuators from its summary.json `actuators` (sim/outputs/files.py::
    actuators_json); bad entries are an `InputError` naming the key."""
    listed = summary.get("actuators")
    if not isinstance(listed, list) or not listed:
        raise InputError(summary_path, "actuators", "must be a list of the vehicle's actuators")
    out = []
    for i, a in enumerate(listed):
        key = f"actuators[{i}]"
        if not isinstance(a, dict):
            raise InputError(summary_path, key, "must be a table")
        for name in ("name", "kind", "column", "unit"):
            if not isinstance(a.get(name), str) or not a[name]:
                raise InputError(summary_path, f"{key}.{name}", "must be a non-empty string")
        for name in ("min", "max"):
            if not _is_number(a.get(name)):
                raise InputError(
                    summary_path,
                    f"{key}.{name}",
                    f"must be a limit in {a['unit']}, got {a.get(name)!r}",
                )
        if not a["min"] < a["max"]:
            raise InputError(summary_path, key, "min must be below max")
        out.append(
            NamedActuator(
                a["name"], a["kind"], a["column"], a["unit"], float(a["min"]), float(a["max"])
            )
        )
    return tuple(out)


def _is_number(value: Any) -> bool:
    return isinstance(value, int | float) and not isinstance(value, bool) and math.isfinite(value)


def _finite_numbers(value: Any, n: int) -> bool:
    return isinstance(value, list) and len(value) == n and all(map(_is_number, value))


def fossen_thrusters(
    parameters: dict[str, Any], summary_path: Path
) -> tuple[np.ndarray, np.ndarray]:
    """((K, 2) each thruster's (least, greatest) thrust in N, (K, 3) its position, body FRD)
    from a `fossen` run's summary.json `parameters.values.thrusters` (the vehicle
    description's: sim/world/vehicle_description.py::VehicleDescription.as_json)."""
    key = "parameters.values.thrusters"
    try:
        thrusters = parameters["values"]["thrusters"]
    except (KeyError, TypeError):
        raise InputError(summary_path, key, "missing or malformed") from None
    if not isinstance(thrusters, list) or not thrusters:
        raise InputError(summary_path, key, "must be a list of the vehicle's thrusters")
    limits, positions = [], []
    for i, t in enumerate(thrusters):
        if not isinstance(t, dict):
            raise InputError(summary_path, f"{key}[{i}]", "must be a table")
        for name in ("min_thrust_N", "max_thrust_N"):
            if not _is_number(t.get(name)):
                raise InputError(
                    summary_path,
                    f"{key}[{i}].{name}",
                    f"must be a thrust in N, got {t.get(name)!r}",
                )
        if not t["min_thrust_N"] < t["max_thrust_N"]:
            raise InputError(summary_path, f"{key}[{i}]", "min_thrust_N must be below max_thrust_N")
        if not _finite_numbers(t.get("position_m"), 3):
            raise InputError(
                summary_path, f"{key}[{i}].position_m", "must be three finite numbers (m)"
            )
        limits.append((float(t["min_thrust_N"]), float(t["max_thrust_N"])))
        positions.append([float(x) for x in t["position_m"]])
    return np.array(limits), np.array(positions)


def _context(runs: Sequence[RunData]) -> Context:
    """Limits and basin from the first run with a summary, else the packaged defaults."""
    for run in runs:
        s = run.summary
        if not s:
            continue
        summary_path = run.path / "summary.json"
        parameters = s.get("parameters") if isinstance(s, dict) else None
        if isinstance(parameters, dict) and parameters.get("family") == FOSSEN:
            if "actuators" in s:  # fins and propellers, each in its own unit
                named = named_actuators(s, summary_path)
                if "scenario" not in s:
                    raise InputError(summary_path, "scenario", "missing")
                tank = _run_tank(s, s["scenario"], summary_path)
                limits = np.array([(a.lo, a.hi) for a in named])
                where = f"{run.label}/summary.json"
                return Context(
                    float(limits[:, 0].min()),
                    float(limits[:, 1].max()),
                    tank,
                    where,
                    actuators=NAMED,
                    limits=limits,
                    named=named,
                )
            limits, positions = fossen_thrusters(parameters, summary_path)
            if "scenario" not in s:
                raise InputError(summary_path, "scenario", "missing")
            tank = _run_tank(s, s["scenario"], summary_path)
            n_min, n_max = float(limits[:, 0].min()), float(limits[:, 1].max())
            where = f"{run.label}/summary.json"
            return Context(n_min, n_max, tank, where, positions, actuators="T", limits=limits)
        try:
            thrust = s["parameters"]["values"]["thrust"]
            n_min, n_max = thrust["n_min"], thrust["n_max"]
            scenario = s["scenario"]
        except (KeyError, TypeError):
            raise InputError(
                summary_path, "parameters.values.thrust", "missing or malformed"
            ) from None
        lo, hi, _ = RANGES["n"]
        for key, value in (("n_min", n_min), ("n_max", n_max)):
            if not _is_number(value) or not lo <= value <= hi:
                raise InputError(
                    summary_path,
                    f"parameters.values.thrust.{key}",
                    f"must be a propeller speed in [{lo:g}, {hi:g}] rev/s, got {value!r}",
                )
        if not n_min < n_max:
            raise InputError(summary_path, "parameters.values.thrust", "n_min must be below n_max")
        tank = _run_tank(s, scenario, summary_path)
        model_file = (
            s["parameters"].get("model_file") if isinstance(s["parameters"], dict) else None
        )
        positions = model_positions(model_file)
        return Context(n_min, n_max, tank, f"{run.label}/summary.json", positions)
    thrust = load_vehicle(DEFAULT_VEHICLE).params.thrust
    default_basin = make_tank({}, source="default basin")
    positions = model_positions(DEFAULT_MODEL)
    return Context(thrust.n_min, thrust.n_max, default_basin, "defaults", positions)


def _run_tank(s: dict[str, Any], scenario: Any, summary_path: Path) -> Any:
    """The basin the run used (summary.json records it, `extends` included); a basin that
    is not one (too large, not finite) is bad input, not a figure without it."""
    try:
        if "tank" in s:
            return Tank.model_validate(s["tank"])
        content = scenario.get("content", {}) if isinstance(scenario, dict) else None
        table = content.get("tank", {}) if isinstance(content, dict) else None
        if not isinstance(table, dict):
            raise InputError(summary_path, "scenario.content.tank", "must be a table")
        return make_tank(table, source=summary_path, prefix="scenario.content.tank")
    except ValidationError as exc:
        raise input_error_from(exc, summary_path, prefix=("tank",)) from None


def heading_deg(psi: np.ndarray) -> np.ndarray:
    """Heading in degrees from north, wrapped to [0, 360)."""
    return wrapped_heading_deg(psi)


def heading_line(t: np.ndarray, psi: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """(t, heading in degrees in [0, 360)) to plot, with a gap (NaN) where the heading wraps
    through north, so that no line is drawn across the plot."""
    h = heading_deg(psi)
    jumps = np.flatnonzero(np.abs(np.diff(h)) > 180.0) + 1
    return (
        np.insert(np.asarray(t, dtype=float), jumps, np.nan),
        np.insert(h, jumps, np.nan),
    )


def held_heading_line(
    t: np.ndarray, psi: np.ndarray, centre_deg: float
) -> tuple[np.ndarray, np.ndarray]:
    """(t, heading in degrees within 180 of `centre_deg`) to plot, with a gap (NaN) where it
    wraps: a heading held near north stays one line about 0 (`heading_line`'s [0, 360)
    would split it between the plot's top and bottom)."""
    h = centre_deg + (np.degrees(np.asarray(psi, dtype=float)) - centre_deg + 180.0) % 360.0
    h = h - 180.0
    jumps = np.flatnonzero(np.abs(np.diff(h)) > 180.0) + 1
    return (
        np.insert(np.asarray(t, dtype=float), jumps, np.nan),
        np.insert(h, jumps, np.nan),
    )


def _data_limits(
    values: Sequence[np.ndarray], *, pad_fraction: float = 0.05
) -> tuple[float, float]:
    lo = min(float(np.nanmin(v)) for v in values)
    hi = max(float(np.nanmax(v)) for v in values)
    pad = max(pad_fraction * (hi - lo), 0.05)
    return lo - pad, hi + pad


@dataclass(frozen=True)
class FaultMark:
    """A thruster fault's onset (`kind` "fault") or its detection ("fault_detected") at `t_s`,
    from the run's summary.json `events`; `what` is the event's own words."""

    t_s: float
    kind: str
    what: str


def fault_marks(run: RunData) -> list[FaultMark]:
    """The run's fault onsets and detections, by time; [] without a summary."""
    events = (run.summary or {}).get("events") or []
    if not isinstance(events, list):
        raise InputError(run.path / "summary.json", "events", "must be a list")
    out = []
    for i, ev in enumerate(events):
        if not isinstance(ev, dict) or ev.get("kind") not in FAULT_EVENT_KINDS:
            continue
        t_s = ev.get("t_s")
        if not _is_number(t_s):
            raise InputError(
                run.path / "summary.json", f"events[{i}].t_s", f"must be a time in s, got {t_s!r}"
            )
        out.append(FaultMark(float(t_s), ev["kind"], str(ev.get("what", ev["kind"]))))
    return sorted(out, key=lambda m: (m.t_s, FAULT_EVENT_KINDS.index(m.kind), m.what))


def _mark_faults(runs: Sequence[RunData], axes: Sequence[Axes], legend_ax: Axes) -> None:
    """A vertical line at each fault onset and detection on every axis in `axes`, in
    `legend_ax`'s legend once; a mark several runs share is drawn once, and names its run
    only when some runs lack it."""
    owners: dict[FaultMark, list[str]] = {}
    for run in runs:
        for mark in fault_marks(run):
            owners.setdefault(mark, []).append(run.label)
    for mark, labels in sorted(owners.items(), key=lambda kv: kv[0].t_s):
        whose = "" if len(labels) == len(runs) else f" ({', '.join(labels)})"
        label = f"{mark.what}, t = {mark.t_s:g} s{whose}"
        for ax in axes:
            ax.axvline(
                mark.t_s,
                label=label if ax is legend_ax else f"_{label}",
                gid=mark.kind,
                **_FAULT_STYLE[mark.kind],
            )


def _legend(ax: Axes) -> None:
    """The axis' legend, each label once (the first artist drawn with it)."""
    handles: dict[str, Any] = {}
    for handle, label in zip(*ax.get_legend_handles_labels(), strict=True):
        handles.setdefault(label, handle)
    if not handles:
        return
    ax.legend(list(handles.values()), list(handles), loc="best", fontsize="small")


def _command_lines(runs: Sequence[RunData], column: str) -> dict[int, list[int]]:
    """The runs with a `column` command, grouped by equal commands (the same times and
    values): {index of a group's first run: indices of its runs}."""
    groups: dict[int, list[int]] = {}
    for i, run in enumerate(runs):
        if column not in run.data:
            continue
        for first, members in groups.items():
            other = runs[first].data
            if np.array_equal(other["t"], run.data["t"]) and np.array_equal(
                other[column], run.data[column]
            ):
                members.append(i)
                break
        else:
            groups[i] = [i]
    return groups


def _draw_command(
    ax: Axes,
    runs: Sequence[RunData],
    members: list[int],
    colors: Sequence[str],
    line: Callable[[RunData], tuple[np.ndarray, np.ndarray]],
) -> None:
    """One dashed command line for the runs `members` (which share it): in its run's colour,
    or, shared, in a colour of its own naming the runs."""
    first = runs[members[0]]
    if len(members) == 1:
        color, label = colors[members[0]], f"{first.label} command"
    else:
        color = _SHARED_COMMAND_COLOR
        label = f"command ({', '.join(runs[i].label for i in members)})"
    ax.plot(*line(first), color=color, label=label, **_COMMAND_STYLE)


def waypoints_of(run: RunData) -> list[tuple[float, float, float | None]]:
    """The (x, y, depth or None) waypoints of the run's scenario (summary.json), or []."""
    try:
        points = run.summary["scenario"]["content"]["guidance"]["waypoints"]
        return [(float(p["x_m"]), float(p["y_m"]), p.get("depth_m")) for p in points]
    except (KeyError, TypeError, ValueError):
        return []


def _new_figure() -> Figure:
    w, h = FIGURE_SIZE_PX
    fig = Figure(figsize=(w / DPI, h / DPI), dpi=DPI, layout="constrained")
    FigureCanvasAgg(fig)
    return fig


def _colors(n: int) -> list[str]:
    cycle = ("C0", "C1", "C2", "C3", "C4", "C5", "C6", "C7", "C8", "C9")
    return [cycle[i % len(cycle)] for i in range(n)]


def _time_axes(fig: Figure, rows: int, title: str) -> list[Axes]:
    axes = list(fig.subplots(rows, 1, sharex=True, squeeze=False)[:, 0])
    axes[-1].set_xlabel("time t (s)")
    fig.suptitle(title)
    for ax in axes:
        ax.grid(True, alpha=0.3)
    return axes


def _signal_line(column: str) -> Callable[[RunData], tuple[np.ndarray, np.ndarray]]:
    return lambda r: (r.data["t"], r.data[column])


# The first panels of control_outputs.png: (signal, its command, the axis' label). A run that
# holds a position (a dynamic-positioning controller, commands x_cmd and y_cmd) is judged by
# where it is against its setpoint, north and east; any other by its speed.
_SPEED_PANELS = (("u", "u_cmd", "speed u (m/s)"),)
_POSITION_PANELS = (("x", "x_cmd", "north x (m)"), ("y", "y_cmd", "east y (m)"))


def control_outputs(runs: Sequence[RunData], ctx: Context) -> Figure:
    """Fig. 4/9: speed, depth and heading, each with its command (dashed); for runs that
    hold a position, north and east against their setpoints in place of the speed."""
    fig = _new_figure()
    positioning = any("x_cmd" in r.data for r in runs)
    first = _POSITION_PANELS if positioning else _SPEED_PANELS
    what = "position" if positioning else "speed"
    *ax_first, ax_z, ax_h = _time_axes(
        fig, len(first) + 2, f"Control outputs: {what}, depth and heading"
    )
    if positioning:
        # A held heading is drawn about the first setpoint, not in [0, 360).
        first_cmd = next((r.data["psi_cmd"][0] for r in runs if "psi_cmd" in r.data), 0.0)
        centre = float(wrapped_heading_deg(np.array([first_cmd]))[0])

        def heading(t: np.ndarray, psi: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
            return held_heading_line(t, psi, centre)
    else:
        heading = heading_line
    depths = []
    colors = _colors(len(runs))
    commands = [
        (ax, _command_lines(runs, column), line)
        for ax, column, line in (
            *(
                (ax, cmd, _signal_line(cmd))
                for ax, (_, cmd, _) in zip(ax_first, first, strict=True)
            ),
            (ax_z, "z_cmd", _signal_line("z_cmd")),
            (ax_h, "psi_cmd", lambda r: heading(r.data["t"], r.data["psi_cmd"])),
        )
    ]
    for i, (run, c) in enumerate(zip(runs, colors, strict=True)):
        d = run.data
        t = d["t"]
        for ax, (signal, _, _) in zip(ax_first, first, strict=True):
            ax.plot(t, d[signal], color=c, label=run.label)
        ax_z.plot(t, d["z"], color=c, label=run.label)
        ax_h.plot(*heading(t, d["psi"]), color=c, label=run.label)
        depths.append(d["z"])
        if "z_cmd" in d:
            depths.append(d["z_cmd"])
        # Each distinct command once, after the first run that has it.
        for ax, groups, line in commands:
            if i in groups:
                _draw_command(ax, runs, groups[i], colors, line)
    # The depth axis spans the runs' depths, whatever the surface's level; it points down.
    lo, hi = _data_limits(depths)
    if ctx.tank is not None:
        # The free surface, where surface effects begin (Table 1 starts just below it):
        # drawn, and in the legend, only where it lies among the plotted depths (a legend
        # entry for a line outside the axis names what the reader cannot see).
        zs = ctx.tank.surface_z_m
        if lo <= zs <= hi:
            ax_z.axhline(zs, label=f"water surface (z = {zs:g} m)", **_SURFACE_STYLE)
    ax_z.set_ylim(hi, lo)
    for ax, (_, _, label) in zip(ax_first, first, strict=True):
        ax.set_ylabel(label)
    ax_z.set_ylabel("depth z (m)")
    ax_h.set_ylabel("heading ψ (deg from north)")
    if _spans_north(ax_h) and not positioning:
        ax_h.set_ylim(0.0, 360.0)
    _mark_faults(runs, (*ax_first, ax_z, ax_h), ax_first[0])
    _legend(ax_first[0])
    _legend(ax_z)
    return fig


def _spans_north(ax: Axes) -> bool:
    """Whether a heading plot wraps through north (then it shows the whole [0, 360))."""
    return any(np.isnan(line.get_ydata()).any() for line in ax.lines)


def angular_velocities(runs: Sequence[RunData], ctx: Context) -> Figure:
    """Fig. 5/10: body rates p, q, r in deg/s."""
    fig = _new_figure()
    axes = _time_axes(fig, 3, "Angular velocities (body frame)")
    names = (
        ("p", "roll rate p (deg/s)"),
        ("q", "pitch rate q (deg/s)"),
        ("r", "yaw rate r (deg/s)"),
    )
    for run, c in zip(runs, _colors(len(runs)), strict=True):
        for ax, (col, _) in zip(axes, names, strict=True):
            ax.plot(run.data["t"], np.degrees(run.data[col]), color=c, label=run.label)
    for ax, (_, label) in zip(axes, names, strict=True):
        ax.set_ylabel(label)
    _mark_faults(runs, axes, axes[0])
    _legend(axes[0])
    return fig


def attitude(runs: Sequence[RunData], ctx: Context) -> Figure:
    """Fig. 11: roll, pitch and heading in degrees."""
    fig = _new_figure()
    ax_phi, ax_theta, ax_psi = _time_axes(fig, 3, "Attitude")
    for run, c in zip(runs, _colors(len(runs)), strict=True):
        d = run.data
        # Unwrapped: a capsize through +-180 deg stays one curve.
        ax_phi.plot(d["t"], np.degrees(np.unwrap(d["phi"])), color=c, label=run.label)
        ax_theta.plot(d["t"], np.degrees(d["theta"]), color=c, label=run.label)
        ax_psi.plot(*heading_line(d["t"], d["psi"]), color=c, label=run.label)
    ax_phi.set_ylabel("roll φ (deg)")
    ax_theta.set_ylabel("pitch θ (deg, nose up)")
    ax_psi.set_ylabel("heading ψ (deg from north)")
    if _spans_north(ax_psi):
        ax_psi.set_ylim(0.0, 360.0)
    _mark_faults(runs, (ax_phi, ax_theta, ax_psi), ax_phi)
    _legend(ax_phi)
    return fig


def _bounds(runs: Sequence[RunData], ctx: Context) -> tuple[np.ndarray, np.ndarray]:
    """(lo, hi) NED of what the trajectory figure shows: the basin, or the paths."""
    pts = np.concatenate([np.stack([r.data[c] for c in ("x", "y", "z")], axis=1) for r in runs])
    lo, hi = pts.min(axis=0), pts.max(axis=0)
    tank = ctx.tank
    if is_basin(tank):
        lo = np.minimum(lo, [tank.north_min_m, tank.east_min_m, tank.surface_z_m])
        hi = np.maximum(hi, [tank.north_max_m, tank.east_max_m, tank.floor_z_m])
    elif tank is not None:
        lo[2] = min(lo[2], tank.surface_z_m)
    pad = np.maximum(0.05 * (hi - lo), 0.5)
    return lo - pad * [1, 1, 0], hi + pad * [1, 1, 0]


def _signed_zero(x: float) -> float:
    """`x`, with -0.0 (and what rounds to it) as 0.0: a figure never shows "-0.00"."""
    return 0.0 if abs(x) < _ZERO_BELOW else x


def _shaded(color: str, depth_fraction: np.ndarray) -> np.ndarray:
    """(n, 4) RGBA: `color` darkened with depth (fraction 0 at the runs' shallowest, 1 at
    their deepest), by `_DEPTH_DARKENING` at the deepest."""
    rgb = np.array(to_rgb(color))
    k = 1.0 - _DEPTH_DARKENING * np.clip(depth_fraction, 0.0, 1.0)
    return np.column_stack([rgb[None, :] * k[:, None], np.ones_like(k)])


def _depth_span(runs: Sequence[RunData]) -> tuple[float, float]:
    """(shallowest, deepest) z the depth shading spans: the runs' own depths (a 0.4 m dive in
    a 3.5 m basin would barely change the shade over the water column)."""
    z = np.concatenate([r.data["z"] for r in runs])
    lo, hi = float(z.min()), float(z.max())
    return lo, max(hi, lo + _MIN_SHADED_SPAN_M)


def _label_offset(
    point: np.ndarray, markers: np.ndarray, near: float
) -> tuple[tuple[float, float], str, str]:
    """(offset in points, horizontal and vertical alignment) of a waypoint's number: up and
    right of it, or, with a start or end marker nearer than `near` (plan coordinates, east and
    north, m), away from the nearest, so that the marker never covers it."""
    d, n = np.zeros(2), math.inf
    if markers.size:
        d = point - markers[np.argmin(np.hypot(*(markers - point).T))]
        n = float(np.hypot(*d))
    u = np.array([1.0, 1.0]) / math.sqrt(2.0) if n == 0.0 or n >= near else d / n
    # Never straight along an axis: the text's box would still reach across the marker.
    u = np.where(np.abs(u) < _LABEL_MIN_COMPONENT, np.copysign(_LABEL_MIN_COMPONENT, u), u)
    offset = (float(u[0] * _LABEL_OFFSET_PT), float(u[1] * _LABEL_OFFSET_PT))
    return offset, "left" if u[0] >= 0 else "right", "bottom" if u[1] >= 0 else "top"


def trajectory_3d(runs: Sequence[RunData], ctx: Context) -> Figure:
    """Fig. 6: the path in the basin, in 3-D (east, north, depth down) and in plan view.

    The 3-D path is shaded by depth (its run's colour, darker deeper), with its shadow on the
    basin floor and drop lines down to it; the water surface is a frame (dotted blue edges),
    not a filled plane. A run that navigates ([navigation]: x_hat, y_hat) shows in the plan
    view its estimated trail (dashed) beside the true one."""

    fig = _new_figure()
    gs = fig.add_gridspec(2, 1, height_ratios=(3, 2))
    ax = fig.add_subplot(gs[0, 0], projection="3d")
    plan = fig.add_subplot(gs[1, 0])
    lo, hi = _bounds(runs, ctx)
    tank = ctx.tank
    floor = None
    if is_basin(tank):
        n0, n1, e0, e1 = tank.north_min_m, tank.north_max_m, tank.east_min_m, tank.east_max_m
        zs, zf = tank.surface_z_m, tank.floor_z_m
        floor = zf
        for a, b in _box_edges((n0, e0, zs), (n1, e1, zf)):
            if a[2] == b[2] == zs:
                continue  # the surface's edges are its frame, below
            ax.plot([a[1], b[1]], [a[0], b[0]], [a[2], b[2]], color="0.55", linewidth=0.8)
        plan.add_patch(
            _rectangle((e0, n0), e1 - e0, n1 - n0, fill=False, edgecolor="0.4", label="basin")
        )
    if tank is not None:
        zs = tank.surface_z_m
        corners = [(lo[0], lo[1]), (lo[0], hi[1]), (hi[0], hi[1]), (hi[0], lo[1])]
        if is_basin(tank):
            corners = [(n0, e0), (n0, e1), (n1, e1), (n1, e0)]
        for (na, ea), (nb, eb) in zip(corners, corners[1:] + corners[:1], strict=True):
            ax.plot([ea, eb], [na, nb], [zs, zs], gid="surface", **_SURFACE_STYLE)
    waypoints = next((w for w in map(waypoints_of, runs) if w), [])
    if waypoints:
        wx = np.array([p[0] for p in waypoints])
        wy = np.array([p[1] for p in waypoints])
        # A waypoint without a depth is steered to at the depth of the schedule: drawn at the
        # first run's depth when it passed closest.
        first = runs[0].data
        wz = np.array(
            [
                p[2]
                if p[2] is not None
                else first["z"][np.argmin(np.hypot(first["x"] - p[0], first["y"] - p[1]))]
                for p in waypoints
            ]
        )
        plan.scatter(wy, wx, label="waypoints", zorder=5, **_WAYPOINT_STYLE)
        ax.scatter(wy, wx, wz, **_WAYPOINT_STYLE)
        # The start and end markers (east, north) the numbers keep clear of.
        markers = np.array(
            [(r.data["y"][k], r.data["x"][k]) for r in runs for k in (0, -1)], dtype=float
        )
        near = _LABEL_NEAR_FRACTION * float(max(hi[0] - lo[0], hi[1] - lo[1]))
        for i, (px, py) in enumerate(zip(wx, wy, strict=True)):
            offset, ha, va = _label_offset(np.array([py, px]), markers, near)
            plan.annotate(
                f"{i}",
                (py, px),
                textcoords="offset points",
                xytext=offset,
                ha=ha,
                va=va,
                zorder=6,
            )
    z_top, z_bottom = _depth_span(runs)
    shadow_z = floor if floor is not None else hi[2]
    for run, c in zip(runs, _colors(len(runs)), strict=True):
        x, y, z = run.data["x"], run.data["y"], run.data["z"]
        ax.plot(y, x, z, color=c, label=run.label, linewidth=0.8)
        # The path again, thick and shaded by depth: each segment at its mean depth.
        points = np.column_stack([y, x, z])
        segments = np.stack([points[:-1], points[1:]], axis=1)
        mid = 0.5 * (z[:-1] + z[1:])
        shade = _shaded(c, (mid - z_top) / (z_bottom - z_top))
        ax.add_collection3d(
            Line3DCollection(segments, colors=shade, linewidths=_PATH_WIDTH, gid="depth_shaded")
        )
        ax.plot(y, x, np.full_like(z, shadow_z), gid="shadow", **_SHADOW_STYLE)
        every = max(1, len(z) // _DROP_LINES)
        for k in range(0, len(z), every):
            ax.plot([y[k]] * 2, [x[k]] * 2, [z[k], shadow_z], gid="drop", **_DROP_STYLE)
        ax.scatter([y[0]], [x[0]], [z[0]], color=c, marker="o", s=25)
        ax.scatter([y[-1]], [x[-1]], [z[-1]], color=c, marker="s", s=25)
        plan.plot(y, x, color=c, label=run.label)
        if "x_hat" in run.data and "y_hat" in run.data:
            plan.plot(
                run.data["y_hat"],
                run.data["x_hat"],
                color=c,
                label=f"{run.label} estimate",
                gid="estimate",
                **_ESTIMATE_STYLE,
            )
        plan.plot([y[0]], [x[0]], "o", color=c)
        plan.plot([y[-1]], [x[-1]], "s", color=c)
    ax.set_xlim(lo[1], hi[1])
    ax.set_ylim(lo[0], hi[0])
    ax.set_zlim(hi[2], lo[2])  # depth increases downwards
    span = hi - lo
    horizontal = max(span[0], span[1])
    exaggeration = max(1.0, math.ceil(_MIN_VERTICAL_FRACTION * horizontal / max(span[2], 1e-9)))
    ax.set_box_aspect((span[1], span[0], span[2] * exaggeration), zoom=_ZOOM_3D)
    ax.set_xlabel("east y (m)")
    ax.set_ylabel("north x (m)")
    ax.set_zlabel("depth z (m)")
    ax.view_init(elev=_ELEVATION_DEG, azim=_AZIMUTH_DEG)
    title = "3-D trajectory" + (" in the basin" if is_basin(tank) else "")
    if exaggeration > 1.0:
        title += f" (depth exaggerated x{exaggeration:g})"
    ax.set_title(
        f"{title}\ndarker deeper (z {_signed_zero(z_top):.2f} to {_signed_zero(z_bottom):.2f} m), "
        "shadow on the floor, surface dotted"
    )
    plan.set_xlim(lo[1], hi[1])
    plan.set_ylim(lo[0], hi[0])
    plan.set_aspect("equal")
    plan.set_xlabel("east y (m)")
    plan.set_ylabel("north x (m)")
    plan.set_title("plan view (o start, □ end" + (", x waypoints)" if waypoints else ")"))
    plan.grid(True, alpha=0.3)
    _legend(plan)
    return fig


def _box_edges(lo: tuple, hi: tuple) -> list[tuple[tuple, tuple]]:
    corners = [(x, y, z) for x in (lo[0], hi[0]) for y in (lo[1], hi[1]) for z in (lo[2], hi[2])]
    return [
        (a, b)
        for i, a in enumerate(corners)
        for b in corners[i + 1 :]
        if sum(p != q for p, q in zip(a, b, strict=True)) == 1
    ]


def _rectangle(xy: tuple, w: float, h: float, **kw: Any):

    return Rectangle(xy, w, h, **kw)


def panel_grid(count: int) -> tuple[int, int]:
    """(rows, columns) of `count` panels on the figure: rows in the figure's own proportion
    (as many rows per column as it is tall per wide), row by row, no row empty: four are
    2 x 2, six 2 x 3, eight 2 x 4."""
    w, h = FIGURE_SIZE_PX
    rows = min(count, max(1, round(math.sqrt(count * h / w))))
    columns = math.ceil(count / rows)
    return math.ceil(count / columns), columns


# Each actuator family's panels (`propeller_speeds`): the figure's title, the vertical axis,
# the limits' names and their unit.
_ACTUATOR_LOOK = {
    "n": ("Propeller speeds", "propeller speed n (rev/s)", ("n_min", "n_max"), "rev/s"),
    "T": ("Thrusts", "thrust T (N)", ("T_min", "T_max"), "N"),
}


def panel_limits(ctx: Context, family: str, K: int) -> np.ndarray | None:
    """(K, 2) each panel's (lower, upper) limit line in the unit of the trajectory's `family`
    of columns; None where the context's limits are not of that family (a run of thrusters
    told a thrust without its summary.json: the figure draws no limits)."""
    if ctx.actuators != family:
        return None
    if ctx.limits is not None and len(ctx.limits) == K:
        return np.asarray(ctx.limits, dtype=float)
    return np.tile([ctx.n_min, ctx.n_max], (K, 1))


def propeller_speeds(runs: Sequence[RunData], ctx: Context) -> Figure:
    """Fig. 7/12: each thruster's propeller speed with the saturation limits, one panel each
    in the thrusters' order, row by row (DUSAUV's 2 x 2 as seen from the stern: 1 upper
    port, 2 upper starboard, 3 lower port, 4 lower starboard), named by where they sit.
    Thrusters told a thrust (T1..TK) show their thrust in N with each one's own limits; named
    actuators (fins and propellers) are `actuator_panels`."""
    if ctx.actuators == NAMED:
        return actuator_panels(runs, ctx)
    for run in runs:
        if not any(f"{f}1" in run.data for f in ACTUATOR_FAMILIES):
            raise InputError(
                run.path / "trajectory.csv",
                "n1",
                f"missing column: {runs[0].label}'s figures are of numbered thrusters "
                "(overlaid runs share their actuators)",
            )
    columns = propeller_columns(runs[0].data)
    family = actuator_family(runs[0].data)
    for run in runs[1:]:
        if propeller_columns(run.data) != columns:
            raise InputError(
                run.path / "trajectory.csv",
                f"{family}1",
                f"has {len(propeller_columns(run.data))} propellers; "
                f"{runs[0].label} has {len(columns)}: overlaid runs share their thrusters",
            )
    K = len(columns)
    title, ylabel, (lower, upper), unit = _ACTUATOR_LOOK[family]
    limits = panel_limits(ctx, family, K)
    nrow, ncol = panel_grid(K)
    # The model's thrusters name the panels if they are the trajectory's (as many).
    positions = ctx.positions if ctx.positions is not None and len(ctx.positions) == K else None
    places = ("",) * K if positions is None else thruster_places(positions)
    fig = _new_figure()
    grid = fig.subplots(nrow, ncol, sharex=True, sharey=True, squeeze=False)
    panels = list(grid.ravel())
    for ax in panels[K:]:
        ax.remove()  # the last row's unused places
    panels = panels[:K]
    stern = positions is not None and seen_from_the_stern(positions, ncol)
    fig.suptitle(title + (" (seen from the stern)" if stern else ""))
    if limits is None:
        low, high = _data_limits([r.data[c] for r in runs for c in columns])
    else:
        margin = 0.1 * (limits[:, 1].max() - limits[:, 0].min())
        low, high = limits[:, 0].min() - margin, limits[:, 1].max() + margin
    for i, (ax, column, place) in enumerate(zip(panels, columns, places, strict=True)):
        for run, c in zip(runs, _colors(len(runs)), strict=True):
            ax.plot(run.data["t"], run.data[column], color=c, label=run.label)
        if limits is not None:
            lo, hi = limits[i]
            # The propellers' as they always were: n_max = 5.2 rev/s; a thrust's to 3 digits.
            fmt = "g" if family == "n" else ".3g"
            ax.axhline(hi, label=f"{upper} = {hi:{fmt}} {unit}", **_N_MAX_STYLE)
            ax.axhline(lo, label=f"{lower} = {lo:{fmt}} {unit}", **_N_MIN_STYLE)
        ax.set_ylim(low, high)
        ax.set_title(f"{column}, {place}" if place else column)
        ax.grid(True, alpha=0.3)
        if i % ncol == 0:
            ax.set_ylabel(ylabel)
        if i + ncol >= K:  # nothing below it: its time axis is labelled
            ax.set_xlabel("time t (s)")
            ax.xaxis.set_tick_params(labelbottom=True)
    _mark_faults(runs, panels, panels[0])
    _legend(panels[0])
    return fig


# A named actuator's panel: what its kind moves, in the figure's title (its kinds in the model's
# order, each once).
_KIND_WORDS = {"fin": "fin angles", "propeller": "propeller speeds", "thruster": "thrusts"}


def actuator_panels(runs: Sequence[RunData], ctx: Context) -> Figure:
    """Each named actuator of the run (summary.json's `actuators`: fins and propellers) in a
    panel of its own, in the model's order, row by row (`panel_grid` of their count): its
    value as the recording plots it (a fin's angle in degrees, a propeller's speed in rev/s:
    `SHOWN_UNITS`), with its limits, the unit in the axis' label."""
    named = ctx.named
    for run in runs:
        for a in named:
            if a.column not in run.data:
                raise InputError(
                    run.path / "trajectory.csv",
                    a.column,
                    f"missing column: {ctx.source} lists the actuator {a.name!r} "
                    "(overlaid runs share their actuators)",
                )
    K = len(named)
    nrow, ncol = panel_grid(K)
    fig = _new_figure()
    grid = fig.subplots(nrow, ncol, sharex=True, squeeze=False)
    panels = list(grid.ravel())
    for ax in panels[K:]:
        ax.remove()  # the last row's unused places
    panels = panels[:K]
    kinds = dict.fromkeys(f"{_KIND_WORDS.get(a.kind, a.kind)} ({a.shown_unit})" for a in named)
    fig.suptitle("Actuators: " + ", ".join(kinds))
    for i, (ax, a) in enumerate(zip(panels, named, strict=True)):
        shown = [shown_values(run.data[a.column], a.unit) for run in runs]
        for run, values, c in zip(runs, shown, _colors(len(runs)), strict=True):
            ax.plot(run.data["t"], values, color=c, label=run.label)
        lo, hi = (float(x) for x in shown_values(np.array([a.lo, a.hi]), a.unit))
        ax.axhline(hi, label=f"max = {hi:.4g} {a.shown_unit}", gid="max", **_N_MAX_STYLE)
        ax.axhline(lo, label=f"min = {lo:.4g} {a.shown_unit}", gid="min", **_N_MIN_STYLE)
        margin = 0.1 * (hi - lo)
        low = min(lo - margin, *(float(np.min(v)) for v in shown))
        high = max(hi + margin, *(float(np.max(v)) for v in shown))
        ax.set_ylim(low, high)
        ax.set_title(f"{a.column} ({a.kind} {a.name})")
        symbol = ACTUATOR_SYMBOLS.get(a.unit, a.column)
        ax.set_ylabel(f"{a.name} {symbol} ({a.shown_unit})")
        ax.grid(True, alpha=0.3)
        if i + ncol >= K:  # nothing below it: its time axis is labelled
            ax.set_xlabel("time t (s)")
            ax.xaxis.set_tick_params(labelbottom=True)
        _legend(ax)  # each panel its own limits
    _mark_faults(runs, panels, panels[0])
    _legend(panels[0])
    return fig


# [navigation]'s columns the navigation figure reads (sim/run/records.py NAV_COLUMNS).
NAVIGATION_COLUMNS = ("x_hat", "y_hat", "x_hat_sd", "y_hat_sd", "xy_hat_corr")
_BAND_ALPHA = 0.2
_REJECTED_STYLE: dict[str, Any] = {"color": "#c0392b", "marker": "|", "s": 80, "linewidths": 1.2}


def navigates(run: RunData) -> bool:
    """Whether the run logged a navigation estimate (`NAVIGATION_COLUMNS`)."""
    return all(c in run.data for c in NAVIGATION_COLUMNS)


def two_sigma_largest_axis(sx: np.ndarray, sy: np.ndarray, rho: np.ndarray) -> np.ndarray:
    """2 sigma of the estimate's horizontal position along the largest axis of its x, y
    covariance (the recording's navigation plot, sim/outputs/recording/write.py
    `navigation_series`): twice the square root of the covariance's largest eigenvalue."""
    a, c, b = sx**2, sy**2, rho * sx * sy
    largest = 0.5 * (a + c) + np.sqrt((0.5 * (a - c)) ** 2 + b**2)
    return 2.0 * np.sqrt(np.maximum(largest, 0.0))


def navigation_errors(run: RunData) -> dict[str, np.ndarray]:
    """The run's navigation errors (m) at every sample: north and east (truth less estimate)
    with their 2 sigma, and the horizontal distance with the 2 sigma of the largest axis."""
    d = run.data
    ex, ey = d["x"] - d["x_hat"], d["y"] - d["y_hat"]
    return {
        "x": ex,
        "x_2sd": 2.0 * d["x_hat_sd"],
        "y": ey,
        "y_2sd": 2.0 * d["y_hat_sd"],
        "horizontal": np.hypot(ex, ey),
        "horizontal_2sd": two_sigma_largest_axis(d["x_hat_sd"], d["y_hat_sd"], d["xy_hat_corr"]),
    }


def _percent(x: float) -> str:
    return f"{100.0 * x:.0f}%"


def navigation(runs: Sequence[RunData], ctx: Context) -> Figure:
    """The navigation error against its 2 sigma, for the runs that navigate: north and east
    (truth less estimate) inside their +-2 sigma band, with the fraction of samples inside
    it, and the horizontal distance beside the 2 sigma of the largest axis, with the fixes
    rejected marked at their times (fixes_rejected)."""
    fig = _new_figure()
    ax_x, ax_y, ax_h = _time_axes(fig, 3, "Navigation error and its 2σ")
    colors = _colors(len(runs))
    for run, c in zip(runs, colors, strict=True):
        if not navigates(run):
            continue
        t, e = run.data["t"], navigation_errors(run)
        for ax, key in ((ax_x, "x"), (ax_y, "y")):
            inside = float(np.mean(np.abs(e[key]) <= e[f"{key}_2sd"]))
            ax.fill_between(
                t,
                -e[f"{key}_2sd"],
                e[f"{key}_2sd"],
                color=c,
                alpha=_BAND_ALPHA,
                label=f"{run.label} ±2σ ({_percent(inside)} inside)",
            )
            ax.plot(t, e[key], color=c, label=run.label)
        ax_h.plot(t, e["horizontal"], color=c, label=f"{run.label} |p − p̂|")
        ax_h.plot(
            t, e["horizontal_2sd"], color=c, label=f"{run.label} 2σ, largest axis", **_COMMAND_STYLE
        )
        if "fixes_rejected" in run.data:
            rejected = run.data["fixes_rejected"] > 0
            if rejected.any():
                ax_h.scatter(
                    t[rejected],
                    np.zeros(int(rejected.sum())),
                    label=f"{run.label} fix rejected",
                    zorder=5,
                    **_REJECTED_STYLE,
                )
    ax_x.set_ylabel("north error x − x̂ (m)")
    ax_y.set_ylabel("east error y − ŷ (m)")
    ax_h.set_ylabel("horizontal error (m)")
    ax_h.set_ylim(bottom=0.0)
    _mark_faults(runs, (ax_x, ax_y, ax_h), ax_x)
    for ax in (ax_x, ax_y, ax_h):
        _legend(ax)
    return fig


_FIGURES: dict[str, Callable[[Sequence[RunData], Context], Figure]] = {
    "control_outputs": control_outputs,
    "angular_velocities": angular_velocities,
    "attitude": attitude,
    "trajectory_3d": trajectory_3d,
    "propeller_speeds": propeller_speeds,
}


def _unique_labels(paths: Sequence[Path]) -> list[str]:
    names = [p.resolve().name for p in paths]
    if len(set(names)) == len(names):
        return names
    return [str(p) for p in paths]


def load_runs(run_dirs: Sequence[str | Path], labels: Sequence[str] | None = None) -> list[RunData]:
    """Read run directories, labelled by `labels` or by their (unique) names."""
    if not run_dirs:
        raise InputError(None, "RUN_DIR", "give at least one run directory")
    paths = [Path(p) for p in run_dirs]
    if labels is not None and len(labels) != len(paths):
        raise InputError(
            None, "--label", f"give one label per run directory ({len(paths)}); got {len(labels)}"
        )
    names = list(labels) if labels is not None else _unique_labels(paths)
    return [load_run(p, label) for p, label in zip(paths, names, strict=True)]


def figures(runs: Sequence[RunData], *, fmt: str = "png") -> dict[str, Figure]:
    """The five figures, by file name (`<stem>.<fmt>`), and the sixth, `navigation`, where
    a run navigates (`navigates`)."""
    ctx = _context(runs)
    out = {f"{stem}.{fmt}": make(runs, ctx) for stem, make in _FIGURES.items()}
    if any(navigates(r) for r in runs):
        out[f"{NAVIGATION_FIGURE_STEM}.{fmt}"] = navigation(runs, ctx)
    return out


def check_format(fmt: str, dpi: float) -> None:
    if fmt not in FORMATS:
        raise InputError(None, "--format", f"must be one of {', '.join(FORMATS)}; got {fmt!r}")
    if not (isinstance(dpi, int | float) and math.isfinite(dpi) and 10 <= dpi <= 1200):
        raise InputError(
            None, "--dpi", f"must be a resolution in 10..1200 dots per inch; got {dpi}"
        )


def plot_runs(
    run_dirs: Sequence[str | Path],
    out_dir: str | Path,
    *,
    labels: Sequence[str] | None = None,
    fmt: str = "png",
    dpi: float = DPI,
) -> list[Path]:
    """Write the figures for `run_dirs` into `out_dir` (all or none: `figures`) as `fmt` (png, pdf
    or svg) at `dpi` (a PNG is 12 x 9 inches: 1200 x 900 px at 100 dpi); their paths."""
    check_format(fmt, dpi)
    out = Path(out_dir)
    target = {"option": "--out", "replaceable": is_figure_directory, "what": "figure directory"}
    check_target(out, directory=True, **target)
    figs = figures(load_runs(run_dirs, labels), fmt=fmt)

    def writer(fig: Figure) -> Callable[[Path], None]:
        return lambda p: fig.savefig(p, format=fmt, dpi=dpi)

    write_atomically(out, {name: writer(fig) for name, fig in figs.items()}, **target)
    return [out / name for name in figs]
