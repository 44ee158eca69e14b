"""A run as a Rerun recording (`.rrd`, rerun-sdk 0.41): `record_run(result, path)`.

The 3-D scene is in the paper's frames and SI units, like every data file of the project
(docs/frames.md): NED in metres (its `ViewCoordinates` say z is down, so depth is down in the
viewer), the vehicle's frame FRD. The time series are what a reader wants to see: heading,
roll and pitch in degrees (heading from north in [0, 360)), depth as -z so that it points down;
the data files stay in radians. One row per control sample on the `sim_time` timeline. Whole
series go in with `send_columns` (one call per entity), about 50x faster than logging sample
by sample.

The entity tree, the blueprint and the determinism story are in docs/visualization.md.
`read_recording(path)` reads a file back into numpy arrays (the tests use it).
"""

from __future__ import annotations

import hashlib
import json
import math
from collections.abc import Iterable, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np

from sim.dynamics.hydro import ForceLaw, thruster_loads
from sim.errors import InputError, one_line
from sim.outputs.angles import heading_deg
from sim.outputs.atomic import atomic_target
from sim.run.current import current_field, rotations_ned
from sim.run.paper_checks import saturation_mask
from sim.run.result import RunResult
from sim.world.tank import is_basin
from sim.world.vehicle_model import Shape, VehicleGeometry

if TYPE_CHECKING:
    import rerun as rr
    import rerun.blueprint as rrb

TIMELINE = "sim_time"
RRD_NAME = "recording.rrd"
APP_PREFIX = "auvsim"

# --- entity paths (docs/visualization.md) ---------------------------------------------------
WORLD = "/world"
BASIN = "/world/basin"
SURFACE = "/world/water_surface"
FOLLOW_VIEW_NAME = "following the hull"
VEHICLE = "/world/vehicle"
HULL = "/world/vehicle/hull"
SHROUDS = "/world/vehicle/shrouds"
THRUSTERS = "/world/vehicle/thrusters"
TRAIL = "/world/trail"
CURRENT = "/world/current"
WORLD_EVENTS = "/world/events"
EVENTS = "/events"
SERIES = "/series"

# Series: (entity, trajectory column, legend name). Values are the trajectory.csv columns as
# they are (SI units), except the angles, which are logged in degrees (`SERIES_IN_DEGREES`;
# heading from north, in [0, 360)). Legend names are short: the plot's title has the units.
SIGNAL_SERIES: tuple[tuple[str, str, str], ...] = (
    ("/series/speed/u", "u", "u"),
    ("/series/speed/u_cmd", "u_cmd", "command"),
    ("/series/speed/u_r", "u_r", "u_r"),  # through the water: with a current only
    ("/series/depth/z", "z", "−z"),
    ("/series/depth/z_cmd", "z_cmd", "command"),
    ("/series/heading/psi", "psi", "ψ"),
    ("/series/heading/psi_cmd", "psi_cmd", "command"),
    *((f"/series/propellers/n{i}", f"n{i}", f"n{i}") for i in range(1, 5)),
    *((f"/series/lq/uT{i}", f"uT{i}", f"uT{i}") for i in range(1, 5)),
    ("/series/attitude/phi", "phi", "roll φ"),
    ("/series/attitude/theta", "theta", "pitch θ"),
    # The Kalman filter's estimates beside the truth (an LQG run only, sim/run/sensing.py).
    ("/series/speed/u_hat", "u_hat", "û"),
    ("/series/depth/z_hat", "z_hat", "−ẑ"),
    ("/series/heading/psi_hat", "psi_hat", "ψ̂"),
    ("/series/attitude/theta_hat", "theta_hat", "pitch θ̂"),
)
SERIES_IN_DEGREES = frozenset({"psi", "psi_cmd", "psi_hat", "phi", "theta", "theta_hat"})
HEADINGS = frozenset({"psi", "psi_cmd", "psi_hat"})
# Rerun's plots cannot turn an axis over: depth is logged as -z, so that it points down as in
# the figures (Fig. 4, 9), and the plot's title says so.
NEGATED = frozenset({"z", "z_cmd", "z_hat"})
LIMIT_SERIES = ("/series/propellers/n_min", "/series/propellers/n_max")
SATURATION_SERIES = tuple(f"/series/propellers/saturated_n{i}" for i in range(1, 5))
SERIES_GROUPS = ("speed", "depth", "heading", "propellers", "lq", "attitude")

