"""The recording's layout: its entity paths, the series it plots, its looks, and the default
blueprint (the 3-D views beside the time series), as docs/visualization.md describes them.

The 3-D scene is in the paper's frames and SI units, like every data file of the project
(docs/frames.md): NED in metres (its `ViewCoordinates` say z is down, so depth is down in the
viewer), the vehicle's frame FRD. The time series are what a reader wants to see: heading,
roll and pitch in degrees (heading from north in [0, 360)), depth as -z so that it points down;
the data files stay in radians. A vehicle of named actuators (fins and propellers: the REMUS
100) has one plot per actuator (`actuator_plots`): a fin's angle in degrees, as the attitude's,
a propeller's speed in rev/s, each against its own limits.
"""

from __future__ import annotations

import hashlib
import json
import math
from collections.abc import Iterable
from dataclasses import dataclass
from typing import TYPE_CHECKING, Any

import numpy as np

from sim.dynamics.fossen_data import FossenVehicle
from sim.outputs.angles import heading_deg
from sim.outputs.thruster_places import thruster_keys
from sim.run.result import RunResult
from sim.world.tank import is_basin
from sim.world.vehicle_description import fossen_description
from sim.world.vehicle_model import Shape, VehicleGeometry

if TYPE_CHECKING:
    import rerun.blueprint as rrb

TIMELINE = "sim_time"
APP_PREFIX = "auvsim"

# --- entity paths (docs/visualization.md) ---------------------------------------------------
WORLD = "/world"
BASIN = "/world/basin"
SURFACE = "/world/water_surface"
FOLLOW_VIEW_NAME = "following the hull"
VEHICLE = "/world/vehicle"
HULL = "/world/vehicle/hull"
SHROUDS = "/world/vehicle/shrouds"
# A vehicle drawn by its frame (the BlueROV2 Heavy's open box): its MJCF's visual boxes, and
# its cylinders that hold no thruster (the electronics tube), in the MJCF's own colours.
FRAME_BOXES = "/world/vehicle/frame/boxes"
FRAME_CYLINDERS = "/world/vehicle/frame/cylinders"
# Its ellipsoids and spheres (the REMUS 100's spheroid hull and nose), in their own colours.
FRAME_ELLIPSOIDS = "/world/vehicle/frame/ellipsoids"
# A vehicle's fins, one entity each (`FINS/<fin name>`): the MJCF's boxes of that fin, turned
# about the fin's rotation axis through its site by its logged deflection at every sample.
FINS = "/world/vehicle/fins"
THRUSTERS = "/world/vehicle/thrusters"
# The follow view's own, smaller entities (a few hull lengths away, the overview's arrows and
# event spheres cover the hull): the thrusters' arrows shorter and thinner, the events'
# markers smaller. Each 3-D view shows its own (`default_blueprint`'s contents).
FOLLOW_THRUSTERS = "/world/vehicle/near/thrusters"
FOLLOW_EVENTS = "/world/near/events"
# What the follow view's eye tracks (`follow_anchor_points`): drawn nowhere, it only sizes and
# centres the eye.
FOLLOW_ANCHOR = "/world/vehicle/near/anchor"
TRAIL = "/world/trail"
# Where the vehicle thought it was (with [navigation]): the estimate's trail, and its position
# uncertainty as the 2-sigma ellipse of the filter's x, y covariance.
ESTIMATE_TRAIL = "/world/estimate/trail"
ESTIMATE_ELLIPSE = "/world/estimate/uncertainty"
CURRENT = "/world/current"
WORLD_EVENTS = "/world/events"
# One entity per event label (`EVENT_LABELS/<k>`), apart from the markers: a label stands for
# every event near its place (`event_labels` in write.py), so labels never pile up.
EVENT_LABELS = "/world/event_labels"
EVENTS = "/events"
SERIES = "/series"

