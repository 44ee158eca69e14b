"""Writing a run as a Rerun recording (`.rrd`, rerun-sdk 0.41): `record_run(result, path)`.

One row per control sample on the `sim_time` timeline. Whole series go in with `send_columns`
(one call per entity), about 50x faster than logging sample by sample. What is drawn where
is the layout of sim/outputs/recording/layout.py; everything drawn is read from the
`RunResult` (its table and its typed records), nothing recomputed from the simulator.

A vehicle of named actuators (fins and propellers: the REMUS 100) is drawn from its MJCF's
visual geoms (its spheroid, nose and propeller disc, as the Heavy's frame), each fin's boxes
turned about the fin's rotation axis through its site by its logged deflection, an arrow per
actuator (its force from the dynamics' law at the logged values) and one plot per actuator
against its limits (a fin's angle in degrees, as the attitude's; the data stay in radians).
"""

from __future__ import annotations

import errno
import json
import math
import os
import re
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import TYPE_CHECKING

import mujoco
import numpy as np

from sim.dynamics.fossen import actuator_force
from sim.dynamics.fossen_data import FossenVehicle
from sim.dynamics.hydro import ForceLaw, thruster_loads
from sim.dynamics.kinematics import rotations_ned
from sim.errors import InputError, one_line
from sim.outputs.atomic import atomic_target
from sim.outputs.recording.layout import (
    ARROW_DIAMETERS_AT_BOLLARD,
    ARROW_DIAMETERS_AT_LIMIT,
    ARROW_RADIUS_FRACTION,
    AXES_HULL_LENGTHS,
    BASIN,
    BASIN_RGBA,
    COMMAND_RGBA,
    CURRENT,
    CURRENT_ABOVE_HULL_DIAMETERS,
    CURRENT_HULL_LENGTHS_PER_MPS,
    CURRENT_RGBA,
    DEAD_RGBA,
    ELLIPSE_EVERY_S,
    ELLIPSE_THICKNESS_FRACTION,
    ESTIMATE_ELLIPSE,
    ESTIMATE_ELLIPSE_RGBA,
    ESTIMATE_RGBA,
    ESTIMATE_TRAIL,
    ESTIMATE_TRAIL_RGBA,
    EVENT_LABEL_SPACING_EYE_FRACTION,
    EVENT_LABEL_SPACING_HULL_LENGTHS,
    EVENT_LABELS,
    EVENT_LEVEL,
    EVENT_RGBA,
    EVENTS,
    FINS,
    FOLLOW_ANCHOR,
    FOLLOW_ARROW_LENGTH_FRACTION,
    FOLLOW_ARROW_RADIUS_FRACTION,
    FOLLOW_EVENTS,
    FOLLOW_MARKER_RADIUS_FRACTION,
    FOLLOW_THRUSTERS,
    FRAME_BOXES,
    FRAME_CYLINDERS,
    FRAME_ELLIPSOIDS,
    HULL,
    HULL_ENVELOPE_RGBA,
    HULL_RGBA,
    LIMIT_RGBA,
    MARKER_RADIUS_FRACTION,
    NAMED,
    NAVIGATION_SERIES,
    OPEN_WATER_MARGIN_HULL_LENGTHS,
    OTHER_EVENT_RGBA,
    PITCH_RGBA,
    SATURATED_RGBA,
    SHROUDS,
    SIGNAL_RGBA,
    SURFACE,
    THROUGH_WATER_RGBA,
    THRUSTERS,
    TIMELINE,
    TRAIL,
    TRAIL_RADIUS_FRACTION,
    TRAIL_RGBA,
    VEHICLE,
    VIOLATION_RGBA,
    WATER_RGBA,
    WORLD,
    WORLD_EVENTS,
    actuator_family,
    actuator_plots,
    default_blueprint,
    default_eye,
    follow_anchor_points,
    limit_series,
    panel_values,
    recording_ids,
    saturation_series,
    series_group,
    series_values,
    signal_series,
    thruster_rgba,
)
from sim.outputs.recording.read import is_recording_file
from sim.outputs.thruster_places import thruster_places
from sim.run.paper_checks import saturation_mask
from sim.run.records import ForceArrows
from sim.run.result import RunResult, thruster_columns
from sim.run.setup import current_field
from sim.run.warnings import actuator_value_text
from sim.world.frames import FLIP, rotation_ned_from_mj
from sim.world.tank import is_basin
from sim.world.vehicle_model import Shape, VehicleGeometry, load_spec, vehicle_body

if TYPE_CHECKING:
    import rerun as rr


@dataclass(frozen=True)
class SaturationInterval:
    """A stretch where one thruster sits at a limit; each sample holds for one period."""

    thruster: int  # 1..K
    # "n_min" or "n_max"; "T_min" or "T_max" for thrusters told a thrust; "min" or "max" for
    # named actuators (each in its own unit)
    limit: str
    start_s: float
    end_s: float


# The limits' names by actuator family (sim/outputs/recording/layout.py::actuator_family):
# (lower, upper, unit).
# Named actuators have a unit each (RunResult.actuator_units), so none here.
LIMIT_NAMES = {
    "n": ("n_min", "n_max", "rev/s"),
    "T": ("T_min", "T_max", "N"),
    NAMED: ("min", "max", ""),
}


def saturation_intervals(
    t: np.ndarray,
    n: np.ndarray,
    *,
    n_min: float | np.ndarray,
    n_max: float | np.ndarray,
    mask: np.ndarray | None = None,
    actuators: str = "n",
) -> list[SaturationInterval]:
    """Intervals where `mask` (rows, K) holds, split by limit; by default the mask is
    `n` at `n_min` or `n_max` to within 1e-9 of their unit. The limits are one for all
    thrusters or one each ((K,)); `actuators` names them (`LIMIT_NAMES`). Sorted by start
    time, then thruster."""
    t = np.asarray(t, dtype=float)
    n = np.asarray(n, dtype=float)
    at_max = np.abs(n - n_max) < 1e-9
    at_min = np.abs(n - n_min) < 1e-9
    if mask is not None:
        at_max &= mask
        at_min &= mask
    dt = float(np.median(np.diff(t))) if t.size > 1 else 0.0
    lower, upper, _ = LIMIT_NAMES[actuators]
    out = []
    for i in range(n.shape[1]):
        for limit, hit in ((upper, at_max[:, i]), (lower, at_min[:, i])):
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