# --- looks (RGBA) -----------------------------------------------------------------------------
# A measured signal and its command: the command in a muted colour, so the two read as a pair.
_SIGNAL_RGBA = (31, 119, 180, 255)
_COMMAND_RGBA = (150, 150, 150, 255)
_PITCH_RGBA = (214, 39, 40, 255)  # roll and pitch share a plot
_THROUGH_WATER_RGBA = (44, 160, 44, 255)  # u_r beside u (over the ground) and the command
_CURRENT_RGBA = (0, 170, 255, 255)
_ESTIMATE_RGBA = (255, 127, 14, 255)  # the filter's estimates, beside the truth
# One colour per thruster, the same in the time series and the 3-D arrows.
_THRUSTER_RGBA = (
    (31, 119, 180, 255),
    (44, 160, 44, 255),
    (148, 103, 189, 255),
    (23, 190, 207, 255),
)
_SATURATED_RGBA = (230, 30, 30, 255)
_DEAD_RGBA = (128, 128, 128, 255)  # a lost or stuck thruster
_LIMIT_RGBA = (200, 60, 60, 255)
_HULL_RGBA = (242, 191, 26, 255)  # the MJCF hull's rgba (0.95 0.75 0.1)
_SHROUD_RGBA = (50, 50, 50, 255)
_TRAIL_RGBA = (255, 140, 0, 255)
_BASIN_RGBA = (140, 150, 165, 255)
_WATER_RGBA = (50, 115, 190, 70)  # translucent: the hull stays visible through it
# Events by kind: a contact or a saturation is a warning, a constraint violation an error,
# anything else (a contact ending, a waypoint reached, ...) information.
_EVENT_RGBA = {"contact": (230, 30, 30, 255), "saturation": (255, 200, 0, 255)}
_VIOLATION_RGBA = (220, 0, 220, 255)
_OTHER_EVENT_RGBA = (120, 200, 255, 255)
_EVENT_LEVEL = {"contact": "WARN", "saturation": "WARN"}

# Sizes in the scene's units (m), chosen relative to the hull so they scale with the model.
_TRAIL_RADIUS_FRACTION = 0.1  # of the hull radius
_ARROW_RADIUS_FRACTION = 0.08
_MARKER_RADIUS_FRACTION = 0.5
_AXES_HULL_LENGTHS = 0.7
_OPEN_WATER_MARGIN_HULL_LENGTHS = 3.0
# A thruster's arrow is one hull diameter long at the bollard pull (n = n_max, u = 0), so the
# arrows are readable next to the hull whatever the coefficient file says.
_ARROW_DIAMETERS_AT_BOLLARD = 1.0
# The current's arrow: one hull length per m/s (a 0.3 m/s current is 0.75 m long for DUSAUV),
# its tail one hull diameter above the body origin (NED up), where the hull cannot hide it.
_CURRENT_HULL_LENGTHS_PER_MPS = 1.0
_CURRENT_ABOVE_HULL_DIAMETERS = 1.0
# The eye looks at the middle of the path from the south-west and above (NED direction),
# from as far as the path is long (at least a few hull lengths), so the whole run is in view.
_EYE_DIRECTION_NED = (-1.0, -0.8, -0.9)
_EYE_MIN_HULL_LENGTHS = 4.0


def recording_ids(result: RunResult) -> tuple[str, str]:
    """(application id, recording id), both from the scenario.

    The application id is `auvsim_<scenario name>`. The recording id is the scenario name
    plus a digest of the scenario content, the parameters and the trajectory, so the same
    scenario gives the same id (reproducible files), and two different runs never share one:
    the viewer merges files with equal recording ids, and shows different ones side by side."""
    h = hashlib.sha256()
    h.update(json.dumps(result.scenario.raw, sort_keys=True, default=str).encode())
    h.update(result.vehicle.params.model_dump_json(by_alias=True).encode())
    h.update(",".join(result.columns).encode())
    h.update(np.ascontiguousarray(result.table, dtype="<f8").tobytes())
    name = result.scenario.name
    return f"{APP_PREFIX}_{name}", f"{name}-{h.hexdigest()[:16]}"


@dataclass(frozen=True)
class SaturationInterval:
    """A stretch where one propeller sits at a limit; each sample holds for one period."""

    thruster: int  # 1..4
    limit: str  # "n_min" or "n_max"
    start_s: float
    end_s: float


def saturation_intervals(
    t: np.ndarray, n: np.ndarray, *, n_min: float, n_max: float, mask: np.ndarray | None = None
) -> list[SaturationInterval]:
    """Intervals where `mask` (rows, 4) holds, split by limit; by default the mask is
    `n` at `n_min` or `n_max` to within 1e-9 rev/s. Sorted by start time, then thruster."""
    t = np.asarray(t, dtype=float)
    n = np.asarray(n, dtype=float)
    at_max = np.abs(n - n_max) < 1e-9
    at_min = np.abs(n - n_min) < 1e-9
    if mask is not None:
        at_max &= mask
        at_min &= mask
    dt = float(np.median(np.diff(t))) if t.size > 1 else 0.0
    out = []
    for i in range(n.shape[1]):
        for limit, hit in (("n_max", at_max[:, i]), ("n_min", at_min[:, i])):
            edges = np.diff(np.concatenate([[0], hit.astype(np.int8), [0]]))
            for a, b in zip(np.flatnonzero(edges == 1), np.flatnonzero(edges == -1), strict=True):
                out.append(SaturationInterval(i + 1, limit, float(t[a]), float(t[b - 1]) + dt))
    out.sort(key=lambda s: (s.start_s, s.thruster))
    return out


@dataclass
class _Event:
    t_s: float
    kind: str
    text: str
    position: np.ndarray