# Series: (entity, trajectory column, legend name). Values are the trajectory.csv columns as
# they are (SI units), except the angles, which are logged in degrees (`SERIES_IN_DEGREES`;
# heading from north, in [0, 360)). Legend names are short: the plot's title has the units.
# Between these two come each thruster's (`thruster_series`): `signal_series(result)`.
# A run that holds a position (its commands x_cmd, y_cmd: a dynamic-positioning controller)
# shows first north and east each against its setpoint, as depth and heading are.
_POSITION_SERIES: tuple[tuple[str, str, str], ...] = (
    ("/series/north/x", "x", "x"),
    ("/series/north/x_cmd", "x_cmd", "setpoint"),
    ("/series/east/y", "y", "y"),
    ("/series/east/y_cmd", "y_cmd", "setpoint"),
)
_SERIES_BEFORE_THRUSTERS: tuple[tuple[str, str, str], ...] = (
    ("/series/speed/u", "u", "u"),
    ("/series/speed/u_cmd", "u_cmd", "command"),
    ("/series/speed/u_r", "u_r", "u_r"),  # through the water: with a current only
    ("/series/depth/z", "z", "−z"),
    ("/series/depth/z_cmd", "z_cmd", "command"),
    ("/series/heading/psi", "psi", "ψ"),
    ("/series/heading/psi_cmd", "psi_cmd", "command"),
)
_SERIES_AFTER_THRUSTERS: tuple[tuple[str, str, str], ...] = (
    ("/series/attitude/phi", "phi", "roll φ"),
    ("/series/attitude/theta", "theta", "pitch θ"),
    # The Kalman filter's estimates beside the truth (an LQG run only, controllers/servo.py).
    ("/series/speed/u_hat", "u_hat", "û"),
    ("/series/depth/z_hat", "z_hat", "−ẑ"),
    ("/series/heading/psi_hat", "psi_hat", "ψ̂"),
    ("/series/attitude/theta_hat", "theta_hat", "pitch θ̂"),
)


# What the thrusters do, by the family of the actuator columns (sim/run/result.py): the
# propeller speeds n1..nK (rev/s) in the "propellers" plot, or the thrusts T1..TK (N) of
# thrusters told a thrust (the fossen family) in the "thrusters" plot.
ACTUATOR_GROUPS = {"n": "propellers", "T": "thrusters"}
# The family of a vehicle whose actuators are named (RunResult.named_actuators: fins and
# propellers, delta_<fin> in rad and n_<propeller> in rev/s): one plot per actuator.
NAMED = "named"


def actuator_family(result: RunResult) -> str:
    """ "n" (propeller speeds, rev/s), "T" (thrusts, N) or `NAMED` (each actuator in its own
    unit): the family of the run's actuator columns."""
    if result.named_actuators:
        return NAMED
    return "T" if result.told_thrust else "n"


# A named actuator's plot shows its value in these units (`SHOWN_UNITS`: a fin's angle in
# degrees, as the attitude and the heading are; any other unit as logged), with its symbol.
SHOWN_UNITS = {"rad": "deg"}
ACTUATOR_SYMBOLS = {"rad": "δ", "rev/s": "n", "N": "T"}


def shown_values(values: np.ndarray | float, unit: str) -> np.ndarray:
    """An actuator's values (in `unit`, as logged) as its plot shows them (`SHOWN_UNITS`)."""
    values = np.asarray(values, dtype=float)
    return np.degrees(values) if SHOWN_UNITS.get(unit) == "deg" else values