def collect_events(result: RunResult) -> list[_Event]:
    """The run's events (contacts, violations, ...) and its saturation intervals, by time."""
    t = result.column("t")
    pos = np.stack([result.column(c) for c in ("x", "y", "z")], axis=1)
    out = []
    for ev in result.events:
        details = ev.details()
        text = f"{ev.kind}: {ev.what}" + (f" {json.dumps(details, default=str)}" if details else "")
        where = ev.position_m
        if where is None:  # where the vehicle was then
            where = tuple(float(np.interp(ev.t_s, t, pos[:, j])) for j in range(3))
        out.append(_Event(float(ev.t_s), ev.kind, text, np.asarray(where, dtype=float)))
    family = actuator_family(result)
    lo, hi = result.thruster_limits()
    _, upper, unit = LIMIT_NAMES[family]
    n = actuator_values(result)
    for s in saturation_intervals(
        t, n, n_min=lo, n_max=hi, mask=saturation_mask(result), actuators=family
    ):
        value = (hi if s.limit == upper else lo)[s.thruster - 1]
        if family == NAMED:
            i = s.thruster - 1
            said = actuator_value_text(value, result.actuator_units[i])
            what = f"{result.actuator_columns[i]} at its {s.limit} {said}"
        else:
            what = f"thruster {s.thruster} at {s.limit} = {value:g} {unit}"
        during = f"{s.end_s - s.start_s:.1f} s ({s.start_s:.1f}-{s.end_s:.1f} s)"
        text = f"saturation: {what} for {during}"
        p = np.array([np.interp(s.start_s, t, pos[:, j]) for j in range(3)])
        out.append(_Event(s.start_s, "saturation", text, p))
    out.sort(key=lambda e: (e.t_s, e.kind, e.text))
    return out


@dataclass
class EventLabel:
    """One label of the 3-D scene, for every event near its place: where it stands (the first
    of its events' places), and its text from each time on (`times`, `texts`): the kinds of
    the events so far, in the order they came, with their counts."""

    anchor: np.ndarray
    times: list[float]
    texts: list[str]
    counts: dict[str, int]


def event_label_spacing(result: RunResult, geometry: VehicleGeometry) -> float:
    """How far apart (m) two labels stand at least: EVENT_LABEL_SPACING_EYE_FRACTION of the
    overview eye's distance, and at least EVENT_LABEL_SPACING_HULL_LENGTHS hull lengths."""
    h = geometry.hull
    eye, target = default_eye(result, h)
    return max(
        EVENT_LABEL_SPACING_EYE_FRACTION * float(np.linalg.norm(eye - target)),
        EVENT_LABEL_SPACING_HULL_LENGTHS * 2.0 * (h.half_length + h.radius),
    )


def event_labels(events: list[_Event], spacing: float) -> list[EventLabel]:
    """The events' labels, no two nearer than `spacing` (m): in time order, an event joins the
    nearest label within `spacing` of it (its text counts it from the event's time on), else
    it starts a label of its own where it happened."""
    labels: list[EventLabel] = []
    for e in events:
        near = [(float(np.linalg.norm(e.position - lb.anchor)), k) for k, lb in enumerate(labels)]
        near = [d for d in near if d[0] < spacing]
        if near:
            label = labels[min(near)[1]]
        else:
            label = EventLabel(np.asarray(e.position, dtype=float), [], [], {})
            labels.append(label)
        label.counts[e.kind] = label.counts.get(e.kind, 0) + 1
        text = ", ".join(f"{k} ×{n}" if n > 1 else k for k, n in label.counts.items())
        if label.times and label.times[-1] == e.t_s:
            label.texts[-1] = text  # events at one time: the label shows them all at once
        else:
            label.times.append(e.t_s)
            label.texts.append(text)
    return labels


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


def _per_thruster(result: RunResult, family: str) -> np.ndarray:
    """(rows, K) the run's columns of a thruster family (n1..nK, T1..TK, kT1..kTK)."""
    return np.stack([result.column(c) for c in thruster_columns(family, result.thrusters)], axis=1)


def actuator_values(result: RunResult) -> np.ndarray:
    """(rows, K) what the actuators did, in their columns' units (`RunResult.actuator_columns`:
    n1..nK, T1..TK, or each named actuator's)."""
    return np.stack([result.column(c) for c in result.actuator_columns], axis=1)


def _velocities(result: RunResult) -> tuple[np.ndarray, np.ndarray]:
    """(nu, nu_r), each (rows, 6): the velocity over the ground and through the water (its
    linear part u_r, v_r, w_r with a current; nu itself without one), body FRD."""
    nu = np.stack([result.column(c) for c in ("u", "v", "w", "p", "q", "r")], axis=1)
    nu_r = nu.copy()
    if "u_r" in result.columns:
        nu_r[:, :3] = np.stack([result.column(c) for c in ("u_r", "v_r", "w_r")], axis=1)
    return nu, nu_r


def named_actuator_forces(
    result: RunResult, values: np.ndarray, nu: np.ndarray, nu_r: np.ndarray
) -> np.ndarray:
    """(..., K, 3) each named actuator's force (N, body FRD) at `values` (..., K), by the
    dynamics' own law (sim/dynamics/fossen.py::actuator_force) with only that actuator
    acting: a fin's lift and drag, a propeller's thrust, a thruster's push."""
    model = result.vehicle.model
    values = np.asarray(values, dtype=float)
    K = values.shape[-1]
    out = np.empty((*values.shape, 3))
    for k in range(K):
        alone = np.zeros_like(values)
        alone[..., k] = values[..., k]
        out[..., k, :] = actuator_force(model, alone, nu, nu_r)[..., :3]
    return out