# Keys an event's text leaves out: the time, kind and message it shows anyway, and positions
# (the marker shows those).
_POSITION_KEYS = ("position", "position_m", "pos", "ned_m")
_EVENT_TEXT_SKIP = (
    "t_s",
    "kind",
    "what",
    "message",
    *_POSITION_KEYS,
    "x",
    "y",
    "z",
    "x_m",
    "y_m",
    "z_m",
)


def _event_position(event: dict[str, Any], t: np.ndarray, pos: np.ndarray) -> np.ndarray:
    """An event's NED position: its own if it has one, else the vehicle's at that time."""
    for key in _POSITION_KEYS:
        value = event.get(key)
        if isinstance(value, Sequence) and len(value) == 3:
            return np.asarray(value, dtype=float)
    for keys in (("x", "y", "z"), ("x_m", "y_m", "z_m")):
        if all(isinstance(event.get(k), int | float) for k in keys):
            return np.array([float(event[k]) for k in keys])
    t_s = float(event.get("t_s", t[0]))
    return np.array([np.interp(t_s, t, pos[:, j]) for j in range(3)])


def collect_events(result: RunResult) -> list[_Event]:
    """The run's events (contacts, violations, ...) and its saturation intervals, by time."""
    t = result.column("t")
    pos = np.stack([result.column(c) for c in ("x", "y", "z")], axis=1)
    out = []
    for ev in result.events:
        kind = str(ev.get("kind", "event"))
        what = ev.get("what", ev.get("message", ""))
        rest = {k: v for k, v in ev.items() if k not in _EVENT_TEXT_SKIP}
        text = f"{kind}: {what}" + (f" {json.dumps(rest, default=str)}" if rest else "")
        out.append(_Event(float(ev.get("t_s", t[0])), kind, text, _event_position(ev, t, pos)))
    thrust = result.vehicle.params.thrust
    n = np.stack([result.column(f"n{i}") for i in range(1, 5)], axis=1)
    for s in saturation_intervals(
        t, n, n_min=thrust.n_min, n_max=thrust.n_max, mask=saturation_mask(result)
    ):
        value = thrust.n_max if s.limit == "n_max" else thrust.n_min
        text = (
            f"saturation: thruster {s.thruster} at {s.limit} = {value:g} rev/s for "
            f"{s.end_s - s.start_s:.1f} s ({s.start_s:.1f}-{s.end_s:.1f} s)"
        )
        p = np.array([np.interp(s.start_s, t, pos[:, j]) for j in range(3)])
        out.append(_Event(s.start_s, "saturation", text, p))
    out.sort(key=lambda e: (e.t_s, e.kind, e.text))
    return out


def _quaternions_xyzw(phi: np.ndarray, theta: np.ndarray, psi: np.ndarray) -> np.ndarray:
    """Body-to-NED rotations of zyx Euler angles as Rerun's (x, y, z, w) quaternions."""
    # q = q_z(psi) q_y(theta) q_x(phi), the quaternion of J1 = R_z R_y R_x (eq. 2).
    cr, sr = np.cos(0.5 * phi), np.sin(0.5 * phi)
    cp, sp = np.cos(0.5 * theta), np.sin(0.5 * theta)
    cy, sy = np.cos(0.5 * psi), np.sin(0.5 * psi)
    return np.column_stack(
        [
            sr * cp * cy - cr * sp * sy,
            cr * sp * cy + sr * cp * sy,
            cr * cp * sy - sr * sp * cy,
            cr * cp * cy + sr * sp * sy,
        ]
    )


def _z_to(axis: np.ndarray) -> np.ndarray:
    """(x, y, z, w) quaternion turning +z onto `axis` (Rerun capsules and cylinders run
    along their +z)."""
    axis = np.asarray(axis, dtype=float) / np.linalg.norm(axis)
    z = np.array([0.0, 0.0, 1.0])
    c = float(axis @ z)
    if c < -1.0 + 1e-12:  # antiparallel: any half turn about an axis normal to z
        return np.array([1.0, 0.0, 0.0, 0.0])
    rotvec = np.cross(z, axis)
    s = float(np.linalg.norm(rotvec))
    if s < 1e-15:
        return np.array([0.0, 0.0, 0.0, 1.0])
    half = 0.5 * math.atan2(s, c)
    return np.array([*(rotvec / s * math.sin(half)), math.cos(half)])


def thruster_forces(result: RunResult, geometry: VehicleGeometry) -> np.ndarray:
    """(rows, 4, 3): each thruster's surge force X_Ti (N, eq. 10) along its axis, FRD, times
    the emergence factor kT_i the run recorded (1 without surface effects)."""
    law = ForceLaw.from_params(result.vehicle.params)
    u = result.column("u")
    n = np.stack([result.column(f"n{i}") for i in range(1, 5)], axis=1)
    X = np.array([thruster_loads(law, uk, nk)[0] for uk, nk in zip(u, n, strict=True)])
    if "kT1" in result.columns:
        X = X * np.stack([result.column(f"kT{i}") for i in range(1, 5)], axis=1)
    for j, rows, fault in _fault_rows(result, ("degraded",)):
        X[rows, j] *= float(fault["thrust_factor"])
    return X[:, :, None] * geometry.thruster_axes[None, :, :]