@dataclass(frozen=True)
class ActuatorPlot:
    """One named actuator's plot (`/series/<column>/...`): its number (0..K-1) in the model's
    order, its name and trajectory column, the column's unit and its limits in that unit."""

    index: int
    name: str
    column: str
    unit: str
    lo: float
    hi: float

    @property
    def group(self) -> str:
        return self.column

    @property
    def entity(self) -> str:
        return f"{SERIES}/{self.group}/{self.column}"

    @property
    def limit_entities(self) -> tuple[str, str]:
        return f"{SERIES}/{self.group}/min", f"{SERIES}/{self.group}/max"

    @property
    def saturated_entity(self) -> str:
        return f"{SERIES}/{self.group}/saturated"

    @property
    def shown_unit(self) -> str:
        return SHOWN_UNITS.get(self.unit, self.unit)

    @property
    def shown_limits(self) -> tuple[float, float]:
        lo, hi = shown_values(np.array([self.lo, self.hi]), self.unit)
        return float(lo), float(hi)

    @property
    def title(self) -> str:
        symbol = ACTUATOR_SYMBOLS.get(self.unit, self.column)
        return f"{self.name} {symbol} ({self.shown_unit}); red: saturated"


def actuator_plots(result: RunResult) -> tuple[ActuatorPlot, ...]:
    """Each named actuator's plot, in the model's order; () for a vehicle of numbered
    thrusters (n1..nK, T1..TK: one plot of them all)."""
    if not result.named_actuators:
        return ()
    lo, hi = result.thruster_limits()
    return tuple(
        ActuatorPlot(i, name, column, unit, float(lo[i]), float(hi[i]))
        for i, (name, column, unit) in enumerate(
            zip(
                result.vehicle.actuator_names,
                result.actuator_columns,
                result.actuator_units,
                strict=True,
            )
        )
    )


def thruster_series(
    geometry: VehicleGeometry, actuators: str = "n"
) -> tuple[tuple[str, str, str], ...]:
    """Each of the K thrusters' series: what it does (its propeller speed n_i, or with
    `actuators` "T" its thrust T_i), then the LQ's outputs u_Ti (an LQ run only), each named by
    its number and its short key (sim/outputs/thruster_places.py: `up P` is upper port; at most
    8 characters with the series' own name for four or eight thrusters, and the plot's title
    says P/S is port/starboard)."""
    keys = thruster_keys(geometry.thruster_positions)
    return tuple(
        (f"/series/{group}/{family}{i}", f"{family}{i}", f"{family}{i} {key}".rstrip())
        for group, family in ((ACTUATOR_GROUPS[actuators], actuators), ("lq", "uT"))
        for i, key in enumerate(keys, start=1)
    )


def signal_series(result: RunResult) -> tuple[tuple[str, str, str], ...]:
    """Every series the recording may plot of the run (each drawn where its column is)."""
    position = _POSITION_SERIES if "x_cmd" in result.columns else ()
    if result.named_actuators:
        actuators = tuple((a.entity, a.column, a.column) for a in actuator_plots(result))
    else:
        actuators = thruster_series(result.geometry, actuator_family(result))
    return (*position, *_SERIES_BEFORE_THRUSTERS, *actuators, *_SERIES_AFTER_THRUSTERS)


SERIES_IN_DEGREES = frozenset({"psi", "psi_cmd", "psi_hat", "phi", "theta", "theta_hat"})
HEADINGS = frozenset({"psi", "psi_cmd", "psi_hat"})
# Rerun's plots cannot turn an axis over: depth is logged as -z, so that it points down as in
# the figures (Fig. 4, 9), and the plot's title says so.
NEGATED = frozenset({"z", "z_cmd", "z_hat"})
LIMIT_SERIES = ("/series/propellers/n_min", "/series/propellers/n_max")
# Thrusters told a thrust: one pair of limit lines, the least and the greatest thrust of them
# all (the BlueROV2 Heavy's eight T200s share theirs).
THRUST_LIMIT_SERIES = ("/series/thrusters/T_min", "/series/thrusters/T_max")


def limit_series(result: RunResult) -> tuple[tuple[str, str], tuple[float, float]]:
    """((entity of the lower limit, of the upper), (lower, upper)) of the run's actuator plot,
    in its unit: n_min and n_max (rev/s), or the least and greatest thrust (N) of all the
    thrusters."""
    lo, hi = result.thruster_limits()
    entities = THRUST_LIMIT_SERIES if result.told_thrust else LIMIT_SERIES
    return entities, (float(np.min(lo)), float(np.max(hi)))