def thruster_forces(result: RunResult, geometry: VehicleGeometry) -> np.ndarray:
    """(rows, K, 3): each thruster's surge force X_Ti (N, eq. 10) along its axis, FRD, times
    the emergence factor kT_i the run recorded (1 without surface effects).

    Thrusters told a thrust (the fossen family) log the thrust acting, T1..TK: it is the
    force along each axis as it is. A fault's thrust factor is in it already (the plant
    scales the command before the lag: sim/world/fossen_plant.py), so it is not applied
    again.

    Named actuators (fins and propellers) draw each one's force by the dynamics' law at the
    logged values and velocities (`named_actuator_forces`)."""
    if result.told_thrust:
        return _per_thruster(result, "T")[:, :, None] * geometry.thruster_axes[None, :, :]
    if result.named_actuators:
        nu, nu_r = _velocities(result)
        return named_actuator_forces(result, actuator_values(result), nu, nu_r)
    law = ForceLaw.from_params(result.vehicle.params)
    u = result.column("u")
    n = _per_thruster(result, "n")
    X = np.array([thruster_loads(law, uk, nk)[0] for uk, nk in zip(u, n, strict=True)])
    if "kT1" in result.columns:
        X = X * _per_thruster(result, "kT")
    if result.faults is not None:
        X = X * result.faults.thrust_factor(result.column("t"))
    return X[:, :, None] * geometry.thruster_axes[None, :, :]


def arrow_metres_per_newton(result: RunResult, geometry: VehicleGeometry) -> float:
    """The arrow scale: one hull diameter at the bollard pull (n_max, u = 0); for thrusters
    told a thrust, one hull diameter at the largest thrust limit (forward or reverse) of
    them all; for named actuators, one hull diameter at the largest force any one of them
    gives at rest at a limit (the propeller's bollard pull: fins give none at rest), or at
    the vehicle's weight for a vehicle with no such force."""
    if result.named_actuators:
        lo, hi = result.thruster_limits()
        zero = np.zeros((2, 6))
        forces = named_actuator_forces(result, np.stack([lo, hi]), zero, zero)
        largest = float(np.max(np.linalg.norm(forces, axis=-1)))
        if largest == 0.0:
            largest = float(result.vehicle.model.weight_N)
        return ARROW_DIAMETERS_AT_BOLLARD * 2.0 * geometry.hull.radius / largest
    if result.told_thrust:
        lo, hi = result.thruster_limits()
        largest = float(np.max(np.abs(np.concatenate([lo, hi]))))
        return ARROW_DIAMETERS_AT_LIMIT * 2.0 * geometry.hull.radius / largest
    thrust = result.vehicle.params.thrust
    law = ForceLaw.from_params(result.vehicle.params)
    at_n_max = np.full(result.thrusters, thrust.n_max)
    bollard = float(np.max(np.abs(thruster_loads(law, 0.0, at_n_max)[0])))
    return ARROW_DIAMETERS_AT_BOLLARD * 2.0 * geometry.hull.radius / bollard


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
    blueprint = default_blueprint(
        result,
        geometry=geometry,
        event_kinds=(e.kind for e in events),
        series=plotted_series(result),
    )
    # No automatic properties: they hold the wall-clock start time.
    rec = rr.RecordingStream(app_id, recording_id=rec_id, send_properties=False)
    try:
        rec.save(path, default_blueprint=blueprint)
        _log_run(rec, result, geometry, events)
        rec.flush()
    except RuntimeError as exc:  # Rerun's file writer failed (a full disk): the OS's error
        raise _os_error(exc, path) from None
    finally:
        rec.disconnect()


def _os_error(exc: RuntimeError, path: Path) -> OSError:
    """Rerun's writer error as the OSError it wraps: its "(os error N)" when it says one,
    else ENOSPC when the disk is full, else EIO with Rerun's words."""
    found = re.search(r"os error (\d+)", str(exc))
    if found:
        code = int(found.group(1))
    else:
        try:
            full = os.statvfs(path.parent).f_bavail == 0
        except OSError:
            full = False
        code = errno.ENOSPC if full else errno.EIO
    reason = os.strerror(code) if found or code == errno.ENOSPC else one_line(exc)
    return OSError(code, reason, str(path))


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
    frame = frame_parts(result, geometry)
    _log_scene(rec, result, geometry, frame)
    pos = np.stack([result.column(c) for c in ("x", "y", "z")], axis=1)
    quat = _quaternions_xyzw(result.column("phi"), result.column("theta"), result.column("psi"))
    rec.send_columns(
        VEHICLE, indexes=times, columns=rr.Transform3D.columns(translation=pos, quaternion=quat)
    )
    _log_trail(rec, TRAIL, t, pos, TRAIL_RGBA, TRAIL_RADIUS_FRACTION * geometry.hull.radius)
    _log_fins(rec, result, frame, times)
    _log_thrusters(rec, result, geometry, times)
    _log_current(rec, result, geometry, times)
    _log_force_arrows(rec, result, geometry, times)
    _log_series(rec, result, times)
    _log_navigation(rec, result, geometry, times)
    _log_events(rec, events, geometry, event_label_spacing(result, geometry))


def _log_scene(
    rec: rr.RecordingStream, result: RunResult, geometry: VehicleGeometry, frame: Frame
) -> None:
    """Static: frame convention, basin, water surface, hull, frame (`frame_parts`) and
    shrouds."""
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
                colors=[BASIN_RGBA],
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
                OPEN_WATER_MARGIN_HULL_LENGTHS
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
                albedo_factor=WATER_RGBA,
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
            colors=[HULL_ENVELOPE_RGBA if frame.drawn else HULL_RGBA],
            fill_mode=rr.components.FillMode.Solid,
        ),
        static=True,
    )
    _log_frame(rec, frame)
    if shrouds(geometry):
        s = shrouds(geometry)
        places = thruster_places(geometry.thruster_positions)
        # Static but for the colours, which `_log_shroud_colours` gives over time.
        rec.log(
            SHROUDS,
            rr.Cylinders3D.from_fields(
                lengths=[2.0 * c.half_length for c in s],
                radii=[c.radius for c in s],
                centers=[c.center for c in s],
                quaternions=[_z_to(c.axis) for c in s],
                fill_mode=rr.components.FillMode.Solid,
                labels=[f"T{i + 1} {places[i]}".rstrip() for i in shroud_thrusters(geometry)],
                show_labels=False,
            ),
            static=True,
        )
    # Body axes (FRD) a little longer than the half hull, so x pokes out of the nose.
    rec.log(
        VEHICLE,
        rr.TransformAxes3D(AXES_HULL_LENGTHS * 2.0 * (h.half_length + h.radius)),
        static=True,
    )
    # Points of no radius: seen nowhere, they give the follow view's eye its distance.
    rec.log(FOLLOW_ANCHOR, rr.Points3D(follow_anchor_points(h), radii=0.0), static=True)