def arrow_metres_per_newton(result: RunResult, geometry: VehicleGeometry) -> float:
    """The arrow scale: one hull diameter at the bollard pull (n_max, u = 0)."""
    thrust = result.vehicle.params.thrust
    law = ForceLaw.from_params(result.vehicle.params)
    bollard = float(np.max(np.abs(thruster_loads(law, 0.0, np.full(4, thrust.n_max))[0])))
    return _ARROW_DIAMETERS_AT_BOLLARD * 2.0 * geometry.hull.radius / bollard


def default_eye(result: RunResult, hull: Shape) -> tuple[np.ndarray, np.ndarray]:
    """(eye position, look target) in NED framing the whole path."""
    pos = np.stack([result.column(c) for c in ("x", "y", "z")], axis=1)
    lo, hi = pos.min(axis=0), pos.max(axis=0)
    target = (lo + hi) / 2.0
    hull_length = 2.0 * (hull.half_length + hull.radius)
    distance = max(float(np.linalg.norm(hi - lo)), _EYE_MIN_HULL_LENGTHS * hull_length)
    direction = np.array(_EYE_DIRECTION_NED) / np.linalg.norm(_EYE_DIRECTION_NED)
    return target + distance * direction, target


# Plots whose lines take the thrusters' colours (as the 3-D arrows do) need no legend.
_NO_LEGEND = frozenset({"propellers", "lq"})
# The follow view's eye, from the hull at the start: behind, to port and above (body FRD
# directions, in hull lengths).
_FOLLOW_EYE_HULL_LENGTHS = (-2.0, -1.5, -1.0)


def follow_eye_of(result: RunResult, hull: Shape) -> tuple[np.ndarray, np.ndarray]:
    """(eye, look target) in NED of the view that follows the hull, at the start."""
    start = np.array([result.column(c)[0] for c in ("x", "y", "z")])
    psi = float(result.column("psi")[0])
    hull_length = 2.0 * (hull.half_length + hull.radius)
    back, side, up = (hull_length * k for k in _FOLLOW_EYE_HULL_LENGTHS)
    c, s = math.cos(psi), math.sin(psi)
    offset = np.array([back * c - side * s, back * s + side * c, up])
    return start + offset, start


def default_blueprint(
    result: RunResult,
    *,
    geometry: VehicleGeometry | None = None,
    event_kinds: Iterable[str] = (),
) -> rrb.Blueprint:
    """The 3-D view beside the time series; the trail and the event markers keep their history
    (a per-entity visible time range from the start to the cursor); time panel on sim_time."""
    # rerun takes a while to import; only the functions that record or read need it.
    import rerun as rr
    import rerun.blueprint as rrb

    history = rrb.VisibleTimeRanges(
        [
            rrb.VisibleTimeRange(
                TIMELINE,
                start=rrb.TimeRangeBoundary.infinite(),
                end=rrb.TimeRangeBoundary.cursor_relative(),
            )
        ]
    )
    overrides: dict[str, Any] = {TRAIL: history}
    for kind in sorted(set(event_kinds)):
        overrides[f"{WORLD_EVENTS}/{kind}"] = history
    position, target = default_eye(result, (geometry or result.geometry).hull)
    tank = result.tank
    grid: Any = None
    if is_basin(tank):
        # A 1 m grid on the basin floor gives depth a scale (plane: n . p + d = 0).
        grid = rrb.LineGrid3D(
            visible=True, spacing=1.0, plane=rr.components.Plane3D((0.0, 0.0, 1.0), -tank.floor_z_m)
        )
    view3d = rrb.Spatial3DView(
        origin=WORLD,
        name="vehicle in the basin (NED)",
        overrides=overrides,
        line_grid=grid,
        eye_controls=rrb.EyeControls3D(
            position=tuple(position),
            look_target=tuple(target),
            eye_up=(0.0, 0.0, -1.0),
        ),
    )
    # Beside the overview, a view whose eye follows the hull: from behind, to port and above
    # the start, a few hull lengths away, tracking /world/vehicle as it moves.
    follow_eye, follow_target = follow_eye_of(result, (geometry or result.geometry).hull)
    follow = rrb.Spatial3DView(
        origin=WORLD,
        name=FOLLOW_VIEW_NAME,
        overrides=overrides,
        line_grid=grid,
        eye_controls=rrb.EyeControls3D(
            position=tuple(follow_eye),
            look_target=tuple(follow_target),
            eye_up=(0.0, 0.0, -1.0),
            tracking_entity=VEHICLE,
        ),
    )
    names = {
        "speed": "speed u (m/s)",
        "depth": "depth, down (−z, m)",
        "heading": "heading ψ (deg from north)",
        "propellers": "propellers n (rev/s), red: saturated",
        "lq": "LQ outputs u_T",
        "attitude": "roll φ, pitch θ (deg)",
    }
    plots = [
        rrb.TimeSeriesView(
            origin=f"{SERIES}/{g}",
            name=names[g],
            # Small legends in a corner; none where the colours are the thrusters'.
            plot_legend=rrb.PlotLegend(
                corner=rrb.components.Corner2D.RightBottom, visible=g not in _NO_LEGEND
            ),
        )
        for g in SERIES_GROUPS
        if g != "lq" or "uT1" in result.columns
    ]
    return rrb.Blueprint(
        rrb.Horizontal(
            rrb.Vertical(
                rrb.Horizontal(view3d, follow, column_shares=[3, 2]),
                rrb.TextLogView(origin=EVENTS, name="events"),
                row_shares=[4, 1],
            ),
            rrb.Grid(*plots, grid_columns=2),
            column_shares=[3, 2],
        ),
        rrb.TimePanel(timeline=TIMELINE, expanded=True),
        rrb.BlueprintPanel(state="collapsed"),
        rrb.SelectionPanel(state="collapsed"),
        collapse_panels=False,
    )