def saturation_series(thrusters: int, actuators: str = "n") -> tuple[str, ...]:
    """The saturation markers' entities, one per thruster."""
    group = ACTUATOR_GROUPS[actuators]
    return tuple(f"/series/{group}/saturated_{actuators}{i}" for i in range(1, thrusters + 1))


SERIES_GROUPS = (
    "north",
    "east",
    "speed",
    "depth",
    "heading",
    "propellers",
    "thrusters",
    "lq",
    "attitude",
    "navigation",
)
# The navigation's plot: the distance between where the vehicle was and where it thought it
# was, beside the 2-sigma of the filter's position along its largest axis.
NAVIGATION_SERIES = ("/series/navigation/error", "/series/navigation/two_sigma")

# --- the plots' vertical axes -----------------------------------------------------------------
# Each plot's range is set, centred on what it draws and at least this tall (in the plot's
# units): left to autoscale, Rerun stretches a steady series over the whole plot, and a u_T
# constant to within 7e-15 becomes a sawtooth of rounding noise. Each minimum is about the
# smallest change the project reports for that quantity, so a change that matters still shows.
MIN_SPAN = {
    # m: as the depth's; the station keeping's statements hold 0.1 m (a 0.02 m recovery
    # then shows as a fifth of the plot).
    "north": 0.1,
    "east": 0.1,
    # m/s: the paper checks' speed tolerance (section 5: within 0.05 m/s of the command).
    "speed": 0.05,
    # m: twice the depth hold's 0.05 m tolerance, so a run inside it stays visibly flat.
    "depth": 0.1,
    # deg: half the heading hold's 2 deg tolerance.
    "heading": 1.0,
    # rev/s: about 2% of DUSAUV's 5.2 rev/s n_max; the limit lines stretch this plot anyway.
    "propellers": 0.1,
    # N: about 2% of the T200's 51 N forward limit, as the propellers'; the limit lines
    # stretch this plot anyway.
    "thrusters": 1.0,
    # 1 (u_T is the slip eta - 1 of eq. 10): below what it moves while the tank test holds
    # its depth and heading (0.12-0.17 over 15-20 s), so a hold still shows its corrections.
    "lq": 0.1,
    # deg: as the heading; the tank test's roll bias is 8.4 deg.
    "attitude": 1.0,
    # m: a tenth of the hull's 0.6 m diameter, about the fixes' noise.
    "navigation": 0.1,
}
# A named actuator's plot (`actuator_plots`), by the unit it shows: a fin's angle as the
# attitude's (deg), a propeller's speed as the propellers' (rev/s), a thrust as the thrusters'
# (N); the limit lines stretch these plots anyway.
MIN_SPAN_BY_UNIT = {
    "deg": MIN_SPAN["attitude"],
    "rev/s": MIN_SPAN["propellers"],
    "N": MIN_SPAN["thrusters"],
}
# Above and below the data, this fraction of its span, so no line runs along the frame.
AXIS_PAD_FRACTION = 0.05

# --- looks (RGBA) -----------------------------------------------------------------------------
# A measured signal and its command: the command in a muted colour, so the two read as a pair.
SIGNAL_RGBA = (31, 119, 180, 255)
COMMAND_RGBA = (150, 150, 150, 255)
PITCH_RGBA = (214, 39, 40, 255)  # roll and pitch share a plot
THROUGH_WATER_RGBA = (44, 160, 44, 255)  # u_r beside u (over the ground) and the command
CURRENT_RGBA = (0, 170, 255, 255)
ESTIMATE_RGBA = (255, 127, 14, 255)  # the filter's estimates, beside the truth
# One colour per thruster, the same in the time series (their legends are the key), the 3-D
# arrows and the shrouds: matplotlib's tab10 and tab20 colours that no other series uses (not
# the estimates' orange, the saturation's red, the dead thrusters' grey), taken in turn
# (`thruster_rgba`).
THRUSTER_RGBA = (
    (31, 119, 180, 255),
    (44, 160, 44, 255),
    (148, 103, 189, 255),
    (23, 190, 207, 255),
    (140, 86, 75, 255),
    (227, 119, 194, 255),
    (188, 189, 34, 255),
    (174, 199, 232, 255),
)