def holds_a_thruster(shape: Shape, sites: np.ndarray) -> bool:
    """Whether a cylinder of the vehicle holds a thruster's site (within its length and
    radius): a shroud. Any other cylinder (the Heavy's electronics tube) is the frame's."""
    d = np.asarray(sites, dtype=float) - shape.center
    along = d @ shape.axis
    across = np.linalg.norm(d - along[:, None] * shape.axis[None, :], axis=1)
    return bool(np.any((np.abs(along) <= shape.half_length) & (across <= shape.radius)))


def shrouds(geometry: VehicleGeometry) -> tuple[Shape, ...]:
    """The geometry's cylinders that are shrouds (`holds_a_thruster`), in its order."""
    return tuple(c for c in geometry.shrouds if holds_a_thruster(c, geometry.thruster_positions))


def shroud_thrusters(geometry: VehicleGeometry) -> list[int]:
    """Each shroud's thruster (0..K-1): the thruster site nearest the shroud's centre."""
    sites = geometry.thruster_positions
    return [int(np.argmin(np.linalg.norm(sites - c.center, axis=1))) for c in shrouds(geometry)]


@dataclass(frozen=True)
class FramePart:
    """One visual geom of a vehicle's frame in the body frame (FRD): a box (its half sizes)
    or a cylinder (radius, half-length, 0), its centre, its orientation as an (x, y, z, w)
    quaternion and its MJCF colour (RGBA, 0-255)."""

    kind: str  # "box" or "cylinder"
    size: np.ndarray
    center: np.ndarray
    quaternion: np.ndarray
    rgba: tuple[int, int, int, int]


@dataclass(frozen=True)
class FinParts:
    """One fin as drawn: its MJCF boxes at zero deflection (body FRD), the line it turns about
    (its site's position `pivot` and its rotation axis, FRD) and its trajectory column."""

    name: str
    column: str
    pivot: np.ndarray
    axis: np.ndarray
    boxes: tuple[FramePart, ...]


@dataclass(frozen=True)
class Frame:
    """What the recording draws of a vehicle's frame beside its hull and shrouds: boxes,
    cylinders that are no shroud, ellipsoids (and spheres), and the fins' boxes."""

    boxes: tuple[FramePart, ...] = ()
    cylinders: tuple[FramePart, ...] = ()
    ellipsoids: tuple[FramePart, ...] = ()
    fins: tuple[FinParts, ...] = ()

    @property
    def drawn(self) -> bool:
        return bool(self.boxes or self.cylinders or self.ellipsoids or self.fins)


# A box is a fin's plate when the fin's rotation axis lies in the plate: normal to the box's
# thinnest side to within this (a cosine; decision: far above the rounding of an MJCF's
# orientations, far below any real tilt).
FIN_PLATE_TOLERANCE = 1e-6


def fin_of_box(thin: np.ndarray, center: np.ndarray, fins: Sequence) -> int | None:
    """Which fin (0..F-1) a box is a plate of: of the fins whose rotation axis lies in the
    plate (normal to its thinnest direction `thin`, FRD), the one from whose site the box's
    `center` stands out farthest along the axis (a rudder's blades above and below the hull,
    the stern planes' to port and starboard); None for a box of no fin."""
    best, farthest = None, 0.0
    for i, fin in enumerate(fins):
        if abs(float(np.asarray(thin) @ fin.axis)) > FIN_PLATE_TOLERANCE:
            continue
        along = abs(float((np.asarray(center) - fin.position_m) @ fin.axis))
        if along > farthest:
            best, farthest = i, along
    return best


def _rgba(rgba: np.ndarray) -> tuple[int, int, int, int]:
    r, g, b, a = (round(255.0 * float(x)) for x in rgba)
    return (r, g, b, a)