def is_recording_file(path: Path) -> bool:
    """A file that starts like a Rerun recording (its magic bytes, RRF...): a previous
    recording, which a new one may replace."""
    try:
        with Path(path).open("rb") as f:
            return f.read(3) == b"RRF"
    except OSError:
        return False


def record_run(
    result: RunResult,
    path: str | Path,
    *,
    application_id: str | None = None,
    recording_id: str | None = None,
) -> Path:
    """Write the run as an `.rrd` file at `path` (atomically: a finished file or none; an
    existing file there is replaced only if it is a recording).

    The ids default to `recording_ids(result)`. Returns the path."""
    path = Path(path)
    if path.suffix != ".rrd":
        raise InputError(path, None, "a Rerun recording must end in .rrd")
    with atomic_target(path, replaceable=is_recording_file, what="Rerun recording") as tmp:
        write_recording(result, tmp, application_id=application_id, recording_id=recording_id)
    return path


def write_recording(
    result: RunResult,
    path: Path,
    *,
    application_id: str | None = None,
    recording_id: str | None = None,
) -> None:
    """Write the run's recording to `path` as it is (`record_run` makes it atomic)."""
    # rerun takes a while to import; only the functions that record or read need it.
    import rerun as rr

    app_id, rec_id = recording_ids(result)
    app_id = application_id or app_id
    rec_id = recording_id or rec_id
    events = collect_events(result)
    geometry = result.geometry
    blueprint = default_blueprint(result, geometry=geometry, event_kinds=(e.kind for e in events))
    # No automatic properties: they hold the wall-clock start time.
    rec = rr.RecordingStream(app_id, recording_id=rec_id, send_properties=False)
    rec.save(path, default_blueprint=blueprint)
    _log_run(rec, result, geometry, events)
    rec.flush()
    rec.disconnect()


def _log_run(
    rec: rr.RecordingStream, result: RunResult, geometry: VehicleGeometry, events: list[_Event]
) -> None:
    # rerun takes a while to import; only the functions that record or read need it.
    import rerun as rr

    sc = result.scenario
    rec.send_recording_name(sc.name)
    rec.send_property(
        "scenario",
        rr.AnyValues(
            name=sc.name,
            file=str(sc.path),
            description=sc.description,
            status=result.status,
            message=result.message,
            rows=int(result.table.shape[0]),
        ),
    )
    t = result.column("t")
    times = [rr.TimeColumn(TIMELINE, duration=t)]
    _log_scene(rec, result, geometry)
    pos = np.stack([result.column(c) for c in ("x", "y", "z")], axis=1)
    quat = _quaternions_xyzw(result.column("phi"), result.column("theta"), result.column("psi"))
    rec.send_columns(
        VEHICLE, indexes=times, columns=rr.Transform3D.columns(translation=pos, quaternion=quat)
    )
    if len(t) > 1:
        segments = np.stack([pos[:-1], pos[1:]], axis=1)
        rec.send_columns(
            TRAIL,
            indexes=[rr.TimeColumn(TIMELINE, duration=t[1:])],
            columns=rr.LineStrips3D.columns(
                strips=segments,
                colors=[_TRAIL_RGBA] * len(segments),
                radii=[_TRAIL_RADIUS_FRACTION * geometry.hull.radius] * len(segments),
            ),
        )
    _log_thrusters(rec, result, geometry, times)
    _log_current(rec, result, geometry, times)
    _log_series(rec, result, times)
    _log_events(rec, events, geometry)