def thruster_rgba(index: int) -> tuple[int, int, int, int]:
    """The colour of thruster `index` (0..K-1): `THRUSTER_RGBA` in turn, again from the first
    beyond its length."""
    return THRUSTER_RGBA[index % len(THRUSTER_RGBA)]


SATURATED_RGBA = (230, 30, 30, 255)
DEAD_RGBA = (128, 128, 128, 255)  # a dead thruster: lost, stuck or degraded to no thrust
LIMIT_RGBA = (200, 60, 60, 255)
HULL_RGBA = (242, 191, 26, 255)  # the MJCF hull's rgba (0.95 0.75 0.1)
# A vehicle drawn by its frame: its hull capsule is only the clearance's envelope, translucent
# so that the frame and the thrusters inside it show.
HULL_ENVELOPE_RGBA = (242, 191, 26, 60)
TRAIL_RGBA = (255, 140, 0, 255)
ESTIMATE_TRAIL_RGBA = (148, 60, 200, 255)  # the estimate's trail, beside the true one
ESTIMATE_ELLIPSE_RGBA = (148, 60, 200, 110)  # translucent: the estimate's trail shows through
# The ellipse is drawn at the fixes, and once a second between them (a run on dead reckoning).
ELLIPSE_EVERY_S = 1.0
# The ellipse's thickness (NED down), a fraction of the hull radius: a flat disc.
ELLIPSE_THICKNESS_FRACTION = 0.05
BASIN_RGBA = (140, 150, 165, 255)
WATER_RGBA = (50, 115, 190, 70)  # translucent: the hull stays visible through it
# Events by kind: a contact or a saturation is a warning, a constraint violation an error,
# anything else (a contact ending, a waypoint reached, ...) information.
EVENT_RGBA = {"contact": (230, 30, 30, 255), "saturation": (255, 200, 0, 255)}
VIOLATION_RGBA = (220, 0, 220, 255)
OTHER_EVENT_RGBA = (120, 200, 255, 255)
EVENT_LEVEL = {"contact": "WARN", "saturation": "WARN"}

# Event labels: events nearer each other than this share one label (in time order, about the
# first one's place). A label is text of a fixed screen size: two or three kinds, some 30
# characters, about 200 px. The overview (some 700 px wide on a 1920 px screen) sees about 1.3
# eye distances across at the path's middle (`default_eye`), so 200 px there is about a quarter
# of the eye's distance; never less than two hull lengths, about the follow view's distance.
EVENT_LABEL_SPACING_EYE_FRACTION = 0.25
EVENT_LABEL_SPACING_HULL_LENGTHS = 2.0