def frame_parts(result: RunResult, geometry: VehicleGeometry) -> Frame:
    """A vehicle folder's frame (models/<name>/, `FossenVehicle.mjcf_path`): its MJCF's box
    geoms of the vehicle body, its cylinders that are no shroud, its ellipsoids and spheres
    (a sphere: an ellipsoid of equal half sizes), in FRD; a box that is a fin's plate
    (`fin_of_box`) is drawn with its fin. The paper's vehicle has none (its MJCF is the hull
    capsule and the shrouds the geometry holds)."""
    if not isinstance(result.vehicle, FossenVehicle):
        return Frame()
    model = load_spec(result.vehicle.mjcf_path).compile()
    body = vehicle_body(model)
    fins = result.vehicle.fins
    boxes, cylinders, ellipsoids = [], [], []
    fin_boxes: list[list[FramePart]] = [[] for _ in fins]
    for g in range(model.ngeom):
        kind = int(model.geom_type[g])
        if int(model.geom_bodyid[g]) != body or model.geom(g).name == "hull":
            continue
        R = np.empty(9)
        mujoco.mju_quat2Mat(R, model.geom_quat[g])
        wxyz = np.empty(4)
        mujoco.mju_mat2Quat(wxyz, rotation_ned_from_mj(R.reshape(3, 3)).ravel())
        center = FLIP * model.geom_pos[g]
        size = model.geom_size[g].copy()
        xyzw, rgba = np.array([*wxyz[1:], wxyz[0]]), _rgba(model.geom_rgba[g])
        if kind == int(mujoco.mjtGeom.mjGEOM_BOX):
            part = FramePart("box", size, center, xyzw, rgba)
            thin = FLIP * R.reshape(3, 3)[:, int(np.argmin(size))]
            fin = fin_of_box(thin, center, fins)
            (boxes if fin is None else fin_boxes[fin]).append(part)
        elif kind == int(mujoco.mjtGeom.mjGEOM_CYLINDER):
            axis = FLIP * R.reshape(3, 3)[:, 2]
            shape = Shape(model.geom(g).name, "cylinder", size[0], size[1], center, axis)
            if not holds_a_thruster(shape, geometry.thruster_positions):
                cylinders.append(FramePart("cylinder", size, center, xyzw, rgba))
        elif kind == int(mujoco.mjtGeom.mjGEOM_ELLIPSOID):
            ellipsoids.append(FramePart("ellipsoid", size, center, xyzw, rgba))
        elif kind == int(mujoco.mjtGeom.mjGEOM_SPHERE):
            ellipsoids.append(FramePart("ellipsoid", np.full(3, size[0]), center, xyzw, rgba))
    # A fin's column follows the thrusters' in the model's order (FossenVehicle.actuator_columns).
    first = len(result.vehicle.thrusters)
    drawn_fins = tuple(
        FinParts(
            fin.name, result.actuator_columns[first + j], fin.position_m, fin.axis, tuple(parts)
        )
        for j, (fin, parts) in enumerate(zip(fins, fin_boxes, strict=True))
        if parts
    )
    return Frame(tuple(boxes), tuple(cylinders), tuple(ellipsoids), drawn_fins)


def _log_frame(rec: rr.RecordingStream, frame: Frame) -> None:
    """Static: the frame's boxes and its cylinders that are no shroud."""
    # rerun takes a while to import; only the functions that record or read need it.
    import rerun as rr

    if frame.boxes:
        b = frame.boxes
        rec.log(
            FRAME_BOXES,
            rr.Boxes3D(
                centers=[p.center for p in b],
                half_sizes=[p.size for p in b],
                quaternions=[p.quaternion for p in b],
                colors=[p.rgba for p in b],
                fill_mode=rr.components.FillMode.Solid,
            ),
            static=True,
        )
    if frame.cylinders:
        c = frame.cylinders
        rec.log(
            FRAME_CYLINDERS,
            rr.Cylinders3D(
                lengths=[2.0 * p.size[1] for p in c],
                radii=[p.size[0] for p in c],
                centers=[p.center for p in c],
                quaternions=[p.quaternion for p in c],
                colors=[p.rgba for p in c],
                fill_mode=rr.components.FillMode.Solid,
            ),
            static=True,
        )
    if frame.ellipsoids:
        e = frame.ellipsoids
        rec.log(
            FRAME_ELLIPSOIDS,
            rr.Ellipsoids3D(
                half_sizes=[p.size for p in e],
                centers=[p.center for p in e],
                quaternions=[p.quaternion for p in e],
                colors=[p.rgba for p in e],
                fill_mode=rr.components.FillMode.Solid,
            ),
            static=True,
        )