def _log_scene(rec: rr.RecordingStream, result: RunResult, geometry: VehicleGeometry) -> None:
    """Static: frame convention, basin, water surface, hull and shrouds."""
    # rerun takes a while to import; only the functions that record or read need it.
    import rerun as rr

    rec.log(WORLD, rr.ViewCoordinates.FRD, static=True)
    tank = result.tank
    if is_basin(tank):
        lo = np.array([tank.north_min_m, tank.east_min_m, tank.surface_z_m])
        hi = np.array([tank.north_max_m, tank.east_max_m, tank.floor_z_m])
        rec.log(
            BASIN,
            rr.Boxes3D(
                centers=[(lo + hi) / 2.0],
                half_sizes=[(hi - lo) / 2.0],
                colors=[_BASIN_RGBA],
                fill_mode=rr.components.FillMode.MajorWireframe,
                labels=[f"basin {hi[0] - lo[0]:g} x {hi[1] - lo[1]:g} x {hi[2] - lo[2]:g} m"],
            ),
            static=True,
        )
    if tank is not None:
        if is_basin(tank):
            (n0, e0), (n1, e1) = lo[:2], hi[:2]
        else:
            # Open water: a patch of surface around the path, a few hull lengths beyond it.
            pos = np.stack([result.column(c) for c in ("x", "y")], axis=1)
            margin = (
                _OPEN_WATER_MARGIN_HULL_LENGTHS
                * 2.0
                * (geometry.hull.half_length + geometry.hull.radius)
            )
            (n0, e0), (n1, e1) = pos.min(axis=0) - margin, pos.max(axis=0) + margin
        z = tank.surface_z_m
        rec.log(
            SURFACE,
            rr.Mesh3D(
                vertex_positions=[(n0, e0, z), (n1, e0, z), (n1, e1, z), (n0, e1, z)],
                triangle_indices=[(0, 1, 2), (0, 2, 3)],
                albedo_factor=_WATER_RGBA,
            ),
            static=True,
        )
    h = geometry.hull
    rec.log(
        HULL,
        rr.Capsules3D(
            lengths=[2.0 * h.half_length],
            radii=[h.radius],
            translations=[h.center - h.half_length * h.axis],
            quaternions=[_z_to(h.axis)],
            colors=[_HULL_RGBA],
            fill_mode=rr.components.FillMode.Solid,
        ),
        static=True,
    )
    if geometry.shrouds:
        s = geometry.shrouds
        rec.log(
            SHROUDS,
            rr.Cylinders3D(
                lengths=[2.0 * c.half_length for c in s],
                radii=[c.radius for c in s],
                centers=[c.center for c in s],
                quaternions=[_z_to(c.axis) for c in s],
                colors=[_SHROUD_RGBA] * len(s),
                fill_mode=rr.components.FillMode.Solid,
            ),
            static=True,
        )
    # Body axes (FRD) a little longer than the half hull, so x pokes out of the nose.
    rec.log(
        VEHICLE,
        rr.TransformAxes3D(_AXES_HULL_LENGTHS * 2.0 * (h.half_length + h.radius)),
        static=True,
    )


def _log_thrusters(
    rec: rr.RecordingStream,
    result: RunResult,
    geometry: VehicleGeometry,
    times: list[rr.TimeColumn],
) -> None:
    """Four arrows at the sites, X_Ti along each axis, red while the propeller is saturated.

    Each arrow lies aft of its site, where the hull cannot hide it: forward thrust ends at
    the site (it pushes the thruster), reverse thrust starts there (it pulls it aft)."""
    # rerun takes a while to import; only the functions that record or read need it.
    import rerun as rr

    rows = result.table.shape[0]
    vectors = thruster_forces(result, geometry) * arrow_metres_per_newton(result, geometry)
    forward = np.einsum("kij,ij->ki", vectors, geometry.thruster_axes) > 0.0
    origins = geometry.thruster_positions[None, :, :] - np.where(forward[:, :, None], vectors, 0.0)
    colors = np.where(
        saturation_mask(result)[:, :, None],
        np.array(_SATURATED_RGBA)[None, None, :],
        np.array(_THRUSTER_RGBA)[None, :, :],
    )
    # A lost or stuck thruster no longer follows its command: its arrow turns grey.
    colors = np.where(dead_thrusters(result)[:, :, None], np.array(_DEAD_RGBA), colors)
    colors = colors.astype(np.uint8)
    radius = _ARROW_RADIUS_FRACTION * geometry.hull.radius
    rec.log(
        THRUSTERS,
        rr.Arrows3D.from_fields(
            labels=[f"T{i}" for i in range(1, 5)], show_labels=False, radii=[radius] * 4
        ),
        static=True,
    )
    rec.send_columns(
        THRUSTERS,
        indexes=times,
        columns=rr.Arrows3D.columns(
            vectors=vectors.reshape(-1, 3),
            origins=origins.reshape(-1, 3),
            colors=colors.reshape(-1, 4),
        ).partition([4] * rows),
    )


def _fault_rows(result: RunResult, kinds: tuple[str, ...]) -> list[tuple[int, np.ndarray, dict]]:
    """(thruster index, rows from the fault's onset on, the fault) for the run's faults of
    `kinds`."""
    if result.faults is None:
        return []
    t = result.column("t")
    return [
        (int(f["thruster"]) - 1, t >= float(f["t_s"]) - 1e-9, f)
        for f in result.faults["faults"]
        if f["kind"] in kinds
    ]


def dead_thrusters(result: RunResult) -> np.ndarray:
    """(rows, 4) bool: the thruster is lost or stuck at that sample (its fault has begun)."""
    dead = np.zeros((result.table.shape[0], 4), dtype=bool)
    for j, rows, _ in _fault_rows(result, ("lost", "stuck")):
        dead[rows, j] = True
    return dead