# Sizes in the scene's units (m), chosen relative to the hull so they scale with the model.
TRAIL_RADIUS_FRACTION = 0.1  # of the hull radius
ARROW_RADIUS_FRACTION = 0.08
MARKER_RADIUS_FRACTION = 0.5
AXES_HULL_LENGTHS = 0.7
OPEN_WATER_MARGIN_HULL_LENGTHS = 3.0
# A thruster's arrow is one hull diameter long at the bollard pull (n = n_max, u = 0), so the
# arrows are readable next to the hull whatever the coefficient file says.
ARROW_DIAMETERS_AT_BOLLARD = 1.0
# Thrusters told a thrust: the arrow is one hull diameter long at the largest thrust limit.
ARROW_DIAMETERS_AT_LIMIT = 1.0
# The follow view's sizes, fractions of the overview's (decision: its eye is some two hull
# lengths away, where an arrow a hull diameter long and a marker of the hull's radius cover
# the hull; at these the hull, its shrouds and the arrows' directions stay readable).
FOLLOW_ARROW_LENGTH_FRACTION = 0.35
FOLLOW_ARROW_RADIUS_FRACTION = 0.5
FOLLOW_MARKER_RADIUS_FRACTION = 0.2
# The current's arrow: one hull length per m/s (a 0.3 m/s current is 0.75 m long for DUSAUV),
# its tail one hull diameter above the body origin (NED up), where the hull cannot hide it.
CURRENT_HULL_LENGTHS_PER_MPS = 1.0
CURRENT_ABOVE_HULL_DIAMETERS = 1.0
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
    h.update(vehicle_digest_text(result).encode())
    h.update(",".join(result.columns).encode())
    h.update(np.ascontiguousarray(result.table, dtype="<f8").tobytes())
    name = result.scenario.name
    return f"{APP_PREFIX}_{name}", f"{name}-{h.hexdigest()[:16]}"


def vehicle_digest_text(result: RunResult) -> str:
    """The vehicle's values as the recording id hashes them: the paper's coefficients, or a
    fossen vehicle's description (what summary.json's parameters carry: M_RB, M_A, the
    damping, W, B, r_G, r_B, the thrusters) with the coefficient set it was loaded with."""
    v = result.vehicle
    if isinstance(v, FossenVehicle):
        values = {"coefficient_set": v.spread_used, "values": fossen_description(v).as_json()}
        return json.dumps(values, sort_keys=True)
    return v.params.model_dump_json(by_alias=True)


def default_eye(result: RunResult, hull: Shape) -> tuple[np.ndarray, np.ndarray]:
    """(eye position, look target) in NED framing the whole path."""
    pos = np.stack([result.column(c) for c in ("x", "y", "z")], axis=1)
    lo, hi = pos.min(axis=0), pos.max(axis=0)
    target = (lo + hi) / 2.0
    hull_length = 2.0 * (hull.half_length + hull.radius)
    distance = max(float(np.linalg.norm(hi - lo)), _EYE_MIN_HULL_LENGTHS * hull_length)
    direction = np.array(_EYE_DIRECTION_NED) / np.linalg.norm(_EYE_DIRECTION_NED)
    return target + distance * direction, target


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


# Rerun's eye, told an entity to track, orbits the centre of that entity's own bounding box
# and starts at this many times the radius of the box's bounding sphere, whatever distance
# the blueprint gave it (rerun 0.41, re_view_spatial/src/eye.rs, `handle_tracking_entity`).
# Tracking /world/vehicle put the eye at 0.8 hull lengths from the middle of its body axes'
# box, off the hull, which then filled the view. Where the tracked box is empty as the view
# first tracks it, rerun starts at 1.5 radii of the whole scene's box instead: seen on some
# headless screenshots of REMUS runs with a late event (the eye follows, tens of metres off),
# and as often with /world/vehicle tracked (an empty view): a race in the viewer's loading,
# whatever entity is tracked.
RERUN_TRACKING_RADIUS_FACTOR = 1.5


def follow_anchor_points(hull: Shape) -> np.ndarray:
    """The follow view's tracked entity, in the body frame (2 x 3, m): two points on the body x
    axis at +-r about the origin. Their box's bounding sphere has radius r whatever the
    attitude (a segment's box has the segment as its diagonal), so rerun's eye starts
    `_FOLLOW_EYE_HULL_LENGTHS` away and orbits the vehicle's origin, as `follow_eye_of` says."""
    hull_length = 2.0 * (hull.half_length + hull.radius)
    distance = hull_length * float(np.linalg.norm(_FOLLOW_EYE_HULL_LENGTHS))
    r = distance / RERUN_TRACKING_RADIUS_FACTOR
    return np.array([[-r, 0.0, 0.0], [r, 0.0, 0.0]])