def fin_transforms(fin: FinParts, delta: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """(translations (n, 3), quaternions (n, 4) x, y, z, w): the fin's turn by each deflection
    `delta` (rad) about its axis through its pivot, as the transform of its entity (body FRD):
    x -> pivot + R (x - pivot), R the right-handed rotation about the axis by delta (a
    positive angle turns the leading edge towards axis x e_x: sim/dynamics/fossen_actuators.py)."""
    delta = np.asarray(delta, dtype=float)
    a = np.asarray(fin.axis, dtype=float)
    p = np.asarray(fin.pivot, dtype=float)
    c, s = np.cos(delta)[:, None], np.sin(delta)[:, None]
    # Rodrigues: R p = p cos + (a x p) sin + a (a . p)(1 - cos).
    turned = p * c + np.cross(a, p) * s + a * float(a @ p) * (1.0 - c)
    half = 0.5 * delta[:, None]
    quaternions = np.concatenate([a * np.sin(half), np.cos(half)], axis=1)
    return p - turned, quaternions


def fin_colours(result: RunResult, fin: FinParts) -> tuple[np.ndarray, np.ndarray]:
    """(rows k, colours (len(k), boxes, 4) RGBA): the fin's boxes in their MJCF colours, red
    (SATURATED_RGBA) while the fin is at its angle limit; at the first sample and wherever
    that changes."""
    at_limit = saturation_mask(result)[:, result.actuator_columns.index(fin.column)]
    own = np.array([b.rgba for b in fin.boxes])
    colours = np.where(at_limit[:, None, None], np.array(SATURATED_RGBA), own[None]).astype(
        np.uint8
    )
    changed = np.flatnonzero(at_limit[1:] != at_limit[:-1]) + 1
    rows = np.concatenate([[0], changed]).astype(int)
    return rows, colours[rows]


def _log_fins(
    rec: rr.RecordingStream, result: RunResult, frame: Frame, times: list[rr.TimeColumn]
) -> None:
    """Each fin under FINS/<name>: its boxes (static, body FRD at zero deflection), turned at
    every sample by its logged deflection (`fin_transforms`), red while at its limit."""
    # rerun takes a while to import; only the functions that record or read need it.
    import rerun as rr

    t = result.column("t")
    for fin in frame.fins:
        entity = f"{FINS}/{fin.name}"
        b = fin.boxes
        rec.log(
            entity,
            rr.Boxes3D.from_fields(
                centers=[p.center for p in b],
                half_sizes=[p.size for p in b],
                quaternions=[p.quaternion for p in b],
                fill_mode=rr.components.FillMode.Solid,
                labels=[fin.name] * len(b),
                show_labels=False,
            ),
            static=True,
        )
        translations, quaternions = fin_transforms(fin, result.column(fin.column))
        rec.send_columns(
            entity,
            indexes=times,
            columns=rr.Transform3D.columns(translation=translations, quaternion=quaternions),
        )
        rows, colours = fin_colours(result, fin)
        rec.send_columns(
            entity,
            indexes=[rr.TimeColumn(TIMELINE, duration=t[rows])],
            columns=rr.Boxes3D.columns(colors=colours.reshape(-1, 4)).partition(
                [len(b)] * len(rows)
            ),
        )


def shroud_colours(result: RunResult, geometry: VehicleGeometry) -> tuple[np.ndarray, np.ndarray]:
    """(rows k, colours (len(k), shrouds, 4) RGBA): each shroud in its thruster's colour, grey
    (DEAD_RGBA) from its thruster's fault on, as its arrow; given at the first sample and
    wherever a colour changes."""
    which = shroud_thrusters(geometry)
    dead = dead_thrusters(result)[:, which]
    colours = np.where(
        dead[:, :, None], np.array(DEAD_RGBA), np.array([thruster_rgba(i) for i in which])
    ).astype(np.uint8)
    changed = np.flatnonzero((dead[1:] != dead[:-1]).any(axis=1)) + 1
    rows = np.concatenate([[0], changed]).astype(int)
    return rows, colours[rows]


def _log_shroud_colours(
    rec: rr.RecordingStream, result: RunResult, geometry: VehicleGeometry
) -> None:
    # rerun takes a while to import; only the functions that record or read need it.
    import rerun as rr

    if not shrouds(geometry):
        return
    rows, colours = shroud_colours(result, geometry)
    rec.send_columns(
        SHROUDS,
        indexes=[rr.TimeColumn(TIMELINE, duration=result.column("t")[rows])],
        columns=rr.Cylinders3D.columns(colors=colours.reshape(-1, 4)).partition(
            [len(shrouds(geometry))] * len(rows)
        ),
    )


def _log_thrusters(
    rec: rr.RecordingStream,
    result: RunResult,
    geometry: VehicleGeometry,
    times: list[rr.TimeColumn],
) -> None:
    """K arrows at the sites, X_Ti along each axis, red while the propeller is saturated.

    Each arrow lies aft of its site, where the hull cannot hide it: forward thrust ends at
    the site (it pushes the thruster), reverse thrust starts there (it pulls it aft)."""
    # rerun takes a while to import; only the functions that record or read need it.
    import rerun as rr

    rows = result.table.shape[0]
    K = geometry.thruster_positions.shape[0]
    vectors = thruster_forces(result, geometry) * arrow_metres_per_newton(result, geometry)
    forward = np.einsum("kij,ij->ki", vectors, geometry.thruster_axes) > 0.0
    colors = np.where(
        saturation_mask(result)[:, :, None],
        np.array(SATURATED_RGBA)[None, None, :],
        np.array([thruster_rgba(i) for i in range(K)])[None, :, :],
    )
    # A dead thruster no longer follows its command: its arrow turns grey, as its shroud.
    colors = np.where(dead_thrusters(result)[:, :, None], np.array(DEAD_RGBA), colors)
    colors = colors.astype(np.uint8)
    radius = ARROW_RADIUS_FRACTION * geometry.hull.radius
    labels = (
        list(result.vehicle.actuator_names)
        if result.named_actuators
        else [f"T{i}" for i in range(1, K + 1)]
    )
    sites = geometry.thruster_positions[None, :, :]
    # The overview's arrows, and the follow view's shorter, thinner ones: each still ends (or
    # starts) at its site.
    for entity, length, width in (
        (THRUSTERS, 1.0, 1.0),
        (FOLLOW_THRUSTERS, FOLLOW_ARROW_LENGTH_FRACTION, FOLLOW_ARROW_RADIUS_FRACTION),
    ):
        shown = vectors * length
        origins = sites - np.where(forward[:, :, None], shown, 0.0)
        rec.log(
            entity,
            rr.Arrows3D.from_fields(labels=labels, show_labels=False, radii=[radius * width] * K),
            static=True,
        )
        rec.send_columns(
            entity,
            indexes=times,
            columns=rr.Arrows3D.columns(
                vectors=shown.reshape(-1, 3),
                origins=origins.reshape(-1, 3),
                colors=colors.reshape(-1, 4),
            ).partition([K] * rows),
        )
    _log_shroud_colours(rec, result, geometry)


def dead_thrusters(result: RunResult) -> np.ndarray:
    """(rows, K) bool: the thruster is dead at that sample: its fault has begun and it is lost
    or stuck (its propeller no longer follows the command) or its thrust factor is 0."""
    if result.faults is None:
        return np.zeros((result.table.shape[0], result.thrusters), dtype=bool)
    t = result.column("t")
    return result.faults.failed(t) | (result.faults.thrust_factor(t) == 0.0)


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
    return CURRENT_HULL_LENGTHS_PER_MPS * 2.0 * (h.half_length + h.radius)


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
    lift = np.array([0.0, 0.0, -CURRENT_ABOVE_HULL_DIAMETERS * 2.0 * geometry.hull.radius])
    rec.send_columns(CURRENT, indexes=times, columns=rr.Transform3D.columns(translation=pos + lift))
    style = {"colors": [CURRENT_RGBA], "radii": [ARROW_RADIUS_FRACTION * geometry.hull.radius]}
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


# The features' own forces (`RunResult.records`' `arrows()`, such as `[[disturbances]]`' push):
# arrows whose tip is at the body origin (a push on the hull), in the earth frame, at the
# thrusters' arrows' scale (one hull diameter at the bollard pull), so the two compare.
FORCES = "/world"


def force_arrows(result: RunResult) -> list[ForceArrows]:
    """Every force the run's records draw (`Record.arrows()`), in the records' order."""
    return [a for record in result.records.values() for a in record.arrows()]


def _log_force_arrows(
    rec: rr.RecordingStream,
    result: RunResult,
    geometry: VehicleGeometry,
    times: list[rr.TimeColumn],
) -> None:
    """Each record's force as an arrow pushing on the hull, one per sample; its entity
    follows the vehicle's position (not its attitude: the forces are in the earth frame)."""
    # rerun takes a while to import; only the functions that record or read need it.
    import rerun as rr

    arrows = force_arrows(result)
    if not arrows:
        return
    scale = arrow_metres_per_newton(result, geometry)
    pos = np.stack([result.column(k) for k in ("x", "y", "z")], axis=1)
    radius = ARROW_RADIUS_FRACTION * geometry.hull.radius
    for arrow in arrows:
        entity = f"{FORCES}/{arrow.name}"
        vectors = arrow.force_N * scale
        rec.send_columns(entity, indexes=times, columns=rr.Transform3D.columns(translation=pos))
        style = {"colors": [arrow.rgba], "radii": [radius]}
        rec.log(entity, rr.Arrows3D.from_fields(labels=[arrow.label], **style), static=True)
        rec.send_columns(
            entity, indexes=times, columns=rr.Arrows3D.columns(vectors=vectors, origins=-vectors)
        )


def plotted_series(result: RunResult) -> dict[str, list[np.ndarray]]:
    """Every value each plot draws, by plot: the trajectory's series and limits
    (`panel_values`), and with [navigation] its error and 2-sigma."""
    out = panel_values(result)
    if "x_hat" in result.columns:
        for entity, values in zip(NAVIGATION_SERIES, navigation_series(result), strict=True):
            out.setdefault(series_group(entity), []).append(values)
    return out


def _log_series(rec: rr.RecordingStream, result: RunResult, times: list[rr.TimeColumn]) -> None:
    # rerun takes a while to import; only the functions that record or read need it.
    import rerun as rr

    named = {a.column: a.index for a in actuator_plots(result)}
    for entity, column, name in signal_series(result):
        if column not in result.columns:
            continue
        if column in named:
            color = thruster_rgba(named[column])
        elif column[:1] in ("n", "T") and column[1:].isdigit():
            color = thruster_rgba(int(column[1:]) - 1)
        elif column.startswith("uT"):
            color = thruster_rgba(int(column[2:]) - 1)
        elif column == "theta":
            color = PITCH_RGBA
        elif column == "u_r":
            color = THROUGH_WATER_RGBA
        elif column.endswith("_hat"):
            color = ESTIMATE_RGBA
        else:
            color = COMMAND_RGBA if column.endswith("_cmd") else SIGNAL_RGBA
        rec.log(entity, rr.SeriesLines(colors=[color], names=[name]), static=True)
        rec.send_columns(
            entity, indexes=times, columns=rr.Scalars.columns(scalars=series_values(result, column))
        )
    t = result.column("t")
    if named:
        _log_actuator_limits(rec, result)
        return
    family = actuator_family(result)
    entities, limits = limit_series(result)
    ends = [rr.TimeColumn(TIMELINE, duration=[t[0], t[-1]])]
    for entity, value, label in zip(entities, limits, LIMIT_NAMES[family][:2], strict=True):
        rec.log(
            entity,
            rr.SeriesLines(colors=[LIMIT_RGBA], names=[label]),
            static=True,
        )
        rec.send_columns(entity, indexes=ends, columns=rr.Scalars.columns(scalars=[value, value]))
    mask = saturation_mask(result)
    for i, entity in enumerate(saturation_series(result.thrusters, family)):
        rows = np.flatnonzero(mask[:, i])
        if rows.size == 0:
            continue
        rec.log(
            entity,
            rr.SeriesPoints(colors=[SATURATED_RGBA], names=[f"{family}{i + 1} sat."]),
            static=True,
        )
        rec.send_columns(
            entity,
            indexes=[rr.TimeColumn(TIMELINE, duration=t[rows])],
            columns=rr.Scalars.columns(scalars=result.column(f"{family}{i + 1}")[rows]),
        )


def _log_actuator_limits(rec: rr.RecordingStream, result: RunResult) -> None:
    """Each named actuator's plot: its two limit lines over the run and its saturated samples,
    as its plot shows them (a fin's angle in degrees)."""
    # rerun takes a while to import; only the functions that record or read need it.
    import rerun as rr

    t = result.column("t")
    ends = [rr.TimeColumn(TIMELINE, duration=[t[0], t[-1]])]
    mask = saturation_mask(result)
    for a in actuator_plots(result):
        lines = zip(a.limit_entities, a.shown_limits, LIMIT_NAMES[NAMED][:2], strict=True)
        for entity, value, label in lines:
            rec.log(entity, rr.SeriesLines(colors=[LIMIT_RGBA], names=[label]), static=True)
            rec.send_columns(
                entity, indexes=ends, columns=rr.Scalars.columns(scalars=[value, value])
            )
        rows = np.flatnonzero(mask[:, a.index])
        if rows.size == 0:
            continue
        rec.log(
            a.saturated_entity,
            rr.SeriesPoints(colors=[SATURATED_RGBA], names=[f"{a.column} sat."]),
            static=True,
        )
        rec.send_columns(
            a.saturated_entity,
            indexes=[rr.TimeColumn(TIMELINE, duration=t[rows])],
            columns=rr.Scalars.columns(scalars=series_values(result, a.column)[rows]),
        )


def ellipse_rows(result: RunResult) -> np.ndarray:
    """The rows at which the uncertainty ellipse is drawn: the first, every row with a fix
    used, and, between fixes, one at least every ELLIPSE_EVERY_S (a run on dead reckoning)."""
    t = result.column("t")
    used = result.column("fixes_used") > 0
    rows, last = [], -math.inf
    for k in range(len(t)):
        if k == 0 or used[k] or t[k] - last >= ELLIPSE_EVERY_S - 1e-9:
            rows.append(k)
            last = t[k]
    return np.array(rows, dtype=int)


def uncertainty_ellipses(result: RunResult, rows: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """(half-axes (n, 2), angle (n,) from north toward east, rad) of the 2-sigma ellipse of
    the estimate's x, y covariance at `rows`: twice the square roots of its eigenvalues, the
    angle of the larger one's eigenvector."""
    sx, sy = result.column("x_hat_sd")[rows], result.column("y_hat_sd")[rows]
    rho = result.column("xy_hat_corr")[rows]
    P = np.zeros((len(rows), 2, 2))
    P[:, 0, 0], P[:, 1, 1] = sx**2, sy**2
    P[:, 0, 1] = P[:, 1, 0] = rho * sx * sy
    eigenvalues, vectors = np.linalg.eigh(P)  # ascending
    half = 2.0 * np.sqrt(np.maximum(eigenvalues[:, ::-1], 0.0))
    angle = np.arctan2(vectors[:, 1, 1], vectors[:, 0, 1])
    return half, angle


def navigation_series(result: RunResult) -> tuple[np.ndarray, np.ndarray]:
    """(error, 2-sigma) at every sample (m): the distance between where the vehicle was and
    where it thought it was, and the 2-sigma of the estimate along its largest axis."""
    error = np.hypot(
        result.column("x") - result.column("x_hat"), result.column("y") - result.column("y_hat")
    )
    bound, _ = uncertainty_ellipses(result, np.arange(result.table.shape[0]))
    return error, bound[:, 0]


def _log_trail(
    rec: rr.RecordingStream,
    entity: str,
    t: np.ndarray,
    points: np.ndarray,
    rgba: Sequence[int],
    radius: float,
) -> None:
    """A trail through `points` (K, 3): the segment to each sample from the one before,
    logged at that sample's time, so the viewer draws the path up to the time shown."""
    import rerun as rr

    if len(t) > 1:
        segments = np.stack([points[:-1], points[1:]], axis=1)
        rec.send_columns(
            entity,
            indexes=[rr.TimeColumn(TIMELINE, duration=t[1:])],
            columns=rr.LineStrips3D.columns(
                strips=segments, colors=[rgba] * len(segments), radii=[radius] * len(segments)
            ),
        )


def _log_navigation(
    rec: rr.RecordingStream,
    result: RunResult,
    geometry: VehicleGeometry,
    times: list[rr.TimeColumn],
) -> None:
    """With [navigation]: the estimate's trail beside the true one (at the true depth: the
    navigation estimates x and y), its 2-sigma uncertainty ellipse at the fixes, and the plot
    of the navigation error beside its 2-sigma."""
    # rerun takes a while to import; only the functions that record or read need it.
    import rerun as rr

    if "x_hat" not in result.columns:
        return
    t = result.column("t")
    est = np.stack([result.column("x_hat"), result.column("y_hat"), result.column("z")], axis=1)
    radius = TRAIL_RADIUS_FRACTION * geometry.hull.radius  # the true trail's
    _log_trail(rec, ESTIMATE_TRAIL, t, est, ESTIMATE_TRAIL_RGBA, radius)
    rows = ellipse_rows(result)
    half, angle = uncertainty_ellipses(result, rows)
    thickness = ELLIPSE_THICKNESS_FRACTION * geometry.hull.radius
    # A floor keeps a zero sigma (the ideal navigation) a visible disc.
    half = np.maximum(half, thickness)
    sizes = np.column_stack([half, np.full(len(rows), thickness)])
    # A rotation about NED down by the angle: quaternion (x, y, z, w).
    quats = np.column_stack(
        [np.zeros(len(rows)), np.zeros(len(rows)), np.sin(angle / 2), np.cos(angle / 2)]
    )
    rec.send_columns(
        ESTIMATE_ELLIPSE,
        indexes=[rr.TimeColumn(TIMELINE, duration=t[rows])],
        columns=rr.Ellipsoids3D.columns(
            centers=est[rows],
            half_sizes=sizes,
            quaternions=quats,
            colors=[ESTIMATE_ELLIPSE_RGBA] * len(rows),
        ),
    )
    error, bound = navigation_series(result)
    for entity, values, name, color in (
        (NAVIGATION_SERIES[0], error, "error", SIGNAL_RGBA),
        (NAVIGATION_SERIES[1], bound, "2σ", ESTIMATE_RGBA),
    ):
        rec.log(entity, rr.SeriesLines(colors=[color], names=[name]), static=True)
        rec.send_columns(entity, indexes=times, columns=rr.Scalars.columns(scalars=values))


def _event_level(kind: str) -> str:
    if "violation" in kind:
        return "ERROR"
    return EVENT_LEVEL.get(kind, "INFO")


def _event_rgba(kind: str) -> tuple[int, int, int, int]:
    if "violation" in kind:
        return VIOLATION_RGBA
    return EVENT_RGBA.get(kind, OTHER_EVENT_RGBA)


def _log_events(
    rec: rr.RecordingStream, events: list[_Event], geometry: VehicleGeometry, spacing: float
) -> None:
    """Text entries on /events, a marker per event in the 3-D scene, and the markers' labels,
    no two nearer than `spacing` (m, `event_labels`)."""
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
    radius = MARKER_RADIUS_FRACTION * geometry.hull.radius
    for kind in sorted({e.kind for e in events}):
        sel = [e for e in events if e.kind == kind]
        # The overview's marker, and the follow view's smaller one at the same place.
        for root, size in ((WORLD_EVENTS, 1.0), (FOLLOW_EVENTS, FOLLOW_MARKER_RADIUS_FRACTION)):
            rec.send_columns(
                f"{root}/{kind}",
                indexes=[rr.TimeColumn(TIMELINE, duration=[e.t_s for e in sel])],
                columns=rr.Points3D.columns(
                    positions=np.array([e.position for e in sel]),
                    colors=[_event_rgba(kind)] * len(sel),
                    radii=[radius * size] * len(sel),
                ),
            )
    # Each label its own entity, shown as of the cursor (no history): one text per place,
    # counting the events there so far.
    for k, label in enumerate(event_labels(events, spacing)):
        n = len(label.times)
        rec.send_columns(
            f"{EVENT_LABELS}/{k}",
            indexes=[rr.TimeColumn(TIMELINE, duration=label.times)],
            columns=rr.Points3D.columns(
                positions=np.repeat(label.anchor[None, :], n, axis=0),
                radii=[0.0] * n,
                labels=label.texts,
            ),
        )