def current_at_vehicle(result: RunResult) -> np.ndarray | None:
    """(rows, 3) the current at the body origin, NED (m/s), from the trajectory's absolute and
    relative velocities: c = R (v - v_r); None without a current."""
    if "u_r" not in result.columns:
        return None
    R = rotations_ned(result.column("phi"), result.column("theta"), result.column("psi"))
    v = np.column_stack([result.column(c) for c in ("u", "v", "w")])
    v_r = np.column_stack([result.column(c) for c in ("u_r", "v_r", "w_r")])
    return np.einsum("nij,nj->ni", R, v - v_r)


def current_arrow_metres_per_mps(geometry: VehicleGeometry) -> float:
    """The current arrow's scale: one hull length per m/s."""
    h = geometry.hull
    return _CURRENT_HULL_LENGTHS_PER_MPS * 2.0 * (h.half_length + h.radius)


def _log_current(
    rec: rr.RecordingStream,
    result: RunResult,
    geometry: VehicleGeometry,
    times: list[rr.TimeColumn],
) -> None:
    """The current at the vehicle as an arrow (NED, one hull length per m/s) above the hull:
    its entity follows the vehicle's position; the arrow is static when the current is the
    same everywhere and always (no depth profile, no variation), else one per sample."""
    # rerun takes a while to import; only the functions that record or read need it.
    import rerun as rr

    c = current_at_vehicle(result)
    field = current_field(result.scenario)
    if c is None or field is None:
        return
    scale = current_arrow_metres_per_mps(geometry)
    pos = np.stack([result.column(k) for k in ("x", "y", "z")], axis=1)
    lift = np.array([0.0, 0.0, -_CURRENT_ABOVE_HULL_DIAMETERS * 2.0 * geometry.hull.radius])
    rec.send_columns(CURRENT, indexes=times, columns=rr.Transform3D.columns(translation=pos + lift))
    style = {"colors": [_CURRENT_RGBA], "radii": [_ARROW_RADIUS_FRACTION * geometry.hull.radius]}
    if field.steady and field.uniform:
        vector = np.asarray(field.velocity_ned, dtype=float) * scale
        rec.log(
            CURRENT,
            rr.Arrows3D(vectors=[vector], origins=[(0.0, 0.0, 0.0)], labels=["current"], **style),
            static=True,
        )
        return
    rec.log(CURRENT, rr.Arrows3D.from_fields(labels=["current"], **style), static=True)
    rec.send_columns(
        CURRENT,
        indexes=times,
        columns=rr.Arrows3D.columns(vectors=c * scale, origins=np.zeros_like(c)),
    )


def series_values(result: RunResult, column: str) -> np.ndarray:
    """A trajectory column as its time series shows it: angles in degrees, heading from north
    in [0, 360); depth as -z (deeper is lower); everything else as in trajectory.csv."""
    values = result.column(column)
    if column in NEGATED:
        return -values
    if column in HEADINGS:
        return heading_deg(values)
    if column in SERIES_IN_DEGREES:
        return np.degrees(values)
    return values


def _log_series(rec: rr.RecordingStream, result: RunResult, times: list[rr.TimeColumn]) -> None:
    # rerun takes a while to import; only the functions that record or read need it.
    import rerun as rr

    for entity, column, name in SIGNAL_SERIES:
        if column not in result.columns:
            continue
        if column.startswith("n") and column[1:].isdigit():
            color = _THRUSTER_RGBA[int(column[1:]) - 1]
        elif column.startswith("uT"):
            color = _THRUSTER_RGBA[int(column[2:]) - 1]
        elif column == "theta":
            color = _PITCH_RGBA
        elif column == "u_r":
            color = _THROUGH_WATER_RGBA
        elif column.endswith("_hat"):
            color = _ESTIMATE_RGBA
        else:
            color = _COMMAND_RGBA if column.endswith("_cmd") else _SIGNAL_RGBA
        rec.log(entity, rr.SeriesLines(colors=[color], names=[name]), static=True)
        rec.send_columns(
            entity, indexes=times, columns=rr.Scalars.columns(scalars=series_values(result, column))
        )
    t = result.column("t")
    thrust = result.vehicle.params.thrust
    ends = [rr.TimeColumn(TIMELINE, duration=[t[0], t[-1]])]
    for entity, value, label in zip(
        LIMIT_SERIES, (thrust.n_min, thrust.n_max), ("n_min", "n_max"), strict=True
    ):
        rec.log(
            entity,
            rr.SeriesLines(colors=[_LIMIT_RGBA], names=[label]),
            static=True,
        )
        rec.send_columns(entity, indexes=ends, columns=rr.Scalars.columns(scalars=[value, value]))
    mask = saturation_mask(result)
    for i, entity in enumerate(SATURATION_SERIES):
        rows = np.flatnonzero(mask[:, i])
        if rows.size == 0:
            continue
        rec.log(
            entity,
            rr.SeriesPoints(colors=[_SATURATED_RGBA], names=[f"n{i + 1} sat."]),
            static=True,
        )
        rec.send_columns(
            entity,
            indexes=[rr.TimeColumn(TIMELINE, duration=t[rows])],
            columns=rr.Scalars.columns(scalars=result.column(f"n{i + 1}")[rows]),
        )