def series_values(result: RunResult, column: str) -> np.ndarray:
    """A trajectory column as its time series shows it: angles in degrees, heading from north
    in [0, 360); depth as -z (deeper is lower); a named actuator as its plot shows it
    (`shown_values`: a fin's angle in degrees); everything else as in trajectory.csv."""
    values = result.column(column)
    if result.named_actuators and column in result.actuator_columns:
        return shown_values(values, result.actuator_units[result.actuator_columns.index(column)])
    if column in NEGATED:
        return -values
    if column in HEADINGS:
        return heading_deg(values)
    if column in SERIES_IN_DEGREES:
        return np.degrees(values)
    return values


def series_group(entity: str) -> str:
    """The plot a series entity is drawn in: `/series/<group>/...`."""
    return entity.split("/")[2]


def panel_values(result: RunResult) -> dict[str, list[np.ndarray]]:
    """What each plot draws from the trajectory, as it draws it (`series_values`), and the
    actuators' limits; by plot (`SERIES_GROUPS`)."""
    out: dict[str, list[np.ndarray]] = {}
    for entity, column, _ in signal_series(result):
        if column in result.columns:
            out.setdefault(series_group(entity), []).append(series_values(result, column))
    if result.named_actuators:
        for a in actuator_plots(result):
            out.setdefault(a.group, []).append(np.array(a.shown_limits))
        return out
    _, limits = limit_series(result)
    out.setdefault(ACTUATOR_GROUPS[actuator_family(result)], []).append(np.array(limits))
    return out


def plot_groups(result: RunResult) -> tuple[str, ...]:
    """The plots the blueprint shows, in `SERIES_GROUPS`' order: north and east for a run
    that holds a position, speed unless the vehicle is told thrusts and no speed, the one
    actuator plot of the run's family (or, for named actuators, one per actuator in the
    model's order, where the propellers' would be), the LQ's outputs and the navigation
    where the run has them."""
    named = result.named_actuators
    shown = {
        "north": "x_cmd" in result.columns,
        "east": "y_cmd" in result.columns,
        "speed": not result.told_thrust or "u_cmd" in result.columns,
        "propellers": not result.told_thrust and not named,
        "thrusters": result.told_thrust,
        "lq": "uT1" in result.columns,
        "navigation": "x_hat" in result.columns,
    }
    out: list[str] = []
    for g in SERIES_GROUPS:
        if g == "propellers" and named:
            out.extend(a.group for a in actuator_plots(result))
        if shown.get(g, True):
            out.append(g)
    return tuple(out)


def min_spans(result: RunResult) -> dict[str, float]:
    """The least height of each of the run's plots (`MIN_SPAN`, and a named actuator's by the
    unit it shows: `MIN_SPAN_BY_UNIT`)."""
    return {**MIN_SPAN, **{a.group: MIN_SPAN_BY_UNIT[a.shown_unit] for a in actuator_plots(result)}}


def axis_range(
    values: Iterable[np.ndarray], min_span: float, *, pad_fraction: float = AXIS_PAD_FRACTION
) -> tuple[float, float] | None:
    """(low, high) of a plot's vertical axis: the finite values' range widened by
    `pad_fraction` of it on each side, and to at least `min_span` about its middle; None when
    there is nothing finite to show."""
    finite = [v[np.isfinite(v)] for v in (np.asarray(x, dtype=float) for x in values)]
    finite = [v for v in finite if v.size]
    if not finite:
        return None
    lo = min(float(v.min()) for v in finite)
    hi = max(float(v.max()) for v in finite)
    middle, half = 0.5 * (lo + hi), 0.5 * (hi - lo) * (1.0 + 2.0 * pad_fraction)
    half = max(half, 0.5 * min_span)
    return middle - half, middle + half


# What each 3-D view shows: the overview all of /world but the follow view's own entities,
# the follow view all of it but the overview's large arrows and markers (rerun's entity
# queries: "+ path" includes, "- path" excludes, "/**" a subtree).
OVERVIEW_CONTENTS = (
    "+ /world/**",
    f"- {FOLLOW_THRUSTERS.rsplit('/', 1)[0]}/**",
    f"- {FOLLOW_EVENTS.rsplit('/', 1)[0]}/**",
)
FOLLOW_CONTENTS = ("+ /world/**", f"- {THRUSTERS}", f"- {WORLD_EVENTS}/**")


def default_blueprint(
    result: RunResult,
    *,
    geometry: VehicleGeometry | None = None,
    event_kinds: Iterable[str] = (),
    series: dict[str, list[np.ndarray]] | None = None,
) -> rrb.Blueprint:
    """The 3-D view beside the time series; the trail and the event markers keep their history
    (a per-entity visible time range from the start to the cursor); time panel on sim_time.

    Each plot's vertical range covers `series[group]`, what it draws (by default
    `panel_values(result)`), and is at least `MIN_SPAN[group]` tall."""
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
    if "x_hat" in result.columns:
        overrides[ESTIMATE_TRAIL] = history
    follow_overrides = dict(overrides)
    for kind in sorted(set(event_kinds)):
        overrides[f"{WORLD_EVENTS}/{kind}"] = history
        follow_overrides[f"{FOLLOW_EVENTS}/{kind}"] = history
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
        contents=list(OVERVIEW_CONTENTS),
        overrides=overrides,
        line_grid=grid,
        eye_controls=rrb.EyeControls3D(
            position=tuple(position),
            look_target=tuple(target),
            eye_up=(0.0, 0.0, -1.0),
        ),
    )
    # Beside the overview, a view whose eye follows the hull: from behind, to port and above
    # the start, a few hull lengths away, tracking the vehicle (its anchor) as it moves.
    follow_eye, follow_target = follow_eye_of(result, (geometry or result.geometry).hull)
    follow = rrb.Spatial3DView(
        origin=WORLD,
        name=FOLLOW_VIEW_NAME,
        contents=list(FOLLOW_CONTENTS),
        overrides=follow_overrides,
        line_grid=grid,
        eye_controls=rrb.EyeControls3D(
            position=tuple(follow_eye),
            look_target=tuple(follow_target),
            eye_up=(0.0, 0.0, -1.0),
            tracking_entity=FOLLOW_ANCHOR,
        ),
    )
    names = {
        "speed": "speed u (m/s)",
        "depth": "depth, down (−z, m)",
        "heading": "heading ψ (deg from north)",
        "north": "north x and its setpoint (m)",
        "east": "east y and its setpoint (m)",
        "propellers": "propellers n (rev/s), P/S port/starboard; red: saturated",
        "thrusters": "thrusts T (N), F/A fore/aft, P/S port/starboard; red: saturated",
        "lq": "LQ outputs u_T, P/S port/starboard",
        "attitude": "roll φ, pitch θ (deg)",
        "navigation": "navigation error |p − p̂| and 2σ (m)",
        **{a.group: a.title for a in actuator_plots(result)},
    }
    values = panel_values(result) if series is None else series
    ranges = {g: axis_range(values.get(g, []), span) for g, span in min_spans(result).items()}
    plots = [
        rrb.TimeSeriesView(
            origin=f"{SERIES}/{g}",
            name=names[g],
            # Small legends in a corner; the propellers' (thrusters') and the LQ's are the
            # key to the thrusters' colours, the same as the 3-D shrouds and arrows.
            plot_legend=rrb.PlotLegend(corner=rrb.components.Corner2D.RightBottom, visible=True),
            axis_y=None if ranges[g] is None else rrb.ScalarAxis(range=ranges[g]),
        )
        for g in plot_groups(result)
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