def _event_level(kind: str) -> str:
    if "violation" in kind:
        return "ERROR"
    return _EVENT_LEVEL.get(kind, "INFO")


def _event_rgba(kind: str) -> tuple[int, int, int, int]:
    if "violation" in kind:
        return _VIOLATION_RGBA
    return _EVENT_RGBA.get(kind, _OTHER_EVENT_RGBA)


def _log_events(rec: rr.RecordingStream, events: list[_Event], geometry: VehicleGeometry) -> None:
    """Text entries on /events and a marker per event in the 3-D scene."""
    # rerun takes a while to import; only the functions that record or read need it.
    import rerun as rr

    if not events:
        return
    rec.send_columns(
        EVENTS,
        indexes=[rr.TimeColumn(TIMELINE, duration=[e.t_s for e in events])],
        columns=rr.TextLog.columns(
            text=[e.text for e in events],
            level=[_event_level(e.kind) for e in events],
        ),
    )
    radius = _MARKER_RADIUS_FRACTION * geometry.hull.radius
    for kind in sorted({e.kind for e in events}):
        sel = [e for e in events if e.kind == kind]
        rec.send_columns(
            f"{WORLD_EVENTS}/{kind}",
            indexes=[rr.TimeColumn(TIMELINE, duration=[e.t_s for e in sel])],
            columns=rr.Points3D.columns(
                positions=np.array([e.position for e in sel]),
                colors=[_event_rgba(kind)] * len(sel),
                radii=[radius] * len(sel),
                labels=[kind] * len(sel),
            ),
        )


# --- reading back -----------------------------------------------------------------------------
@dataclass
class EntityData:
    """One entity's logged data: `times` (s, on sim_time; None if static) and per-component
    rows (`columns["Scalars:scalars"][k]` is row k's list of values)."""

    times: np.ndarray | None = None
    columns: dict[str, list] = field(default_factory=dict)
    static: dict[str, list] = field(default_factory=dict)

    def scalars(self) -> np.ndarray:
        """A Scalars series as a flat array (one value per row)."""
        return np.array([row[0] for row in self.columns["Scalars:scalars"]], dtype=float)

    def rows(self, component: str) -> list:
        return self.columns[component]


@dataclass
class Recording:
    """An `.rrd` file's recording store, and which stores the file holds."""

    application_id: str
    recording_id: str
    blueprint_ids: list[str]
    entities: dict[str, EntityData]

    def __getitem__(self, entity: str) -> EntityData:
        return self.entities[entity]


def check_rrd(path: str | Path) -> Path:
    """`path` if it is a readable `.rrd` with a recording in it, else `InputError`."""
    # rerun takes a while to import; only the functions that record or read need it.
    from rerun.chunk import RrdReader

    path = Path(path)
    if not path.exists():
        raise InputError(path, None, "recording not found")
    if path.is_dir():
        raise InputError(path, None, "is a directory, not an .rrd file")
    if path.suffix != ".rrd":
        raise InputError(path, None, "not an .rrd file (the viewer tells files by extension)")
    try:
        recordings = RrdReader(path).recordings()
    except Exception as exc:  # rerun raises ValueError/OSError with its decoder's message
        raise InputError(path, None, f"not a Rerun recording: {one_line(exc)}") from None
    if not recordings:
        raise InputError(path, None, "holds no recording")
    return path


def read_recording(path: str | Path) -> Recording:
    """Read an `.rrd`'s first recording: every entity's rows, sorted by sim_time."""
    # rerun takes a while to import; only the functions that record or read need it.
    from rerun.chunk import RrdReader

    path = check_rrd(path)
    reader = RrdReader(path)
    store = reader.recordings()[0]
    parts: dict[str, list[tuple[np.ndarray | None, dict[str, list]]]] = {}
    for chunk in reader.stream(store=store):
        batch = chunk.to_record_batch()
        cols = {}
        times = None
        for f, col in zip(batch.schema, batch.columns, strict=True):
            kind = (f.metadata or {}).get(b"rerun:kind", b"").decode()
            if f.name == TIMELINE:
                times = col.cast("int64").to_numpy() / 1e9
            elif kind == "data":
                cols[f.name] = col.to_pylist()
        parts.setdefault(chunk.entity_path, []).append((None if chunk.is_static else times, cols))
    entities = {}
    for entity, chunks in parts.items():
        data = EntityData()
        temporal = [(ts, c) for ts, c in chunks if ts is not None]
        for ts, c in chunks:
            if ts is None:
                data.static.update(c)
        if temporal:
            t_all = np.concatenate([ts for ts, _ in temporal])
            order = np.argsort(t_all, kind="stable")
            data.times = t_all[order]
            names = sorted({k for _, c in temporal for k in c})
            for name in names:
                rows: list = []
                for ts, c in temporal:
                    rows.extend(c.get(name, [None] * len(ts)))
                data.columns[name] = [rows[k] for k in order]
        entities[entity] = data
    return Recording(
        application_id=store.application_id,
        recording_id=store.recording_id,
        blueprint_ids=[b.recording_id for b in reader.blueprints()],
        entities=dict(sorted(entities.items())),
    )
